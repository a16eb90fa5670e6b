"""Turn a :class:`~brakesim.scenario.Scenario` into a run: build, simulate, record.

``prepare(scenario)`` builds everything :func:`brakesim.sim.simulate` needs (a pure
function of the scenario: the vehicle, tyre, road, the driver's
:class:`~brakesim.driver.DriverBrake` and steering, the controllers and sensors);
``check(scenario, out)`` is everything a run checks before its first step (``brakesim
validate``); ``run_scenario(scenario, out)`` runs it, writes ``summary.json``,
``run.mcap`` (streamed, so an interrupted or diverged run still leaves a finished file),
``run.rrd`` (both at ``outputs.rate_hz``) and the plots into a temporary folder that
replaces ``out`` when complete (:mod:`brakesim.record.outdir`), and returns a
:class:`RunResult`. SIGINT and SIGTERM stop a run cleanly (:class:`StopSignals`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import brakesim.provenance as provenance
from brakesim.actuator import EmbParams
from brakesim.control import make_controller
from brakesim.control.fmu import FmuError, make_central_fmu, make_fmu_controller
from brakesim.driver import DriverBrake, Pedal, Steering, YawHoldDriver
from brakesim.export import SERIES_FILE  # the whole Result at the logging rate
from brakesim.record import outdir
from brakesim.record.outdir import OutputDir, OutputWriteError, check_target
from brakesim.result import Result
from brakesim.road import Patch, Road
from brakesim.scenario import (
    ControllerSpec,
    Scenario,
    ScenarioError,
    find_scenario,
    load_scenario,
    parse_override,
    resolve_tir,
)
from brakesim.sensors import Sensors
from brakesim.sim import RunOptions, simulate
from brakesim.tyre import Burckhardt, MagicFormula
from brakesim.vehicle import Vehicle, VehicleOverrides

# the provenance files and the series are brakesim's outputs too: a folder holding them
# (and the other outputs) may be replaced by a new run
# a run folder's files (replaced as a whole by the next run into it): outdir names them all
assert provenance.RUN_FILES | {SERIES_FILE} <= outdir.OUTPUT_NAMES
MAX_FOLDER_NAME = 80  # longer override-labelled folder names use a hash (default_out)


def steering(p) -> Steering | YawHoldDriver:
    """The driver's steering of a :class:`~brakesim.scenario.SteerProfile`: a
    :class:`~brakesim.driver.YawHoldDriver` for ``yaw_hold``, else a
    :class:`~brakesim.driver.Steering`."""
    if p.profile == "yaw_hold":
        return YawHoldDriver.from_profile(p)
    return Steering.from_profile(p)


def driver_brake(s: Scenario, vehicle: Vehicle) -> DriverBrake:
    """The driver's brake of a scenario: its pedal times the full-pedal torque of each
    wheel of ``vehicle`` (front or rear)."""
    b = s.driver.brake
    return DriverBrake(Pedal.from_profile(b), [b.front_torque_nm if w.is_front
                                               else b.rear_torque_nm for w in vehicle.wheels])


def _check_wheels(s: Scenario, section: str, named, wheels) -> None:
    """Every wheel ``named`` by ``section.per_wheel`` is one of the model's ``wheels``."""
    for w in named:
        if w not in wheels:
            raise ScenarioError(f"{s.source}: {section}.per_wheel: no wheel {w!r} on this "
                                f"model; wheels are {', '.join(wheels)}")


def _actuators(s: Scenario, wheels) -> dict[str, EmbParams]:
    _check_wheels(s, "actuator", s.actuator_per_wheel, wheels)
    return {w: s.actuator_per_wheel.get(w, s.actuator) for w in wheels}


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


def controller_specs(s: Scenario, vehicle: Vehicle) -> dict[str, ControllerSpec]:
    """wheel -> its controller after the rear and per-wheel overrides."""
    out = {}
    for w in vehicle.wheels:
        spec = s.control.spec
        if not w.is_front and s.control.rear is not None:
            spec = s.control.rear
        out[w.name] = s.control.per_wheel.get(w.name, spec)
    _check_wheels(s, "control", s.control.per_wheel, vehicle.wheel_names)
    return out


def _controller_mapping(spec: ControllerSpec, emb: EmbParams,
                        wheel: tuple[float, float]) -> dict[str, Any]:
    """The parameter mapping of ``make_controller`` for one wheel: the spec's params, with
    the activation's rate limits following the wheel's EMB, and its wheel inertia and
    radius (``wheel``: J in kg m^2, r in m) the model's, where the file set none."""
    if spec.params is None:
        return {}
    params = dataclasses.asdict(spec.params)
    act = params.get("activation")
    if isinstance(act, dict) and spec.kind != "rule_based":
        if "activation.tb_rate_max" not in spec.explicit_keys:
            act["tb_rate_max"] = emb.rate_limit_nmps  # the FSM's Tdot_bMax is the EMB's
        if (emb.release_rate_limit_nmps is not None
                and "activation.tb_release_rate_max" not in spec.explicit_keys):
            act["tb_release_rate_max"] = emb.release_rate_limit_nmps
        for key, value in zip(("wheel_inertia_kgm2", "wheel_radius_m"), wheel, strict=True):
            if key in act and f"activation.{key}" not in spec.explicit_keys:
                act[key] = value
    return params


def reads_imu(s: Scenario) -> bool:
    """Whether a scenario's sensing reads the inertial sensor: some wheel has a controller
    and the vehicle speed is the Kalman estimate (the only law that reads it)."""
    kinds = {s.control.kind, *(c.kind for c in s.control.per_wheel.values())}
    if s.control.rear is not None:
        kinds.add(s.control.rear.kind)
    return s.sensors.speed_source == "kalman" and kinds != {"none"}


def build_vehicle(s: Scenario) -> Vehicle:
    """The compiled vehicle of a scenario (model, timestep, overrides, actuators; the
    inertial sensor's accelerometer and gyro only when the sensing reads them,
    :func:`reads_imu`)."""
    overrides = VehicleOverrides(**dataclasses.asdict(s.vehicle))
    probe = Vehicle(_model_path(s), dt_s=s.sim.dt_s, overrides=overrides, imu=False)
    return Vehicle(_model_path(s), dt_s=s.sim.dt_s, overrides=overrides,
                   actuators=_actuators(s, probe.wheel_names), imu=reads_imu(s))


def prepare(s: Scenario, *, vehicle: Vehicle | None = None) -> dict[str, Any]:
    """Keyword arguments of :func:`brakesim.sim.simulate` for a scenario.

    ``vehicle`` reuses a vehicle built by :func:`build_vehicle` for a scenario with the
    same model, timestep, overrides and actuators (sweeps compile each model once).
    """
    if vehicle is None:
        vehicle = build_vehicle(s)
    controllers = {}
    ecu = None  # a central FMU: one instance, a channel per wheel
    for wheel, spec in controller_specs(s, vehicle).items():
        if spec.kind == "none":
            continue
        is_front = next(w.is_front for w in vehicle.wheels if w.name == wheel)
        central = spec.kind == "fmu" and spec.params.layout == "central"
        try:
            if central:
                if ecu is None:  # every wheel's controller (the loader refuses others)
                    ecu = make_central_fmu(spec.params, base_dir=s.base_dir,
                                           wheels=vehicle.wheel_names,
                                           sample_time_s=s.control.sample_time_s)
                controllers[wheel] = ecu.channels[wheel]
                continue
            if spec.kind == "fmu":  # an FMU instance per wheel, the host loop runs it
                controllers[wheel] = make_fmu_controller(
                    spec.params, base_dir=s.base_dir, wheel=wheel,
                    sample_time_s=s.control.sample_time_s)
                continue
            params = _controller_mapping(spec, vehicle.actuator_params[wheel],
                                         vehicle.wheel_spin(wheel))
            controllers[wheel] = make_controller(spec.kind, params, wheel=wheel,
                                                 is_front=is_front,
                                                 sample_time_s=s.control.sample_time_s)
        except (ValueError, FmuError) as exc:
            where = "central fmu" if central else f"{wheel}, {spec.kind}"
            raise ScenarioError(f"{s.source}: control ({where}): {exc}") from None
    sensors = None
    if controllers:
        sensors = Sensors(s.sensors, sample_time_s=s.control.sample_time_s)
    return {
        "vehicle": vehicle,
        "tyre": _tyre(s),
        "road": _road(s),
        "v0_mps": s.initial_speed_mps,
        "duration_s": s.sim.duration_s,
        "brake": driver_brake(s, vehicle),
        "steer": steering(s.driver.steer),
        "controllers": controllers,
        "sensors": sensors,
        "options": RunOptions(settle_s=s.sim.settle_s, stop_speed_mps=s.sim.stop_speed_mps,
                              stop_hold_s=s.sim.stop_hold_s,
                              expect_stop=s.sim.expect_stop),
        "select_low": [tuple(w.name for w in vehicle.wheels if not w.is_front)]
        if s.control.select_low_rear and sum(not w.is_front for w in vehicle.wheels) > 1 else [],
    }


class _Progress:
    """A one-line progress bar on stderr (only on a terminal, only for runs > 0.5 s).

    The fraction done is the larger of the speed lost, ``(v0 - v)/(v0 - v_stop)`` with
    ``v_stop`` the speed below which a stop ends (``sim.stop_speed_mps``), and the time
    simulated over ``sim.duration_s``: a stop reaches 100 % when it comes to rest, a
    manoeuvre that ends moving when its time is up (:meth:`finish` draws the last frame
    full for a run that ended so, status ``ok`` or ``incomplete``)."""

    after_s = 0.5  # wall time before the bar shows [s]

    def __init__(self, name: str, s: Scenario, enabled: bool) -> None:
        self.name, self.enabled = name, enabled and sys.stderr.isatty()
        self.total_s, self.v0 = s.sim.duration_s, s.initial_speed_mps
        self.v_stop = s.sim.stop_speed_mps
        self.t0 = time.perf_counter()
        self.shown = False
        self.frac = 0.0

    def fraction(self, t_s: float, v_mps: float) -> float:
        """The fraction done after ``t_s`` simulated at speed ``v_mps`` (never going back)."""
        by_time = t_s / self.total_s if self.total_s > 0 else 1.0
        span = self.v0 - self.v_stop
        by_speed = (self.v0 - v_mps) / span if span > 0 else 1.0
        self.frac = max(self.frac, min(max(by_time, by_speed, 0.0), 1.0))
        return self.frac

    def update(self, chunk: Result) -> None:
        if not self.enabled or not len(chunk.time_s):
            return
        t, v = float(chunk.time_s[-1]), float(chunk.speed()[-1])
        self._draw(self.fraction(t, v), t, v)

    def _draw(self, frac: float, t: float, v: float) -> None:
        if time.perf_counter() - self.t0 < self.after_s:
            return
        n = int(30 * frac)
        sys.stderr.write(f"\r{self.name}: [{'#' * n}{'.' * (30 - n)}] {100 * frac:3.0f} %  "
                         f"t = {t:6.2f} s  v = {v:6.2f} m/s ")
        sys.stderr.flush()
        self.shown = True

    def finish(self, result: Result) -> None:
        """The last frame: full when the run ended as runs end (at rest, or with its time
        up: status ``ok`` or ``incomplete``), where it stopped otherwise."""
        if self.shown and len(result.time_s):
            t, v = float(result.time_s[-1]), float(result.speed()[-1])
            ended = result.status in ("ok", "incomplete")
            self._draw(1.0 if ended else self.fraction(t, v), t, v)

    def done(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
            self.shown = False


@dataclass(frozen=True)
class RunResult:
    """What :func:`run_scenario` gives back."""

    result: Result  # the simulated stop
    summary: dict[str, Any]  # KPIs and run facts, as written to summary.json
    paths: dict[str, Path]  # output name (summary, mcap, rrd, plots, forces) -> file written
    signal: int | None = None  # the signal (SIGINT, SIGTERM) that stopped the run, if any


STOP_SIGNALS = ("SIGINT", "SIGTERM")  # the signals that stop a run cleanly
_ACTIVE: list[StopSignals] = []  # the installed handlers, outermost first


class StopSignals:
    """SIGINT and SIGTERM stop a run cleanly, used as a context manager around it.

    While installed (main thread only; elsewhere it does nothing), the first of these
    signals is recorded (:attr:`signum`) and the run stops at its next chunk of samples
    (:meth:`check`, called after each chunk is recorded, raises ``KeyboardInterrupt``,
    which the stepping loop turns into the status ``interrupted``); every later signal is
    ignored until the outputs are closed. On exit the outermost context restores the
    previous handlers and, with ``then="redeliver"``, delivers a recorded signal again to
    them (so a program's own SIGTERM handling, or Python's ``KeyboardInterrupt``, follows
    once the files are finished); with ``then="ignore"`` (a command about to exit with
    the signal's status) a recorded signal leaves both signals ignored instead. Nested
    contexts share the outermost one's record.
    """

    def __init__(self, *, then: str = "redeliver") -> None:
        if then not in ("redeliver", "ignore"):
            raise ValueError(f"then must be 'redeliver' or 'ignore', got {then!r}")
        self.then = then
        self._signum: int | None = None
        self._raised = False
        self._previous: dict[int, Any] = {}
        self._outer: StopSignals | None = None

    @property
    def signum(self) -> int | None:
        """The first stop signal received, ``None`` before one."""
        return self._outer.signum if self._outer is not None else self._signum

    def __enter__(self) -> StopSignals:
        self._installed = threading.current_thread() is threading.main_thread()
        if not self._installed:  # signals reach the main thread only: nothing to do
            return self
        if _ACTIVE:
            self._outer = _ACTIVE[0]
        else:
            for name in STOP_SIGNALS:
                sig = getattr(signal, name, None)
                if sig is not None:
                    self._previous[sig] = signal.signal(sig, self._handle)
        _ACTIVE.append(self)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self._signum is None:
            self._signum = signum
            os.write(2, f"\n{signal.Signals(signum).name}: stopping the run and finishing "
                        "its outputs (further signals are ignored until they are "
                        "closed)\n".encode())

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` once after a stop signal (no-op otherwise)."""
        owner = self._outer or self
        if owner._signum is not None and not owner._raised:
            owner._raised = True
            raise KeyboardInterrupt

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self._installed:
            return
        _ACTIVE.remove(self)
        ignore = self._signum is not None and self.then == "ignore"
        for sig, handler in self._previous.items():
            signal.signal(sig, signal.SIG_IGN if ignore else handler)
        if self._signum is not None and self.then == "redeliver" and self._previous:
            signal.raise_signal(self._signum)


def _simulate(kwargs: dict[str, Any], stream: Any, bar: _Progress, stop: StopSignals,
              where: Path) -> Result:
    """:func:`brakesim.sim.simulate` of ``kwargs``, streaming each chunk into ``stream``
    (an open :class:`~brakesim.record.McapStream` or ``None``), which is finished with the
    run's status whatever happens; a failed write raises :class:`OutputWriteError`."""

    def on_chunk(chunk: Result) -> None:
        if stream is not None:
            with _writing(where):
                stream.write_chunk(chunk)
        bar.update(chunk)
        if not chunk.energy:  # a chunk while the run goes on (the last carries the energy)
            stop.check()

    result = None
    try:
        options = dataclasses.replace(kwargs["options"], on_chunk=on_chunk, chunk_steps=1000)
        result = simulate(**{**kwargs, "options": options})
        bar.finish(result)
    except BaseException:
        if stream is not None:  # not a truthful output: finished only to be removed
            with contextlib.suppress(OSError):
                stream.close("error: the run raised")
        raise
    finally:
        bar.done()
    if stream is not None:  # the file is finished with the status
        status = f"{result.status}: {result.message}" if result.message else result.status
        with _writing(where):
            stream.close(status)
    return result


@contextlib.contextmanager
def _writing(where: Path):
    """Turn an ``OSError`` of writing the outputs into :class:`OutputWriteError`."""
    try:
        yield
    except OutputWriteError:
        raise
    except OSError as exc:
        name = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        raise OutputWriteError(f"could not write the outputs in {where}: "
                               f"{exc.strerror or exc}{name}") from exc


def _summary(s: Scenario, kwargs: dict[str, Any], result: Result) -> dict[str, Any]:
    from brakesim.metrics import summarize

    summary = {"scenario": s.name, "scenario_file": s.source, "model": s.model,
               **summarize(result)}
    summary["controllers"] = {w: c.kind for w, c in kwargs["controllers"].items()}
    if kwargs["controllers"]:  # what the controllers measured with
        summary["sensing"] = dataclasses.asdict(s.sensors)
    engine = getattr(result, "engine", None)
    if engine is not None:
        summary["engine"] = engine
        summary["engine_reason"] = getattr(result, "engine_reason", None)
    summary["friction_drops"] = _friction_drops(kwargs["vehicle"], result)
    return summary


def _friction_drops(vehicle: Vehicle, result: Result) -> list[dict[str, Any]]:
    """Every drop of friction under a braked wheel, its lock against the EMB's bound with
    the spin-up (:func:`brakesim.friction_drop.friction_drops`)."""
    from brakesim.friction_drop import friction_drops

    embs = {w: vehicle.actuator_params[w] for w in result.wheels if w in
            vehicle.actuator_params}
    if len(embs) != len(result.wheels):
        return []
    inertias = {w: vehicle.wheel_spin(w)[0] for w in result.wheels}
    return friction_drops(result, embs, inertias_kgm2=inertias)


def _write_files(s: Scenario, result: Result, summary: dict[str, Any], od: OutputDir,
                 paths: dict[str, Path], t0: float, scenario_yaml: str) -> None:
    """run.rrd (its document showing ``scenario_yaml``, the resolved scenario), the plots
    and summary.json (last, with the run's wall time since ``t0``) into ``od.tmp``;
    ``paths`` and ``summary["outputs"]`` name them where they will be, in ``od.target``."""
    o, tmp, target = s.outputs, od.tmp, od.target
    with _writing(target):
        if o.rrd:
            from brakesim.record import write_rrd

            write_rrd(result, tmp / "run.rrd", scenario_name=s.name, rate_hz=o.rate_hz,
                      summary=summary, scenario_yaml=scenario_yaml)
            paths["rrd"] = target / "run.rrd"
        if o.plots:
            from brakesim.record import write_plots

            for p in write_plots(result, tmp, scenario_name=s.name):
                paths[Path(p).stem] = target / Path(p).name
        summary["outputs"] = {name: str(p) for name, p in paths.items()
                              if name in ("mcap", "rrd")}
        plots = [str(p) for name, p in paths.items() if name not in ("mcap", "rrd")]
        if plots:
            summary["outputs"]["plots"] = ", ".join(plots)
        summary["run_wall_time_s"] = time.perf_counter() - t0
        if o.summary:
            with open(tmp / "summary.json", "w") as f:
                f.write(json.dumps(summary, indent=2, default=_json))
                f.flush()
                os.fsync(f.fileno())
            paths["summary"] = target / "summary.json"


def _safe(text: str) -> str:
    """``text`` with every character but letters, digits and ``._=+,-`` made ``_``."""
    return re.sub(r"[^A-Za-z0-9._=+,-]", "_", text)


def default_out(s: Scenario, overrides: Sequence[str] = ()) -> Path:
    """Where a scenario's outputs go without ``--out``: ``runs/<name>/``; with ``--set``
    overrides (other than ``name=``), ``runs/<name>+<key>=<value>+.../`` with each
    character but letters, digits and ``._=+,-`` replaced by ``_``, or
    ``runs/<name>-<8 hex digits>/`` (the SHA-256 of the overrides, in order) when that
    name would be longer than :data:`MAX_FOLDER_NAME` characters."""
    label = [o.strip() for o in overrides if parse_override(o)[0] != "name"]
    if not label:
        return Path("runs") / s.name
    name = _safe("+".join([s.name, *label]))
    if len(name) > MAX_FOLDER_NAME or name.startswith("."):
        digest = hashlib.sha256("\n".join(label).encode()).hexdigest()[:8]
        name = f"{_safe(s.name)}-{digest}"
    return Path("runs") / name


def check_outputs(s: Scenario, out: str | Path | None = None) -> None:
    """The checks of a scenario's output folder ``out`` (default :func:`default_out`) made
    before its run, when it writes files
    (:func:`brakesim.record.outdir.check_target`); raises
    :class:`~brakesim.record.outdir.OutputLocationError` (a ``ValueError``)."""
    if _writes_files(s):
        check_target(Path(out) if out is not None else default_out(s))


def check(s: Scenario, out: str | Path | None = None) -> dict[str, Any]:
    """Everything a run checks before its first step, without running or writing: the
    scenario builds (:func:`prepare`, whose keyword arguments are returned) and its
    output folder can be used (:func:`check_outputs`). Raises ``ValueError`` (a
    :class:`~brakesim.scenario.ScenarioError` or an
    :class:`~brakesim.record.outdir.OutputLocationError`)."""
    kwargs = prepare(s)
    check_outputs(s, out)
    return kwargs


def _writes_files(s: Scenario) -> bool:
    o = s.outputs
    return bool(o.summary or o.mcap or o.rrd or o.plots)


def run_scenario(scenario: Scenario | str | Path, out: str | Path | None = None, *,
                 progress: bool = True, outputs: bool = True, overrides: Sequence[str] = (),
                 command: str | None = None, rerun_of: dict | None = None) -> RunResult:
    """Run a scenario and write its outputs into ``out`` (default :func:`default_out`:
    ``runs/<name>/``, or a name that says which overrides were applied).

    ``scenario`` is a loaded :class:`~brakesim.scenario.Scenario`, a scenario file or the
    name of a shipped one (``"dry_100kmh"``, :func:`~brakesim.scenario.find_scenario`).
    ``overrides`` are ``key.path=value`` texts: applied when loading a file or name; for a
    loaded scenario, the overrides it was loaded with (recorded, not applied again).
    ``command`` is the command line to record (default: this process's ``sys.argv``),
    ``rerun_of`` what a re-run was made from (:func:`rerun_from`).

    The outputs are those ``scenario.outputs`` enables (``summary.json``, ``run.mcap``
    streamed as the run goes, ``run.rrd``, the plots) and, whenever a run writes files,
    its provenance (:mod:`brakesim.provenance`: ``scenario.resolved.yaml``,
    ``provenance.json``, ``inputs/``) and ``series.npz`` (the whole Result,
    :mod:`brakesim.export`); ``outputs=False`` writes nothing.
    They are written into a temporary folder beside ``out`` that replaces ``out`` once
    complete (:class:`~brakesim.record.outdir.OutputDir`: a folder locked against a
    second writer, holding nothing but brakesim's outputs). A bad location raises
    :class:`~brakesim.record.outdir.OutputLocationError` before the run; a failed write
    :class:`~brakesim.record.outdir.OutputWriteError`, leaving ``out`` as it was.

    SIGINT and SIGTERM stop the run at its next chunk of samples (:class:`StopSignals`):
    the outputs are finished with the status ``interrupted`` and what was simulated, then
    the signal goes on to the handler there was before (under the ``brakesim`` command,
    which handles it itself, the run returns with :attr:`RunResult.signal` set).

    The summary is :func:`brakesim.metrics.summarize` of the result with the scenario's
    name, file, model and controllers, the loop that ran it (``engine``,
    ``engine_reason``) when the result says, and the ``provenance`` record.
    """
    if isinstance(scenario, Scenario):
        s = scenario
    else:
        s = load_scenario(find_scenario(scenario), overrides)
    target = Path(out) if out is not None else default_out(s, overrides)
    kwargs = check(s, target) if outputs else prepare(s)
    prov = provenance.record(s, overrides, command=command, rerun_of=rerun_of)
    bar = _Progress(s.name, s, progress)
    with StopSignals() as stop:
        if not (outputs and _writes_files(s)):
            result = _simulate(kwargs, None, bar, stop, target)
            return _finished(s, kwargs, result, {}, stop, prov)
        with OutputDir(target) as od:
            for left in od.stale:
                print(f"note: {left} was left by a run of {target} that was killed; its "
                      "run.mcap reads with a streaming reader (remove the folder when done)",
                      file=sys.stderr)
            paths: dict[str, Path] = {}
            t0 = time.perf_counter()
            with _writing(target):
                resolved = provenance.write_files(s, prov, od.tmp)
            stream = None
            if s.outputs.mcap:
                stream = _open_stream(s, kwargs, od.tmp / "run.mcap", target, prov)
                paths["mcap"] = target / "run.mcap"
            result = _simulate(kwargs, stream, bar, stop, target)
            run = _finished(s, kwargs, result, paths, stop, prov)
            with _writing(target):
                result.save(od.tmp / SERIES_FILE)
            _write_files(s, result, run.summary, od, paths, t0, resolved)
            paths.update({"resolved": od.target / provenance.RESOLVED_FILE,
                          "provenance": od.target / provenance.PROVENANCE_FILE,
                          "series": od.target / SERIES_FILE})
            od.commit()
            return run


def _open_stream(s: Scenario, kwargs: dict[str, Any], path: Path, target: Path,
                 prov: dict[str, Any]) -> Any:
    """An open :class:`~brakesim.record.McapStream`; its ``brakesim`` metadata (strings)
    holds the provenance record JSON-encoded and its content hash."""
    from brakesim.record import McapStream

    stream = McapStream(rate_hz=s.outputs.rate_hz)
    try:
        with _writing(target):
            stream.open(path, kwargs["vehicle"].wheel_names,
                        has_control=list(kwargs["controllers"]), scenario_name=s.name,
                        metadata={"scenario_file": s.source, "model": s.model,
                                  "content_hash": prov["content_hash"],
                                  "provenance": json.dumps(prov, sort_keys=True)})
    except BaseException:
        with contextlib.suppress(OSError):
            stream.close("error: could not open the recording")
        raise
    return stream


def _finished(s: Scenario, kwargs: dict[str, Any], result: Result, paths: dict[str, Path],
              stop: StopSignals, prov: dict[str, Any]) -> RunResult:
    summary = _summary(s, kwargs, result)
    summary["provenance"] = prov
    signum = stop.signum
    if signum is not None:
        summary["stopped_by"] = signal.Signals(signum).name
    return RunResult(result=result, summary=summary, paths=paths, signal=signum)


def _json(x):
    if hasattr(x, "item"):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def format_summary(summary: dict) -> str:
    """A short result table for the terminal. The first line gives the status and, when
    the summary has ``warnings``, how many; each is printed after the wheel table on a
    line of its own that starts with ``WARNING``."""

    def f(x, spec):
        return "-" if x is None else format(x, spec)

    warnings = summary.get("warnings") or []
    mu_mean = summary.get("peak_mu_mean")
    lines = [
        f"{summary['scenario']}: {summary['status']}"
        + (f" ({summary['message']})" if summary.get("message") else "")
        + (f" -- {len(warnings)} WARNING{'S' if len(warnings) > 1 else ''}, listed below the "
           "wheel table" if warnings else ""),
        f"  stopping distance {f(summary['stopping_distance_m'], '.2f')} m in "
        f"{f(summary['stopping_time_s'], '.2f')} s from {f(summary['v_brake_mps'], '.2f')} m/s",
        f"  MFDD {f(summary['mfdd_mps2'], '.2f')} m/s^2, mean decel "
        f"{f(summary['mean_decel_mps2'], '.2f')} m/s^2, adhesion utilisation "
        f"{f(summary['adhesion_utilisation'], '.3f')}",
        f"  peak mu {f(summary['peak_mu'], '.3f')} at the brake start"
        + (f", {mu_mean:.3f} on average over the MFDD window" if mu_mean is not None else ""),
        "  wheel  controller    max slip  locked [s]  above [m/s]  activations  slip RMS err"
        "  osc +-  osc Hz",
    ]
    for name, w in summary["wheels"].items():
        lines.append(
            f"  {name:<6} {w.get('controller', 'none'):<13} {w['max_slip']:8.3f}  "
            f"{w['locked_time_s']:10.3f}  {w['lock_above_mps']:11.2f}  "
            f"{w['abs_activations']:11d}  "
            f"{f(w['slip_rms_error'], '12.4f')}  {f(w.get('slip_oscillation'), '.3f'):>6}  "
            f"{f(w.get('slip_oscillation_hz'), '.1f'):>6}"
        )
    lines += [f"  WARNING: {text}" for text in warnings]
    for d in summary.get("friction_drops") or []:
        if d["lock_s"] > 0.0 and d.get("lock_over_bound") is not None:
            lines.append(f"  {d['wheel']} {d['from_surface']} -> {d['to_surface']} at "
                         f"{d['t_s']:.2f} s: locked {d['lock_s']:.3f} s, "
                         f"{d['lock_over_bound']:.2f}x the EMB's bound "
                         f"{d['lock_bound_s']:.3f} s")
    sensing, est = summary.get("sensing"), summary.get("speed_estimate")
    if sensing:
        teeth = sensing["encoder_teeth"]
        lines.append(f"  sensing {sensing['preset']}: "
                     + (f"{teeth}-tooth tone ring, " if teeth else "true wheel speeds, ")
                     + f"vehicle speed {sensing['speed_source']}")
    if est and est.get("max_error_rel") is not None:
        line = (f"  speed estimate above {est['above_mps']:g} m/s: RMS error "
                f"{100 * est['rms_error_rel']:.2f} %, max {100 * est['max_error_rel']:.2f} % "
                f"({est['max_error_mps']:.3f} m/s)")
        if est.get("anchor_events"):
            line += f"; re-anchored {est['anchor_events']}x, {est['anchor_time_s']:.2f} s"
        lines.append(line)
    return "\n".join(lines)


def rerun_checks(folder: str | Path) -> tuple[Scenario, dict[str, Any], list[str]]:
    """The scenario of a run folder (its ``scenario.resolved.yaml``), its provenance
    record, and warnings: a brakesim version other than the recorded one, a model or tyre
    file whose contents differ from the recorded SHA-256, a content hash that differs."""
    folder = Path(folder)
    prov = provenance.read_record(folder)
    resolved = folder / provenance.RESOLVED_FILE
    if not resolved.is_file():
        raise ScenarioError(f"{folder}: no {provenance.RESOLVED_FILE}, so the run cannot be "
                            "reproduced from this folder")
    s = load_scenario(resolved)
    notes = []
    then = prov.get("versions", {}).get("brakesim")
    now = provenance.versions()["brakesim"]
    if then != now:
        notes.append(f"{folder} was run with brakesim {then}, this is brakesim {now}: the "
                     "results may differ")
    inputs = provenance.input_files(s)
    recorded = prov.get("inputs", {})
    for f in inputs:
        was = recorded.get(f.role, {}).get("sha256")
        if was != f.sha256:
            notes.append(f"{f.role} file {f.path} differs from the one {folder} was run "
                         f"with (SHA-256 {f.sha256[:12]}..., recorded {str(was)[:12]}...)")
    h = provenance.content_hash(provenance.resolved_data(s, inputs), inputs)
    if h != prov.get("content_hash"):
        notes.append(f"{folder}: the scenario and its files hash to {h}, the run recorded "
                     f"{prov.get('content_hash')}: this is not the same run")
    return s, prov, notes


def rerun_out(folder: str | Path) -> Path:
    """Where :func:`rerun_from` writes without ``out``: ``<folder>-rerun`` beside it."""
    folder = Path(folder)
    return folder.parent / f"{folder.name}-rerun"


def rerun_from(folder: str | Path, out: str | Path | None = None, *, progress: bool = True,
               command: str | None = None) -> RunResult:
    """Run again, into ``out`` (default :func:`rerun_out`), the run kept in ``folder``,
    from its ``scenario.resolved.yaml`` and the model and tyre files it names (the
    shipped ones, or the copies in ``inputs/``). The warnings of :func:`rerun_checks` go
    to stderr. On the same brakesim and dependencies the series and KPIs are the same, bit
    for bit; the new folder's provenance names the folder in ``rerun_of``."""
    s, prov, notes = rerun_checks(folder)
    for note in notes:
        print(f"warning: {note}", file=sys.stderr)
    target = Path(out) if out is not None else rerun_out(folder)
    return run_scenario(s, target, progress=progress, command=command,
                        rerun_of={"folder": str(folder), "content_hash": prov["content_hash"],
                                  "overrides": prov.get("overrides", []),
                                  "brakesim": prov.get("versions", {}).get("brakesim")})
