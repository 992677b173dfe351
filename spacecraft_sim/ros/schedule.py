"""The simulator node's event times in simulated time: publish ticks, marker ticks, control.

Publish ticks are ``base + k / publish_rate`` and marker ticks ``base + k marker_period``,
counted from the time of the last reset (a publish-rate change restarts the publish count
at the current time); lockstep control boundaries are the absolute multiples
``k control_period``. The stepping thread asks which events are due at the current time
(each is taken once) and how far it may advance before the next one. Not thread-safe by
itself: the node calls it with its lock held.
"""
from __future__ import annotations

MAX_CHUNK = 0.005          # s of simulated time between pacing checks
EPS = 1e-9                 # s, event time comparison


class EventSchedule:
    def __init__(self, t: float, publish_rate: float, marker_period: float,
                 control_period: float, lockstep: bool) -> None:
        self.publish_rate = publish_rate
        self.marker_period = marker_period
        self.control_period = control_period
        self.lockstep = lockstep
        self.reset(t)

    def reset(self, t: float) -> None:
        """Event indices from simulated time t."""
        self._pub_base, self._pub_k = t, 0
        self._mark_base, self._mark_k = t, 0
        self._ctrl_k = int(round(t / self.control_period))

    def set_publish_rate(self, t: float, rate: float) -> None:
        """New rate from t on; the next publish tick is one new period after t."""
        self._pub_base, self._pub_k = t, 1
        self.publish_rate = rate

    def _t_pub(self, k):
        return self._pub_base + k / self.publish_rate

    def _t_mark(self, k):
        return self._mark_base + k * self.marker_period

    def take_due(self, t: float) -> tuple[bool, bool, bool]:
        """(publish, marker, control boundary) due at t; each is taken, not reported again."""
        pub = t >= self._t_pub(self._pub_k) - EPS
        mark = t >= self._t_mark(self._mark_k) - EPS
        ctrl = self.lockstep and t >= self._ctrl_k * self.control_period - EPS
        while t >= self._t_pub(self._pub_k) - EPS:
            self._pub_k += 1
        while t >= self._t_mark(self._mark_k) - EPS:
            self._mark_k += 1
        if ctrl:
            while t >= self._ctrl_k * self.control_period - EPS:
                self._ctrl_k += 1
        return pub, mark, ctrl

    def next_event(self, t: float) -> float:
        """How far to advance from t: the next event, at most MAX_CHUNK ahead."""
        t_next = min(self._t_pub(self._pub_k), self._t_mark(self._mark_k), t + MAX_CHUNK)
        if self.lockstep:
            t_next = min(t_next, self._ctrl_k * self.control_period)
        return t_next
