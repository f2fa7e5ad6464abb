"""Geometrically exact reference for flexkane: a converged lumped-segment chain in MuJoCo.

Issue 11, item 3. Builds the rigid-finite-element chain (Wittbrodt / Kruszewski) of a robots/
arm from its URDF and flexibility YAML, runs it at S, 2S and 4S segments per flexible link,
extrapolates (Richardson, with the observed order of every output) and writes the reference
numbers to tests/fixtures/reference/ (numbers, not the engine).

Model (matched to flexkane's model of a link, src/model/modal.rs and src/kane/rnea.rs):

* A flexible link of length L is divided into S elements of length l = L/S. The rigid pieces are
  a half-length piece at each end and S-1 full pieces between them (S+1 pieces), joined at the S
  nodes by a pair of bending hinges about the beam's two bending axes (Z_b for deflection along
  Y_b, stiffness EI_y/l; Y_b for deflection along Z_b, stiffness EI_z/l). Each piece carries the
  beam line mass rho*len as a thin rod (rod inertia about its centre, none about the axis). The
  chain is inextensible and geometrically exact (finite rotations); it converges as 1/S^2.
* The URDF <inertial> of a flexible link is the whole link including the beam. The beam line
  mass rho (along the neutral axis from `origin`, direction `axis`, length L) moves with the
  deformation; the residual (the inertial minus that thin rod: the tube cross-section terms) is
  rigid with the link's body frame, i.e. carried by the root piece. Bodies the link carries attach
  to the piece that holds their joint's origin (the tip piece's end for a child at the tip).
* A flexible joint (Spong's model, as flexkane): motor coordinate q with armature I_r N^2 on the
  motor only, link angle theta, spring k (theta - q). In MuJoCo: two hinges in the same body about
  the same axis, the motor hinge (armature) and the spring hinge (stiffness k); link angle = sum.
  Motors locked ("brakes"): the spring hinge alone. A rigid joint with a rotor: one hinge with
  armature I_r N^2. No damping, no contacts, no MuJoCo default armature or damping.

Outputs use flexkane's definitions (README "Coordinates", src/kane/energy.rs `tip_deflections`):
`J` link-side angle, `J.motor` motor angle, `tip.<link>.x|y|z` the displacement of the tip of the
neutral axis from its undeformed place (origin + L axis) in the link's beam frame (X_b along the
neutral axis, Y_b / Z_b the bending directions; the link's body frame is the root piece's frame).
`tip.<link>.x` is the axial shortening (negative).

Run (pip install mujoco numpy pyyaml):
  python3 scripts/reference_chain.py --all                 # every case, fixtures + README table
  python3 scripts/reference_chain.py --case paper_locked_g1
  python3 scripts/reference_chain.py --case soft_pendulum --segments 10,20,40
  python3 scripts/reference_chain.py --checks              # static sag and frequency checks
  python3 scripts/reference_chain.py --case paper_locked_g1 --compare out/locked/states.csv

Default segments 10, 20, 40 (the two 3-D falls 8, 16, 32). Raw runs are cached in
out/reference_chain/ (sampled qpos), so regenerating the fixtures after a change of the output
definitions takes seconds; a change of the chain itself runs everything again (about an hour of
one core).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIXTURES = os.path.join(ROOT, "tests", "fixtures", "reference")


# ----------------------------------------------------------------------------------------------
# Robot description: URDF + flexibility (YAML overlay and inline <flexibility>)
# ----------------------------------------------------------------------------------------------


def rpy_matrix(rpy):
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def mat_to_quat(R):
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    tr = np.trace(R)
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k]) * 2
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q)


def skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def smallest_rotation(a):
    """The smallest rotation taking the x axis onto the unit vector a (README, beam frame);
    for a opposite to x, a half turn about z."""
    x = np.array([1.0, 0, 0])
    c = float(x @ a)
    if c < -1 + 1e-12:
        return np.diag([-1.0, -1.0, 1.0])
    v = np.cross(x, a)
    K = skew(v)
    return np.eye(3) + K + K @ K / (1 + c)


@dataclass
class Inertia:
    """Rigid-body inertia in a body frame: mass [kg], first moment m*c [kg m], inertia about the
    body-frame origin [kg m^2]. Additive; the mass may be zero (a residual)."""

    m: float = 0.0
    h: np.ndarray = field(default_factory=lambda: np.zeros(3))
    io: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    @staticmethod
    def at_com(m, c, ic):
        c = np.asarray(c, float)
        return Inertia(m, m * c, ic + m * (c @ c * np.eye(3) - np.outer(c, c)))

    @staticmethod
    def rod(rho, p0, a, length):
        """Thin rod of line mass rho from p0 along unit a: no inertia about its own axis."""
        m = rho * length
        c = np.asarray(p0, float) + 0.5 * length * a
        # MuJoCo needs a positive-definite inertia: 1e-8 of the transverse value (at least 1e-12 kg m^2) about the axis
        # (no physical effect at the reference's precision).
        it = m * length**2 / 12.0
        if ROD_AXIAL * it >= 1e-12:
            return Inertia.at_com(m, c, it * (np.eye(3) - (1 - ROD_AXIAL) * np.outer(a, a)))
        return Inertia.at_com(m, c, it * (np.eye(3) - np.outer(a, a)) + 1e-12 * np.outer(a, a))

    def __add__(self, o):
        return Inertia(self.m + o.m, self.h + o.h, self.io + o.io)

    def __sub__(self, o):
        return Inertia(self.m - o.m, self.h - o.h, self.io - o.io)

    def com_form(self):
        """(mass, centre of mass, inertia about the centre of mass)."""
        if self.m <= 0:
            raise ValueError("a body of the chain has no mass")
        c = self.h / self.m
        return self.m, c, self.io - self.m * (c @ c * np.eye(3) - np.outer(c, c))


@dataclass
class Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: np.ndarray
    R: np.ndarray
    axis: np.ndarray
    stiffness: float | None = None
    gear_ratio: float = 1.0
    rotor_inertia: float = 0.0


@dataclass
class Beam:
    origin: np.ndarray
    axis: np.ndarray
    length: float
    rho: float
    ei: tuple  # (EI_y or None, EI_z or None): None = rigid in that direction
    Rb: np.ndarray  # beam frame -> body frame (columns X_b, Y_b, Z_b)


@dataclass
class Link:
    name: str
    inertia: Inertia
    beam: Beam | None = None
    children: list = field(default_factory=list)  # joint names
    parent_joint: str | None = None


ROD_AXIAL = 1e-8


class RobotError(Exception):
    pass


def _vec(s, n=3, default=None):
    if s is None:
        return np.array(default, float)
    v = [float(x) for x in str(s).split()]
    if len(v) != n:
        raise RobotError(f"expected {n} numbers, got {s!r}")
    return np.array(v)


def load_robot(urdf_path, flex_path=None):
    """Parse a URDF and its flexibility (inline <flexibility> and an optional YAML overlay that
    overrides key by key). Returns (links, joints, root, gravity or None)."""
    tree = ET.parse(urdf_path)
    robot = tree.getroot()
    links, joints = {}, {}
    flex_links, flex_joints, flex_global = {}, {}, {}

    def inline(el):
        f = el.find("flexibility")
        return dict(f.attrib) if f is not None else {}

    for el in robot.findall("link"):
        name = el.get("name")
        inertia = Inertia()
        ine = el.find("inertial")
        if ine is not None:
            o = ine.find("origin")
            xyz = _vec(o.get("xyz") if o is not None else None, default=[0, 0, 0])
            rpy = _vec(o.get("rpy") if o is not None else None, default=[0, 0, 0])
            m = float(ine.find("mass").get("value"))
            i = ine.find("inertia").attrib
            ic = np.array([[float(i.get("ixx", 0)), float(i.get("ixy", 0)), float(i.get("ixz", 0))],
                           [float(i.get("ixy", 0)), float(i.get("iyy", 0)), float(i.get("iyz", 0))],
                           [float(i.get("ixz", 0)), float(i.get("iyz", 0)), float(i.get("izz", 0))]])
            R = rpy_matrix(rpy)
            inertia = Inertia.at_com(m, xyz, R @ ic @ R.T)
        links[name] = Link(name, inertia)
        flex_links[name] = inline(el)
    for el in robot.findall("joint"):
        name, kind = el.get("name"), el.get("type")
        if kind not in ("revolute", "continuous", "fixed"):
            raise RobotError(f"{urdf_path}: joint {name!r}: type {kind!r} is not supported by the chain")
        o = el.find("origin")
        xyz = _vec(o.get("xyz") if o is not None else None, default=[0, 0, 0])
        rpy = _vec(o.get("rpy") if o is not None else None, default=[0, 0, 0])
        ax = el.find("axis")
        axis = _vec(ax.get("xyz") if ax is not None else None, default=[1, 0, 0])
        joints[name] = Joint(name, kind, el.find("parent").get("link"), el.find("child").get("link"),
                             xyz, rpy_matrix(rpy), axis / np.linalg.norm(axis))
        flex_joints[name] = inline(el)
    top = robot.find("flexibility")
    if top is not None:
        flex_global.update(top.attrib)
    gravity = None
    if flex_path:
        with open(flex_path) as f:
            y = yaml.safe_load(f) or {}
        for k, v in (y.get("joints") or {}).items():
            if k not in joints:
                raise RobotError(f"{flex_path}: joints.{k}: no such joint in {urdf_path}")
            flex_joints[k].update(v)
        for k, v in (y.get("links") or {}).items():
            if k not in links:
                raise RobotError(f"{flex_path}: links.{k}: no such link in {urdf_path}")
            flex_links[k].update(v)
        if "gravity" in y:
            gravity = np.array(y["gravity"], float)
    if gravity is None and "gravity" in flex_global:
        gravity = _vec(flex_global["gravity"])

    for jn, j in joints.items():
        links[j.parent].children.append(jn)
        links[j.child].parent_joint = jn
        f = flex_joints[jn]
        if "stiffness" in f:
            if j.kind == "fixed":
                raise RobotError(f"joint {jn!r}: flexibility data on a fixed joint")
            j.stiffness = float(f["stiffness"])
        j.gear_ratio = float(f.get("gear_ratio", 1.0))
        j.rotor_inertia = float(f.get("rotor_inertia", 0.0))
        if float(f.get("damping", 0.0)) != 0.0:
            print(f"warning: joint {jn}: spring damping ignored by the reference chain", file=sys.stderr)
    roots = [n for n, lk in links.items() if lk.parent_joint is None]
    if len(roots) != 1:
        raise RobotError(f"{urdf_path}: expected one root link, found {roots}")

    for ln, lk in links.items():
        f = flex_links[ln]
        beam = _beam(ln, lk, f, joints, flex_global)
        lk.beam = beam
    return links, joints, roots[0], gravity


def _per_dir(f, key, conv):
    """(y, z) values of a per-direction key: scalar, {y:, z:} map, or key_y / key_z."""
    y = z = None
    v = f.get(key)
    if isinstance(v, dict):
        y, z = v.get("y"), v.get("z")
        # Issue 11: a partial map lists the directions the user wants: an omitted one is 0 / absent.
    elif v is not None:
        y = z = v
    y = f.get(key + "_y", y)
    z = f.get(key + "_z", z)
    return (None if y is None else conv(y)), (None if z is None else conv(z))


def _beam(ln, lk, f, joints, flex_global):
    ei_y, ei_z = _per_dir(f, "flexural_rigidity", float)
    if ei_y is None and ei_z is None:
        return None
    explicit_modes = "modes" in f or "modes_y" in f or "modes_z" in f
    if explicit_modes:
        m_y, m_z = _per_dir(f, "modes", lambda s: int(float(s)))
        m_y = m_y or 0
        m_z = m_z or 0
    else:
        m_y = 1 if ei_y is not None else 0
        m_z = 1 if ei_z is not None else 0
    if m_y == 0 and m_z == 0:
        return None
    origin = _vec(f["origin"], default=None) if isinstance(f.get("origin"), str) else np.array(f.get("origin", [0, 0, 0]), float)
    if "length" in f or "axis" in f:
        if "length" not in f or "axis" not in f:
            raise RobotError(f"link {ln!r}: give both length and axis, or neither")
        axis = _vec(f["axis"]) if isinstance(f["axis"], str) else np.array(f["axis"], float)
        axis = axis / np.linalg.norm(axis)
        length = float(f["length"])
    else:
        if len(lk.children) != 1:
            raise RobotError(f"link {ln!r}: a leaf link or a link with several children needs length and axis")
        v = joints[lk.children[0]].xyz - origin
        length = float(np.linalg.norm(v))
        axis = v / length
    rho = float(f["mass_per_length"]) if "mass_per_length" in f else lk.inertia.m / length
    if "bending_y" in f:
        by = _vec(f["bending_y"]) if isinstance(f["bending_y"], str) else np.array(f["bending_y"], float)
        by = by - (by @ axis) * axis
        by /= np.linalg.norm(by)
        Rb = np.column_stack([axis, by, np.cross(axis, by)])
    else:
        Rb = smallest_rotation(axis)
    return Beam(origin, axis, length, rho,
                (ei_y if m_y > 0 else None, ei_z if m_z > 0 else None), Rb)


# ----------------------------------------------------------------------------------------------
# The chain in MJCF
# ----------------------------------------------------------------------------------------------


def _f(x):
    return f"{x:.17g}"


def _vs(v):
    return " ".join(_f(float(x)) for x in v)


def _inertial_xml(ine: Inertia):
    m, c, ic = ine.com_form()
    # MuJoCo: fullinertia = ixx iyy izz ixy ixz iyz, about the centre of mass, body axes.
    full = [ic[0, 0], ic[1, 1], ic[2, 2], ic[0, 1], ic[0, 2], ic[1, 2]]
    return f'<inertial pos="{_vs(c)}" mass="{_f(m)}" fullinertia="{_vs(full)}"/>'


@dataclass
class ChainInfo:
    """What the sampler needs: per flexible link, the MuJoCo body names of its root and tip piece,
    the tip point in the tip piece's frame, the undeformed tip in the body frame, the beam frame."""

    links: dict = field(default_factory=dict)
    joints: dict = field(default_factory=dict)  # name -> (motor hinge or None, spring/rigid hinge)


def build_mjcf(robot, segments, *, motors_locked=False, gravity=(0, 0, -9.81), integrator="RK4",
               dt=1e-5, planar_normal=None):
    """MJCF of the chain with `segments` elements per flexible link (an int or a {link: S} map).

    `planar_normal` (world frame): keep only the hinges whose axis is along it at q = 0. For a
    motion that stays in a plane by symmetry (the paper arm released in its pitch plane with the
    motors locked, the planar pendulum) the out-of-plane coordinates are identically zero, and
    leaving them out is exact; it halves the chain's coordinates (its mass matrix is dense).
    """
    links, joints, root, _ = robot
    info = ChainInfo()

    def in_plane(axis_world):
        if planar_normal is None:
            return True
        n = np.asarray(planar_normal, float)
        return abs(abs(axis_world @ n) - np.linalg.norm(n)) < 1e-9

    def nseg(ln):
        return segments[ln] if isinstance(segments, dict) else segments

    def body(ln, pos, R, Rw_parent):
        lk = links[ln]
        Rw = Rw_parent @ R  # world orientation of the link frame at q = 0
        out = []
        jxml = ""
        jn = lk.parent_joint
        if jn is not None:
            j = joints[jn]
            if j.kind != "fixed" and not in_plane(Rw @ j.axis):
                info.joints[jn] = (None, None)
            elif j.kind != "fixed":
                ax = _vs(j.axis)
                arm = j.rotor_inertia * j.gear_ratio**2
                if j.stiffness is not None:
                    motor = None
                    if not motors_locked:
                        if arm <= 0:
                            raise RobotError(f"joint {jn!r}: a free motor needs rotor_inertia > 0")
                        motor = f"{jn}__motor"
                        jxml += f'<joint name="{motor}" type="hinge" axis="{ax}" armature="{_f(arm)}"/>'
                    jxml += f'<joint name="{jn}__spring" type="hinge" axis="{ax}" stiffness="{_f(j.stiffness)}"/>'
                    info.joints[jn] = (motor, f"{jn}__spring")
                else:
                    a = f' armature="{_f(arm)}"' if arm > 0 else ""
                    jxml += f'<joint name="{jn}__hinge" type="hinge" axis="{ax}"{a}/>'
                    info.joints[jn] = (None, f"{jn}__hinge")
        q = mat_to_quat(R)
        out.append(f'<body name="{ln}" pos="{_vs(pos)}" quat="{_vs(q)}">{jxml}')
        b = lk.beam
        if b is None:
            if lk.inertia.m > 0:
                out.append(_inertial_xml(lk.inertia))
            for cj in lk.children:
                j = joints[cj]
                out.append(body(j.child, j.xyz, j.R, Rw))
            out.append("</body>")
            return "\n".join(out)
        S = nseg(ln)
        info.links[ln] = None  # tree order (pre-order), as flexkane's columns
        L, a, o, rho = b.length, b.axis, b.origin, b.rho
        el = L / S
        # Piece k (0..S): spans [s_k, s_k + len_k] of the neutral axis; node k (1..S) at s_k.
        starts = [0.0] + [(k - 0.5) * el for k in range(1, S + 1)]
        lens = [0.5 * el] + [el] * (S - 1) + [0.5 * el]
        residual = lk.inertia - Inertia.rod(rho, o, a, L)
        # Where each child hangs: the piece holding the projection of its joint origin.
        attach = {k: [] for k in range(S + 1)}
        for cj in lk.children:
            s = float((joints[cj].xyz - o) @ a)
            k = 0 if s <= 0 else min(S, int(math.floor(s / el + 0.5)))
            attach[k].append(cj)
        yb, zb = b.Rb[:, 1], b.Rb[:, 2]
        ei_y, ei_z = b.ei
        for k in range(S + 1):
            p0 = o + starts[k] * a  # piece start in the link body frame (undeformed)
            if k > 0:
                rel = (starts[k] - starts[k - 1]) * a if k > 1 else p0
                hinges = ""
                if ei_y is not None and in_plane(Rw @ zb):  # deflection along Y_b: rotation about Z_b
                    hinges += f'<joint name="{ln}__n{k}_y" type="hinge" axis="{_vs(zb)}" stiffness="{_f(ei_y / el)}"/>'
                if ei_z is not None and in_plane(Rw @ yb):  # deflection along Z_b: rotation about Y_b
                    hinges += f'<joint name="{ln}__n{k}_z" type="hinge" axis="{_vs(yb)}" stiffness="{_f(ei_z / el)}"/>'
                out.append(f'<body name="{ln}__p{k}" pos="{_vs(rel)}">{hinges}')
            # Piece inertia in the piece frame (origin at p0, axes of the link body frame).
            ine = Inertia.rod(rho, np.zeros(3), a, lens[k])
            if k == 0:
                ine = Inertia.rod(rho, o, a, lens[k]) + residual
            out.append(_inertial_xml(ine))
            for cj in attach[k]:
                j = joints[cj]
                out.append(body(j.child, j.xyz - (p0 if k > 0 else 0), j.R, Rw))
        out.append("</body>" * (S + 1))
        info.links[ln] = dict(root=ln, tip=f"{ln}__p{S}", tip_local=0.5 * el * a,
                              tip_undeformed=o + L * a, Rb=b.Rb, length=L)
        return "\n".join(out)

    top = []
    for cj in links[root].children:
        j = joints[cj]
        top.append(body(j.child, j.xyz, j.R, np.eye(3)))
    xml = f"""<mujoco model="reference_chain">
  <compiler angle="radian" inertiafromgeom="false" boundmass="0" boundinertia="0" balanceinertia="false" autolimits="false"/>
  <option timestep="{_f(dt)}" integrator="{integrator}" gravity="{_vs(gravity)}">
    <flag contact="disable" constraint="disable" energy="enable"/>
  </option>
  <default><joint damping="0" armature="0" frictionloss="0" limited="false"/></default>
  <worldbody>
{chr(10).join(top)}
  </worldbody>
</mujoco>"""
    return xml, info


# ----------------------------------------------------------------------------------------------
# Cases and simulation
# ----------------------------------------------------------------------------------------------

PAPER = ("robots/paper/paper.urdf", "robots/paper/paper_flex.yaml")
PENDULUM = ("robots/soft_pendulum/soft_pendulum.urdf", "robots/soft_pendulum/soft_pendulum_flex.yaml")

CASES = {
    "paper_locked_g1": dict(robot=PAPER, locked=True, planar=(0, 1, 0), g=-9.81, t_end=10.0, v0={},
                            desc="paper robot, motors locked, released straight from rest, g = 9.81"),
    "paper_locked_g01": dict(robot=PAPER, locked=True, dt_check_S=20, planar=(0, 1, 0), g=-0.981, t_end=10.0, v0={},
                             desc="paper robot, motors locked, released straight from rest, g = 0.981"),
    "paper_fall_g1": dict(robot=PAPER, locked=False, segments=(8, 16, 32), dt_check_S=16, g=-9.81, t_end=10.0, v0={"joint1": 0.2},
                          desc="robots/paper/fall.yaml (motors free, joint1 0.2 rad/s), g = 9.81"),
    "paper_fall_g01": dict(robot=PAPER, locked=False, segments=(8, 16, 32), dt_check_S=16, g=-0.981, t_end=10.0, v0={"joint1": 0.2},
                           desc="robots/paper/fall.yaml (motors free, joint1 0.2 rad/s), g = 0.981"),
    "soft_pendulum": dict(robot=PENDULUM, locked=False, planar=(0, 1, 0), g=-9.81, t_end=2.0, v0={},
                          desc="soft double pendulum released horizontal from rest, g = 9.81"),
    # A quarter of g: the same swing (angles), twice as slow, tips 4.5x smaller (2 % of L): the
    # small-amplitude regime, where the beam kinematics' truncation should not show.
    "soft_pendulum_g4": dict(robot=PENDULUM, locked=False, planar=(0, 1, 0), g=-9.81 / 4, t_end=2.0, v0={},
                             desc="soft double pendulum released horizontal from rest, g = 9.81/4"),
}
SAMPLE_DT = 0.01


def omega_max(model):
    """Highest natural frequency [rad/s] of the chain linearized at its initial state (joint
    stiffness against the mass matrix; gravity's stiffness is negligible beside the hinges')."""
    import mujoco

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    K = np.diag(model.jnt_stiffness[model.dof_jntid])
    lam = np.linalg.eigvals(np.linalg.solve(M, K))
    return float(np.sqrt(np.max(np.real(lam))))


def stable_dt(model, fraction=0.6):
    """RK4 step: `fraction` of the linear stability limit 2.785/omega_max, snapped down to a
    divisor of the sample interval. The chain's highest frequency grows as S^2 (the half-length
    end pieces on hinges EI/l), and so does 1/dt."""
    dt = fraction * 2.785 / omega_max(model)
    n = math.ceil(SAMPLE_DT / dt - 1e-9)
    return SAMPLE_DT / n


def make_model(case, S, dt=None, integrator="RK4", planar=True):
    """The chain of a case; dt None: `stable_dt`."""
    import mujoco

    c = CASES[case]
    robot = _robot_of(case)
    xml, info = build_mjcf(robot, S, motors_locked=c["locked"], gravity=(0, 0, c["g"]),
                           integrator=integrator, dt=dt or 1e-5,
                           planar_normal=c.get("planar") if planar else None)
    model = mujoco.MjModel.from_xml_string(xml)
    if dt is None:
        model.opt.timestep = stable_dt(model)
    return model, info, robot


def columns_of(info):
    """flexkane's order: motor angles, joint angles (tree order), then the tips per link."""
    cols = []
    for jn, (motor, _) in info.joints.items():
        if motor is not None:
            cols.append(jn + ".motor")
    for jn, (motor, _) in info.joints.items():
        cols.append(jn)
    for ln in info.links:
        cols += [f"tip.{ln}.x", f"tip.{ln}.y", f"tip.{ln}.z"]
    return cols


class Sampler:
    def __init__(self, model, info):
        self.model, self.info = model, info
        self.jq = []
        for jn, (motor, second) in info.joints.items():
            adr_m = model.jnt_qposadr[model.joint(motor).id] if motor else None
            adr_s = model.jnt_qposadr[model.joint(second).id] if second else None
            self.jq.append((adr_m, adr_s))
        self.tips = [(model.body(v["root"]).id, model.body(v["tip"]).id, v) for v in info.links.values()]
        self.cols = columns_of(info)

    def __call__(self, data):
        out = []
        for adr_m, adr_s in self.jq:
            if adr_m is not None:
                out.append(data.qpos[adr_m])
        for adr_m, adr_s in self.jq:
            out.append((data.qpos[adr_m] if adr_m is not None else 0.0) +
                       (data.qpos[adr_s] if adr_s is not None else 0.0))
        for rid, tid, v in self.tips:
            Rr = data.xmat[rid].reshape(3, 3)
            Rt = data.xmat[tid].reshape(3, 3)
            tip = data.xpos[tid] + Rt @ v["tip_local"]
            d_body = Rr.T @ (tip - data.xpos[rid]) - v["tip_undeformed"]
            out += list(v["Rb"].T @ d_body)
        return out


def set_initial(model, data, info, v0):
    for jn, w in v0.items():
        motor, second = info.joints[jn]
        if motor is not None:  # J alone sets J.motor too: the spring is not stretched
            data.qvel[model.jnt_dofadr[model.joint(motor).id]] = w
        else:
            data.qvel[model.jnt_dofadr[model.joint(second).id]] = w


CACHE = os.path.join(ROOT, "out", "reference_chain")


def _robot_of(case, _memo={}):
    if case not in _memo:
        c = CASES[case]
        _memo[case] = load_robot(os.path.join(ROOT, c["robot"][0]), os.path.join(ROOT, c["robot"][1]))
    return _memo[case]


def simulate(case, S, dt=None, integrator="RK4", t_end=None, verbose=True, planar=True, cache=True):
    """Run one chain; returns (t, array [samples x columns], columns, stats).

    The sampled qpos of every run are cached in out/reference_chain/ (keyed by a hash of the
    MJCF, the step, the duration and the initial speeds), and the outputs are recomputed from
    them, so a change of the output definitions does not need the runs again.
    """
    import hashlib

    import mujoco

    c = CASES[case]
    t_end = t_end or c["t_end"]
    model, info, _ = make_model(case, S, dt, integrator, planar)
    dt = model.opt.timestep
    data = mujoco.MjData(model)
    sampler = Sampler(model, info)
    per = int(round(SAMPLE_DT / dt))
    assert abs(per * dt - SAMPLE_DT) < 1e-12
    n = int(round(t_end / SAMPLE_DT))
    mjcf, _ = build_mjcf(_robot_of(case), S, motors_locked=c["locked"], gravity=(0, 0, c["g"]),
                         integrator=integrator, dt=dt, planar_normal=c.get("planar") if planar else None)
    key = hashlib.sha256(f"{mjcf}|{dt!r}|{t_end!r}|{sorted(c['v0'].items())}".encode()).hexdigest()[:16]
    path = os.path.join(CACHE, f"{case}_S{S}_{integrator}_{key}.npz")
    if cache and os.path.exists(path):
        z = np.load(path)
        qpos, stats = z["qpos"], json.loads(str(z["stats"]))
        if verbose:
            print(f"  {case}: S = {S:3d}, nv = {model.nv:3d}, {integrator} dt = {dt:.3g} s: cached "
                  f"({stats['wall']:.1f} s wall when run)", flush=True)
    else:
        set_initial(model, data, info, c["v0"])
        qpos = np.empty((n + 1, model.nq))
        mujoco.mj_forward(model, data)
        e0 = data.energy.sum()
        qpos[0] = data.qpos
        emax = 0.0
        t0 = time.perf_counter()
        for i in range(1, n + 1):
            mujoco.mj_step(model, data, nstep=per)
            mujoco.mj_forward(model, data)
            qpos[i] = data.qpos
            emax = max(emax, abs(data.energy.sum() - e0))
            if not np.all(np.isfinite(data.qpos)):
                raise RuntimeError(f"{case}: S = {S}, dt = {dt}: blew up at t = {i * SAMPLE_DT}")
        wall = time.perf_counter() - t0
        stats = dict(S=S, dt=dt, integrator=integrator, nv=int(model.nv), wall=wall, energy_drift=emax,
                     energy0=float(e0))
        if cache:
            os.makedirs(CACHE, exist_ok=True)
            np.savez_compressed(path, qpos=qpos, stats=json.dumps(stats))
        if verbose:
            print(f"  {case}: S = {S:3d}, nv = {model.nv:3d}, {integrator} dt = {dt:.3g} s: {wall:6.1f} s wall, "
                  f"max |energy change| {emax:.3g} J", flush=True)
    rows = np.empty((n + 1, len(sampler.cols)))
    for i in range(n + 1):
        data.qpos[:] = qpos[i]
        mujoco.mj_kinematics(model, data)
        rows[i] = sampler(data)
    return np.arange(n + 1) * SAMPLE_DT, rows, sampler.cols, stats


# ----------------------------------------------------------------------------------------------
# Convergence, extrapolation, fixtures
# ----------------------------------------------------------------------------------------------


def sig_round_cols(a, peak, digits=7):
    """Format a column with `digits` significant digits of its peak (fixed decimals)."""
    if peak == 0 or not np.isfinite(peak):
        return ["0"] * len(a)
    dec = max(0, digits - 1 - int(math.floor(math.log10(peak))))
    out = []
    for x in a:
        s = f"{x:.{dec}f}"
        if "." in s:
            s = s.rstrip("0").rstrip(".")
        if s in ("-0", ""):
            s = "0"
        out.append(s)
    return out


def err_fmt(x):
    return "0" if x == 0 else f"{x:.2g}"


def run_case(case, segs=(10, 20, 40), dt_check=True, write=True, t_end=None):
    c = CASES[case]
    t_end = t_end or c["t_end"]
    print(f"{case}: {c['desc']}", flush=True)
    runs = {}
    for S in segs:
        t, y, cols, st = simulate(case, S, t_end=t_end)
        runs[S] = (y, st)
    S1, S2, S3 = segs
    y1, y2, y3 = runs[S1][0], runs[S2][0], runs[S3][0]
    d1, d2 = y1 - y2, y2 - y3
    peak = np.max(np.abs(y3), axis=0)
    tipcols = [i for i, cn in enumerate(cols) if cn.startswith("tip.")]
    # Agreement horizon: first time the two finest refinements differ by more than 1 % of the
    # output's peak (tip columns with a peak; the axial x columns included).
    horizon = {}
    for i, cn in enumerate(cols):
        if peak[i] <= 1e-9:
            continue
        bad = np.nonzero(np.abs(d2[:, i]) > 0.01 * peak[i])[0]
        horizon[cn] = float(t[bad[0]]) if len(bad) else float(t[-1])
    h_tip = min([horizon[cols[i]] for i in tipcols if cols[i] in horizon] + [float(t[-1])])
    # Observed order per output over the window where the refinements agree (whole run if they
    # agree throughout), from the max norms of successive differences.
    win = t <= h_tip + 1e-9
    order, ext, err = {}, np.empty_like(y3), np.empty_like(y3)
    for i, cn in enumerate(cols):
        n1, n2 = np.max(np.abs(d1[win, i])), np.max(np.abs(d2[win, i]))
        if peak[i] <= 1e-9 or n2 <= 1e-14 * max(1.0, peak[i]):
            p = float("nan")
        else:
            p = math.log2(n1 / n2)
        order[cn] = p
        pe = p if (np.isfinite(p) and 1.0 <= p <= 4.0) else 2.0
        # y = y_4S + (y_4S - y_2S)/(2^p - 1), and d2 = y_2S - y_4S: the correction is -d2/(2^p - 1).
        ext[:, i] = y3[:, i] - d2[:, i] / (2**pe - 1)
        err[:, i] = np.abs(ext[:, i] - y3[:, i])
    result = dict(case=case, description=c["desc"], robot=list(c["robot"]), motors_locked=c["locked"],
                  gravity=[0.0, 0.0, c["g"]], t_end=t_end, sample_dt=SAMPLE_DT,
                  segments=list(segs), integrator="RK4",
                  dt={str(S): runs[S][1]["dt"] for S in segs},
                  nv={str(S): runs[S][1]["nv"] for S in segs},
                  wall_time={str(S): round(runs[S][1]["wall"], 2) for S in segs},
                  energy_drift_J={str(S): float(f"{runs[S][1]['energy_drift']:.3g}") for S in segs},
                  observed_order={k: (None if not np.isfinite(v) else round(v, 3)) for k, v in order.items()},
                  peak={cols[i]: float(f"{peak[i]:.7g}") for i in range(len(cols))},
                  agreement_horizon_1pct=round(h_tip, 3),
                  agreement_horizon_per_output={k: round(v, 3) for k, v in horizon.items()})
    # Differences between refinements, in % of each output's peak, over windows.
    windows = [1.0, 3.0, 10.0] if t_end >= 10 else [0.5, 1.0, t_end]
    maxerr, diff = {}, {}
    for i, cn in enumerate(cols):
        maxerr[cn], diff[cn] = {}, {}
        for w in windows:
            m = t <= w + 1e-9
            maxerr[cn][f"0-{w:g}"] = float(f"{np.max(err[m, i]):.3g}")
            if peak[i] > 1e-9:
                diff[cn][f"0-{w:g}"] = {f"S{S1}-S{S2}": round(100 * np.max(np.abs(d1[m, i])) / peak[i], 4),
                                        f"S{S2}-S{S3}": round(100 * np.max(np.abs(d2[m, i])) / peak[i], 4),
                                        "err_estimate": round(100 * np.max(err[m, i]) / peak[i], 4)}
    result["max_error_estimate"] = maxerr
    result["refinement_difference_pct_of_peak"] = diff
    if dt_check:
        # At the finest S, or at the middle one where the finest is expensive (the 3-D falls;
        # paper_locked_g01, whose twin paper_locked_g1 checks its finest): with dt scaled as 1/S^2
        # (a fixed fraction of the stability limit), the step's error on the physical modes falls
        # with S, so the middle S bounds the finest's.
        Sc = c.get("dt_check_S", S3)
        yc = runs[Sc][0]
        dt0 = runs[Sc][1]["dt"]
        _, yh, _, sth = simulate(case, Sc, dt=dt0 / 2, t_end=t_end)
        dd = np.max(np.abs(yh - yc), axis=0)
        result["dt_check"] = dict(S=Sc, dt=dt0, dt_half=dt0 / 2,
                                  max_change={cols[i]: float(f"{dd[i]:.3g}") for i in range(len(cols))},
                                  max_refinement_difference={cols[i]: float(f"{np.max(np.abs(d2[:, i])):.3g}")
                                                             for i in range(len(cols))})
    if write:
        write_fixture(case, t, ext, err, cols, peak, tipcols, result)
    print_summary(result)
    return result, t, ext, err, cols


def write_fixture(case, t, ext, err, cols, peak, tipcols, result):
    os.makedirs(FIXTURES, exist_ok=True)
    header = ["t"] + cols + [f"err.{cols[i]}" for i in tipcols]
    fmt_cols = [sig_round_cols(t, 10.0, digits=4)]
    for i in range(len(cols)):
        fmt_cols.append(sig_round_cols(ext[:, i], peak[i]))
    for i in tipcols:
        fmt_cols.append([err_fmt(x) for x in err[:, i]])
    with open(os.path.join(FIXTURES, f"{case}.csv"), "w") as f:
        f.write(",".join(header) + "\n")
        for r in range(len(t)):
            f.write(",".join(col[r] for col in fmt_cols) + "\n")
    with open(os.path.join(FIXTURES, f"{case}.json"), "w") as f:
        json.dump(result, f, indent=1)
        f.write("\n")


def print_summary(r):
    print("  observed orders: " + ", ".join(f"{k} {v}" for k, v in r["observed_order"].items() if v is not None))
    print(f"  agreement horizon (S{r['segments'][1]} vs S{r['segments'][2]} within 1 % of the peak): "
          f"{r['agreement_horizon_1pct']} s")
    for cn, d in r["refinement_difference_pct_of_peak"].items():
        if cn.startswith("tip.") and d:
            print(f"  {cn:14s} peak {r['peak'][cn]:.4g}: " +
                  "; ".join(f"[{w}] {v[list(v)[0]]:.3g} / {v[list(v)[1]]:.3g} / est {v['err_estimate']:.3g} %"
                            for w, v in d.items()))
    if "dt_check" in r:
        dc = r["dt_check"]
        worst = max(dc["max_change"].values())
        print(f"  dt check at S = {dc['S']}: dt {dc['dt']:.3g} -> {dc['dt_half']:.3g}: max change {worst:.3g} "
              f"(refinement differences up to {max(dc['max_refinement_difference'].values()):.3g})")


# ----------------------------------------------------------------------------------------------
# Sanity checks: static sag, natural frequencies
# ----------------------------------------------------------------------------------------------


def chain_static(case, S):
    """Static equilibrium of a case's chain (motors as in the case, from q = 0): Newton on the
    generalized forces (springs + gravity) with a finite-difference Jacobian. Returns the
    outputs (columns, values) at equilibrium."""
    import mujoco

    model, info, _ = make_model(case, S, dt=1e-4)
    data = mujoco.MjData(model)
    sampler = Sampler(model, info)

    def resid(q):
        data.qpos[:] = q
        data.qvel[:] = 0
        mujoco.mj_forward(model, data)
        return data.qfrc_passive - data.qfrc_bias

    q = np.zeros(model.nq)
    for _ in range(30):
        r = resid(q)
        J = np.empty((model.nv, model.nv))
        for k in range(model.nv):
            h = 1e-7
            qp = q.copy()
            qp[k] += h
            J[:, k] = (resid(qp) - r) / h
        dq = np.linalg.solve(J, -r)
        q += dq
        if np.max(np.abs(dq)) < 1e-13:
            break
    resid(q)
    mujoco.mj_kinematics(model, data)
    return sampler.cols, np.array(sampler(data))


def chain_frequencies(urdf, flex, S, n=6, locked=True):
    """Natural frequencies [Hz] of the chain at q = 0 without gravity: the hinge stiffness is
    exact there (springs in the hinge coordinates), M from MuJoCo."""
    import mujoco

    robot = load_robot(urdf, flex)
    xml, info = build_mjcf(robot, S, motors_locked=locked, gravity=(0, 0, 0))
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    K = np.diag(model.jnt_stiffness[model.dof_jntid])
    lam = np.sort(np.real(np.linalg.eigvals(np.linalg.solve(M, K))))
    return np.sqrt(np.maximum(lam, 0))[:n] / (2 * math.pi)


def richardson(vals):
    """Extrapolate a sequence at S, 2S, 4S with the observed order; returns (value, order, err)."""
    a, b, c = vals
    if abs(b - c) < 1e-15 * max(1.0, abs(c)):
        return c, float("nan"), 0.0
    p = math.log2(abs(a - b) / abs(b - c))
    pe = p if 1 <= p <= 4 else 2.0
    ext = c + (c - b) / (2**pe - 1)
    return ext, p, abs(ext - c)


def flexkane_exe():
    return os.environ.get("FLEXKANE", os.path.join(ROOT, "target", "release", "flexkane"))


def run_checks(segs):
    """The two sanity checks of the brief: the locked arm's static sag at 1/10 gravity against
    flexkane's model (settled by a damped flexkane run), and the first natural frequency of link 2
    carrying link 3 against `flexkane modes`."""
    exe = flexkane_exe()
    report = {}
    print("static sag, paper robot, motors locked, g = 0.981:")
    chain = {}
    for S in segs:
        cols, v = chain_static("paper_locked_g01", S)
        chain[S] = v
    tips = [c for c in cols if c.startswith("tip.")]
    ext = {}
    for c in tips:
        i = cols.index(c)
        ext[c] = richardson([chain[S][i] for S in segs])
        print(f"  chain {c}: " + ", ".join(f"S{S} {chain[S][i]:.6g}" for S in segs) +
              f" -> {ext[c][0]:.7g} (order {ext[c][1]:.2f})")
    report["static_chain"] = {c: ext[c][0] for c in tips}
    tmp = tempfile.mkdtemp(prefix="refchain_")
    report["static_flexkane"] = {}
    variants = [("paper files: clamped-free, 2 modes, stiffening off", {}),
                ("clamped-free, 3 modes, stiffening off", {"modes": 3}),
                ("clamped-mass, 3 modes, stiffening off", {"modes": 3, "mode_shape": "clamped-mass"}),
                ("clamped-mass, 3 modes, stiffening on", {"modes": 3, "mode_shape": "clamped-mass",
                                                          "geometric_stiffening": True})]
    for label, opts in variants:
        with open(os.path.join(ROOT, PAPER[1])) as f:
            y = yaml.safe_load(f)
        for jn in y["joints"]:
            y["joints"][jn]["damping"] = 3.0e5
        for ln in y["links"]:
            y["links"][ln]["damping_ratio"] = 0.5
            y["links"][ln].update(opts)
        flex = os.path.join(tmp, "damped.yaml")
        with open(flex, "w") as f:
            yaml.safe_dump(y, f)
        out = os.path.join(tmp, "out")
        subprocess.run([exe, "simulate", os.path.join(ROOT, PAPER[0]), "--flex", flex, "--motors-locked",
                        "--gravity", "0,0,-0.981", "--t-end", "400", "--dt", "1", "--out", out, "--no-plots",
                        "--quiet"], check=True, capture_output=True)
        with open(os.path.join(out, "states.csv")) as f:
            header = f.readline().strip().split(",")
            rows = [list(map(float, ln.split(","))) for ln in f]
        last, prev = rows[-1], rows[-2]
        report["static_flexkane"][label] = {}
        msg = []
        for c in tips:
            if c in header and abs(ext[c][0]) > 0:
                i = header.index(c)
                report["static_flexkane"][label][c] = last[i]
                msg.append(f"{c} {last[i]:.6g} m ({100 * (last[i] - ext[c][0]) / abs(ext[c][0]):+.3f} %; "
                           f"last-second change {abs(last[i] - prev[i]):.0e})")
        print(f"  flexkane, {label} (damped run settled at t = 400 s): " + ", ".join(msg))
    print("first natural frequencies, link 2 carrying link 3 (joints 2, 3 clamped by k = 1.33e12), no gravity:")
    urdf = os.path.join(tmp, "link2_link3.urdf")
    tree = ET.parse(os.path.join(ROOT, PAPER[0]))
    r = tree.getroot()
    for el in list(r):
        if el.tag == "link" and el.get("name") == "link1":
            r.remove(el)
        if el.tag == "joint" and el.get("name") == "joint1":
            r.remove(el)
    for el in r.findall("joint"):
        if el.get("name") == "joint2":
            el.find("parent").set("link", "base")
            el.find("origin").set("xyz", "0 0 0")
    tree.write(urdf)
    sub = {"gravity": [0.0, 0.0, 0.0],
           "joints": {"joint2": {"stiffness": 1.33e12, "gear_ratio": 1.0, "rotor_inertia": 1.0},
                      "joint3": {"stiffness": 1.33e12, "gear_ratio": 1.0, "rotor_inertia": 1.0}},
           "links": {"link2": {"flexural_rigidity": 3.8e6, "modes": 3}}}
    flex = os.path.join(tmp, "link2_link3.yaml")
    with open(flex, "w") as f:
        yaml.safe_dump(sub, f)
    fr = {S: chain_frequencies(urdf, flex, S, n=4) for S in segs}
    f1 = richardson([fr[S][0] for S in segs])
    f2 = richardson([fr[S][2] for S in segs])
    print("  chain: " + ", ".join(f"S{S} {fr[S][0]:.6f} / {fr[S][2]:.6f} Hz" for S in segs) +
          f" -> first {f1[0]:.6f} Hz (order {f1[1]:.2f}), second bending {f2[0]:.5f} Hz")
    report["link2_frequency_chain"] = [f1[0], f2[0]]
    report["link2_frequency_flexkane"] = {}
    for shape in ("clamped-free", "clamped-mass"):
        for m in (1, 2, 3):
            sub["links"]["link2"]["modes"] = m
            sub["links"]["link2"]["mode_shape"] = shape
            with open(flex, "w") as f:
                yaml.safe_dump(sub, f)
            p = subprocess.run([exe, "modes", urdf, "--flex", flex, "--motors", "locked", "--json"],
                               capture_output=True, text=True)
            if p.returncode != 0:
                print(f"  flexkane modes ({shape}, {m}): {p.stderr.strip().splitlines()[-1:]}")
                continue
            fz = sorted(json.loads(p.stdout)["frequencies_hz"])
            report["link2_frequency_flexkane"][f"{shape} {m}"] = fz[:4]
            print(f"  flexkane {shape}, {m} modes/dir: {fz[0]:.6f} Hz ({100 * (fz[0] / f1[0] - 1):+.3f} %)"
                  + (f", second bending {fz[2]:.5f} Hz ({100 * (fz[2] / f2[0] - 1):+.3f} %)" if m >= 2 else ""))
    print("natural frequencies of the whole paper robot, motors locked, no gravity (every mode, both planes):")
    fr = {S: chain_frequencies(os.path.join(ROOT, PAPER[0]), os.path.join(ROOT, PAPER[1]), S, n=6) for S in segs}
    ext = [richardson([fr[S][k] for S in segs]) for k in range(6)]
    print("  chain, extrapolated: " + ", ".join(f"{e[0]:.5f}" for e in ext) + " Hz (orders " +
          ", ".join(f"{e[1]:.2f}" for e in ext) + ")")
    report["paper_locked_frequencies_chain"] = [e[0] for e in ext]
    report["paper_locked_frequencies_flexkane"] = {}
    with open(os.path.join(ROOT, PAPER[1])) as f:
        y = yaml.safe_load(f)
    y["gravity"] = [0.0, 0.0, 0.0]
    for shape, m in (("clamped-free", 2), ("clamped-free", 3), ("clamped-mass", 1), ("clamped-mass", 3)):
        for ln in y["links"]:
            y["links"][ln]["modes"] = m
            y["links"][ln]["mode_shape"] = shape
        with open(flex, "w") as f:
            yaml.safe_dump(y, f)
        p = subprocess.run([exe, "modes", os.path.join(ROOT, PAPER[0]), "--flex", flex, "--motors", "locked", "--json"],
                           capture_output=True, text=True)
        if p.returncode != 0:
            print(f"  flexkane modes ({shape}, {m}): {p.stderr.strip().splitlines()[-1:]}")
            continue
        fz = sorted(json.loads(p.stdout)["frequencies_hz"])[:6]
        report["paper_locked_frequencies_flexkane"][f"{shape} {m}"] = fz
        print(f"  flexkane {shape}, {m} modes/dir: " + ", ".join(f"{a:.5f} ({100 * (a / e[0] - 1):+.3f} %)"
                                                             for a, e in zip(fz, ext)))
    shutil.rmtree(tmp, ignore_errors=True)
    with open(os.path.join(FIXTURES, "checks.json"), "w") as f:
        json.dump(report, f, indent=1, default=float)
        f.write("\n")
    return report


def write_readme():
    """tests/fixtures/reference/README.md from the case JSONs and checks.json present."""
    cases = [c for c in CASES if os.path.exists(os.path.join(FIXTURES, c + ".json"))]
    R = {c: json.load(open(os.path.join(FIXTURES, c + ".json"))) for c in cases}
    L = ["# Geometrically exact reference: converged lumped-segment chains (issue 11)", "",
         "Written by `python3 scripts/reference_chain.py --all` (MuJoCo from pip; every number here and in",
         "the files beside it comes from that one command; one case: `--case NAME`). The engine is not",
         "needed to use them: these are the numbers.", "",
         "## The model", "",
         "Each flexible link of length L is divided into S elements of length l = L/S (rigid finite",
         "elements, Wittbrodt / Kruszewski): a half-length rigid piece at each end and S−1 full pieces",
         "between (S+1 pieces), joined at the S nodes by a pair of bending hinges about the beam frame's",
         "Z_b (deflection along Y_b, stiffness EI_y/l) and Y_b (along Z_b, EI_z/l). Each piece carries the",
         "beam's line mass ρ·len as a thin rod. As in flexkane, the link's URDF `<inertial>` is the whole",
         "link: the beam's line mass moves with the deformation and the residual (inertial minus the thin",
         "rod; for the paper robot zero mass and the tube's cross-section inertia) rides on the root piece,",
         "rigid with the link's body frame. Bodies the link carries hang from the tip piece's end. Flexible",
         "joints are Spong's model: a motor hinge with armature I_r·N² and a spring hinge k about the same",
         "axis in one body (link angle = the sum); with the motors locked, the spring hinge alone. No",
         "damping, no contacts. The chain is inextensible and geometrically exact (finite rotations), so it",
         "includes the foreshortening and the geometric stiffening that flexkane's beam kinematics",
         "approximates; it converges as 1/S² (observed orders below).", "",
         "Time integration: MuJoCo's RK4 at 0.6 of its linear stability limit (the highest frequency of the",
         "chain grows as S², so the step shrinks as 1/S²), snapped to a divisor of the 0.01 s sample",
         "interval. Halving the step changes the outputs far less than the refinement does (`dt_check`).",
         "The locked cases and the pendulum move in a plane by symmetry, so their out-of-plane hinges are",
         "left out (exact: the full 3-D chain gives the same numbers to 1e-14).", "",
         "Each case is run at S, 2S, 4S segments per flexible link (10, 20, 40; the two 3-D falls 8, 16, 32:",
         "their 40-segment chain has 166 coordinates, MuJoCo's mass matrix of a serial chain is dense, and",
         "at a step of 2.4e-5 s it was too slow for the shared machine these were made on; `--segments`)",
         "and Richardson-extrapolated with the *observed* order",
         "p = log2(max|y_S − y_2S| / max|y_2S − y_4S|) of every output (max over the window where the",
         "refinements agree within 1 %): y = y_4S + (y_4S − y_2S)/(2^p − 1). The reference's own error",
         "estimate is |y − y_4S|, the `err.` columns.", "",
         "## Files", "",
         "`<case>.csv`: header `t` then flexkane's column names (`states.csv` of `flexkane simulate`):",
         "`J` link-side joint angle [rad], `J.motor` motor angle [rad] (motors free only), and per flexible",
         "link `tip.<link>.x|y|z` [m]: the displacement of the tip of the neutral axis from its undeformed",
         "place (origin + L·axis), in the link's beam frame (README, \"Beam frame and bending directions\");",
         "`.x` is the axial shortening (negative). `err.<column>` [m]: the error estimate of each tip column.",
         "One row every 0.01 s; values rounded to 7 significant digits of the column's peak.",
         "`<case>.json`: segments, steps, integrator, observed orders, the peak of every column, the error",
         "estimate's maximum per column over windows, the refinement differences in % of the peak, the dt",
         "check, the agreement horizon. `checks.json`: the sanity checks below.", "",
         "Compare a flexkane run with a case (worst deviation per column in % of the reference's peak over",
         "windows, beside the reference's own error estimate):", "",
         "```",
         "flexkane simulate robots/paper/paper.urdf --flex robots/paper/paper_flex.yaml --motors-locked \\",
         "    --t-end 10 --dt 0.01 --out out/locked",
         "python3 scripts/reference_chain.py --case paper_locked_g1 --compare out/locked/states.csv",
         "```", "",
         "The fall needs `initial: {v: {joint1: 0.2}}` (robots/paper/fall.yaml with `--t-end 10`), the one-tenth",
         "gravity cases `--gravity 0,0,-0.981`, the pendulum",
         "`flexkane simulate robots/soft_pendulum/soft_pendulum.urdf --flex robots/soft_pendulum/soft_pendulum_flex.yaml --t-end 2`.", "",
         "## Cases", "",
         "| case | what | duration | segments | RK4 steps [s] | coordinates | agreement horizon (1 % of peaks) |",
         "| --- | --- | --- | --- | --- | --- | --- |"]
    for c in cases:
        r = R[c]
        L.append(f"| `{c}` | {r['description']} | {r['t_end']:g} s | {', '.join(map(str, r['segments']))} | "
                 f"{', '.join(f'{v:.3g}' for v in r['dt'].values())} | {', '.join(map(str, r['nv'].values()))} | "
                 f"{r['agreement_horizon_1pct']:g} s |")
    L += ["", "The agreement horizon: the first time the two finest chains differ by more than 1 % of an",
          "output's peak (any tip column). It bounds what any comparison can judge: beyond it the",
          "reference is not converged (the fall is sensitive after the arm swings under the yaw axis at",
          "t ≈ 1.5 s), and its `err.` estimate (the Richardson correction) understates the real error there.", "",
          "## Convergence", "",
          "Per tip column: its peak, the largest difference between successive refinements and the error",
          "estimate over each window, all in % of the peak; the observed order; the largest change when the",
          "step is halved (m), beside the largest difference between the two finest chains (m).", ""]
    for c in cases:
        r = R[c]
        S1, S2, S3 = r["segments"]
        nonempty = [d for d in r["refinement_difference_pct_of_peak"].values() if d]
        wins = list(nonempty[0].keys()) if nonempty else []
        L += [f"### `{c}`", "",
              "| column | peak [m] | order | " + " | ".join(f"S{S1}−S{S2} / S{S2}−S{S3} / estimate, [{w}] s" for w in wins) +
              " | dt/2 change [m] | S" + f"{S2}−S{S3} [m] |",
              "| --- | --- | --- | " + " | ".join("---" for _ in wins) + " | --- | --- |"]
        for cn, d in r["refinement_difference_pct_of_peak"].items():
            if not cn.startswith("tip.") or not d:
                continue
            o = r["observed_order"].get(cn)
            cells = []
            for w in wins:
                v = d[w]
                ks = list(v)
                cells.append(f"{v[ks[0]]:.3g} / {v[ks[1]]:.3g} / **{v['err_estimate']:.3g}** %")
            dc = r.get("dt_check", {})
            L.append(f"| `{cn}` | {r['peak'][cn]:.4g} | {o if o is not None else '–'} | " + " | ".join(cells) +
                     f" | {dc.get('max_change', {}).get(cn, float('nan')):.2g} (S = {dc.get('S', '–')}) | "
                     f"{dc.get('max_refinement_difference', {}).get(cn, float('nan')):.2g} |")
        L.append("")
    ck = os.path.join(FIXTURES, "checks.json")
    if os.path.exists(ck):
        k = json.load(open(ck))
        L += ["## Sanity checks against flexkane's linear model (`--checks`)", "",
              "**Static sag at one tenth gravity** (paper robot, motors locked; the chain's equilibrium by",
              "Newton, extrapolated; flexkane's by a heavily damped run settled at t = 400 s; deflections",
              "about 0.3–0.4 % of L, where the linear model should be exact up to its basis):", "",
              "| model | tip.link1.z [m] | tip.link2.z [m] |", "| --- | --- | --- |",
              f"| chain (extrapolated) | {k['static_chain']['tip.link1.z']:.7g} | {k['static_chain']['tip.link2.z']:.7g} |"]
        for lab, v in k["static_flexkane"].items():
            def pc(cn):
                return f"{v[cn]:.7g} ({100 * (v[cn] - k['static_chain'][cn]) / abs(k['static_chain'][cn]):+.3f} %)"
            L.append(f"| flexkane, {lab} | {pc('tip.link1.z')} | {pc('tip.link2.z')} |")
        L += ["", "**First natural frequency of link 2 carrying link 3** (joints 2 and 3 clamped, no gravity):",
              f"chain {k['link2_frequency_chain'][0]:.6f} Hz (second bending {k['link2_frequency_chain'][1]:.5f} Hz).", "",
              "| flexkane basis, modes per direction | first [Hz] | second bending [Hz] |", "| --- | --- | --- |"]
        for lab, fz in k["link2_frequency_flexkane"].items():
            f1, f2 = k["link2_frequency_chain"]
            sec = f"{fz[2]:.5f} ({100 * (fz[2] / f2 - 1):+.3f} %)" if len(fz) > 2 and not lab.endswith(" 1") else "–"
            L.append(f"| {lab} | {fz[0]:.6f} ({100 * (fz[0] / f1 - 1):+.3f} %) | {sec} |")
        L += ["", "**Natural frequencies of the whole paper robot**, motors locked, no gravity, at q = 0 [Hz]:", "",
              "| model | " + " | ".join(f"f{i + 1}" for i in range(len(k["paper_locked_frequencies_chain"]))) + " |",
              "| --- |" + " --- |" * len(k["paper_locked_frequencies_chain"]),
              "| chain (extrapolated) | " + " | ".join(f"{x:.5f}" for x in k["paper_locked_frequencies_chain"]) + " |"]
        for lab, fz in k["paper_locked_frequencies_flexkane"].items():
            L.append(f"| flexkane {lab} | " + " | ".join(
                f"{a:.5f} ({100 * (a / b - 1):+.2f} %)" for a, b in zip(fz, k["paper_locked_frequencies_chain"])) + " |")
        L += ["", "At small amplitude the chain and flexkane's linear model agree to the accuracy of flexkane's",
              "basis (clamped-mass, 3 modes: to 0.01 % or better); the differences at full gravity and in the",
              "fall are then the nonlinear kinematics the chain has and the linear model does not."]
    with open(os.path.join(FIXTURES, "README.md"), "w") as f:
        f.write("\n".join(L) + "\n")


def compare(case, states):
    """Print a flexkane states.csv's deviation from the reference fixture of `case`: per column,
    the worst |flexkane - reference| in % of the reference's peak over each window, beside the
    reference's own error estimate (tip columns)."""
    path = os.path.join(FIXTURES, case)
    meta = json.load(open(path + ".json"))
    ref_h = open(path + ".csv").readline().strip().split(",")
    ref = np.loadtxt(path + ".csv", delimiter=",", skiprows=1)
    fk_h = open(states).readline().strip().split(",")
    fk = np.loadtxt(states, delimiter=",", skiprows=1, ndmin=2)
    t = ref[:, 0]
    t_fk = fk[:, 0]
    windows = [w for w in (1.0, 1.5, 3.0) if w < meta["t_end"] - 1e-9] + [meta["t_end"]]
    print(f"{states} against {path}.csv (agreement horizon of the reference: {meta['agreement_horizon_1pct']} s; "
          f"flexkane ran to {t_fk[-1]:g} s)")
    print(f"{'column':16s} {'peak':>10s} " + " ".join(f"{f'[0,{w:g}] s':>18s}" for w in windows))
    for i, c in enumerate(ref_h):
        if c == "t" or c.startswith("err.") or c not in fk_h:
            continue
        peak = meta["peak"].get(c, 0.0)
        if peak <= 1e-9:
            continue
        cells = []
        for w in windows:
            m = t <= min(w, t_fk[-1]) + 1e-9
            v = np.interp(t[m], t_fk, fk[:, fk_h.index(c)])
            dev = 100 * np.max(np.abs(v - ref[m, i])) / peak
            e = f"err.{c}"
            est = f" ±{100 * np.max(ref[m, ref_h.index(e)]) / peak:.2g}" if e in ref_h else ""
            cells.append(f"{dev:8.3f}{est:>6s} %" + ("*" if w > t_fk[-1] + 1e-9 else " "))
        print(f"{c:16s} {peak:10.4g} " + " ".join(f"{x:>18s}" for x in cells))
    print("(deviation in % of the reference's peak; ± the reference's own error estimate; * flexkane stopped earlier)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--all", action="store_true", help="every case, fixtures and the summary")
    ap.add_argument("--case", action="append", choices=list(CASES), help="one case (repeatable)")
    ap.add_argument("--segments", default=None, help="S,2S,4S (default: the case's, 10,20,40; the 3-D falls 8,16,32)")
    ap.add_argument("--no-dt-check", action="store_true", help="skip the dt/2 run at the finest S")
    ap.add_argument("--no-write", action="store_true", help="do not write fixtures")
    ap.add_argument("--t-end", type=float, default=None, help="duration [s] (default: the case's); with "
                    "--no-write, a convergence check on a shorter window")
    ap.add_argument("--fixtures", default=None, help="write the fixtures here (default tests/fixtures/reference)")
    ap.add_argument("--checks", action="store_true", help="static sag and frequency checks against flexkane "
                    "(FLEXKANE=path, default target/release/flexkane)")
    ap.add_argument("--compare", metavar="STATES_CSV", help="with one --case: a flexkane states.csv's deviation "
                    "from that case's fixture")
    ap.add_argument("--xml", metavar="CASE", help="print the MJCF of CASE at --segments' first S and exit")
    args = ap.parse_args(argv)
    segs = tuple(int(s) for s in args.segments.split(",")) if args.segments else None
    if args.fixtures:
        global FIXTURES
        FIXTURES = os.path.abspath(args.fixtures)
    if args.xml:
        c = CASES[args.xml]
        robot = load_robot(os.path.join(ROOT, c["robot"][0]), os.path.join(ROOT, c["robot"][1]))
        print(build_mjcf(robot, (segs or (10,))[0], motors_locked=c["locked"], gravity=(0, 0, c["g"]))[0])
        return
    if args.compare:
        if not args.case or len(args.case) != 1:
            ap.error("--compare needs exactly one --case")
        compare(args.case[0], args.compare)
        return
    cases = list(CASES) if args.all else (args.case or [])
    if not cases and not args.checks:
        ap.error("give --all, --case NAME or --checks")
    for case in cases:
        run_case(case, segs or CASES[case].get("segments", (10, 20, 40)), dt_check=not args.no_dt_check,
                 write=not args.no_write, t_end=args.t_end)
    if args.checks or args.all:
        run_checks(segs or (10, 20, 40))
    if (cases and not args.no_write) or args.checks:
        write_readme()


if __name__ == "__main__":
    main()
