"""The lecture's claims about CartPole, epsilon-greedy and its own plan, as rows judged on
:func:`pipeline.reproduction.facts.fact_measurements` (no training: gymnasium's env, our exploration module, the
lecture's text; its sums of its own numbers are ``check`` entries, not counted)."""

from __future__ import annotations

from pipeline.reproduction.rows import Row, judge

V1 = "env/CartPole-v1"
GYM = "gymnasium's CartPole-v1, read from the env and a step from a set state"
SHARE = (
    "the share of 100,000 steps that keep the base policy's action under our epsilon-greedy (its 95% Wilson "
    "interval); the lecture's own formula gives 1 - eps + eps/|A| = {formula} on CartPole's 2 actions, since a "
    "random draw picks the best action half the time: its {text} counts those draws as exploration, so the text "
    "and its formula disagree"
)


def _exact(value: float, tol: float = 0.0) -> tuple:
    return (value - tol, value + tol)


ROWS = [
    Row("env-actions", "Action Spaces", "CartPole: {0,1}, Discrete(2)", 2, f"{V1}/actions", "exact", GYM, _exact(2)),
    Row("env-obs", "States vs Observations", "a 4-dimensional continuous observation, Box(4,)", 4, f"{V1}/obs_dim",
        "exact", GYM, _exact(4)),
    Row("env-left", "CartPole Environment Details", "0: push cart left; 1: push cart right", -1, f"{V1}/left", "exact",
        "the sign of the cart's velocity after action 0 from rest (-1: to the left)", _exact(-1)),
    Row("env-reward", "Rewards and Returns", "CartPole: r = +1 for each step the pole stays up", 1, f"{V1}/reward",
        "exact", GYM, _exact(1)),
    Row("env-angle", "CartPole Environment Details", "terminates at a pole angle > 12 degrees", 12,
        f"{V1}/angle_deg", "exact", GYM, _exact(12, 1e-6)),
    Row("env-position", "CartPole Environment Details", "terminates at a cart position > 2.4", 2.4,
        f"{V1}/x_threshold", "exact", GYM, _exact(2.4, 1e-9)),
    Row("env-limit", "The Episode Concept", "truncated at 500 steps", 500, f"{V1}/max_episode_steps", "exact", GYM,
        _exact(500)),
    Row("env-limit-truncates", "The Episode Concept", "the time limit truncates (it does not terminate)", 1,
        f"{V1}/limit_truncates", "exact", "a pole held upright for the whole limit ends truncated, not terminated",
        _exact(1)),
    Row("env-v0-limit", "Scaling to Other Environments", "CartPole-v0: a 200 step limit", 200,
        "env/CartPole-v0/max_episode_steps", "exact", "gymnasium's CartPole-v0", _exact(200)),
    Row("exp03-terms", "Understanding the Discount Factor", "G_0 = 1 + 0.9 + 0.81 + 0.729: the terms gamma^k", 0.729,
        "returns/0.9/term3", "check", "gamma^3 at gamma 0.9 (the earlier terms are its lower powers)",
        _exact(0.729, 5e-4)),
    Row("eps-share-0.1", "epsilon-Greedy Strategy", "epsilon = 0.1: 90% exploitation, 10% exploration", 0.9,
        "greedy/0.1", "within", SHARE.format(formula=0.95, text="90%")),
    Row("eps-share-0.01", "epsilon-Greedy Strategy", "epsilon = 0.01: 99% exploitation, 1% exploration", 0.99,
        "greedy/0.01", "within", SHARE.format(formula=0.995, text="99%")),
    Row("rand-uniform", "Understanding Random Policy Results", "each action has 50% probability", 0.5, "",
        "by_construction", "our random policy draws uniformly from Discrete(2) (pipeline.modules.policies)"),
    Row("overview-count", "Experiment Overview", "9 progressive experiments", 9, "overview/experiments", "check",
        "the experiments the overview lists, counted", _exact(9)),
    Row("overview-minutes", "Experiment Overview", "the next 70 minutes", 70, "overview/minutes", "check",
        "the minutes the overview gives its experiments (5 + 8 + 8 + 10 + 5 + 8 + 8 + 8 + 10), summed", _exact(70)),
]  # fmt: skip


def fact_claims(measured: dict[str, dict]) -> list[dict]:
    """Every row of :data:`ROWS` judged on ``measured``."""
    return [judge(row, measured.get(row.measure)) for row in ROWS]
