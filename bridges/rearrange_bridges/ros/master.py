"""Whether a ROS master is up, asked the way ROS itself asks: ``getPid`` over XML-RPC.

The bridge checks it for its readiness, the ROS tests and the demo wait on it after starting
their own ``rosmaster``; all three use :func:`master_down`. Plain XML-RPC, not rospy, so a
process that is not a ROS node (the test harness, the demo script) can ask, and with a
timeout on every call, so a master that is gone or hung cannot hang the asker.
"""

from __future__ import annotations

import time
import xmlrpc.client
from typing import Any

#: How long one question to the master may take.
CALL_TIMEOUT_S = 0.5


class _Timeout(xmlrpc.client.Transport):
    def __init__(self, timeout_s: float):
        super().__init__()
        self.timeout_s = timeout_s

    def make_connection(self, host: Any) -> Any:
        c = super().make_connection(host)
        c.timeout = self.timeout_s
        return c


def proxy(uri: str, timeout_s: float = CALL_TIMEOUT_S) -> xmlrpc.client.ServerProxy:
    """An XML-RPC proxy to the master at ``uri`` whose every call is bounded by
    ``timeout_s``."""
    return xmlrpc.client.ServerProxy(uri, transport=_Timeout(timeout_s))


def master_down(master: xmlrpc.client.ServerProxy, caller: str) -> str | None:
    """None if the master answers ``getPid`` for ``caller`` (a node name), else why not."""
    try:
        answer: Any = master.getPid(caller)
    except Exception as e:  # refused, timed out, an HTTP or XML error: all mean "not up"
        return f"the ROS master does not answer ({e})"
    if not isinstance(answer, list) or len(answer) < 2:
        return f"the ROS master answered getPid with {answer!r}"
    return None if answer[0] == 1 else f"the ROS master says {answer[1]}"


def wait_for_master(uri: str, caller: str, timeout_s: float) -> None:
    """Return once the master at ``uri`` answers; TimeoutError (with the last reason) after
    ``timeout_s``."""
    master = proxy(uri)
    deadline = time.monotonic() + timeout_s
    while (why := master_down(master, caller)) is not None:
        if time.monotonic() > deadline:
            raise TimeoutError(f"{uri}: no ROS master after {timeout_s:g} s: {why}")
        time.sleep(0.05)
