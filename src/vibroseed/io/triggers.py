"""Output schedules as small objects (HOOMD's ``trigger`` in spirit).

A trigger is asked once per frame of a run (a sample of ``simulate``, a check of ``meter``)
with the frame's simulated time t [s] and answers whether the output it schedules is due:
checkpoints (:func:`vibroseed.runs.driver.drive`) and frame writers (ParaView series,
trajectories: :class:`vibroseed.io.paraview.FrameWriter`) take any of them.

* :class:`EveryNth`: the 1st frame, then every n-th;
* :class:`Periodic`: every ``interval`` seconds of simulated time from ``start`` (the first at
  ``start + interval``), once however many intervals a frame crosses;
* :class:`Never`.
"""

from __future__ import annotations

import math

#: simulated times closer than this [s] count as equal (sample times are sums of steps)
TIME_TOLERANCE = 1e-12


class Trigger:
    """Whether an output is due at this frame (time ``t`` [s]); asked once per frame."""

    def __call__(self, t: float) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError


class Never(Trigger):
    """Never due."""

    def __call__(self, t: float) -> bool:
        return False


class EveryNth(Trigger):
    """Due at the 1st frame, then at every ``n``-th (``n`` >= 1; ``option`` names it in errors)."""

    def __init__(self, n: int, option: str = "every"):
        if not (isinstance(n, int) and n >= 1):
            raise ValueError(f"{option} {n}: must be a whole number >= 1")
        self.n = n
        self.count = 0

    def __call__(self, t: float) -> bool:
        self.count += 1
        return (self.count - 1) % self.n == 0


class Periodic(Trigger):
    """Due every ``interval`` [s] of simulated time after ``start`` [s]: at the first frame at
    or past ``start + interval``, then past each later multiple (once per frame, however many
    intervals it crossed)."""

    def __init__(self, interval: float, start: float = 0.0, option: str = "interval"):
        if not (interval > 0 and math.isfinite(interval)):
            raise ValueError(f"{option} {interval!r}: must be > 0 seconds of simulated time")
        self.interval = interval
        self.next = start + interval

    def __call__(self, t: float) -> bool:
        if t + TIME_TOLERANCE < self.next:
            return False
        while self.next <= t + TIME_TOLERANCE:
            self.next += self.interval
        return True


def periodic_or_never(interval: float | None, start: float = 0.0, option: str = "interval") -> Trigger:
    """:class:`Periodic` for an interval, :class:`Never` for None."""
    return Never() if interval is None else Periodic(interval, start, option)
