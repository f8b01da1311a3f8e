"""The protocol around a learner's loop, shared by every learner: the loop itself (collect, advantage or target,
loss, step) stays in the recipe, and :class:`TrainingSession` does the rest.

    with TrainingSession(cfg, "a2c_cartpole", budget=Budget(frames=...), checkpoint=ckpt) as session:
        ...  # create env, models, loss, optimiser, collector
        session.attach(actor=actor, model=loss_module, optim=optim, collector=collector, env=env, eval_env=eval_env)
        for data in session.batches():
            ...  # advantage, loss, one optimiser step
            session.after_update(data, losses, loss, advantage, grad_norm)
    test_last, test_best = session.test()
    session.finish(summary)

What it owns:

- **the run**: entering starts it (seed, device, run directory, ``config.json``, the writer lock), or, given a
  ``run_dir``, works inside a directory its caller made (one run of a study);
- **the stop request**: inside the ``with``, SIGINT and SIGTERM end the loop after the current update; a
  checkpointing session saves a checkpoint, says how to resume and exits 130 (SIGINT) or 143 (SIGTERM);
- **resume**: given a checkpoint (``checkpoint=``), :meth:`attach` restores the model, optimiser, collector, env,
  torch's RNG, any ``state`` parts and the record, and TensorBoard drops the events logged after it;
- **cadence**: the log window (means over ``log_every`` updates), greedy evaluations every ``cfg.eval_every``
  frames off the training clock, the early stop (:class:`~pipeline.algos.record.TrainingRecord`), a checkpoint
  every ``checkpoint_every`` updates, the budget, the progress bar;
- **the end**: a last evaluation, the last checkpoint, the 100-play test of the last and the best model, the
  models' files, ``--video``'s GIF, and ``summary.json`` last (a run directory holding one is a finished run).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import torch

from pipeline.algos.protocol import ProtocolConfig, evaluate_now, last_and_best_plays, record_video
from pipeline.algos.record import TrainingRecord
from pipeline.envs import reward_threshold
from pipeline.run.checkpoint import (
    StopRequest,
    env_state,
    load_checkpoint,
    load_env_state,
    restore_rng,
    save_checkpoint,
)
from pipeline.run.config import config_dict, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.progress import progress
from pipeline.run.rundir import release_lock, save_torch, write_json

EXIT_CODES = {2: 130, 15: 143}  # SIGINT, SIGTERM: the shell's 128 + signal number
CHECKPOINT_KEYS = ("loss_module", "optimizer", "collector", "env", "record", "torch_rng")  # what save() writes


def prepare(cfg, resumed_config, validate, what: str, parts: tuple[str, ...] = ()):
    """The config to run and, with ``--resume``, the checkpoint (``what`` names its kind in a refusal, ``parts``:
    the ``state`` parts it must hold too): both read, and the config validated, before anything is written. A
    directory without a run config, or a checkpoint that is missing, half-written, foreign or not tensors and plain
    data, is refused with one line."""
    ckpt = None
    if cfg.resume is not None:
        resumed_config(cfg.resume)  # a directory without a run config is refused first
        ckpt = load_checkpoint(cfg.resume)  # weights_only: a crafted file is refused
        if not isinstance(ckpt, dict) or {*CHECKPOINT_KEYS, *parts} - set(ckpt):
            raise ConfigError(f"resume {str(cfg.resume)!r}: checkpoint.pt is not {what} checkpoint", "resume")
        cfg = resumed_config(cfg.resume)
    validate(cfg)
    return cfg, ckpt


@dataclass(frozen=True)
class Budget:
    """A run's budget: ``episodes`` completed training episodes when given, else ``frames``."""

    frames: int
    episodes: int | None = None

    def spent(self, record: TrainingRecord) -> bool:
        return record.episodes >= self.episodes if self.episodes else record.frames >= self.frames

    def progress_bar(self, record: TrainingRecord, enabled: bool, desc: str = ""):
        return progress(
            total=self.episodes or self.frames,
            initial=record.episodes if self.episodes else record.frames,
            desc=desc,
            unit="ep" if self.episodes else "frames",
            enabled=enabled,
        )


class TrainingSession:
    """The protocol of one training run (see the module's docstring).

    Args:
        cfg: the learner's config (its protocol fields: env id, evaluation cadence, early stop, test plays).
        recipe: the recipe's name (its run directory ``runs/<recipe>/...`` and the resume command it prints).
        budget: when the loop ends.
        run_dir, device: work inside this directory (made by the caller) on this device, instead of starting a run.
        checkpoint: a checkpoint read before the run started (``--resume``): :meth:`attach` restores it.
        loss_terms: loss roles recorded at every update (:class:`~pipeline.algos.record.TrainingRecord`).
        desc: the progress bar's label.
    """

    def __init__(
        self,
        cfg: ProtocolConfig,
        recipe: str,
        *,
        budget: Budget,
        run_dir: Path | None = None,
        device: torch.device | None = None,
        checkpoint: dict | None = None,
        loss_terms: tuple = (),
        desc: str = "",
    ) -> None:
        self.cfg, self.recipe, self.budget, self.desc = cfg, recipe, budget, desc
        self._dir, self._device, self.ckpt = run_dir, device, checkpoint
        # the cadence is the config's: the log window of log_every updates (else 1), a checkpoint every
        # checkpoint_every updates (0: at the end only; a config without the field: never)
        self.log_every: int = getattr(cfg, "log_every", 1)
        self.checkpoint_every: int | None = getattr(cfg, "checkpoint_every", None)
        self.owns_run = run_dir is None
        self.record = TrainingRecord(
            threshold=reward_threshold(cfg.env_id), early_stop=cfg.early_stop, loss_terms=loss_terms
        )
        self.stop, self.finished_already, self.video = StopRequest(), False, dict[str, object]()

    # -- the run ------------------------------------------------------------------------------------------------
    def __enter__(self) -> TrainingSession:
        self.stop.__enter__()  # from the moment the run directory exists, a signal ends with a checkpoint
        if self.owns_run:
            resuming = self.ckpt is not None
            run = start_run(dataclasses.replace(self.cfg, overwrite=self.cfg.overwrite or resuming), self.recipe)
            self._dir, self._device, self._run_record = run.dir, run.device, run.record
        if self.device.type == "cpu":
            torch.set_num_threads(1)  # small networks: one thread is fastest, and the numbers do not depend on cores
        return self

    @property
    def dir(self) -> Path:
        """The run directory (once the session is entered)."""
        assert self._dir is not None, "enter the session first"
        return self._dir

    @property
    def device(self) -> torch.device:
        assert self._device is not None, "enter the session first"
        return self._device

    def __exit__(self, *exc) -> bool:
        return self.stop.__exit__(*exc)

    def attach(self, *, actor, model, optim, collector, env, eval_env, state: dict | None = None) -> None:
        """The run's parts: ``actor`` (what is evaluated), ``model`` (the loss module: what is checkpointed and
        kept as the best model), the optimiser, the collector, the training and evaluation envs, and ``state``:
        other parts with a ``state_dict`` (a replay buffer). Restores a checkpoint given to the session, opens
        TensorBoard, and writes the first checkpoint of a fresh checkpointing run (a kill at any time can resume)."""
        self.actor, self.model, self.optim, self.collector, self.env = actor, model, optim, collector, env
        self.eval_env, self.state = eval_env, dict(state or {})
        if self.ckpt is not None:
            self._restore(self.ckpt)
            self.logger = open_logger(self.dir, purge_step=self.record.frames + 1)
        else:
            self.logger = open_logger(self.dir)
            if self.owns_run:
                log_metadata(self.logger, self._run_record, config_dict(self.cfg))
            self.save()
        self.finished_already = self.budget.spent(self.record) or self.record.should_stop()

    def save(self) -> None:
        """Checkpoint everything a resumed run needs to finish equal to one go (a no-op without checkpoints)."""
        if self.checkpoint_every is None:
            return
        self.logger.experiment.flush()  # the events logged so far reach the disk with the checkpoint they precede
        save_checkpoint(
            self.dir,
            {
                "loss_module": self.model.state_dict(),
                "optimizer": self.optim.state_dict(),
                "collector": self.collector.state_dict(),
                "env": env_state(self.env),
                "record": self.record.state(),
                **{name: part.state_dict() for name, part in self.state.items()},
            },
        )

    def _restore(self, ckpt: dict) -> None:
        try:
            self.model.load_state_dict(ckpt["loss_module"])
            for name, part in self.state.items():
                part.load_state_dict(ckpt[name])
        except (RuntimeError, KeyError) as err:
            first = (str(err).splitlines() or [""])[0][:160]
            raise ConfigError(
                f"resume {str(self.dir)!r}: its checkpoint does not fit this version's {self.recipe} ({first}); "
                "start a new run",
                "resume",
            ) from None
        self.optim.load_state_dict(ckpt["optimizer"])
        self.collector.load_state_dict(ckpt["collector"])
        load_env_state(self.env, ckpt["env"], self.collector)
        restore_rng(ckpt)
        self.record = TrainingRecord.from_state(ckpt["record"])

    # -- the loop -----------------------------------------------------------------------------------------------
    def batches(self):
        """The collector's batches until the budget is spent, the early stop holds or a stop is requested (then a
        checkpointing session saves, says how to resume and exits 130 / 143). A resumed run that had ended yields
        none. Time between a batch's request and :meth:`after_update` counts as training time."""
        if self.finished_already:
            return
        self.bar = self.budget.progress_bar(self.record, self.cfg.progress, self.desc)
        self._tick = time.perf_counter()
        for data in self.collector:
            yield data
            if self.record.should_stop() or self.budget.spent(self.record) or self.stop.requested:
                break
            if self.checkpoint_every and self.record.updates % self.checkpoint_every == 0:
                self.save()
            self._tick = time.perf_counter()
        self.bar.close()
        if self.stop.requested:
            self._stopped()
        if self.record.log_window:
            self._log_window()

    def after_update(self, data, losses, loss, advantage, grad_norm, extra: dict | None = None) -> None:
        """Record one update (``losses``: the loss module's output, only the optimised terms; ``loss``: what the
        step was taken on; ``extra``: more scalars to log, such as the learning rate), log the window when it is
        full, and evaluate when one is due."""
        record = self.record
        done = data["next", "done"].squeeze(-1)
        finished = data["next", "episode_reward"].squeeze(-1)[done]
        metrics = record.add_update(data.numel(), finished, losses, loss, advantage, grad_norm)
        record.train_seconds += time.perf_counter() - self._tick
        record.window_add({**metrics, **(extra or {})})
        if record.updates % self.log_every == 0:
            self._log_window()
        self.bar.update(len(finished) if self.budget.episodes else data.numel())
        self.bar.set_postfix(
            ret=f"{record.recent_mean():.0f}", fps=f"{record.frames / max(record.train_seconds, 1e-9):,.0f}"
        )
        if self.cfg.eval_every and record.frames >= record.next_eval(self.cfg.eval_every):
            evaluate_now(self.eval_env, self.actor, self.model, record, self.cfg.env_id, self.logger)

    def _log_window(self) -> None:
        for name, value in self.record.window_flush().items():
            self.logger.log_scalar(name, value, step=self.record.frames)

    def _stopped(self) -> None:
        self.save()  # the open log window stays in the checkpoint
        self.collector.shutdown()
        self.logger.experiment.close()
        name = "SIGINT" if self.stop.signum == 2 else "SIGTERM"
        if self.checkpoint_every is None:
            print(f"{name}: stopped after {self.record.frames:,} frames")
        else:
            print(
                f"{name}: stopped after {self.record.frames:,} frames; checkpoint saved. Resume with:\n"
                f"  python recipes/{self.recipe}.py --resume {self.dir}"
            )
        raise SystemExit(EXIT_CODES.get(self.stop.signum or 2, 130))

    # -- the end ------------------------------------------------------------------------------------------------
    def test(self) -> tuple[dict, dict]:
        """A last evaluation at the final frame count, the last checkpoint, then the 100-play test of the last and
        the best model (``last_model.pt``, ``best_model.pt``); closes the collector, TensorBoard and the envs.
        Returns ``(test_last, test_best)``."""
        record = self.record
        if not record.evals or record.evals[-1]["frames"] != record.frames:
            evaluate_now(self.eval_env, self.actor, self.model, record, self.cfg.env_id, self.logger)
        self.save()
        self.collector.shutdown()
        tested = None if self.finished_already else self.logger  # a finished run resumed: its test is logged
        test_last, test_best, last_state = last_and_best_plays(
            self.cfg, self.actor, self.model, record, self.device, tested
        )
        save_torch(self.dir / "last_model.pt", last_state)
        save_torch(self.dir / "best_model.pt", record.best_state or last_state)
        self.video = record_video(self.cfg, self.actor, self.dir, self.device)  # the last model: the actor's again
        self.logger.experiment.close()
        self.env.close(raise_if_closed=False)
        self.eval_env.close(raise_if_closed=False)
        return test_last, test_best

    def finish(self, summary: dict) -> None:
        """``summary.json`` (written last: a run with one is a finished run; ``video``: the GIF and its steps), and
        the writer lock released."""
        summary.update({"video": self.video} if self.video else {})
        write_json(self.dir / "summary.json", summary)
        if self.owns_run:
            release_lock(self.dir)
