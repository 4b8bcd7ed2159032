//! The linearization of the sampled-data plant along a nominal run and the
//! backward Riccati recursion (the discrete form of eq. 20 and 21).

use std::vec::Vec;

use nalgebra::{Matrix4, SMatrix, SVector, Vector3, Vector4};
use quad_model::{dynamics_wrench, linearize, Disturbance, Input, Params, State, Wrench};

use super::rollout::{deviation, Nominal, Problem};
use crate::error::ControlError;

type M12 = SMatrix<f64, 12, 12>;
type M12x4 = SMatrix<f64, 12, 4>;
type V12 = SVector<f64, 12>;

/// `x_{k+1} = F(x_k, u_k)`: the exact Jacobians of one controller period of
/// the plant (`substeps` RK4 steps of the model with the rotor speeds held),
/// obtained by differentiating every RK4 stage with the model's analytic
/// Jacobians (the discrete variational equation of the integrator, not of the
/// ODE, so they are the derivatives of the very map the rollout applies).
///
/// The input is the wrench `[T, tau]`. Holding the allocated speeds `w`
/// also holds the rotors' net momentum `h = sum s_i J_i w_i`, which moves
/// with the wrench through `w_i = sqrt((E^-1 u)_i)`; that dependence,
/// `dh/du = sum_i s_i J_i / (2 w_i) (E^-1)_i`, is added to `B` for the
/// rotors above `floor` (rad/s, per rotor). Below it, down to zero speed
/// where the derivative is unbounded, the rotor contributes nothing: the
/// synthesis passes the bottom of the band its plan keeps free for
/// feedback, `w_min + speed_margin (w_max - w_min)`, since a rotor there
/// is at or near its limit, and `1 / (2 w_i)` at a speed near zero (a
/// rotor idling through a flip) scales `B' S B` by many orders of
/// magnitude and the Riccati recursion loses definiteness to round-off.
pub(crate) fn discrete_jacobians(
    params: &Params<f64>,
    x: &V12,
    w: &Vector4<f64>,
    floor: &Vector4<f64>,
    dt: f64,
    substeps: usize,
) -> Result<(M12, M12x4), ControlError> {
    let wrench: Wrench<f64> = params.mixer().wrench(w);
    let h = params.rotor_momentum(w);
    let e_inv = params.mixer().inverse();
    let mut dh_du = SMatrix::<f64, 1, 4>::zeros();
    for (i, r) in params.rotors().iter().enumerate() {
        if w[i] > floor[i].max(0.0) {
            dh_du += e_inv.row(i) * (r.momentum(1.0) / (2.0 * w[i]));
        }
    }
    let input = Input::Wrench {
        wrench,
        rotor_momentum: h,
    };
    let none = Disturbance::none();
    let iinv = *params.inertia_inv();
    let e3 = Vector3::new(0.0, 0.0, 1.0);
    // f and its Jacobians at one stage state.
    let stage = |xs: &V12| -> Result<(V12, M12, M12x4), ControlError> {
        let s = State::from_vector(xs);
        let f = dynamics_wrench(params, &s, &wrench, h, &none)?;
        let lin = linearize(params, &s, &input, &none)?;
        let df_dh = -(iinv * s.rates.cross(&e3));
        let mut b = lin.b;
        let gyro: SMatrix<f64, 3, 4> = df_dh * dh_du;
        let mut rows = b.fixed_view_mut::<3, 4>(9, 0);
        rows += gyro;
        Ok((f, lin.a, b))
    };

    let mut a_tot = M12::identity();
    let mut b_tot = M12x4::zeros();
    let mut xj = *x;
    let half = 0.5 * dt;
    for _ in 0..substeps {
        let (k1, a1, b1) = stage(&xj)?;
        let (dk1x, dk1u) = (a1, b1);
        let (k2, a2, b2) = stage(&(xj + k1 * half))?;
        let dk2x = a2 * (M12::identity() + dk1x * half);
        let dk2u = a2 * dk1u * half + b2;
        let (k3, a3, b3) = stage(&(xj + k2 * half))?;
        let dk3x = a3 * (M12::identity() + dk2x * half);
        let dk3u = a3 * dk2u * half + b3;
        let (k4, a4, b4) = stage(&(xj + k3 * dt))?;
        let dk4x = a4 * (M12::identity() + dk3x * dt);
        let dk4u = a4 * dk3u * dt + b4;
        let sixth = dt / 6.0;
        let phi = M12::identity() + (dk1x + (dk2x + dk3x) * 2.0 + dk4x) * sixth;
        let gam = (dk1u + (dk2u + dk3u) * 2.0 + dk4u) * sixth;
        xj += (k1 + (k2 + k3) * 2.0 + k4) * sixth;
        b_tot = phi * b_tot + gam;
        a_tot = phi * a_tot;
    }
    if !(a_tot.iter().all(|v| v.is_finite()) && b_tot.iter().all(|v| v.is_finite())) {
        return Err(ControlError::Solver {
            reason: "non-finite linearization along the nominal trajectory",
        });
    }
    Ok((a_tot, b_tot))
}

/// The time-varying gains of one backward pass and the model's prediction
/// of the cost change `alpha dv1 + alpha^2 dv2` for a step `alpha`.
pub(crate) struct Backward {
    pub gains: Vec<SMatrix<f64, 4, 12>>,
    pub feedforward: Vec<Vector4<f64>>,
    pub dv1: f64,
    pub dv2: f64,
}

/// The backward pass of control-limited iLQR (Li and Todorov 2004; Tassa,
/// Mansard and Todorov, "Control-limited differential dynamic programming",
/// ICRA 2014) for the sampled cost
/// `sum_k h/2 [e_k' Q e_k + (u_k - W0)' P (u_k - W0)]`, `e = x - x_tr`,
/// in deviations `dx, du` from `nominal`, with Levenberg-Marquardt
/// regularization `mu` (Tassa, Erez and Todorov 2012, eq. 10):
///
/// ```text
/// Q_x  = h Q e_k + A' s,             Q_u  = h P (u_k - W0) + B' s
/// Q_xx = h Q + A' S A,               Q_uu = h P + B' S B,         Q_ux = B' S A
/// Q~uu = h P + B' (S + mu I) B,      Q~ux = B' (S + mu I) A
/// d    = argmin 1/2 du' Q~uu du + Q_u' du  over  lo <= E^-1 (u_k + du) <= hi
/// K    = E [Q~vv,ff^-1 Q~vx,f ; 0]   (v = E^-1 u; zero rows for the rotors d puts on a bound)
/// S    = Q_xx - K' Q_ux - Q_ux' K + K' Q_uu K          (Joseph form: exact for any K, d)
/// s    = Q_x - K' Q_u + Q_ux' d - K' Q_uu d
/// ```
///
/// from `S_N = 0`, `s_N = 0`. The rotor-speed limits are a box on the
/// squared speeds `v = E^-1 u`, which the wrench maps to linearly, so the
/// step is a 4-variable box-constrained QP in `v` ([`box_qp`]), the box
/// shrunk by the speed margin; a rotor the step puts on a bound gets no
/// feedback, matching the clipping the rollout applies. `Q~uu >= h P > 0`,
/// so every solve is well posed for any `mu >= 0`; `mu` shortens the step
/// and softens the gains towards gradient descent when the linear model is
/// not trusted.
pub(crate) fn backward(
    problem: &Problem<'_>,
    nominal: &Nominal,
    jac: &[(M12, M12x4)],
    mu: f64,
) -> Result<Backward, ControlError> {
    let n = problem.steps;
    let h = problem.period;
    let q = problem.weights.q() * h;
    let p = problem.weights.p() * h;
    let w0 = *problem.weights.control_offset();
    let e = *problem.params.mixer().effectiveness();
    let et = e.transpose();
    let (wmin, wmax) = (problem.params.speed_min(), problem.params.speed_max());
    let m = (wmax - wmin) * problem.speed_margin;
    let (wmin, wmax) = (wmin + m, wmax - m);
    let (lo, hi) = (wmin.component_mul(&wmin), wmax.component_mul(&wmax));
    let mut s_mat = M12::zeros();
    let mut s_vec = V12::zeros();
    let mut gains = std::vec![SMatrix::<f64, 4, 12>::zeros(); n];
    let mut feedforward = std::vec![Vector4::zeros(); n];
    let (mut dv1, mut dv2) = (0.0, 0.0);
    for k in (0..n).rev() {
        let (a, b) = &jac[k];
        let err = deviation(&nominal.x[k], &problem.reference_state(k));
        let qx = q * err + a.transpose() * s_vec;
        let qu = p * (nominal.u[k] - w0) + b.transpose() * s_vec;
        let sa = s_mat * a;
        let sb = s_mat * b;
        let qxx = q + a.transpose() * sa;
        let quu = p + b.transpose() * sb;
        let quu = (quu + quu.transpose()) * 0.5;
        let qux = b.transpose() * sa;
        // Regularized (S + mu I) for the step and the gain only.
        let quu_r = quu + b.transpose() * b * mu;
        let qux_r = qux + b.transpose() * a * mu;
        // The same step in squared rotor speeds, where the limits are a box.
        let v = nominal.w[k].component_mul(&nominal.w[k]);
        let hv = et * quu_r * e;
        let hv = (hv + hv.transpose()) * 0.5;
        let lost = ControlError::Solver {
            reason: "Riccati recursion lost positive definiteness",
        };
        let (dv, free) = box_qp(&hv, &(et * qu), &(lo - v), &(hi - v)).ok_or(lost)?;
        let kk = e * reduced_solve(&hv, &(et * qux_r), &free).ok_or(lost)?;
        let d = e * dv;
        let kt = kk.transpose();
        let s_new = qxx - kt * qux - qux.transpose() * kk + kt * quu * kk;
        s_mat = (s_new + s_new.transpose()) * 0.5;
        s_vec = qx - kt * qu + qux.transpose() * d - kt * (quu * d);
        dv1 += d.dot(&qu);
        dv2 += 0.5 * d.dot(&(quu * d));
        if !(s_mat.iter().all(|x| x.is_finite()) && s_vec.iter().all(|x| x.is_finite())) {
            return Err(ControlError::Solver {
                reason: "non-finite Riccati solution",
            });
        }
        gains[k] = kk;
        feedforward[k] = d;
    }
    Ok(Backward {
        gains,
        feedforward,
        dv1,
        dv2,
    })
}

/// `H_ff X_f = Y_f` for the free rows `f`, `X_c = 0` for the others:
/// the system with the clamped rows and columns replaced by the identity
/// (block diagonal, so positive definite whenever `H` is).
fn reduced_solve<const C: usize>(
    h: &Matrix4<f64>,
    y: &SMatrix<f64, 4, C>,
    free: &[bool; 4],
) -> Option<SMatrix<f64, 4, C>> {
    let m = Matrix4::from_fn(|i, j| match (free[i], free[j]) {
        (true, true) => h[(i, j)],
        _ if i == j => 1.0,
        _ => 0.0,
    });
    let y = SMatrix::<f64, 4, C>::from_fn(|i, j| if free[i] { y[(i, j)] } else { 0.0 });
    m.cholesky().map(|c| c.solve(&y))
}

/// `min 1/2 x' H x + g' x` over `lo <= x <= hi` (with `lo <= 0 <= hi`, `H`
/// positive definite) and which variables are free at the solution.
///
/// With four variables the active set is found by enumeration: each of the
/// `3^4 = 81` assignments of "free", "at the lower bound", "at the upper
/// bound" fixes a candidate (the free variables minimise with the others
/// clamped), and the optimum of the strictly convex QP is the feasible
/// candidate of least cost, since its own active set is among them. A fixed
/// amount of work, and the unconstrained minimiser (usually inside the box)
/// is tried first.
pub(crate) fn box_qp(
    h: &Matrix4<f64>,
    g: &Vector4<f64>,
    lo: &Vector4<f64>,
    hi: &Vector4<f64>,
) -> Option<(Vector4<f64>, [bool; 4])> {
    let lo = lo.map(|x| x.min(0.0));
    let hi = hi.map(|x| x.max(0.0));
    let inside = |x: &Vector4<f64>| (0..4).all(|i| x[i] >= lo[i] && x[i] <= hi[i]);
    let x = -h.cholesky()?.solve(g);
    if inside(&x) {
        return Some((x, [true; 4]));
    }
    let cost = |x: &Vector4<f64>| 0.5 * x.dot(&(h * x)) + g.dot(x);
    let mut best: Option<(f64, Vector4<f64>, [bool; 4])> = None;
    for code in 1..81usize {
        let mut free = [true; 4];
        let mut fixed = Vector4::zeros();
        let mut c = code;
        for i in 0..4 {
            match c % 3 {
                1 => {
                    free[i] = false;
                    fixed[i] = lo[i];
                }
                2 => {
                    free[i] = false;
                    fixed[i] = hi[i];
                }
                _ => {}
            }
            c /= 3;
        }
        // Free variables: H_ff x_f = -(g_f + H_fc x_c).
        let rhs = -(g + h * fixed);
        let Some(xf) = reduced_solve(h, &rhs, &free) else {
            continue;
        };
        let x = Vector4::from_fn(|i, _| if free[i] { xf[i] } else { fixed[i] });
        // Small slack: a free variable on its bound is a valid candidate.
        let tol = 1e-12 * (1.0 + hi.amax().max(-lo.min()));
        if (0..4).any(|i| x[i] < lo[i] - tol || x[i] > hi[i] + tol) {
            continue;
        }
        let x = Vector4::from_fn(|i, _| x[i].clamp(lo[i], hi[i]));
        let f = cost(&x);
        if best.as_ref().is_none_or(|b| f < b.0) {
            best = Some((f, x, free));
        }
    }
    best.map(|(_, x, free)| (x, free))
}
