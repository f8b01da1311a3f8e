"""The same numbers on CPU and CUDA where they should be: the torch CartPole's physics, A2C's networks, GAE and
loss, the maze engine's TD update. Skipped without CUDA (the development machine has none: these have not run
there; ``benchmarks/bench_device.py`` measures the speed on a GPU)."""

from __future__ import annotations

import pytest
import torch
from torchrl.objectives import A2CLoss
from torchrl.objectives.value import GAE

from pipeline.algos import a2c
from pipeline.envs import make_env
from pipeline.tabular.engine import td_update

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
CUDA = torch.device("cuda")


def test_cartpole_steps_the_same_on_both_devices():
    cpu, gpu = make_env("CartPole-v1", num_envs=64, seed=3), make_env("CartPole-v1", num_envs=64, seed=3, device=CUDA)
    td_cpu, td_gpu = cpu.reset(), gpu.reset()
    torch.testing.assert_close(td_gpu["observation"].cpu(), td_cpu["observation"])  # the same reset draws
    actions = torch.randint(0, 2, (150, 64), generator=torch.Generator().manual_seed(0))
    for a in actions:
        td_cpu["action"], td_gpu["action"] = a, a.to(CUDA)
        td_cpu, root_cpu = cpu.step_and_maybe_reset(td_cpu)
        td_gpu, root_gpu = gpu.step_and_maybe_reset(td_gpu)
        # numpy's and CUDA's sin/cos may differ in the last bit: float32 observations within an ulp or so
        torch.testing.assert_close(td_gpu["next", "observation"].cpu(), td_cpu["next", "observation"])
        assert torch.equal(td_gpu["next", "done"].cpu(), td_cpu["next", "done"])
        td_cpu, td_gpu = root_cpu, root_gpu


def test_a2c_networks_advantage_and_loss_agree():
    env = make_env("CartPole-v1", num_envs=32, seed=0)
    cfg = a2c.Config(num_envs=32)
    actor, critic = a2c.make_models(env, cfg, torch.device("cpu"))
    data = env.rollout(20, actor, break_when_any_done=False)
    results = []
    for device in (torch.device("cpu"), CUDA):
        a, c = actor.to(device), critic.to(device)
        batch = data.to(device)
        with torch.no_grad():
            GAE(gamma=0.99, lmbda=1.0, value_network=c)(batch)
        losses = A2CLoss(a, c, entropy_coeff=0.0, critic_coeff=0.5)(batch)
        results.append({k: v.detach().cpu() for k, v in losses.items()} | {"advantage": batch["advantage"].cpu()})
    for key in results[0]:
        torch.testing.assert_close(results[1][key], results[0][key], rtol=1e-4, atol=1e-5)


def test_the_maze_engines_td_update_agrees():
    gen = torch.Generator().manual_seed(0)
    S, A, B = 50, 4, 100
    Q = torch.rand(S * A, generator=gen, dtype=torch.float64)
    pair = torch.randint(0, S * A, (B,), generator=gen)
    reward = torch.randn(B, generator=gen, dtype=torch.float64)
    nxt = torch.randint(0, S, (B,), generator=gen)
    terminated = torch.rand(B, generator=gen) < 0.1
    args = (0.99, A, torch.tensor(0.1, dtype=torch.float64))
    cpu = td_update(Q, pair, reward, nxt, terminated, *args)
    gpu = td_update(*(t.to(CUDA) for t in (Q, pair, reward, nxt, terminated)), args[0], args[1], args[2].to(CUDA))
    torch.testing.assert_close(gpu[0].cpu(), cpu[0])
    torch.testing.assert_close(gpu[1].cpu(), cpu[1])


def test_a_short_a2c_run_on_cuda_learns_as_one_on_cpu_does(tmp_path):
    from tests.conftest import load_recipe

    main = load_recipe("a2c_cartpole")[1]
    common = dict(frames=20_000, early_stop=0, eval_every=10_000, eval_episodes=5, test_episodes=10, progress=False)
    s_gpu = main(a2c.Config(**common, device="cuda", out=tmp_path / "gpu"))
    s_cpu = main(a2c.Config(**common, device="cpu", out=tmp_path / "cpu"))
    assert s_gpu["frames"] == s_cpu["frames"]
    # different random streams on the two devices: the same kind of learning, not the same numbers
    assert s_gpu["test"]["mean"] > 20 and s_cpu["test"]["mean"] > 20
