"""Turn a :class:`~brakesim.scenario.Scenario` into a run: build, simulate, record.

``prepare(scenario)`` builds everything :func:`brakesim.sim.simulate` needs (a pure
function of the scenario); ``run_scenario(scenario, out_dir)`` runs it and writes
``summary.json``, ``run.mcap`` (streamed, so an interrupted or diverged run still leaves a
finished file), ``run.rrd`` and the plots.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from brakesim.actuator import EmbParams
from brakesim.control import make_controller
from brakesim.result import Result
from brakesim.road import Patch, Road
from brakesim.scenario import Scenario, ScenarioError, resolve_tir
from brakesim.sensors import SensorParams, Sensors
from brakesim.sim import YawHoldDriver, simulate, straight
from brakesim.tyre import Burckhardt, MagicFormula
from brakesim.vehicle import Vehicle, VehicleOverrides


def pedal_profile(p) -> Callable[[float], float]:
    """Pedal level 0..1 as a function of time for a :class:`~brakesim.scenario.BrakeProfile`.

    The function carries ``row``: the same profile as the numbers of the compiled twin
    (:func:`brakesim._fused_numba.pedal_level`), which the compiled stepping loop uses.
    """
    level, start, ramp = p.level, p.start_s, max(p.ramp_s, 1e-9)
    release = p.release_s
    row = [0.0 if p.profile == "none" else (2.0 if p.profile == "pulses" else 1.0),
           float(level), float(start), float(ramp),
           math.nan if release is None else float(release), float(p.period_s),
           float(p.on_s), float(p.count)]
    if p.profile == "none":
        def pedal(t: float) -> float:
            return 0.0
    elif p.profile in ("step", "ramp"):
        def pedal(t: float) -> float:
            if t < start:
                return 0.0
            x = level * min((t - start) / ramp, 1.0)
            if release is not None and t >= release:
                x = min(x, level * max(1.0 - (t - release) / ramp, 0.0))
            return x
    else:
        period, on, count = p.period_s, p.on_s, p.count

        def pedal(t: float) -> float:
            if t < start:
                return 0.0
            k = int((t - start) // period)
            if k >= count:
                return 0.0
            tau = t - start - k * period
            if tau < on:
                return level * min(tau / ramp, 1.0)
            return level * max(1.0 - (tau - on) / ramp, 0.0)

    pedal.row = row
    return pedal


def steer_profile(p) -> Callable[..., float]:
    """Road-wheel angle [rad] over time for a :class:`~brakesim.scenario.SteerProfile`."""
    a = math.radians(p.angle_deg)
    if p.profile == "yaw_hold":
        return YawHoldDriver(lambda t: a, k_yaw=p.yaw_gain, k_rate=p.yaw_rate_gain_s,
                             max_angle_rad=math.radians(p.max_angle_deg))
    if a == 0.0 and p.profile in ("constant", "ramp", "sine"):
        return straight
    if p.profile == "constant":
        return lambda t: a
    if p.profile == "ramp":
        start, ramp = p.start_s, max(p.ramp_s, 1e-9)
        return lambda t: 0.0 if t < start else a * min((t - start) / ramp, 1.0)
    w = 2 * math.pi * p.frequency_hz
    start = p.start_s
    return lambda t: 0.0 if t < start else a * math.sin(w * (t - start))


def _actuators(s: Scenario, wheels) -> dict[str, EmbParams]:
    base = {f.name: getattr(s.actuator, f.name) for f in dataclasses.fields(EmbParams)}
    out = {}
    for w in wheels:
        changes = dict(s.actuator.per_wheel.get(w, {}))
        unknown = set(changes) - set(base)
        if unknown:
            raise ScenarioError(
                f"{s.source}: actuator.per_wheel.{w}: unknown keys {sorted(unknown)}; allowed: "
                f"{', '.join(base)}"
            )
        try:
            out[w] = EmbParams(**{**base, **changes})
        except (TypeError, ValueError) as exc:
            raise ScenarioError(f"{s.source}: actuator.per_wheel.{w}: {exc}") from None
    for w in s.actuator.per_wheel:
        if w not in wheels:
            raise ScenarioError(f"{s.source}: actuator.per_wheel: no wheel {w!r} on this model; "
                                f"wheels are {', '.join(wheels)}")
    return out


def _tyre(s: Scenario):
    t = s.tyre
    if t.model == "burckhardt":
        return Burckhardt(s.road.surface, relaxation_length_x_m=t.relaxation_length_x_m,
                          relaxation_length_y_m=t.relaxation_length_y_m)
    path = resolve_tir(t.tir, s.base_dir)
    if path is None:
        raise ScenarioError(f"{s.source}: tyre.tir: no such .tir file {t.tir!r}")
    return MagicFormula.from_tir(path, inflation_pressure_pa=t.inflation_pressure_pa)


def _road(s: Scenario) -> Road:
    r = s.road
    return Road(r.surface, right=r.right, split_y_m=r.split_y_m,
                patches=[Patch(p.x_start_m, p.x_end_m, p.surface, p.side) for p in r.patches])


def _model_path(s: Scenario) -> str | Path:
    if s.model.endswith(".xml"):
        p = Path(s.model)
        return p if p.is_absolute() else s.base_dir / p
    return s.model


def controller_specs(s: Scenario, vehicle: Vehicle) -> dict[str, tuple[str, dict]]:
    """wheel -> (kind, params) after per-wheel and rear overrides."""
    out = {}
    for w in vehicle.wheels:
        spec = (s.control.kind, dict(s.control.params))
        if not w.is_front and s.control.rear is not None:
            spec = (s.control.rear.kind, dict(s.control.rear.params))
        if w.name in s.control.per_wheel:
            c = s.control.per_wheel[w.name]
            spec = (c.kind, dict(c.params))
        out[w.name] = spec
    for w in s.control.per_wheel:
        if w not in vehicle.wheel_names:
            raise ScenarioError(f"{s.source}: control.per_wheel: no wheel {w!r} on this model; "
                                f"wheels are {', '.join(vehicle.wheel_names)}")
    return out


def build_vehicle(s: Scenario) -> Vehicle:
    """The compiled vehicle of a scenario (model, timestep, overrides, actuators)."""
    overrides = VehicleOverrides(**dataclasses.asdict(s.vehicle))
    probe = Vehicle(_model_path(s), dt_s=s.sim.dt_s, overrides=overrides)
    return Vehicle(_model_path(s), dt_s=s.sim.dt_s, overrides=overrides,
                   actuators=_actuators(s, probe.wheel_names))


def prepare(s: Scenario, *, vehicle: Vehicle | None = None) -> dict[str, Any]:
    """Keyword arguments of :func:`brakesim.sim.simulate` for a scenario.

    ``vehicle`` reuses a vehicle built by :func:`build_vehicle` for a scenario with the
    same model, timestep, overrides and actuators (sweeps compile each model once).
    """
    if vehicle is None:
        vehicle = build_vehicle(s)
    pedal = pedal_profile(s.driver.brake)
    full = [s.driver.brake.front_torque_nm if w.is_front else s.driver.brake.rear_torque_nm
            for w in vehicle.wheels]

    last = [None, [0.0] * len(full)]  # the pedal level and torques of the last call

    def brake(t: float) -> list[float]:
        x = pedal(t)
        if x != last[0]:  # a new list only when the pedal moves (the loop only reads it)
            last[0], last[1] = x, [x * q for q in full]
        return last[1]

    # what the compiled loop needs to evaluate the same torques (brakesim.sim)
    brake.pedal_row = getattr(pedal, "row", None)
    brake.full_nm = list(full)
    brake.pedal_of = brake if brake.pedal_row is not None else None  # not a wrapper's

    controllers = {}
    for wheel, (kind, params) in controller_specs(s, vehicle).items():
        if kind == "none":
            continue
        is_front = next(w.is_front for w in vehicle.wheels if w.name == wheel)
        if kind != "rule_based" and kind != "none":
            # the FSM's Tdot_bMax is the EMB's rate limit unless the file sets it
            act = dict(params.get("activation") or {})
            emb = vehicle.actuator_params[wheel]
            act.setdefault("tb_rate_max", emb.rate_limit_nmps)
            if emb.release_rate_limit_nmps is not None:
                act.setdefault("tb_release_rate_max", emb.release_rate_limit_nmps)
            params = {**params, "activation": act}
        try:
            controllers[wheel] = make_controller(kind, params, wheel=wheel, is_front=is_front,
                                                 sample_time_s=s.control.sample_time_s)
        except ValueError as exc:
            raise ScenarioError(f"{s.source}: control ({wheel}, {kind}): {exc}") from None
    sensors = None
    if controllers:
        sp = s.sensors
        sensors = Sensors(
            SensorParams(omega_noise_std_radps=sp.omega_noise_radps,
                         encoder_teeth=sp.encoder_teeth, encoder_window_s=sp.encoder_window_s,
                         speed_source=sp.speed_source,
                         seed=sp.seed),
            sample_time_s=s.control.sample_time_s,
        )
    return {
        "vehicle": vehicle,
        "tyre": _tyre(s),
        "road": _road(s),
        "v0_mps": s.initial_speed_mps,
        "duration_s": s.sim.duration_s,
        "brake": brake,
        "steer": steer_profile(s.driver.steer),
        "controllers": controllers,
        "sensors": sensors,
        "settle_s": s.sim.settle_s,
        "stop_speed_mps": s.sim.stop_speed_mps,
        "stop_hold_s": s.sim.stop_hold_s,
        "select_low": [tuple(w.name for w in vehicle.wheels if not w.is_front)]
        if s.control.select_low_rear and sum(not w.is_front for w in vehicle.wheels) > 1 else [],
    }


class _Progress:
    """A one-line progress bar on stderr (only on a terminal, only for runs > 0.5 s)."""

    def __init__(self, name: str, total_s: float, enabled: bool) -> None:
        self.name, self.total, self.enabled = name, total_s, enabled and sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.shown = False

    def update(self, chunk: Result) -> None:
        if not self.enabled or not len(chunk.time_s):
            return
        if time.perf_counter() - self.t0 < 0.5:
            return
        frac = min(float(chunk.time_s[-1]) / self.total, 1.0)
        n = int(30 * frac)
        v = float(chunk.speed()[-1])
        sys.stderr.write(f"\r{self.name}: [{'#' * n}{'.' * (30 - n)}] t = "
                         f"{chunk.time_s[-1]:6.2f} s  v = {v:6.2f} m/s ")
        sys.stderr.flush()
        self.shown = True

    def done(self) -> None:
        if self.shown:
            sys.stderr.write("\n")


def run_scenario(s: Scenario, out_dir: str | Path | None = None, *, progress: bool = True,
                 outputs: bool = True) -> dict:
    """Run a scenario, write its outputs into ``out_dir``, return the summary dict."""
    from brakesim.metrics import summarize

    out = Path(out_dir) if out_dir is not None else Path("runs") / s.name
    kwargs = prepare(s)
    o = s.outputs
    written: dict[str, str] = {}
    bar = _Progress(s.name, s.sim.duration_s, progress)
    stream = None
    if outputs and o.mcap:
        from brakesim.record import McapStream

        out.mkdir(parents=True, exist_ok=True)
        stream = McapStream(rate_hz=o.rate_hz)
        try:
            stream.open(out / "run.mcap", kwargs["vehicle"].wheel_names,
                        has_control=list(kwargs["controllers"]), scenario_name=s.name,
                        metadata={"scenario_file": s.source, "model": s.model})
        except BaseException:
            stream.close("error: could not open the recording")
            raise
        written["mcap"] = str(out / "run.mcap")

    def on_chunk(chunk: Result) -> None:
        if stream is not None:
            stream.write_chunk(chunk)
        bar.update(chunk)

    t0 = time.perf_counter()
    result = None
    try:
        result = simulate(**kwargs, on_chunk=on_chunk, chunk_steps=1000)
    finally:
        if stream is not None:  # the file is finished whatever happened, with the status
            status = result.status if result is not None else "error"
            if result is not None and result.message:
                status = f"{status}: {result.message}"
            stream.close(status)
        bar.done()
    summary = summarize(result)
    summary = {"scenario": s.name, "scenario_file": s.source, "model": s.model, **summary}
    summary["controllers"] = {w: c.kind for w, c in kwargs["controllers"].items()}
    if outputs:
        out.mkdir(parents=True, exist_ok=True)
        if o.rrd:
            from brakesim.record import write_rrd

            write_rrd(result, out / "run.rrd", scenario_name=s.name)
            written["rrd"] = str(out / "run.rrd")
        if o.plots:
            from brakesim.record import write_plots

            written["plots"] = ", ".join(str(p) for p in write_plots(result, out,
                                                                     scenario_name=s.name))
        summary["outputs"] = written
        summary["run_wall_time_s"] = time.perf_counter() - t0
        if o.summary:
            (out / "summary.json").write_text(json.dumps(summary, indent=2, default=_json))
    summary["_result"] = result
    return summary


def _json(x):
    if hasattr(x, "item"):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def format_summary(summary: dict) -> str:
    """A short result table for the terminal."""

    def f(x, spec):
        return "-" if x is None else format(x, spec)

    lines = [
        f"{summary['scenario']}: {summary['status']}"
        + (f" ({summary['message']})" if summary.get("message") else ""),
        f"  stopping distance {f(summary['stopping_distance_m'], '.2f')} m in "
        f"{f(summary['stopping_time_s'], '.2f')} s from {f(summary['v_brake_mps'], '.2f')} m/s",
        f"  MFDD {f(summary['mfdd_mps2'], '.2f')} m/s^2, mean decel "
        f"{f(summary['mean_decel_mps2'], '.2f')} m/s^2, peak mu {f(summary['peak_mu'], '.3f')}, "
        f"adhesion utilisation {f(summary['adhesion_utilisation'], '.3f')}",
        "  wheel  controller    max slip  locked [s]  activations  slip RMS err",
    ]
    for name, w in summary["wheels"].items():
        lines.append(
            f"  {name:<6} {w.get('controller', 'none'):<13} {w['max_slip']:8.3f}  "
            f"{w['locked_time_s']:10.3f}  {w['abs_activations']:11d}  "
            f"{f(w['slip_rms_error'], '12.4f')}"
        )
    return "\n".join(lines)
