"""The old entry point of the compiled Magic Formula, kept for ``brakesim._contact_numba``.

``mf_forces(k, kappa, alpha, fz)`` takes the coefficient vector ``MagicFormula._k`` (in the
order of :data:`brakesim.tyre.magic_formula.MF_COEFFICIENTS`), ISO-W ``kappa`` and
brakesim's slip angle ``alpha`` and evaluates :func:`~brakesim.tyre.magic_formula.
magic_formula_forces` (the one law) on a record filled from the vector.
"""

import numpy as np

from brakesim.core.jit import drop_if_changed, jit

drop_if_changed(__file__, ("magic_formula.py",))

from brakesim.tyre.magic_formula import (  # noqa: E402
    MAGIC_FORMULA_PARAMS,
    MF_COEFFICIENTS,
    magic_formula_forces,
)

#: length of ``k``
N_COEF = len(MF_COEFFICIENTS)


@jit(inline=True)
def mf_forces(k, kappa, alpha, fz):
    """Combined-slip (fx, fy) in N for ``kappa`` (ISO-W, negative braking), brakesim's
    ``alpha`` [rad] and ``fz`` [N]."""
    record = np.empty(1, dtype=MAGIC_FORMULA_PARAMS)
    record.view(np.float64)[:] = k[:N_COEF]
    return magic_formula_forces(record[0], -kappa, alpha, fz)
