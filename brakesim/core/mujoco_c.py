"""MuJoCo's C step functions, callable from compiled code.

``mj_step1`` and ``mj_step2`` are bound as numba external functions taking the addresses
of the Python bindings' ``MjModel``/``MjData`` (``m._address``, ``d._address``), so that
the compiled stepping loop (:mod:`brakesim.core.loop`) steps MuJoCo without going through
Python. The shared library of the ``mujoco`` package is loaded into numba's symbol table
when this module is imported; :func:`available` says whether that worked.

MuJoCo's own error handler is not installed on this path: an error MuJoCo would raise
(an arena overflow) ends the process instead. :func:`safe_to_call` says which models
cannot hit one (brakesim's tyres replace MuJoCo's contacts); the others run the host loop.
"""

from __future__ import annotations

import glob
import os

import mujoco
import numpy as np
from numba import types

#: the smallest MuJoCo arena [bytes] the compiled loop runs with (the shipped models: 14 MB)
MIN_ARENA_BYTES = 1 << 20


def _load() -> bool:
    """Load the ``mujoco`` package's shared library into numba's symbol table."""
    here = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        hits = sorted(glob.glob(os.path.join(here, pattern)))
        if hits:
            try:
                import llvmlite.binding as llvm

                llvm.load_library_permanently(hits[0])
            except (OSError, RuntimeError):
                return False
            return True
    return False


_LOADED = _load()

_sig = types.void(types.uint64, types.uint64)
mj_step1 = types.ExternalFunction("mj_step1", _sig)
mj_step2 = types.ExternalFunction("mj_step2", _sig)


def available() -> bool:
    """Whether MuJoCo's C library could be bound (then the compiled loop can run)."""
    return _LOADED


def safe_to_call(m: mujoco.MjModel) -> str:
    """Why this model must not be stepped from compiled code ("" if it may): its
    constraints could outgrow its arena (MuJoCo contacts on, or an arena under
    :data:`MIN_ARENA_BYTES`)."""
    if m.narena < MIN_ARENA_BYTES:
        return (f"the model's arena ({m.narena} bytes) is under {MIN_ARENA_BYTES} bytes: "
                "MuJoCo's errors must reach Python")
    if m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT:
        return ""
    if m.npair == 0 and not (np.any(m.geom_contype) and np.any(m.geom_conaffinity)):
        return ""
    return "the model has MuJoCo contacts enabled: MuJoCo's errors must reach Python"
