"""Plain-Python road lookup, independent of ``brakesim.road.road_surface_index``."""

from __future__ import annotations


def surface_index(road, x_m: float, y_m: float) -> int:
    """Index into ``road.surfaces`` under ``(x, y)``: the last patch given that covers the
    point on its side, otherwise the base surface of the point's side of the split."""
    names = list(road.surfaces)
    for p in reversed(road.patches):
        on_side = p.side == "both" or (p.side == "left") == (y_m >= road.split_y_m)
        if p.x_start_m <= x_m < p.x_end_m and on_side:
            return names.index(p.surface)
    return names.index(road.left if y_m >= road.split_y_m else road.right)
