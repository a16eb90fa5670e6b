"""Design files and the full design analysis: ``run_analysis(design, out_dir)``.

A design file (YAML, optionally nested under a top-level ``design:`` key so that a scenario
can embed one; the design is then named after the scenario unless it has its own ``name``)
describes the slip loop to analyse:

```yaml
name: seed_example_3_17
plant: {rho_v: 0.3, gamma_v: -60.0}      # G = (rho_v/v)/(s + gamma_v/v); or derive it:
vehicle:                                 # optional; needed for the worst case over surfaces
  m_kg: 225.0                            # corner mass
  j_kgm2: 1.0                            # wheel inertia
  r_m: 0.3                               # rolling radius
  load_factor: 1.5                       # N = Fz/(m g)   (or fz_n: vertical load in N)
operating_point: {surface: dry_asphalt, slip: 0.62}   # where the vehicle is linearised;
                                         # slip: worst = the fastest unstable pole there
compare_operating_points:                # optional; more linearisations across speed
  - {surface: dry_asphalt, slip: 0.17, label: set-point}
surfaces: [dry_asphalt, wet_asphalt, ...]             # default: every Burckhardt surface
actuator: {bandwidth_radps: 70.0, delay_s: 0.010}
controller: {tuning: seed_3_17}          # a name of brakesim.control.PID_TUNINGS, or
                                         # {type: PID, K: ..., tau1_s, tau2_s, T_s}, with
                                         # optionally schedule_ref_speed_mps (K at that
                                         # speed, K(v) = K max(v, v_min)/v_ref) and
                                         # schedule_min_speed_mps (v_min, default 2.5)
speeds_mps: [2, 5, 10, 20, 30, 40]
requirements: {bandwidth_hz: [1.0, 10.0], v_on_mps: 2.5, v_max_mps: 40.0}
speed_sweep: {v_min_mps: 1.0, n: 40}     # the grid of the across-speed study
```

Without ``plant`` the loop uses the vehicle linearised at ``operating_point``. Optional
``nyquist_example`` (figure 3.6), ``bode`` (figures 3.7/3.8) and ``double_corner``
(section 3.8) blocks change the secondary studies; see ``_DEFAULTS``.

Every design is also analysed across speed (``brakesim.analysis.across_speed``): the
design plant and each of ``compare_operating_points`` on a log grid from
``speed_sweep.v_min_mps`` to ``requirements.v_max_mps``, the controller's gain at each
speed (its schedule applied), the critical speed, and the speed down to which the
bandwidth requirement holds from ``v_max_mps``, against ``v_on_mps``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from brakesim.analysis._friction import FRICTION_SOURCE, surface_names
from brakesim.analysis.across_speed import AcrossSpeed, across_speed
from brakesim.analysis.bounds import kappa_from_plant, kappa_worst_case, stability_bounds
from brakesim.analysis.double_corner import (
    DoubleCorner,
    gain_bounds,
    rear_transfer_functions,
    relative_slip_gains,
)
from brakesim.analysis.figures import bode, bode_ss, nyquist, pole_map, speed_figure
from brakesim.analysis.loop import (
    Actuator,
    Controller,
    analyse_loop,
    controller_from_pid,
    critical_speed,
    make_loop,
    speed_loop,
)
from brakesim.analysis.plant import (
    slip_plant,
    slip_plant_from_vehicle,
    vehicle_for_plant,
    worst_case_point,
)
from brakesim.control.pid import PID_TUNINGS

# number blocks: key -> (check, default); ... = required
_PLANT = {"rho_v": ("positive", ...), "gamma_v": ("", ...)}
_VEHICLE = {"m_kg": ("positive", ...), "j_kgm2": ("positive", ...), "r_m": ("positive", ...),
            "load_factor": ("positive", None), "fz_n": ("positive", None)}
_ACTUATOR = {"bandwidth_radps": ("positive", ...), "delay_s": ("nonneg", ...)}
_DOUBLE_CORNER = {**{f: ("positive", getattr(DoubleCorner(), f))
                     for f in ("m_kg", "j_kgm2", "r_m", "a_m", "b_m", "h_m")},
                  "lambda_f": ("", 0.05), "lambda_r": ("", 0.05)}
_DESIGN_KEYS = {"plant", "vehicle", "operating_point", "surfaces", "actuator", "controller",
                "speeds_mps", "requirements", "nyquist_example", "bode", "double_corner",
                "compare_operating_points", "speed_sweep"}
_SCHEDULE_KEYS = ("schedule_ref_speed_mps", "schedule_min_speed_mps")
# top-level keys of a scenario file (brakesim.scenario.Scenario) that a design never has
_SCENARIO_KEYS = {"model", "tyre", "road", "v0_kmh", "v0_mps", "driver", "control", "sensors",
                  "sim", "outputs"}
_DEFAULTS: dict[str, Any] = {
    "nyquist_example": {
        "K": 1000.0, "v_mps": 10.0,
        "actuators": [
            {"bandwidth_radps": 70.0, "delay_s": 0.010},
            {"bandwidth_radps": 70.0, "delay_s": 0.050},
            {"bandwidth_radps": 10.0, "delay_s": 0.010},
        ],
    },
    "bode": {"unstable_speeds_mps": [10.0, 20.0, 30.0, 40.0],
             "stable_speeds_mps": [40.0, 2.0]},
    # v_max_mps: the highest admissible speed, where the across-speed study starts
    "requirements": {"bandwidth_hz": [1.0, 10.0], "v_on_mps": 2.5, "v_max_mps": 40.0},
    "speed_sweep": {"v_min_mps": 1.0, "n": 40},
}


@dataclass(frozen=True)
class Vehicle:
    """Single-corner vehicle data: corner mass, wheel inertia, radius, load."""

    m_kg: float
    j_kgm2: float
    r_m: float
    load_factor: float | None = None
    fz_n: float | None = None

    @property
    def n(self) -> float:
        return self.load_factor if self.load_factor is not None else self.fz_n / (
            self.m_kg * 9.81)


@dataclass(frozen=True)
class OperatingPoint:
    """A further linearisation of the design's vehicle, analysed across speed."""

    label: str
    surface: str
    slip: float
    rho_v: float
    gamma_v: float
    source: str


@dataclass(frozen=True)
class Design:
    """A validated design file."""

    name: str
    path: str
    rho_v: float
    gamma_v: float
    plant_source: str
    vehicle: Vehicle | None
    surface: str | None
    slip: float | None
    surfaces: list[str]
    compare_points: list[OperatingPoint]
    actuator: Actuator
    controller: Controller
    controller_label: str
    speeds_mps: list[float]
    bandwidth_hz: tuple[float, float]
    v_on_mps: float
    v_max_mps: float
    sweep_v_min_mps: float
    sweep_n: int
    nyquist_k: float
    nyquist_v_mps: float
    nyquist_actuators: list[Actuator]
    bode_unstable_speeds: list[float]
    bode_stable_speeds: list[float]
    double_corner: DoubleCorner | None
    dc_point: dict[str, Any]


class _Reader:
    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, key: str, expected: str, got: Any) -> ValueError:
        return ValueError(f"{self.path}: key '{key}': expected {expected}, got {got!r}")

    def mapping(self, data: Any, key: str) -> dict:
        if not isinstance(data, dict):
            raise self.fail(key, "a mapping", data)
        return data

    def number(self, data: dict, key: str, where: str, check: str = "",
               default: Any = ...) -> float:
        """``data[key]`` as a float; ``check`` is "", "positive" or "nonneg"."""
        name = f"{where}.{key}" if where else key
        if key not in data:
            if default is ...:
                raise self.fail(name, "a number (missing)", None)
            return default
        val = data[key]
        if isinstance(val, bool) or not isinstance(val, int | float) or not math.isfinite(val):
            raise self.fail(name, "a finite number", val)
        if check == "positive" and val <= 0:
            raise self.fail(name, "a positive number", val)
        if check == "nonneg" and val < 0:
            raise self.fail(name, "a number >= 0", val)
        return float(val)

    def surface(self, val: Any, key: str) -> str:
        if val not in surface_names():
            raise self.fail(key, f"one of {', '.join(surface_names())}", val)
        return val

    def speeds(self, val: Any, key: str) -> list[float]:
        if not isinstance(val, list) or not val or not all(
                isinstance(v, int | float) and not isinstance(v, bool) and v > 0 for v in val):
            raise self.fail(key, "a non-empty list of positive speeds in m/s", val)
        return [float(v) for v in val]

    def numbers(self, data: Any, key: str, spec: dict[str, tuple[str, Any]],
                others: tuple[str, ...] = ()) -> dict[str, Any]:
        """The number block ``key`` (only the keys of ``spec`` and ``others``): each
        ``name: (check, default)`` of ``spec`` read by ``number``."""
        block = self.block(data, key, {*spec, *others})
        return {n: self.number(block, n, key, check, default)
                for n, (check, default) in spec.items()}

    def block(self, data: Any, key: str, allowed: set[str]) -> dict:
        """``data`` as the mapping ``key`` with only the ``allowed`` keys."""
        self.unknown(self.mapping(data, key), allowed, key)
        return data

    def unknown(self, data: dict, allowed: set[str], where: str) -> None:
        extra = sorted(set(data) - allowed)
        if extra:
            raise self.fail(f"{where}.{extra[0]}" if where else extra[0],
                            f"one of the keys {sorted(allowed)}", "unknown key")


def controller_label(c: Controller, name: str | None = None) -> str:
    """``seed_3_17 (PID K=12000)``; a schedule adds ``at v_ref m/s, K ~ v above v_min``."""
    text = f"{c.kind} K={c.k:g}"
    if c.scheduled:
        text += (f" at {c.schedule_ref_speed_mps:g} m/s, K ~ v above "
                 f"{c.schedule_min_speed_mps:g} m/s")
    return f"{name} ({text})" if name else text


def _tuning(rd: _Reader, name: Any) -> Controller:
    """The analysis controller of a named tuning of ``PID_TUNINGS`` (schedule included)."""
    if not isinstance(name, str) or name not in PID_TUNINGS:
        raise rd.fail("controller.tuning", f"one of {sorted(PID_TUNINGS)}", name)
    try:
        return controller_from_pid(PID_TUNINGS[name])
    except ValueError as err:
        raise rd.fail("controller.tuning", f"a tuning with integral action or a P ({err})",
                      name) from None


def _schedule(rd: _Reader, c: dict) -> dict[str, float]:
    """The optional gain schedule of an explicit controller: v_ref > 0 m/s (the speed at
    which K holds), v_min > 0 m/s (its floor, default 2.5); v_min alone is refused."""
    if "schedule_ref_speed_mps" not in c:
        if "schedule_min_speed_mps" in c:
            raise rd.fail("controller.schedule_min_speed_mps",
                          "schedule_ref_speed_mps (m/s) with it, the speed at which K holds",
                          "schedule_min_speed_mps alone")
        return {}
    return {"schedule_ref_speed_mps": rd.number(c, "schedule_ref_speed_mps", "controller",
                                                "positive"),
            "schedule_min_speed_mps": rd.number(c, "schedule_min_speed_mps", "controller",
                                                "positive", 2.5)}


def _controller(rd: _Reader, data: Any) -> tuple[Controller, str]:
    c = rd.mapping(data, "controller")
    if "tuning" in c:
        rd.unknown(c, {"tuning"}, "controller")
        ctrl = _tuning(rd, c["tuning"])
        return ctrl, controller_label(ctrl, str(c["tuning"]))
    kind = c.get("type")
    if kind not in ("P", "PI", "PID"):
        raise rd.fail("controller.type", "P, PI or PID (or a 'tuning' name)", kind)
    alias = {"tau1": "tau1_s", "tau2": "tau2_s", "T": "T_s", "tau": "tau1_s", "tau_s": "tau1_s"}
    c = {alias.get(k, k): v for k, v in c.items()}
    need = {"P": [], "PI": ["tau1_s"], "PID": ["tau1_s", "tau2_s", "T_s"]}[kind]
    rd.unknown(c, {"type", "K", *need, *_SCHEDULE_KEYS}, "controller")
    k = rd.number(c, "K", "controller", "positive")
    vals = {n: rd.number(c, n, "controller", "positive") for n in need}
    ctrl = Controller(kind, k, vals.get("tau1_s", 0.0), vals.get("tau2_s", 0.0),
                      vals.get("T_s", 0.0), **_schedule(rd, c))
    return ctrl, controller_label(ctrl)


def _actuator(rd: _Reader, data: Any, key: str) -> Actuator:
    return Actuator(**rd.numbers(data, key, _ACTUATOR))


def _read_yaml(path: str) -> Any:
    """The parsed YAML of ``path``; ``ValueError`` when it cannot be read or parsed."""
    from brakesim.yaml_io import load_file

    return load_file(path, "design")[0]


def _design_block(rd: _Reader, raw: Any) -> tuple[dict, str]:
    """The design mapping of a file and its default name.

    A scenario embeds its design under ``design:`` and names it; a plain design file is
    named after its stem. A scenario without a ``design:`` mapping is refused.
    """
    data = rd.mapping(raw, "<top level>")
    default_name = Path(rd.path).stem
    if "design" in data:
        if isinstance(data.get("name"), str):
            default_name = data["name"]  # a scenario's name names its embedded design
        data = rd.mapping(data["design"], "design")
    elif _SCENARIO_KEYS & set(data):
        raise ValueError(
            f"{rd.path}: this is a scenario file without a 'design:' mapping; add one (the keys "
            "of a design file, e.g. plant, vehicle, actuator, controller, speeds_mps) to "
            "analyse it"
        )
    rd.unknown(data, _DESIGN_KEYS | {"name", "description"}, "")
    return data, default_name


def _vehicle(rd: _Reader, data: dict) -> Vehicle | None:
    """The optional ``vehicle`` block (exactly one of ``load_factor`` and ``fz_n``)."""
    if "vehicle" not in data:
        return None
    v = rd.block(data["vehicle"], "vehicle", set(_VEHICLE))
    if ("load_factor" in v) == ("fz_n" in v):
        raise rd.fail("vehicle.load_factor", "exactly one of load_factor and fz_n", sorted(v))
    return Vehicle(**rd.numbers(v, "vehicle", _VEHICLE))


def _slip(rd: _Reader, op: dict, where: str, surface: str, vehicle: Vehicle | None) -> float:
    """``op['slip']``: a slip in [0, 1], or ``worst``: the slip of the fastest unstable
    open-loop pole (3.3) of the vehicle on ``surface`` (``worst_case_point``)."""
    if op.get("slip") == "worst":
        if vehicle is None:
            raise rd.fail(f"{where}.slip", "a number (slip: worst needs a vehicle block)",
                          "worst")
        return worst_case_point(load_factor=vehicle.n, m_kg=vehicle.m_kg,
                                j_kgm2=vehicle.j_kgm2, r_m=vehicle.r_m,
                                surfaces=[surface]).slip
    if isinstance(op.get("slip"), str):
        raise rd.fail(f"{where}.slip", "a slip in [0, 1] or 'worst'", op["slip"])
    slip = rd.number(op, "slip", where)
    if not 0.0 <= slip <= 1.0:
        raise rd.fail(f"{where}.slip", "a slip in [0, 1] or 'worst'", slip)
    return slip


def _operating_point(rd: _Reader, data: dict,
                     vehicle: Vehicle | None) -> tuple[str | None, float | None]:
    """``(surface, slip)`` of the optional ``operating_point`` block."""
    if "operating_point" not in data:
        return None, None
    op = rd.block(data["operating_point"], "operating_point", {"surface", "slip"})
    surface = rd.surface(op.get("surface"), "operating_point.surface")
    return surface, _slip(rd, op, "operating_point", surface, vehicle)


def _compare_points(rd: _Reader, data: dict, vehicle: Vehicle | None) -> list[OperatingPoint]:
    """The optional ``compare_operating_points`` list: the vehicle linearised (3.2) at each
    ``{surface, slip, label}`` (label optional)."""
    if "compare_operating_points" not in data:
        return []
    items = data["compare_operating_points"]
    if not isinstance(items, list) or not items:
        raise rd.fail("compare_operating_points",
                      "a non-empty list of {surface, slip, label} mappings", items)
    if vehicle is None:
        raise rd.fail("vehicle", "a vehicle block (compare_operating_points linearise it)",
                      None)
    out = []
    for n, item in enumerate(items):
        where = f"compare_operating_points[{n}]"
        op = rd.block(item, where, {"surface", "slip", "label"})
        surface = rd.surface(op.get("surface"), f"{where}.surface")
        slip = _slip(rd, op, where, surface, vehicle)
        label = op.get("label", f"{surface} at slip {slip:g}")
        if not isinstance(label, str):
            raise rd.fail(f"{where}.label", "a string", label)
        lin = slip_plant_from_vehicle(1.0, slip, surface, m_kg=vehicle.m_kg,
                                      j_kgm2=vehicle.j_kgm2, r_m=vehicle.r_m,
                                      load_factor=vehicle.n)
        out.append(OperatingPoint(label, surface, slip, lin.rho_v, lin.gamma_v,
                                  f"vehicle linearised on {surface} at slip {slip:g} "
                                  "(eq. 3.2)"))
    return out


def _plant(rd: _Reader, data: dict, vehicle: Vehicle | None, surface: str | None,
           slip: float | None) -> tuple[float, float, str]:
    """``(rho_v, gamma_v, source)``: the ``plant`` block, or the vehicle linearised (3.2)."""
    if "plant" in data:
        p = rd.numbers(data["plant"], "plant", _PLANT)
        return p["rho_v"], p["gamma_v"], "plant (rho_v, gamma_v) from the design file"
    if vehicle is not None and surface is not None:
        lin = slip_plant_from_vehicle(1.0, slip, surface, m_kg=vehicle.m_kg,
                                      j_kgm2=vehicle.j_kgm2, r_m=vehicle.r_m,
                                      load_factor=vehicle.n)
        worst = (" (slip: worst, the fastest unstable pole there)"
                 if data["operating_point"].get("slip") == "worst" else "")
        return lin.rho_v, lin.gamma_v, (f"vehicle linearised on {surface} at slip {slip:g}"
                                        f"{worst} (eq. 3.2)")
    raise rd.fail("plant", "a plant block, or vehicle + operating_point", None)


def _surfaces(rd: _Reader, data: dict) -> list[str]:
    """The ``surfaces`` list (default: every Burckhardt surface)."""
    if "surfaces" not in data:
        return surface_names()
    if not isinstance(data["surfaces"], list) or not data["surfaces"]:
        raise rd.fail("surfaces", "a non-empty list of surface names", data["surfaces"])
    return [rd.surface(s, "surfaces") for s in data["surfaces"]]


def _required(rd: _Reader, data: dict, key: str, expected: str) -> Any:
    """``data[key]``; a missing key fails with ``expected``."""
    if key not in data:
        raise rd.fail(key, expected, None)
    return data[key]


def _with_defaults(rd: _Reader, data: dict, key: str) -> dict:
    """The block ``key`` laid over its ``_DEFAULTS`` (only the default keys allowed)."""
    block = dict(_DEFAULTS[key])
    if key in data:
        block.update(rd.block(data[key], key, set(_DEFAULTS[key])))
    return block


def _double_corner(rd: _Reader, data: dict) -> tuple[DoubleCorner | None, dict[str, Any]]:
    """The optional ``double_corner`` block: its parameters and its operating point."""
    if "double_corner" not in data:
        return None, {}
    d = data["double_corner"]
    kw = rd.numbers(d, "double_corner", _DOUBLE_CORNER,
                    ("surface", "speeds_mps", "include_inertial_term"))
    inertial = d.get("include_inertial_term", True)
    if not isinstance(inertial, bool):
        raise rd.fail("double_corner.include_inertial_term", "true or false", inertial)
    point = {
        "lambda_f": kw.pop("lambda_f"),
        "lambda_r": kw.pop("lambda_r"),
        "surface": rd.surface(d.get("surface", "dry_asphalt"), "double_corner.surface"),
        "speeds_mps": rd.speeds(d.get("speeds_mps", [25.0, 15.0, 5.0]),
                                "double_corner.speeds_mps"),
    }
    return DoubleCorner(**kw, include_inertial_term=inertial), point


def load_design(path: str | Path) -> Design:
    """Read and validate a design YAML; ``ValueError`` naming file, key and expectation."""
    path = str(path)
    rd = _Reader(path)
    data, default_name = _design_block(rd, _read_yaml(path))
    vehicle = _vehicle(rd, data)
    surface, slip = _operating_point(rd, data, vehicle)
    rho_v, gamma_v, source = _plant(rd, data, vehicle, surface, slip)
    surfaces = _surfaces(rd, data)
    compare_points = _compare_points(rd, data, vehicle)
    actuator = _actuator(rd, _required(rd, data, "actuator",
                                       "a mapping with bandwidth_radps and delay_s"), "actuator")
    controller, label = _controller(
        rd, _required(rd, data, "controller", "a mapping (type P/PI/PID or tuning)"))
    speeds = rd.speeds(_required(rd, data, "speeds_mps",
                                 "a non-empty list of positive speeds in m/s"), "speeds_mps")
    req = _with_defaults(rd, data, "requirements")
    bw = req["bandwidth_hz"]  # [low_hz, high_hz]
    if not (isinstance(bw, list) and len(bw) == 2 and all(isinstance(x, int | float)
                                                           for x in bw) and bw[0] < bw[1]):
        raise rd.fail("requirements.bandwidth_hz", "[low_hz, high_hz] with low < high", bw)
    v_on = rd.number(req, "v_on_mps", "requirements", "positive")
    v_max = rd.number(req, "v_max_mps", "requirements", "positive")
    sweep = _with_defaults(rd, data, "speed_sweep")
    sweep_min = rd.number(sweep, "v_min_mps", "speed_sweep", "positive")
    n_sweep = sweep["n"]
    if isinstance(n_sweep, bool) or not isinstance(n_sweep, int) or n_sweep < 2:
        raise rd.fail("speed_sweep.n", "a whole number >= 2 of speeds", n_sweep)
    if v_on > v_max:
        raise rd.fail("requirements.v_on_mps",
                      f"a speed <= requirements.v_max_mps = {v_max:g} m/s", v_on)
    ny = _with_defaults(rd, data, "nyquist_example")
    if not isinstance(ny["actuators"], list) or not ny["actuators"]:
        raise rd.fail("nyquist_example.actuators", "a non-empty list of actuators",
                      ny["actuators"])
    ny_acts = [_actuator(rd, a, f"nyquist_example.actuators[{i}]")
               for i, a in enumerate(ny["actuators"])]
    bd = _with_defaults(rd, data, "bode")
    dc, dc_point = _double_corner(rd, data)
    return Design(
        name=str(data.get("name", default_name)), path=path, rho_v=rho_v, gamma_v=gamma_v,
        plant_source=source, vehicle=vehicle, surface=surface, slip=slip, surfaces=surfaces,
        compare_points=compare_points, v_max_mps=v_max, sweep_v_min_mps=sweep_min,
        sweep_n=n_sweep,
        actuator=actuator, controller=controller, controller_label=label, speeds_mps=speeds,
        bandwidth_hz=(float(bw[0]), float(bw[1])), v_on_mps=v_on,
        nyquist_k=rd.number(ny, "K", "nyquist_example", "positive"),
        nyquist_v_mps=rd.number(ny, "v_mps", "nyquist_example", "positive"),
        nyquist_actuators=ny_acts,
        bode_unstable_speeds=rd.speeds(bd["unstable_speeds_mps"], "bode.unstable_speeds_mps"),
        bode_stable_speeds=rd.speeds(bd["stable_speeds_mps"], "bode.stable_speeds_mps"),
        double_corner=dc, dc_point=dc_point,
    )


def _clean(x: Any) -> Any:
    """JSON-safe copy: inf/nan -> None, numpy scalars -> float."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, str):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


@dataclass
class _Study:
    """One part of the analysis: its keys of ``analysis.json``, figures written, findings."""

    block: dict[str, Any]
    figures: list[str] = field(default_factory=list)
    findings: list[str] = field(default_factory=list)


def _speed_study(d: Design) -> _Study:
    """The loop at every design speed: margins, bandwidth, critical speed, gain bounds
    (without actuator: for the loop plant, and worst case for the vehicle)."""
    plant_kw = {"rho_v": d.rho_v, "gamma_v": d.gamma_v}
    reports = [analyse_loop(speed_loop(v, controller=d.controller, actuator=d.actuator,
                                       **plant_kw), v) for v in d.speeds_mps]
    crit = critical_speed(controller=d.controller, actuator=d.actuator, **plant_kw)
    lo_hz, hi_hz = d.bandwidth_hz
    # an unstable closed loop has no bandwidth: reported as None
    bw_rows = [{"v_mps": r.v_mps, "stable": r.stable,
                "bandwidth_hz": r.bandwidth_hz if r.stable else None,
                "crossover_hz": r.crossover_rad_s / (2 * math.pi) if r.crossover_rad_s else None,
                "meets": r.stable and lo_hz <= r.bandwidth_hz <= hi_hz} for r in reports]
    bad = [row for row in bw_rows if not row["meets"]]
    findings = ["closed-loop -3 dB bandwidth outside the required "
                f"{lo_hz:g}-{hi_hz:g} Hz at v = "
                + ", ".join(f"{row['v_mps']:g} m/s ("
                            + (f"{row['bandwidth_hz']:.1f} Hz" if row["stable"] else "unstable")
                            + ")" for row in bad)
                ] if bad else []
    if crit.v_mps is not None and crit.v_mps > d.v_on_mps:
        findings.append(
            f"critical speed {crit.v_mps:.2f} m/s is above the activation threshold "
            f"v_on = {d.v_on_mps:g} m/s: the loop is unstable between them")
    bounds = {"plant": stability_bounds(kappa_from_plant(**plant_kw), controller=d.controller,
                                        rho_v=d.rho_v, speeds_mps=d.speeds_mps)}
    if (veh := d.vehicle) is not None:
        kw = kappa_worst_case(load_factor=veh.n, surfaces=d.surfaces, m_kg=veh.m_kg,
                              j_kgm2=veh.j_kgm2, r_m=veh.r_m)
        bounds["vehicle_worst_case"] = stability_bounds(
            kw, controller=d.controller, rho_v=veh.r_m / veh.j_kgm2, speeds_mps=d.speeds_mps)
    meets = bounds["plant"].get("meets", {})
    if meets.get("3.13") and not meets.get("exact_routh", True):
        findings.append("the PID meets (3.13)/(3.14) but not the exact Routh condition of "
                        "(3.12) at some speed")
    block = {
        "design": d.name,
        "design_file": d.path,
        "plant": {"rho_v": d.rho_v, "gamma_v": d.gamma_v, "source": d.plant_source,
                  "open_loop_unstable": d.gamma_v < 0},
        "actuator": asdict(d.actuator),
        "controller": {**asdict(d.controller), "label": d.controller_label,
                       "scheduled": d.controller.scheduled},
        "friction_source": FRICTION_SOURCE,
        "method": {
            "delay": "exact exp(-j w tau) for stability (Nyquist), margins, bandwidth, |T| "
                     "peak and figures; Pade order 5 (series of state-space blocks) only "
                     "for the closed-loop pole cross-check",
            "stability": "Nyquist Z = P + N_cw, D-contour indented around s = 0",
            "critical_speed": "log scan then bisection to 1e-3 m/s on the Nyquist verdict, "
                              "the controller's gain at each speed",
        },
        # an unstable closed loop has no frequency response: no bandwidth, no |T| peak;
        # gain_nmps: the controller's gain at that speed (its schedule applied)
        "speeds": [{**r.as_dict(), "gain_nmps": d.controller.gain_at(r.v_mps),
                    **({} if r.stable else dict.fromkeys(
                        ("bandwidth_hz", "t_peak", "t_peak_hz")))} for r in reports],
        "critical_speed_mps": crit.v_mps,
        "critical_speed": {"bracket_mps": crit.bracket, "note": crit.note,
                           "v_on_mps": d.v_on_mps,
                           "v_on_above_critical": (crit.v_mps is not None
                                                   and d.v_on_mps > crit.v_mps)},
        "bandwidth_requirement": {"range_hz": list(d.bandwidth_hz), "per_speed": bw_rows,
                                  "all_met": not bad},
        "stability_bounds": bounds,
    }
    return _Study(block, findings=findings)


def _across_speed_block(label: str, source: str, rho_v: float, gamma_v: float,
                        a: AcrossSpeed) -> dict:
    """One linearisation across speed, for ``analysis.json``."""
    return {"label": label, "source": source, "rho_v": rho_v, "gamma_v": gamma_v,
            "open_loop_unstable": gamma_v < 0,
            "critical_speed_mps": a.critical.v_mps,
            "critical_speed": {"bracket_mps": a.critical.bracket, "note": a.critical.note},
            "specification": a.specification.as_dict(),
            "per_speed": [p.as_dict() for p in a.points]}


def _spec_finding(d: Design, label: str, a: AcrossSpeed) -> str | None:
    """A finding when the bandwidth requirement does not hold from v_max down to v_on."""
    spec = a.specification
    if spec.holds_to_v_on:
        return None
    lo, hi = d.bandwidth_hz
    where = (f"fails at v_max = {spec.v_max_mps:g} m/s already ({spec.failure_below})"
             if spec.holds_down_to_mps is None else
             f"holds from {spec.v_max_mps:g} m/s down to {spec.holds_down_to_mps:.2f} m/s only "
             f"(below it: {spec.failure_below})")
    return (f"{label}: the {lo:g}-{hi:g} Hz bandwidth requirement {where}, not down to "
            f"v_on = {d.v_on_mps:g} m/s")


def _across_speed_study(d: Design, out: Path) -> _Study:
    """The design plant and the compared operating points across speed: the controller's
    gain at each speed, stability, margins, bandwidth, critical speed, specification."""
    points = [("design plant", d.plant_source, d.rho_v, d.gamma_v)]
    points += [(op.label, op.source, op.rho_v, op.gamma_v) for op in d.compare_points]
    kw = {"controller": d.controller, "actuator": d.actuator, "band_hz": d.bandwidth_hz,
          "v_on_mps": d.v_on_mps, "v_max_mps": d.v_max_mps,
          "v_min_mps": min(d.sweep_v_min_mps, d.v_on_mps), "n": d.sweep_n}
    studies = [(label, source, rho_v, gamma_v,
                across_speed(rho_v=rho_v, gamma_v=gamma_v, **kw))
               for label, source, rho_v, gamma_v in points]
    findings = [f for label, *_, a in studies if (f := _spec_finding(d, label, a))]
    for label, *_, a in studies[1:]:  # the design plant's critical speed: _speed_study
        if a.critical.v_mps is not None and a.critical.v_mps > d.v_on_mps:
            findings.append(f"{label}: critical speed {a.critical.v_mps:.2f} m/s is above "
                            f"v_on = {d.v_on_mps:g} m/s")
    c = d.controller
    unit = "N m per unit slip" if c.kind == "P" else "N m/s per unit slip"
    fig = speed_figure(out / "across_speed.png",
                       [(label, a) for label, *_, a in studies],
                       band_hz=d.bandwidth_hz, v_on_mps=d.v_on_mps, gain_unit=unit,
                       title=f"{controller_label(c)}, across speed (exact delay)")
    block = {"controller": d.controller_label,
             "gain_units": unit,
             "schedule": ({"ref_speed_mps": c.schedule_ref_speed_mps,
                           "min_speed_mps": c.schedule_min_speed_mps,
                           "gain_at_ref": c.k} if c.scheduled else None),
             "grid": {"v_min_mps": kw["v_min_mps"], "v_max_mps": d.v_max_mps, "n": d.sweep_n,
                      "spacing": "log, plus v_on"},
             "operating_points": [_across_speed_block(label, source, rho_v, gamma_v, a)
                                  for label, source, rho_v, gamma_v, a in studies]}
    return _Study({"across_speed": block}, [str(fig)], findings)


def _vehicle_study(d: Design, veh: Vehicle, out: Path) -> _Study:
    """The vehicle: worst-case pole, linearisation at the operating point, figure 3.5."""
    vk = {"m_kg": veh.m_kg, "j_kgm2": veh.j_kgm2, "r_m": veh.r_m}
    wc = worst_case_point(load_factor=veh.n, surfaces=d.surfaces, **vk)
    block: dict[str, Any] = {**asdict(veh), "load_factor_used": veh.n,
                             "rho_v_vehicle": veh.r_m / veh.j_kgm2,
                             "worst_case_pole": asdict(wc)}
    findings: list[str] = []
    if d.surface is not None:
        lin = slip_plant_from_vehicle(1.0, d.slip, d.surface, load_factor=veh.n, **vk)
        lin_mu = slip_plant_from_vehicle(1.0, d.slip, d.surface, load_factor=veh.n,
                                         include_mu_term=True, **vk)
        back = vehicle_for_plant(rho_v=d.rho_v, gamma_v=d.gamma_v, slip=d.slip,
                                 surface=d.surface, load_factor=veh.n, r_m=veh.r_m)
        block["operating_point"] = {
            "surface": d.surface, "slip": d.slip, "mu": lin.mu, "mu1": lin.mu1,
            "rho_v": lin.rho_v, "gamma_v": lin.gamma_v,
            "gamma_v_with_mu_term": lin_mu.gamma_v,
            "vehicle_reproducing_plant_at_this_r": back,
        }
        rel = abs(lin.gamma_v - d.gamma_v) / abs(d.gamma_v) if d.gamma_v else math.inf
        if "plant" in d.plant_source and (rel > 0.05 or
                                          abs(lin.rho_v - d.rho_v) > 0.05 * d.rho_v):
            # the vehicle at the operating point does not give the design's plant (> 5 % off)
            findings.append(
                f"the vehicle (m {veh.m_kg:g} kg, J {veh.j_kgm2:g} kg m^2, r {veh.r_m:g} m, "
                f"N {veh.n:g}) on {d.surface} at slip {d.slip:g} gives rho_v = "
                f"{lin.rho_v:.3g}, gamma_v = {lin.gamma_v:.4g}, not the plant's "
                f"{d.rho_v:g}, {d.gamma_v:g}; that plant needs m = {back['m_kg']:.1f} kg "
                f"with J = {back['j_kgm2']:.3g} kg m^2 at r = {veh.r_m:g} m")
    fig = pole_map(out / "fig3_5_pole_map.png", load_factor=veh.n, surfaces=d.surfaces, **vk)
    return _Study({"vehicle": block}, [str(fig)], findings)


def _nyquist_study(d: Design, out: Path) -> _Study:
    """Figure 3.6: the P controller with the nominal and the degraded actuators."""
    rows, loops = [], []
    p_ctrl = Controller("P", d.nyquist_k)
    plant_v = slip_plant(d.nyquist_v_mps, rho_v=d.rho_v, gamma_v=d.gamma_v)
    for act in d.nyquist_actuators:
        loop = make_loop(p_ctrl, act, plant_v)
        rep = analyse_loop(loop, d.nyquist_v_mps)
        label = f"tau {act.delay_s * 1e3:g} ms, omega_act {act.bandwidth_radps:g} rad/s"
        shown = (f"$\\tau$ = {act.delay_s * 1e3:g} ms, $\\omega_{{act}}$ = "
                 f"{act.bandwidth_radps:g} rad/s")
        loops.append((shown + (" (stable)" if rep.stable else " (unstable)"), loop))
        rows.append({"label": label, **asdict(act), "stable": rep.stable,
                     "closed_loop_rhp_poles": rep.nyquist.closed_loop_rhp_poles,
                     "pade_rhp_poles": rep.pade_rhp_poles,
                     "crossover_rad_s": rep.crossover_rad_s,
                     "phase_margin_deg": rep.phase_margin_deg,
                     "delay_margin_s": rep.delay_margin_s})
    findings = []
    if len(rows) >= 1 and not rows[0]["stable"]:
        findings.append(f"K = {d.nyquist_k:g} at {d.nyquist_v_mps:g} m/s is unstable with the "
                        "first (nominal) actuator of the Nyquist example")
    for row in rows[1:]:
        if row["stable"]:
            findings.append(f"K = {d.nyquist_k:g} at {d.nyquist_v_mps:g} m/s is still stable "
                            f"with the degraded actuator {row['label']}")
    fig = nyquist(out / "fig3_6_nyquist.png", loops,
                  title=f"$L = K\\,D(s)$, $K$ = {d.nyquist_k:g}, $v$ = {d.nyquist_v_mps:g} m/s "
                        "(exact delay)")
    block = {"K": d.nyquist_k, "v_mps": d.nyquist_v_mps, "cases": rows}
    return _Study({"nyquist_example": block}, [str(fig)], findings)


def _bode_study(d: Design, out: Path) -> _Study:
    """Figures 3.7/3.8: Bode across speeds of the unstable and the sign-flipped plant."""
    loops_u = [(f"v = {v:g} m/s", speed_loop(v, controller=d.controller, actuator=d.actuator,
                                             rho_v=d.rho_v, gamma_v=d.gamma_v))
               for v in d.bode_unstable_speeds]
    fig_u = bode(out / "fig3_7_bode_unstable.png", loops_u,
                 title=f"$L_1 = R\\,D$, $\\gamma_v$ = {d.gamma_v:g} (exact delay)")
    stable_kw = {"rho_v": d.rho_v, "gamma_v": abs(d.gamma_v)}
    rows, loops_s = [], []
    for v in d.bode_stable_speeds:
        loop = speed_loop(v, controller=d.controller, actuator=d.actuator, **stable_kw)
        rep = analyse_loop(loop, v)
        loops_s.append((f"v = {v:g} m/s ({'stable' if rep.stable else 'unstable'})", loop))
        rows.append({"v_mps": v, "stable": rep.stable,
                     "crossover_rad_s": rep.crossover_rad_s,
                     "phase_margin_deg": rep.phase_margin_deg,
                     "delay_margin_s": rep.delay_margin_s})
    crit = critical_speed(controller=d.controller, actuator=d.actuator, **stable_kw)
    fig_s = bode(out / "fig3_8_bode_stable.png", loops_s,
                 title=f"$L_2 = R\\,D_{{st}}$, $\\gamma_v$ = {abs(d.gamma_v):g} (exact delay)")
    block = {"gamma_v": abs(d.gamma_v), "speeds": rows, "critical_speed_mps": crit.v_mps}
    return _Study({"stable_plant": block}, [str(fig_u), str(fig_s)])


def _double_corner_study(d: Design, p: DoubleCorner, out: Path) -> _Study:
    """Section 3.8: gain bounds, relative-slip gains and figure 3.14 of the double corner."""
    pt = d.dc_point
    rows = relative_slip_gains(pt["speeds_mps"], pt["lambda_f"], pt["lambda_r"],
                               pt["surface"], p)
    block = {"parameters": asdict(p), "gain_bounds": gain_bounds(p, surfaces=d.surfaces),
             "operating_point": pt, "relative_slip": rows}
    sys_rel, sys_rr = [], []
    for v in pt["speeds_mps"]:
        tfs = rear_transfer_functions(v, pt["lambda_f"], pt["lambda_r"], pt["surface"], p)
        sys_rel.append((f"v = {v:g} m/s", tfs["G_rel"]))
        sys_rr.append((f"v = {v:g} m/s", tfs["G_rr"]))
    figs = [str(bode_ss(out / "fig3_14a_relative_slip.png", sys_rel,
                        title=r"$G_{\omega_f - \omega_r}$: $T_{b,r} \to \omega_f - \omega_r$",
                        unit="rad/s per N m")),
            str(bode_ss(out / "fig3_14b_rear_slip.png", sys_rr,
                        title=r"$G_{rr}$: $T_{b,r} \to \lambda_r$", unit="per N m"))]
    static = [r["G_rel_static_radps_per_nm"] for r in rows]
    printed = [r["G_rel_static_as_printed_3_30"] for r in rows]
    findings = []
    if p.j_kgm2 != 1.0 and any(abs(a - b) > 1e-3 * abs(a) for a, b in
                               zip(static, printed, strict=True)):
        findings.append(
            "G_{omega_f-omega_r}(0) = v/(r dPsi_r/dlambda_r); the printed (3.30) "
            f"v J/(r dPsi_rr) is J = {p.j_kgm2:g} kg m^2 times larger (dimensionally "
            "inconsistent with (3.21))")
    return _Study({"double_corner": block}, figs, findings)


def run_analysis(design_path: str | Path, out_dir: str | Path) -> dict:
    """Analyse a design file; write ``analysis.json`` and PNG figures into ``out_dir``.

    Returns the dict that was written. Per-speed entries (``speeds``) give stability
    (Nyquist with the exact delay, Pade-5 cross-check), crossover (rad/s), phase margin
    (deg), delay margin (s), -3 dB bandwidth of T (Hz) and peak |T|.
    """
    d = load_design(design_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    studies = [_speed_study(d), _across_speed_study(d, out)]
    if d.vehicle is not None:
        studies.append(_vehicle_study(d, d.vehicle, out))
    studies += [_nyquist_study(d, out), _bode_study(d, out)]
    if d.double_corner is not None:
        studies.append(_double_corner_study(d, d.double_corner, out))
    result: dict[str, Any] = {}
    for study in studies:
        result.update(study.block)
    result["figures"] = [f for study in studies for f in study.figures]
    result["findings"] = [f for study in studies for f in study.findings]
    result = _clean(result)
    with open(out / "analysis.json", "w", encoding="utf-8") as fh:
        json.dump(result, fh, indent=2)
    return result


def _fmt(x: Any, spec: str) -> str:
    """``x`` formatted with ``spec``; ``-`` for None, right-aligned to the spec's width."""
    if x is None:
        width = spec.split(".")[0].lstrip("<>^=+- 0")
        return "-".rjust(int(width)) if width.isdigit() else "-"
    return format(x, spec)


def format_table(result: dict) -> str:
    """Terminal summary of ``run_analysis``: one row per speed, the headline figures and
    the across-speed summary of each linearisation."""
    lines = [f"design {result['design']}: {result['controller']['label']}, "
             f"actuator {result['actuator']['bandwidth_radps']:g} rad/s, "
             f"{result['actuator']['delay_s'] * 1e3:g} ms; plant rho_v "
             f"{result['plant']['rho_v']:g}, gamma_v {result['plant']['gamma_v']:g}",
             f"{'v [m/s]':>8} {'stable':>7} {'K':>8} {'wc [rad/s]':>11} {'PM [deg]':>9} "
             f"{'DM [ms]':>8} {'GM [dB]':>8} {'GMlo[dB]':>8} {'BW [Hz]':>8} {'|T|max':>7}"]
    for s in result["speeds"]:
        dm = None if s["delay_margin_s"] is None else s["delay_margin_s"] * 1e3
        lines.append(f"{s['v_mps']:>8g} {('yes' if s['stable'] else 'NO'):>7} "
                     f"{_fmt(s['gain_nmps'], '8.0f')} "
                     f"{_fmt(s['crossover_rad_s'], '11.2f')} "
                     f"{_fmt(s['phase_margin_deg'], '9.1f')} {_fmt(dm, '8.2f')} "
                     f"{_fmt(s['gain_margin_db'], '8.1f')} "
                     f"{_fmt(s['lower_gain_margin_db'], '8.1f')} "
                     f"{_fmt(s['bandwidth_hz'], '8.2f')} {_fmt(s['t_peak'], '7.2f')}")
    cs = result["critical_speed_mps"]
    lines.append(f"critical speed: {_fmt(cs, '.3f')} m/s ({result['critical_speed']['note']})")
    across = result.get("across_speed")
    if across:
        g = across["grid"]
        lines.append(f"across speed ({g['n']} speeds {g['v_min_mps']:g}-{g['v_max_mps']:g} "
                     "m/s, the gain at each speed):")
        for op in across["operating_points"]:
            spec = op["specification"]
            lo, hi = spec["range_hz"]
            down = spec["holds_down_to_mps"]
            held = ("fails at v_max" if down is None else f"holds down to {down:.2f} m/s")
            rows = [r for r in op["per_speed"] if r["v_mps"] >= spec["v_on_mps"]]
            bws = [r["bandwidth_hz"] for r in rows if r["bandwidth_hz"] is not None]
            bw = (f"; bandwidth {min(bws):.2f}-{max(bws):.2f} Hz where stable above v_on"
                  if bws else "")
            lines.append(f"  {op['label']} (gamma_v {op['gamma_v']:.4g}): critical speed "
                         f"{_fmt(op['critical_speed_mps'], '.3f')} m/s; {lo:g}-{hi:g} Hz "
                         f"{held} (v_on {spec['v_on_mps']:g} m/s: "
                         f"{'met' if spec['holds_down_to_v_on'] else 'NOT met'}){bw}")
    lines.append("delay exact (exp(-jw tau)) for stability, margins and bandwidth; "
                 "Pade-5 only for the pole cross-check")
    for f in result.get("findings", []):
        lines.append(f"! {f}")
    return "\n".join(lines)
