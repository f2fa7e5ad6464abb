"""Which order of the beam kinematics the soft pendulum needs: a planar assumed-mode model of
`robots/soft_pendulum` with the inextensible beam's kinematics exact, or truncated as flexkane
truncates it, scored against the converged chain of tests/fixtures/reference/soft_pendulum.csv.

Issue 11: flexkane's second-order model of the soft pendulum is 2.0 / 2.7 % off the chain's
tips over 1 s even with 16 modes per direction, and the error shrinks faster than the amplitude
(0.19 / 0.18 % at g/4). This script separates the candidate causes with a model that shares
nothing with flexkane's code: an independent Lagrangian, built here from the point kinematics.

Model. Each link i (L = 1 m, rho A = 1 kg/m, EI = 6 N m^2; its residual cross-section inertia
m r^2/4 = 2.5e-5 kg m^2 rigid with the link frame, as the chain holds it) is an inextensible
Euler-Bernoulli beam in the swing plane, parametrized by arc length s and its transverse
displacement w(s) = sum_k phi_k(s) e_k (phi_k'' = Legendre polynomials on [0, L], phi(0) =
phi'(0) = 0: a complete basis of clamped-root fields, well conditioned). The point at s sits at
(s + u(s), w(s)) in the link frame (x along the undeformed axis, z transverse) with

    u(s) = int_0^s (sqrt(1 - w'^2) - 1) ds          exact
         = -1/2 int w'^2                              "second order" (flexkane)
         = -1/2 int w'^2 - 1/8 int w'^4               "fourth order"

The link-2 frame turns at link 1's tip by the tangent angle beta = asin w'(L) (exact; flexkane:
w'(1 + w'^2/6)), and the strain energy is 1/2 EI int kappa^2 with kappa = w''/sqrt(1 - w'^2)
(exact; flexkane: kappa^2 = w''^2 (1 + w'^2)). Joints as in the URDF: link frame 1 turns by
theta1 about +y at the origin, link frame 2 by theta2 after beta. Gravity -9.81 along z.

T = 1/2 sum_p m_p |dx_p/dt|^2 (+ the rigid cross-section terms) over Gauss points p of both
links, so M = J^T m J and the velocity terms J^T m (dJ/dt) qdot come from the point Jacobians
(complex-step, exact to rounding; dJ/dt qdot by a central difference of those); the elastic force
is the complex-step gradient of the strain energy. Integrated by scipy's DOP853 at rtol 1e-10.

Variants (--variants): `second` (flexkane's truncations: u2, tangent angle to third order,
curvature's quartic correction), `fourth` (the same plus -1/8 int w'^4 in u), `exact` (every
part exact), `exact_u` (the axial field exact, the rest as flexkane), `truncated` (class
Truncated: the fourth-order term as a body-wise degree-4 truncation of the kinetic energy, the
form an implementation in flexkane's recursion would take). Shapes (--basis): `legendre` (above)
or `flexkane` (flexkane's defaults for this robot, as `flexkane check` prints them: link 1
clamped-mass with link 2's 1 kg at its tip and no rotary inertia in the swing plane, link 2
clamped-free).

Output per variant and number of modes n per link: the worst deviation over [0, 1] s from the
chain (extrapolated) of joint1, joint2, tip.link1.z, tip.link2.z in % of each one's peak over
the same window (tests/reference_chain.rs's measure), beside the chain's own error estimate, and
the run's energy drift (the invariant of every variant).

Measured (README, "Validation against a geometrically exact reference"): with flexkane's shapes
and 3 modes the second-order variant gives 2.80 / 2.93 % on the tips (flexkane: 2.79 / 2.89 %),
the fourth-order one 1.93 / 1.48 % (flexkane's exact kinematics with the integration error
removed: 1.92 / 1.49 %); with 8 Legendre modes second order converges to 2.11 / 2.73 % and the
exact kinematics to 0.25 / 0.33 % (these two against the reference before its extrapolation's
sign was corrected; the chain's own error 0.075 / 0.10 %).

Run (pip install numpy scipy): python3 scripts/planar_exact.py [--modes 3,4,6,8]
    [--variants second,fourth,exact,exact_u,truncated] [--basis legendre|flexkane] [--t-end 1]
A run of 8 modes takes 15-25 min of one core (DOP853 resolves the highest mode); 3 modes 40 s.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time

import numpy as np
from numpy.polynomial import legendre as npleg
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

L, RHO, EI, JROT, G = 1.0, 1.0, 6.0, 2.5e-5, 9.81
HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURE = os.path.join(HERE, "..", "tests", "fixtures", "reference", "soft_pendulum.csv")


BASIS = {"kind": "legendre"}


def clamped_mass_roots(n, mu):
    """The first n roots b = beta L of 1 + cos b cosh b + mu b (cos b sinh b - sin b cosh b) = 0
    (clamped root, tip mass mu rho A L, no rotary inertia), divided by cosh b."""
    f = lambda b: 1.0 / np.cosh(b) + np.cos(b) + mu * b * (np.cos(b) * np.tanh(b) - np.sin(b))
    grid = np.linspace(1e-3, 4.0 * (n + 2), 20000)
    v = f(grid)
    brackets = [(a, b) for a, b, fa, fb in zip(grid[:-1], grid[1:], v[:-1], v[1:]) if fa * fb < 0]
    return [brentq(f, a, b, xtol=1e-15) for a, b in brackets[:n]]


def clamped_mass_basis(n, mu, s):
    """(phi, phi', phi'') of the clamped-mass eigenfunctions (flexkane's clamped-mass shapes
    with a tip mass mu rho A L and no rotary inertia; mu = 0: clamped-free), unnormalized
    (the model's mass matrix takes any scaling), at points s. Written with e^{-beta x} so the
    hyperbolic parts do not cancel."""
    out = []
    for b in clamped_mass_roots(n, mu):
        beta = b / L
        # phi''(L) = 0: sigma = (cosh b + cos b) / (sinh b + sin b)
        sig = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
        one_m = (np.sin(b) - np.cos(b) - np.exp(-b)) / (np.sinh(b) + np.sin(b))  # 1 - sigma
        y = beta * s
        ep, em = np.exp(y - b), np.exp(-y)  # e^{y} scaled by e^{-b}
        scale = np.exp(b)
        # cosh y - sig sinh y = ((1-sig) e^y + (1+sig) e^-y)/2; sinh y - sig cosh y likewise.
        ch = 0.5 * (one_m * ep * scale + (1 + sig) * em)
        sh = 0.5 * (one_m * ep * scale - (1 + sig) * em)
        c, sn = np.cos(y), np.sin(y)
        phi = ch - c + sig * sn
        d1 = beta * (sh + sn + sig * c)
        d2 = beta * beta * (ch + c - sig * sn)
        out.append((phi, d1, d2))
    return tuple(np.stack([o[i] for o in out], axis=-1) for i in range(3))


def basis(n, s, mu=None):
    """(phi, phi', phi'') of n clamped-root fields at points s (shape (..., n)): Legendre
    (phi'' = P_k), or with --basis flexkane the clamped-mass shapes of tip mass ratio mu."""
    if mu is not None:
        return clamped_mass_basis(n, mu, s)
    xi = 2.0 * s / L - 1.0
    out = []
    for k in range(n):
        c = np.zeros(k + 1)
        c[-1] = 1.0
        # phi'' = P_k(xi); d/ds = (2/L) d/dxi, so integrating in s is (L/2) integrating in xi.
        c1 = npleg.legint(c, lbnd=-1.0, scl=L / 2.0)
        c0 = npleg.legint(c1, lbnd=-1.0, scl=L / 2.0)
        out.append((npleg.legval(xi, c0), npleg.legval(xi, c1), npleg.legval(xi, c)))
    return tuple(np.stack([o[i] for o in out], axis=-1) for i in range(3))


def gauss(a, b, panels, order):
    x, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(a, b, panels + 1)
    xs, ws = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        xs.append(0.5 * (hi - lo) * x + 0.5 * (hi + lo))
        ws.append(0.5 * (hi - lo) * w)
    return np.concatenate(xs), np.concatenate(ws)


class Link:
    """Quadrature data of one link: mass points s_p (weights m_p) and, for u(s_p), a Gauss rule
    on [0, s_p] per point; the strain energy's rule; the tip."""

    def __init__(self, n, mu=None, panels=6, order=10, sub=40):
        self.n = n
        b = lambda x: basis(n, x, mu)
        self.s, self.wm = gauss(0.0, L, panels, order)
        _, self.d1, _ = b(self.s)
        xs, ws = np.polynomial.legendre.leggauss(sub)
        # Sub-rule on [0, s_p]: nodes (P, sub), weights (P, sub).
        self.sub_s = 0.5 * self.s[:, None] * (xs[None, :] + 1.0)
        self.sub_w = 0.5 * self.s[:, None] * ws[None, :]
        _, self.sub_d1, _ = b(self.sub_s)
        self.phi, _, _ = b(self.s)
        # Tip (s = L): u(L) over the whole-length rule.
        self.tip_phi, self.tip_d1, _ = b(np.array([L]))
        self.es, self.ew = gauss(0.0, L, panels, order)
        _, self.e_d1, self.e_d2 = b(self.es)

    def axial(self, d1, w, variant):
        """The integrand of u: sqrt(1 - w'^2) - 1 or its truncations."""
        sq = d1 * d1
        if variant in ("exact", "exact_u"):
            return np.sqrt(1.0 - sq) - 1.0
        if variant == "fourth":
            return -0.5 * sq - 0.125 * sq * sq
        return -0.5 * sq

    def field(self, e, variant):
        """Per point (batched over the leading axis of e (B, n)): x = s + u, z = w; and the tip's
        (u(L), w(L), w'(L))."""
        w = e @ self.phi.T  # (B, P)
        wd_sub = np.einsum("psk,bk->bps", self.sub_d1, e)  # (B, P, sub)
        u = np.einsum("bps,ps->bp", self.axial(wd_sub, None, variant), self.sub_w)
        wd_all = e @ self.d1.T
        u_tip = np.einsum("bp,p->b", self.axial(wd_all, None, variant), self.wm)
        w_tip = (e @ self.tip_phi.T)[:, 0]
        wd_tip = (e @ self.tip_d1.T)[:, 0]
        return self.s[None, :] + u, w, u_tip, w_tip, wd_tip

    def strain(self, e, variant):
        """Strain energy [J] (batched)."""
        wd = e @ self.e_d1.T
        wdd = e @ self.e_d2.T
        if variant == "exact":
            k2 = wdd * wdd / (1.0 - wd * wd)
        else:
            k2 = wdd * wdd * (1.0 + wd * wd)
        return 0.5 * EI * (k2 @ self.ew)


def tangent(wd, variant):
    return np.arcsin(wd) if variant == "exact" else wd * (1.0 + wd * wd / 6.0)


class Pendulum:
    def __init__(self, n, variant, g=G):
        self.n, self.variant, self.g = n, variant, g
        if BASIS["kind"] == "flexkane":
            # flexkane's defaults (`flexkane check`): link 1 clamped-mass with link 2's 1 kg at
            # its tip (no rotary inertia in the swing plane: the pin passes no moment), link 2
            # clamped-free.
            self.links = [Link(n, mu=1.0), Link(n, mu=0.0)]
        else:
            self.links = [Link(n), Link(n)]
        self.nq = 2 + 2 * n

    def points(self, q):
        """World (x, z) of every mass point, the link-frame angles, and the tips (batched over q's
        leading axis)."""
        n, v = self.n, self.variant
        th1, th2 = q[:, 0], q[:, 1]
        e1, e2 = q[:, 2:2 + n], q[:, 2 + n:]
        a1 = th1
        x1, z1, ut1, wt1, wdt1 = self.links[0].field(e1, v)
        # Link frame: axis (cos a, -sin a), transverse (sin a, cos a) in world (x, z).
        c1, s1 = np.cos(a1)[:, None], np.sin(a1)[:, None]
        X1 = x1 * c1 + z1 * s1
        Z1 = -x1 * s1 + z1 * c1
        ox = (L + ut1) * c1[:, 0] + wt1 * s1[:, 0]
        oz = -(L + ut1) * s1[:, 0] + wt1 * c1[:, 0]
        a2 = a1 - tangent(wdt1, v) + th2
        x2, z2, ut2, wt2, _ = self.links[1].field(e2, v)
        c2, s2 = np.cos(a2)[:, None], np.sin(a2)[:, None]
        X2 = ox[:, None] + x2 * c2 + z2 * s2
        Z2 = oz[:, None] - x2 * s2 + z2 * c2
        return (np.concatenate([X1, X2], 1), np.concatenate([Z1, Z2], 1),
                np.stack([a1, a2], 1), (ut1, wt1, ut2, wt2))

    def rhs(self, t, y):
        nq = self.nq
        q, qd = y[:nq], y[nq:]
        eps = 1e-30
        h = 1e-6 * max(1.0, np.linalg.norm(qd))
        hv = h * qd / max(np.linalg.norm(qd), 1e-300) if np.any(qd) else np.zeros(nq)
        # Batch: nq complex-step columns of J at q, and J qdot at q +- h qdot/|qdot| (for dJ/dt).
        Q = np.tile(q.astype(complex), (nq + 2, 1))
        Q[np.arange(nq), np.arange(nq)] += 1j * eps
        Q[nq] += hv + 1j * eps * qd
        Q[nq + 1] += -hv + 1j * eps * qd
        X, Z, A, _ = self.points(Q)
        m = np.concatenate([self.links[0].wm, self.links[1].wm]) * RHO
        JX = X[:nq].imag.T / eps  # (P, nq)
        JZ = Z[:nq].imag.T / eps
        JA = A[:nq].imag.T / eps  # (2, nq)
        M = JX.T @ (m[:, None] * JX) + JZ.T @ (m[:, None] * JZ) + JROT * JA.T @ JA
        if np.any(qd):
            s = np.linalg.norm(qd) / h
            # d/dt (J qdot) along the motion = (J(q+hv) - J(q-hv)) qdot / (2 h) * |qdot|
            ax = (X[nq].imag - X[nq + 1].imag) / eps * s / 2.0
            az = (Z[nq].imag - Z[nq + 1].imag) / eps * s / 2.0
            aa = (A[nq].imag - A[nq + 1].imag) / eps * s / 2.0
            b = JX.T @ (m * ax) + JZ.T @ (m * az) + JROT * JA.T @ aa
        else:
            b = np.zeros(nq)
        f = -self.g * (JZ.T @ m)  # gravity -g along z
        n = self.n
        for li, off in ((0, 2), (1, 2 + n)):
            E = np.tile(q[off:off + n].astype(complex), (n, 1))
            E[np.arange(n), np.arange(n)] += 1j * eps
            f[off:off + n] -= self.links[li].strain(E, self.variant).imag / eps
        qdd = np.linalg.solve(M, f - b)
        return np.concatenate([qd, qdd])

    def energy(self, y):
        nq = self.nq
        q, qd = y[:nq], y[nq:]
        eps = 1e-30
        Q = q.astype(complex)[None, :] + 1j * eps * qd[None, :]
        X, Z, A, _ = self.points(Q)
        m = np.concatenate([self.links[0].wm, self.links[1].wm]) * RHO
        vx, vz, va = X[0].imag / eps, Z[0].imag / eps, A[0].imag / eps
        T = 0.5 * (m @ (vx * vx + vz * vz)) + 0.5 * JROT * (va @ va)
        V = self.g * (m @ Z[0].real)
        V += sum(lk.strain(q[None, off:off + self.n], self.variant)[0]
                 for lk, off in zip(self.links, (2, 2 + self.n)))
        return T + V

    def outputs(self, y):
        _, _, _, (ut1, wt1, ut2, wt2) = self.points(y[None, :self.nq])
        return y[0], y[1], wt1[0], wt2[0]


class Truncated(Pendulum):
    """The fourth-order foreshortening as a body-wise Lagrangian truncation, the form an
    implementation in flexkane's Kane recursion would take (issue 11): each link's own mass moves
    with the exact second-order field x2 = frame(s + u2, w), and the quartic part u4 = -1/8 int
    w'^4 enters its kinetic energy only through the cross term with the velocity of the
    undeformed point carried by the body frame, xF = frame(s, 0):
        T = 1/2 sum m |dx2/dt|^2 + sum m (dxF/dt) . d/dt[R(alpha) (u4, 0)] (+ rigid rotary terms),
    i.e. T of the u2+u4 field with the terms of degree > 4 in the body's own modal coordinates
    dropped; gravity acts on x2 + R (u4, 0); the child's joint sits at the tip with u2 + u4
    exactly (the attachment's kinematics kept whole). M from the Jacobians, the velocity terms
    from the Christoffel symbols of that M (central differences), so energy is the invariant."""

    def __init__(self, n, g=G):
        super().__init__(n, "fourth", g)

    def parts(self, q):
        n = self.n
        th1, th2 = q[:, 0], q[:, 1]
        e1, e2 = q[:, 2:2 + n], q[:, 2 + n:]
        a1 = th1
        l1, l2 = self.links
        x1, z1, _, _, _ = l1.field(e1, "second")
        xe1, _, ut1, wt1, wdt1 = l1.field(e1, "fourth")
        a2 = a1 - tangent(wdt1, "second") + th2
        x2, z2, _, _, _ = l2.field(e2, "second")
        xe2, _, _, _, _ = l2.field(e2, "fourth")
        c1, s1 = np.cos(a1)[:, None], np.sin(a1)[:, None]
        c2, s2 = np.cos(a2)[:, None], np.sin(a2)[:, None]
        ox = ((L + ut1) * c1[:, 0] + wt1 * s1[:, 0])[:, None]
        oz = (-(L + ut1) * s1[:, 0] + wt1 * c1[:, 0])[:, None]
        sb1, sb2 = l1.s[None, :], l2.s[None, :]
        u41, u42 = xe1 - x1, xe2 - x2  # u4 at the points
        X2 = np.concatenate([x1 * c1 + z1 * s1, ox + x2 * c2 + z2 * s2], 1)
        Z2 = np.concatenate([-x1 * s1 + z1 * c1, oz - x2 * s2 + z2 * c2], 1)
        XF = np.concatenate([np.broadcast_to(sb1 * c1, x1.shape), ox + sb2 * c2], 1)
        ZF = np.concatenate([np.broadcast_to(-sb1 * s1, x1.shape), oz - sb2 * s2], 1)
        X4 = np.concatenate([u41 * c1, u42 * c2], 1)
        Z4 = np.concatenate([-u41 * s1, -u42 * s2], 1)
        return X2, Z2, XF, ZF, X4, Z4, np.stack([a1, a2], 1), (ut1, wt1)

    def _jac(self, q):
        nq, eps = self.nq, 1e-30
        Q = np.tile(q.astype(complex), (nq, 1))
        Q[np.arange(nq), np.arange(nq)] += 1j * eps
        return [p.imag.T / eps for p in self.parts(Q)[:7]]

    def _mass(self, J):
        m = np.concatenate([self.links[0].wm, self.links[1].wm]) * RHO
        X2, Z2, XF, ZF, X4, Z4, A = J
        mm = m[:, None]
        cross = XF.T @ (mm * X4) + ZF.T @ (mm * Z4)
        return X2.T @ (mm * X2) + Z2.T @ (mm * Z2) + cross + cross.T + JROT * A.T @ A

    def _kinetic(self, Q, qd):
        """T at each row of Q (real) for speeds qd (one complex-step row per point of Q)."""
        eps = 1e-30
        m = np.concatenate([self.links[0].wm, self.links[1].wm]) * RHO
        P = self.parts(Q.astype(complex) + 1j * eps * qd[None, :])
        X2, Z2, XF, ZF, X4, Z4, A = [p.imag / eps for p in P[:7]]
        return (0.5 * ((X2 * X2 + Z2 * Z2) @ m) + ((XF * X4 + ZF * Z4) @ m)
                + 0.5 * JROT * (A * A).sum(1))

    def rhs(self, t, y):
        nq, n = self.nq, self.n
        q, qd = y[:nq], y[nq:]
        eps = 1e-30
        J = self._jac(q)
        M = self._mass(J)
        b = np.zeros(nq)
        sp = np.linalg.norm(qd)
        if sp > 0:
            h = 1e-6
            u = qd / sp
            Mp = self._mass(self._jac(q + h * u))
            Mm = self._mass(self._jac(q - h * u))
            b += (Mp - Mm) @ qd * sp / (2 * h)
            Qs = np.vstack([q + h * np.eye(nq), q - h * np.eye(nq)])
            T = self._kinetic(Qs, qd)
            b -= (T[:nq] - T[nq:]) / (2 * h)
        m = np.concatenate([self.links[0].wm, self.links[1].wm]) * RHO
        f = -self.g * ((J[1] + J[5]).T @ m)
        for li, off in ((0, 2), (1, 2 + n)):
            E = np.tile(q[off:off + n].astype(complex), (n, 1))
            E[np.arange(n), np.arange(n)] += 1j * eps
            f[off:off + n] -= self.links[li].strain(E, "second").imag / eps
        qdd = np.linalg.solve(M, f - b)
        return np.concatenate([qd, qdd])

    def energy(self, y):
        nq, n = self.nq, self.n
        q, qd = y[:nq], y[nq:]
        T = self._kinetic(q[None, :], qd)[0]
        m = np.concatenate([self.links[0].wm, self.links[1].wm]) * RHO
        P = self.parts(q[None, :].astype(complex))
        V = self.g * (m @ (P[1][0].real + P[5][0].real))
        V += sum(lk.strain(q[None, off:off + n], "second")[0]
                 for lk, off in zip(self.links, (2, 2 + n)))
        return T + V

    def outputs(self, y):
        _, _, _, _, _, _, _, (ut1, wt1) = self.parts(y[None, :self.nq])
        # link 2's tip: w(L) of its own field
        w2 = (y[None, 2 + self.n:self.nq] @ self.links[1].tip_phi.T)[0, 0]
        return y[0], y[1], wt1[0], w2


def read_fixture():
    with open(FIXTURE) as f:
        rows = list(csv.DictReader(f))
    cols = ["joint1", "joint2", "tip.link1.z", "tip.link2.z"]
    t = np.array([float(r["t"]) for r in rows])
    ref = {c: np.array([float(r[c]) for r in rows]) for c in cols}
    err = {c: np.array([float(r.get(f"err.{c}", 0.0) or 0.0) for r in rows]) for c in cols}
    return t, ref, err


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--modes", default="3,4,6,8")
    ap.add_argument("--variants", default="second,fourth,exact")
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--basis", default="legendre", choices=["legendre", "flexkane"])
    args = ap.parse_args(argv)
    BASIS["kind"] = args.basis
    t, ref, err = read_fixture()
    win = t <= args.t_end + 1e-9
    cols = ["joint1", "joint2", "tip.link1.z", "tip.link2.z"]
    peak = {c: np.abs(ref[c][win]).max() for c in cols}
    own = "  ".join(f"{100 * err[c][win].max() / peak[c]:6.3f}" for c in cols)
    print(f"worst |model - chain| over 0-{args.t_end} s, % of each peak: "
          + "  ".join(f"{c:>11}" for c in cols))
    print(f"{'chain own error':>24}: {own}")
    for variant in args.variants.split(","):
        for n in [int(x) for x in args.modes.split(",")]:
            p = Truncated(n) if variant == "truncated" else Pendulum(n, variant)
            y0 = np.zeros(2 * p.nq)
            t0 = time.time()
            sol = solve_ivp(p.rhs, (0.0, args.t_end), y0, method="DOP853", rtol=args.rtol,
                            atol=args.rtol * 1e-2, t_eval=t[win], dense_output=False)
            if not sol.success:
                print(f"{variant:>8} n={n}: {sol.message}")
                continue
            outs = np.array([p.outputs(sol.y[:, i]) for i in range(sol.y.shape[1])])
            errs = [100 * np.abs(outs[:, j] - ref[c][win]).max() / peak[c] for j, c in enumerate(cols)]
            drift = p.energy(sol.y[:, -1]) - p.energy(sol.y[:, 0])
            print(f"{variant:>9} kinematics, {args.basis} n = {n}: "
                  + "  ".join(f"{e:6.3f}" for e in errs)
                  + f"   (energy drift {drift:.1e} J, {sol.nfev} f, {time.time() - t0:.0f} s)")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
