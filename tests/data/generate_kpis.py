"""Write ``kpis_before_core.json``: the KPIs of every shipped scenario (and a few sensor
variants of the headline stop), as ``brakesim run`` computes them for ``summary.json``.

Run from the repository root: ``python tests/data/generate_kpis.py``. The file was written
once from the code before the stepping loop was rebuilt; ``tests/test_kpi_regression.py``
holds every later version to it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).with_name("kpis_before_core.json")

#: (name in the table, shipped scenario, overrides): the sensor chain's variants
VARIANTS = [
    ("dry_100kmh+estimated", "dry_100kmh", ["sensors.speed_source=estimated"]),
    ("dry_100kmh+encoder48", "dry_100kmh", ["sensors.encoder_teeth=48"]),
    ("dry_100kmh+noise", "dry_100kmh", ["sensors.omega_noise_radps=0.5", "sensors.seed=3"]),
    ("snow_100kmh+estimated+encoder48", "snow_100kmh",
     ["sensors.speed_source=estimated", "sensors.encoder_teeth=48"]),
]

#: summary entries that are not KPIs of the stop (where and how fast it ran)
NOT_KPIS = ("wall_time_s", "run_wall_time_s", "scenario_file", "outputs", "_result")


def cases() -> list[tuple[str, str, list[str]]]:
    shipped = sorted(p.stem for p in (ROOT / "scenarios").glob("*.yaml"))
    return [(n, n, []) for n in shipped] + VARIANTS


def kpis(scenario: str, overrides: list[str]) -> dict:
    """The summary of one run, without the entries that are not KPIs."""
    from brakesim.runner import run_scenario
    from brakesim.scenario import load_scenario

    s = load_scenario(ROOT / "scenarios" / f"{scenario}.yaml", overrides)
    out = run_scenario(s, None, progress=False, outputs=False)
    summary = dict(out) if isinstance(out, dict) else dict(out.summary)
    for k in NOT_KPIS:
        summary.pop(k, None)
    return json.loads(json.dumps(summary, default=float))


def main() -> None:
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    table = {name: {"scenario": sc, "overrides": ov, "kpis": kpis(sc, ov)}
             for name, sc, ov in cases()}
    OUT.write_text(json.dumps({"commit": commit, "cases": table}, indent=1) + "\n")
    print(f"{len(table)} cases -> {OUT}", file=sys.stderr)


if __name__ == "__main__":
    main()
