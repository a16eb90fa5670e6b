"""Every shipped scenario (and the sensor variants of ``tests/data/generate_kpis.py``) gives
the KPIs recorded in ``tests/data/kpis_before_core.json`` before the stepping loop was
rebuilt: the rebuild changes structure, not behaviour. The table was written when the
sensors were ideal unless told otherwise, so every case runs with
``--set sensors.preset=ideal``; a variant with a toothed wheel was the edge counter then
(``sensors.encoder_mode=count`` now). The ideal preset must give exactly those stops.

The table is written by the generator run from the code before the rebuild (the commit it
names) with the MuJoCo the tests install (``mujoco==4.2.0`` in the ``test`` extra): a MuJoCo
release moves a long, sensitive stop (``mu_jump_dry_to_snow``: 14.06 s under 4.0, 14.11 s
under 4.2), so the version is pinned for this comparison.

The shipped ABS stops now hand over to the low-speed logic at 15 km/h
(``activation.v_on_mps: 4.17``), and the long low-friction ones roll 2.5 s before t = 0
(``sim.settle_s``); the table was written when they handed over at Table 3.1's 2.5 m/s
and settled for 0.5 s, so every case runs with those again (:func:`_table_overrides`):
the same laws on the same path, with the settings of the table.

Reference: that table, written by the generator from the code of the commit it names (not
by the code under test). Tolerance: 1e-9 relative (1e-12 absolute for values that are 0),
integers and strings exactly.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest
import yaml

DATA = Path(__file__).with_name("data")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(DATA))
from generate_kpis import kpis  # noqa: E402

TABLE = json.loads((DATA / "kpis_before_core.json").read_text())["cases"]
REL, ABS = 1e-9, 1e-12
G_MPS2 = 9.81  # brakesim.metrics' g, the table's


def _differences(got, want, path=""):
    if isinstance(want, dict):
        assert isinstance(got, dict), path
        missing = set(want) - set(got)
        yield from (f"{path}.{k}: missing" for k in sorted(missing))
        for k in want:
            if k in got:
                yield from _differences(got[k], want[k], f"{path}.{k}")
    elif isinstance(want, float) and not isinstance(got, (str, type(None))):
        if not math.isclose(float(got), want, rel_tol=REL, abs_tol=ABS):
            yield f"{path}: {got!r} != {want!r}"
    elif got != want:
        yield f"{path}: {got!r} != {want!r}"


#: the FSM + PID kinds, whose laws gained the road's torque and the completion's floor
FEEDBACK_KINDS = ("slip_pid", "relative_slip", "deceleration")
#: those laws switched off: the design chapter's law the table was written with
CHAPTER_LAW = ("start_from_road=false", "drop_wheel_decel_mps2=0", "hold_from_road=false",
               "hold_ramp_nmps=0")


def _table_overrides(scenario: str) -> list[str]:
    """Overrides putting every controller of ``scenario`` (a shipped file name) back on the
    settings the table was written with: a ``v_on_mps`` at 2.5 m/s, ``lambda1_th`` and
    ``lambda2_th`` at Table 3.1's 0.2 and 0.1, ``car_scheduled`` on the fixed ``car_24k``,
    the design chapter's law
    (:data:`CHAPTER_LAW`) for the FSM + PID kinds, and a ``sim.settle_s`` on 0.5 s."""
    data = yaml.safe_load((ROOT / "scenarios" / f"{scenario}.yaml").read_text())
    control = data.get("control") or {}
    blocks = {"control": control} | {f"control.{k}": v for k, v in control.items()
                                     if isinstance(v, dict) and "kind" in v}
    out = ["sim.settle_s=0.5"] if "settle_s" in (data.get("sim") or {}) else []
    for path, block in blocks.items():
        params = block.get("params") or {}
        activation = params.get("activation") or {}
        if "v_on_mps" in activation:
            out.append(f"{path}.params.activation.v_on_mps=2.5")
        for key, table31 in (("lambda1_th", 0.2), ("lambda2_th", 0.1)):
            if key in activation:
                out.append(f"{path}.params.activation.{key}={table31}")
        if params.get("pid") == "car_scheduled":
            out.append(f"{path}.params.pid=car_24k")
        if block.get("kind") in FEEDBACK_KINDS:
            out += [f"{path}.params.activation.{item}" for item in CHAPTER_LAW]
    return out


@pytest.mark.parametrize("name", sorted(TABLE))
def test_kpis_unchanged(name):
    case = TABLE[name]
    overrides = ["sensors.preset=ideal", *_table_overrides(case["scenario"]), *case["overrides"]]
    if any(o.startswith("sensors.encoder_teeth=") for o in overrides):
        overrides.append("sensors.encoder_mode=count")
    got = kpis(case["scenario"], overrides)
    if got.get("mfdd_mps2") is not None and got.get("peak_mu"):
        # the table's utilisation is against the friction at the start of braking; the
        # summary's is now against the friction under the wheels along the stop
        got["adhesion_utilisation"] = got["mfdd_mps2"] / (got["peak_mu"] * G_MPS2)
    diffs = list(_differences(got, case["kpis"]))
    assert not diffs, "\n".join(diffs)
