"""RotorPy reference trajectories for saddle's plant (crates/saddle-quad/tests/plant_rotorpy.rs).

Flies RotorPy's `Multirotor` (rotorpy/vehicles/multirotor.py, RotorPy 3.0.0) with `aero=True`
(rotor drag, induced inflow, translational lift, parasitic drag) and its first-order motor lag
on open-loop rotor-speed commands, for the Hummingbird and Crazyflie parameter sets, and writes
one CSV per (vehicle, sequence) under crates/saddle-quad/tests/fixtures/rotorpy/.

Frames. RotorPy's world frame has z up and its body frame is x forward, y left, z up (FLU);
saddle's are NED (z down) and x forward, y right, z down (FRD). With P = diag(1, -1, -1), a
rotation of pi about x:
    x_ned = P x_rotorpy,  v_ned = P v_rotorpy,  Omega_frd = P Omega_flu,  R_ned = P R_rotorpy P
and saddle's ZYX Euler angles [psi, theta, phi] are read off R_ned. Rotor order: RotorPy's
r1..r4 sit at d(+,+), d(+,-), d(-,-), d(-,+) in FLU with directions (+1, -1, +1, -1); in FRD
those are front-left, front-right, rear-right, rear-left, which are saddle's rotors 3, 4, 1, 2
(eq. 8: 1 rear-right, 2 rear-left, 3 front-left, 4 front-right; 1 and 3 spin about +e3 down,
the same physical spin as RotorPy's direction +1). So rotorpy[r1, r2, r3, r4] = saddle[3, 4, 1, 2].
Every column of the CSV is in saddle's convention and rotor order.

Integration: scipy solve_ivp DOP853 with rtol = atol = 1e-12 per command interval (RotorPy's
`integrator_kwargs`), so RotorPy's own integration error is far below the Rust test's tolerance.

Run (pinned RotorPy version; from the repository root):
    python3 -m venv /tmp/venv-rotorpy && . /tmp/venv-rotorpy/bin/activate
    pip install rotorpy==3.0.0
    python tools/rotorpy/generate_fixtures.py
"""

import copy
import math
import os

import numpy as np
import rotorpy
from rotorpy.vehicles.crazyflie_params import quad_params as crazyflie_params
from rotorpy.vehicles.hummingbird_params import quad_params as hummingbird_params
from rotorpy.vehicles.multirotor import Multirotor
from scipy.spatial.transform import Rotation

ROTORPY_VERSION = "3.0.0"
OUT = os.path.join(os.path.dirname(__file__), "..", "..", "crates", "saddle-quad", "tests",
                   "fixtures", "rotorpy")
DT = 0.02          # command hold and row spacing, s
DURATION = 1.6     # s
P = np.diag([1.0, -1.0, -1.0])
# saddle rotor i (0-based) is RotorPy rotor SADDLE_TO_ROTORPY[i].
SADDLE_TO_ROTORPY = [2, 3, 0, 1]


def to_rotorpy_order(w_saddle):
    w = np.zeros(4)
    for i, j in enumerate(SADDLE_TO_ROTORPY):
        w[j] = w_saddle[i]
    return w


def to_saddle_order(w_rotorpy):
    return np.array([w_rotorpy[j] for j in SADDLE_TO_ROTORPY])


def hover_speed(params):
    return math.sqrt(params["mass"] * 9.81 / (4.0 * params["k_eta"]))


# Rotor-speed commands in saddle order as a function of t and the hover speed wh. Each value is
# rounded to 1e-3 rad/s so that the CSV holds it exactly.
def hover_step(t, wh, amp):
    return [1.03 * wh] * 4


def pulse(signs, amp, t, wh, collective=1.005):
    # +amp for 0.1 s, -amp for 0.1 s (the rate built up is taken out again), then level speeds:
    # the vehicle keeps the angle and accelerates sideways, so every airspeed term acts.
    k = 0.0
    if 0.1 <= t < 0.2:
        k = amp
    elif 0.2 <= t < 0.3:
        k = -amp
    return [wh * (collective + k * s) for s in signs]


# Signs per saddle rotor (eq. 8 rows): roll +phi raises rotors 2, 3 (left); pitch +theta raises
# 3, 4 (front); yaw +psi raises 2, 4 (the rotors that spin about -e3).
ROLL = [-1, 1, 1, -1]
PITCH = [-1, -1, 1, 1]
YAW = [-1, 1, -1, 1]


# Amplitudes per vehicle, so that each sequence tilts the vehicle by 5-30 degrees (the
# Hummingbird's rotors lag 5 ms, the Crazyflie's 72 ms, and their inertia-to-arm ratios differ).
AMP = {"hummingbird": {"tilt": 0.06, "yaw": 0.15, "sines": 0.01},
       "crazyflie": {"tilt": 0.02, "yaw": 0.15, "sines": 0.004}}


def roll_pulse(t, wh, amp):
    return pulse(ROLL, amp["tilt"], t, wh)


def pitch_pulse(t, wh, amp):
    return pulse(PITCH, amp["tilt"], t, wh)


def yaw_pulse(t, wh, amp):
    return pulse(YAW, amp["yaw"], t, wh)


def mixed_sines(t, wh, amp):
    f = [1.3, 1.7, 2.3, 2.9]
    ph = [0.0, 1.1, 2.3, 4.0]
    a = amp["sines"]
    return [wh * (1.01 + a * math.sin(2 * math.pi * f[i] * t + ph[i])) for i in range(4)]


SEQUENCES = {
    "hover_step": (hover_step, 0.0),
    "roll_pulse": (roll_pulse, 0.3),
    "pitch_pulse": (pitch_pulse, -0.4),
    "yaw_pulse": (yaw_pulse, 0.0),
    "mixed_sines": (mixed_sines, 0.3),
}

VEHICLES = {"hummingbird": hummingbird_params, "crazyflie": crazyflie_params}


def saddle_row(t, cmd_saddle, state):
    x = P @ state["x"]
    v = P @ state["v"]
    w = P @ state["w"]
    r = P @ Rotation.from_quat(state["q"]).as_matrix() @ P
    theta = -math.asin(max(-1.0, min(1.0, r[2, 0])))
    phi = math.atan2(r[2, 1], r[2, 2])
    psi = math.atan2(r[1, 0], r[0, 0])
    rotors = to_saddle_order(state["rotor_speeds"])
    vals = [t] + list(cmd_saddle) + list(x) + [psi, theta, phi] + list(v) + list(w) + list(rotors)
    return vals


def fly(name, params, seq, seq_fn, yaw_rotorpy):
    wh = hover_speed(params)
    q0 = Rotation.from_euler("z", yaw_rotorpy).as_quat()  # [i, j, k, w]
    state = {
        "x": np.zeros(3),
        "v": np.zeros(3),
        "q": q0,
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, wh),
    }
    quad = Multirotor(
        copy.deepcopy(params),
        initial_state=copy.deepcopy(state),
        control_abstraction="cmd_motor_speeds",
        aero=True,
        integrator_kwargs={"method": "DOP853", "rtol": 1e-12, "atol": 1e-12},
    )
    n = int(round(DURATION / DT))
    rows = []
    for k in range(n + 1):
        t = k * DT
        cmd = [round(c, 3) for c in seq_fn(t, wh, AMP[name])] if k < n else [float("nan")] * 4
        assert k == n or all(0.0 <= c <= params["rotor_speed_max"] for c in cmd)
        rows.append(saddle_row(t, cmd, state))
        if k < n:
            control = {"cmd_motor_speeds": to_rotorpy_order(np.array(cmd))}
            state = quad.step(state, control, DT)
    path = os.path.join(OUT, f"{name}_{seq}.csv")
    with open(path, "w") as f:
        f.write(f"# RotorPy {rotorpy_version()} Multirotor, {name}_params.py, aero=True, motor lag on, "
                f"cmd_motor_speeds, DOP853 rtol=atol=1e-12; sequence {seq}\n")
        f.write("# saddle frames: NED inertial (z down), FRD body, ZYX Euler [psi, theta, phi]; "
                "saddle rotor order (1 rear-right, 2 rear-left, 3 front-left, 4 front-right); "
                "x_ned = diag(1,-1,-1) x_rotorpy\n")
        f.write("# cmd_i is held over [t, t + 0.02 s); the last row has none\n")
        f.write("t,cmd1,cmd2,cmd3,cmd4,x,y,z,psi,theta,phi,vx,vy,vz,p,q,r,w1,w2,w3,w4\n")
        for vals in rows:
            f.write(",".join(fmt(i, x) for i, x in enumerate(vals)) + "\n")
    last = rows[-1]
    print(f"{path}: |x| {np.linalg.norm(last[5:8]):.3f} m, |v| {np.linalg.norm(last[11:14]):.3f} m/s, "
          f"max tilt {max(max(abs(r[9]), abs(r[10])) for r in rows) * 180 / math.pi:.1f} deg")


def fmt(i, x):
    if i == 0:
        return f"{x:.2f}"
    if 1 <= i <= 4:
        return "nan" if math.isnan(x) else f"{x:.3f}"
    return f"{x:.11e}"


def rotorpy_version():
    try:
        from importlib.metadata import version
        return version("rotorpy")
    except Exception:
        return "unknown"


def main():
    v = rotorpy_version()
    assert v == ROTORPY_VERSION, f"fixtures are pinned to RotorPy {ROTORPY_VERSION}, found {v}"
    os.makedirs(OUT, exist_ok=True)
    for name, params in VEHICLES.items():
        for seq, (fn, yaw) in SEQUENCES.items():
            fly(name, params, seq, fn, yaw)


if __name__ == "__main__":
    main()
