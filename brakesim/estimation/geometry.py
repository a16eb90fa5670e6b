"""A wheel's speed and the chassis reference point's: the rigid-body relation, both ways.

The reference point is the inertial sensor's site. Chassis frame x forward, y left, z up;
wheel ``i`` has its centre at ``(x_i, y_i)`` from the reference point, road-wheel angle
``delta_i`` (positive left) and the chassis turns at the yaw rate ``r_z`` (positive left).
The velocity of the wheel centre along the wheel's heading is::

    v_w = (v_x - r_z y_i) cos(delta_i) + (v_y + r_z x_i) sin(delta_i)

with ``(v_x, v_y)`` the reference point's velocity. ``v_y`` is not measured: an estimator
passes its own estimate of it (:mod:`brakesim.estimation.kalman`) or 0, and an error in it
puts ``v_y sin(delta_i)`` on the steered wheels (none on a wheel with ``delta_i = 0``).
Inverted for ``v_x``::

    v_x = (v_w - (v_y + r_z x_i) sin(delta_i)) / cos(delta_i) + r_z y_i

which needs ``cos(delta_i)`` away from 0: below :data:`COS_MIN` (a road wheel turned more
than 84 degrees) the wheel's speed is not used by the estimators that bring it to the
reference point (:mod:`brakesim.estimation.kalman` gives it no trust), and the inversion
divides by :data:`COS_MIN` instead.
"""

from __future__ import annotations

from brakesim.core.jit import jit

#: the smallest cos(delta) a wheel's speed is inverted with
COS_MIN = 0.1


@jit(inline=True)
def speed_at_reference(v_wheel_mps, yaw_rate_radps, cos_d, sin_d, x_m, y_m, v_y_mps):
    """``v_x = (v_w - (v_y + r_z x) sin(delta)) / cos(delta) + r_z y``, m/s;
    ``cos(delta)`` below :data:`COS_MIN` is taken as :data:`COS_MIN`."""
    c = cos_d if cos_d > COS_MIN else COS_MIN
    return (v_wheel_mps - (v_y_mps + yaw_rate_radps * x_m) * sin_d) / c + yaw_rate_radps * y_m


@jit(inline=True)
def speed_at_wheel(v_ref_mps, yaw_rate_radps, cos_d, sin_d, x_m, y_m, v_y_mps):
    """``v_w = (v_x - r_z y) cos(delta) + (v_y + r_z x) sin(delta)``, m/s."""
    return (v_ref_mps - yaw_rate_radps * y_m) * cos_d + (v_y_mps + yaw_rate_radps * x_m) * sin_d
