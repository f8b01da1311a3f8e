"""TensorBoard through ``torchrl.record.loggers.TensorboardLogger``, and reading events back."""

from __future__ import annotations

import json
from pathlib import Path

from torchrl.record.loggers import TensorboardLogger

TB_SUBDIR = "tb"


class _QueuedTensorboardLogger(TensorboardLogger):
    """TorchRL's logger with a longer event queue: with the default 10 events, logging every
    episode blocks the learner on the writer thread (0.6 s of 3.5 s in the QMaze recipe)."""

    def _create_experiment(self):
        from torch.utils.tensorboard import SummaryWriter

        return SummaryWriter(log_dir=str(Path(self.log_dir) / self.exp_name), max_queue=10_000)


def open_logger(run_dir: str | Path) -> TensorboardLogger:
    """A TensorBoard logger writing to ``<run_dir>/tb`` (view: ``tensorboard --logdir <run_dir>``)."""
    return _QueuedTensorboardLogger(exp_name=TB_SUBDIR, log_dir=str(run_dir))


def log_metadata(logger: TensorboardLogger, record: dict, hparams: dict | None = None) -> None:
    """The experiment's metadata (config, versions, seed, date) as a text entry, plus hparams."""
    text = "```\n" + json.dumps(record, indent=2, default=str) + "\n```"
    logger.experiment.add_text("metadata", text, 0)
    if hparams:
        flat = {k: (v if isinstance(v, (int, float, str, bool)) else str(v)) for k, v in hparams.items()}
        logger.log_hparams(flat)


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
    hists = {t: [(e.step, e.histogram_value.num, e.histogram_value.sum) for e in acc.Histograms(t)]
             for t in tags.get("histograms", [])}
    texts = {}
    for t in tags.get("tensors", []):
        if t.endswith("text_summary"):
            texts[t] = [e.tensor_proto.string_val[0].decode() for e in acc.Tensors(t)]
    return {"scalars": scalars, "histograms": hists, "texts": texts}
