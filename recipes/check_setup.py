"""Experiments 01 + 09: check the installation and every piece of the pipeline; PASS/FAIL each.

python recipes/check_setup.py                  # exp01: ends with ALL TESTS PASSED, exit status 1 otherwise
python recipes/check_setup.py --experiments    # exp09: also runs exp02-exp08 quickly and checks their outputs
"""

from __future__ import annotations

import sys
import traceback
from dataclasses import dataclass

from pipeline.analysis.setup_checks import CHECKS, Setup, experiment_checks, report
from pipeline.envs import check_env_id
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, start_run


@dataclass(frozen=True)
class Config(RunConfig):
    """Setup verification."""

    env_id: str = "CartPole-v1"
    """Env to check (CartPole-v0/v1 also check the torch backend against gymnasium)."""
    experiments: bool = False
    """exp09's full validation: also run the lecture's experiments 02-08 (their recipes, small budgets) and
    check what each wrote."""


def main(cfg: Config) -> dict:
    check_env_id(cfg.env_id)  # an unknown id is bad input, not a failed check
    run = start_run(cfg, "check_setup")
    print("System configuration")
    for key, value in run.record["versions"].items():
        print(f"  {key:<12} {value}")
    print(f"  device       {run.device}")
    results = []
    setup = Setup(cfg.env_id, cfg.seed)
    checks = [(name, lambda check=check: check(setup)) for name, check in CHECKS]
    if cfg.experiments:
        checks += experiment_checks(run.dir / "experiments")
    for name, check in checks:
        try:
            detail, ok = check(), True
        except Exception as err:  # a check failing is a result, not a crash
            detail, ok = f"{type(err).__name__}: {err}", False
            traceback.print_exc(file=sys.stderr)
        results.append({"check": name, "passed": ok, "detail": detail})
        print(f"[{'PASS' if ok else 'FAIL'}] {name}: {detail}")
    summary = report(results, cfg.env_id, str(run.device), run.dir)
    if not summary["passed"]:
        raise SystemExit(1)
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
