"""A PD controller written in Python on the paper's robot, plotted with Matplotlib.

The controller runs at 1 kHz (zero-order hold) on the motor encoders: a quintic move of the
three motors from rest to (0.6, -0.4, 0.3) rad in 2 s, PD on the motor angle plus the gravity
torque of the rigid counterpart at the measured motor angles (computed with the package's own
inverse dynamics). The links bend and the joint springs twist under it: the plot shows the motor
and link-side angles and the tip deflection of link 2.

    python python/examples/pd_paper.py            # writes out/python/pd_paper.png
"""

from pathlib import Path

import numpy as np

import flexkane

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "robots" / "paper"
OUT = ROOT / "out" / "python"


def quintic(t, q0, q1, duration):
    s = np.clip(t / duration, 0.0, 1.0)
    return q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def main():
    model = flexkane.load(PAPER / "paper.urdf", PAPER / "paper_flex.yaml")
    rigid = model.rigid_counterpart()
    rigid_data = rigid.create_data()
    motors = np.array(model.actuated)
    target = np.array([0.6, -0.4, 0.3])
    kp = np.array([1e6, 1e6, 2e5])  # N·m/rad on the link side of the gearbox
    kd = np.array([5e5, 5e5, 5e4])  # N·m·s/rad
    zero = np.zeros(rigid.nq)

    def controller(t, q, v):
        qm, vm = q[motors], v[motors]
        ref = quintic(t, np.zeros(3), target, 2.0)
        gravity = flexkane.inverse_dynamics(rigid, rigid_data, qm, zero, zero)
        return kp * (ref - qm) - kd * vm + gravity

    sim = flexkane.Simulator(model)  # the defaults: radau5, rtol 1e-2, atol scaled to the model
    result = sim.track(5.0, controller, rate=1000.0, dt=0.005)
    data = model.create_data()
    tips = np.array(
        [flexkane.tip_deflections(model, data, row[1 : 1 + model.nq])["link2"] for row in result.values]
    )
    final = result.values[-1]
    print(f"{len(result)} rows, {result.summary['ticks']} control ticks, "
          f"{result.summary['accepted_steps']} steps")
    for j, name in enumerate(model.joints):
        print(f"{name}: motor {final[1 + motors[j]]:+.4f} rad (target {target[j]:+.4f}), "
              f"link {final[1 + model.joint_coordinates[j]]:+.4f} rad")
    print(f"max |tip link2| = {np.abs(tips).max() * 1000:.1f} mm")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for j, name in enumerate(model.joints):
        ax1.plot(result.t, result[f"{name}.motor"], label=f"{name}.motor")
        ax1.plot(result.t, result[name], "--", label=f"{name} (link side)")
    ax1.set_ylabel("angle [rad]")
    ax1.legend(ncol=2, fontsize=8)
    ax2.plot(result.t, tips[:, 0] * 1000, label="tip link2 y")
    ax2.plot(result.t, tips[:, 1] * 1000, label="tip link2 z")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("tip deflection [mm]")
    ax2.legend(fontsize=8)
    fig.suptitle("Python PD + gravity compensation at 1 kHz, paper robot")
    OUT.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT / "pd_paper.png", dpi=100)
    print(f"wrote {OUT / 'pd_paper.png'}")


if __name__ == "__main__":
    main()
