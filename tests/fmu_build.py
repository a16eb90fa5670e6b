"""Building test FMUs from the C sources of ``tests/data/fmu`` (gcc, fmpy's FMI headers),
and the mappings of the C ``slip_pid`` (and its four-channel ECU ``slip_pid_ecu``) to
brakesim's signals and to a built-in ``slip_pid`` controller's parameters.

Shared by the tests and benchmarks that run FMU controllers; nothing here is part of
brakesim.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy

SOURCES = Path(__file__).resolve().parent / "data" / "fmu"


def can_build() -> bool:
    """Whether this machine can build the test FMUs (gcc on Linux)."""
    return shutil.which("gcc") is not None and sys.platform.startswith("linux")


def build_fmu(name: str, out_dir: Path, version: str = "2.0") -> Path:
    """``out_dir/<name><2|3>.fmu`` from ``tests/data/fmu/<name>.c`` and its model
    description (``<name>.xml`` for FMI 2.0, ``<name>3.xml`` for 3.0): the C compiled with
    gcc against fmpy's FMI headers into the platform's binary folder of the archive."""
    headers = Path(fmpy.__file__).parent / "c-code"
    three = version == "3.0"
    tag = "3" if three else "2"
    platform = fmpy.platform_tuple if three else fmpy.platform  # x86_64-linux / linux64
    binary = out_dir / f"{name}{tag}.so"
    extra = ["-DBRAKESIM_FMI3", str(SOURCES / "fmi3_unused.c")] if three else []
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-I", str(headers),
                    "-I", str(SOURCES), str(SOURCES / f"{name}.c"), *extra, "-o", str(binary),
                    "-lm"], check=True, capture_output=True)
    fmu = out_dir / f"{name}{tag}.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.write(SOURCES / f"{name}{'3' if three else ''}.xml", "modelDescription.xml")
        zf.write(binary, f"binaries/{platform}/{name}.so")
    return fmu


#: the C slip_pid's mode values 0, 1, ... (its enum's order), for ``modes``
SLIP_PID_MODES = ("off", "off_low_speed", "active", "low_speed_hold")
#: slip_pid's FMU inputs and outputs -> brakesim's signals and quantities (per wheel)
SLIP_PID_IO = {"inputs": {"slip": "slip", "v": "vehicle_speed_mps",
                          "T_driver": "driver_torque_nm", "T_applied": "applied_torque_nm"},
               "outputs": {"T_brake": "brake_torque_nm", "T_contr": "controller_torque_nm",
                           "mode": "state"}}


#: the C twin is the design chapter's slip_pid: a fixed gain, the regulator started from the
#: torque applied at activation, and the hold at rho T_bLPF; these overrides put a built-in
#: ``slip_pid`` (``control.params``) on that same law, to compare the two
TWIN_LAW = ("control.params.activation.start_from_road=false",
            "control.params.activation.drop_wheel_decel_mps2=0",
            "control.params.activation.hold_from_road=false",
            "control.params.activation.hold_ramp_nmps=0")
#: and the full car's shipped scheduled tuning on its fixed-gain twin
TWIN_FULL_CAR = (*TWIN_LAW, "control.params.pid=car_24k")


def slip_pid_start_values(c) -> dict[str, float]:
    """The C FMU's parameters from a built-in ``slip_pid`` controller's own parameters."""
    return slip_pid_param_values(c.params)


def slip_pid_param_values(p) -> dict[str, float]:
    """The C FMU's parameters (its ``modelDescription.xml`` names) from a
    :class:`~brakesim.control.slip.SlipPidParams`: the same law with the same numbers."""
    a = p.activation
    return dict(setpoint=p.setpoint, K=p.pid.gain, tau1=p.pid.tau1_s, tau2=p.pid.tau2_s,
                Tf=p.pid.filter_s, Tt=p.pid.tracking_s, rho_off=a.rho_off, rho_on=a.rho_on,
                rho=a.rho, lambda1_th=a.lambda1_th, lambda2_th=a.lambda2_th,
                tb_rate_max=a.tb_rate_max, tb_release_rate_max=a.tb_release_rate,
                v_on=a.v_on_mps, v_stop=a.v_stop_mps, h_v=a.h_v_mps,
                torque_lpf_s=a.torque_lpf_s, tb_rate_filter_s=a.tb_rate_filter_s)


def ecu_mapping(wheels) -> tuple[dict[str, str], dict[str, str]]:
    """The central ECU's ``inputs`` and ``outputs``: channel ``<wheel>`` of each variable of
    SLIP_PID_IO (``slip_FL: FL.slip``, ``T_brake_RR: RR.brake_torque_nm``, ...)."""
    io = SLIP_PID_IO
    return ({f"{n}_{w}": f"{w}.{x}" for w in wheels for n, x in io["inputs"].items()},
            {f"{n}_{w}": f"{w}.{x}" for w in wheels for n, x in io["outputs"].items()})


def ecu_start_values(builtins) -> dict[str, float]:
    """The central ECU's parameters, channel ``<wheel>`` tuned as the built-in ``slip_pid``
    controller ``builtins[wheel]`` (``K_FL``, ``setpoint_RR``, ...)."""
    return {f"{k}_{w}": v for w, c in builtins.items()
            for k, v in slip_pid_start_values(c).items()}
