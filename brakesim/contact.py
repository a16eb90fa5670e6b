"""Tyre-road contact of one physics step, for every wheel: the law written once.

Per wheel and step (the equations are documented in :mod:`brakesim.sim`):

1. :func:`wheel_slip`: the wheel's heading ``h = (a_y, -a_x) / |a|`` from its spin axis
   ``a``, the centre velocity along and across it (``v_long``, ``v_lat``), the radial load
   ``fz = max(kz (r0 - z) - cz v_z, 0)`` (0 off the ground), the slip velocity
   ``v_sx = v_long - omega r`` and the transient slips, exact for ``sigma`` and the slip
   velocity held over the step (``g = 1 - exp(-|v| dt / sigma)``)::

       lambda' <- lambda' (1 - g) + v_sx g / |v|,
       tan(alpha') <- tan(alpha') (1 - g) - v_lat g / |v|

   (``lambda' += v_sx dt / sigma_x`` when ``|v| dt / sigma < 1e-9``);
2. the road's surface under the centre (:func:`brakesim.road.road_surface_index`) and the
   tyre's steady-state force there at ``(lambda', alpha' = atan(tan(alpha')), fz)``
   (:func:`brakesim.tyre.table.tyre_forces`, or a Python tyre's ISO-W ``forces``);
3. :func:`wheel_patch`: the secant relaxation lengths ``sigma = max(|f / slip| / c, sigma_min)``
   for the next step, the anchored carcass spring ``u += v dt`` clipped to
   ``|u| <= mu_peak fz / c``, its force ``-(c u + c_stick v)`` (limited to ``mu_peak fz``)
   below ``slide_speed`` blended into the slip force with ``(1 + cos)/2`` weights (all of it
   below ``stick_speed``), the world force ``(fx h - fy h_perp, fz)`` at the patch ``r``
   below the centre and its moment into ``xfrc_applied``, and the output row.

Signs: ``slip`` (lambda) positive braking; brakesim's slip angle ``alpha`` with
``tan(alpha) = -v_lat / |v_long|`` (positive gives ``fy > 0``; ISO-W's is ``-alpha``);
``fx`` positive forward, ``fy`` positive left.

:func:`contact_step` runs every wheel with compiled tyres; :func:`contact_step_python_tyres`
runs the same two kernels with any :class:`brakesim.tyre.TyreModel` in between.
:func:`build_contact` prepares the records of a run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from brakesim.core.jit import drop_if_changed, jit

drop_if_changed(__file__, ("road.py", "tyre/table.py", "tyre/burckhardt.py",
                           "tyre/magic_formula.py"))

from brakesim.core.records import CONTACT_OUT  # noqa: E402
from brakesim.road import road_surface_index  # noqa: E402
from brakesim.tyre.table import TYRE, compiled_tyre, tyre_forces, tyre_table  # noqa: E402

f8, i8 = np.float64, np.int64

#: constants of the contact shared by every wheel of a run
CONTACT_PARAMS = np.dtype([
    ("rolling_radius_m", f8),  # r: patch below the centre, omega r the wheel speed
    ("unloaded_radius_m", f8),  # r0: the tyre touches the road below it
    ("tyre_stiffness_npm", f8),  # kz, radial
    ("tyre_damping_nspm", f8),  # cz, radial
    ("dt_s", f8),  # physics step
    ("stick_speed_mps", f8),  # below it the force is the anchored carcass spring's
    ("slide_speed_mps", f8),  # above it the force is the slip model's
    ("stick_damping_nspm", f8),  # c_stick, carcass damper of the anchored contact
    ("min_relaxation_m", f8),  # sigma_min, floor of the secant relaxation lengths
    ("slip_speed_floor_mps", f8),  # denominator floor of the logged kinematic slip
])

#: where one wheel's signals are, and its carcass
WHEEL_CONTACT = np.dtype([
    ("pos_adr", i8),  # sensordata address of the centre position (x, y, z), world
    ("vel_adr", i8),  # ... of the centre linear velocity (3), world
    ("axis_adr", i8),  # ... of the spin axis (3), world
    ("omega_adr", i8),  # ... of the spin rate
    ("xfrc_adr", i8),  # 6 * body index: the wheel body's row in flat xfrc_applied
    ("carcass_x_npm", f8),  # cx: longitudinal carcass stiffness, slip stiffness / sigma_x
    ("carcass_y_npm", f8),  # cy: lateral, cornering stiffness / sigma_y
])

#: one wheel's contact state, carried from step to step
CONTACT_STATE = np.dtype([
    ("slip", f8),  # transient braking slip lambda'
    ("tan_alpha", f8),  # tan of the transient slip angle alpha' (brakesim's sign)
    ("sigma_x_m", f8),  # longitudinal relaxation length
    ("sigma_y_m", f8),  # lateral relaxation length
    ("u_x_m", f8),  # anchored carcass deflection, longitudinal
    ("u_y_m", f8),  # ... lateral
])

#: the scratch a wheel's kinematics hand from wheel_slip to wheel_patch (one record reused)
CONTACT_KINEMATICS = np.dtype([
    ("px_m", f8), ("py_m", f8), ("pz_m", f8),  # wheel centre, world
    ("heading_x", f8), ("heading_y", f8),  # unit heading in the ground plane
    ("omega_radps", f8),  # spin rate
    ("v_long_mps", f8), ("v_lat_mps", f8),  # centre velocity along / across the heading
    ("v_slip_mps", f8),  # v_long - omega r
    ("speed_mps", f8),  # |v_long|
    ("fz_n", f8),  # radial load
    ("slip", f8),  # lambda' after this step's update
    ("tan_alpha", f8),  # tan(alpha') after the update
    ("alpha_rad", f8),  # atan(tan_alpha)
    ("surface", i8),  # index of the surface under the centre
    ("finite", i8),  # 1 when wheel_patch found fx, fy, v_long finite
])



@jit(inline=True)
def _relax(value: float, rate_input: float, speed: float, sigma: float, dt: float) -> float:
    """One exact step of ``d value / dt = (rate_input - speed value) / sigma``."""
    a = speed / sigma
    if a * dt > 1e-9:
        g = -math.expm1(-a * dt)
        return value * (1.0 - g) + rate_input * g / speed
    return value + rate_input * dt / sigma


@jit(inline=True)
def wheel_slip(sd, params, wheel, state, kin) -> None:
    """Phase 1: kinematics, radial load and transient-slip update of one wheel.

    Reads the ``sensordata`` array ``sd`` at the addresses of ``wheel`` (a
    :data:`WHEEL_CONTACT` record), updates ``state`` (:data:`CONTACT_STATE`) and fills ``kin``
    (:data:`CONTACT_KINEMATICS`; its ``surface`` is the caller's to set).
    """
    pa, va, aa = wheel["pos_adr"], wheel["vel_adr"], wheel["axis_adr"]
    px, py, pz = sd[pa], sd[pa + 1], sd[pa + 2]
    vx, vy, vz = sd[va], sd[va + 1], sd[va + 2]
    ax_, ay_ = sd[aa], sd[aa + 1]
    om = sd[wheel["omega_adr"]]
    hn = math.hypot(ax_, ay_)
    hx, hy = ay_ / hn, -ax_ / hn  # heading = spin axis x up
    v_long = vx * hx + vy * hy
    v_lat = vy * hx - vx * hy  # lateral axis = up x heading = (-hy, hx)
    defl = params["unloaded_radius_m"] - pz
    fz = (params["tyre_stiffness_npm"] * defl - params["tyre_damping_nspm"] * vz
          if defl > 0.0 else 0.0)
    if fz < 0.0:
        fz = 0.0
    vsx = v_long - om * params["rolling_radius_m"]
    av = abs(v_long)
    dt = params["dt_s"]
    # transient slip states, exact for sigma and slip velocity held over the step
    state["slip"] = _relax(state["slip"], vsx, av, state["sigma_x_m"], dt)
    state["tan_alpha"] = _relax(state["tan_alpha"], -v_lat, av, state["sigma_y_m"], dt)
    kin["px_m"], kin["py_m"], kin["pz_m"] = px, py, pz
    kin["heading_x"], kin["heading_y"] = hx, hy
    kin["omega_radps"] = om
    kin["v_long_mps"], kin["v_lat_mps"] = v_long, v_lat
    kin["v_slip_mps"], kin["speed_mps"] = vsx, av
    kin["fz_n"] = fz
    kin["slip"] = state["slip"]
    kin["tan_alpha"] = state["tan_alpha"]
    kin["alpha_rad"] = math.atan(state["tan_alpha"])


@jit(inline=True)
def _clip(value: float, limit: float) -> float:
    return limit if value > limit else (-limit if value < -limit else value)


@jit(inline=True)
def _anchored_blend(params, wheel, state, kin, fx: float, fy: float, f_max: float):
    """The anchored carcass spring, and below slide speed its force blended into the slip
    force (cosine weights; all of it below stick speed). Returns ``(fx, fy)``."""
    ckx, cky = wheel["carcass_x_npm"], wheel["carcass_y_npm"]
    dt = params["dt_s"]
    vsx, v_lat, av = kin["v_slip_mps"], kin["v_lat_mps"], kin["speed_mps"]
    u = _clip(state["u_x_m"] + vsx * dt, f_max / ckx)
    state["u_x_m"] = u
    u2 = _clip(state["u_y_m"] + v_lat * dt, f_max / cky)
    state["u_y_m"] = u2
    v_stick, v_slide = params["stick_speed_mps"], params["slide_speed_mps"]
    if av < v_slide:
        c_stick = params["stick_damping_nspm"]
        sxf = -(ckx * u + c_stick * vsx)
        syf = -(cky * u2 + c_stick * v_lat)
        n2 = math.hypot(sxf, syf)
        if n2 > f_max:
            sxf *= f_max / n2
            syf *= f_max / n2
        if av <= v_stick:
            fx, fy = sxf, syf
        else:
            w_s = 0.5 * (1.0 + math.cos(math.pi * (av - v_stick) / (v_slide - v_stick)))
            fx += w_s * (sxf - fx)
            fy += w_s * (syf - fy)
    return fx, fy


@jit(inline=True)
def wheel_patch(params, wheel, state, kin, fx_n, fy_n, peak_mu, xfrc, out_row) -> float:
    """Phase 3: relaxation lengths, anchored spring and blend, the patch force into ``xfrc``
    and the :data:`~brakesim.core.records.CONTACT_OUT` row ``out_row``; the slip work of the
    step [J], ``-(fx v_sx + fy v_lat) dt``.

    ``fx_n``, ``fy_n`` are the tyre's steady-state forces at ``kin`` (brakesim's signs; not
    read when ``kin["fz_n"] == 0``), ``peak_mu`` the peak friction of the surface. If fx, fy
    or v_long are not finite, sets ``kin["finite"] = 0`` and writes nothing (returns 0).
    """
    fz = kin["fz_n"]
    fx, fy = fx_n, fy_n
    if fz > 0.0:
        li, ti = kin["slip"], kin["tan_alpha"]
        sig_min = params["min_relaxation_m"]
        # secant relaxation lengths for the next step
        if li > 1e-7 or li < -1e-7:
            s_new = abs(fx / li) / wheel["carcass_x_npm"]
            state["sigma_x_m"] = s_new if s_new > sig_min else sig_min
        if ti > 1e-7 or ti < -1e-7:
            s_new = abs(fy / ti) / wheel["carcass_y_npm"]
            state["sigma_y_m"] = s_new if s_new > sig_min else sig_min
        fx, fy = _anchored_blend(params, wheel, state, kin, fx, fy, peak_mu * fz)
    else:
        fx = 0.0
        fy = 0.0
        state["u_x_m"] = 0.0
        state["u_y_m"] = 0.0
    v_long = kin["v_long_mps"]
    if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(v_long)):
        kin["finite"] = 0
        return 0.0
    kin["finite"] = 1
    # world force at the patch (r below the centre) and its moment about the centre
    r = params["rolling_radius_m"]
    hx, hy = kin["heading_x"], kin["heading_y"]
    fwx = fx * hx - fy * hy
    fwy = fx * hy + fy * hx
    b = wheel["xfrc_adr"]
    xfrc[b] = fwx
    xfrc[b + 1] = fwy
    xfrc[b + 2] = fz
    xfrc[b + 3] = r * fwy
    xfrc[b + 4] = -r * fwx
    vsx, v_lat, av = kin["v_slip_mps"], kin["v_lat_mps"], kin["speed_mps"]
    v_floor = params["slip_speed_floor_mps"]
    out_row["omega_radps"] = kin["omega_radps"]
    out_row["v_long_mps"] = v_long
    out_row["slip"] = vsx / (av if av > v_floor else v_floor)
    out_row["alpha_rad"] = kin["alpha_rad"]
    out_row["fx_n"] = fx
    out_row["fy_n"] = fy
    out_row["fz_n"] = fz
    out_row["surface"] = kin["surface"]
    out_row["px_m"] = kin["px_m"]
    out_row["py_m"] = kin["py_m"]
    out_row["pz_m"] = kin["pz_m"]
    out_row["v_slip_mps"] = vsx
    out_row["v_lat_mps"] = v_lat
    return -(fx * vsx + fy * v_lat) * params["dt_s"]


class ContactArrays(NamedTuple):
    """The records of a run's contact, updated in place by :func:`contact_step`."""

    params: np.ndarray  # (1,) CONTACT_PARAMS
    wheels: np.ndarray  # (wheels,) WHEEL_CONTACT, vehicle.wheels order
    states: np.ndarray  # (wheels,) CONTACT_STATE
    kinematics: np.ndarray  # (1,) CONTACT_KINEMATICS scratch
    road: np.ndarray  # (1,) brakesim.road.ROAD
    patches: np.ndarray  # brakesim.road.ROAD_PATCH
    tyres: np.ndarray  # (surfaces,) brakesim.tyre.table.TYRE (zeros for Python tyres)
    peak_mu: np.ndarray  # (surfaces,) the tyres' peak friction at the mean static load
    out: np.ndarray  # (wheels,) CONTACT_OUT


@jit(inline=True)
def wheel_begin(sd, c, i):
    """Wheel ``i``'s kinematics, load and transient slip (:func:`wheel_slip`) and the road
    surface under it; returns the surface index."""
    kin = c.kinematics[0]
    wheel_slip(sd, c.params[0], c.wheels[i], c.states[i], kin)
    si = road_surface_index(c.road[0], c.patches, kin["px_m"], kin["py_m"])
    kin["surface"] = si
    return si


@jit(inline=True)
def wheel_end(c, i, si, fx, fy, xfrc):
    """Wheel ``i``'s patch with the tyre forces ``fx``, ``fy`` (:func:`wheel_patch`);
    returns its slip work [J], or nan when the wheel's force or speed is not finite."""
    kin = c.kinematics[0]
    de = wheel_patch(c.params[0], c.wheels[i], c.states[i], kin, fx, fy, c.peak_mu[si],
                     xfrc, c.out[i])
    return de if kin["finite"] != 0 else np.nan


@jit
def contact_step(sd, c, xfrc):
    """The contact of every wheel with compiled tyres: ``(bad_wheel, e_tyre_J)``.

    ``sd`` sensordata, ``c`` the run's :class:`ContactArrays`, ``xfrc`` flat
    ``xfrc_applied``. ``bad_wheel`` is the first wheel whose force or speed is not finite
    (-1 if none; the wheels after it are not computed); ``e_tyre_J`` the slip work of the
    wheels computed.
    """
    e_tyre = 0.0
    kin = c.kinematics[0]
    for i in range(c.wheels.shape[0]):
        si = wheel_begin(sd, c, i)
        fx = 0.0
        fy = 0.0
        if kin["fz_n"] > 0.0:
            fx, fy = tyre_forces(c.tyres[si], kin["slip"], kin["alpha_rad"], kin["fz_n"])
        de = wheel_end(c, i, si, fx, fy, xfrc)
        if math.isnan(de):
            return i, e_tyre
        e_tyre += de
    return -1, e_tyre


def contact_step_python_tyres(sd, c: ContactArrays, tyres, xfrc) -> tuple[int, float]:
    """:func:`contact_step` with any tyre model: ``tyres[s].forces(kappa, alpha, fz)`` (ISO-W:
    ``kappa = -lambda'``, ``alpha = -alpha'``, one tyre per road surface) between the same
    compiled phases."""
    e_tyre = 0.0
    kin = c.kinematics[0]
    for i in range(len(c.wheels)):
        si = int(wheel_begin(sd, c, i))
        fx = fy = 0.0
        fz = float(kin["fz_n"])
        if fz > 0.0:
            fx, fy = tyres[si].forces(-float(kin["slip"]), -float(kin["alpha_rad"]), fz)
        de = wheel_end(c, i, si, float(fx), float(fy), xfrc)
        if math.isnan(de):
            return i, e_tyre
        e_tyre += de
    return -1, e_tyre


@dataclass(frozen=True)
class TyreContactParams:
    """Transient-slip and low-speed parameters of the tyre contact."""

    stick_speed_mps: float = 0.5  # below it the force is the anchored carcass spring [m/s]
    slide_speed_mps: float = 1.5  # above it the force is the slip model's [m/s]
    stick_damping_nspm: float = 8000.0  # carcass damper of the anchored contact [N s/m]
    min_relaxation_m: float = 0.002  # floor of the secant relaxation length [m]
    slip_speed_floor_mps: float = 0.1  # denominator floor of the logged kinematic slip [m/s]


@dataclass
class Contact:
    """A run's contact (see :func:`build_contact`)."""

    arrays: ContactArrays
    tyres: list  # the tyre on each road surface (road.surfaces order)
    python_tyres: str  # why the tyres need the host loop ("" when they are compiled)


def contact_params(vehicle, params: TyreContactParams) -> np.void:
    """The :data:`CONTACT_PARAMS` record of ``vehicle`` (a :class:`brakesim.Vehicle`)."""
    if not 0 <= params.stick_speed_mps < params.slide_speed_mps:
        raise ValueError("contact: need 0 <= stick_speed_mps < slide_speed_mps")
    return np.array([(
        vehicle.rolling_radius_m, vehicle.unloaded_radius_m, vehicle.tyre_stiffness_npm,
        vehicle.tyre_damping_nspm, vehicle.dt_s, params.stick_speed_mps,
        params.slide_speed_mps, params.stick_damping_nspm, params.min_relaxation_m,
        params.slip_speed_floor_mps,
    )], dtype=CONTACT_PARAMS)[0]


def build_contact(vehicle, data, tyre, road, params: TyreContactParams) -> Contact:
    """The contact records of a run of ``vehicle`` on ``road`` with ``tyre``.

    Calls ``mujoco.mj_forward(vehicle.model, data)`` for the static loads: the weight split
    by :meth:`~brakesim.Vehicle.static_load_split` evenly over the front and the rear
    wheels. The carcass stiffnesses are the tyre's on dry asphalt (the carcass is the
    tyre's, not the road's) at the static load: ``cx = slip_stiffness / sigma_x``,
    ``cy = cornering_stiffness / sigma_y`` (secants over 1e-4 of slip and slip angle), and
    the states start at ``sigma_x``, ``sigma_y``. ``peak_mu[s]`` is ``peak_mu_x`` of the
    tyre on surface ``s`` at the mean static load.
    """
    import mujoco

    m = vehicle.model
    wheels = vehicle.wheels
    nw = len(wheels)
    record = contact_params(vehicle, params)
    mujoco.mj_forward(m, data)
    weight = vehicle.mass_kg * -m.opt.gravity[2]
    front_share = vehicle.static_load_split(data)
    n_front = sum(1 for w in wheels if w.is_front)
    fz0 = [
        weight * (front_share / n_front if w.is_front else (1 - front_share) / (nw - n_front))
        for w in wheels
    ]
    t0 = tyre.on_surface("dry_asphalt")
    rows, states = [], []
    for i, w in enumerate(wheels):
        ck = -t0.forces(-1e-4, 0.0, fz0[i])[0] / 1e-4
        ca = t0.forces(0.0, -1e-4, fz0[i])[1] / 1e-4  # brakesim's alpha = 1e-4
        sx = t0.relaxation_length_x(fz0[i])
        sy = t0.relaxation_length_y(fz0[i])
        rows.append((w.pos_adr, w.vel_adr, w.axis_adr, w.omega_adr, 6 * w.body,
                     ck / sx, ca / sy))
        states.append((0.0, 0.0, sx, sy, 0.0, 0.0))
    tyres = [tyre.on_surface(s) for s in road.surfaces]
    compiled = all(compiled_tyre(t) for t in tyres)
    arrays = ContactArrays(
        params=np.array([record], dtype=CONTACT_PARAMS),
        wheels=np.array(rows, dtype=WHEEL_CONTACT),
        states=np.array(states, dtype=CONTACT_STATE),
        kinematics=np.zeros(1, dtype=CONTACT_KINEMATICS),
        road=np.array([road.record], dtype=road.record.dtype),
        patches=road.patch_records,
        tyres=tyre_table(tyres) if compiled else np.zeros(1, dtype=TYRE),
        peak_mu=np.array([t.peak_mu_x(sum(fz0) / nw) for t in tyres]),
        out=np.zeros(nw, dtype=CONTACT_OUT))
    reason = "" if compiled else (f"the tyre is {type(tyres[0]).__name__}, a Python class")
    return Contact(arrays, tyres, reason)
