"""The electromechanical brake (EMB): saturation, rate limit, pure delay, first-order lag.

The servo-controlled EMB of braking-control design is a first-order lag with a pure delay,

    G_caliper(s) = omega_act / (s + omega_act) * exp(-s tau),

defaults omega_act = 70 rad/s and tau = 10 ms, with a torque rate limit (default 5 kN m/s;
a separate release rate ``R_down`` may be set, e.g. for an actuator that sheds torque
faster than it builds it) and saturation ``[0, max_torque_nm]``. brakesim composes the
applied torque as

    u_k     = clip(T_dem,k, 0, T_max)                               (saturation)
    c_k     = c_{k-1} + clip(u_k - c_{k-1}, -R_down dt, +R dt)      (rate limits, N m/s)
    T_app   = lag(delay(c))                                          (MuJoCo actuator)

where the delay and the lag are MuJoCo's own actuator dynamics: ``delay = tau`` with a ring
buffer of ``nsample = round(tau / dt)`` samples, and ``dyntype="filterexact"``,
``dynprm = 1 / omega_act``, whose state advances by the exact integral

    w_{k+1} = w_k + (c_{k-n} - w_k) (1 - exp(-omega_act dt)).

A first-order lag of a signal whose slope is bounded by R is bounded by R too (its output
derivative is a positive-kernel average of the input's), so the applied torque respects
the rate limit. The saturation and rate limit are applied in the stepping loop
(:func:`brakesim.core.loop.emb_input`).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class EmbParams:
    """Parameters of one wheel's EMB."""

    bandwidth_radps: float = 70.0  # omega_act, pole of the first-order lag [rad/s]
    delay_s: float = 0.010  # pure transport delay tau [s] (0 = none)
    rate_limit_nmps: float = 5000.0  # |dT/dt| limit [N m/s] (inf = none)
    max_torque_nm: float = 5000.0  # saturation [N m]
    release_rate_limit_nmps: float | None = None  # falling-torque limit [N m/s] (None: as rising)

    def __post_init__(self) -> None:
        if not self.bandwidth_radps > 0:
            raise ValueError(f"bandwidth_radps must be > 0, got {self.bandwidth_radps!r}")
        if not self.delay_s >= 0:
            raise ValueError(f"delay_s must be >= 0, got {self.delay_s!r}")
        if not self.rate_limit_nmps > 0:
            raise ValueError(f"rate_limit_nmps must be > 0, got {self.rate_limit_nmps!r}")
        if not self.max_torque_nm > 0:
            raise ValueError(f"max_torque_nm must be > 0, got {self.max_torque_nm!r}")
        if self.release_rate_limit_nmps is not None and not self.release_rate_limit_nmps > 0:
            raise ValueError(
                f"release_rate_limit_nmps must be > 0, got {self.release_rate_limit_nmps!r}"
            )

    @property
    def release_rate_nmps(self) -> float:
        """The falling-torque rate limit [N m/s] (the rising one unless set)."""
        r = self.release_rate_limit_nmps
        return self.rate_limit_nmps if r is None else r

    def delay_samples(self, dt_s: float) -> int:
        """Ring-buffer length for the delay at timestep ``dt_s``."""
        n = round(self.delay_s / dt_s)
        if self.delay_s > 0 and abs(n * dt_s - self.delay_s) > 1e-9 + 1e-6 * self.delay_s:
            raise ValueError(
                f"delay_s = {self.delay_s} s is not a whole number of timesteps dt = {dt_s} s"
            )
        return n
