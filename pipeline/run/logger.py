"""TensorBoard through ``torchrl.record.loggers.TensorboardLogger``, and reading events back."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from torchrl.record.loggers import TensorboardLogger

TB_SUBDIR = "tb"


class _QueuedTensorboardLogger(TensorboardLogger):
    """TorchRL's logger, its writer made through the subclass hook ``_create_experiment`` (TorchRL 0.15's
    ``TensorboardLogger`` takes no writer options) with a longer event queue (with the default 10,
    logging every episode blocks the learner on the writer thread) and, for a resumed run, ``purge_step``: events at
    or after it, written after the last checkpoint by the run that was killed, are dropped, so each step is in
    TensorBoard once."""

    def __init__(self, exp_name: str, log_dir: str, purge_step: int | None = None):
        self._purge_step = purge_step
        super().__init__(exp_name=exp_name, log_dir=log_dir)

    def _create_experiment(self):
        from torch.utils.tensorboard import SummaryWriter

        return SummaryWriter(
            log_dir=str(Path(self.log_dir) / self.exp_name), max_queue=10_000, purge_step=self._purge_step
        )


def open_logger(run_dir: str | Path, purge_step: int | None = None) -> TensorboardLogger:
    """A TensorBoard logger writing to ``<run_dir>/tb`` (view: ``tensorboard --logdir <run_dir>``);
    ``purge_step``: resuming, drop the earlier events logged at this step or later."""
    return _QueuedTensorboardLogger(exp_name=TB_SUBDIR, log_dir=str(run_dir), purge_step=purge_step)


def log_metadata(logger: TensorboardLogger, record: dict, hparams: dict | None = None) -> None:
    """The experiment's metadata (config, versions, seed, date) as a text entry, plus hparams."""
    text = "```\n" + json.dumps(record, indent=2, default=str) + "\n```"
    logger.experiment.add_text("metadata", text, 0)
    if hparams:
        # into this run's own event file: SummaryWriter.add_hparams (which TorchRL's log_hparams calls) writes
        # a nested run, so every experiment would show as two runs in TensorBoard's list
        from torch.utils.tensorboard.summary import hparams as hparams_summaries

        flat = {k: (v if isinstance(v, (int, float, str, bool)) else str(v)) for k, v in hparams.items()}
        for summary in hparams_summaries(flat, {}):
            logger.experiment.file_writer.add_summary(summary)


def read_events(run_dir: str | Path) -> dict:
    """Scalars, histograms and texts of ``<run_dir>/tb`` read with tensorboard's ``EventAccumulator``.

    Returns:
        ``{"scalars": {tag: [(step, value), ...]}, "histograms": {tag: [(step, count, sum)]},
        "texts": {tag: [str, ...]}}``.
    """
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(Path(run_dir) / TB_SUBDIR), size_guidance={"scalars": 0, "histograms": 0, "tensors": 0})
    acc.Reload()
    tags = acc.Tags()
    scalars = {t: [(e.step, e.value) for e in acc.Scalars(t)] for t in tags.get("scalars", [])}
    hists = {
        t: [(e.step, e.histogram_value.num, e.histogram_value.sum) for e in acc.Histograms(t)]
        for t in tags.get("histograms", [])
    }
    texts = {}
    for t in tags.get("tensors", []):
        if t.endswith("text_summary"):
            texts[t] = [e.tensor_proto.string_val[0].decode() for e in acc.Tensors(t)]
    return {"scalars": scalars, "histograms": hists, "texts": texts}


def drop_events(run_dir: str | Path, drop) -> int:
    """Rewrite ``<run_dir>/tb``'s event files without the scalar events whose tag ``drop(tag)`` is true (a resumed
    run that starts a part again, such as one maze size, logs that part once); returns the events dropped."""
    from tensorboard.backend.event_processing.event_file_loader import RawEventFileLoader
    from tensorboard.compat.proto.event_pb2 import Event
    from tensorboard.summary.writer.event_file_writer import EventFileWriter

    dropped = 0
    for path in sorted((Path(run_dir) / TB_SUBDIR).glob("events.out.tfevents.*")):
        # the raw records, as written (the loader that parses them would convert scalars to tensors)
        events = [Event.FromString(record) for record in RawEventFileLoader(str(path)).Load()]
        kept = [e for e in events if not (e.HasField("summary") and any(drop(v.tag) for v in e.summary.value))]
        if len(kept) == len(events):
            continue
        dropped += len(events) - len(kept)
        with tempfile.TemporaryDirectory(dir=path.parent.parent) as tmp:  # written aside, then put in its place
            writer = EventFileWriter(tmp)
            for e in kept:
                if not e.HasField("file_version"):  # the new file writes its own header
                    writer.add_event(e)
            writer.close()
            (new,) = Path(tmp).glob("events.out.tfevents.*")
            os.replace(new, path)  # atomic: the old events or the new, never both
    return dropped
