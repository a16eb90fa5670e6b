"""brakesim.core.jit: compiled code that embeds another module's is dropped when that
module changes (numba's cache alone only watches a function's own file)."""

from __future__ import annotations

from brakesim.core.jit import drop_if_changed


def test_entries_are_dropped_when_a_dependency_changes(tmp_path):
    caller = tmp_path / "caller.py"
    dep = tmp_path / "dep.py"
    caller.write_text("x = 1\n")
    dep.write_text("y = 1\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    entries = [cache / "caller.run-10.py311.nbi", cache / "caller.run-10.py311.1.nbc"]
    other = cache / "dep.f-3.py311.nbi"

    def make():
        for e in [*entries, other]:
            e.write_bytes(b"cached")

    make()
    drop_if_changed(str(caller), ("dep.py",))  # first sight: no stamp, entries dropped
    assert not any(e.exists() for e in entries) and other.exists()
    make()
    drop_if_changed(str(caller), ("dep.py",))  # nothing changed: kept
    assert all(e.exists() for e in entries)
    dep.write_text("y = 2\n")
    drop_if_changed(str(caller), ("dep.py",))  # the dependency changed: dropped
    assert not any(e.exists() for e in entries) and other.exists()
