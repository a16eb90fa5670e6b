"""Signals stop a run cleanly: ``brakesim run`` in a real subprocess, signalled by the test.

References: the operating system's own signal delivery (``os.kill``) and exit statuses
(128 + the signal number: 130 for SIGINT, 143 for SIGTERM, the shell convention the CLI
documents); the MCAP files are read back with the ``mcap`` package's own readers (the
seeking reader needs the summary section and footer; the stream reader reads a file
cut short). Tolerances: the recording's last ``/vehicle`` message lies within one
recording period (1 / ``outputs.rate_hz``) plus one physics step of the simulated time
the summary reports, and the message count is ``rate_hz`` times that time to within 1.

Each run is a quarter car rolling without braking for 30 s at a 0.1 ms step (it never
stops), so it is
still stepping when the signal comes: the test waits until the recording on disk has
grown past its first chunk (no fixed sleeps), then signals.
"""

from __future__ import annotations

import json
import os
import re
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader

from brakesim import runner
from brakesim.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
QUARTER = ROOT / "scenarios" / "quarter_car_dry_100kmh.yaml"
DT_S = 1e-4  # a fine step, so that the run lasts (30 s simulated: 300 000 steps)
ROLLING = ["driver.brake.profile=none", "sim.duration_s=30", "sim.expect_stop=false",
           "outputs.plots=false", f"sim.dt_s={DT_S}"]
RATE_HZ = 200.0  # the scenario's outputs.rate_hz (the default)
STEPPING_BYTES = 40_000  # a recording this large holds chunks of messages: it is stepping


def start(out: Path, *sets: str) -> subprocess.Popen:
    """``python -m brakesim.cli run`` of the rolling quarter car into ``out``."""
    args = [sys.executable, "-m", "brakesim.cli", "run", str(QUARTER), "--out", str(out),
            "--quiet"]
    for s in (*ROLLING, *sets):
        args += ["--set", s]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(args, cwd=out.parent, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_stepping(proc: subprocess.Popen, out: Path, timeout_s: float = 240.0) -> Path:
    """Poll until a run.mcap beside or in ``out`` (its temporary folder) has grown past
    its first chunk; returns that file."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"the run ended early: {proc.communicate()}"
        for path in out.parent.glob("*/run.mcap"):
            try:
                if path.stat().st_size >= STEPPING_BYTES:
                    return path
            except FileNotFoundError:  # renamed in the meantime
                pass
        time.sleep(0.02)
    proc.kill()
    raise AssertionError(f"no recording grew in {out.parent} within {timeout_s} s")


def vehicle_times(path: Path) -> list[float]:
    """The ``t`` of every /vehicle message, read with the seeking reader (it needs the
    summary section: a file that was not finished raises)."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None
        return [json.loads(m.data)["t"]
                for _, _, m in reader.iter_messages(topics=["/vehicle"])]


def check_interrupted(out: Path, proc: subprocess.Popen, code: int, name: str) -> dict:
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert summary["stopped_by"] == name
    sim_time = summary["sim_time_s"]
    assert 0.5 < sim_time < 29.0  # stopped early, after some stepping
    stopped_at = float(re.fullmatch(r"interrupted at t = (\d+\.\d+) s", summary["message"])[1])
    assert stopped_at == pytest.approx(sim_time + DT_S, abs=1e-5)  # the step not taken
    times = vehicle_times(out / "run.mcap")
    assert times[0] == 0.0
    assert sim_time - times[-1] <= 1 / RATE_HZ + DT_S + 1e-9
    assert abs(len(times) - (sim_time * RATE_HZ + 1)) <= 1
    assert (out / "run.rrd").stat().st_size > 0
    assert sorted(p.name for p in out.parent.iterdir()) == [out.name]  # no temp, no lock
    return summary


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_stops_the_run_with_finished_outputs(tmp_path, sig, code):
    """SIGTERM (a scheduler, ``timeout``) and SIGINT (Ctrl-C) while stepping: the run ends
    ``interrupted``, with summary.json, a finished MCAP (summary section, index) holding
    every recorded sample up to the stop, run.rrd, and exit 128 + the signal."""
    out = tmp_path / "out"
    proc = start(out)
    wait_stepping(proc, out)
    proc.send_signal(sig)
    check_interrupted(out, proc, code, signal.Signals(sig).name)


def test_further_ctrl_c_are_ignored_while_finishing(tmp_path):
    """Ctrl-C pressed again and again: the first stops the run, the others are ignored
    until the files are closed (plots on, so that finishing takes a while)."""
    out = tmp_path / "out"
    proc = start(out, "outputs.plots=true")
    wait_stepping(proc, out)
    proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline:
        proc.send_signal(signal.SIGINT)
        time.sleep(0.05)
    check_interrupted(out, proc, 130, "SIGINT")
    assert (out / "plots.png").stat().st_size > 0


def test_sigkill_leaves_a_streamable_recording_and_no_claim(tmp_path):
    """SIGKILL cannot be handled: the recording in the temporary folder reads with the
    stream reader up to where it was cut, the target is not created (nothing claims a
    finished run), and the lock died with the process (a new run may write there, and
    names the folder left behind, which it keeps)."""
    out = tmp_path / "out"
    proc = start(out)
    partial = wait_stepping(proc, out)
    proc.kill()
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not out.exists()
    topics: dict[int, str] = {}
    vehicle = []
    with open(partial, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Channel):
                    topics[record.id] = record.topic
                elif isinstance(record, Message) and topics[record.channel_id] == "/vehicle":
                    vehicle.append(json.loads(record.data)["t"])
        except (McapError, struct.error):  # the file ends where the process was killed
            pass  # (mcap's stream reader raises struct.error for a record cut in its header)
    assert len(vehicle) > 100
    assert vehicle[0] == 0.0
    assert all(b > a for a, b in zip(vehicle, vehicle[1:], strict=False))
    again = start(out, "sim.duration_s=0.2")
    stdout, stderr = again.communicate(timeout=240)
    assert again.returncode == 0, stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"
    assert f"note: {partial.parent} was left by a run" in stderr  # and it is kept
    assert partial.is_file()


def test_python_api_restores_handlers_and_passes_the_signal_on(tmp_path, monkeypatch):
    """``run_scenario`` in a program with its own SIGTERM handler: a SIGTERM during the
    run stops it with finished outputs, then reaches the program's handler (once), and
    the program's handlers are in place again afterwards."""
    received = []
    before_int = signal.getsignal(signal.SIGINT)

    def mine(signum, frame):
        received.append(signum)

    previous = signal.signal(signal.SIGTERM, mine)
    prepare = runner.prepare

    def signalling(s):
        kwargs = prepare(s)
        brake = kwargs["brake"]

        def wrapped(t):  # the driver's profile is read ahead: the signal comes early
            if t >= 0.3 and not getattr(wrapped, "sent", False):
                wrapped.sent = True
                os.kill(os.getpid(), signal.SIGTERM)
            return brake(t)

        return {**kwargs, "brake": wrapped}

    monkeypatch.setattr(runner, "prepare", signalling)
    try:
        s = load_scenario(QUARTER, ROLLING)
        run = runner.run_scenario(s, tmp_path / "api", progress=False)
        handler = signal.getsignal(signal.SIGTERM)
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert run.summary["status"] == "interrupted" and run.signal == signal.SIGTERM
    assert run.result.time_s[-1] < 29.0
    assert received == [signal.SIGTERM]
    assert handler is mine
    assert signal.getsignal(signal.SIGINT) is before_int
    summary = json.loads((tmp_path / "api" / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["stopped_by"] == "SIGTERM"
