"""``python -m pipeline.reproduction.guard PARENT_PID CMD...``: run CMD, and end it (and its process group) when
PARENT_PID dies or this guard is told to stop.

The kernel sends this guard SIGTERM when its parent dies (``PR_SET_PDEATHSIG``, Linux); elsewhere a thread polls
the parent's pid. The guard leads the child's process group (its parent started it in a new session), so killing
the group reaches whatever the command started too (a sweep's Ray workers).
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
import time

PR_SET_PDEATHSIG = 1


def _kill_group(signum=None, frame=None) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # the group's SIGTERM reaches this guard too
    try:
        os.killpg(os.getpgrp(), signal.SIGTERM)
    except ProcessLookupError:
        pass
    os._exit(128 + (signum or signal.SIGTERM))


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(1.0)
    _kill_group()


def main(argv: list[str]) -> int:
    parent, cmd = int(argv[0]), argv[1:]
    signal.signal(signal.SIGTERM, _kill_group)
    signal.signal(signal.SIGINT, _kill_group)
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent:  # the parent died before the signal was armed
        _kill_group()
    threading.Thread(target=_watch, args=(parent,), daemon=True).start()
    return subprocess.call(cmd)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
