"""Design analysis of wheel-slip control loops (python-control; no MuJoCo).

Linearised slip plant, actuator lag and exact transport delay, Nyquist stability of the
open-loop unstable loop, margins (phase, delay, upper and lower gain), the stable gain
interval, bandwidth, critical speed, a (gain-scheduled) controller across speed, the gain
bounds of the single- and double-corner models, and the design-file driver
``run_analysis``.
"""

from brakesim.analysis.across_speed import AcrossSpeed, across_speed
from brakesim.analysis.bounds import (
    kappa_from_plant,
    kappa_worst_case,
    pid_routh_bound,
    stability_bounds,
)
from brakesim.analysis.design import format_table, load_design, run_analysis
from brakesim.analysis.double_corner import DoubleCorner, gain_bounds, relative_slip_gains
from brakesim.analysis.loop import (
    Actuator,
    Controller,
    Loop,
    analyse_loop,
    caliper,
    controller_from_pid,
    critical_speed,
    make_loop,
    nyquist_count,
    pade_closed_loop,
    pade_closed_loop_poles,
    phase_crossovers,
    seed_3_17,
    speed_loop,
    stable_gain_intervals,
)
from brakesim.analysis.plant import (
    Linearisation,
    open_loop_pole,
    slip_plant,
    slip_plant_from_vehicle,
    vehicle_for_plant,
    worst_case_point,
)

__all__ = [
    "AcrossSpeed",
    "Actuator",
    "Controller",
    "DoubleCorner",
    "Linearisation",
    "Loop",
    "across_speed",
    "analyse_loop",
    "caliper",
    "controller_from_pid",
    "critical_speed",
    "format_table",
    "gain_bounds",
    "kappa_from_plant",
    "kappa_worst_case",
    "load_design",
    "make_loop",
    "nyquist_count",
    "open_loop_pole",
    "pade_closed_loop",
    "pade_closed_loop_poles",
    "phase_crossovers",
    "pid_routh_bound",
    "relative_slip_gains",
    "run_analysis",
    "seed_3_17",
    "slip_plant",
    "slip_plant_from_vehicle",
    "speed_loop",
    "stability_bounds",
    "stable_gain_intervals",
    "vehicle_for_plant",
    "worst_case_point",
]
