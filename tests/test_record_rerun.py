"""Rerun recorder: the .rrd verifies with the rerun CLI and holds the expected entities."""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections import Counter

import pytest
from factories import make_result

from brakesim.record import write_rrd

WHEELS = ("FL", "FR", "RL", "RR")


def _rerun_cli() -> list[str] | None:
    exe = shutil.which("rerun")
    if exe:
        return [exe]
    probe = subprocess.run([sys.executable, "-m", "rerun", "--version"], capture_output=True)
    return [sys.executable, "-m", "rerun"] if probe.returncode == 0 else None


def _rows_per_entity(path) -> tuple[Counter, set]:
    from rerun.chunk import RrdReader

    rows: Counter = Counter()
    static: set = set()
    for chunk in RrdReader(path).stream().to_chunks():
        if chunk.is_static:
            static.add(chunk.entity_path)
        else:
            assert chunk.timeline_names == ["sim_time"], chunk.entity_path
            rows[chunk.entity_path] += chunk.num_rows
    return rows, static


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    result = make_result(400, WHEELS, with_control=True)
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    assert write_rrd(result, path, scenario_name="abs_dry") == path
    return result, path


def test_rrd_verifies_with_the_rerun_cli(rrd):
    _, path = rrd
    cli = _rerun_cli()
    if cli is None:
        pytest.skip("the rerun command-line tool (shipped with rerun-sdk) is not available")
    proc = subprocess.run([*cli, "rrd", "verify", str(path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_rrd_entities_and_row_counts(rrd):
    result, path = rrd
    assert path.stat().st_size > 10_000
    rows, static = _rows_per_entity(path)
    n = result.time_s.size
    for entity in ("speed_mps", "fx_n", "fy_n", "fz_n", "mu", "ax_mps2"):
        assert rows[f"/plots/{entity}"] == n, entity
    for w in WHEELS:
        assert rows[f"/plots/slip/{w}"] == n
        assert rows[f"/plots/brake_torque_nm/{w}"] == n
        assert rows[f"/world/wheel_{w}"] == 20  # 50 Hz over 0.4 s
        assert rows[f"/world/forces/{w}"] == 20
        assert f"/world/wheel_{w}/tyre" in static
        assert f"/world/wheel_{w}/spoke" in static
    assert rows["/world/chassis"] == 20
    assert {"/world/road/0", "/world/road/1", "/world/chassis/body"} <= static


def test_rrd_without_control_and_full_rate_3d(tmp_path):
    result = make_result(120, ("W",), with_control=False)
    path = tmp_path / "q.rrd"
    write_rrd(result, path, scenario_name="quarter", rate_3d_hz=None)
    rows, _ = _rows_per_entity(path)
    assert rows["/plots/slip/W"] == 120
    assert rows["/world/wheel_W"] == 120
    assert not any("FL" in e for e in rows)
