"""``sweep.png``: stopping distance and adhesion utilisation against each swept parameter."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from brakesim.sweep.table import SweepTable

KPIS = (("stopping_distance_m", "stopping distance [m]"),
        ("adhesion_utilisation", "adhesion utilisation [-]"))


def _scatter(ax: Any, rows: list[dict], param: str, kpi: str, categories: list[str] | None,
             label: str | None) -> None:
    """One KPI against one parameter (a category's position when ``categories``)."""
    xs = [r.get(param) if categories is None else categories.index(str(r.get(param)))
          for r in rows]
    pts = [(x, r.get(kpi)) for x, r in zip(xs, rows, strict=True) if r.get(kpi) is not None]
    if pts:
        ax.scatter(*zip(*pts, strict=True), s=10, alpha=0.7, label=label)


def plot_table(table: SweepTable, path: Path) -> Path | None:
    """Stopping distance (top) and adhesion utilisation (bottom) of the ``ok`` runs against
    each swept parameter, coloured by ``control.kind`` when it is swept; ``None`` when
    nothing is swept or no run is ok."""
    params = [p for p in table.swept if p != "control.kind"] or list(table.swept)
    ok = [r for r in table.rows if r.get("status") == "ok"]
    if not params or not ok:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = sorted({str(r.get("control.kind", "")) for r in ok})
    by_kind = len(kinds) > 1
    groups = {k: [r for r in ok if str(r.get("control.kind")) == k] for k in kinds} \
        if by_kind else {None: ok}
    fig, axes = plt.subplots(2, len(params), figsize=(3.6 * len(params), 6.4), squeeze=False)
    for j, param in enumerate(params):
        values = [r.get(param) for r in ok]
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        categories = None if numeric else sorted({str(v) for v in values})
        for i, (kpi, label) in enumerate(KPIS):
            ax = axes[i][j]
            for kind, rows in groups.items():
                _scatter(ax, rows, param, kpi, categories, kind)
            if categories is not None:
                ax.set_xticks(range(len(categories)), categories, rotation=30, ha="right",
                              fontsize=7)
            ax.set_xlabel(param)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            if by_kind and i == 0 and j == 0:
                ax.legend(fontsize=7, title="control.kind")
    fig.suptitle(f"sweep: {len(ok)} of {len(table.rows)} runs ok")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
