"""recipes/reproduce.py refuses every bad flag in one line, exit 2, before any work; its children end with it;
the committed pages are what their committed claims render."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.reproduction.page import MAZE_BEGIN, MAZE_END, maze_block, render
from tests.conftest import run_recipe

DOCS = Path(__file__).resolve().parents[2] / "docs" / "reproduction"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["lecture", "--seeds", "-1"], "the lecture does not use --seeds"),
        (["lecture", "--sweep-seeds", "3"], "the lecture does not use --sweep-seeds"),
        (["coursework", "--quick", "--cpus", "0"], "--cpus must be >= 1, got 0"),
        (["coursework", "--seeds", "3"], "--seeds must be >= 5 for a full run, got 3"),
        (["coursework", "--quick", "--seeds", "0"], "--seeds must be >= 1 for a quick run, got 0"),
        (["coursework", "--quick", "--smoke"], "give --quick or --smoke, not both"),
    ],
)
def test_bad_flags_are_refused_before_any_work(tmp_path, args, message):
    out = tmp_path / "never"
    proc = run_recipe("reproduce", *args, "--out", str(out), check=False)
    assert proc.returncode == 2 and message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_resume_of_a_directory_that_is_not_a_reproduction_is_refused(tmp_path):
    (tmp_path / "config.json").write_text(json.dumps({"config": {"preset": "coursework"}}))
    for target in (tmp_path, tmp_path / "missing"):
        proc = run_recipe("reproduce", "--resume", str(target), check=False)
        assert proc.returncode == 2 and "is not a reproduction directory" in proc.stderr


def test_a_guarded_child_dies_with_its_killed_parent(tmp_path):
    pidfile = tmp_path / "child.pid"
    (tmp_path / "child.py").write_text(f"import os, time\nopen({str(pidfile)!r}, 'w').write(str(os.getpid()))\n"
                                       "time.sleep(120)\n")  # fmt: skip
    parent = (
        "import subprocess, sys, time\n"
        "from pipeline.reproduction.children import guarded\n"
        f"subprocess.Popen(guarded([sys.executable, {str(tmp_path / 'child.py')!r}]), start_new_session=True)\n"
        "time.sleep(120)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", parent], cwd=Path(__file__).resolve().parents[2])
    for _ in range(200):
        if pidfile.exists() and pidfile.read_text():
            break
        time.sleep(0.1)
    child = int(pidfile.read_text())
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    for _ in range(100):
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        os.kill(child, signal.SIGKILL)
        pytest.fail("the child outlived its SIGKILLed parent")


@pytest.mark.parametrize("document", ["coursework", "lecture"])
def test_a_committed_page_is_what_its_claims_render(document):
    claims = DOCS / f"{document}.claims.json"
    if not claims.exists():
        pytest.skip(f"{claims.name} is not committed yet (the full run has not finished)")
    payload = json.loads(claims.read_text())
    assert (DOCS / f"{document}.md").read_text() == render(payload)
    if document == "coursework":
        text = (DOCS / "maze.md").read_text()
        start, end = text.index(MAZE_BEGIN), text.index(MAZE_END) + len(MAZE_END)
        assert text[start:end] == maze_block(payload)


@pytest.mark.parametrize("document", ["coursework", "lecture"])
def test_readmes_counts_are_the_committed_claims(document):
    """README's headline of each document is the committed claims' own (no hand-copied count)."""
    from pipeline.analysis.claims import headline

    claims = DOCS / f"{document}.claims.json"
    if not claims.exists():
        pytest.skip(f"{claims.name} is not committed yet (the full run has not finished)")
    payload = json.loads(claims.read_text())
    line = headline(payload["entries"]).split("; ")[0]  # "40 claims at the document's budget: 20 reproduced, ..."
    readme = " ".join((DOCS.parents[1] / "README.md").read_text().split())
    assert line in readme, line
    assert f"in {payload['minutes']:.1f} minutes" in readme
