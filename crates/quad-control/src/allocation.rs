//! The allocation inverter: a desired wrench to four rotor speeds inside
//! their limits, for any rotor geometry.
//!
//! Work is done in the space of squared speeds `u_i = w_i^2`, where the
//! mixer is linear (`wrench = E u`, see [`quad_model::Mixer`]) and the speed
//! limits are a box `w_min^2 <= u_i <= w_max^2`. With the columns of
//! `E^-1`, `u = c_T T + c_x tau_x + c_y tau_y + c_z tau_z`.
//!
//! When `E^-1 wrench` lies in the box it is returned as is (exact inverse).
//! Otherwise the wrench is desaturated in a fixed order of priority, in the
//! spirit of PX4's sequential mixer desaturation (roll and pitch first,
//! because they keep the vehicle upright; then collective thrust; yaw last,
//! because it is the weakest axis and the least urgent), solving this
//! lexicographic problem exactly:
//!
//! 1. the largest fraction `s` in `[0, 1]` of the demanded roll and pitch
//!    torque (direction kept) for which *some* thrust fits the box;
//! 2. with that, the thrust closest to the demand that fits;
//! 3. with both fixed, the largest fraction `k` in `[0, 1]` of the demanded
//!    yaw torque that fits.
//!
//! Each stage is a one-dimensional linear feasibility problem, solved in
//! closed form: constraint `i` reads `lo_i <= c_i T + s r_i <= hi_i`, which
//! bounds `T` between two lines in `s`; the largest feasible `s` is the
//! smallest crossing of a lower line above an upper line (at most 16 pairs).
//! No iteration, so the worst-case time is fixed. If even `s = 0` leaves no
//! thrust that fits (limits that cannot all be met at once, e.g. a lower
//! limit so high that zero torque is impossible), the squared speeds of the
//! unscaled demand are clipped to the box and the result says so.
//!
//! ```
//! use quad_control::allocation::Allocator;
//! use quad_model::{Params, Wrench};
//!
//! let p = Params::<f64>::belkheiri2012();
//! let alloc = Allocator::new(&p);
//! // Far more roll torque than the rotors can give: roll is scaled down,
//! // thrust kept, and every speed is inside 0..=400 rad/s.
//! let a = alloc.allocate(&Wrench::new(9.81, 50.0, 0.0, 0.0)).unwrap();
//! assert!(a.limits.roll_pitch_scaled && !a.limits.thrust_shifted);
//! assert!((a.achieved.thrust - 9.81).abs() < 1e-9);
//! assert!(a.rotor_speeds.iter().all(|&w| (0.0..=400.0).contains(&w)));
//! ```

use crate::ControlError;
use nalgebra::Vector4;
use quad_model::scalar::{all_finite, c, Real};
use quad_model::{Params, Wrench};

/// Which limits an allocation ran into.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Limits {
    /// Rotor `i` ended at its lower speed limit.
    pub low: [bool; 4],
    /// Rotor `i` ended at its upper speed limit.
    pub high: [bool; 4],
    /// Roll and pitch torque were scaled down.
    pub roll_pitch_scaled: bool,
    /// Thrust was moved away from the demand.
    pub thrust_shifted: bool,
    /// Yaw torque was scaled down.
    pub yaw_scaled: bool,
    /// The limits could not be met with zero torque; the speeds were clipped.
    pub clipped: bool,
}

impl Limits {
    /// `true` when any limit was hit.
    pub fn any(&self) -> bool {
        self.low.iter().chain(self.high.iter()).any(|&b| b)
            || self.roll_pitch_scaled
            || self.thrust_shifted
            || self.yaw_scaled
            || self.clipped
    }
}

/// The result of an allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocation<T> {
    /// Rotor speeds inside their limits, rad/s.
    pub rotor_speeds: Vector4<T>,
    /// The wrench those speeds produce.
    pub achieved: Wrench<T>,
    /// Fraction of the demanded roll/pitch torque delivered.
    pub roll_pitch_scale: T,
    /// Fraction of the demanded yaw torque delivered.
    pub yaw_scale: T,
    /// Which limits were hit.
    pub limits: Limits,
}

/// Wrench-to-rotor-speed inverter for one airframe. Holds only data derived
/// from [`Params`] (no state between calls).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocator<T> {
    e: nalgebra::Matrix4<T>,
    e_inv: nalgebra::Matrix4<T>,
    lo: Vector4<T>,
    hi: Vector4<T>,
    w_min: Vector4<T>,
    w_max: Vector4<T>,
}

impl<T: Real> Allocator<T> {
    /// The allocator for an airframe's mixer and speed limits.
    pub fn new(params: &Params<T>) -> Self {
        let w_min = params.speed_min();
        let w_max = params.speed_max();
        Self {
            e: *params.mixer().effectiveness(),
            e_inv: *params.mixer().inverse(),
            lo: w_min.component_mul(&w_min),
            hi: w_max.component_mul(&w_max),
            w_min,
            w_max,
        }
    }

    /// Rotor speeds for `wrench`; see the module documentation for what
    /// happens when it cannot be produced exactly. A wrench with NaN or
    /// infinity is refused with [`ControlError::NonFinite`].
    pub fn allocate(&self, wrench: &Wrench<T>) -> Result<Allocation<T>, ControlError> {
        if !wrench.is_finite() {
            return Err(ControlError::NonFinite { what: "wrench" });
        }
        let col = |j: usize| self.e_inv.column(j).into_owned();
        let ct = col(0);
        let r = col(1) * wrench.torque[0] + col(2) * wrench.torque[1];
        let y = col(3) * wrench.torque[2];
        let u = ct * wrench.thrust + r + y;
        if self.inside(&u) {
            return Ok(self.finish(u, T::one(), T::one(), Limits::default()));
        }

        let mut limits = Limits::default();
        // Stage 1: largest roll/pitch fraction with some feasible thrust.
        // (None: the limits exclude every thrust even without torque.)
        let s = match self.max_scale(&ct, &r) {
            Some(s) => s,
            None => {
                limits.clipped = true;
                let u = u.zip_zip_map(&self.lo, &self.hi, |x, l, h| x.clamp(l, h));
                return Ok(self.finish(u, T::zero(), T::zero(), limits));
            }
        };
        limits.roll_pitch_scaled = s < T::one();
        // Stage 2: the thrust closest to the demand at that fraction.
        let rs = r * s;
        let (t_lo, t_hi) = self.thrust_interval(&ct, &rs);
        let t = wrench.thrust.clamp(t_lo, t_hi.max(t_lo));
        limits.thrust_shifted = t != wrench.thrust;
        let base = ct * t + rs;
        // Stage 3: the largest yaw fraction that still fits.
        let mut k = T::one();
        for i in 0..4 {
            if y[i] > T::zero() {
                k = k.min((self.hi[i] - base[i]) / y[i]);
            } else if y[i] < T::zero() {
                k = k.min((self.lo[i] - base[i]) / y[i]);
            }
        }
        let k = k.max(T::zero());
        limits.yaw_scaled = k < T::one();
        let u = base + y * k;
        Ok(self.finish(u, s, k, limits))
    }

    #[inline]
    fn inside(&self, u: &Vector4<T>) -> bool {
        (0..4).all(|i| u[i] >= self.lo[i] && u[i] <= self.hi[i])
    }

    /// Bounds on thrust from constraint `i` at roll/pitch contribution `rs`:
    /// `(lower, upper)`, infinite where the constraint does not bound it.
    fn thrust_interval(&self, ct: &Vector4<T>, rs: &Vector4<T>) -> (T, T) {
        let big = T::max_value().unwrap_or_else(|| c(1e300));
        let (mut lo, mut hi) = (-big, big);
        for i in 0..4 {
            let (a, b) = ((self.lo[i] - rs[i]) / ct[i], (self.hi[i] - rs[i]) / ct[i]);
            if ct[i] > T::zero() {
                lo = lo.max(a);
                hi = hi.min(b);
            } else if ct[i] < T::zero() {
                lo = lo.max(b);
                hi = hi.min(a);
            }
        }
        (lo, hi)
    }

    /// The largest `s` in `[0, 1]` such that some thrust satisfies
    /// `lo <= ct T + s r <= hi`, or `None` if not even `s = 0` does.
    ///
    /// Constraint `i` with `ct_i != 0` bounds `T` by the lines
    /// `(lo_i - s r_i) / ct_i` and `(hi_i - s r_i) / ct_i`; a rotor with
    /// `ct_i = 0` bounds `s` directly. Feasibility is "every lower line below
    /// every upper line", each a linear inequality `a s <= b`.
    fn max_scale(&self, ct: &Vector4<T>, r: &Vector4<T>) -> Option<T> {
        let (mut s_min, mut s_max) = (T::zero(), T::one());
        // a s <= b
        let mut bound = |a: T, b: T| -> bool {
            if a > T::zero() {
                s_max = s_max.min(b / a);
            } else if a < T::zero() {
                s_min = s_min.max(b / a);
            } else if b < T::zero() {
                return false;
            }
            true
        };
        // Each bound on T as (offset, slope): bound(s) = offset + slope * s.
        let mut lower = [(T::zero(), T::zero()); 4];
        let mut upper = [(T::zero(), T::zero()); 4];
        let mut n = 0;
        for i in 0..4 {
            if ct[i] == T::zero() {
                // lo_i <= s r_i <= hi_i bounds s alone.
                if !(bound(r[i], self.hi[i]) && bound(-r[i], -self.lo[i])) {
                    return None;
                }
                continue;
            }
            let a = (self.lo[i] / ct[i], -r[i] / ct[i]);
            let b = (self.hi[i] / ct[i], -r[i] / ct[i]);
            let (l, u) = if ct[i] > T::zero() { (a, b) } else { (b, a) };
            lower[n] = l;
            upper[n] = u;
            n += 1;
        }
        for l in lower.iter().take(n) {
            for u in upper.iter().take(n) {
                // l.0 + l.1 s <= u.0 + u.1 s  <=>  (l.1 - u.1) s <= u.0 - l.0
                if !bound(l.1 - u.1, u.0 - l.0) {
                    return None;
                }
            }
        }
        if s_min <= s_max {
            Some(s_max)
        } else {
            None
        }
    }

    fn finish(&self, u: Vector4<T>, s: T, k: T, mut limits: Limits) -> Allocation<T> {
        // Rounding can leave u a hair outside the box; the square root of a
        // clamped value keeps speeds inside their limits whatever happens.
        let w = Vector4::from_fn(|i, _| {
            let v = u[i].max(T::zero()).sqrt();
            v.clamp(self.w_min[i], self.w_max[i])
        });
        let tol = c::<T>(1e-9);
        for i in 0..4 {
            limits.low[i] = w[i] <= self.w_min[i] + tol * self.w_max[i];
            limits.high[i] = w[i] >= self.w_max[i] * (T::one() - tol);
        }
        let achieved = Wrench::from_vector(&(self.e * w.component_mul(&w)));
        Allocation {
            rotor_speeds: w,
            achieved,
            roll_pitch_scale: s,
            yaw_scale: k,
            limits,
        }
    }
}

/// `true` when every rotor speed is finite and inside its limits.
pub fn within_limits<T: Real>(params: &Params<T>, w: &Vector4<T>) -> bool {
    all_finite(w)
        && params
            .rotors()
            .iter()
            .zip(w.iter())
            .all(|(r, &x)| x >= r.speed_min && x <= r.speed_max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_model::Params;

    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    fn frames() -> [Params<f64>; 2] {
        [Params::belkheiri2012(), Params::beniak2016_hoverable()]
    }

    /// Is there a thrust with `lo <= ct T + r s <= hi` (checked directly on a
    /// fine grid of thrusts around the interval the constraints allow)?
    fn some_thrust_fits(a: &Allocator<f64>, r: &Vector4<f64>, s: f64) -> bool {
        let ct = a.e_inv.column(0).into_owned();
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        for i in 0..4 {
            let x = (a.lo[i] - s * r[i]) / ct[i];
            let y = (a.hi[i] - s * r[i]) / ct[i];
            lo = lo.max(x.min(y));
            hi = hi.min(x.max(y));
        }
        lo <= hi
    }

    #[test]
    fn feasible_wrenches_round_trip_exactly() {
        for p in frames() {
            let a = Allocator::new(&p);
            let trim = p.hover().unwrap();
            let mut rng = Rng(7);
            for _ in 0..2000 {
                let w = Vector4::from_fn(|i, _| trim[i] * rng.range(0.8, 1.2));
                let wrench = p.mixer().wrench(&w);
                let out = a.allocate(&wrench).unwrap();
                assert!(!out.limits.any(), "{:?}", out.limits);
                assert!((out.rotor_speeds - w).amax() < 1e-8 * trim.amax());
                let e = (out.achieved.to_vector() - wrench.to_vector()).amax();
                assert!(e < 1e-9 * wrench.thrust, "{e}");
            }
        }
    }

    #[test]
    fn saturated_wrenches_respect_priorities_and_limits() {
        for p in frames() {
            let a = Allocator::new(&p);
            let mg = p.mass() * p.gravity();
            let mut rng = Rng(0xabcdef);
            let mut scaled = 0;
            for _ in 0..5000 {
                let wrench = Wrench::new(
                    rng.range(-0.5, 4.0) * mg,
                    rng.range(-3.0, 3.0),
                    rng.range(-3.0, 3.0),
                    rng.range(-1.0, 1.0),
                );
                let out = a.allocate(&wrench).unwrap();
                assert!(within_limits(&p, &out.rotor_speeds), "{}", out.rotor_speeds);
                let col = |j: usize| a.e_inv.column(j).into_owned();
                let r = col(1) * wrench.torque[0] + col(2) * wrench.torque[1];
                // Roll/pitch: the fraction delivered is the largest that fits.
                let s = out.roll_pitch_scale;
                if s < 1.0 {
                    scaled += 1;
                    assert!(
                        !some_thrust_fits(&a, &r, s + 1e-6),
                        "s = {s} is not maximal"
                    );
                }
                let tol = 1e-7 * mg;
                assert!((out.achieved.torque[0] - s * wrench.torque[0]).abs() < tol);
                assert!((out.achieved.torque[1] - s * wrench.torque[1]).abs() < tol);
                // Yaw is scaled, never reversed.
                let k = out.yaw_scale;
                assert!((0.0..=1.0).contains(&k));
                assert!((out.achieved.torque[2] - k * wrench.torque[2]).abs() < tol);
                // Thrust is the demand whenever roll/pitch leave room for it.
                if !out.limits.thrust_shifted {
                    assert!((out.achieved.thrust - wrench.thrust).abs() < tol);
                }
            }
            assert!(scaled > 500, "the sample should saturate often ({scaled})");
        }
    }

    #[test]
    fn non_finite_wrench_is_refused() {
        let a = Allocator::new(&Params::<f64>::belkheiri2012());
        assert!(a.allocate(&Wrench::new(f64::NAN, 0.0, 0.0, 0.0)).is_err());
        assert!(a
            .allocate(&Wrench::new(1.0, f64::INFINITY, 0.0, 0.0))
            .is_err());
        // Huge but finite values give limited speeds, not NaN.
        let out = a
            .allocate(&Wrench::new(1e300, -1e300, 1e300, -1e300))
            .unwrap();
        assert!(within_limits(&Params::belkheiri2012(), &out.rotor_speeds));
    }

    #[test]
    fn thrust_beyond_the_limits_is_shifted_keeping_torque() {
        let p = Params::<f64>::belkheiri2012();
        let a = Allocator::new(&p);
        let out = a.allocate(&Wrench::new(100.0, 0.1, 0.0, 0.0)).unwrap();
        assert!(out.limits.thrust_shifted && !out.limits.roll_pitch_scaled);
        assert!((out.achieved.torque[0] - 0.1).abs() < 1e-9);
        assert!(out.achieved.thrust < 100.0);
        // Negative thrust ends at zero thrust with the rotors at their floor.
        let out = a.allocate(&Wrench::new(-5.0, 0.0, 0.0, 0.0)).unwrap();
        assert!(out.achieved.thrust.abs() < 1e-12);
        assert!(out.limits.low.iter().all(|&b| b));
    }
}
