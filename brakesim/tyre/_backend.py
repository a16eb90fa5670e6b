"""Math backends: the tyre formulas are written once against one of these namespaces.

``MATH`` evaluates on Python floats with the ``math`` module (the fast path for one wheel
per call); ``NUMPY`` evaluates element-wise on broadcast numpy arrays.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

MATH = SimpleNamespace(
    sin=math.sin,
    cos=math.cos,
    tan=math.tan,
    atan=math.atan,
    exp=math.exp,
    expm1=math.expm1,
    sqrt=math.sqrt,
    hypot=math.hypot,
    copysign=math.copysign,
    minimum=min,
    maximum=max,
    abs=abs,
)

NUMPY = SimpleNamespace(
    sin=np.sin,
    cos=np.cos,
    tan=np.tan,
    atan=np.arctan,
    exp=np.exp,
    expm1=np.expm1,
    sqrt=np.sqrt,
    hypot=np.hypot,
    copysign=np.copysign,
    minimum=np.minimum,
    maximum=np.maximum,
    abs=np.abs,
)


def as_arrays(*values: object) -> tuple[np.ndarray, ...]:
    """The inputs as float64 arrays broadcast to one shape."""
    return tuple(np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in values)))


def unwrap(value: np.ndarray) -> np.ndarray | float:
    """A 0-d array as a Python float, any other array unchanged."""
    return float(value) if value.ndim == 0 else value
