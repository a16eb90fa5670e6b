"""brakesim's execution core: the records that pass between components, the compiled
stepping loop in named phases, and MuJoCo's C step bound for it.

Every law (tyre, contact, sensor, controller, driver) lives once, as numba-compilable
functions over numpy structured records, in its component's module; this package only
orders them. Set ``NUMBA_DISABLE_JIT=1`` to run the very same code as plain Python (slow,
but every line can be stepped through in a debugger).
"""
