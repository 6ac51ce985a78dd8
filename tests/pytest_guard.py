"""A pytest plugin that keeps a test run from hanging, or from leaving anything behind.

Loaded by every suite of ``scripts/test.sh`` (``-p pytest_guard``, with ``tests/`` on
``PYTHONPATH``), beside pytest-timeout (a per-test bound that fails the test by name):

* **The reaper.** Every process a test starts (any ``subprocess.Popen``: the harness's
  binaries and bridges, a rosmaster, an ``operator follow``) is remembered with the test that
  started it. When the test's teardown is over, whatever of them still runs is killed by pid
  (by process group when it leads one) and the terminal says which test left which process.
  A process is the test's during which it was started: a fixture wider than one test that
  starts one would see it reaped at the end of its first test (no suite has one).
* **Threads.** At the end of the run, a non-daemon thread still alive (one that would keep
  the interpreter from exiting) is named.
* **The exit.** Once pytest has reported (the summary is printed, the exit status known), the
  process ends with that status at once, without the interpreter's finalisation: a zenoh
  session or a thread that cannot finish (a router gone, a callback mid-flight) could make
  that wait forever after every test had passed or failed (seen once). Under pytest-xdist
  this is the controller only; a worker that does not exit is terminated by xdist.
* **Signals as a terminal gives them.** A run started in the background by a
  non-interactive shell (``nohup scripts/flake-hunt.sh &``, a CI step) inherits SIGINT and
  SIGQUIT ignored, and every process a test starts would inherit that too: a test that
  interrupts a process with SIGINT then waits for an exit that never comes (seen in a flake
  hunt). Their default dispositions are restored first, so the processes under test see the
  signals an operator's terminal would send them.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from typing import Any

import pytest

_started: list[tuple[str | None, subprocess.Popen]] = []
_current: dict[str, str | None] = {"test": None}
_status: dict[str, int] = {"exit": 0}
_reaped: list[str] = []
_original_init = subprocess.Popen.__init__


def _tracking_init(self: subprocess.Popen, *args: Any, **kwargs: Any) -> None:
    _original_init(self, *args, **kwargs)
    _started.append((_current["test"], self))


def _kill(p: subprocess.Popen) -> None:
    try:
        if os.getpgid(p.pid) == p.pid:
            os.killpg(p.pid, signal.SIGKILL)
        else:
            p.kill()
    except ProcessLookupError:
        return
    try:
        p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        pass


def reap(test: str | None) -> list[str]:
    """Kills the processes started during ``test`` (None: every one) that still run;
    returns a line for each."""
    said = []
    for owner, p in list(_started):
        if test is not None and owner != test:
            continue
        if p.poll() is None:
            _kill(p)
            args = p.args if isinstance(p.args, str) else " ".join(map(str, p.args))
            said.append(f"reaper: {owner or 'the session'} left pid {p.pid} running "
                        f"({args[:160]}); killed")
        _started.remove((owner, p))
    return said


def pytest_configure(config: pytest.Config) -> None:
    for sig in (signal.SIGINT, signal.SIGQUIT):
        if signal.getsignal(sig) == signal.SIG_IGN:
            signal.signal(sig, signal.default_int_handler if sig == signal.SIGINT
                          else signal.SIG_DFL)
    subprocess.Popen.__init__ = _tracking_init  # type: ignore[method-assign]


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None):
    _current["test"] = item.nodeid
    try:
        yield
    finally:
        _current["test"] = None
        for line in reap(item.nodeid):
            _reaped.append(line)
            print(f"\n{line}", file=sys.stderr, flush=True)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    _status["exit"] = int(exitstatus)
    _reaped.extend(reap(None))


def pytest_terminal_summary(terminalreporter: Any) -> None:
    for line in _reaped:
        terminalreporter.write_line(line)
    stuck = [t.name for t in threading.enumerate()
             if t is not threading.main_thread() and t.is_alive() and not t.daemon]
    if stuck:
        terminalreporter.write_line(f"pytest_guard: non-daemon threads still alive: {stuck}")


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    subprocess.Popen.__init__ = _original_init  # type: ignore[method-assign]
    if hasattr(config, "workerinput"):
        return  # an xdist worker: xdist ends it
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(_status["exit"])
