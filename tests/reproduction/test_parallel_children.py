"""The reproduction's child runs, cores at a time: every configuration on every seed, each run directory once."""

import threading
import time
from pathlib import Path
from types import SimpleNamespace

from pipeline.reproduction import children, runs


def test_children_run_at_once_in_order_and_a_directory_given_twice_runs_once(monkeypatch, tmp_path):
    started, lock, live, peak = [], threading.Lock(), [0], [0]

    def fake(name, cfg, resume=False):
        with lock:
            started.append(Path(cfg.out).name)
            live[0] += 1
            peak[0] = max(peak[0], live[0])
        time.sleep(0.05)
        with lock:
            live[0] -= 1
        return {"out": str(cfg.out)}

    monkeypatch.setattr(children, "run_recipe_child", fake)
    cfgs = [SimpleNamespace(out=tmp_path / n) for n in ("a", "b", "a", "c")]
    done = children.run_recipe_children("a2c_cartpole", cfgs, workers=2)
    assert [Path(d["out"]).name for d in done] == ["a", "b", "a", "c"]
    assert sorted(started) == ["a", "b", "c"] and peak[0] == 2


def test_config_runs_group_every_configuration_and_seed(monkeypatch, tmp_path):
    seen = []
    monkeypatch.setattr(runs, "run_recipe_children", lambda name, cfgs, resume, workers: seen.extend(cfgs))
    cfg = SimpleNamespace(smoke=False, device="cpu", cpus=2)
    rows = [("CartPole-v1", {"num_envs": 24, "lr": 0.003, "hidden": 128, "episodes": 100_000})] * 2
    rows.append(("CartPole-v0", {"num_envs": 12, "lr": 0.002, "hidden": 64, "episodes": 50_000}))
    groups = runs.config_runs(cfg, tmp_path, rows, [5, 6], resume=False)
    assert [len(g) for g in groups] == [2, 2, 2] and groups[0] == groups[1]  # the same configuration, one set of dirs
    assert groups[2][1].name == "CartPole-v0_e12_lr0.002_h64_s50000_seed6"
    last = seen[-1]
    assert (last.env_id, last.num_envs, last.hidden, last.vector_steps, last.early_stop, last.seed) == (
        "CartPole-v0", 12, (64,), 50_000, 0, 6
    )  # fmt: skip
