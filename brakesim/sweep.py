"""Parameter sweeps: many stops of one base scenario, run locally or on a Dask cluster.

A sweep file (YAML) names a base scenario and the points to run::

    name: robustness                  # output folder runs/sweep_<name>/ by default
    description: one line
    base: ../dry_100kmh_no_abs.yaml   # relative to the sweep file, or a shipped name
    set:                              # fixed overrides of every point (dotted paths)
      control.kind: slip_pid
    grid:                             # Cartesian product of these lists
      road.surface: [dry_asphalt, wet_asphalt, snow]
    random:                           # seeded random design, crossed with the grid
      samples: 40
      seed: 1
      params:
        v0_kmh: {low: 40, high: 160}              # uniform in [low, high]
        actuator.delay_s: {low: 0.005, high: 0.05, step: 0.001}  # rounded to a multiple
        control.params.setpoint: {choices: [0.06, 0.09, 0.12]}
        vehicle.mass_kg: {scale: {low: 0.8, high: 1.2}}  # x the base value (+-20 %)

Points are every grid combination times every random sample (a grid alone, or a random
design alone, is fine). ``scale`` multiplies the base scenario's value of the field; for
``vehicle.mass_kg``, ``vehicle.cog_height_m`` and ``vehicle.wheel_inertia_kgm2`` left unset in
the scenario it multiplies the model's own value. Every point is validated before anything
runs (:func:`load_sweep`): an error names the sweep file, the key and the point.

Each point has a stable ``run_id`` (a hash of the base scenario file name and the point's
overrides), so re-running a sweep into the same folder skips the runs already recorded in
its journal ``runs.jsonl`` (one JSON object per line, flushed as each run finishes). Rows
hold the run id, the overrides (one column per dotted path), ``status`` (``ok``,
``diverged``, ``error``, ...), ``message``, the KPIs of :func:`brakesim.metrics.summarize`
flattened (``wheels.FL.max_slip``) and a few stability figures from the time series
(``max_yaw_deg``, ``max_lateral_m``, ``locked_wheels``). At the end the table is written as
``sweep.csv`` and ``sweep.parquet`` (when pyarrow is installed) and ``sweep.png`` plots the
stopping distance and the adhesion utilisation against every swept parameter.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import itertools
import json
import os
import random
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import yaml

from brakesim.scenario import ScenarioError, load_scenario, scenario_to_dict

JOURNAL = "runs.jsonl"
#: statuses of journal rows that a resumed sweep runs again (the run itself never finished)
RETRY = frozenset({"interrupted", "worker_failed"})
_SPEC_KEYS = ("name", "description", "base", "set", "grid", "random")
_RANDOM_KEYS = ("samples", "seed", "params")
_MODEL_DEFAULTS = ("vehicle.mass_kg", "vehicle.cog_height_m", "vehicle.wheel_inertia_kgm2")


# --------------------------------------------------------------------------- the spec
@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep: its id, its position and its overrides (dotted path -> value)."""

    run_id: str
    index: int
    overrides: Mapping[str, Any]


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the base scenario file, fixed overrides and the points."""

    name: str
    source: str  # the sweep file
    base: Path  # base scenario file
    fixed: Mapping[str, Any]  # ``set``: overrides of every point
    swept: tuple[str, ...]  # dotted paths that vary between points, in file order
    points: tuple[SweepPoint, ...]
    description: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict)

    def overrides(self, point: SweepPoint) -> dict[str, Any]:
        """All overrides of one point: the fixed ones, then the point's own."""
        return {**self.fixed, **point.overrides}


def _override_text(key: str, value: Any) -> str:
    return f"{key}={json.dumps(value)}"  # JSON is YAML: the loader reads it back exactly


def _find_base(name: str, sweep_dir: Path) -> Path | None:
    from importlib import resources

    candidates = [sweep_dir / name, sweep_dir / f"{name}.yaml", Path(name)]
    for d in (Path(str(resources.files("brakesim"))) / "scenarios",
              Path(__file__).resolve().parent.parent / "scenarios"):
        candidates += [d / name, d / f"{name}.yaml"]
    for c in candidates:
        if c.is_file():
            return c
    return None


def _model_value(base: Path, fixed: Mapping[str, Any], key: str) -> float:
    """The model's own value of a vehicle field (the scenario leaves it unset)."""
    from brakesim.runner import prepare

    s = load_scenario(base, [_override_text(k, v) for k, v in fixed.items()])
    vehicle = prepare(s)["vehicle"]
    if key == "vehicle.mass_kg":
        return vehicle.mass_kg
    m = vehicle.model
    if key == "vehicle.wheel_inertia_kgm2":
        body = vehicle.wheels[0].body
        return float(m.body_inertia[body][1])
    import mujoco

    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return float(vehicle.com(d)[2])


def _lookup(data: Mapping[str, Any], key: str) -> Any:
    node: Any = data
    for k in key.split("."):
        if not isinstance(node, Mapping) or k not in node:
            return None
        node = node[k]
    return node


def _sample(where: str, spec: Any, rng: random.Random, base_value: Callable[[], float]) -> Any:
    if not isinstance(spec, Mapping):
        raise ScenarioError(f"{where}: expected a mapping {{low, high}}, {{choices: [...]}} or "
                            f"{{scale: {{low, high}}}}, got {spec!r}")
    keys = set(spec)
    if "choices" in spec:
        if keys - {"choices"} or not isinstance(spec["choices"], list) or not spec["choices"]:
            raise ScenarioError(f"{where}: choices must be a non-empty list, alone")
        return rng.choice(spec["choices"])
    scale = "scale" in spec
    body = spec["scale"] if scale else spec
    if scale and keys - {"scale"}:
        raise ScenarioError(f"{where}: unknown keys {sorted(keys - {'scale'})} beside scale")
    if not isinstance(body, Mapping):
        raise ScenarioError(f"{where}: expected a mapping {{low, high}}, got {body!r}")
    unknown = set(body) - {"low", "high", "step"}
    if unknown or "low" not in body or "high" not in body:
        raise ScenarioError(f"{where}: expected keys low, high (and optionally step), got "
                            f"{sorted(body)}")
    lo, hi, step = body["low"], body["high"], body.get("step")
    for name, v in (("low", lo), ("high", hi), ("step", step)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise ScenarioError(f"{where}.{name}: expected a number, got {v!r}")
    if not hi >= lo:
        raise ScenarioError(f"{where}: high ({hi}) must be >= low ({lo})")
    x = rng.uniform(float(lo), float(hi))
    if scale:
        x *= base_value()
    if step:
        x = round(round(x / step) * step, 12)
    return x


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file; every point's scenario is checked before any run."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such sweep file")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: a sweep is a mapping of keys {', '.join(_SPEC_KEYS)}")
    return sweep_from_dict(data, source=str(path), base_dir=path.parent)


def sweep_from_dict(data: Mapping[str, Any], *, source: str = "<sweep>",
                    base_dir: Path | None = None) -> SweepSpec:
    """Build and validate a :class:`SweepSpec` from plain data (see the module docstring)."""
    base_dir = base_dir or Path.cwd()
    unknown = [k for k in data if k not in _SPEC_KEYS]
    if unknown:
        raise ScenarioError(f"{source}: {unknown[0]}: unknown key; allowed keys are "
                            f"{', '.join(_SPEC_KEYS)}")
    if "base" not in data or not isinstance(data["base"], str):
        raise ScenarioError(f"{source}: base: expected the base scenario (a path relative to the "
                            "sweep file, or a shipped name)")
    base = _find_base(data["base"], base_dir)
    if base is None:
        raise ScenarioError(f"{source}: base: no such scenario {data['base']!r}")
    fixed = data.get("set") or {}
    grid = data.get("grid") or {}
    rnd = data.get("random")
    for key, value in (("set", fixed), ("grid", grid)):
        if not isinstance(value, dict):
            raise ScenarioError(f"{source}: {key}: expected a mapping of dotted paths")
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            raise ScenarioError(f"{source}: grid.{k}: expected a non-empty list of values")
    random_params: dict[str, Any] = {}
    samples, seed = 0, 0
    if rnd is not None:
        if not isinstance(rnd, dict):
            raise ScenarioError(f"{source}: random: expected a mapping of {_RANDOM_KEYS}")
        bad = [k for k in rnd if k not in _RANDOM_KEYS]
        if bad:
            raise ScenarioError(f"{source}: random.{bad[0]}: unknown key; allowed keys are "
                                f"{', '.join(_RANDOM_KEYS)}")
        samples, seed = rnd.get("samples", 0), rnd.get("seed", 0)
        for k, v in (("samples", samples), ("seed", seed)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ScenarioError(f"{source}: random.{k}: expected a whole number >= 0, "
                                    f"got {v!r}")
        random_params = rnd.get("params") or {}
        if not isinstance(random_params, dict):
            raise ScenarioError(f"{source}: random.params: expected a mapping of dotted paths")
        if samples == 0 and random_params:
            raise ScenarioError(f"{source}: random.samples: expected > 0 with random params")
    both = set(grid) & set(random_params)
    if both:
        raise ScenarioError(f"{source}: {sorted(both)[0]}: swept by both grid and random")
    name = data.get("name") or Path(source).stem
    # the base scenario as data, for scale factors
    base_scenario = load_scenario(base, [_override_text(k, v) for k, v in fixed.items()]) \
        if fixed else load_scenario(base)
    base_data = scenario_to_dict(base_scenario)
    model_values: dict[str, float] = {}

    def base_value_of(key: str) -> Callable[[], float]:
        def get() -> float:
            v = _lookup(base_data, key)
            if v is None and key == "v0_kmh":
                return base_scenario.initial_speed_mps * 3.6
            if v is None and key in _MODEL_DEFAULTS:
                if key not in model_values:
                    model_values[key] = _model_value(base, fixed, key)
                return model_values[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ScenarioError(f"{source}: random.params.{key}: scale needs a numeric base "
                                    f"value, the base scenario has {v!r}")
            return float(v)

        return get

    rng = random.Random(seed)
    draws = []
    for _ in range(samples):
        draws.append({k: _sample(f"{source}: random.params.{k}", spec, rng, base_value_of(k))
                      for k, spec in random_params.items()})
    combos = [dict(zip(grid, values, strict=True)) for values in
              itertools.product(*grid.values())] if grid else [{}]
    draws = draws or [{}]
    points = []
    seen: dict[str, int] = {}
    base_tag = base.name
    for i, (g, r) in enumerate(itertools.product(combos, draws)):
        over = {**g, **r}
        digest = hashlib.sha1(
            json.dumps([base_tag, fixed, over], sort_keys=True, default=str).encode()
        ).hexdigest()[:12]
        n = seen.get(digest, 0)
        seen[digest] = n + 1
        run_id = f"r{digest}" + (f"-{n}" if n else "")
        points.append(SweepPoint(run_id=run_id, index=i, overrides=over))
    spec = SweepSpec(name=str(name), source=source, base=base, fixed=dict(fixed),
                     swept=tuple(grid) + tuple(random_params), points=tuple(points),
                     description=str(data.get("description", "")))
    for p in spec.points:
        validate_point(spec, p)
    return spec


def validate_point(spec: SweepSpec, point: SweepPoint) -> None:
    """Check one point's scenario without running MuJoCo; ``ScenarioError`` names the key."""
    from brakesim.actuator import EmbParams
    from brakesim.control import make_controller

    over = spec.overrides(point)
    where = f"{spec.source}: point {point.index} ({point.run_id})"
    try:
        s = load_scenario(spec.base, [_override_text(k, v) for k, v in over.items()])
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    try:
        a = s.actuator
        EmbParams(a.bandwidth_radps, a.delay_s, a.rate_limit_nmps,
                  a.max_torque_nm).delay_samples(s.sim.dt_s)
    except ValueError as exc:
        raise ScenarioError(f"{where}: actuator: {exc}") from None
    specs = [("control", s.control.kind, s.control.params, True)]
    if s.control.rear is not None:
        specs.append(("control.rear", s.control.rear.kind, s.control.rear.params, False))
    for w, c in s.control.per_wheel.items():
        specs.append((f"control.per_wheel.{w}", c.kind, c.params, w.startswith("F")))
    for key, kind, params, front in specs:
        if kind == "relative_slip" and front:
            front = False  # checked against a rear wheel; front wheels are checked at run time
        try:
            make_controller(kind, params, wheel="?", is_front=front,
                            sample_time_s=s.control.sample_time_s)
        except ValueError as exc:
            raise ScenarioError(f"{where}: {key}.params: {exc}") from None


# --------------------------------------------------------------------------- one run
def flatten(summary: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested KPI dict -> flat ``{"wheels.FL.max_slip": ...}``."""
    out: dict[str, Any] = {}
    for k, v in summary.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def stability_figures(result) -> dict[str, Any]:
    """Figures of a stop beyond :func:`summarize`: yaw [deg], lateral drift [m], locked wheels."""
    import numpy as np

    yaw = np.abs(result.yaw_rad)
    y = np.abs(result.y_m - result.y_m[0]) if len(result.y_m) else np.zeros(0)
    return {
        "max_yaw_deg": float(np.degrees(yaw.max())) if len(yaw) else None,
        "max_lateral_m": float(y.max()) if len(y) else None,
    }


def row_from_result(task: Mapping[str, Any], result) -> dict[str, Any]:
    """The table row of one finished run: id, overrides, status, KPIs."""
    from brakesim.metrics import summarize

    summary = summarize(result)
    row: dict[str, Any] = {"run_id": task["run_id"], "index": task["index"]}
    row.update(task["overrides"])
    row["status"] = summary.pop("status")
    row["message"] = summary.pop("message")
    row.update(flatten(summary))
    row.update(stability_figures(result))
    row["locked_wheels"] = sum(1 for w in summary["wheels"].values()
                               if w["locked_time_s"] > 0.0)
    return row


def run_task(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one sweep point (a pure function of ``task``): never raises, returns its row.

    ``task`` holds ``run_id``, ``index``, ``base`` (scenario path), ``overrides`` (the
    point's own) and ``fixed``. Exceptions become a row with ``status = "error"``.
    """
    from brakesim.runner import prepare
    from brakesim.sim import simulate

    t0 = time.perf_counter()
    over = {**task["fixed"], **task["overrides"]}
    try:
        s = load_scenario(task["base"], [_override_text(k, v) for k, v in over.items()])
        result = simulate(**prepare(s))
        row = row_from_result(task, result)
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # a failure is a row, never lost
        row = {"run_id": task["run_id"], "index": task["index"], **task["overrides"],
               "status": "error", "message": f"{type(exc).__name__}: {exc}"}
    row["run_wall_time_s"] = time.perf_counter() - t0
    row["worker_pid"] = os.getpid()
    return row


#: overrides that change a stop's model structure, timestep, settling or controller period:
#: points are ordered by them before they are split into batches, so that a batch holds few
#: structural groups (``brakesim.batch`` steps one group at a time)
_STRUCTURE_KEYS = ("model", "sim.dt_s", "sim.settle_s", "actuator.delay_s",
                   "actuator.per_wheel", "control.sample_time_s")


def _lists(x: Any) -> Any:
    """Plain data as YAML gives it: tuples become lists."""
    if isinstance(x, Mapping):
        return {k: _lists(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_lists(v) for v in x]
    return x


class _Loader:
    """``load_scenario(base, overrides)`` with the base file read once: the overrides are
    applied to the base scenario's data and checked by ``scenario_from_dict``. The first
    point of each base is also loaded from the file and the fast path is used only if both
    scenarios are equal. A base file that changed on disk is read again."""

    def __init__(self) -> None:
        self._data: dict[tuple, dict | None] = {}

    def load(self, base: str, over: Mapping[str, Any]):
        texts = [_override_text(k, v) for k, v in over.items()]
        try:
            st = os.stat(base)
            key = (base, st.st_mtime_ns, st.st_size)
        except OSError:  # load_scenario says what is wrong with the name
            return load_scenario(base, texts)
        if key not in self._data:
            s = load_scenario(base, texts)
            data = _lists(scenario_to_dict(load_scenario(base)))
            data.pop("source", None)
            try:
                same = self._apply(base, data, texts) == s
            except ScenarioError:
                same = False
            self._data[key] = data if same else None
            return s
        data = self._data[key]
        if data is None:
            return load_scenario(base, texts)
        return self._apply(base, data, texts)

    @staticmethod
    def _apply(base: str, data: dict, texts: Sequence[str]):
        import copy

        from brakesim.scenario import parse_override, scenario_from_dict

        d = copy.deepcopy(data)
        for text in texts:
            key, value = parse_override(text)
            node = d
            *head, last = key.split(".")
            for part in head:
                node = node.setdefault(part, {})
                if not isinstance(node, dict):
                    raise ScenarioError(f"{key}: not a mapping")
            node[last] = value
        return scenario_from_dict(d, source=str(base))


class _Vehicles:
    """The vehicles of the last ``size`` distinct vehicle definitions (model file and its
    stamp, timestep, vehicle and actuator sections) compiled in this process (each holds
    its MjData, 15 MB for the full car): the stops of a sweep that
    differ in speed, road or controller share one; a sweep over a continuous mass range does
    not fill the memory."""

    def __init__(self, size: int = 8) -> None:
        from collections import OrderedDict

        self.size = size
        self._v: OrderedDict[str, Any] = OrderedDict()

    def prepare(self, s) -> dict[str, Any]:
        """``runner.prepare(s)`` on the cached vehicle of ``s`` (compiled when new)."""
        from brakesim.batch import VehicleCache
        from brakesim.runner import prepare

        key = VehicleCache.key(s)
        vehicle = self._v.pop(key, None)
        kwargs = prepare(s, vehicle=vehicle)
        self._v[key] = kwargs["vehicle"]
        while len(self._v) > self.size:
            self._v.popitem(last=False)
        return kwargs


#: per worker process, kept from one job to the next
_PROCESS_LOADER = _Loader()
_PROCESS_VEHICLES = _Vehicles()


def run_tasks_compiled(tasks: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The rows of :func:`run_task` for ``tasks``, one ``sim.simulate`` each with what this
    process has already built: the base scenario parsed once (overrides applied to its
    data), the vehicle compiled once per definition (again when a file changed).
    ``simulate`` then runs the compiled stepping loop whenever the stop allows it. The rows
    are those of :func:`run_task` (compared in the tests); a point that fails here runs
    again with :func:`run_task`, which makes it its error row. Rows come in the order of
    ``tasks``."""
    from brakesim.sim import simulate

    rows = []
    for task in tasks:
        t0 = time.perf_counter()
        over = {**task["fixed"], **task["overrides"]}
        try:
            s = _PROCESS_LOADER.load(task["base"], over)
            row = row_from_result(task, simulate(**_PROCESS_VEHICLES.prepare(s)))
        except KeyboardInterrupt:
            raise
        except Exception:
            rows.append(run_task(task))
            continue
        row["run_wall_time_s"] = time.perf_counter() - t0
        row["worker_pid"] = os.getpid()
        rows.append(row)
    return rows


def run_tasks_batched(tasks: Sequence[Mapping[str, Any]], *, max_copies: int = 64
                      ) -> list[dict[str, Any]]:
    """The rows of :func:`run_task` for ``tasks``, those the batched path supports
    (:func:`brakesim.batch.unsupported`) run together in ``mujoco.batch`` batches.

    The rows are those of :func:`run_task` (the batched path reproduces ``sim.simulate``);
    the other points, and any point of a batch that failed as a whole, run with
    :func:`run_task`. ``run_wall_time_s`` of a batched row is its share of the batch's wall
    time. Never raises for one point's sake; rows come in the order of ``tasks``.
    """
    from brakesim.batch import VehicleCache, _run_copies

    cache = VehicleCache()
    loader = _Loader()
    rows: list[dict[str, Any] | None] = [None] * len(tasks)
    copies, owners = [], []
    for k, task in enumerate(tasks):
        over = {**task["fixed"], **task["overrides"]}
        try:
            s = loader.load(task["base"], over)
            copies.append(cache.copy_of(s))
            owners.append(k)
        except KeyboardInterrupt:
            raise
        except Exception:  # outside the batched scope, or an error row: run_task decides
            rows[k] = run_task(task)
    t0 = time.perf_counter()
    batched: dict[int, dict[str, Any]] = {}

    def on_result(i: int, result) -> None:
        task = tasks[owners[i]]
        try:
            batched[i] = row_from_result(task, result)
        except Exception as exc:
            batched[i] = {"run_id": task["run_id"], "index": task["index"],
                          **task["overrides"], "status": "error",
                          "message": f"{type(exc).__name__}: {exc}"}

    if copies:
        try:
            _run_copies(copies, cache, nthread=1, max_copies=max_copies, on_result=on_result)
        except KeyboardInterrupt:
            raise
        except Exception:  # the batch failed as a whole: the unfinished points run alone
            pass
        share = (time.perf_counter() - t0) / len(copies)
        for i, k in enumerate(owners):
            if i in batched:
                row = batched[i]
                row["run_wall_time_s"] = share
                row["worker_pid"] = os.getpid()
                rows[k] = row
            else:
                rows[k] = run_task(tasks[k])
    return rows  # type: ignore[return-value]


def _batches(tasks: list[dict], workers: int, max_copies: int) -> list[list[dict]]:
    """Tasks in batches of at most ``max_copies``, at least one per worker, ordered by the
    overrides that change a stop's structure."""
    def key(t: Mapping[str, Any]) -> tuple:
        over = {**t["fixed"], **t["overrides"]}
        return tuple(json.dumps(over.get(k), sort_keys=True, default=str)
                     for k in _STRUCTURE_KEYS)

    ordered = sorted(tasks, key=key)
    size = max(1, min(max_copies, -(-len(ordered) // max(workers, 1))))
    return [ordered[i:i + size] for i in range(0, len(ordered), size)]


def tasks_of(spec: SweepSpec, points: Iterable[SweepPoint] | None = None) -> list[dict]:
    """Picklable task dicts of :func:`run_task` for the points of a sweep."""
    return [{"run_id": p.run_id, "index": p.index, "base": str(spec.base),
             "overrides": dict(p.overrides), "fixed": dict(spec.fixed)}
            for p in (spec.points if points is None else points)]


# --------------------------------------------------------------------------- journal and table
def read_journal(out_dir: str | Path) -> dict[str, dict]:
    """Rows recorded in ``out_dir/runs.jsonl`` by run id (a torn last line is ignored)."""
    path = Path(out_dir) / JOURNAL
    rows: dict[str, dict] = {}
    if not path.is_file():
        return rows
    with path.open() as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and "run_id" in row:
                rows[row["run_id"]] = row
    return rows


def _json_default(x: Any) -> Any:
    if hasattr(x, "item"):
        return x.item()
    return str(x)


class _Journal:
    def __init__(self, out_dir: Path) -> None:
        out_dir.mkdir(parents=True, exist_ok=True)
        self.f = (out_dir / JOURNAL).open("a")

    def append(self, row: Mapping[str, Any]) -> None:
        self.f.write(json.dumps(row, default=_json_default) + "\n")
        self.f.flush()

    def close(self) -> None:
        self.f.close()


@dataclass
class SweepTable:
    """The rows of a sweep (one dict per run, ordered by point index) and their columns."""

    rows: list[dict[str, Any]]
    columns: list[str]
    swept: tuple[str, ...] = ()
    out_dir: Path | None = None
    wall_time_s: float = 0.0  # wall time of the runs of this call [s]
    ran: int = 0  # runs executed by this call (the rest came from the journal)

    def column(self, name: str) -> list[Any]:
        return [r.get(name) for r in self.rows]

    def by_id(self) -> dict[str, dict[str, Any]]:
        return {r["run_id"]: r for r in self.rows}

    def failures(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r.get("status") != "ok"]


def _columns(rows: Sequence[Mapping[str, Any]], swept: Sequence[str]) -> list[str]:
    first = ["run_id", "index", *swept, "status", "message"]
    seen = dict.fromkeys(first)
    for r in rows:
        for k in r:
            seen.setdefault(k)
    return list(seen)


def write_table(table: SweepTable, out_dir: Path) -> list[Path]:
    """``sweep.csv`` and, with pyarrow, ``sweep.parquet``; returns the files written."""
    written = []
    with (out_dir / "sweep.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=table.columns, extrasaction="ignore")
        w.writeheader()
        for r in table.rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in table.columns})
    written.append(out_dir / "sweep.csv")
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    cols = {}
    for c in table.columns:
        values = [r.get(c) for r in table.rows]
        kinds = {type(v) for v in values if v is not None}
        if kinds and kinds <= {int, float} and float in kinds:
            values = [None if v is None else float(v) for v in values]
        elif len(kinds) > 1:
            values = [None if v is None else str(v) for v in values]
        cols[c] = values
    pq.write_table(pa.table(cols), out_dir / "sweep.parquet")
    written.append(out_dir / "sweep.parquet")
    return written


def plot_table(table: SweepTable, path: Path) -> Path | None:
    """Stopping distance and adhesion utilisation against each swept parameter."""
    params = [p for p in table.swept if p != "control.kind"] or list(table.swept)
    ok = [r for r in table.rows if r.get("status") == "ok"]
    if not params or not ok:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = sorted({str(r.get("control.kind", "")) for r in ok})
    by_kind = len(kinds) > 1
    kpis = (("stopping_distance_m", "stopping distance [m]"),
            ("adhesion_utilisation", "adhesion utilisation [-]"))
    fig, axes = plt.subplots(2, len(params), figsize=(3.6 * len(params), 6.4), squeeze=False)
    for j, p in enumerate(params):
        values = [r.get(p) for r in ok]
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        cats = [] if numeric else sorted({str(v) for v in values})
        for i, (kpi, label) in enumerate(kpis):
            ax = axes[i][j]
            for kind in kinds if by_kind else [None]:
                rows = [r for r in ok if kind is None or str(r.get("control.kind")) == kind]
                xs = [r.get(p) if numeric else cats.index(str(r.get(p))) for r in rows]
                ys = [r.get(kpi) for r in rows]
                pts = [(x, y) for x, y in zip(xs, ys, strict=True) if y is not None]
                if pts:
                    ax.scatter(*zip(*pts, strict=True), s=10, alpha=0.7,
                               label=kind if by_kind else None)
            if not numeric:
                ax.set_xticks(range(len(cats)), cats, rotation=30, ha="right", fontsize=7)
            ax.set_xlabel(p)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            if by_kind and i == 0 and j == 0:
                ax.legend(fontsize=7, title="control.kind")
    fig.suptitle(f"sweep: {len(ok)} of {len(table.rows)} runs ok")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------- running
class _Bar:
    """A one-line progress bar on stderr, only on a terminal."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total = total
        self.enabled = enabled and sys.stderr.isatty() and total > 0
        self.t0 = time.perf_counter()
        self.done = self.failed = 0

    def update(self, row: Mapping[str, Any]) -> None:
        self.done += 1
        self.failed += row.get("status") != "ok"
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        eta = el / self.done * (self.total - self.done)
        n = int(30 * self.done / self.total)
        sys.stderr.write(f"\rsweep: [{'#' * n}{'.' * (30 - n)}] {self.done}/{self.total} "
                         f"({self.failed} not ok) {el:6.1f} s, eta {eta:6.1f} s ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


#: how ``run_sweep`` runs its points locally
ENGINES = ("compiled", "batch", "per_point")


def _run_local(tasks: list[dict], workers: int, on_row: Callable[[dict], None], *,
               engine: str = "compiled", max_copies: int = 64) -> None:
    if engine == "compiled":
        jobs = _batches(tasks, workers, 32)
        run = run_tasks_compiled
    elif engine == "batch":
        jobs = _batches(tasks, workers, max_copies)
        run = partial(run_tasks_batched, max_copies=max_copies)
    elif engine == "per_point":
        jobs = [[t] for t in tasks]
        run = _run_one
    else:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if workers <= 1:
        for job in jobs:
            for row in run(job):
                on_row(row)
        return
    import multiprocessing as mp

    if engine == "compiled":  # compile once here, not once in every worker
        try:
            from brakesim import _fused_numba

            if _fused_numba.available() and not _fused_numba.compiled_on_disk():
                _fused_numba.warm_up()
        except Exception:  # noqa: BLE001 (the points still run, and fail as rows)
            pass
    ctx = mp.get_context("spawn" if sys.platform == "darwin" else "forkserver")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        pending = {pool.submit(run, job): job for job in jobs}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    job = pending.pop(fut)
                    try:
                        rows = fut.result()
                    except Exception as exc:  # the worker process died
                        rows = [{"run_id": task["run_id"], "index": task["index"],
                                 **task["overrides"], "status": "worker_failed",
                                 "message": f"{type(exc).__name__}: {exc}"} for task in job]
                    for row in rows:
                        on_row(row)
        except KeyboardInterrupt:
            for fut in pending:
                fut.cancel()
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _run_one(job: list[dict]) -> list[dict]:
    return [run_task(t) for t in job]


def _run_dask(tasks: list[dict], scheduler: Any, on_row: Callable[[dict], None]) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ValueError("--scheduler needs Dask: pip install 'brakesim[cluster]'") from None

    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        futures = client.map(run_task, tasks, key=[f"brakesim-{t['run_id']}" for t in tasks],
                             pure=False)
        owner = {f.key: t for f, t in zip(futures, tasks, strict=True)}
        for fut in as_completed(futures):
            try:
                row = fut.result()
            except Exception as exc:
                t = owner[fut.key]
                row = {"run_id": t["run_id"], "index": t["index"], **t["overrides"],
                       "status": "worker_failed", "message": f"{type(exc).__name__}: {exc}"}
            on_row(row)
    finally:
        if client is not scheduler:
            client.close()


def run_sweep(
    spec: SweepSpec | str | Path,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    limit: int | None = None,
    progress: bool = True,
    plots: bool = True,
    engine: str = "compiled",
    max_copies: int = 64,
    batch: bool | None = None,
) -> SweepTable:
    """Run a sweep (skipping the runs already in ``out_dir``'s journal) and return its table.

    Args:
        spec: a :class:`SweepSpec` or the path of a sweep file.
        out_dir: folder of ``runs.jsonl``, ``sweep.csv``, ``sweep.parquet``, ``sweep.png``.
        workers: local processes (default: the CPU count); 1 runs in this process.
        scheduler: a Dask scheduler address (``"tcp://127.0.0.1:8786"``) or a
            ``distributed.Client``; the runs then go to that cluster.
        limit: run at most this many of the points (in order).
        progress: a progress bar on stderr when it is a terminal.
        plots: write ``sweep.png``.
        engine: how the points run locally (a Dask cluster runs one :func:`run_task`
            per point). ``"compiled"`` (default): each worker process runs its points one
            after the other with the base scenario parsed once and each vehicle compiled
            once (:func:`run_tasks_compiled`); ``simulate`` steps every stop it can with
            its compiled loop. ``"batch"``: the points the batched path supports (uniform
            road, Burckhardt tyre, ideal sensor, straight stop, ``none`` / ``slip_pid``)
            in ``mujoco.batch`` batches of up to ``max_copies`` stops per process
            (:func:`run_tasks_batched`). ``"per_point"``: one :func:`run_task` per point,
            built from the files. The rows are the same with every engine.
        batch: the option of brakesim 0.1 (``True``: ``engine="batch"``, ``False``:
            ``engine="per_point"``); deprecated, use ``engine``.
    """
    if batch is not None:
        import warnings

        warnings.warn("run_sweep(batch=...) is deprecated; use engine='batch' or "
                      "engine='per_point'", DeprecationWarning, stacklevel=2)
        engine = "batch" if batch else "per_point"
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if not isinstance(spec, SweepSpec):
        spec = load_sweep(spec)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    points = list(spec.points[:limit] if limit is not None else spec.points)
    done = {k: v for k, v in read_journal(out).items() if v.get("status") not in RETRY}
    todo = [p for p in points if p.run_id not in done]
    tasks = tasks_of(spec, todo)
    (out / "sweep.json").write_text(json.dumps(
        {"name": spec.name, "source": spec.source, "base": str(spec.base),
         "set": dict(spec.fixed), "swept": list(spec.swept), "points": len(spec.points)},
        indent=2, default=_json_default))
    journal = _Journal(out)
    bar = _Bar(len(tasks), progress)
    new: dict[str, dict] = {}

    def on_row(row: dict) -> None:
        journal.append(row)
        new[row["run_id"]] = row
        bar.update(row)

    t0 = time.perf_counter()
    try:
        if not tasks:
            pass
        elif scheduler is not None:
            _run_dask(tasks, scheduler, on_row)
        else:
            _run_local(tasks, workers or os.cpu_count() or 1, on_row, engine=engine,
                       max_copies=max_copies)
    finally:
        journal.close()
        bar.close()
    wall = time.perf_counter() - t0
    rows_by_id = {**done, **new}
    rows = sorted((rows_by_id[p.run_id] for p in points if p.run_id in rows_by_id),
                  key=lambda r: r["index"])
    table = SweepTable(rows=rows, columns=_columns(rows, spec.swept), swept=spec.swept,
                       out_dir=out, wall_time_s=wall, ran=len(new))
    write_table(table, out)
    if plots:
        plot_table(table, out / "sweep.png")
    return table


def format_table(table: SweepTable) -> str:
    """A short report: counts by status and the worst runs by stopping distance."""
    from collections import Counter

    counts = Counter(r.get("status") for r in table.rows)
    lines = [f"{len(table.rows)} runs ({table.ran} run now in {table.wall_time_s:.1f} s): "
             + ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))]
    locked = [r for r in table.rows if (r.get("locked_wheels") or 0) > 0]
    lines.append(f"  runs with a locked wheel: {len(locked)}")
    for r in table.failures()[:5]:
        lines.append(f"  {r['run_id']} {r.get('status')}: {str(r.get('message'))[:100]}")
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """``brakesim sweep SWEEP.yaml [--out DIR] [--workers N] [--scheduler ADDR] [--limit N]
    [--engine compiled|batch|per_point]``."""
    spec = load_sweep(args.sweep)
    out = Path(args.out) if args.out else Path("runs") / f"sweep_{spec.name}"
    try:
        table = run_sweep(spec, out, workers=args.workers, scheduler=args.scheduler,
                          limit=args.limit, progress=not args.quiet,
                          engine=getattr(args, "engine", "compiled"))
    except KeyboardInterrupt:
        print(f"interrupted; finished runs are in {out / JOURNAL}; re-run to resume",
              file=sys.stderr)
        return 130
    print(format_table(table))
    print(f"  outputs in {out}/ (sweep.csv, sweep.parquet, sweep.png, {JOURNAL})")
    return 0 if all(r.get("status") == "ok" for r in table.rows) else 1

