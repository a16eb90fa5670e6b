"""Building frozen parameter dataclasses from plain mappings, with clear errors.

The scenario loader passes the mapping it read from YAML; every problem raises
``ValueError`` naming the parameter, what was expected and what is allowed, so the loader
only has to prefix the file and line.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")

#: the scalar field types: (accepted Python types, what the error says was expected)
_SCALARS = {"bool": (bool, "true or false"), "int": (int, "an integer"),
            "float": ((int, float), "a number"), "str": (str, "a string")}


def _kind_of(annotation: Any) -> str:
    """The field's type name (``"float"``, a nested dataclass name, ...), ``?`` appended
    when it may be null."""
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", "")
    if text.endswith(" | None"):  # optional scalars: null or the scalar
        return _kind_of(text[: -len(" | None")]) + "?"
    return text


def coerce_field(where: str, name: str, kind: str, value: Any) -> Any:
    """Check one scalar value against the field's declared type; return it converted."""
    label = f"{where}.{name}" if where else name
    if kind.endswith("?"):
        return None if value is None else coerce_field(where, name, kind[:-1], value)
    if kind not in _SCALARS:
        raise TypeError(f"{label}: unsupported field type {kind}")  # programming error
    types, expected = _SCALARS[kind]
    if isinstance(value, types) and (kind == "bool" or not isinstance(value, bool)):
        if kind == "float":
            value = float(value)
            if math.isnan(value):
                raise ValueError(f"{label}: expected a number, got NaN")
        return value
    raise ValueError(f"{label}: expected {expected}, got {value!r}")


def from_mapping(
    cls: type[T],
    values: Mapping[str, Any] | None,
    where: str,
    nested: Mapping[str, Any] | None = None,
    base: T | None = None,
) -> T:
    """Build ``cls`` (a frozen dataclass) from ``values``, starting from its defaults.

    ``nested`` maps a field name to a callable ``(value, where) -> object`` used for
    fields that are themselves parameter records (e.g. ``pid``). With ``base`` the values
    override that instance instead of the class defaults. Unknown keys, wrong types
    and values rejected by the dataclass' own checks raise ``ValueError``.
    """
    if values is None:
        values = {}
    if not isinstance(values, Mapping):
        raise ValueError(
            f"{where or cls.__name__}: expected a mapping of parameters, got {values!r}"
        )
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = [k for k in values if k not in fields]
    if unknown:
        allowed = ", ".join(sorted(fields))
        label = f"{where}.{unknown[0]}" if where else str(unknown[0])
        raise ValueError(f"{label}: unknown parameter; allowed: {allowed}")
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        sub = f"{where}.{key}" if where else key
        if nested is not None and key in nested:
            kwargs[key] = nested[key](value, sub)
        else:
            kwargs[key] = coerce_field(where, key, _kind_of(fields[key].type), value)
    try:
        if base is not None:
            return dataclasses.replace(base, **kwargs)
        return cls(**kwargs)
    except ValueError as exc:
        prefix = f"{where}." if where else ""
        raise ValueError(f"{prefix}{exc}") from None


def require(condition: bool, name: str, expected: str, value: Any) -> None:
    """Raise ``ValueError("name: expected ..., got value")`` unless ``condition``."""
    if not condition:
        raise ValueError(f"{name}: expected {expected}, got {value!r}")


def check(params: Any, rules: tuple) -> None:
    """Apply ``rules`` in order, each ``(field, ok, expected)``: :func:`require` of
    ``ok(value, params)`` for the field's value; ``expected`` is text, or a callable of
    ``params`` returning it (for limits set by another field)."""
    for name, ok, expected in rules:
        value = getattr(params, name)
        if not ok(value, params):
            text = expected(params) if callable(expected) else expected
            raise ValueError(f"{name}: expected {text}, got {value!r}")


def finite_positive(v: float, _params: Any = None) -> bool:
    """``v > 0`` and finite."""
    return v > 0.0 and math.isfinite(v)


def finite_non_negative(v: float, _params: Any = None) -> bool:
    """``v >= 0`` and finite."""
    return v >= 0.0 and math.isfinite(v)


def in_unit_interval(v: float, _params: Any = None) -> bool:
    """``0 < v < 1``."""
    return 0.0 < v < 1.0


def positive(v: float, _params: Any = None) -> bool:
    """``v > 0``."""
    return v > 0.0


def record_of(dtype: np.dtype, params: Any, **derived: Any) -> np.ndarray:
    """A 1-element ``dtype`` array: each field the keyword of its name in ``derived``,
    else the attribute of that name of ``params``."""
    rec = np.zeros(1, dtype)
    for name in dtype.names:
        rec[0][name] = derived[name] if name in derived else getattr(params, name)
    return rec
