"""The checks of ``recipes/check_setup.py``: each piece of the pipeline (env specs, seeding, the torch backend
against gymnasium, returns, policies, evaluation, the finiteness check) and the lecture's experiments 02-08 run
as their recipes, each a function that returns what it saw or raises; and the report of their results."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.data import Categorical
from torchrl.envs.utils import check_env_specs

from pipeline.analysis.evaluation import evaluate
from pipeline.analysis.returns import discounted_returns
from pipeline.envs import make_env
from pipeline.envs.batched import BatchedPhysicsEnv
from pipeline.modules.exploration import epsilon_greedy
from pipeline.modules.policies import cartpole_policy, random_policy
from pipeline.run.rundir import write_json


def require(condition, what) -> None:
    """A check's condition (not an ``assert``, which ``python -O`` would skip)."""
    if not condition:
        raise AssertionError(str(what))


def _rollout_obs(env_id, seed, backend, steps=50):
    env = make_env(env_id, seed=seed, backend=backend)
    td = env.rollout(steps, random_policy(int(env.action_spec.n), seed), break_when_any_done=False)
    env.close()
    return td["observation"]


@dataclass(frozen=True)
class Setup:
    """What the checks are run on."""

    env_id: str
    seed: int

    @property
    def cartpole(self) -> bool:
        return self.env_id.startswith("CartPole")

    @property
    def backends(self) -> tuple[str, ...]:
        return ("torch", "gym") if self.cartpole else ("gym",)


def env_specs(s: Setup) -> str:
    for b in s.backends:
        for n in (1, 4):
            env = make_env(s.env_id, num_envs=n, seed=s.seed, backend=b)
            check_env_specs(env)
            env.close()
    return f"check_env_specs passes for backends {s.backends}, 1 and 4 envs"


def spaces(s: Setup) -> str:
    env = make_env(s.env_id, seed=s.seed)
    obs_shape, n = tuple(env.observation_spec["observation"].shape), int(env.action_spec.n)
    env.close()
    require(isinstance(env.action_spec, Categorical), env.action_spec)
    if s.cartpole:
        require(obs_shape == (4,) and n == 2, (obs_shape, n))
    return f"observation {obs_shape}, {n} discrete actions"


def reset_step(s: Setup) -> str:
    env = make_env(s.env_id, seed=s.seed)
    td = env.reset()
    require("observation" in td.keys(), '"observation" in td.keys()')
    td["action"] = env.action_spec.rand()
    out = env.step(td)["next"]
    for key in ("observation", "reward", "done", "terminated", "truncated", "step_count", "episode_reward"):
        require(key in out.keys(), key)
    env.close()
    return "reset() gives observation; step() gives reward, done, terminated, truncated"


def seeding(s: Setup) -> str:
    for b in s.backends:
        a, again, other = (_rollout_obs(s.env_id, seed, b) for seed in (s.seed, s.seed, s.seed + 1))
        require(torch.equal(a, again), "same seed, different rollouts")
        require(not torch.equal(a, other), "different seeds, same rollout")
    return "same seed -> identical rollouts; another seed -> a different one"


def backends_agree(s: Setup) -> str:
    if not s.cartpole:
        return "skipped (the check plays a CartPole heuristic)"
    policy = epsilon_greedy(cartpole_policy("angle_velocity"), Categorical(2), 0.2)
    res = {b: evaluate(s.env_id, policy, 20, s.seed, backend=b)["returns"] for b in s.backends}
    require(torch.equal(res["torch"], res["gym"]), res)
    return f"torch CartPole == gymnasium on 20 seeded epsilon-greedy episodes (mean {res['torch'].mean():.1f})"


def returns(s: Setup) -> str:
    r, d = torch.ones(5), torch.tensor([0, 0, 0, 0, 1]).bool()
    g09, g099 = (discounted_returns(r, d, g)[0].item() for g in (0.9, 0.99))
    require(math.isclose(g09, 4.0951, abs_tol=1e-4) and math.isclose(g099, 4.90099, abs_tol=1e-4), (g09, g099))
    return f"G_0 = {g09:.3f} (gamma 0.9), {g099:.3f} (gamma 0.99)"


def policy_shapes(s: Setup) -> str:
    if not s.cartpole:
        return "skipped (CartPole heuristics)"
    policy = cartpole_policy("angle_velocity")
    for shape in ((), (7,), (3, 5)):
        td = TensorDict(observation=torch.randn(*shape, 4), batch_size=shape)
        require(policy(td)["action"].shape == shape, 'policy(td)["action"].shape == shape')
    return "heuristic actions have the batch shape for [], [N], [N, T]"


def exploration(s: Setup) -> str:
    spec = Categorical(2)
    explorer = epsilon_greedy(cartpole_policy("angle"), spec, 0.2) if s.cartpole else None
    if explorer is None:
        return "skipped"
    td = TensorDict(observation=torch.tensor([0.0, 0.0, 1.0, 0.0]).expand(20000, 4), batch_size=[20000])
    rate = (explorer(td)["action"] == 0).float().mean().item()  # eps/2 flips to 0
    require(abs(rate - 0.1) < 0.01, rate)
    return f"eps=0.2 changes the action {rate:.3f} of the time (expected 0.100)"


def evaluation(s: Setup) -> str:
    policy = cartpole_policy("angle") if s.cartpole else random_policy(3, s.seed)
    a = evaluate(s.env_id, policy, 10, s.seed)
    b = evaluate(s.env_id, policy, 10, s.seed)
    require(torch.equal(a["returns"], b["returns"]), 'torch.equal(a["returns"], b["returns"])')
    return f"evaluate is paired and repeatable (mean {a['returns'].mean():.1f})"


def finite_check(s: Setup) -> str:
    env = make_env(s.env_id, seed=s.seed)
    if isinstance(env, BatchedPhysicsEnv):  # the torch envs refuse a non-finite state themselves
        env.set_state(torch.full((1, env.state_dim), float("nan")))
        return "unreachable"
    td = env.reset()
    td["action"] = env.action_spec.zero()
    env.transform[-1](
        TensorDict(
            observation=torch.full_like(td["observation"], float("nan")), step_count=torch.ones(1, dtype=torch.int64)
        )
    )
    return "unreachable"


def finite(s: Setup) -> str:
    try:
        finite_check(s)
    except ValueError as err:
        require(s.env_id in str(err) and "step" in str(err), 'env_id in str(err) and "step" in str(err)')
        return f"NaN observation refused: {str(err)[:60]}..."
    raise AssertionError("NaN observation was not refused")


def _experiment(out, name: str, argv: list[str]):
    """Run one lecture experiment's recipe as a command into ``out/name``; its summary and directory."""
    from pipeline.run.launch import run_command

    return run_command(
        name.split(":")[0],
        [*argv, "--out", str(out / name.replace(":", "_")), "--overwrite"],
        out / name.replace(":", "_"),
    ), out / name.replace(":", "_")


def experiment_checks(out) -> list:
    """exp02-exp08 as (name, check) pairs: each runs its recipe and checks the numbers and files it wrote."""
    from pipeline.run.logger import read_events

    def exp02():
        s, d = _experiment(out, "rl_basics", ["--episodes", "20"])
        require(
            len(s["returns"]) == 20
            and min(s["lengths"]) >= 1
            and s["terminated_fraction"] + s["truncated_fraction"] <= 1
            and 5 <= s["mean_return"] <= 100,
            "20 random episodes with returns of a random policy",
        )
        require((d / "episodes.json").exists() and (d / "returns_hist.png").exists(), "episodes.json and the histogram")
        return f"20 random episodes, mean return {s['mean_return']:.1f}; episodes.json, returns_hist.png"

    def exp03():
        s, d = _experiment(out, "returns_discounting", ["--episodes", "3"])
        five = s["lecture_five_ones"]
        require(abs(five["0.9"] - 4.095) < 5e-4 and abs(five["0.99"] - 4.901) < 5e-4, "the lecture's 4.095 and 4.901")
        require(max(s["recursion_max_error"].values()) < 1e-5 and (d / "returns_by_gamma.png").exists(), "recursion")
        return f"G_0 {five['0.9']:.3f} / {five['0.99']:.3f} (lecture 4.095 / 4.901), recursion exact"

    def exp04_07():
        s, d = _experiment(
            out, "policy_comparison:exp04", ["--preset", "exp04", "--episodes", "20", "--tags", "lecture"]
        )
        p = s["policies"]
        require(
            len(p) == 6 and p["angle_velocity"]["mean"] > p["egreedy_angle_velocity_0.4"]["mean"] > p["random"]["mean"],
            "heuristic > epsilon 0.4 > random",
        )
        tags = read_events(d)["scalars"]
        require(all(f"EpisodeReturn/{n}" in tags and f"MeanReturn/{n}" in tags for n in p), "the lecture's tags")
        return f"6 policies ranked heuristic > eps 0.4 > random; TensorBoard with the lecture's tags ({len(tags)})"

    def exp06():
        s, _ = _experiment(out, "policy_comparison:exp06", ["--preset", "exp06", "--episodes", "10"])
        require(set(s["policies"]) == {"random", "angle", "angle_velocity", "full_state", "tuned"}, "the heuristics")
        require(s["policies"]["tuned"]["mean"] > s["policies"]["random"]["mean"], "tuned beats random")
        return ", ".join(f"{n} {t['mean']:.0f}" for n, t in s["policies"].items())

    def exp08():
        s, d = _experiment(out, "sample_size", ["--pilot", "10"])
        curve = [p for _, p in s["power_curve"]]
        require(
            all(a <= b + 1e-9 for a, b in itertools.pairwise(curve)) and (d / "power_curve.png").exists(),
            "power curve",
        )
        return f"pilot d {s['pilot_d']:.2f}: {s['episodes_needed']} episodes per policy for 80% power"

    return [
        ("exp02 random-policy episodes", exp02),
        ("exp03 returns and discounting", exp03),
        ("exp04 + exp07 exploration, TensorBoard", exp04_07),
        ("exp06 heuristics", exp06),
        ("exp08 statistics and power", exp08),
    ]


CHECKS = [
    ("environment specs", env_specs),
    ("spaces", spaces),
    ("reset/step API", reset_step),
    ("seeding reproducibility", seeding),
    ("torch backend equals gymnasium", backends_agree),
    ("discounted returns", returns),
    ("policy batch shapes", policy_shapes),
    ("epsilon-greedy rate", exploration),
    ("paired evaluation", evaluation),
    ("finite-observation check", finite),
]


def report(results: list[dict], env_id: str, device: str, run_dir: Path) -> dict:
    """Write ``summary.json`` and print the verdict over ``results`` (one ``{"check", "passed", "detail"}`` each)."""
    passed = all(r["passed"] for r in results)
    summary = {"env_id": env_id, "passed": passed, "checks": results, "device": device}
    write_json(run_dir / "summary.json", summary)
    print("ALL TESTS PASSED" if passed else f"{sum(not r['passed'] for r in results)} CHECK(S) FAILED")
    return summary
