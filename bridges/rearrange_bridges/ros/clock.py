"""The offset between the robot's clock and this computer's, measured from the robot's own
message stamps.

A robot and the computer its bridge runs on keep separate clocks unless they are kept in
step (chrony, NTP). Every pose the bridge reads is read at the stamp of the data it goes
with, on the robot's clock, so an offset does not move anything by itself; but a TF lookup
"at now" on this computer's clock would read the robot's past or future by the offset
(``../shared/reference/fetch-behaviour.md``, Clocks), and an offset beyond a few hundred
milliseconds means the clocks are not kept in step at all. So the bridge measures it and
refuses to serve beyond a bound (``ClockOffset.beyond``).

Each message stamped on the robot at ``t_r`` and received here at ``t_b`` says
``t_r - t_b = offset - latency``, latency >= 0: the largest such difference over a window
of recent messages is the offset less the smallest latency in the window (a few
milliseconds on a wired robot), and never more than the offset.
"""

from __future__ import annotations

from collections import deque


class ClockOffset:
    """The robot's clock minus this computer's (s), from ``(stamp, received)`` pairs."""

    def __init__(self, window: int = 200):
        self._samples: deque[float] = deque(maxlen=window)

    def add(self, stamp_s: float, received_s: float) -> None:
        self._samples.append(stamp_s - received_s)

    def offset(self) -> float | None:
        """The estimate (None before the first message)."""
        return max(self._samples) if self._samples else None

    def beyond(self, bound_s: float) -> str | None:
        """Why the bridge must not serve (the offset beyond ``bound_s``, either sign), or
        None."""
        off = self.offset()
        if off is None or abs(off) <= bound_s:
            return None
        way = "ahead of" if off > 0 else "behind"
        return (f"the robot's clock is {abs(off):.2f} s {way} this computer's (at most "
                f"{bound_s} s is served: clock.max_offset_s); keep the clocks in step "
                "(chrony; docs/DEPLOYMENT.md)")
