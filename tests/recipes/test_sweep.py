import csv
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid

import pytest

from pipeline.run.errors import ConfigError
from tests.conftest import ROOT, load_recipe, processes_with_token, read_json, run_recipe

pytest.importorskip("ray", reason='the sweep needs pip install -e ".[sweep]"')


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_quick_coursework_sweep_on_cartpole_v0_on_local_ray(tmp_path):
    token = uuid.uuid4().hex
    out = tmp_path / "sweep"
    run_recipe(
        "a2c_sweep",
        "--preset",
        "coursework",
        "--env-id",
        "CartPole-v0",
        "--quick",
        "--grid",
        '{"lr": [0.003, 0.004]}',
        "--test-episodes",
        "10",
        "--out",
        str(out),
        env_extra={"PIPELINE_TEST_TOKEN": token},
    )
    results = rows(out / "results.csv")
    assert len(results) == 2 and {r["lr"] for r in results} == {"0.003", "0.004"}
    for r in results:
        trial = out / "trials" / os.path.basename(r["trial_dir"])
        assert (trial / "checkpoint.pt").exists() and (trial / "tb").is_dir()
        assert float(r["test_mean"]) == read_json(trial / "summary.json")["test"]["mean"]
        stored = read_json(trial / "config.json")["config"]  # the report's A2C, its budget in vector steps
        assert (stored["env_id"], stored["preset"], stored["optimizer"], stored["vector_steps"]) == (
            "CartPole-v0",
            "coursework",
            "adam",
            500,
        )
        assert read_json(trial / "summary.json")["frames"] == 500 * 6
    best = read_json(out / "best_config.json")
    assert best["command"].startswith("python recipes/a2c_cartpole.py --preset=coursework --env-id=CartPole-v0")
    assert "--vector-steps=500" in best["command"] and best["report_rule"]["hypers"]["lr"] == 0.004  # its sort
    summary = read_json(out / "summary.json")
    assert summary["env_id"] == "CartPole-v0" and len(summary["best_by_report_rule"]["trial_dirs"]) == 1
    text = (out / "results.md").read_text()
    assert "selection rule" in text and "coursework report's selection (its Fig 5 sort)" in text
    assert (out / "metrics_vs_lr.png").exists() and (out / "best_learning_curves.png").exists()
    time.sleep(1)
    assert processes_with_token(token) == set(), "Ray processes left behind"
    # Task 4 reads a sweep only for its own env: this one is refused as the CartPole-v1 sweep, in one line
    proc = run_recipe(
        "cross_eval", "--v0-sweep", str(out), "--v1-sweep", str(out), "--out", str(tmp_path / "x"), check=False
    )
    assert proc.returncode == 2 and "is a sweep on CartPole-v0, not CartPole-v1" in proc.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_task4_from_two_sweeps(tmp_path):
    """The coursework report's Task 4 as it did it: a sweep on each env, each sweep's model by the same rule."""
    sweeps = {}
    for env_id in ("CartPole-v0", "CartPole-v1"):
        sweeps[env_id] = tmp_path / env_id
        run_recipe(
            "a2c_sweep",
            "--preset",
            "coursework",
            "--env-id",
            env_id,
            "--quick",
            "--grid",
            '{"lr": [0.003]}',
            "--test-episodes",
            "5",
            "--out",
            str(sweeps[env_id]),
            in_process=False,
        )
    out = tmp_path / "cross"
    proc = run_recipe(
        "cross_eval",
        "--v0-sweep",
        str(sweeps["CartPole-v0"]),
        "--v1-sweep",
        str(sweeps["CartPole-v1"]),
        "--plays",
        "10",
        "--out",
        str(out),
    )
    s = read_json(out / "summary.json")
    assert {str(p) for p in s["runs"]["CartPole-v0"]} == set(
        read_json(sweeps["CartPole-v0"] / "summary.json")["best_by_report_rule"]["trial_dirs"]
    )
    assert len(s["matrix"]) == 4 and all(m["std"] ** 2 == pytest.approx(m["var"]) for m in s["matrix"])
    assert "75.21)" in proc.stdout and "std (its variance)" in proc.stdout


@pytest.mark.slow
def test_interrupted_sweep_resumes_without_rerunning(tmp_path):
    token = uuid.uuid4().hex
    out = tmp_path / "sweep"
    args = [
        sys.executable,
        str(ROOT / "recipes" / "a2c_sweep.py"),
        "--quick",
        "--test-episodes",
        "10",
        "--cpus",
        "1",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(
        args,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ, PYTHONWARNINGS="ignore", PIPELINE_TEST_TOKEN=token),
    )
    deadline = time.time() + 300
    done = lambda: list((out / "trials").glob("*/summary.json")) if (out / "trials").exists() else []  # noqa: E731
    while not done() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    first = done()
    assert first, proc.communicate()[1][-2000:]
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    stamp = {p: p.stat().st_mtime for p in first}
    run_recipe("a2c_sweep", "--resume", str(out), env_extra={"PIPELINE_TEST_TOKEN": token})
    results = rows(out / "results.csv")
    assert sorted(r["lr"] for r in results) == ["0.002", "0.003", "0.004"]  # every trial, once
    assert all(p.stat().st_mtime == m for p, m in stamp.items()), "a finished trial was run again"
    time.sleep(1)
    for pid in processes_with_token(token):  # never leave this test's Ray behind, even if the interrupt did
        os.kill(pid, signal.SIGKILL)


@pytest.mark.slow
def test_quick_sweep_on_a_ray_cluster_started_with_ray_start(tmp_path):
    """The README's cluster path: ``ray start --head`` with token authentication (``RAY_AUTH_MODE=token``, the
    token in a file of mode 600 that ``RAY_AUTH_TOKEN_PATH`` names; in the foreground with ``--block``, so the test
    stops exactly the head it started, by its pid, never by name), a driver without the token refused, the
    sweep with ``--address`` and the token, then the head's own shutdown, which ends every Ray process it started."""
    import secrets
    import socket
    import tempfile

    token = uuid.uuid4().hex
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    temp_dir = tempfile.mkdtemp(prefix="rt", dir="/tmp")  # Ray's socket paths must stay short
    token_file = tmp_path / "ray_auth_token"
    token_file.touch(mode=0o600)
    token_file.write_text(secrets.token_hex(32))  # what `ray get-auth-token --generate` makes: 256 random bits
    # RAY_AUTH_TOKEN (empty: unset) would take precedence over the file
    auth = {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": "", "RAY_AUTH_TOKEN_PATH": str(token_file)}
    env = dict(os.environ, PYTHONWARNINGS="ignore", PIPELINE_TEST_TOKEN=token, RAY_USAGE_STATS_ENABLED="0", **auth)
    ray_cli = os.path.join(os.path.dirname(sys.executable), "ray")
    head = subprocess.Popen(
        [
            ray_cli,
            "start",
            "--head",
            "--block",
            f"--port={port}",
            "--num-cpus=2",
            "--include-dashboard=false",
            f"--temp-dir={temp_dir}",
            "--disable-usage-stats",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        cwd=ROOT,
    )
    try:
        out = tmp_path / "sweep"
        address = f"127.0.0.1:{port}"
        connect = [sys.executable, "-c", f"import ray; ray.init(address={address!r}); ray.shutdown()"]
        deadline = time.time() + 120
        while True:  # the head is ready once a driver can connect to it
            probe = subprocess.run(connect, capture_output=True, text=True, env=env)
            if probe.returncode == 0 or time.time() > deadline or head.poll() is not None:
                break
            time.sleep(2)
        assert probe.returncode == 0, probe.stderr[-2000:]
        for wrong in ({"RAY_AUTH_TOKEN": secrets.token_hex(32)}, {"RAY_AUTH_MODE": "disabled"}):
            refused = subprocess.run(connect, capture_output=True, text=True, env={**env, **wrong}, timeout=120)
            assert refused.returncode != 0 and "AuthenticationError" in refused.stderr, (wrong, refused.stderr[-2000:])
        run_recipe(
            "a2c_sweep",
            "--quick",
            "--test-episodes",
            "10",
            "--address",
            address,
            "--out",
            str(out),
            env_extra={"PIPELINE_TEST_TOKEN": token, **auth},
        )
        assert len(rows(out / "results.csv")) == 3
        assert read_json(out / "summary.json")["trials"] == 3
    finally:
        head.send_signal(signal.SIGTERM)  # ray start --block: stops the processes it started, then exits
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            head.kill()
    time.sleep(2)
    left = processes_with_token(token)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    shutil.rmtree(temp_dir, ignore_errors=True)  # the head's session logs and sockets
    assert left == set(), "Ray processes left behind by the head"


def test_the_preset_sets_the_grid_budgets_before_parsing():
    load_recipe("a2c_sweep")
    sweep = sys.modules["_recipe_a2c_sweep"]
    assert sweep.defaults(["--preset", "coursework"]).episodes == (50_000, 100_000)  # vector steps, the report's
    assert sweep.defaults([]).episodes == sweep.defaults(["--preset=project"]).episodes == (1000, 2000)
    assert sweep.config_for("coursework", lr=(0.002,)).lr == (0.002,)
    with pytest.raises(ConfigError, match="--preset must be one of"):
        sweep.config_for("atari")
