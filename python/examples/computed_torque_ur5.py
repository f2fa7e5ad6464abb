"""Computed torque on the flexible UR5, designed on its rigid model.

The flexible UR5 (`robots/ur5_flex`: harmonic-drive joints with springs, flexible upper arm and
forearm; 20 coordinates) follows a quintic move of three joints over 1.5 s. The controller sees
the motor encoders and computes tau = M_r(qm)·(a_ref + Kp·e + Kd·ė) + h_r(qm, vm) on the rigid
counterpart (one call of the package's inverse dynamics per tick: it returns M_r·a + h_r). The
unmodelled flexibility shows as link-side tracking error and tip vibration after the move.

    python python/examples/computed_torque_ur5.py
"""

from pathlib import Path

import numpy as np

import flexkane

ROOT = Path(__file__).resolve().parents[2]
UR5 = ROOT / "robots" / "ur5_flex"


def quintic(t, q0, q1, duration):
    s = np.clip(t / duration, 0.0, 1.0)
    d = q1 - q0
    p = q0 + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
    v = d * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    a = d * (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    if t > duration:
        v, a = 0 * v, 0 * a
    return p, v, a


def main():
    model = flexkane.load(UR5 / "ur5.urdf", UR5 / "ur5_flex_links.yaml")
    rigid = model.rigid_counterpart()
    rdata = rigid.create_data()
    motors = np.array(model.actuated)
    links = np.array(model.joint_coordinates)
    n = len(model.joints)
    q0 = np.zeros(n)
    q1 = np.zeros(n)
    q1[:3] = [0.8, -0.5, 0.7]
    wn, zeta = 30.0, 1.0  # closed-loop bandwidth [rad/s] and damping
    kp, kd = wn**2, 2 * zeta * wn

    def controller(t, q, v):
        qm, vm = q[motors], v[motors]
        r, rd, rdd = quintic(t, q0, q1, 1.5)
        a = rdd + kp * (r - qm) + kd * (rd - vm)
        return flexkane.inverse_dynamics(rigid, rdata, qm, vm, a)

    sim = flexkane.Simulator(model)  # released from rest at q = 0: the loop catches the sag
    result = sim.track(2.5, controller, rate=1000.0, dt=0.002)
    t = result.t
    ref = np.array([quintic(x, q0, q1, 1.5)[0] for x in t])
    link_q = result.values[:, 1 + links]
    motor_q = result.values[:, 1 + motors]
    err_link = link_q - ref
    err_motor = motor_q - ref
    data = model.create_data()
    tips = np.array([
        np.concatenate(list(flexkane.tip_deflections(model, data, row[1 : 1 + model.nq]).values()))
        for row in result.values
    ])
    after = t > 1.5
    print(f"{len(result)} rows, {result.summary['ticks']} ticks, "
          f"{result.summary['accepted_steps']} integrator steps")
    print("RMS tracking error, motor side [mrad]:", np.round(1e3 * np.sqrt((err_motor**2).mean(0)), 3))
    print("RMS tracking error, link side  [mrad]:", np.round(1e3 * np.sqrt((err_link**2).mean(0)), 3))
    print(f"max |tip deflection| during the move: {1e3 * np.abs(tips[~after]).max():.2f} mm; "
          f"RMS after it: {1e3 * np.sqrt((tips[after] ** 2).mean()):.3f} mm")


if __name__ == "__main__":
    main()
