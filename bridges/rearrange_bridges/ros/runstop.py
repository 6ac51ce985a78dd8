"""Whether a Fetch is run-stopped, and how long to wait before saying a controller failed.

A Fetch stops in two ways (``fetch_driver_msgs/RobotState``, ``fetch_bringup``'s
``software_runstop.py``):

* the **hardware** run-stop: ``runstopped`` in ``/robot_state``;
* the **software** run-stop: a node disables the arm, base and gripper breakers through
  ``power_msgs`` and publishes ``/software_runstop_enabled`` (``std_msgs/Bool``);
  ``runstopped`` stays false, and only the breaker states in ``/robot_state`` (``breakers``,
  ``power_msgs/BreakerState``: 0 disabled, 1 enabled, 2 error) show it.

Either stops the robot: :func:`why_stopped` says which, or None.

When the breakers go, the controller manager preempts the active arm goal ("Controller
manager forced preemption.") and that end can reach the bridge *before* the robot state that
says why. So a controller goal that ends badly is not classified at once: the bridge first
waits for robot states received after the end (:meth:`StateRate.settle_s` bounds it by the
rate the states have been arriving at), and only a robot that is still not stopped then has a
controller failure.
"""

from __future__ import annotations

from typing import Any

#: ``power_msgs/BreakerState.STATE_ENABLED``.
BREAKER_ENABLED = 1

#: Robot states awaited after a controller goal ended badly, before it is classified.
STATES_TO_SETTLE = 2


def breakers_off(msg: Any, watched: list[str]) -> list[str]:
    """The watched breakers (by name, with or without a leading ``/``) that ``msg``'s
    ``breakers`` (if it has any) reports not enabled, sorted."""
    want = {w.lstrip("/") for w in watched}
    out = []
    for b in getattr(msg, "breakers", None) or []:
        name = str(getattr(b, "name", "")).lstrip("/")
        if name in want and getattr(b, "state", BREAKER_ENABLED) != BREAKER_ENABLED:
            out.append(name)
    return sorted(out)


def why_stopped(hardware: bool | None, off: list[str], software: bool | None) -> str | None:
    """Why the robot is stopped (the hardware run-stop, the software run-stop, breakers off),
    or None when nothing says it is."""
    if hardware:
        return "the robot's run-stop is pressed"
    if software:
        held = f" (breakers off: {', '.join(off)})" if off else ""
        return f"the software run-stop is on{held}"
    if off:
        return f"breakers off: {', '.join(off)} (a software run-stop)"
    return None


class StateRate:
    """The rate ``/robot_state`` arrives at, from the intervals between arrivals (an
    exponentially weighted mean), and how long a wait for fresh states may take."""

    #: Weight of the newest interval.
    ALPHA = 0.2
    #: Bounds of a settling wait (s): at least this (a state may be on its way), at most that
    #: (a driver that stalls must not hold the robot's answer for long).
    MIN_S, MAX_S = 0.05, 2.0

    def __init__(self) -> None:
        self.period: float | None = None
        self.last: float | None = None
        self.count = 0  # states seen so far

    def tick(self, now: float) -> None:
        if self.last is not None and now > self.last:
            dt = now - self.last
            self.period = dt if self.period is None else (
                (1 - self.ALPHA) * self.period + self.ALPHA * dt)
        self.last = now
        self.count += 1

    def settle_s(self) -> float:
        """How long to wait for ``STATES_TO_SETTLE`` more states: one period more than they
        take at the measured rate, within ``MIN_S`` and ``MAX_S``; 0 when no state has ever
        come (a robot, or a simulator such as fetch_gazebo, that publishes none)."""
        if self.count == 0:
            return 0.0
        if self.period is None:
            return self.MAX_S
        return min(self.MAX_S, max(self.MIN_S, (STATES_TO_SETTLE + 1) * self.period))
