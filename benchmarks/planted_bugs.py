"""How strong is the test suite? Plant realistic bugs one at a time and count how many the tests catch.

Each mutation below is data: a file, an exact snippet of it (which must occur there exactly once), its replacement
(the planted bug: a one-line-ish mistake a developer could make, never a syntax or import error), what a user would
lose, and the test files a reviewer would pick for that area. The tracked tree (``git ls-files``, as it is in the
working tree) is snapshotted once; for every mutation the snapshot is copied into a fresh temporary directory, the
bug is planted there, and

    python -m pytest -x -q -p no:cacheprovider -m "not slow" <its tests>

runs in the copy with ``PYTHONPATH=<copy>`` (the editable install's finder comes after it, so the copy's ``pipeline``
is the one imported: checked once before any mutation runs). Exit 1 (a test failed) is *caught*, exit 0 *survived*;
exits 2-5 (collection or usage errors, no tests) are errors of the harness and a run past ``--timeout`` is a
*timeout*, both counted apart from the caught ones. The percentage is caught / all mutations.

Before the mutations the union of their tests runs on an unmutated copy and must pass (a failing baseline would
make every "caught" meaningless); ``--skip-baseline`` skips it on a re-run.

    python benchmarks/planted_bugs.py                     # baseline, every mutation, docs/study_planted_bugs.md
    python benchmarks/planted_bugs.py --list              # the mutations and their tests
    python benchmarks/planted_bugs.py --check             # every snippet still occurs exactly once (no tests run)
    python benchmarks/planted_bugs.py --only welch-equal-variances --skip-baseline --out /tmp/planted.md
    python benchmarks/planted_bugs.py --jobs 2 --workers 1   # two mutations at a time, one xdist worker each

Stdlib only (it never imports torch or the project): the tests run in child processes, each started in its own
process group, which a timeout or Ctrl-C kills as a whole.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import datetime
import os
import platform
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "docs" / "study_planted_bugs.md"
PYTEST = ["-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-m", "not slow"]
HARNESS_ERRORS = {
    1: "collection error",  # exit 1 with "error during collection" in its output (as xdist may report one)
    2: "interrupted or collection error",
    3: "internal error",
    4: "usage error",
    5: "no tests ran",
}


@dataclass(frozen=True)
class Mutation:
    """One planted bug: ``old`` (exactly once in ``where``) replaced by ``new``; ``tests``: the files (or node ids)
    covering that area; ``note``: why it survives, once a run has shown that it does."""

    id: str
    where: str
    old: str
    new: str
    what: str
    tests: tuple[str, ...]
    note: str = ""


RESUME = ("tests/recipes/test_resume_midrun.py", "tests/recipes/test_dqn.py")

MUTATIONS: list[Mutation] = [
    # -- resume: a resumed run must end as one go does -------------------------------------------------------------
    Mutation(
        id="rng-not-restored",
        where="pipeline/run/checkpoint.py",
        old='def restore_rng(state: dict[str, Any]) -> None:\n    torch.set_rng_state(state["torch_rng"])',
        new="def restore_rng(state: dict[str, Any]) -> None:\n    pass",
        what="a resumed run draws other actions than one go: torch's RNG is not restored from the checkpoint",
        tests=RESUME,
    ),
    Mutation(
        id="optimizer-not-restored",
        where="pipeline/algos/session.py",
        old='        self.optim.load_state_dict(ckpt["optimizer"])\n',
        new="",
        what="a resumed run restarts Adam's moments: it learns differently from one go",
        tests=RESUME,
    ),
    Mutation(
        id="env-state-not-restored",
        where="pipeline/algos/session.py",
        old='        load_env_state(self.env, ckpt["env"], self.collector)\n',
        new="",
        what="a resumed run starts new episodes instead of continuing the checkpoint's",
        tests=(*RESUME, "tests/run/test_safe_loading.py"),
    ),
    Mutation(
        id="resume-key-check-dropped",
        where="pipeline/algos/session.py",
        old="if not isinstance(ckpt, dict) or {*CHECKPOINT_KEYS, *parts} - set(ckpt):",
        new="if not isinstance(ckpt, dict):",
        what="--resume of a checkpoint missing a part (another learner's) is not refused in one line before any work",
        tests=("tests/algos/test_session.py", "tests/run/test_safe_loading.py", "tests/recipes/test_bad_input.py"),
    ),
    Mutation(
        id="unsafe-torch-load",
        where="pipeline/run/checkpoint.py",
        old='return torch.load(path, weights_only=True, map_location="cpu")',
        new='return torch.load(path, weights_only=False, map_location="cpu")',
        what="a crafted checkpoint or model file runs its code when read back",
        tests=("tests/run/test_safe_loading.py",),
    ),
    # -- the protocol: best model, early stop --------------------------------------------------------------------
    Mutation(
        id="best-kept-by-reference",
        where="pipeline/algos/record.py",
        old="self.best_state = copy.deepcopy(model.state_dict())",
        new="self.best_state = model.state_dict()",
        what="the best model is the live weights: best_model.pt and its test are the last model's",
        tests=("tests/algos/test_best_model.py", "tests/algos/test_record.py"),
    ),
    Mutation(
        id="best-test-plays-last",
        where="pipeline/algos/protocol.py",
        old="    model.load_state_dict(record.best_state or last_state)\n    test_best",
        new="    test_best",
        what="the best model's 100-play test plays the last model",
        tests=("tests/algos/test_best_model.py",),
    ),
    Mutation(
        id="early-stop-on-any",
        where="pipeline/algos/record.py",
        old='return all(e["mean"] >= self.threshold for e in self.evals[-k:])',
        new='return any(e["mean"] >= self.threshold for e in self.evals[-k:])',
        what="training stops after one evaluation at the threshold instead of early_stop in a row",
        tests=("tests/algos/test_best_model.py", "tests/algos/test_record.py"),
    ),
    # -- tabular: exact solvers, TD targets, the fused engine ----------------------------------------------------
    Mutation(
        id="policy-iteration-never-improves",
        where="pipeline/tabular/ssp.py",
        old="        pol = np.where(better, best, pol)",
        new="        np.where(better, best, pol)",
        what="policy iteration returns its starting policy: the fewest steps and the optimum the maze is judged by",
        tests=("tests/tabular/test_ssp.py", "tests/losses/test_q_learning.py"),
    ),
    Mutation(
        id="value-iteration-through-terminal",
        where="pipeline/tabular/dp.py",
        old="return (self.prob * (self.reward + gamma * (~self.done) * v_next)).sum(-1)",
        new="return (self.prob * (self.reward + gamma * v_next)).sum(-1)",
        what="value iteration on a gymnasium model (FrozenLake) bootstraps past the episode's end",
        tests=("tests/losses/test_q_learning.py", "tests/tabular/test_ssp.py"),
    ),
    Mutation(
        id="td-target-through-terminal",
        where="pipeline/losses/q_learning.py",
        old="target = r + self.gamma * keep * tables[0][s2].max(-1).values.detach()",
        new="target = r + self.gamma * tables[0][s2].max(-1).values.detach()",
        what="Q-learning's target bootstraps through a terminal state (the exit's value leaks back)",
        tests=("tests/losses/test_q_learning.py",),
    ),
    Mutation(
        id="td-truncation-as-terminal",
        where="pipeline/losses/q_learning.py",
        old='terminated = tensordict.get(("next", "terminated")).squeeze(-1)',
        new='terminated = tensordict.get(("next", "done")).squeeze(-1)',
        what="a truncated step (the time limit) is treated as terminal: no bootstrap where the episode goes on",
        tests=("tests/losses/test_q_learning.py", "tests/losses/test_double_q.py"),
    ),
    Mutation(
        id="double-q-evaluates-with-online",
        where="pipeline/losses/q_learning.py",
        old="q_eval = tables[other, s2].gather(-1, best)",
        new="q_eval = tables[upd, s2].gather(-1, best)",
        what="Double Q-learning evaluates with the table it picks with: plain Q-learning's overestimation",
        tests=("tests/losses/test_double_q.py", "tests/losses/test_q_learning.py"),
    ),
    Mutation(
        id="engine-td-through-terminal",
        where="pipeline/tabular/updates.py",
        old="target = reward + gamma * (~terminated).to(Q.dtype) * Q.view(-1, num_actions)[nxt].amax(-1)",
        new="target = reward + gamma * Q.view(-1, num_actions)[nxt].amax(-1)",
        what="the fused maze engine's TD target bootstraps through a terminal state",
        tests=("tests/tabular/test_engine.py",),
    ),
    Mutation(
        id="dyna-one-plan-per-agent",
        where="pipeline/tabular/engine.py",
        old="up = torch.rand(T, self.planning * B, generator=self.rng, device=dev)",
        new="up = torch.rand(T, B, generator=self.rng, device=dev)",
        what="the fused engine's Dyna-Q plans once per step and agent whatever --planning says",
        tests=("tests/tabular/test_engine.py", "tests/recipes/test_qmaze.py"),
    ),
    # -- envs -------------------------------------------------------------------------------------------------
    Mutation(
        id="maze-slip-ignored",
        where="pipeline/envs/maze/env.py",
        old="if self.move_prob < 1.0:",
        new="if self.move_prob > 1.0:",
        what="the slippery QMaze never slips: every move is the intended one",
        tests=("tests/envs/test_maze.py",),
    ),
    Mutation(
        id="maze-wall-costs-a-step",
        where="pipeline/envs/maze/table.py",
        old="reward[hits_wall] = WALL_REWARD",
        new="reward[hits_wall] = STEP_REWARD",
        what="walking into a wall costs -1 (a step) instead of the report's -5",
        tests=("tests/envs/test_maze.py", "tests/tabular/test_engine.py"),
    ),
    Mutation(
        id="cartpole-angle-6-degrees",
        where="pipeline/envs/cartpole.py",
        old="THETA_THRESHOLD = 12 * 2 * math.pi / 360",
        new="THETA_THRESHOLD = 12 * math.pi / 360",
        what="the torch CartPole terminates at 6 degrees instead of gymnasium's 12",
        tests=("tests/envs/test_cartpole.py",),
    ),
    # -- seeds ------------------------------------------------------------------------------------------------
    Mutation(
        id="a2c-env-ignores-seed",
        where="recipes/a2c_cartpole.py",
        old="num_envs=cfg.num_envs, seed=cfg.seed,",
        new="num_envs=cfg.num_envs, seed=0,",
        what="A2C's training env starts the same episodes whatever --seed says",
        tests=("tests/recipes/test_seeds.py",),
    ),
    Mutation(
        id="reinforce-torch-seed-fixed",
        where="recipes/reinforce_linear.py",
        old="    torch.manual_seed(seed)\n",
        new="    torch.manual_seed(0)\n",
        what="REINFORCE's initial weights and sampling are the same on every seed",
        tests=("tests/recipes/test_seeds.py",),
    ),
    # -- bad numbers ------------------------------------------------------------------------------------------
    Mutation(
        id="reinforce-accepts-nan-lr",
        where="pipeline/algos/reinforce.py",
        old="        if not 0 < getattr(cfg, name) < 1:",
        new="        if getattr(cfg, name) <= 0 or getattr(cfg, name) >= 1:",
        what="REINFORCE accepts --lr nan (and --critic-lr nan) and trains on NaN weights",
        tests=("tests/recipes/test_bad_numbers.py",),
    ),
    Mutation(
        id="reinforce-accepts-nan-grad-norm",
        where="pipeline/algos/reinforce.py",
        old='    if not 0 <= cfg.max_grad_norm < float("inf"):',
        new='    if cfg.max_grad_norm < 0 or cfg.max_grad_norm == float("inf"):',
        what="REINFORCE accepts --max-grad-norm nan",
        tests=("tests/recipes/test_bad_numbers.py",),
    ),
    # -- REINFORCE ----------------------------------------------------------------------------------------------
    Mutation(
        id="reinforce-loss-sign",
        where="recipes/reinforce_linear.py",
        old='loss = losses["loss_actor"] + (',
        new='loss = -losses["loss_actor"] + (',
        what="REINFORCE's policy steps down its objective: it unlearns",
        tests=("tests/algos/test_reinforce.py",),
    ),
    Mutation(
        id="reinforce-gamma-half",
        where="pipeline/algos/reinforce.py",
        old='data["next", "done"], cfg.gamma, time_dim=-2)',
        new='data["next", "done"], 0.5, time_dim=-2)',
        what="REINFORCE's returns-to-go discount at 0.5 whatever --gamma says",
        tests=("tests/algos/test_reinforce.py",),
    ),
    # -- A2C --------------------------------------------------------------------------------------------------
    Mutation(
        id="gae-lambda-fixed",
        where="recipes/a2c_cartpole.py",
        old="lmbda=cfg.gae_lambda",
        new="lmbda=0.5",
        what="GAE's lambda is 0.5 whatever --gae-lambda and the env's defaults say",
        tests=("tests/recipes/test_defaults.py",),
    ),
    Mutation(
        id="advantage-normalised-always",
        where="recipes/a2c_cartpole.py",
        old="average_gae=cfg.normalize_advantage",
        new="average_gae=True",
        what="A2C's advantages are always standardised (CartPole's default is not to)",
        tests=("tests/recipes/test_defaults.py",),
    ),
    Mutation(
        id="a2c-advantage-sign",
        where="recipes/a2c_cartpole.py",
        old="                advantage(data)\n",
        new='                advantage(data)\n                data["advantage"] = -data["advantage"]\n',
        what="A2C's actor steps against its advantage: it unlearns",
        tests=("tests/recipes/test_a2c.py",),
    ),
    Mutation(
        id="a2c-critic-not-trained",
        where="recipes/a2c_cartpole.py",
        old='loss = sum(v for k, v in losses.items() if k.startswith("loss_"))',
        new='loss = sum(v for k, v in losses.items() if k.startswith("loss_") and k != "loss_critic")',
        what="A2C's critic gets no gradient: the advantage's baseline stays at its initial weights",
        tests=("tests/recipes/test_a2c.py", "tests/algos/test_a2c.py"),
    ),
    Mutation(
        id="lr-anneals-over-the-shorter",
        where="pipeline/algos/a2c/config.py",
        old="done = record.frames / max(budget_frames(cfg), cfg.lr_horizon)",
        new="done = record.frames / min(budget_frames(cfg), cfg.lr_horizon)",
        what="A2C's linear learning rate anneals over the shorter of the budget and --lr-horizon",
        tests=("tests/algos/test_a2c.py",),
    ),
    # -- DQN --------------------------------------------------------------------------------------------------
    Mutation(
        id="dqn-target-never-updated",
        where="recipes/dqn_cartpole.py",
        old="                target_updater.step()\n",
        new="",
        what="DQN's target network stays at its initial weights",
        tests=("tests/algos/test_dqn.py", "tests/recipes/test_dqn.py"),
    ),
    Mutation(
        id="dqn-soft-update-eps-for-tau",
        where="pipeline/algos/dqn/parts.py",
        old="SoftUpdate(loss, tau=cfg.tau)",
        new="SoftUpdate(loss, eps=cfg.tau)",
        what="--tau is passed as TorchRL's eps (1 - tau): the target moves by 1 - tau a step",
        tests=("tests/algos/test_dqn.py",),
    ),
    # -- exploration, returns, evaluation -------------------------------------------------------------------------
    Mutation(
        id="epsilon-ignored",
        where="pipeline/modules/exploration.py",
        old="TensorDictSequential(policy, EpsilonGreedy(spec, eps_init, **kwargs))",
        new="TensorDictSequential(policy, EpsilonGreedy(spec, **kwargs))",
        what="epsilon_greedy explores at the default 0.1 whatever epsilon it is given",
        tests=("tests/modules/test_policies.py",),
    ),
    Mutation(
        id="returns-ignore-episode-end",
        where="pipeline/analysis/returns.py",
        old="running = rewards[..., t] + gamma * keep[..., t] * running",
        new="running = rewards[..., t] + gamma * running",
        what="discounted returns run on into the next episode instead of restarting after done",
        tests=("tests/analysis/test_returns.py",),
    ),
    Mutation(
        id="eval-chunks-restart-seed",
        where="pipeline/analysis/evaluation.py",
        old="parts.append(_run(env, policy, n, limit, seed + start, exploration))",
        new="parts.append(_run(env, policy, n, limit, seed, exploration))",
        what="an evaluation in chunks replays the first chunk's starts: episodes repeat, pairing breaks",
        tests=("tests/analysis/test_evaluation.py",),
    ),
    # -- statistics -----------------------------------------------------------------------------------------------
    Mutation(
        id="interval-level-99",
        where="pipeline/analysis/stats.py",
        old="confidence: float = 0.95, resamples: int = 2000",
        new="confidence: float = 0.99, resamples: int = 2000",
        what='every "95%" interval of returns is a 99% one',
        tests=("tests/analysis/test_interval_defaults.py",),
    ),
    Mutation(
        id="welch-equal-variances",
        where="pipeline/analysis/stats.py",
        old="equal_var=False",
        new="equal_var=True",
        what="Welch's test is Student's (equal variances assumed): wrong p-values for unequal spreads",
        tests=("tests/analysis/test_stats.py",),
    ),
    Mutation(
        id="cohens-d-pooled-over-n",
        where="pipeline/analysis/stats.py",
        old="/ (n1 + n2 - 2)",
        new="/ (n1 + n2)",
        what="Cohen's d pools the variances over n instead of n - 2 degrees of freedom",
        tests=("tests/analysis/test_stats.py",),
    ),
    Mutation(
        id="power-one-sided",
        where="pipeline/analysis/stats.py",
        old='power=power, ratio=1.0, alternative="two-sided")',
        new='power=power, ratio=1.0, alternative="larger")',
        what="the episodes needed are a one-sided test's: too few for the two-sided comparison reported",
        tests=("tests/analysis/test_stats.py",),
    ),
    Mutation(
        id="iqm-interval-of-the-mean",
        where="pipeline/analysis/aggregate.py",
        old='statistic="iqm",\n        confidence=confidence,',
        new='statistic="mean",\n        confidence=confidence,',
        what="the across-seeds IQM interval is the mean's",
        tests=(
            "tests/analysis/test_interval_defaults.py",
            "tests/recipes/test_compare_algorithms.py::test_probability_of_improvement_and_profiles_by_hand",
        ),
    ),
    # -- claims ---------------------------------------------------------------------------------------------------
    Mutation(
        id="prediction-interval-99",
        where="pipeline/analysis/claims.py",
        old="half = t.ppf(0.975, n - 1) * statistics.stdev(values) * math.sqrt(1 + 1 / n)",
        new="half = t.ppf(0.995, n - 1) * statistics.stdev(values) * math.sqrt(1 + 1 / n)",
        what='the "95%" prediction interval of a predict claim is a 99% one: more claims pass as reproduced',
        tests=("tests/reproduction/test_rules.py",),
    ),
    Mutation(
        id="direction-alpha-010",
        where="pipeline/analysis/claims.py",
        old="ALPHA = 0.05",
        new="ALPHA = 0.10",
        what="a direction or trend claim is judged at 0.10 instead of 0.05",
        tests=("tests/reproduction/test_rules.py",),
    ),
    Mutation(
        id="min-runs-3",
        where="pipeline/analysis/claims.py",
        old="MIN_RUNS = 5",
        new="MIN_RUNS = 3",
        what="a statistical claim gets a verdict from 3 runs instead of 5",
        tests=("tests/reproduction/test_rules.py",),
    ),
    # -- run directories ------------------------------------------------------------------------------------------
    Mutation(
        id="rundir-overwrite-needs-all-markers",
        where="pipeline/run/rundir.py",
        old="if not overwrite and any((path / m).exists() for m in _MARKERS):",
        new="if not overwrite and all((path / m).exists() for m in _MARKERS):",
        what="--out over a run holding only one of config.json and summary.json overwrites it without --overwrite",
        tests=("tests/run/test_rundir.py",),
    ),
]


# -- checking the list ----------------------------------------------------------------------------------------------
def occurrences(text: str, snippet: str) -> int:
    """How often ``snippet`` occurs in ``text``, overlapping occurrences included."""
    count, at = 0, text.find(snippet)
    while at != -1:
        count, at = count + 1, text.find(snippet, at + 1)
    return count


def file_of_test(test: str) -> str:
    """The file of a test argument (``path`` or ``path::node``)."""
    return test.split("::", 1)[0]


def problems(mutations: list[Mutation], root: Path = ROOT) -> list[str]:
    """Everything wrong with ``mutations`` against the tree at ``root``: a snippet that does not occur exactly once,
    a replacement equal to it or that does not compile, a test path that does not exist, a repeated id."""
    found, seen = [], set()
    for m in mutations:
        if m.id in seen:
            found.append(f"{m.id}: the id is used twice")
        seen.add(m.id)
        path = root / m.where
        if not path.is_file():
            found.append(f"{m.id}: {m.where} does not exist")
            continue
        text = path.read_text()
        n = occurrences(text, m.old)
        if n != 1:
            found.append(f"{m.id}: its snippet occurs {n} times in {m.where} (must be exactly once): {m.old!r}")
        if m.new == m.old:
            found.append(f"{m.id}: new is old (nothing planted)")
        elif n == 1 and m.where.endswith(".py"):
            try:
                compile(text.replace(m.old, m.new), m.where, "exec")
            except SyntaxError as err:
                found.append(f"{m.id}: the planted file does not compile ({err}): a syntax error is no realistic bug")
        if not m.tests:
            found.append(f"{m.id}: no tests")
        for test in m.tests:
            if not (root / file_of_test(test)).exists():
                found.append(f"{m.id}: test {test} does not exist")
    return found


def union(tests) -> list[str]:
    """The tests in order, each once; a node id whose file is there whole is dropped."""
    out = list(dict.fromkeys(tests))
    files = {t for t in out if "::" not in t}
    return [t for t in out if "::" not in t or file_of_test(t) not in files]


# -- copies and child processes -----------------------------------------------------------------------------------
STOP = threading.Event()
_ACTIVE: dict[int, subprocess.Popen] = {}
_LOCK = threading.Lock()


def tracked_files(root: Path = ROOT) -> list[str]:
    """The tracked files as they are in the working tree (a tracked file deleted there is left out)."""
    out = subprocess.run(["git", "ls-files", "-z"], cwd=root, capture_output=True, check=True).stdout
    names = [n for n in out.decode().split("\0") if n]
    return [n for n in names if (root / n).is_file() or (root / n).is_symlink()]


def make_copy(dest: Path, files: list[str], root: Path = ROOT) -> Path:
    for name in files:
        target = dest / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(root / name, target, follow_symlinks=False)
    return dest


def plant(copy: Path, m: Mutation) -> None:
    """Apply ``m`` in ``copy``; refuses loudly when its snippet is not there exactly once."""
    path = copy / m.where
    text = path.read_text()
    n = occurrences(text, m.old)
    if n != 1:
        raise SystemExit(f"error: {m.id}: its snippet occurs {n} times in {m.where} (must be exactly once)")
    path.write_text(text.replace(m.old, m.new))


def child_env(copy: Path) -> dict:
    return dict(os.environ, PYTHONPATH=str(copy))


def kill_group(proc: subprocess.Popen) -> None:
    """End the process group of ``proc`` (started with ``start_new_session``: its group is its own pid)."""
    for sig, grace in ((signal.SIGTERM, 10.0), (signal.SIGKILL, 10.0)):
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            return
        try:
            proc.wait(timeout=grace)
            return
        except subprocess.TimeoutExpired:
            continue


def kill_all() -> None:
    with _LOCK:
        procs = list(_ACTIVE.values())
    for proc in procs:
        kill_group(proc)


def run_tests(copy: Path, tests: list[str], log: Path, timeout: float, workers: int | None) -> tuple[int | None, str]:
    """``python -m pytest`` on ``tests`` in ``copy``; returns ``(exit code or None on timeout, output)``."""
    cmd = [sys.executable, *PYTEST, *(["-n", str(workers)] if workers is not None else []), *tests]
    with open(log, "wb") as out:
        with _LOCK:  # after an interrupt (STOP set, then every registered run killed) nothing new starts
            if STOP.is_set():
                return None, ""
            proc = subprocess.Popen(
                cmd, cwd=copy, env=child_env(copy), stdout=out, stderr=subprocess.STDOUT, start_new_session=True
            )
            _ACTIVE[proc.pid] = proc
        try:
            rc: int | None = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            kill_group(proc)
            rc = None
        except KeyboardInterrupt:  # the main thread's own run (the baseline): ended before its copy is removed
            kill_group(proc)
            raise
        finally:
            with _LOCK:
                _ACTIVE.pop(proc.pid, None)
    return rc, log.read_text(errors="replace")


def check_import(copy: Path) -> str:
    """Assert that a child process with ``PYTHONPATH=<copy>`` imports the copy's ``pipeline`` (not the editable
    install's tree); returns where it came from. Run beside the copy, not in it, so that PYTHONPATH alone decides
    (pytest, run in the copy, has it on its path twice over)."""
    proc = subprocess.run(
        [sys.executable, "-c", "import pipeline; print(pipeline.__file__)"],
        cwd=copy.parent,
        env=child_env(copy),
        capture_output=True,
        text=True,
    )
    where = proc.stdout.strip()
    if proc.returncode != 0 or not where or not Path(where).resolve().is_relative_to(copy.resolve()):
        raise SystemExit(
            f"error: with PYTHONPATH={copy} the tests would import pipeline from {where or '?'} "
            f"(not the copy): every result would be meaningless\n{proc.stderr[-2000:]}"
        )
    return where


# -- one mutation --------------------------------------------------------------------------------------------------
@dataclass
class Result:
    mutation: Mutation
    result: str  # caught, survived, error, timeout, interrupted
    seconds: float
    rc: int | None = None
    by: str = ""  # the first failing test
    tail: str = ""


def first_failure(output: str) -> str:
    """The node id of the first failing test in pytest's short summary (its ids may hold spaces)."""
    found = re.search(r"^(?:FAILED|ERROR) (.+?)(?: - .*)?$", output, re.M)
    return found.group(1) if found else ""


def classify(rc: int | None, output: str = "") -> str:
    if rc is None:
        return "timeout"
    if rc == 0:
        return "survived"
    if rc == 1 and not re.search(r"errors? during collection", output):
        return "caught"
    return "error"  # 2-5: the harness's (collection, usage, no tests); a signal or another code: not a verdict


def run_one(m: Mutation, snapshot: Path, files: list[str], timeout: float, workers: int | None) -> Result:
    if STOP.is_set():
        return Result(m, "interrupted", 0.0)
    work = Path(tempfile.mkdtemp(prefix=f"planted-{m.id}-"))
    try:
        copy = make_copy(work / "tree", files, snapshot)
        plant(copy, m)
        start = time.monotonic()
        rc, output = run_tests(copy, list(m.tests), work / "pytest.log", timeout, workers)
        seconds = time.monotonic() - start
        result = "interrupted" if STOP.is_set() else classify(rc, output)
        tail = "\n".join(output.strip().splitlines()[-25:])
        by = first_failure(output) if result == "caught" else ""
        if by and re.search(r"Failed: Timeout|\+{3,} Timeout \+{3,}", output):
            by += " (its pytest-timeout: a hang, said so)"
        return Result(m, result, seconds, rc, by, tail)
    finally:
        shutil.rmtree(work, ignore_errors=True)


# -- the report -----------------------------------------------------------------------------------------------------
def cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def result_cell(r: Result) -> str:
    if r.result == "caught":
        return f"caught by `{r.by}`" if r.by else "caught"
    if r.result == "survived":
        return "**SURVIVED**"
    if r.result == "error":
        why = f"killed by signal {-r.rc}" if r.rc is not None and r.rc < 0 else HARNESS_ERRORS.get(r.rc or 0, "?")
        return f"error (exit {r.rc}: {why}; not a test verdict)"
    if r.result == "timeout":
        return f"timeout (> {r.seconds:.0f} s)"
    return r.result


def headline(results: list[Result]) -> str:
    n = len(results)
    count = {k: sum(r.result == k for r in results) for k in ("caught", "survived", "error", "timeout", "interrupted")}
    pct = 100.0 * count["caught"] / n if n else 0.0
    line = (
        f"{n} mutations: {count['caught']} caught ({pct:.0f}%), {count['survived']} survived, {count['error']} errors"
    )
    if count["timeout"]:
        line += f", {count['timeout']} timed out"
    if count["interrupted"]:
        line += f", {count['interrupted']} interrupted"
    return line


def table(results: list[Result]) -> list[str]:
    lines = ["| id | where | planted bug | tests | result | seconds |", "|---|---|---|---|---|---|"]
    for r in results:
        m = r.mutation
        tests = "<br>".join(f"`{t}`" for t in m.tests)
        lines.append(f"| {m.id} | `{m.where}` | {cell(m.what)} | {tests} | {cell(result_cell(r))} | {r.seconds:.1f} |")
    return lines


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def commit() -> str:
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()

    dirty = git("status", "--porcelain", "--untracked-files=no")
    untracked = untracked_files()
    return (
        git("rev-parse", "--short", "HEAD")
        + (" with uncommitted changes (copied as they are)" if dirty else "")
        + (f"; {len(untracked)} untracked files not copied" if untracked else "")
    )


def untracked_files() -> list[str]:
    """Files git neither tracks nor ignores: not in the copies (a tracked file importing one fails there)."""
    out = subprocess.run(
        ["git", "ls-files", "--others", "--exclude-standard"], cwd=ROOT, capture_output=True, text=True
    )
    return out.stdout.splitlines()


def report(results: list[Result], command: str, baseline: str) -> str:
    lines = [
        "# Planted bugs: what the test suite catches",
        "",
        "Written by `benchmarks/planted_bugs.py`: each row is one realistic bug planted in a copy of the tracked tree,",
        "then the tests covering its area run there (`pytest -x -m 'not slow'`). Caught: a test failed (exit 1);",
        "survived: every test passed. Errors (exit 2-5) and timeouts are the harness's, not counted as caught; the",
        "percentage is caught / all mutations.",
        "",
        f"**{headline(results)}**",
        "",
        f"- command: `{command}`",
        f"- date: {datetime.datetime.now().astimezone().strftime('%Y-%m-%d %H:%M %Z')}",
        f"- machine: {platform.platform()}, {cpu_name()}, {os.cpu_count()} CPUs; Python {platform.python_version()}",
        f"- tree: {commit()}",
        f"- baseline: {baseline}",
        "",
        *table(results),
    ]
    survivors = [r for r in results if r.result == "survived"]
    if survivors:
        lines += ["", "## Survivors", ""]
        for r in survivors:
            why = r.mutation.note or "not explained yet (give its record a `note`)"
            lines.append(f"- **{r.mutation.id}** ({r.mutation.what}): {why}")
    others = [r for r in results if r.result in ("error", "timeout")]
    if others:
        lines += ["", "## Errors and timeouts (the harness's: not counted as caught)", ""]
        for r in others:
            lines += [f"### {r.mutation.id}: {result_cell(r)}", "", "```", r.tail, "```", ""]
    return "\n".join(lines).rstrip() + "\n"


def list_mutations(mutations: list[Mutation]) -> str:
    lines = []
    for m in mutations:
        lines.append(f"{m.id}  ({m.where})\n    {m.what}\n    tests: {' '.join(m.tests)}")
    return "\n".join(lines) + f"\n{len(mutations)} mutations"


# -- main ------------------------------------------------------------------------------------------------------------
def run_baseline(snapshot: Path, files: list[str], tests: list[str], timeout: float, workers: int | None) -> str:
    work = Path(tempfile.mkdtemp(prefix="planted-baseline-"))
    try:
        copy = make_copy(work / "tree", files, snapshot)
        print(f"baseline: {len(tests)} test files on the unmutated copy ...", flush=True)
        start = time.monotonic()
        rc, output = run_tests(copy, tests, work / "pytest.log", timeout, workers)
        seconds = time.monotonic() - start
        if STOP.is_set():
            raise KeyboardInterrupt
        if rc != 0:
            tail = "\n".join(output.strip().splitlines()[-40:])
            why = "timed out" if rc is None else f"exit {rc}"
            raise SystemExit(f"error: the baseline fails ({why}): every 'caught' would be meaningless\n{tail}")
        summary = output.strip().splitlines()[-1] if output.strip() else ""
        print(f"baseline passed in {seconds:.0f} s: {summary}", flush=True)
        return f"the union of the tests passed on the unmutated copy in {seconds:.0f} s ({summary.strip('= ')})"
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="print the mutations and exit")
    parser.add_argument("--check", action="store_true", help="check every snippet occurs exactly once; no tests run")
    parser.add_argument("--only", nargs="+", metavar="ID", help="run these mutations only")
    parser.add_argument("--jobs", type=int, default=1, help="mutations run at a time (default 1)")
    parser.add_argument("--workers", type=int, default=None, help="pytest -n for each run (default: the project's)")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per mutation's tests (default 900)")
    parser.add_argument("--baseline-timeout", type=float, default=3600.0, help="seconds for the baseline")
    parser.add_argument("--skip-baseline", action="store_true", help="do not run the unmutated baseline first")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"markdown table (default {DEFAULT_OUT})")
    args = parser.parse_args(argv)
    if args.jobs < 1 or (args.workers is not None and args.workers < 0) or args.timeout <= 0:
        parser.error("--jobs must be >= 1, --workers >= 0 and --timeout > 0")

    mutations = MUTATIONS
    if args.only:
        known = {m.id for m in MUTATIONS}
        unknown = [i for i in args.only if i not in known]
        if unknown:
            parser.error(f"unknown mutation ids: {' '.join(unknown)} (see --list)")
        mutations = [m for m in MUTATIONS if m.id in set(args.only)]
    if args.list:
        print(list_mutations(mutations))
        return 0
    found = problems(mutations)
    if found:
        print("error: the mutation list does not fit the tree (the code moved under it):", file=sys.stderr)
        print("\n".join(f"  {p}" for p in found), file=sys.stderr)
        return 1
    if args.check:
        print(f"{len(mutations)} mutations: each snippet found once, each planted file compiles, each test exists")
        return 0

    command = shlex.join(["python", "benchmarks/planted_bugs.py", *(sys.argv[1:] if argv is None else argv)])
    files = tracked_files()
    untracked = untracked_files()
    if untracked:
        print(f"warning: {len(untracked)} untracked files are not copied: {' '.join(untracked[:8])}", file=sys.stderr)
    results: list[Result] = []
    # one snapshot of the tree, taken now: every copy is made from it, so edits during a long run change nothing
    snapshot = make_copy(Path(tempfile.mkdtemp(prefix="planted-snapshot-")) / "tree", files)
    try:
        found = problems(mutations, snapshot)
        if found:
            print("error: the mutation list does not fit the snapshot (the tree changed):", file=sys.stderr)
            print("\n".join(f"  {p}" for p in found), file=sys.stderr)
            return 1
        print(f"pipeline imported from the copy: {check_import(snapshot)}", flush=True)
        if args.skip_baseline:
            baseline = "skipped (--skip-baseline)"
        else:
            tests = union(t for m in mutations for t in m.tests)
            baseline = run_baseline(snapshot, files, tests, args.baseline_timeout, args.workers)
        with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futures = {pool.submit(run_one, m, snapshot, files, args.timeout, args.workers): m for m in mutations}
            pending = set(futures)
            try:
                while pending:
                    done, pending = concurrent.futures.wait(pending, timeout=1.0)
                    for future in done:
                        r = future.result()
                        results.append(r)
                        print(
                            f"[{len(results)}/{len(mutations)}] {r.mutation.id}: {result_cell(r)} ({r.seconds:.0f} s)"
                        )
                        if r.result in ("error", "timeout"):
                            print("    " + r.tail.replace("\n", "\n    "))
                        sys.stdout.flush()
            except BaseException:  # Ctrl-C, or a run that refused its snippet: stop the others before the pool waits
                STOP.set()  # no new run starts; the running ones are killed; the pool then waits for their cleanup
                kill_all()
                for future in pending:
                    future.cancel()
                raise
    except KeyboardInterrupt:
        STOP.set()
        kill_all()
        print("\ninterrupted: the child test runs were stopped and their copies removed", file=sys.stderr)
        return 130
    finally:
        shutil.rmtree(snapshot.parent, ignore_errors=True)
    order = {m.id: k for k, m in enumerate(mutations)}
    results.sort(key=lambda r: order[r.mutation.id])
    text = report(results, command, baseline)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print()
    print(text)
    print(f"written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
