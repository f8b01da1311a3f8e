"""Independent runs of a study, on Ray: every local core by default, a cluster with ``address``; resumable.

A study (``compare_algorithms``, ``cross_eval``, ``reinforce_linear``'s seeds, the ``benchmarks/study_*``
scripts) is a list of :class:`Job` s: one recipe run each, as a command (:func:`pipeline.run.launch.run_recipe`:
the one definition of each chain), so a run's numbers do not depend on where or beside what it ran. With one
CPU (``cpus=1``) and no address the jobs run one after another in this process, without Ray; otherwise each is
a Ray task of one CPU. The Ray sweep (``recipes/a2c_sweep.py``) starts and ends Ray through the same
:func:`ray_session`.

Each finished job's result is written, atomically, to ``<results>/<key>.json`` beside the job's spec; a study
started again on the same directory (``--resume``) takes the results whose spec is unchanged and runs only the
others. So a killed study loses at most the runs in flight. Ctrl-C (SIGINT to the driver's pid) ends Ray with
``ray.shutdown()`` and leaves the finished results.

    >>> jobs = [Job("a", "pipeline.run.parallel:echo", {"x": 1}), Job("b", "pipeline.run.parallel:echo", {"x": 2})]
    >>> import tempfile; d = tempfile.mkdtemp()
    >>> run_jobs(jobs, d, cpus=1)
    {'a': {'x': 1}, 'b': {'x': 2}}
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import json
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.run.errors import ConfigError
from pipeline.run.rundir import read_config, write_json


@dataclass(frozen=True)
class StudyConfig:
    """The fields of a study that runs its trainings in parallel (mixed into a recipe's ``Config``)."""

    cpus: int | None = None
    """CPUs to run trainings on at once, locally (default: all cores; a study given 1 runs them one after another,
    without Ray)."""
    address: str | None = None
    """Address of an existing Ray cluster to run the trainings on (default: this machine)."""
    resume: Path | None = None
    """Finish the study in this directory: its finished runs are kept, the others run."""


def validate_study(cfg: StudyConfig) -> None:
    if cfg.cpus is not None and cfg.cpus < 1:
        raise ConfigError(f"cpus must be >= 1, got {cfg.cpus}", "cpus")
    if cfg.resume is not None and not Path(cfg.resume).is_dir():
        raise ConfigError(f"resume {str(cfg.resume)!r} is not a study directory", "resume")


def resumed(cfg, recipe: str):
    """With ``--resume DIR``, the study that ``DIR`` stores (its ``config.json``: every flag as it ran), sent back to
    ``DIR``, except where to run it: ``--cpus`` and ``--address`` given beside ``--resume`` win; else ``cfg``."""
    if getattr(cfg, "resume", None) is None:
        return cfg
    stored = read_config(cfg.resume, type(cfg), recipe, overwrite=True)
    where = {k: getattr(cfg, k) for k in ("cpus", "address") if getattr(cfg, k, None) is not None}
    return dataclasses.replace(stored, **where)


@dataclass(frozen=True)
class Job:
    """One run of a study: ``key`` (unique in the study; its result's file name), ``target``
    (``"module:function"``, importable where the job runs) and its keyword arguments (plain JSON data: the
    job's spec, compared on resume)."""

    key: str
    target: str
    kwargs: dict


def call(target: str, kwargs: dict) -> Any:
    """Run ``target`` (``"module:function"``) with ``kwargs``."""
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)(**kwargs)


def echo(**kwargs) -> dict:
    """A job that returns its arguments (for tests and the example above)."""
    return kwargs


def recipe_job(recipe: str, argv: list[str], out: str, summary: str = "summary.json") -> dict:
    """A job that runs ``recipes/<recipe>.py`` with ``argv`` (which sends it to ``out``) and returns the
    ``summary`` it wrote (:func:`pipeline.run.launch.run_command`)."""
    from pipeline.run.launch import run_command

    return run_command(recipe, argv, Path(out), summary)


def recipe_job_of(key: str, recipe: str, cfg, summary: str = "summary.json") -> Job:
    """The :class:`Job` that runs ``recipe`` with ``cfg`` (its ``out`` set: the run's directory), every field as
    its flag (:func:`pipeline.run.launch.config_argv`)."""
    from pipeline.run.launch import config_argv

    if cfg.out is None:
        raise ConfigError(f"job {key!r} needs cfg.out: the run directory it reads back")
    return Job(
        key,
        "pipeline.run.parallel:recipe_job",
        {"recipe": recipe, "argv": config_argv(cfg), "out": str(cfg.out), "summary": summary},
    )


@contextlib.contextmanager
def ray_session(cpus: int | None = None, address: str | None = None) -> Iterator[Any]:
    """Ray started on this machine with ``cpus`` CPUs (default: all cores), or joined at ``address``; always
    ended with ``ray.shutdown()``, also on an error or Ctrl-C."""
    try:
        import ray
    except ImportError:
        raise ConfigError('running on Ray needs Ray: pip install -e ".[sweep]"') from None
    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        # Ray starts its local workers at nice 15: on a machine with other work they would get less than the
        # one-at-a-time run they replace; at the driver's own priority they compete as it would (RAY_worker_niceness
        # given by the user wins)
        os.environ.setdefault("RAY_worker_niceness", "0")
        ray.init(num_cpus=cpus or os.cpu_count(), include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()


def _result_path(results: Path, key: str) -> Path:
    return results / f"{key}.json"


def finished(results: str | Path, job: Job) -> dict | None:
    """The stored result of ``job``, if it finished with the same spec; else ``None``."""
    path = _result_path(Path(results), job.key)
    try:
        stored = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if stored.get("spec") != {"target": job.target, "kwargs": job.kwargs}:
        return None
    return stored["result"]


def run_jobs(
    jobs: Sequence[Job],
    results: str | Path,
    *,
    cpus: int | None = None,
    address: str | None = None,
    on_result: Callable[[Job, Any], None] | None = None,
    here: Callable[[Job], Any] | None = None,
) -> dict[str, Any]:
    """Run the jobs not finished in ``results`` (one after another with ``cpus=1`` and no ``address``, or when one
    is left; else as Ray tasks of one CPU each), store each result as it comes, and return every job's result by
    key, in the jobs' order. ``on_result(job, result)`` is called as each finishes (progress lines); ``here(job)``,
    if given, runs a job in this process when they run one after another (default: its target)."""
    keys = [j.key for j in jobs]
    if len(set(keys)) != len(keys):
        raise ValueError(f"job keys must be unique, got {keys}")
    results = Path(results)
    results.mkdir(parents=True, exist_ok=True)
    out = {j.key: r for j in jobs if (r := finished(results, j)) is not None}
    todo = [j for j in jobs if j.key not in out]

    def store(job: Job, result: Any) -> None:
        write_json(
            _result_path(results, job.key), {"spec": {"target": job.target, "kwargs": job.kwargs}, "result": result}
        )
        out[job.key] = result
        if on_result is not None:
            on_result(job, result)

    if todo and (cpus == 1 or len(todo) == 1) and not address:
        for job in todo:
            store(job, here(job) if here is not None else call(job.target, job.kwargs))
    elif todo:
        with ray_session(cpus, address) as ray:
            task = ray.remote(num_cpus=1, max_retries=0)(call)
            pending = {task.remote(j.target, j.kwargs): j for j in todo}
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    job = pending.pop(ref)
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayTaskError as err:  # the job's own error (RecipeFailed: one line)
                        cause = getattr(err, "cause", None)
                        raise (cause if isinstance(cause, Exception) else err) from None
                    store(job, result)
    return {k: out[k] for k in keys}
