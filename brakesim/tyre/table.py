"""The tyre table of a run: one compiled tyre per road surface, and the force law over it.

A row of :data:`TYRE` holds a model code and that model's record (the other record is left
zero). :func:`tyre_forces` dispatches on the code; :func:`tyre_table` builds the table from
Burckhardt or Magic Formula tyres (one per surface of the road, in the road's order).

Signs are brakesim's internal ones, as the contact step uses them: ``slip`` is the braking
slip ``lambda = (v - omega r) / |v|`` (positive braking, 1 locked, ``= -kappa`` ISO-W),
``alpha_rad`` brakesim's slip angle with ``tan(alpha_rad) = -v_y / |v_x|`` (``= -alpha``
ISO-W; positive gives ``fy > 0``); ``fx`` positive forward, ``fy`` positive left (the same
forces as ISO-W).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from brakesim.core.jit import drop_if_changed, jit

drop_if_changed(__file__, ("burckhardt.py", "magic_formula.py"))

from brakesim.tyre.burckhardt import BURCKHARDT_PARAMS, Burckhardt, burckhardt_forces  # noqa: E402
from brakesim.tyre.magic_formula import (  # noqa: E402
    MAGIC_FORMULA_PARAMS,
    MagicFormula,
    magic_formula_forces,
)

__all__ = ["MODEL_BURCKHARDT", "MODEL_MAGIC_FORMULA", "TYRE", "tyre_forces", "tyre_table"]

#: codes of the ``model`` field of a :data:`TYRE` row
MODEL_BURCKHARDT, MODEL_MAGIC_FORMULA = 0, 1

TYRE = np.dtype([
    ("model", np.int64),  # MODEL_BURCKHARDT or MODEL_MAGIC_FORMULA
    ("burckhardt", BURCKHARDT_PARAMS),  # used when model == MODEL_BURCKHARDT
    ("magic_formula", MAGIC_FORMULA_PARAMS),  # used when model == MODEL_MAGIC_FORMULA
])


@jit(inline=True)
def tyre_forces(tyre, slip: float, alpha_rad: float, fz_n: float) -> tuple[float, float]:
    """``(fx_n, fy_n)`` of a :data:`TYRE` row in brakesim's signs (see the module doc)."""
    if tyre["model"] == MODEL_MAGIC_FORMULA:
        return magic_formula_forces(tyre["magic_formula"], slip, alpha_rad, fz_n)
    return burckhardt_forces(tyre["burckhardt"], slip, alpha_rad, fz_n)


def compiled_tyre(tyre: object) -> bool:
    """Whether ``tyre`` has a compiled law (a Burckhardt or Magic Formula tyre)."""
    return isinstance(tyre, (Burckhardt, MagicFormula))


def tyre_table(tyres: Sequence[Burckhardt | MagicFormula]) -> np.ndarray:
    """A :data:`TYRE` array with one row per tyre; ``TypeError`` for another tyre model."""
    table = np.zeros(len(tyres), dtype=TYRE)
    for row, tyre in zip(table, tyres, strict=True):
        if isinstance(tyre, MagicFormula):
            row["model"] = MODEL_MAGIC_FORMULA
            row["magic_formula"] = tyre.record
        elif isinstance(tyre, Burckhardt):
            row["model"] = MODEL_BURCKHARDT
            row["burckhardt"] = tyre.record
        else:
            raise TypeError(f"the compiled contact runs Burckhardt and Magic Formula tyres, "
                            f"not {type(tyre).__name__}")
    return table
