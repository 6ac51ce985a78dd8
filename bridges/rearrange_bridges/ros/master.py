"""Whether a ROS master is up, asked the way ROS itself asks: ``getPid`` over XML-RPC; and
whether a node is connected to every publisher of its topics (:func:`unconnected`).

The bridge checks the master for its readiness, the ROS tests and the demo wait on it after
starting their own ``rosmaster``; all three use :func:`master_down`. The ROS tests wait on
:func:`unconnected` before traffic that the recorder must not miss. Plain XML-RPC, not rospy, so a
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


def unconnected(uri: str, node: str, topics: list[str], caller: str = "/rearrange_check",
                timeout_s: float = CALL_TIMEOUT_S) -> list[str]:
    """The ``topic <- publisher`` pairs for which ``node`` subscribes to ``topic`` but is not
    yet connected to that publisher (by the master's state and ``node``'s own ``getBusInfo``),
    or ``topic: not subscribed``. Empty once every message any current publisher of
    ``topics`` sends reaches ``node``. Raises OSError or xmlrpc errors when the master or the
    node does not answer."""
    master = proxy(uri, timeout_s)
    state: Any = master.getSystemState(caller)
    pubs, subs, _ = state[2]
    publishers = {t: nodes for t, nodes in pubs}
    subscribers = {t: nodes for t, nodes in subs}
    found: Any = master.lookupNode(caller, node)
    if found[0] != 1:
        return [f"{node}: {found[1]}"]
    bus: Any = proxy(found[2], timeout_s).getBusInfo(caller)
    # getBusInfo: (connection id, publisher URI, direction, transport, topic, connected, ...)
    connected = {(c[4], c[1]) for c in bus[2] if len(c) >= 6 and c[2] == "i" and c[5]}
    missing = []
    for t in topics:
        if node not in subscribers.get(t, []):
            missing.append(f"{t}: not subscribed")
            continue
        for pub in publishers.get(t, []):
            at: Any = master.lookupNode(caller, pub)
            if at[0] == 1 and (t, at[2]) not in connected:
                missing.append(f"{t} <- {pub}")
    return missing
