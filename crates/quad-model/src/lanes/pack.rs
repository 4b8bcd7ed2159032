//! The packed lanes of [`super::PlantLanes`]: the airframes' constants,
//! the forcing at the stage points and the states in structure-of-arrays
//! form, with the lanes' motor lag and forcing ([`Pack::lag`]) and RK4
//! step ([`Pack::rk4`]) of the SO(3) right-hand side.

use super::wide::{all_on, any_on, cross, mat_vec, tr_mat_vec, Wide, M3, V3};
use crate::integrate::Forcing;
use crate::params::Params;
use crate::rigid::RigidState;
use crate::scalar::{c, Real};
use crate::state::Disturbance;

/// The sum of `v * 0` over the coordinates `x`, per lane: zero where
/// every one is finite, NaN where one is not (`inf * 0` and `NaN * 0` are
/// NaN, and a sum with a NaN is NaN, whatever the order). Summed in four
/// chains rather than one: only whether it is zero is read.
#[inline(always)]
fn zero_probe<T: Real, const L: usize>(x: &[Wide<T, L>; 13]) -> Wide<T, L> {
    let zero = Wide::splat(T::zero());
    let mut acc = [zero; 4];
    for (i, v) in x.iter().enumerate() {
        acc[i % 4] = acc[i % 4] + *v * zero;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Which lanes have a drag term.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Drag {
    None,
    All,
    Some,
}

impl Drag {
    #[inline(always)]
    fn of<const L: usize>(on: &[bool; L]) -> Self {
        if all_on(on) {
            Drag::All
        } else if any_on(on) {
            Drag::Some
        } else {
            Drag::None
        }
    }
}

/// The lanes' constants and forcing, in structure-of-arrays form.
#[derive(Clone, Debug)]
pub(super) struct Pack<T, const L: usize> {
    mass: Wide<T, L>,
    gravity: Wide<T, L>,
    inertia: M3<T, L>,
    inertia_inv: M3<T, L>,
    /// `A_flap + A_ind` and where it is not zero.
    rotor_drag: M3<T, L>,
    rotor_on: [bool; L],
    parasitic: Wide<T, L>,
    parasitic_on: [bool; L],
    quadratic: V3<T, L>,
    quadratic_on: [bool; L],
    wind: V3<T, L>,
    force: V3<T, L>,
    torque_ext: V3<T, L>,
    /// The rotors (per rotor, lanes): the mixer's columns `e[col][row]`,
    /// speed limits, motor time constants and whether there is one, the
    /// spin sign times the rotor inertia.
    mixer: [[Wide<T, L>; 4]; 4],
    speed_min: [Wide<T, L>; 4],
    speed_max: [Wide<T, L>; 4],
    tau: [Wide<T, L>; 4],
    lagged: [[bool; L]; 4],
    spin_inertia: [Wide<T, L>; 4],
    /// The step the lag factors below are for.
    lag_dt: Option<T>,
    /// `exp(-(dt/2) / tau)` and `exp(-dt / tau)` per rotor.
    lag_middle: [Wide<T, L>; 4],
    lag_end: [Wide<T, L>; 4],
    /// The disturbance is finite.
    dist_ok: [bool; L],
    /// At the stage points `s = 0, dt/2, dt`: thrust, torque, momentum.
    thrust: [Wide<T, L>; 3],
    torque: [V3<T, L>; 3],
    momentum: [Wide<T, L>; 3],
    /// The lanes' states (`RigidState::to_vector`'s coordinates) and
    /// rotor speeds.
    pub(super) x: [Wide<T, L>; 13],
    pub(super) speeds: [Wide<T, L>; 4],
}

impl<T: Real, const L: usize> Pack<T, L> {
    pub(super) fn idle() -> Self {
        let z = Wide::splat(T::zero());
        let one = Wide::splat(T::one());
        let eye = [[one, z, z], [z, one, z], [z, z, one]];
        let mut x = [z; 13];
        x[6] = one;
        Self {
            mass: one,
            gravity: z,
            inertia: eye,
            inertia_inv: eye,
            rotor_drag: [[z; 3]; 3],
            rotor_on: [false; L],
            parasitic: z,
            parasitic_on: [false; L],
            quadratic: [z; 3],
            quadratic_on: [false; L],
            wind: [z; 3],
            force: [z; 3],
            torque_ext: [z; 3],
            mixer: [[z; 4]; 4],
            speed_min: [z; 4],
            speed_max: [z; 4],
            tau: [one; 4],
            lagged: [[false; L]; 4],
            spin_inertia: [z; 4],
            lag_dt: None,
            lag_middle: [z; 4],
            lag_end: [z; 4],
            dist_ok: [false; L],
            thrust: [z; 3],
            torque: [[z; 3]; 3],
            momentum: [z; 3],
            x,
            speeds: [z; 4],
        }
    }

    /// Lane `l`'s airframe and disturbance.
    pub(super) fn set_body(&mut self, l: usize, p: &Params<T>, dist: &Disturbance<T>) {
        let z = T::zero();
        self.mass.0[l] = p.mass();
        self.gravity.0[l] = p.gravity();
        let aero = p.aero();
        let a = aero.rotor_drag_matrix();
        let (i, i_inv) = (p.inertia().as_slice(), p.inertia_inv().as_slice());
        for (col, ((mi, mv), ma)) in self
            .inertia
            .iter_mut()
            .zip(self.inertia_inv.iter_mut())
            .zip(self.rotor_drag.iter_mut())
            .enumerate()
        {
            for row in 0..3 {
                mi[row].0[l] = i[3 * col + row];
                mv[row].0[l] = i_inv[3 * col + row];
                ma[row].0[l] = a[(row, col)];
            }
        }
        // The conditions of `drag_force`, which skips a term whose
        // coefficients are zero.
        self.rotor_on[l] = aero.c_a != z || aero.c_b != z || aero.c_dx != z || aero.c_dy != z;
        let gain = aero.parasitic_gain();
        self.parasitic.0[l] = gain;
        self.parasitic_on[l] = gain != z;
        self.quadratic_on[l] = aero.quadratic.iter().any(|&k| k != z);
        for k in 0..3 {
            self.quadratic[k].0[l] = aero.quadratic[k];
            self.wind[k].0[l] = dist.wind[k];
            self.force[k].0[l] = dist.force[k];
            self.torque_ext[k].0[l] = dist.torque[k];
        }
        let e = p.mixer().effectiveness().as_slice();
        for (i, r) in p.rotors().iter().enumerate() {
            for row in 0..4 {
                self.mixer[i][row].0[l] = e[4 * i + row];
            }
            self.speed_min[i].0[l] = r.speed_min;
            self.speed_max[i].0[l] = r.speed_max;
            self.lagged[i][l] = r.time_constant.is_some();
            self.tau[i].0[l] = r.time_constant.unwrap_or(T::one());
            // `Rotor::momentum`'s first product.
            self.spin_inertia[i].0[l] = r.spin.sign::<T>() * r.inertia;
        }
        self.dist_ok[l] = dist.is_finite();
        // The lag factors again at the next step.
        self.lag_dt = None;
    }

    /// Lane `l` without drag terms (its other numbers are not read).
    pub(super) fn clear_body(&mut self, l: usize) {
        self.rotor_on[l] = false;
        self.parasitic_on[l] = false;
        self.quadratic_on[l] = false;
    }

    /// Lane `l`'s forcing at the stage points.
    #[inline(always)]
    pub(super) fn set_forcing(&mut self, l: usize, points: &[Forcing<T>; 3]) {
        for (s, f) in points.iter().enumerate() {
            self.thrust[s].0[l] = f.wrench.thrust;
            self.momentum[s].0[l] = f.momentum;
            for k in 0..3 {
                self.torque[s][k].0[l] = f.wrench.torque[k];
            }
        }
    }

    /// `lag_points` of the `present` lanes (`all_present` when every lane
    /// is; their states set by
    /// [`Pack::set_state`]), in lanes: the checks (where a lane passes
    /// them by a margin), the clamp, the exact motor lag at the stage
    /// points and the forcing there ([`Forcing::of_speeds`]: the mixer's
    /// wrench of the signed squared speeds, nalgebra's `gemv` order, and
    /// the rotors' momentum), operation for operation. Sets the forcing
    /// of the lanes it returns `true` for, with their end speeds; the
    /// others are for `lag_points`.
    // Lane by lane over several arrays at once: indices read best.
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    pub(super) fn lag(
        &mut self,
        command: &[Wide<T, L>; 4],
        present: &[bool; L],
        all_present: bool,
        dt: T,
    ) -> ([bool; L], [Wide<T, L>; 4]) {
        let z = T::zero();
        let zero = Wide::splat(z);
        let mut end = [zero; 4];
        // `check_dt`.
        if !(dt.is_finite() && dt > z) {
            return ([false; L], end);
        }
        let half = dt * c::<T>(0.5);
        if self.lag_dt != Some(dt) {
            for i in 0..4 {
                for l in 0..L {
                    let tau = self.tau[i].0[l];
                    self.lag_middle[i].0[l] = (-half / tau).exp();
                    self.lag_end[i].0[l] = (-dt / tau).exp();
                }
            }
            self.lag_dt = Some(dt);
        }
        let speeds = self.speeds;
        // `check_speeds` twice and `RigidState::validate`: `x * 0` is
        // zero for finite `x` only; the quaternion's squared norm, summed
        // in any order, within its bounds by 16 roundings (a lane nearer
        // them takes the scalar check).
        let mut rotors = [zero; 4];
        for ((r, s), c) in rotors.iter_mut().zip(&speeds).zip(command) {
            *r = *s * zero + *c * zero;
        }
        let probe = zero_probe(&self.x) + ((rotors[0] + rotors[1]) + (rotors[2] + rotors[3]));
        let (w, i, j, k) = (self.x[6], self.x[7], self.x[8], self.x[9]);
        let n2 = (i * i + k * k) + (j * j + w * w);
        let d = T::default_epsilon().sqrt();
        let margin = c::<T>(16.0) * T::default_epsilon();
        let (lo, hi) = (T::one() - d, T::one() + d);
        let (lo2, hi2) = (lo * lo * (T::one() + margin), hi * hi * (T::one() - margin));
        let mut ok = [false; L];
        for l in 0..L {
            let n = n2.0[l];
            ok[l] = present[l] & self.dist_ok[l] & (probe.0[l] == z) & (n >= lo2) & (n <= hi2);
        }
        // Asked once for the forcing's blends below.
        let all_ok = all_on(&ok);
        let mut start = [zero; 4];
        let mut middle = [zero; 4];
        let mut changing = [false; L];
        // Every lane present (`all_present`, the usual case): the clamp
        // without a branch per lane.
        for r in 0..4 {
            let mut cmd = command[r];
            let (lo, hi) = (&self.speed_min[r].0, &self.speed_max[r].0);
            // `clamp(lo, hi)` written out (its result for `lo <= hi`, as
            // `Params` checks the speed limits), which vectorizes.
            let clamp = |x: T, lo: T, hi: T| {
                if x < lo {
                    lo
                } else if x > hi {
                    hi
                } else {
                    x
                }
            };
            if all_present {
                for l in 0..L {
                    cmd.0[l] = clamp(cmd.0[l], lo[l], hi[l]);
                }
            } else {
                for l in 0..L {
                    if present[l] {
                        cmd.0[l] = clamp(cmd.0[l], lo[l], hi[l]);
                    }
                }
            }
            let gap = speeds[r] - cmd;
            let lagged = &self.lagged[r];
            // Every lane's rotor lagged (the usual case): no blends.
            let all_lagged = all_on(lagged);
            let lag = |v: Wide<T, L>| match all_lagged {
                true => v,
                false => v.select(lagged, cmd),
            };
            start[r] = lag(cmd + gap);
            middle[r] = lag(cmd + gap * self.lag_middle[r]);
            end[r] = lag(cmd + gap * self.lag_end[r]);
            for l in 0..L {
                changing[l] |= lagged[l] & (gap.0[l] != z);
            }
        }
        let any_changing = (0..L).fold(false, |a, l| a | (ok[l] & changing[l]));
        // `Forcing::of_speeds` at the three points (one when no lane's
        // speeds change: the points then share their speeds).
        let mut forcing_ok = [true; L];
        for (s, w) in [start, middle, end].iter().enumerate() {
            if s > 0 && !any_changing {
                self.thrust[s] = self.thrust[0];
                self.torque[s] = self.torque[0];
                self.momentum[s] = self.momentum[0];
                continue;
            }
            let sq = w.map(|w| w.map(crate::scalar::signed_square));
            let e = &self.mixer;
            let mut y = [
                e[0][0] * sq[0],
                e[0][1] * sq[0],
                e[0][2] * sq[0],
                e[0][3] * sq[0],
            ];
            for (col, x) in e.iter().zip(&sq).skip(1) {
                for (yi, a) in y.iter_mut().zip(col) {
                    *yi = *a * *x + *yi;
                }
            }
            let m = &self.spin_inertia;
            let momentum = m[0] * w[0] + m[1] * w[1] + m[2] * w[2] + m[3] * w[3];
            // `check_wrench`.
            let mut probe = momentum * zero;
            for v in &y {
                probe = probe + *v * zero;
            }
            for (f, p) in forcing_ok.iter_mut().zip(probe.0) {
                *f &= p == z;
            }
            if all_ok {
                self.thrust[s] = y[0];
                self.torque[s] = [y[1], y[2], y[3]];
                self.momentum[s] = momentum;
            } else {
                self.thrust[s] = y[0].select(&ok, self.thrust[s]);
                self.torque[s] = [
                    y[1].select(&ok, self.torque[s][0]),
                    y[2].select(&ok, self.torque[s][1]),
                    y[3].select(&ok, self.torque[s][2]),
                ];
                self.momentum[s] = momentum.select(&ok, self.momentum[s]);
            }
        }
        for (o, f) in ok.iter_mut().zip(forcing_ok) {
            *o &= f;
        }
        (ok, end)
    }

    /// Lane `l`'s state.
    #[inline(always)]
    pub(super) fn set_state(&mut self, l: usize, state: &RigidState<T>) {
        let q = state.attitude.quaternion();
        let coords = [
            state.position.x,
            state.position.y,
            state.position.z,
            state.velocity.x,
            state.velocity.y,
            state.velocity.z,
            q.w,
            q.i,
            q.j,
            q.k,
            state.rates.x,
            state.rates.y,
            state.rates.z,
        ];
        for (xk, v) in self.x.iter_mut().zip(coords) {
            xk.0[l] = v;
        }
    }

    /// [`crate::rk4`] from `t = 0` over the lanes, as `lagged_step` calls
    /// it, and whether every stage and the result are finite in each lane.
    #[inline(always)]
    pub(super) fn rk4(&self, h: T) -> ([Wide<T, L>; 13], [bool; L]) {
        // `lagged_step`'s choice of forcing by stage time.
        let point = |s: T| {
            if s == T::zero() {
                0
            } else if s < h {
                1
            } else {
                2
            }
        };
        let t = T::zero();
        let half = h * c::<T>(0.5);
        let x = &self.x;
        // Which lanes have each drag term, asked once for the four stages.
        let drag = [
            Drag::of(&self.rotor_on),
            Drag::of(&self.parasitic_on),
            Drag::of(&self.quadratic_on),
        ];
        // `inf * 0` and `NaN * 0` are NaN: one sum per lane says whether
        // any stage coordinate was not finite.
        let mut probe = Wide::splat(T::zero());
        // Loops, not `core::array::from_fn`: its closures stayed calls
        // compiled for the baseline inside a caller's AVX2 build (9% of the
        // gym's time in the profile).
        let axpy = |x: &[Wide<T, L>; 13], k: &[Wide<T, L>; 13], a: T| {
            let mut y = *x;
            for (yi, ki) in y.iter_mut().zip(k) {
                *yi = *yi + *ki * Wide::splat(a);
            }
            y
        };
        // `(k1 + (k2 + k3) * 2 + k4) * h/6` summed in that order as the
        // stages finish, so that only the partial sum and the next stage's
        // point stay live (fewer 13-coordinate arrays spilled to the stack).
        let k1 = self.stage(x, point(t), &drag, &mut probe);
        let y = axpy(x, &k1, half);
        let k2 = self.stage(&y, point(t + half), &drag, &mut probe);
        let y = axpy(x, &k2, half);
        let k3 = self.stage(&y, point(t + half), &drag, &mut probe);
        let y = axpy(x, &k3, h);
        let two = Wide::splat(c::<T>(2.0));
        let mut sum = k1;
        for ((si, k2i), k3i) in sum.iter_mut().zip(&k2).zip(&k3) {
            *si = *si + (*k2i + *k3i) * two;
        }
        let k4 = self.stage(&y, point(t + h), &drag, &mut probe);
        let h6 = Wide::splat(h / c(6.0));
        let mut out = *x;
        for ((o, si), k4i) in out.iter_mut().zip(&sum).zip(&k4) {
            *o = *o + (*si + *k4i) * h6;
        }
        probe = probe + zero_probe(&out);
        let mut finite = [false; L];
        for (f, p) in finite.iter_mut().zip(probe.0) {
            *f = p == T::zero();
        }
        (out, finite)
    }

    /// [`Pack::rate`] at `x`, adding `x * 0` to `probe`.
    #[inline(always)]
    fn stage(
        &self,
        x: &[Wide<T, L>; 13],
        p: usize,
        drag: &[Drag; 3],
        probe: &mut Wide<T, L>,
    ) -> [Wide<T, L>; 13] {
        *probe = *probe + zero_probe(x);
        self.rate(x, p, drag)
    }

    /// The SO(3) right-hand side (`rigid::eval`, `dynamics::accelerations`
    /// and [`crate::drag_force`], operation for operation: a change there
    /// needs its twin here, or the bit-for-bit test fails) at stage point
    /// `p`.
    #[inline(always)]
    fn rate(&self, x: &[Wide<T, L>; 13], p: usize, drag: &[Drag; 3]) -> [Wide<T, L>; 13] {
        let zero = Wide::splat(T::zero());
        let v = [x[3], x[4], x[5]];
        let om = [x[10], x[11], x[12]];
        let (qw, u) = (x[6], [x[7], x[8], x[9]]);
        // `UnitQuaternion::new_normalize`: the norm of the coordinates
        // `[i, j, k, w]` as nalgebra's 4-vector dot product sums them.
        let n2 = zero + ((u[0] * u[0] + u[2] * u[2]) + (u[1] * u[1] + qw * qw));
        let n = n2.map(|v| v.sqrt());
        let (i, j, k, w) = (u[0] / n, u[1] / n, u[2] / n, qw / n);
        // `to_rotation_matrix`.
        let two = Wide::splat(c::<T>(2.0));
        let (ww, ii, jj, kk) = (w * w, i * i, j * j, k * k);
        let (ij, wk, wj) = (i * j * two, w * k * two, w * j * two);
        let (ik, jk, wi) = (i * k * two, j * k * two, w * i * two);
        let r: M3<T, L> = [
            [ww + ii - jj - kk, wk + ij, ik - wj],
            [ij - wk, ww - ii + jj - kk, wi + jk],
            [wj + ik, jk - wi, ww - ii - jj + kk],
        ];
        // `accelerations`.
        let t = self.thrust[p];
        let va = [
            v[0] - self.wind[0],
            v[1] - self.wind[1],
            v[2] - self.wind[2],
        ];
        let mut f = [zero; 3];
        // A term's new force where its lanes are on (all of them: no
        // blend).
        let keep = |new: Wide<T, L>, old: Wide<T, L>, on: &[bool; L], d: Drag| match d {
            Drag::All => new,
            _ => new.select(on, old),
        };
        if drag[0] != Drag::None {
            let y = mat_vec(&r, &mat_vec(&self.rotor_drag, &tr_mat_vec(&r, &va)));
            for kk in 0..3 {
                f[kk] = keep(f[kk] - y[kk] * t, f[kk], &self.rotor_on, drag[0]);
            }
        }
        if drag[1] != Drag::None {
            let nv = (zero + ((va[0] * va[0] + va[1] * va[1]) + va[2] * va[2])).map(|v| v.sqrt());
            let g = self.parasitic * nv;
            for kk in 0..3 {
                f[kk] = keep(f[kk] - va[kk] * g, f[kk], &self.parasitic_on, drag[1]);
            }
        }
        if drag[2] != Drag::None {
            for kk in 0..3 {
                let q = self.quadratic[kk] * va[kk] * va[kk].map(|v| v.abs());
                f[kk] = keep(f[kk] - q, f[kk], &self.quadratic_on, drag[2]);
            }
        }
        let mut acc = [zero; 3];
        for kk in 0..3 {
            let force = r[2][kk] * t + f[kk] + self.force[kk];
            acc[kk] = force / self.mass;
        }
        acc[2] = acc[2] - self.gravity;
        let io = mat_vec(&self.inertia, &om);
        let l = [io[0] + zero, io[1] + zero, io[2] + self.momentum[p]];
        let gyro = cross(&om, &l);
        let tq = &self.torque[p];
        let net = [
            tq[0] + self.torque_ext[0] - gyro[0],
            tq[1] + self.torque_ext[1] - gyro[1],
            tq[2] + self.torque_ext[2] - gyro[2],
        ];
        let om_dot = mat_vec(&self.inertia_inv, &net);
        // The quaternion's rate from the raw (unnormalized) coordinates.
        let half = Wide::splat(c::<T>(0.5));
        let w_dot = -((u[0] * om[0] + u[1] * om[1]) + u[2] * om[2]) * half;
        let uc = cross(&u, &om);
        [
            v[0],
            v[1],
            v[2],
            acc[0],
            acc[1],
            acc[2],
            w_dot,
            (om[0] * qw + uc[0]) * half,
            (om[1] * qw + uc[1]) * half,
            (om[2] * qw + uc[2]) * half,
            om_dot[0],
            om_dot[1],
            om_dot[2],
        ]
    }
}
