import multiprocessing
import os
import re
import signal
import socket
import sys
import time

import pytest
import torch

from pipeline.run.errors import ConfigError
from pipeline.run.rundir import LOCK, acquire_lock, prepare_run_dir, release_lock, write_json
from pipeline.run.runtime import library_versions, seed_everything, select_device


def test_refuses_existing_run_unless_overwrite(tmp_path):
    d = prepare_run_dir(tmp_path / "r", "x")
    write_json(d / "summary.json", {"a": 1})
    with pytest.raises(ConfigError, match="already holds a run"):
        prepare_run_dir(tmp_path / "r", "x")
    assert prepare_run_dir(tmp_path / "r", "x", overwrite=True) == d


def test_write_json_atomic_and_converts(tmp_path):
    write_json(tmp_path / "s.json", {"t": torch.tensor([1.0, 2.0]), "nan": float("nan")})
    assert (tmp_path / "s.json").read_text().count("null") == 1
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_seed_everything_and_device():
    seed_everything(3)
    a = torch.rand(3)
    seed_everything(3)
    assert torch.equal(a, torch.rand(3))
    with pytest.raises(ValueError, match="seed"):
        seed_everything(-1)
    assert select_device("cpu") == torch.device("cpu")
    assert select_device().type in ("cpu", "cuda", "mps")
    assert library_versions()["torch"].startswith("2.13.0")


def test_cli_parse_errors_are_one_line_and_help_still_prints(capsys):
    from dataclasses import dataclass

    import pytest

    from pipeline.run.cli import run_cli

    @dataclass(frozen=True)
    class Tiny:
        n: int = 1
        flag: bool = True

    ran = []
    for argv in (["--n", "abc"], ["--bogus", "1"], ["--flag", "maybe"]):
        with pytest.raises(SystemExit, match="^2$") as exit_info:
            run_cli(Tiny, ran.append, argv=argv)
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
    assert "--n" in err or "abc" in err or "maybe" in err
    assert not ran
    with pytest.raises(SystemExit, match="^0$") as exit_info:
        run_cli(Tiny, ran.append, argv=["--help"])
    assert exit_info.value.code == 0 and "--n" in capsys.readouterr().out
    run_cli(Tiny, ran.append, argv=["--n", "3", "--no-flag"])
    assert ran == [Tiny(n=3, flag=False)]


def test_run_files_keep_the_users_umask(tmp_path):
    import os

    from pipeline.run.rundir import write_json

    old = os.umask(0o027)
    try:
        write_json(tmp_path / "a.json", {"x": 1})
    finally:
        os.umask(old)
    assert (tmp_path / "a.json").stat().st_mode & 0o777 == 0o640


# The writer lock. Children are forked, so that each starts at once with this module already loaded.
flock_only = pytest.mark.skipif(sys.platform == "win32", reason="fork and flock")
_FORK = multiprocessing.get_context("fork") if sys.platform != "win32" else None


def _take(run_dir, go, done, results):
    """Wait for ``go``, try the lock, report, and hold what was won until ``done``."""
    go.wait()
    try:
        acquire_lock(run_dir)
        results.put(("won", os.getpid()))
    except ConfigError as err:
        results.put(("refused", str(err)))
    done.wait(30)


def _hold(run_dir, ready):
    acquire_lock(run_dir)
    ready.set()
    time.sleep(60)


def _try_once(run_dir) -> str:
    """The outcome of one attempt from a fresh process."""
    results = _FORK.Queue()
    event = _FORK.Event()
    event.set()
    child = _FORK.Process(target=_take, args=(run_dir, event, event, results))
    child.start()
    outcome = results.get(timeout=30)
    child.join(30)
    return outcome[0]


def _dead_pid() -> int:
    child = _FORK.Process(target=int)
    child.start()
    child.join()
    return child.pid


@flock_only
def test_two_processes_racing_for_the_lock_exactly_one_wins(tmp_path):
    stale = f"{_dead_pid()}\n{socket.gethostname()}\n"
    for round_ in range(10):
        run_dir = tmp_path / str(round_)
        run_dir.mkdir()
        if round_ % 2:  # a writer killed before: its file is left, and must not let both in
            (run_dir / LOCK).write_text(stale)
        go, done, results = _FORK.Event(), _FORK.Event(), _FORK.Queue()
        children = [_FORK.Process(target=_take, args=(run_dir, go, done, results)) for _ in range(2)]
        for child in children:
            child.start()
        go.set()
        outcomes = sorted((results.get(timeout=30) for _ in children), reverse=True)
        done.set()
        for child in children:
            child.join(30)
        (won, winner), (refused, message) = outcomes
        assert (won, refused) == ("won", "refused"), outcomes
        assert f"in use by process {winner} on {socket.gethostname()}" in message, message


@flock_only
def test_a_live_writer_is_named_and_one_killed_with_sigkill_frees_the_lock_at_once(tmp_path):
    ready = _FORK.Event()
    holder = _FORK.Process(target=_hold, args=(tmp_path, ready))
    holder.start()
    try:
        assert ready.wait(30)
        expected = f"'{tmp_path}' is in use by process {holder.pid} on {socket.gethostname()} (a run is writing there)"
        with pytest.raises(ConfigError, match=re.escape(expected)):
            acquire_lock(tmp_path)
        os.kill(holder.pid, signal.SIGKILL)
        # dead but not yet reaped: its pid still answers kill(pid, 0), so only the kernel's lock knows it is gone
        os.waitid(os.P_PID, holder.pid, os.WEXITED | os.WNOWAIT)
        assert acquire_lock(tmp_path) == tmp_path / LOCK
        assert (tmp_path / LOCK).read_text().split() == [str(os.getpid()), socket.gethostname()]
    finally:
        holder.kill()
        holder.join()
        release_lock(tmp_path)


@flock_only
def test_the_holder_takes_its_lock_again_and_release_frees_it(tmp_path):
    try:
        assert acquire_lock(tmp_path) == acquire_lock(tmp_path) == tmp_path / LOCK
        link = tmp_path.with_name(f"{tmp_path.name}-link")
        link.symlink_to(tmp_path)
        assert acquire_lock(link) == link / LOCK  # the same directory by another path
        assert _try_once(tmp_path) == "refused"
        # a forked child shares the parent's open lock file: its release must not free the parent's lock
        child = _FORK.Process(target=release_lock, args=(tmp_path,))
        child.start()
        child.join(30)
        assert _try_once(tmp_path) == "refused"
    finally:
        release_lock(tmp_path)
    assert not (tmp_path / LOCK).exists()
    assert _try_once(tmp_path) == "won"
    release_lock(tmp_path)  # not held here: nothing to do
