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
//! because it is the weakest axis and the least urgent). With
//! `u = c_T T + s r + k y` (`r` the roll/pitch part of the demand, `y` the
//! yaw part, `s, k` in `[0, 1]` the fractions delivered), this lexicographic
//! problem is solved exactly:
//!
//! 1. the largest `s` for which some thrust `T` and some `k` fit the box;
//! 2. with that `s`, the thrust closest to the demand for which some `k` fits;
//! 3. with both fixed, the largest `k` that fits.
//!
//! (When the whole demand fits, the answer is `s = k = 1` and the demanded
//! thrust, which is why the exact inverse is tried first.) The feasible set
//! is a polytope in `(T, s, k)` given by ten inequalities (the box rows and
//! `0 <= k <= 1`). Stage 1 eliminates `k` and then `T` by Fourier-Motzkin
//! elimination (Dantzig and Eaves, "Fourier-Motzkin elimination and its
//! dual", 1973), leaving bounds on `s` alone; stage 2 reads the thrust
//! interval off the `k`-free inequalities at that `s`; stage 3 is a ratio
//! test. At most 35 inequalities are formed and about 300 pairs combined: no
//! iteration, so the worst-case time is fixed. If even `s = 0` admits no
//! thrust (limits that cannot all be met, e.g. lower speed limits so high
//! that zero torque is impossible), the squared speeds of the demand are
//! clipped to the box and the result says so.
//!
//! ```
//! use quad_control::allocation::Allocator;
//! use quad_model::{Params, Wrench};
//!
//! let p = Params::<f64>::belkheiri2012();
//! let alloc = Allocator::new(&p);
//! // Far more roll torque than the rotors can give: roll is scaled down to
//! // the most they deliver with zero yaw torque (2.08 N m, rotor 2 stopped
//! // and rotor 4 at 400 rad/s), which takes 17.3 N of thrust: roll and
//! // pitch outrank thrust. Every speed stays inside 0..=400 rad/s.
//! let a = alloc.allocate(&Wrench::new(9.81, 50.0, 0.0, 0.0)).unwrap();
//! assert!(a.limits.roll_pitch_scaled && a.limits.thrust_shifted);
//! assert!((a.achieved.torque.x - 2.08128).abs() < 1e-6);
//! assert!((a.achieved.thrust - 17.344).abs() < 1e-6);
//! assert!(a.rotor_speeds.iter().all(|&w| (0.0..=400.0).contains(&w)));
//! ```

use crate::error::ControlError;
use nalgebra::{SMatrix, Vector4};
#[cfg(doc)]
use quad_model::scalar::mat_vec;
use quad_model::scalar::{all_finite, c, sqrt, Real};
use quad_model::{Params, Wrench};

/// `[e(0), e(1), e(2), e(3)]` with the index a literal in each: the
/// allocator's element-wise arithmetic, unrolled (a closure or a loop stays
/// a call or a loop at `opt-level = "z"`).
macro_rules! each4 {
    (|$i:ident| $e:expr) => {
        [
            {
                let $i = 0usize;
                $e
            },
            {
                let $i = 1usize;
                $e
            },
            {
                let $i = 2usize;
                $e
            },
            {
                let $i = 3usize;
                $e
            },
        ]
    };
}
pub(crate) use each4;

/// The column-major storage of a fixed-size matrix, `m[j][i] = m(i, j)`:
/// indexing it with constants is a plain load, where nalgebra's `Index`
/// is a bounds-checked call at `opt-level = "z"`.
#[inline(always)]
pub(crate) fn cols<T, const R: usize, const C: usize>(m: &SMatrix<T, R, C>) -> &[[T; R]; C] {
    &m.data.0
}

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
    pub(crate) e: nalgebra::Matrix4<T>,
    pub(crate) e_inv: nalgebra::Matrix4<T>,
    pub(crate) lo: Vector4<T>,
    pub(crate) hi: Vector4<T>,
    pub(crate) w_min: Vector4<T>,
    pub(crate) w_max: Vector4<T>,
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
        // Element by element on the column-major arrays, the same
        // operations in the same order as the column expressions
        // `ct = E^-1[:, 0]`, `r = E^-1[:, 1] tau_x + E^-1[:, 2] tau_y`,
        // `y = E^-1[:, 3] tau_z`, `u = ct T + r + y` (so the same bits): at
        // `opt-level = "z"` nalgebra's indexing, closures and vector
        // operations stay calls (with bounds checks), constant indices into
        // the storage arrays are plain loads.
        let m = cols(&self.e_inv);
        let tau = &cols(&wrench.torque)[0];
        let (th, tx, ty, tz) = (wrench.thrust, tau[0], tau[1], tau[2]);
        let ct = each4!(|i| m[0][i]);
        let r = each4!(|i| m[1][i] * tx + m[2][i] * ty);
        let y = each4!(|i| m[3][i] * tz);
        let u = each4!(|i| ct[i] * th + r[i] + y[i]);
        if self.inside(&u) {
            return Ok(self.finish(&u, T::one(), T::one(), Limits::default()));
        }
        let (ct, r, y) = (Vector4::from(ct), Vector4::from(r), Vector4::from(y));

        let mut limits = Limits::default();
        // Constraints a_t T + a_s s + a_k k <= b.
        let z = T::zero();
        let mut rows = [Ineq::new(z, z, z, z); 10];
        for i in 0..4 {
            rows[2 * i] = Ineq::new(ct[i], r[i], y[i], self.hi[i]);
            rows[2 * i + 1] = Ineq::new(-ct[i], -r[i], -y[i], -self.lo[i]);
        }
        rows[8] = Ineq::new(T::zero(), T::zero(), T::one(), T::one());
        rows[9] = Ineq::new(T::zero(), T::zero(), -T::one(), T::zero());
        // Eliminate k: the inequalities on (T, s) that some k satisfies.
        let mut ts = [Ineq::new(z, z, z, z); 35];
        let mut n = 0;
        for a in rows.iter() {
            if a.k == T::zero() {
                ts[n] = *a;
                n += 1;
            } else if a.k > T::zero() {
                for b in rows.iter().filter(|b| b.k < T::zero()) {
                    ts[n] = a.eliminate_k(b);
                    n += 1;
                }
            }
        }
        let ts = &ts[..n];
        // Stage 1: eliminate T, leaving bounds on s in [0, 1].
        let s = match max_scale(ts) {
            Some(s) => s,
            None => {
                limits.clipped = true;
                let (lo, hi) = (&cols(&self.lo)[0], &cols(&self.hi)[0]);
                let u = each4!(|i| u[i].clamp(lo[i], hi[i]));
                return Ok(self.finish(&u, T::zero(), T::zero(), limits));
            }
        };
        limits.roll_pitch_scaled = s < T::one();
        // Stage 2: the thrust interval at that s, and the demand clamped to it.
        let big = T::max_value().unwrap_or_else(|| c(1e300));
        let (mut t_lo, mut t_hi) = (-big, big);
        for a in ts {
            let rhs = a.b - a.s * s;
            if a.t > T::zero() {
                t_hi = t_hi.min(rhs / a.t);
            } else if a.t < T::zero() {
                t_lo = t_lo.max(rhs / a.t);
            }
        }
        let t = wrench.thrust.clamp(t_lo, t_hi.max(t_lo));
        limits.thrust_shifted = t != wrench.thrust;
        let base = ct * t + r * s;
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
        Ok(self.finish(&cols(&u)[0], s, k, limits))
    }

    #[inline(always)]
    fn inside(&self, u: &[T; 4]) -> bool {
        let (lo, hi) = (&cols(&self.lo)[0], &cols(&self.hi)[0]);
        u[0] >= lo[0]
            && u[0] <= hi[0]
            && u[1] >= lo[1]
            && u[1] <= hi[1]
            && u[2] >= lo[2]
            && u[2] <= hi[2]
            && u[3] >= lo[3]
            && u[3] <= hi[3]
    }

    /// The rotor speeds `sqrt(u)` inside their limits, the limits they
    /// touch and the wrench they produce, `E w^2`: written out on the
    /// storage arrays, the same operations in the same order as
    /// `sqrt(max(u, 0)).clamp(w_min, w_max)` and [`mat_vec`] (so the same
    /// bits), without `opt-level = "z"`'s calls (`fmaxf`, indexing).
    fn finish(&self, u: &[T; 4], s: T, k: T, mut limits: Limits) -> Allocation<T> {
        let (w_min, w_max) = (&cols(&self.w_min)[0], &cols(&self.w_max)[0]);
        let z = T::zero();
        // Rounding can leave u a hair outside the box; the square root of a
        // clamped value keeps speeds inside their limits whatever happens
        // (`max(u, 0)` as a comparison: NaN gives 0, as `max` does).
        let w = each4!(|i| {
            let v = sqrt(if u[i] > z { u[i] } else { z });
            if v < w_min[i] {
                w_min[i]
            } else if v > w_max[i] {
                w_max[i]
            } else {
                v
            }
        });
        let tol = c::<T>(1e-9);
        limits.low = each4!(|i| w[i] <= w_min[i] + tol * w_max[i]);
        limits.high = each4!(|i| w[i] >= w_max[i] * (T::one() - tol));
        let e = cols(&self.e);
        let w2 = each4!(|i| w[i] * w[i]);
        // `E w^2` column by column, as `mat_vec` sums it.
        let a = each4!(|i| {
            e[3][i] * w2[3] + (e[2][i] * w2[2] + (e[1][i] * w2[1] + e[0][i] * w2[0]))
        });
        Allocation {
            rotor_speeds: Vector4::from(w),
            achieved: Wrench::new(a[0], a[1], a[2], a[3]),
            roll_pitch_scale: s,
            yaw_scale: k,
            limits,
        }
    }
}

/// One linear inequality `t T + s S + k K <= b` in the thrust `T` and the
/// fractions `S` (roll/pitch) and `K` (yaw).
#[derive(Clone, Copy, Debug)]
struct Ineq<T> {
    t: T,
    s: T,
    k: T,
    b: T,
}

impl<T: Real> Ineq<T> {
    fn new(t: T, s: T, k: T, b: T) -> Self {
        Self { t, s, k, b }
    }

    /// Fourier-Motzkin combination of `self` (`k > 0`) and `other`
    /// (`k < 0`): the inequality without `k` that both imply.
    fn eliminate_k(&self, other: &Self) -> Self {
        let (p, q) = (-other.k, self.k);
        Self::new(
            combine(self.t, p, other.t, q),
            combine(self.s, p, other.s, q),
            T::zero(),
            self.b * p + other.b * q,
        )
    }
}

/// `x p + y q`, set to exactly zero when it is rounding noise of a
/// cancellation: rotors that share a thrust and yaw column (opposite rotors
/// of one arm) give pairs whose thrust coefficient cancels in exact
/// arithmetic; a leftover of 1e-16 relative would otherwise be read as a
/// thrust bound with a meaningless value.
#[inline]
fn combine<T: Real>(x: T, p: T, y: T, q: T) -> T {
    let v = x * p + y * q;
    if v.abs() <= c::<T>(64.0) * T::default_epsilon() * ((x * p).abs() + (y * q).abs()) {
        T::zero()
    } else {
        v
    }
}

/// The largest `s` in `[0, 1]` for which some `T` satisfies every
/// inequality (all free of `k`), or `None` if no `s` in `[0, 1]` does:
/// `T` is eliminated pairwise, leaving `a s <= b` bounds.
fn max_scale<T: Real>(rows: &[Ineq<T>]) -> Option<T> {
    let (mut s_min, mut s_max) = (T::zero(), T::one());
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
    for a in rows {
        if a.t == T::zero() {
            if !bound(a.s, a.b) {
                return None;
            }
        } else if a.t > T::zero() {
            for b in rows.iter().filter(|b| b.t < T::zero()) {
                let (p, q) = (-b.t, a.t);
                if !bound(combine(a.s, p, b.s, q), a.b * p + b.b * q) {
                    return None;
                }
            }
        }
    }
    if s_min <= s_max {
        Some(s_max)
    } else {
        None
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
    use quad_testkit::fixtures::airframes;
    use quad_testkit::rng::Rng;

    /// Is there a thrust and a yaw fraction `k` (on a grid of 1001 values)
    /// with `lo <= ct T + r s + k y <= hi`? Computed directly, without the
    /// elimination the allocator uses.
    fn some_thrust_fits(a: &Allocator<f64>, r: &Vector4<f64>, y: &Vector4<f64>, s: f64) -> bool {
        let ct = a.e_inv.column(0).into_owned();
        (0..=1000).any(|j| {
            let k = j as f64 / 1000.0;
            let mut lo = f64::NEG_INFINITY;
            let mut hi = f64::INFINITY;
            for i in 0..4 {
                let x = (a.lo[i] - s * r[i] - k * y[i]) / ct[i];
                let z = (a.hi[i] - s * r[i] - k * y[i]) / ct[i];
                lo = lo.max(x.min(z));
                hi = hi.min(x.max(z));
            }
            lo <= hi
        })
    }

    /// The written-out inverse and `finish` give the bits of nalgebra's
    /// expressions they replace (`E^-1` columns, `sqrt(max(u, 0))` clamped,
    /// `mat_vec(E, w^2)`), in f64 and f32, inside and outside the box.
    #[test]
    fn unrolled_arithmetic_has_the_bits_of_the_vector_expressions() {
        fn check<T: Real>(p: &Params<T>, rng: &mut Rng) {
            let a = Allocator::new(p);
            let h = p.hover_wrench();
            for _ in 0..500 {
                let g = |rng: &mut Rng, x: T| x * c::<T>(rng.range(0.0, 2.0)) + c(rng.signed());
                let wrench = Wrench::new(
                    g(rng, h.thrust),
                    c::<T>(rng.signed()),
                    c::<T>(rng.signed()),
                    c::<T>(rng.signed() * 0.1),
                );
                let out = a.allocate(&wrench).unwrap();
                let m = a.e_inv;
                let u = m.column(0) * wrench.thrust
                    + (m.column(1) * wrench.torque.x + m.column(2) * wrench.torque.y)
                    + m.column(3) * wrench.torque.z;
                if !out.limits.roll_pitch_scaled
                    && !out.limits.thrust_shifted
                    && !out.limits.yaw_scaled
                {
                    let w = u.zip_zip_map(&a.w_min, &a.w_max, |x, l, h| {
                        sqrt(x.max(T::zero())).clamp(l, h)
                    });
                    assert_eq!(out.rotor_speeds, w);
                }
                let w2 = out.rotor_speeds.component_mul(&out.rotor_speeds);
                assert_eq!(
                    out.achieved.to_vector(),
                    quad_model::scalar::mat_vec(&a.e, &w2)
                );
            }
        }
        let mut rng = Rng::new(11);
        check(&Params::<f64>::belkheiri2012(), &mut rng);
        check(&Params::<f32>::belkheiri2012(), &mut rng);
        check(&Params::<f64>::beniak2016_hoverable(), &mut rng);
        check(&Params::<f32>::beniak2016_hoverable(), &mut rng);
    }

    #[test]
    fn feasible_wrenches_round_trip_exactly() {
        for p in airframes() {
            let a = Allocator::new(&p);
            let trim = p.hover().unwrap();
            let mut rng = Rng::new(7);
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
        for p in airframes() {
            let a = Allocator::new(&p);
            let mg = p.mass() * p.gravity();
            let mut rng = Rng::new(0xabcdef);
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
                let y = col(3) * wrench.torque[2];
                // Roll/pitch: the fraction delivered is the largest that fits.
                let s = out.roll_pitch_scale;
                if s < 1.0 {
                    scaled += 1;
                    assert!(
                        !some_thrust_fits(&a, &r, &y, s + 1e-6),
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

    /// Regression: rotors 1 and 2 of the asymmetric airframe share their
    /// thrust and yaw columns of `E^-1`, so eliminating `k` from their pair
    /// cancels the thrust coefficient; a 4e-12 leftover used to be read as a
    /// thrust bound and pinned the thrust at 6.93 N. The Clarabel reference
    /// (tests/qp_allocation.rs) found it: at the largest roll/pitch fraction
    /// the feasible thrusts run from 6.93 N (full yaw) to 8.72 N (no yaw),
    /// and a demand of 28 N must get 8.72 N.
    #[test]
    fn cancelling_rotor_pair_does_not_bound_thrust() {
        let p = Params::<f64>::beniak2016_hoverable();
        let a = Allocator::new(&p);
        let w = Wrench::new(
            27.994010372662274,
            0.906426216679594,
            1.6329126130134997,
            -0.3583347040326839,
        );
        let out = a.allocate(&w).unwrap();
        assert!(
            (out.achieved.thrust - 8.72).abs() < 1e-6,
            "{}",
            out.achieved.thrust
        );
        assert!(out.yaw_scale < 1e-9);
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
