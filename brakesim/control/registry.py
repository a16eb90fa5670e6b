"""The registry of brakesim's compiled controller kinds, and the dispatch over them.

A built-in controller kind is one module of :mod:`brakesim.control` plus its name in
``_MODULES`` below (nothing else: the simulator, runner, sweeps and scenario files find it
here). The module exposes:

- ``KIND``: its name (e.g. ``"slip_pid"``);
- ``PARAMS_CLASS``: the frozen parameter dataclass read from YAML (e.g. ``SlipPidParams``);
- ``PARAMS``, ``STATE``: numpy structured dtypes of its constants and its state;
- ``MODES``: the names of its modes (FSM states, phases); ``TELEMETRY["mode"]`` indexes it;
- ``update(p, s, m, c, tel) -> float``: the law, ``@jit`` over a PARAMS record ``p``, a
  STATE record ``s``, a :data:`~brakesim.core.records.MEASUREMENT` record ``m``, a
  :data:`~brakesim.core.records.CONTROL_INPUT` record ``c`` and a
  :data:`~brakesim.core.records.TELEMETRY` record ``tel`` written every sample; returns
  the torque demand in N m, ``0 <= T_b <= c["driver_torque_nm"]``;
- ``CONTROLLER``: the Python class (``__init__(params, *, wheel, sample_time_s)``) with
  ``params_record()`` and ``initial_state()`` (1-element PARAMS / STATE arrays) whose
  ``update(WheelMeasurement)`` runs that same ``update``;
- optionally ``check_wheel(wheel, is_front)`` raising ``ValueError`` where it cannot run.

A compiled loop holds one :class:`ControllerBank` per run (:func:`compile_bank`) and
calls :func:`update` with each wheel's code and records.

A controller of your own needs none of this: any object with the attributes below runs
in the host loop, called once per ``sample_time_s``; pass it in
``brakesim.sim.simulate(..., controllers={"FL": HalfOnLock(), ...})``::

    class HalfOnLock:  # halves the driver's torque while the slip is above 0.2
        kind, sample_time_s = "half_on_lock", 0.001
        def __init__(self):
            self.reset()
        def reset(self):
            self.state, self.active, self.setpoint, self.measured = "off", False, 0.2, 0.0
            self.driver_torque_nm = self.controller_torque_nm = 0.0
        def update(self, m):  # m: brakesim.sensors.WheelMeasurement; returns N m
            self.active = m.slip > self.setpoint
            self.state, self.measured = ("release" if self.active else "off"), m.slip
            self.driver_torque_nm = max(m.driver_torque_nm, 0.0)
            self.controller_torque_nm = self.driver_torque_nm * (0.5 if self.active else 1.0)
            return self.controller_torque_nm
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import import_module
from types import ModuleType

import numpy as np
from numba import literal_unroll
from numba.core.errors import NumbaExperimentalFeatureWarning

from brakesim.core.jit import drop_if_changed, jit

#: the modules of the built-in compiled kinds (in brakesim.control), in code order
_MODULES = (
    "slip",
    "relative_slip",
    "deceleration",
    "rule_based",
    "bang_bang",
)

#: the built-in compiled kinds, in code order (``none`` is no kind here: code -1)
KINDS: dict[str, ModuleType] = {
    mod.KIND: mod for mod in (import_module(f"brakesim.control.{name}") for name in _MODULES)}

#: kind name -> code (index in :data:`KINDS`)
CODES: dict[str, int] = {kind: j for j, kind in enumerate(KINDS)}

#: one wheel's constants, any kind: one field per kind (only ``[kind]`` of its code is read)
CONTROLLER_PARAMS = np.dtype([(kind, mod.PARAMS) for kind, mod in KINDS.items()])
#: one wheel's state, any kind
CONTROLLER_STATE = np.dtype([(kind, mod.STATE) for kind, mod in KINDS.items()])

#: the source files the compiled dispatch embeds ("brakesim/..." paths): a compiled caller
#: of :func:`update` passes them to ``brakesim.core.jit.drop_if_changed``
SOURCES: tuple[str, ...] = tuple(
    f"brakesim/control/{name}.py"
    for name in (*_MODULES, "_base", "_feedback", "pid", "activation", "registry"))

drop_if_changed(__file__, SOURCES[:-1])

_UPDATES = tuple(mod.update for mod in KINDS.values())
_NAMES = tuple(KINDS)
_INDEX = tuple(range(len(KINDS)))

# the tuple of compiled functions is numba's "first-class function type", experimental
# in name only here (each call is resolved at compile time): not worth a warning per run
warnings.filterwarnings("ignore", message=".*First-class function type feature is experimental",
                        category=NumbaExperimentalFeatureWarning)


@jit
def update(code, p, s, m, c, tel):
    """The controller ``code`` (:data:`CODES`) of one wheel at a sample: the kind's
    ``update(p[kind], s[kind], m, c, tel)`` on a :data:`CONTROLLER_PARAMS` record ``p`` and
    a :data:`CONTROLLER_STATE` record ``s``; returns its torque demand, N m (0 for an
    unknown code, e.g. -1 = no controller)."""
    out = 0.0
    for j in literal_unroll(_INDEX):
        if code == j:
            out = _UPDATES[j](p[_NAMES[j]], s[_NAMES[j]], m, c, tel)
    return out


def kind_of(controller: object) -> str | None:
    """The kind whose compiled law runs ``controller`` (exactly its class), else None."""
    kind = getattr(controller, "kind", None)
    mod = KINDS.get(kind) if isinstance(kind, str) else None
    return kind if mod is not None and type(controller) is mod.CONTROLLER else None


def mode_names(kind: str) -> tuple[str, ...]:
    """``MODES`` of a compiled kind (``("off",)`` for ``none``)."""
    if kind == "none":
        return ("off",)
    return KINDS[kind].MODES


@dataclass
class ControllerBank:
    """Every wheel's compiled controller of one run, wheel order."""

    codes: np.ndarray  # int64, CODES of each wheel's kind, -1 for no controller
    params: np.ndarray  # CONTROLLER_PARAMS, one per wheel (zeros where no controller)
    state: np.ndarray  # CONTROLLER_STATE, one per wheel, as after reset


def compile_bank(controllers: Sequence[object | None],
                 wheels: Sequence[str] | None = None) -> tuple[ControllerBank, str]:
    """The bank of one run's controllers (one entry per wheel, None for none) and why some
    must run in the host loop ("" when none must). A wheel whose controller is a Python
    class of the user's own (or a subclass), or one object on two wheels (one state for
    both), gets code -1 in the bank and runs in the host loop; the others run compiled.
    ``wheels`` names the wheels in the reason (default: each controller's ``wheel`` or its
    index). The controller objects are not changed.
    """
    n = len(controllers)
    names = list(wheels) if wheels is not None else [
        str(getattr(c, "wheel", i)) for i, c in enumerate(controllers)]
    bank = ControllerBank(codes=np.full(n, -1, dtype=np.int64),
                          params=np.zeros(n, CONTROLLER_PARAMS),
                          state=np.zeros(n, CONTROLLER_STATE))
    reasons = []
    owner: dict[int, str] = {}
    own = [(name, type(c).__name__) for name, c in zip(names, controllers, strict=True)
           if c is not None and kind_of(c) is None]
    if len(own) == 1:
        reasons.append(f"controller {own[0][0]} is {own[0][1]}, a Python class: runs in the "
                       "host loop")
    elif own:
        classes = ", ".join(sorted({cls for _, cls in own}))
        reasons.append(f"controllers {', '.join(n for n, _ in own)} are {classes}, Python "
                       "classes: run in the host loop")
    for name, c in zip(names, controllers, strict=True):
        if c is None or kind_of(c) is None:
            continue
        if id(c) in owner:
            reasons.append(f"controller {name} is the object of wheel {owner[id(c)]} (one "
                           "state for both): runs in the host loop")
        owner.setdefault(id(c), name)
    shared = {id(c) for c in controllers if c is not None
              and sum(c is other for other in controllers) > 1}
    for i, c in enumerate(controllers):
        if c is None or kind_of(c) is None or id(c) in shared:
            continue
        kind = c.kind
        bank.codes[i] = CODES[kind]
        bank.params[i][kind] = c.params_record()[0]
        bank.state[i][kind] = c.initial_state()[0]
    return bank, "; ".join(reasons)
