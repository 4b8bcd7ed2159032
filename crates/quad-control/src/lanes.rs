//! The body-rate loop ([`RateLoop`]) and the allocator ([`Allocator`]) of
//! `L` vehicles at once, bit for bit the scalar ones of each.
//!
//! A vectorized environment closes every vehicle's rates at the plant
//! rate: per vehicle a few dozen operations, each behind a call and a
//! copy of its inputs and results. Here they run on structure-of-arrays
//! lanes ([`Wide`], one vehicle per lane, as quad-model's batched plant
//! step [`quad_model::PlantLanes`]): the operations of
//! [`RateLoop::torque_along`] (with [`crate::pid::Pid3::output_along`]),
//! of [`Allocator::allocate`]'s exact inverse and of
//! [`RateLoop::integrate`], in the same order on the same operands, lane
//! by lane. IEEE 754 rounds each lane as the scalar operation, and Rust
//! does not contract `a * b + c`, so every lane gets the scalar code's
//! bits (`tests/integration/lanes.rs` checks it on random inputs). A lane
//! whose demand leaves the speed box, or whose wrench is not finite, is
//! allocated by the scalar [`Allocator::allocate`] itself (the
//! desaturation of the module [`crate::allocation`] branches per
//! vehicle), so its result and error are the scalar ones too.
//!
//! A change to the scalar rate loop, PID or allocator needs its twin here,
//! or the bit-for-bit test fails.
//!
//! ```
//! use nalgebra::Vector3;
//! use quad_control::allocation::Allocator;
//! use quad_control::lanes::{AllocationLanes, AllocatorLanes, RateLoopLanes};
//! use quad_control::pid_cascade::PidCascadeGains;
//! use quad_control::rate_loop::RateLoop;
//! use quad_model::lanes::Wide;
//! use quad_model::{Params, Wrench};
//!
//! let p = Params::<f64>::belkheiri2012();
//! let mut rl = RateLoop::new(p.inertia(), &PidCascadeGains::px4().rate)?;
//! let alloc = Allocator::new(&p);
//! let (mut rls, mut als) = (RateLoopLanes::<f64, 2>::new(), AllocatorLanes::<f64, 2>::new());
//! for l in 0..2 {
//!     rls.load(l, &rl);
//!     als.load(l, &alloc);
//! }
//! let (sp, w) = (Vector3::new(0.1, 0.0, 0.0), Vector3::new(0.0, 0.05, 0.0));
//! let lanes = |v: Vector3<f64>| [0, 1, 2].map(|k| Wide::splat(v[k]));
//! let m = rls.torque_along(&lanes(sp), &lanes(Vector3::zeros()), &lanes(w), &lanes(Vector3::zeros()), 1e-3);
//! let thrust = Wide::splat(9.81);
//! let mut out = AllocationLanes::new();
//! let errors = als.allocate(&thrust, &m, &[true; 2], &mut out);
//! assert!(errors.iter().all(Result::is_ok));
//! // Lane 0 is the scalar loop and allocator, to the bit.
//! let m0 = rl.torque(&sp, &w, &Vector3::zeros(), 1e-3);
//! let a0 = alloc.allocate(&Wrench { thrust: 9.81, torque: m0 })?;
//! assert_eq!(out.lane(0), a0);
//! # Ok::<(), quad_control::ControlError>(())
//! ```

use crate::allocation::{Allocation, Allocator, Limits};
use crate::error::ControlError;
use crate::pid::time_constant;
use crate::rate_loop::RateLoop;
use nalgebra::{Matrix4, Vector3, Vector4};
use quad_model::lanes::{cross, mat_vec, Wide, M3, V3};
use quad_model::scalar::{c, sqrt, Real};
use quad_model::Wrench;

/// A 4-vector of lanes (rotors, or a wrench `[T, tau_x, tau_y, tau_z]`).
pub type V4<T, const L: usize> = [Wide<T, L>; 4];

/// Lane `l` of a vector of lanes.
#[inline(always)]
fn get<T: Real, const N: usize, const L: usize>(v: &[Wide<T, L>; N], l: usize) -> [T; N] {
    let mut o = [T::zero(); N];
    for (o, w) in o.iter_mut().zip(v) {
        *o = w.0[l];
    }
    o
}

/// Sets lane `l` of a vector of lanes to `x`.
#[inline(always)]
fn set<T: Real, const N: usize, const L: usize>(v: &mut [Wide<T, L>; N], l: usize, x: &[T]) {
    for (w, &x) in v.iter_mut().zip(x) {
        w.0[l] = x;
    }
}

/// `L` vehicles' [`RateLoop`]s: gains, inertia and PID memory in lanes.
/// [`RateLoopLanes::load`] a loop into a lane, step the lanes, and
/// [`RateLoopLanes::store`] the memory back.
#[derive(Clone, Copy, Debug)]
pub struct RateLoopLanes<T, const L: usize> {
    kp: V3<T, L>,
    ki: V3<T, L>,
    kd: V3<T, L>,
    integral_limit: V3<T, L>,
    /// The derivative filter's time constant, s.
    tau: Wide<T, L>,
    inertia: M3<T, L>,
    integral: V3<T, L>,
    derivative: V3<T, L>,
    previous: V3<T, L>,
    has_previous: [bool; L],
}

impl<T: Real, const L: usize> Default for RateLoopLanes<T, L> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const L: usize> RateLoopLanes<T, L> {
    /// Lanes of zeros (load a loop into each lane used).
    pub fn new() -> Self {
        let z = [Wide::splat(T::zero()); 3];
        Self {
            kp: z,
            ki: z,
            kd: z,
            integral_limit: z,
            tau: Wide::splat(T::one()),
            inertia: [z; 3],
            integral: z,
            derivative: z,
            previous: z,
            has_previous: [false; L],
        }
    }

    /// Lane `l` holds `rl` (its gains, inertia and memory) from now on; a
    /// lane `l >= L` does not exist and is left alone.
    pub fn load(&mut self, l: usize, rl: &RateLoop<T>) {
        if l >= L {
            return;
        }
        let g = &rl.gains;
        set(&mut self.kp, l, g.kp.as_slice());
        set(&mut self.ki, l, g.ki.as_slice());
        set(&mut self.kd, l, g.kd.as_slice());
        set(&mut self.integral_limit, l, g.integral_limit.as_slice());
        self.tau.0[l] = time_constant(g.derivative_cutoff);
        let j = rl.inertia.as_slice();
        for (col, m) in self.inertia.iter_mut().enumerate() {
            set(m, l, &j[3 * col..3 * col + 3]);
        }
        let p = &rl.pid;
        set(&mut self.integral, l, p.integral.as_slice());
        set(&mut self.derivative, l, p.derivative.as_slice());
        self.has_previous[l] = p.previous.is_some();
        set(
            &mut self.previous,
            l,
            p.previous.unwrap_or_else(Vector3::zeros).as_slice(),
        );
    }

    /// Writes lane `l`'s memory (integral, filtered derivative, last
    /// measurement) into `rl`, which must be the loop loaded there; a lane
    /// `l >= L` leaves `rl` alone.
    pub fn store(&self, l: usize, rl: &mut RateLoop<T>) {
        if l >= L {
            return;
        }
        let p = &mut rl.pid;
        p.integral = Vector3::from(get(&self.integral, l));
        p.derivative = Vector3::from(get(&self.derivative, l));
        p.previous = self.has_previous[l].then(|| Vector3::from(get(&self.previous, l)));
    }

    /// [`RateLoop::torque_along`] of every lane: the torque `J alpha + W x
    /// J W` for the rate set points `rate_sp` moving at `rate_sp_dot`, the
    /// measured rates `rates` and the feed-forward `alpha_ff`; updates
    /// each lane's filtered derivative (step `dt`, s).
    #[inline(always)]
    pub fn torque_along(
        &mut self,
        rate_sp: &V3<T, L>,
        rate_sp_dot: &V3<T, L>,
        rates: &V3<T, L>,
        alpha_ff: &V3<T, L>,
        dt: T,
    ) -> V3<T, L> {
        // `Pid3::output_along`: lanes without a previous measurement keep
        // their derivative and see a zero error rate.
        let dtw = Wide::splat(dt);
        let gain = dtw / (dtw + self.tau);
        let zero = Wide::splat(T::zero());
        let mut alpha = [zero; 3];
        for k in 0..3 {
            let raw = (rates[k] - self.previous[k]) / dtw;
            let d = self.derivative[k] + (raw - self.derivative[k]) * gain;
            self.derivative[k] = d.select(&self.has_previous, self.derivative[k]);
            let error_rate = (self.derivative[k] - rate_sp_dot[k]).select(&self.has_previous, zero);
            alpha[k] = alpha_ff[k] + self.kp[k] * (rate_sp[k] - rates[k]) + self.integral[k]
                - self.kd[k] * error_rate;
        }
        self.previous = *rates;
        self.has_previous = [true; L];
        let ja = mat_vec(&self.inertia, &alpha);
        let gyro = cross(rates, &mat_vec(&self.inertia, rates));
        [ja[0] + gyro[0], ja[1] + gyro[1], ja[2] + gyro[2]]
    }

    /// [`RateLoop::integrate`] of the lanes in `live`: integrates each
    /// rate error over `dt` except on the axes whose `demanded` torque the
    /// allocation `alloc` fell short of in the direction the error pushes
    /// ([`crate::rate_loop::torque_shortfall`]).
    // Lane by lane over several arrays at once: indices read best.
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    pub fn integrate(
        &mut self,
        rate_sp: &V3<T, L>,
        rates: &V3<T, L>,
        demanded: &V3<T, L>,
        alloc: &AllocationLanes<T, L>,
        live: &[bool; L],
        dt: T,
    ) {
        let tol = c::<T>(1e-9);
        let (one, zero) = (T::one(), T::zero());
        let mut roll_pitch = [false; L];
        let mut yaw = [false; L];
        for (l, lim) in alloc.limits.iter().enumerate() {
            roll_pitch[l] = lim.roll_pitch_scaled | lim.clipped;
            yaw[l] = lim.yaw_scaled | lim.clipped;
        }
        let dtw = Wide::splat(dt);
        for k in 0..3 {
            // `pid::shortfall`, then `torque_shortfall`'s cut per axis.
            let d = demanded[k] - alloc.achieved[k + 1];
            let cut = d.map(|d| {
                if d > tol {
                    one
                } else if d < -tol {
                    -one
                } else {
                    zero
                }
            });
            let cut = cut.select(if k < 2 { &roll_pitch } else { &yaw }, Wide::splat(zero));
            // `Pid3::integrate`.
            let e = rate_sp[k] - rates[k];
            let winding = cut * e;
            let next = self.integral[k] + self.ki[k] * e * dtw;
            let lim = self.integral_limit[k];
            // `clamp(-lim, lim)` on every lane, kept where live and not
            // winding up: a blend, not a branch and a store per lane.
            // Written out (`clamp`'s result for a limit `>= 0`, as the
            // gains are validated), so that a lane not in use cannot panic.
            let mut on = [false; L];
            for l in 0..L {
                on[l] = live[l] & !(winding.0[l] > zero);
            }
            let clamped = next.zip(lim, |n, lim| {
                if n < -lim {
                    -lim
                } else if n > lim {
                    lim
                } else {
                    n
                }
            });
            self.integral[k] = clamped.select(&on, self.integral[k]);
        }
    }
}

/// `L` vehicles' [`Allocator`]s in lanes.
#[derive(Clone, Copy, Debug)]
pub struct AllocatorLanes<T, const L: usize> {
    /// Column-major, `e[col][row]`.
    e: [V4<T, L>; 4],
    e_inv: [V4<T, L>; 4],
    lo: V4<T, L>,
    hi: V4<T, L>,
    w_min: V4<T, L>,
    w_max: V4<T, L>,
}

impl<T: Real, const L: usize> Default for AllocatorLanes<T, L> {
    fn default() -> Self {
        Self::new()
    }
}

/// What [`AllocatorLanes::allocate`] gives per lane: [`Allocation`]'s
/// numbers in lanes ([`AllocationLanes::lane`] gives one lane's).
#[derive(Clone, Copy, Debug)]
pub struct AllocationLanes<T, const L: usize> {
    /// Rotor speeds inside their limits, rad/s.
    pub rotor_speeds: V4<T, L>,
    /// The wrench those speeds produce, `[T, tau_x, tau_y, tau_z]`.
    pub achieved: V4<T, L>,
    /// Fraction of the demanded roll/pitch torque delivered.
    pub roll_pitch_scale: Wide<T, L>,
    /// Fraction of the demanded yaw torque delivered.
    pub yaw_scale: Wide<T, L>,
    /// Which limits each lane hit.
    pub limits: [Limits; L],
}

impl<T: Real, const L: usize> Default for AllocationLanes<T, L> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const L: usize> AllocationLanes<T, L> {
    /// Zeros.
    pub fn new() -> Self {
        let z = [Wide::splat(T::zero()); 4];
        Self {
            rotor_speeds: z,
            achieved: z,
            roll_pitch_scale: Wide::splat(T::zero()),
            yaw_scale: Wide::splat(T::zero()),
            limits: [Limits::default(); L],
        }
    }

    /// Lane `l`'s allocation (`l < L`).
    pub fn lane(&self, l: usize) -> Allocation<T> {
        let a = get(&self.achieved, l);
        Allocation {
            rotor_speeds: Vector4::from(get(&self.rotor_speeds, l)),
            achieved: Wrench::new(a[0], a[1], a[2], a[3]),
            roll_pitch_scale: self.roll_pitch_scale.0[l],
            yaw_scale: self.yaw_scale.0[l],
            limits: self.limits[l],
        }
    }

    fn set_lane(&mut self, l: usize, a: &Allocation<T>) {
        set(&mut self.rotor_speeds, l, a.rotor_speeds.as_slice());
        let w = &a.achieved;
        set(
            &mut self.achieved,
            l,
            &[w.thrust, w.torque.x, w.torque.y, w.torque.z],
        );
        self.roll_pitch_scale.0[l] = a.roll_pitch_scale;
        self.yaw_scale.0[l] = a.yaw_scale;
        self.limits[l] = a.limits;
    }
}

impl<T: Real, const L: usize> AllocatorLanes<T, L> {
    /// Lanes of zeros (load an allocator into each lane used).
    pub fn new() -> Self {
        let z = [Wide::splat(T::zero()); 4];
        Self {
            e: [z; 4],
            e_inv: [z; 4],
            lo: z,
            hi: z,
            w_min: z,
            w_max: z,
        }
    }

    /// Lane `l` holds `a` from now on; a lane `l >= L` does not exist and
    /// is left alone.
    pub fn load(&mut self, l: usize, a: &Allocator<T>) {
        if l >= L {
            return;
        }
        let (e, e_inv) = (a.e.as_slice(), a.e_inv.as_slice());
        for col in 0..4 {
            set(&mut self.e[col], l, &e[4 * col..4 * col + 4]);
            set(&mut self.e_inv[col], l, &e_inv[4 * col..4 * col + 4]);
        }
        set(&mut self.lo, l, a.lo.as_slice());
        set(&mut self.hi, l, a.hi.as_slice());
        set(&mut self.w_min, l, a.w_min.as_slice());
        set(&mut self.w_max, l, a.w_max.as_slice());
    }

    /// Lane `l`'s allocator.
    fn scalar(&self, l: usize) -> Allocator<T> {
        let m = |m: &[V4<T, L>; 4]| Matrix4::from_fn(|r, col| m[col][r].0[l]);
        let v = |v: &V4<T, L>| Vector4::from(get(v, l));
        Allocator {
            e: m(&self.e),
            e_inv: m(&self.e_inv),
            lo: v(&self.lo),
            hi: v(&self.hi),
            w_min: v(&self.w_min),
            w_max: v(&self.w_max),
        }
    }

    /// [`Allocator::allocate`] of the wrench `(thrust, torque)` of each
    /// lane in `live` into `out` (the other lanes' numbers are left as
    /// they are, and their result is `Ok`).
    ///
    /// # Errors
    /// Per lane, [`Allocator::allocate`]'s: [`ControlError::NonFinite`]
    /// for a wrench with NaN or infinity (that lane's numbers in `out` are
    /// then left as they are).
    // Lane by lane over several arrays at once: indices read best.
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    pub fn allocate(
        &self,
        thrust: &Wide<T, L>,
        torque: &V3<T, L>,
        live: &[bool; L],
        out: &mut AllocationLanes<T, L>,
    ) -> [Result<(), ControlError>; L] {
        // The exact inverse, `u = ct T + r + y` (see `Allocator::allocate`).
        let m = &self.e_inv;
        let (th, tx, ty, tz) = (*thrust, torque[0], torque[1], torque[2]);
        let mut u = [Wide::splat(T::zero()); 4];
        for (i, u) in u.iter_mut().enumerate() {
            let r = m[1][i] * tx + m[2][i] * ty;
            let y = m[3][i] * tz;
            *u = m[0][i] * th + r + y;
        }
        // `finish(u, 1, 1, no limits)` on every lane, kept where the
        // demand was inside the box.
        let z = T::zero();
        let tol = c::<T>(1e-9);
        let mut w = [Wide::splat(z); 4];
        for i in 0..4 {
            let (lo, hi) = (self.w_min[i], self.w_max[i]);
            let v = u[i].map(|u| sqrt(if u > z { u } else { z }));
            // `if v < lo { lo } else if v > hi { hi } else { v }` as two
            // selects, which vectorize.
            let below_hi = v.zip(hi, |v, hi| if v > hi { hi } else { v });
            for l in 0..L {
                w[i].0[l] = if v.0[l] < lo.0[l] {
                    lo.0[l]
                } else {
                    below_hi.0[l]
                };
            }
        }
        let w2 = [w[0] * w[0], w[1] * w[1], w[2] * w[2], w[3] * w[3]];
        let e = &self.e;
        let mut a = [Wide::splat(z); 4];
        for (i, a) in a.iter_mut().enumerate() {
            *a = e[3][i] * w2[3] + (e[2][i] * w2[2] + (e[1][i] * w2[1] + e[0][i] * w2[0]));
        }
        // The live lanes with a finite wrench inside the box keep the
        // numbers above (worked out for all lanes at once, without a
        // branch per lane); the others take the scalar allocator.
        let mut fast = *live;
        for v in [th, tx, ty, tz] {
            for (f, x) in fast.iter_mut().zip(v.0) {
                *f &= x.is_finite();
            }
        }
        let mut low = [[false; 4]; L];
        let mut high = [[false; 4]; L];
        for i in 0..4 {
            let (lo, hi) = (self.w_min[i], self.w_max[i]);
            let low_at = lo + Wide::splat(tol) * hi;
            let high_at = hi * Wide::splat(T::one() - tol);
            for l in 0..L {
                let ul = u[i].0[l];
                fast[l] &= (ul >= self.lo[i].0[l]) & (ul <= self.hi[i].0[l]);
                low[l][i] = w[i].0[l] <= low_at.0[l];
                high[l][i] = w[i].0[l] >= high_at.0[l];
            }
        }
        for i in 0..4 {
            out.rotor_speeds[i] = w[i].select(&fast, out.rotor_speeds[i]);
            out.achieved[i] = a[i].select(&fast, out.achieved[i]);
        }
        let one = Wide::splat(T::one());
        out.roll_pitch_scale = one.select(&fast, out.roll_pitch_scale);
        out.yaw_scale = one.select(&fast, out.yaw_scale);
        let mut result = [Ok(()); L];
        for l in 0..L {
            if fast[l] {
                out.limits[l] = Limits {
                    low: low[l],
                    high: high[l],
                    ..Limits::default()
                };
            } else if live[l] {
                let wrench = Wrench::new(th.0[l], tx.0[l], ty.0[l], tz.0[l]);
                match self.scalar(l).allocate(&wrench) {
                    Ok(al) => out.set_lane(l, &al),
                    Err(err) => result[l] = Err(err),
                }
            }
        }
        result
    }
}
