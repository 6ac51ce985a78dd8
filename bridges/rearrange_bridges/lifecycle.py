"""How a bridge process stops: promptly on SIGTERM / Ctrl-C, whatever its threads are doing.

Every long-running command of the package (the mock Fetch, the replay bridge, the ROS bridge,
the ROS-side simulator, the recorder) runs its robot on threads and leaves the main thread
only this: wait for a stop signal, close in the background, exit.

The signals are *blocked* (:func:`hold_stop_signals`, before any thread exists, so every
thread started later, zenoh's and rospy's included, inherits the mask) and *taken* by the main
thread with ``sigwait``: no Python signal handler runs at all. A handler would run in the
main thread between two bytecodes, wherever that thread happens to be; the earlier handler set
a ``threading.Event`` the main thread was waiting on, and a signal landing while the main
thread held that Event's internal lock (inside ``Event.wait``) made the handler wait for a
lock its own thread held: the process slept through SIGTERM until it was killed (the e2e
suite's teardown saw it). A blocked signal stays pending until ``sigwait`` takes it, so none
is lost either, whenever it arrives.

After the first signal, :func:`serve_until_stopped` runs the close (cancel the goal in
flight, close the Zenoh session) on a daemon thread and exits when it is done, after
``EXIT_WITHIN_S`` at the latest (a router that is gone can make closing hang), or at once on
a second signal.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import NoReturn

#: The signals that stop a bridge.
STOP_SIGNALS = frozenset({signal.SIGTERM, signal.SIGINT})

#: The process exits this long after the first stop signal at the latest (s).
EXIT_WITHIN_S = 1.5

#: How often the main thread looks whether the close has finished (s).
_SLICE_S = 0.02


def hold_stop_signals() -> None:
    """Blocks the stop signals in the calling thread, so that they wait for
    :func:`serve_until_stopped`. Call it first in ``main``, before anything starts a thread:
    a thread started earlier keeps its own mask, and a stop signal the kernel hands it would
    run the default action (the process ends without closing)."""
    signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)


def release_stop_signals() -> None:
    """Undoes :func:`hold_stop_signals` (a short-lived tool that wants Ctrl-C back)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


def _name(sig: int) -> str:
    return signal.Signals(sig).name


def serve_until_stopped(close: Callable[[], None], name: str,
                        exit_within_s: float = EXIT_WITHIN_S) -> NoReturn:
    """Waits (in the main thread, which must hold the stop signals) for a stop signal, then
    runs ``close`` on a daemon thread and exits with status 0 once it returns, after
    ``exit_within_s`` at the latest, or at once on a second stop signal. Says which on
    stderr, prefixed with ``name``."""
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, [])
    if not STOP_SIGNALS <= set(blocked):
        raise RuntimeError("serve_until_stopped: the stop signals are not held "
                           "(call hold_stop_signals first in main)")
    sig = signal.sigwait(STOP_SIGNALS)
    say = _say(name)
    say(f"{_name(sig)}: closing")
    t = threading.Thread(target=close, name="close", daemon=True)
    t.start()
    deadline = time.monotonic() + exit_within_s
    while t.is_alive():
        left = deadline - time.monotonic()
        if left <= 0:
            say(f"closing took longer than {exit_within_s:g} s; exiting")
            break
        again = signal.sigtimedwait(STOP_SIGNALS, min(left, _SLICE_S))
        if again is not None:
            say(f"a second {_name(again.si_signo)}: exiting now")
            break
    else:
        say("closed")
    os._exit(0)


def _say(name: str) -> Callable[[str], None]:
    def say(msg: str) -> None:
        try:
            print(f"{name}: {msg}", file=sys.stderr, flush=True)
        except OSError:  # stderr gone: exiting matters more than saying so
            pass

    return say
