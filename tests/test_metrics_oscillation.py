"""The slip's limit cycle (:func:`brakesim.metrics.slip_oscillation`) on synthetic slips.

The stop: 1 ms samples, true speed v = 25 - 2 t m/s (12 s), every controller active from
t = 0.5 s and handing over at 4.17 m/s (FR: no hand-over speed, so 2.5 m/s), so the slip
counts while v > 4.67 m/s (FR: 3.0 m/s), i.e. t < 10.165 s (FR: 11.0 s), except in
1.5 s > t >= 0.5 s (the first 1.0 s of activity) and, on FL, 6.0 s > t >= 5.0 s (the
1.0 s after its surface changes at t = 5.0 s). The slip is 0.1 plus a sinusoid of known
amplitude and frequency where it counts, and a much larger one (0.3 at 11 Hz) where it
must not.

References: the sinusoids themselves. Tolerances: the half-amplitude to 2e-4 relative
(the sample nearest a crest of a 6 Hz sinusoid is within dt / 2 = 0.5 ms of it, which
lowers it by at most 1 - cos(pi 6 0.001) = 1.8e-4); the frequency to 1e-3 relative (the
crossings are interpolated linearly between samples, an error of order (2 pi f dt)^3);
speeds to one sample (2 mm/s).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from factories import make_result

from brakesim import metrics
from brakesim.metrics import crossing_frequency_hz, slip_oscillation, summarize

DT = 0.001
N = 12000
T = np.arange(N) * DT
V = 25.0 - 2.0 * T
F_HZ = 6.0
BIG, BIG_HZ = 0.3, 11.0  # the oscillation that must not count
ACTIVE_FROM_S = 0.5
CHANGE_S = 5.0  # FL's surface changes here
COUNTED_ABOVE_MPS = 4.17 + 0.5  # FL's slip counts above this speed (hand-over + 0.5 m/s)


def _sine(amplitude, f_hz=F_HZ):
    return amplitude * np.sin(2 * np.pi * f_hz * T)


def _stop(slips: dict[str, np.ndarray], *, handover=4.17, active=None, drop=()):
    """The synthetic stop of the module docstring with the given slips (wheel -> array);
    ``active`` replaces the activity of some wheels; wheels in ``drop`` get no controller."""
    base = make_result(N, ("FL", "FR", "RL", "RR"), with_control=True, dt_s=DT)
    wheels, control = {}, {}
    for w, ws in base.wheels.items():
        surface = (T >= CHANGE_S).astype(np.int64) if w == "FL" else np.zeros(N, np.int64)
        wheels[w] = dataclasses.replace(ws, slip=slips.get(w, np.full(N, 0.1)),
                                        surface_index=surface, speed_mps=V.copy())
        if w in drop:
            continue
        on = (active or {}).get(w, T >= ACTIVE_FROM_S)
        control[w] = dataclasses.replace(base.control[w], active=on,
                                         handover_speed_mps=None if w == "FR" else handover)
    return dataclasses.replace(base, vx_mps=V.copy(), vy_mps=np.zeros(N), wheels=wheels,
                               control=control)


def _fl_slip(amplitude=0.02, *, big=True):
    """FL: 0.1 + ``amplitude`` at 6 Hz where it counts (0.05 in 8.0 s > t >= 7.0 s), and the
    big oscillation before activation, in the first 1.0 s of activity, in the 1.0 s after
    the surface change and at v <= 4.67 m/s (including the 0.5 m/s above the hand-over)."""
    amp = np.where((T >= 7.0) & (T < 8.0), 0.05, amplitude)
    slip = 0.1 + _sine(amp)
    if big:
        hidden = ((T < ACTIVE_FROM_S + 1.0) | ((T >= CHANGE_S) & (T < CHANGE_S + 1.0))
                  | (V <= COUNTED_ABOVE_MPS))
        slip = np.where(hidden, 0.1 + _sine(BIG, BIG_HZ), slip)
    return slip


def test_a_sinusoid_gives_its_amplitude_frequency_and_speed_range():
    """The worst window lies in 8.0 s > t >= 7.0 s (amplitude 0.05 at 6 Hz): half-amplitude
    0.05, 6 Hz, speeds within 11 .. 9 m/s, half a second apart (1 m/s at 2 m/s^2)."""
    osc = slip_oscillation(_stop({"FL": _fl_slip()}))["FL"]
    assert osc.half_amplitude == pytest.approx(0.05, rel=2e-4)
    assert osc.frequency_hz == pytest.approx(F_HZ, rel=1e-3)
    assert 7.0 - DT <= osc.t_start_s and osc.t_end_s <= 8.0
    assert osc.v_high_mps <= 11.0 + 2 * 2 * DT and osc.v_low_mps >= 9.0 - 2 * 2 * DT
    assert osc.v_high_mps - osc.v_low_mps == pytest.approx(2.0 * (0.5 - DT), abs=1e-9)


def test_the_first_second_of_activity_and_after_a_surface_change_is_left_out(monkeypatch):
    """With the big oscillation (0.3) in the excluded spans the measure is that of the
    counted slip alone (the same as without it); counting those spans (settling time 0)
    the big one shows: the exclusion is what keeps it out."""
    with_big = slip_oscillation(_stop({"FL": _fl_slip()}))["FL"]
    without = slip_oscillation(_stop({"FL": _fl_slip(big=False)}))["FL"]
    assert with_big == without
    monkeypatch.setattr(metrics, "OSCILLATION_SETTLE_S", 0.0)
    assert slip_oscillation(_stop({"FL": _fl_slip()}))["FL"].half_amplitude > 0.29


def test_below_the_hand_over_plus_half_a_metre_per_second_is_not_counted(monkeypatch):
    """FL's big oscillation at v <= 4.67 m/s, i.e. also in the 0.5 m/s above its hand-over
    at 4.17 m/s, does not count; FR, without a hand-over speed (2.5 m/s), counts it while
    v > 3.0 m/s. With no margin above the hand-over FL counts the band 4.67 .. 4.17 m/s."""
    fr = np.where(V <= COUNTED_ABOVE_MPS, 0.1 + _sine(BIG, BIG_HZ), 0.1 + _sine(0.02))
    osc = slip_oscillation(_stop({"FL": _fl_slip(), "FR": fr}))
    assert osc["FL"].half_amplitude == pytest.approx(0.05, rel=2e-4)
    assert osc["FR"].half_amplitude == pytest.approx(BIG, rel=1e-3)  # 11 Hz: 6.0e-4
    assert osc["FR"].v_low_mps > 3.0 and osc["FR"].frequency_hz == pytest.approx(BIG_HZ,
                                                                                rel=1e-3)
    monkeypatch.setattr(metrics, "OSCILLATION_ABOVE_HANDOVER_MPS", 0.0)
    fl = slip_oscillation(_stop({"FL": _fl_slip()}))["FL"]
    assert fl.half_amplitude > 0.29 and fl.v_low_mps > 4.17


def test_no_controller_or_no_window_gives_none():
    """RR has no controller; RL is active only from 2.0 to 3.3 s, 0.3 s after its first
    second, shorter than a window: both None. A stretch of 0.7 s gives two windows, the
    second ending at the stretch's end: 0.06 in its last 0.2 s is found."""
    rl_short = (T >= 2.0) & (T < 3.3)
    osc = slip_oscillation(_stop({}, active={"RL": rl_short}, drop=("RR",)))
    assert osc["RR"] is None and osc["RL"] is None
    assert osc["FL"].half_amplitude == 0.0 and osc["FL"].frequency_hz is None
    rl_long = (T >= 2.0) & (T < 3.7)
    tail = 0.1 + _sine(np.where(T >= 3.5, 0.06, 0.01))
    rl = slip_oscillation(_stop({"RL": tail}, active={"RL": rl_long}))["RL"]
    assert rl.half_amplitude == pytest.approx(0.06, rel=2e-4)
    assert rl.t_end_s == pytest.approx(3.7 - DT, abs=DT / 2)
    assert rl.t_start_s == pytest.approx(3.2, abs=DT / 2)


def test_summary_carries_the_measure_per_wheel():
    """summary.json's wheels hold the same half-amplitude, frequency and speeds; a wheel
    without a controller has None in all four."""
    result = _stop({"FL": _fl_slip()}, drop=("RR",))
    fl = summarize(result)["wheels"]["FL"]
    osc = slip_oscillation(result)["FL"]
    assert (fl["slip_oscillation"], fl["slip_oscillation_hz"], fl["slip_oscillation_v_high_mps"],
            fl["slip_oscillation_v_low_mps"]) == (osc.half_amplitude, osc.frequency_hz,
                                                  osc.v_high_mps, osc.v_low_mps)
    rr = summarize(result)["wheels"]["RR"]
    assert [rr[k] for k in ("slip_oscillation", "slip_oscillation_hz",
                            "slip_oscillation_v_high_mps", "slip_oscillation_v_low_mps")] == [
        None] * 4


def test_crossing_frequency_ignores_ripple(monkeypatch):
    """6 Hz at 0.05 with a 150 Hz ripple of 0.008, four times as steep as the 6 Hz wave at
    its zero crossings (2 pi 150 0.008 = 7.5/s against 2 pi 6 0.05 = 1.9/s), over 0.5 s:
    6 Hz to 3 % (the ripple moves a crossing by up to 0.008 / 1.9 = 4.3 ms, at both ends
    of the two periods, 0.33 s, the frequency is taken over: 2.6 %); without the
    hysteresis the ripple's own crossings count and it reads more than 10 Hz. A pure
    0.5 s sinusoid at 3 Hz gives 3 Hz (1e-3); one at 2 Hz, of which the window holds one
    period, gives only one crossing that counts: None, as does a constant."""
    t = T[:500]
    x = 0.05 * np.sin(2 * np.pi * 6.0 * t + 0.3) + 0.008 * np.sin(2 * np.pi * 150.0 * t)
    assert crossing_frequency_hz(t, x) == pytest.approx(6.0, rel=0.03)
    assert crossing_frequency_hz(t, np.sin(2 * np.pi * 3.0 * t + 0.3)) == pytest.approx(
        3.0, rel=1e-3)
    assert crossing_frequency_hz(t, np.sin(2 * np.pi * 2.0 * t + 0.1)) is None
    assert crossing_frequency_hz(t, np.full(500, 0.1)) is None
    monkeypatch.setattr(metrics, "CROSSING_HYSTERESIS", 1e-9)
    assert crossing_frequency_hz(t, x) > 10.0
