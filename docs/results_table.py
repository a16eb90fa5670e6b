"""Print the README's table of the shipped scenarios' results (markdown), from this version.

Every shipped stop with production sensing (the default) and with ideal sensors, side by
side; for the stops with controllers, the speed estimate's worst relative error above
5 m/s with the production accelerometer bias (0.1 m/s^2) and the worse of -0.3 and +0.3
m/s^2, and the worst wheel's slip oscillation (brakesim.metrics.slip_oscillation).

    python docs/results_table.py > /tmp/table.md
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from brakesim.metrics import G, summarize
from brakesim.runner import prepare
from brakesim.scenario import load_scenario
from brakesim.sim import simulate

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _kpis(name: str, overrides: tuple[str, ...]) -> dict:
    s = load_scenario(SCENARIOS / f"{name}.yaml", list(overrides))
    summary = summarize(simulate(**prepare(s)))
    summary["_road"] = "/".join(dict.fromkeys(
        [s.road.surface, *([s.road.right] if getattr(s.road, "right", None) else [])]))
    summary["_kmh"] = s.v0_kmh
    summary["_control"] = "+".join(dict.fromkeys(
        k for k in (s.control.kind, s.control.rear.kind if s.control.rear else None) if k))
    return summary


def _f(x, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def _worst(summary: dict, key: str) -> float | None:
    vals = [w.get(key) for w in summary["wheels"].values() if w.get(key) is not None]
    return max(vals) if vals else None


def main() -> None:
    names = sorted(p.stem for p in SCENARIOS.glob("*.yaml"))
    jobs = {}
    with ProcessPoolExecutor(max_workers=2) as pool:
        for n in names:
            jobs[n, "prod"] = pool.submit(_kpis, n, ())
            jobs[n, "ideal"] = pool.submit(_kpis, n, ("sensors.preset=ideal",))
            for b in (-0.3, 0.3):
                jobs[n, b] = pool.submit(_kpis, n, (f"sensors.accel_bias_mps2={b}",))
        res = {k: f.result() for k, f in jobs.items()}
    print("| scenario | road | km/h | control | v^2/(2 mu g) [m] | distance [m] production / "
          "ideal | utilisation production / ideal | locked [s] production / ideal | slip "
          "oscillation production | estimate max error [%] bias 0.1 / +-0.3 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n in names:
        p, i = res[n, "prod"], res[n, "ideal"]
        vb, mu = p["v_brake_mps"], p["peak_mu"]
        ideal_m = vb**2 / (2 * mu * G) if vb and mu else None
        has_ctrl = p["_control"] != "none"
        if has_ctrl:
            est = [res[n, k]["speed_estimate"] for k in ("prod", -0.3, 0.3)]
            errs = [e["max_error_rel"] if e else None for e in est]
            worse = max((e for e in errs[1:] if e is not None), default=None)
            est_txt = f"{_f(errs[0] and 100 * errs[0], '.2f')} / {_f(worse and 100 * worse, '.2f')}"
            two = lambda key, fmt: f"{_f(p[key], fmt)} / {_f(i[key], fmt)}"  # noqa: E731
            lock = f"{_worst(p, 'locked_time_s'):.3f} / {_worst(i, 'locked_time_s'):.3f}"
            osc = _f(_worst(p, "slip_oscillation"), ".3f")
        else:
            est_txt = osc = "-"
            two = lambda key, fmt: _f(p[key], fmt)  # noqa: E731
            lock = f"{_worst(p, 'locked_time_s'):.3f}"
        print(f"| {n} | {p['_road']} | {p['_kmh']:g} | {p['_control']} | {_f(ideal_m, '.1f')} | "
              f"{two('stopping_distance_m', '.1f')} | {two('adhesion_utilisation', '.3f')} | "
              f"{lock} | {osc} | {est_txt} |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
