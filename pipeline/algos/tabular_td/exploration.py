"""What exploring costs a tabular run, exactly: the figures of its epsilon-greedy policy (at the final and the
mean epsilon) and of the uniform random walk, beside the greedy policy's (the coursework presets print them)."""

from __future__ import annotations

import math

import torch

from pipeline.algos.tabular_td.config import Config
from pipeline.algos.tabular_td.presets import REPORT_FIGURES
from pipeline.algos.tabular_td.task import Task
from pipeline.modules.exploration import epsilon_at
from pipeline.tabular.dp import expected_steps
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.scoring import Optimum, episode_statistics, policy_value

UNDISCOUNTED = 1.0 - 1e-9  # the gamma (policy evaluation needs one below 1) of an episode's expected total reward


def epsilon_greedy(policy: torch.Tensor, eps: float, num_actions: int) -> torch.Tensor:
    """``[S, A]`` action probabilities: a uniform action with probability ``eps``, else ``policy``'s."""
    pi = torch.full((len(policy), num_actions), eps / num_actions, dtype=torch.float64)
    pi[torch.arange(len(policy)), policy] += 1.0 - eps
    return pi


def one_action_mdp(mdp: FiniteMDP, pi: torch.Tensor) -> FiniteMDP:
    """The chain of the stochastic policy ``pi [S, A]`` as an MDP with one action (whose outcomes are the
    ``A * K`` pairs of action and outcome), so that the exact capped-episode figures apply to it."""
    S, A, K = mdp.next.shape

    def flat(t):
        return t.reshape(S, 1, A * K)

    return FiniteMDP(
        flat(mdp.next),
        flat(pi[:, :, None] * mdp.prob),
        flat(mdp.reward),
        flat(mdp.done),
        flat(mdp.success),
        mdp.starts,
        mdp.start_prob,
        mdp.max_steps,
        name=f"{mdp.name} (one policy)",
    )


def policy_figures(mdp: FiniteMDP, pi: torch.Tensor) -> dict:
    """Exact figures of the stochastic policy ``pi``'s episodes from the start: with no cap (the coursework
    report's episodes) the expected steps and total reward (None where some reachable state takes over 1e9
    steps); within the env's cap (our training's) the success and the expected length."""
    steps = expected_steps(mdp.dp_model, pi)
    mean_steps = float((steps[mdp.starts] * mdp.start_prob).sum())
    finite = math.isfinite(mean_steps)
    total = policy_value(mdp, pi, UNDISCOUNTED) if finite else None
    success, length = episode_statistics(one_action_mdp(mdp, pi), torch.zeros(mdp.num_states, dtype=torch.long))
    return {"steps": mean_steps if finite else None, "reward": total, "capped_success": success, "capped_steps": length}


def exploration_of(cfg: Config, task: Task, opt: Optimum, greedy: torch.Tensor, episodes: int) -> dict:
    """For the coursework presets, what the exploration costs per episode, exactly: epsilon at the end of the
    budget and on average over it, and the episodes of the epsilon-greedy policies around the fewest-steps
    policy and around our learned table, and of the uniform random walk (:func:`policy_figures`)."""
    if cfg.preset not in REPORT_FIGURES or task.layout is None:
        return {}
    mdp, A = task.mdp, task.mdp.num_actions
    assert cfg.eps_init is not None  # resolved
    schedule = ("exponential", cfg.eps_init, cfg.eps_end, cfg.eps_decay)
    final = epsilon_at(episodes, *schedule)
    mean = sum(epsilon_at(k, *schedule) for k in range(episodes)) / episodes
    return {
        "exploration": {
            "final_epsilon": final,
            "mean_epsilon": mean,
            "fewest_at_final_epsilon": policy_figures(mdp, epsilon_greedy(opt.fewest_policy, final, A)),
            "fewest_at_mean_epsilon": policy_figures(mdp, epsilon_greedy(opt.fewest_policy, mean, A)),
            "learned_at_final_epsilon": policy_figures(mdp, epsilon_greedy(greedy, final, A)),
            "random": policy_figures(mdp, torch.full((mdp.num_states, A), 1.0 / A, dtype=torch.float64)),
        }
    }
