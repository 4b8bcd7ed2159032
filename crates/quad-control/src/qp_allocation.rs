//! A reference allocator (feature `std`): the prioritized problem of
//! [`crate::allocation`] solved stage by stage with the interior-point
//! solver Clarabel (Goulart and Chen, "Clarabel: An interior-point solver for
//! conic programs with quadratic objectives", 2024).
//!
//! It exists to check the closed-form `no_std` inverter, not to fly: it
//! allocates, and takes tens of microseconds. The stages, in squared speeds
//! `u = c_T T + s r + k y` with the box `lo <= u <= hi`:
//!
//! 1. LP: maximise `s` in `[0, 1]` over `(u, T, s)` with `k = 0`;
//! 2. QP: minimise `(T - T_d)^2` over `(u, T)` with `s` fixed;
//! 3. LP: maximise `k` in `[0, 1]` over `(u, k)` with `s, T` fixed.
//!
//! Squared speeds are scaled by `hi` so every variable is of order one, and
//! each stage backs off the previous optimum by `1e-9` (relative) so that an
//! interior-point solution on the boundary does not make the next stage
//! infeasible.

use crate::allocation::Allocator;
use crate::ControlError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};
use nalgebra::Vector4;
use quad_model::{Params, Wrench};
use std::vec;
use std::vec::Vec;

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
        let ct = self.e_inv.column(0).into_owned();
        let r = self.e_inv.column(1) * wrench.torque[0] + self.e_inv.column(2) * wrench.torque[1];
        let y = self.e_inv.column(3) * wrench.torque[2];
        let t_scale = wrench.thrust.abs().max(1.0);

        // Stage 1: variables (v1..v4, T/t_scale, s); maximise s.
        let x = self.stage(
            &[(ct * t_scale, None), (r, Some((0.0, 1.0)))],
            &Vector4::zeros(),
            &[0.0, -1.0],
            None,
        )?;
        let s = (x[5] - 1e-9).clamp(0.0, 1.0);

        // Stage 2: variables (v, T/t_scale); minimise (T - T_d)^2.
        let td = wrench.thrust / t_scale;
        let x = self.stage(&[(ct * t_scale, None)], &(r * s), &[-2.0 * td], Some(2.0))?;
        let thrust = x[4] * t_scale;

        // Stage 3: variables (v, k); maximise k.
        let base = ct * thrust + r * s;
        let k = if y.iter().all(|&v| v == 0.0) {
            1.0
        } else {
            let x = self.stage(&[(y, Some((0.0, 1.0)))], &base, &[-1.0], None)?;
            x[4].clamp(0.0, 1.0)
        };
        Ok(QpAllocation {
            roll_pitch_scale: s,
            thrust,
            yaw_scale: k,
            squared_speeds: base + y * k,
        })
    }

    /// One stage: `u = offset + sum_j col_j z_j` with `lo <= u <= hi`,
    /// variables `(v = u / hi, z)`, objective `1/2 p z_0^2 + q' z` (p on
    /// the first extra variable only); each `z_j` optionally boxed.
    fn stage(
        &self,
        cols: &[(Vector4<f64>, Option<(f64, f64)>)],
        offset: &Vector4<f64>,
        q_extra: &[f64],
        p_first: Option<f64>,
    ) -> Result<Vec<f64>, ControlError> {
        let nz = cols.len();
        let n = 4 + nz;
        let mut p = vec![vec![0.0; n]; n];
        if let Some(pf) = p_first {
            p[4][4] = pf;
        }
        let mut q = vec![0.0; n];
        q[4..].copy_from_slice(q_extra);
        // Equalities: v_i - sum_j (col_j,i / hi_i) z_j = offset_i / hi_i.
        let mut a = Vec::new();
        let mut b = Vec::new();
        for i in 0..4 {
            let mut row = vec![0.0; n];
            row[i] = 1.0;
            for (j, (col, _)) in cols.iter().enumerate() {
                row[4 + j] = -col[i] / self.hi[i];
            }
            a.push(row);
            b.push(offset[i] / self.hi[i]);
        }
        // Inequalities: v <= 1, -v <= -lo/hi, box on z.
        let mut n_ineq = 0;
        for i in 0..4 {
            let mut row = vec![0.0; n];
            row[i] = 1.0;
            a.push(row);
            b.push(1.0);
            let mut row = vec![0.0; n];
            row[i] = -1.0;
            a.push(row);
            b.push(-self.lo[i] / self.hi[i]);
            n_ineq += 2;
        }
        for (j, (_, bounds)) in cols.iter().enumerate() {
            if let Some((l, h)) = bounds {
                let mut row = vec![0.0; n];
                row[4 + j] = 1.0;
                a.push(row);
                b.push(*h);
                let mut row = vec![0.0; n];
                row[4 + j] = -1.0;
                a.push(row);
                b.push(-l);
                n_ineq += 2;
            }
        }
        let p = CscMatrix::from(&p);
        let a = CscMatrix::from(&a);
        let cones: [SupportedConeT<f64>; 2] = [ZeroConeT(4), NonnegativeConeT(n_ineq)];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-11)
            .tol_gap_rel(1e-11)
            .tol_feas(1e-11)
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
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solver.solution.x.clone()),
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
