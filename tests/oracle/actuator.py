"""The EMB law stepped in plain Python at a fixed timestep: saturation, rate limit, a delay
of whole samples and the exact first-order lag (the law of :mod:`brakesim.actuator`), the
reference for the stepping loop's EMB input and MuJoCo's actuator dynamics."""

from __future__ import annotations

import math
from collections import deque

from brakesim.actuator import EmbParams


def rate_limit(previous: float, target: float, max_step: float,
               max_step_down: float | None = None) -> float:
    """Move from ``previous`` toward ``target`` by at most ``max_step`` up and
    ``max_step_down`` (default ``max_step``) down."""
    down = max_step if max_step_down is None else max_step_down
    if target > previous + max_step:
        return previous + max_step
    if target < previous - down:
        return previous - down
    return target


class EmbLaw:
    """The EMB law stepped in plain Python at a fixed timestep (reference implementation).

    ``step(T_dem)`` returns the applied torque at the start of the next step, exactly as the
    MuJoCo actuator computes it: saturation, rate limit, ``n`` samples of delay, exact lag.
    """

    def __init__(self, params: EmbParams, dt_s: float) -> None:
        self.params = params
        self.dt_s = dt_s
        self._alpha = -math.expm1(-params.bandwidth_radps * dt_s)
        self._max_step = params.rate_limit_nmps * dt_s
        self._max_step_down = params.release_rate_nmps * dt_s
        self._buffer: deque[float] = deque([0.0] * params.delay_samples(dt_s))
        self.command_nm = 0.0  # rate-limited, saturated command entering the delay
        self.torque_nm = 0.0  # applied torque (lag state)

    def step(self, demand_nm: float) -> float:
        p = self.params
        u = min(max(demand_nm, 0.0), p.max_torque_nm)
        self.command_nm = rate_limit(self.command_nm, u, self._max_step, self._max_step_down)
        self._buffer.append(self.command_nm)
        delayed = self._buffer.popleft()
        self.torque_nm += (delayed - self.torque_nm) * self._alpha
        return self.torque_nm
