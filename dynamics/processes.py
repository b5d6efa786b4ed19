"""Processes by pid: whether one still runs (for clean-up of files a killed process
left), and a child that the kernel ends with its parent."""

from __future__ import annotations

import contextlib
import os
import signal
import sys


def alive(pid: int) -> bool:
    """Whether a process with this pid exists; one of another user counts as alive."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def die_with_parent() -> None:
    """On Linux, have the kernel send SIGKILL to this process when its parent dies
    (``prctl(PR_SET_PDEATHSIG)``); elsewhere nothing."""
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(OSError, AttributeError):
        import ctypes

        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)
