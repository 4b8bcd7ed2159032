"""An independent plain-numpy implementation of the quad-model dynamics.

Written from the equations in quad-model's documentation (thesis eq. 17, 23,
32; Beniak eq. 7-10), not from the Rust code, so that agreement between the
two is evidence for both. Also the "plain numpy RK4" of the peers benchmark.

State ``[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]``, world z up,
``R = Rz(psi) Ry(theta) Rx(phi)`` body to world.
"""

from __future__ import annotations

import numpy as np


def rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    rz = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cf, -sf], [0.0, sf, cf]])
    return rz @ ry @ rx


def body_to_euler_rates(phi: float, theta: float) -> np.ndarray:
    """W^-1: [phi', theta', psi'] = W^-1 [p, q, r]."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, tt = np.cos(theta), np.tan(theta)
    return np.array(
        [[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]]
    )


class NumpyModel:
    """The rigid-body model of one airframe, from a ``quadctl.Params``'s
    plain data (``params.to_dict()``)."""

    def __init__(self, params) -> None:
        d = params.to_dict()
        self.m = d["mass"]
        self.g = d["gravity"]
        self.inertia = np.array(d["inertia"])
        self.inertia_inv = np.linalg.inv(self.inertia)
        com = np.array(d["com"])
        cols = []
        self.momentum_per_speed = np.zeros(4)
        for i, r in enumerate(d["rotors"]):
            s = 1.0 if r["spin"] == "ccw" else -1.0
            k, km = r["k_thrust"], r["k_torque"]
            dx, dy = np.array(r["position"])[:2] - com[:2]
            # thrust along body z, its moment about the centre of mass, and
            # the drag reaction torque of a rotor spinning with sign s.
            cols.append([k, k * dy, -k * dx, -s * km])
            self.momentum_per_speed[i] = s * r["inertia"]
        self.mixer = np.array(cols).T
        a = d["aero"]
        self.drag = np.array(
            [
                [a["c_a"] + a["c_dx"], -a["c_b"], 0.0],
                [a["c_b"], a["c_a"] + a["c_dy"], 0.0],
                [0.0, 0.0, 0.0],
            ]
        )
        self.kp = 0.5 * a["rho"] * a["c_drag"] * a["area"]
        self.quadratic = np.array(a["quadratic"])

    def wrench(self, w: np.ndarray) -> np.ndarray:
        return self.mixer @ (w * np.abs(w))

    def dynamics_wrench(self, x, u, h=0.0, force=None, torque=None, wind=None):
        x = np.asarray(x, dtype=float)
        t = u[0]
        tau = np.asarray(u[1:4], dtype=float)
        v = x[3:6]
        phi, theta, psi = x[6:9]
        om = x[9:12]
        r = rotation(phi, theta, psi)
        va = v - (np.zeros(3) if wind is None else np.asarray(wind))
        f = r[:, 2] * t
        f = f - t * (r @ (self.drag @ (r.T @ va)))
        f = f - self.kp * np.linalg.norm(va) * va
        f = f - self.quadratic * va * np.abs(va)
        if force is not None:
            f = f + force
        acc = f / self.m - np.array([0.0, 0.0, self.g])
        eta_dot = body_to_euler_rates(phi, theta) @ om
        ang = self.inertia @ om + np.array([0.0, 0.0, h])
        tq = tau + (np.zeros(3) if torque is None else np.asarray(torque))
        om_dot = self.inertia_inv @ (tq - np.cross(om, ang))
        return np.concatenate([v, acc, eta_dot, om_dot])

    def dynamics(self, x, w, **kw):
        w = np.asarray(w, dtype=float)
        return self.dynamics_wrench(
            x, self.wrench(w), float(self.momentum_per_speed @ w), **kw
        )

    def rk4_step(self, x, w, dt):
        k1 = self.dynamics(x, w)
        k2 = self.dynamics(x + 0.5 * dt * k1, w)
        k3 = self.dynamics(x + 0.5 * dt * k2, w)
        k4 = self.dynamics(x + dt * k3, w)
        return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def rk4_step_wrench(self, x, u, dt, h=0.0):
        k1 = self.dynamics_wrench(x, u, h)
        k2 = self.dynamics_wrench(x + 0.5 * dt * k1, u, h)
        k3 = self.dynamics_wrench(x + 0.5 * dt * k2, u, h)
        k4 = self.dynamics_wrench(x + dt * k3, u, h)
        return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
