"""The ``speed_estimate`` KPIs of :func:`brakesim.metrics.summarize` on synthetic stops with a
known error pattern and known re-anchoring windows.

References: the relative errors are set by construction (``v_est = v (1 + e)``), so the
RMS and maximum follow from ``e`` alone (tolerance 1e-12, the rounding of ``v (1 + e)``
divided by ``v``); the anchoring time and count follow from the sample ranges given to the
factory (1 ms samples, tolerance 1e-9 s for the median sample period's rounding).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from factories import make_result, with_estimate

from brakesim.metrics import summarize

N = 3000  # 3 s at 1 ms: 25 m/s down to 1 m/s at 8 m/s^2, below 5 m/s from t = 2.5 s
BRAKE_START = 500  # the driver brakes from t = 0.5 s


def _stop(error_rel, **kw):
    base = make_result(N, ("FL", "FR", "RL", "RR"), with_control=True)
    t = base.time_s
    base = dataclasses.replace(base, driver_brake=(np.arange(N) >= BRAKE_START).astype(float))
    assert t[BRAKE_START] == pytest.approx(0.5)
    return with_estimate(base, error_rel=error_rel, **kw)


def _counted(result) -> np.ndarray:
    """The samples the KPI is defined over: from the brake start, true speed > 5 m/s."""
    return (np.arange(N) >= BRAKE_START) & (result.vx_mps > 5.0)


def test_one_percent_error_gives_one_percent_and_ignores_the_rest():
    """A 1 % error where the KPI counts, 50 % before the brake and below 5 m/s: rms and max
    are 0.01, the largest error in m/s 0.01 of the fastest counted speed."""
    probe = make_result(N)
    counted = _counted(probe)
    assert counted.sum() > 1500 and (~counted).sum() > 900  # both parts are there
    error = np.where(counted, 0.01, 0.5)
    k = summarize(_stop(error))["speed_estimate"]
    assert k["speed_source"] == "kalman"
    assert k["above_mps"] == 5.0
    assert k["rms_error_rel"] == pytest.approx(0.01, abs=1e-12)
    assert k["max_error_rel"] == pytest.approx(0.01, abs=1e-12)
    v_fastest = probe.vx_mps[BRAKE_START]  # v falls: the first counted sample is the fastest
    assert k["max_error_mps"] == pytest.approx(0.01 * v_fastest, abs=1e-12)


def test_step_error_rms_and_max_against_their_definitions():
    """+1 % for the first counted samples, -3 % for the rest: rms from the two counts
    sqrt((n1 1e-4 + n2 9e-4) / (n1 + n2)), max 0.03; max in m/s from numpy on the series."""
    probe = make_result(N)
    counted = _counted(probe)
    idx = np.flatnonzero(counted)
    n1, n2 = 700, idx.size - 700
    error = np.zeros(N)
    error[idx[:n1]] = 0.01
    error[idx[n1:]] = -0.03
    result = _stop(error)
    k = summarize(result)["speed_estimate"]
    assert k["rms_error_rel"] == pytest.approx(
        math.sqrt((n1 * 1e-4 + n2 * 9e-4) / (n1 + n2)), abs=1e-12)
    assert k["max_error_rel"] == pytest.approx(0.03, abs=1e-12)
    v = probe.vx_mps
    expected_mps = max(0.01 * v[idx[0]], 0.03 * v[idx[n1]])  # the fastest of each step
    assert k["max_error_mps"] == pytest.approx(expected_mps, abs=1e-12)
    assert k["max_error_mps"] == pytest.approx(
        np.max(np.abs(result.estimate.vehicle_speed_mps - v)[counted]), abs=1e-12)


def test_anchoring_time_and_events():
    """FL capped on samples 1000..1099 and RR on 1050..1199 overlap (one window of 200
    samples), FR on 2000..2049 another: 0.25 s in 2 events."""
    caps = {"FL": (1000, 1100), "RR": (1050, 1200), "FR": (2000, 2050)}
    k = summarize(_stop(0.0, caps=caps))["speed_estimate"]
    assert k["anchor_time_s"] == pytest.approx(0.25, abs=1e-9)
    assert k["anchor_events"] == 2
    assert k["rms_error_rel"] == 0.0 and k["max_error_mps"] == 0.0
    none = summarize(_stop(0.0))["speed_estimate"]
    assert none["anchor_time_s"] == 0.0 and none["anchor_events"] == 0


def test_anchoring_from_the_first_sample_counts_as_an_event():
    k = summarize(_stop(0.0, caps={"RL": (0, 10)}))["speed_estimate"]
    assert k["anchor_events"] == 1
    assert k["anchor_time_s"] == pytest.approx(0.010, abs=1e-9)


def test_no_estimate_and_no_brake():
    assert summarize(make_result(200))["speed_estimate"] is None
    result = _stop(0.01, speed_source="reference")
    result = dataclasses.replace(result, driver_brake=np.zeros(N))
    k = summarize(result)["speed_estimate"]
    assert k["speed_source"] == "reference"
    assert k["rms_error_rel"] is None and k["max_error_rel"] is None
    assert k["max_error_mps"] is None
