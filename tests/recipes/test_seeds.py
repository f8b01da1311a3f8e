"""--seed reaches every seeded part, one seed changed at a time: what must move moves, what must not stays.

A learner's --seed seeds its training env (the first batch's episode starts), torch (the initial weights),
NumPy and Python's ``random`` (their global states when the models are attached) and so the result; the
evaluations and the 100-play test run on the protocol's fixed seeds (``EVAL_SEED``, ``TEST_SEED``), so their
starts stay. The maze: --seed moves the training (the slip, the exploration), not the layout; --maze-seed moves
the layout. Tiny in-process runs (tests/conftest.py's ``run_recipe``) with hooks that only read.
"""

from __future__ import annotations

import random

import numpy as np
import pytest
import torch

import pipeline.algos.session as session_module
import pipeline.analysis.evaluation as evaluation
from pipeline.algos.protocol import EVAL_SEED, TEST_SEED
from tests.conftest import read_json, run_recipe
from tests.recipes.test_determinism import without_timings

TINY = {
    "a2c_cartpole": [
        *("--frames", "80", "--num-envs", "4", "--steps", "5", "--hidden", "8"),
        *("--eval-every", "40", "--eval-episodes", "2", "--test-episodes", "2", "--no-progress"),
    ],
    "reinforce_linear": [
        *("--frames", "120", "--seeds", "1", "--baseline", "without", "--batch-episodes", "3", "--cpus", "1"),
        *("--eval-every", "60", "--eval-episodes", "2", "--test-episodes", "2", "--no-progress"),
    ],
}


@pytest.fixture
def record(monkeypatch):
    """What one run shows of its seeded parts: the first batch, the weights, NumPy's and Python's global RNG
    states when the session's parts are attached (before any update), and every evaluation's seed and starts."""
    seen: dict = {"evals": []}
    attach, after_update, run = (
        session_module.TrainingSession.attach,
        session_module.TrainingSession.after_update,
        evaluation._run,
    )

    def attach_and_record(self, **parts):
        seen["weights"] = torch.cat([p.detach().flatten().clone() for p in parts["model"].parameters()])
        seen["numpy"] = np.random.get_state()[1].copy()
        seen["python"] = random.getstate()
        return attach(self, **parts)

    def after_update_and_record(self, data, *args, **kwargs):
        seen.setdefault("first_batch", data.clone())
        return after_update(self, data, *args, **kwargs)

    def run_and_record(env, policy, n, max_steps, seed, exploration):
        starts = []

        def first_input(module, args, kwargs):
            if not starts:
                starts.append((args[0] if args else kwargs["tensordict"])["observation"].clone())

        hook = policy.register_forward_pre_hook(first_input, with_kwargs=True)
        try:
            return run(env, policy, n, max_steps, seed, exploration)
        finally:
            hook.remove()
            seen["evals"].append((seed, starts[0]))

    monkeypatch.setattr(session_module.TrainingSession, "attach", attach_and_record)
    monkeypatch.setattr(session_module.TrainingSession, "after_update", after_update_and_record)
    monkeypatch.setattr(evaluation, "_run", run_and_record)
    return seen


def training_starts(batch) -> torch.Tensor:
    """The first batch's episode starts: the observations at step 0 (A2C's [envs, time] batch or REINFORCE's
    concatenated episodes)."""
    first = batch["step_count"].squeeze(-1) == 0
    return batch["observation"][first]


def run_with_seed(tmp_path, record, name: str, seed: int) -> dict:
    out = tmp_path / f"seed{seed}"
    record.clear()
    record["evals"] = []
    run_recipe(name, *TINY[name], "--seed", str(seed), "--out", str(out))
    return {**record, "summary": without_timings(read_json(out / "summary.json"))}


@pytest.mark.parametrize("name", list(TINY))
def test_seed_moves_the_training_env_torch_numpy_and_the_result_not_the_evaluation_seeds(tmp_path, record, name):
    a, b = (run_with_seed(tmp_path, record, name, seed) for seed in (3, 4))

    # must move: the training env's starts, torch's initial weights, NumPy's and Python's RNG, the result
    starts_a, starts_b = training_starts(a["first_batch"]), training_starts(b["first_batch"])
    assert len(starts_a) and len(starts_b)
    assert starts_a.shape != starts_b.shape or not torch.equal(starts_a, starts_b), "the training env ignores --seed"
    assert not torch.equal(a["weights"], b["weights"]), "the initial weights ignore --seed (torch's seed)"
    assert not np.array_equal(a["numpy"], b["numpy"]), "NumPy's global RNG ignores --seed"
    assert a["python"] != b["python"], "Python's random ignores --seed"
    assert a["summary"] != b["summary"]

    # must stay: every evaluation and the 100-play test on the protocol's fixed seeds and starts (REINFORCE's
    # batches of complete episodes put its evaluations at other frames on another seed: compared by kind)
    assert {s for s, _ in a["evals"]} == {s for s, _ in b["evals"]} == {EVAL_SEED, TEST_SEED}
    for kind in (EVAL_SEED, TEST_SEED):
        starts = [s for seed, s in a["evals"] + b["evals"] if seed == kind]
        assert all(torch.equal(s, starts[0]) for s in starts), f"the starts on seed {kind} moved with --seed"
    # and the training env is not on the evaluation's seeds
    eval_starts = next(starts for seed, starts in a["evals"] if seed == EVAL_SEED)
    assert not torch.equal(starts_a[: len(eval_starts)], eval_starts[: len(starts_a)])


# the collector engine: the fused one compiles its scan again on every run (seconds each)
MAZE = ["--sizes", "7", "--episodes", "2", "--num-envs", "2", "--planning", "0", "--engine", "collector"]
MAZE += ["--steps", "8", "--no-progress"]


def maze_run(tmp_path, seed: int, maze_seed: int) -> dict:
    out = tmp_path / f"seed{seed}-maze{maze_seed}"
    run_recipe("qmaze_tabular", *MAZE, "--seed", str(seed), "--maze-seed", str(maze_seed), "--out", str(out))
    (run,) = read_json(out / "summary.json")["runs"]
    training = {k: run[k] for k in ("frames", "avg_steps_per_episode", "avg_reward_per_episode")}
    return {"layout": (out / "size7" / "layout.txt").read_text(), "training": training}


def test_maze_seed_moves_the_training_and_maze_seed_the_layout(tmp_path):
    base, other_seed, other_maze = maze_run(tmp_path, 3, 5), maze_run(tmp_path, 4, 5), maze_run(tmp_path, 3, 6)
    # --seed: the same maze, another training (slips, exploration)
    assert other_seed["layout"] == base["layout"]
    assert other_seed["training"] != base["training"]
    # --maze-seed: another maze
    assert other_maze["layout"] != base["layout"]
