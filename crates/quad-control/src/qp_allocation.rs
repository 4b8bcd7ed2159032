//! A reference allocator (feature `reference-qp`): the prioritized problem of
//! [`crate::allocation`] solved stage by stage with the interior-point
//! solver Clarabel (Goulart and Chen, "Clarabel: An interior-point solver for
//! conic programs with quadratic objectives", 2024).
//!
//! It exists to check the closed-form `no_std` inverter, not to fly: it
//! allocates, and takes tens of microseconds. The stages, in squared speeds
//! `u = c_T T + s r + k y` with the box `lo <= u <= hi`:
//!
//! 1. LP: maximise `s` in `[0, 1]` over `(T, s, k)`, `k` in `[0, 1]`;
//! 2. QP: minimise `(T - T_d)^2` over `(T, k)` with `s` fixed;
//! 3. LP: maximise `k` in `[0, 1]` with `s, T` fixed.
//!
//! The squared speeds are eliminated (`u` is affine in the stage's
//! variables), the box rows are scaled by `1 / hi` so every row is of order
//! one, and each stage backs off the previous optimum by a small `delta` and
//! widens the box by `delta hi`, so that an optimum on the boundary does not
//! leave the next stage without an interior (where interior-point methods
//! fail); `delta` is tried at `1e-8`, `1e-7` and `1e-6` in turn
//! ([`BACK_OFFS`]) until Clarabel succeeds.

use crate::allocation::Allocator;
use crate::ControlError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
};
use nalgebra::Vector4;
use quad_model::{Params, Wrench};
use std::vec;
use std::vec::Vec;

/// How far each stage backs off the previous stage's optimum and widens the
/// boxes, so that an optimum on the boundary of the feasible set leaves the
/// next stage a feasible interior; tried in turn until Clarabel succeeds.
const BACK_OFFS: [f64; 3] = [1e-8, 1e-7, 1e-6];

/// A stage variable: its column of squared-speed coefficients and its box.
type Column = (Vector4<f64>, Option<(f64, f64)>);

/// The three stage optima of the prioritized allocation problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpAllocation {
    /// Fraction of the demanded roll/pitch torque.
    pub roll_pitch_scale: f64,
    /// Thrust, N.
    pub thrust: f64,
    /// Fraction of the demanded yaw torque.
    pub yaw_scale: f64,
    /// The squared rotor speeds of the last stage.
    pub squared_speeds: Vector4<f64>,
}

/// The Clarabel reference allocator for one airframe.
#[derive(Clone, Copy, Debug)]
pub struct QpAllocator {
    e_inv: nalgebra::Matrix4<f64>,
    lo: Vector4<f64>,
    hi: Vector4<f64>,
}

impl QpAllocator {
    /// The reference allocator for `params`.
    pub fn new(params: &Params<f64>) -> Self {
        let lo = params.speed_min().map(|w| w * w);
        let hi = params.speed_max().map(|w| w * w);
        Self {
            e_inv: *params.mixer().inverse(),
            lo,
            hi,
        }
    }

    /// Solves the three stages for `wrench`.
    pub fn allocate(&self, wrench: &Wrench<f64>) -> Result<QpAllocation, ControlError> {
        if !wrench.is_finite() {
            return Err(ControlError::NonFinite { what: "wrench" });
        }
        let mut last = ControlError::Solver {
            reason: "Clarabel did not solve an allocation stage",
        };
        for eps in BACK_OFFS {
            match self.allocate_with(wrench, eps) {
                Ok(a) => return Ok(a),
                Err(e) => last = e,
            }
        }
        Err(last)
    }

    fn allocate_with(&self, wrench: &Wrench<f64>, eps: f64) -> Result<QpAllocation, ControlError> {
        let ct = self.e_inv.column(0).into_owned();
        let r = self.e_inv.column(1) * wrench.torque[0] + self.e_inv.column(2) * wrench.torque[1];
        let y = self.e_inv.column(3) * wrench.torque[2];
        let t_scale = wrench.thrust.abs().max(1.0);

        // Stage 1: variables (T / t_scale, s, k); maximise s.
        let unit = Some((0.0, 1.0));
        let x = self.stage(
            &[(ct * t_scale, None), (r, unit), (y, unit)],
            &Vector4::zeros(),
            &[0.0, -1.0, 0.0],
            None,
            eps,
        )?;
        let s = (x[1] - eps).clamp(0.0, 1.0);

        // Stage 2: variables (T / t_scale, k); minimise (T - T_d)^2.
        let td = wrench.thrust / t_scale;
        let x = self.stage(
            &[(ct * t_scale, None), (y, unit)],
            &(r * s),
            &[-2.0 * td, 0.0],
            Some(2.0),
            eps,
        )?;
        let thrust = x[0] * t_scale;

        // Stage 3: variable k; maximise k.
        let base = ct * thrust + r * s;
        let k = if y.iter().all(|&v| v == 0.0) {
            1.0
        } else {
            let x = self.stage(&[(y, Some((0.0, 1.0)))], &base, &[-1.0], None, eps)?;
            x[0].clamp(0.0, 1.0)
        };
        Ok(QpAllocation {
            roll_pitch_scale: s,
            thrust,
            yaw_scale: k,
            squared_speeds: base + y * k,
        })
    }

    /// One stage over the variables `z`: `u = offset + sum_j col_j z_j`
    /// must satisfy `lo <= u <= hi` (rows scaled by `1 / hi`), each `z_j`
    /// optionally boxed; objective `1/2 p z_0^2 + q' z`.
    fn stage(
        &self,
        cols: &[Column],
        offset: &Vector4<f64>,
        q: &[f64],
        p_first: Option<f64>,
        eps: f64,
    ) -> Result<Vec<f64>, ControlError> {
        let n = cols.len();
        // Each variable is solved for as z'_j = sigma_j z_j, with sigma_j the
        // largest entry of its scaled column, so every column of the
        // constraint matrix is of order one (a small yaw demand would
        // otherwise stall the interior-point iteration).
        let sigma: Vec<f64> = cols
            .iter()
            .map(|(col, _)| {
                let m = (0..4).fold(0.0_f64, |m, i| m.max((col[i] / self.hi[i]).abs()));
                if m > 0.0 {
                    m
                } else {
                    1.0
                }
            })
            .collect();
        let cols: Vec<Column> = cols
            .iter()
            .zip(sigma.iter())
            .map(|((col, bounds), &sg)| (col / sg, bounds.map(|(l, h)| (l * sg, h * sg))))
            .collect();
        let q: Vec<f64> = q.iter().zip(sigma.iter()).map(|(qj, sg)| qj / sg).collect();
        let mut p = vec![vec![0.0; n]; n];
        if let Some(pf) = p_first {
            p[0][0] = pf / (sigma[0] * sigma[0]);
        }
        let mut a = Vec::new();
        let mut b = Vec::new();
        for i in 0..4 {
            let row: Vec<f64> = cols.iter().map(|(col, _)| col[i] / self.hi[i]).collect();
            a.push(row.clone());
            b.push(1.0 + eps - offset[i] / self.hi[i]);
            a.push(row.iter().map(|x| -x).collect());
            b.push(offset[i] / self.hi[i] - self.lo[i] / self.hi[i] + eps);
        }
        for (j, (_, bounds)) in cols.iter().enumerate() {
            if let Some((l, h)) = bounds {
                let mut row = vec![0.0; n];
                row[j] = 1.0;
                a.push(row.clone());
                b.push(*h + eps * h.abs().max(l.abs()));
                row[j] = -1.0;
                a.push(row);
                b.push(-l + eps * h.abs().max(l.abs()));
            }
        }
        let m = b.len();
        let p = CscMatrix::from(&p);
        let a = CscMatrix::from(&a);
        let cones: [SupportedConeT<f64>; 1] = [NonnegativeConeT(m)];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            .build()
            .map_err(|_| ControlError::Solver {
                reason: "Clarabel settings",
            })?;
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).map_err(|_| {
            ControlError::Solver {
                reason: "Clarabel rejected the problem data",
            }
        })?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solver
                .solution
                .x
                .iter()
                .zip(sigma.iter())
                .map(|(z, sg)| z / sg)
                .collect()),
            _ => Err(ControlError::Solver {
                reason: "Clarabel did not solve an allocation stage",
            }),
        }
    }
}

/// Builds an [`Allocator`] and a [`QpAllocator`] for the same airframe.
pub fn pair(params: &Params<f64>) -> (Allocator<f64>, QpAllocator) {
    (Allocator::new(params), QpAllocator::new(params))
}
