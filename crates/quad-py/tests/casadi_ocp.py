"""The NMPC's optimal control problem written in CasADi.

Same model (rigid body with the full inertia tensor and gyroscopic term,
wrench input, no drag), same RK4 discretization, same cost and box as
``quadctl.Nmpc`` in wrench mode:

    J = sum_{k=0}^{N-1} (u_k - u_h)' R (u_k - u_h)
      + sum_{i=1}^{N-1} e_i' Q e_i + e_N' P_f e_N
      + w sum_{i=1}^{N} sum_{a in {roll, pitch}} max(|a_i| - limit, 0)^2

with ``e_i = x_i - target_i``, ``x_{k+1} = RK4(x_k, u_k, dt)`` and
``lo <= u_k <= hi``. The weights, box and terminal weight are read from the
quadctl controller (``nmpc.config``) so both sides solve one problem. The
soft penalty is written with slacks ``s >= |a| - limit``, ``s >= 0`` (exact:
at the optimum ``s = max(|a| - limit, 0)``), which keeps the NLP smooth.

Used by the tests (open-loop cost against IPOPT) and by benches/peers.py
(closed loop, IPOPT and SQP).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def dynamics_expr(params, x, u, h=0.0):
    """Symbolic state derivative for the wrench ``u`` (drag-free model)."""
    d = params.to_dict()
    m, g = d["mass"], d["gravity"]
    inertia = ca.DM(np.array(d["inertia"]))
    inertia_inv = ca.DM(np.linalg.inv(np.array(d["inertia"])))
    v = x[3:6]
    phi, theta, psi = x[6], x[7], x[8]
    om = x[9:12]
    cf, sf = ca.cos(phi), ca.sin(phi)
    ct, st = ca.cos(theta), ca.sin(theta)
    cp, sp = ca.cos(psi), ca.sin(psi)
    # Third column of R = Rz Ry Rx.
    r3 = ca.vertcat(cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf)
    acc = r3 * u[0] / m - ca.vertcat(0, 0, g)
    tt = st / ct
    eta_dot = ca.vertcat(
        om[0] + sf * tt * om[1] + cf * tt * om[2],
        cf * om[1] - sf * om[2],
        (sf * om[1] + cf * om[2]) / ct,
    )
    ang = ca.mtimes(inertia, om) + ca.vertcat(0, 0, h)
    om_dot = ca.mtimes(inertia_inv, u[1:4] - ca.cross(om, ang))
    return ca.vertcat(v, acc, eta_dot, om_dot)


def rk4_function(params, dt, h=0.0):
    x = ca.SX.sym("x", 12)
    u = ca.SX.sym("u", 4)

    def f(z):
        return dynamics_expr(params, z, u, h)

    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return ca.Function("rk4", [x, u], [x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)])


class CasadiNmpc:
    """The OCP as a parametric NLP (multiple shooting), solvable by IPOPT or
    CasADi's SQP method. Parameters: initial state and the N targets."""

    def __init__(self, params, nmpc, solver="ipopt", options=None):
        cfg = nmpc.config
        if cfg["decision"] != "wrench":
            raise ValueError("the CasADi OCP is written for wrench decisions")
        n, dt = nmpc.horizon, cfg["dt"]
        self.n = n
        q, r, pf = (ca.DM(cfg[k]) for k in ("Q", "R", "terminal_weight"))
        uh = ca.DM(cfg["hover_input"])
        lo, hi = np.asarray(cfg["lo"]), np.asarray(cfg["hi"])
        lim, w = cfg["angle_limit"], cfg["angle_weight"]
        step = rk4_function(params, dt)

        X = ca.SX.sym("X", 12, n + 1)
        U = ca.SX.sym("U", 4, n)
        S = ca.SX.sym("S", 2, n)
        x0 = ca.SX.sym("x0", 12)
        T = ca.SX.sym("T", 12, n)
        J = 0
        g, glo, ghi = [X[:, 0] - x0], [np.zeros(12)], [np.zeros(12)]
        for k in range(n):
            du = U[:, k] - uh
            J += ca.mtimes([du.T, r, du])
            e = X[:, k + 1] - T[:, k]
            J += ca.mtimes([e.T, pf if k == n - 1 else q, e])
            J += w * ca.sumsqr(S[:, k])
            g.append(X[:, k + 1] - step(X[:, k], U[:, k]))
            glo.append(np.zeros(12))
            ghi.append(np.zeros(12))
            a = X[6:8, k + 1]
            g.append(ca.vertcat(S[:, k] - a + lim, S[:, k] + a + lim))
            glo.append(np.zeros(4))
            ghi.append(np.full(4, np.inf))
        z = ca.vertcat(ca.vec(X), ca.vec(U), ca.vec(S))
        self._nx, self._nu = 12 * (n + 1), 4 * n
        nlp = {"x": z, "p": ca.vertcat(x0, ca.vec(T)), "f": J, "g": ca.vertcat(*g)}
        opts = dict(options or {})
        self.solver = ca.nlpsol("ocp", solver, nlp, opts)
        inf = np.inf
        self.lbx = np.concatenate([np.full(self._nx, -inf), np.tile(lo, n), np.zeros(2 * n)])
        self.ubx = np.concatenate([np.full(self._nx, inf), np.tile(hi, n), np.full(2 * n, inf)])
        self.lbg = np.concatenate(glo)
        self.ubg = np.concatenate(ghi)
        self.z0 = None
        self.lam_g = None
        self.lam_x = None
        self.hover = np.asarray(cfg["hover_input"])

    def split(self, z):
        z = np.asarray(z).ravel()
        X = z[: self._nx].reshape(self.n + 1, 12)
        U = z[self._nx : self._nx + self._nu].reshape(self.n, 4)
        return X, U

    def initial_guess(self, x0):
        X = np.tile(x0, (self.n + 1, 1))
        U = np.tile(self.hover, (self.n, 1))
        return np.concatenate([X.ravel(), U.ravel(), np.zeros(2 * self.n)])

    def solve(self, x0, targets, warm=True):
        """Solves for initial state ``x0`` and targets (N, 12). With
        ``warm``, starts from the previous solution shifted by one step."""
        p = np.concatenate([np.asarray(x0), np.asarray(targets).ravel()])
        if warm and self.z0 is not None:
            X, U = self.split(self.z0)
            S = np.asarray(self.z0).ravel()[self._nx + self._nu :].reshape(self.n, 2)
            X = np.vstack([X[1:], X[-1:]])
            X[0] = x0
            U = np.vstack([U[1:], U[-1:]])
            S = np.vstack([S[1:], S[-1:]])
            z0 = np.concatenate([X.ravel(), U.ravel(), S.ravel()])
        else:
            z0 = self.initial_guess(x0)
        args = dict(x0=z0, p=p, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        out = self.solver(**args)
        self.z0 = np.asarray(out["x"]).ravel()
        X, U = self.split(self.z0)
        return float(out["f"]), U, X, self.solver.stats()
