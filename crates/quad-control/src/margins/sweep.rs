//! One channel's margins: a logarithmic frequency sweep up to the Nyquist
//! frequency finds the brackets of the gain crossovers (`|L| = 1`) and the
//! phase crossovers (`L` on the negative real axis), and bisection in
//! `log omega` refines each.

use super::sampled::Channel;
use super::{ChannelMargins, MarginError, MarginOptions};
use nalgebra::Complex;
use quad_model::scalar::{c, Real};

/// What one frequency gives.
#[derive(Clone, Copy)]
struct Point<T> {
    omega: T,
    l: Complex<T>,
}

impl<T: Real> Point<T> {
    fn magnitude(&self) -> T {
        (self.l.re * self.l.re + self.l.im * self.l.im).sqrt()
    }
}

/// The margins of `channel` sampled with period `period` (see
/// [`super::loop_margins`] for the definitions).
pub(super) fn channel_margins<T: Real>(
    channel: &Channel<T>,
    period: T,
    opts: &MarginOptions,
) -> Result<ChannelMargins<T>, MarginError> {
    let pi = T::pi();
    let nyquist = pi / period;
    let eval = |omega: T| -> Result<Point<T>, MarginError> {
        Ok(Point {
            omega,
            l: channel.at(omega * period)?,
        })
    };
    let n = opts.decades * opts.points_per_decade;
    // omega_j = nyquist 10^((j - n) / ppd), j = 0..=n: the last is exact.
    let step: T = c::<T>(10.0).powf(T::one() / c(opts.points_per_decade as f64));
    let mut omega = nyquist;
    for _ in 0..n {
        omega /= step;
    }
    let mut out = ChannelMargins::default();
    let mut prev = eval(omega)?;
    for j in 1..=n {
        let omega = if j == n { nyquist } else { prev.omega * step };
        let next = eval(omega)?;
        let (m0, m1) = (prev.magnitude() - T::one(), next.magnitude() - T::one());
        if (m0 <= T::zero()) != (m1 <= T::zero()) {
            let p = bisect(&eval, prev, next, opts.bisection_steps, |p| {
                p.magnitude() - T::one()
            })?;
            out.add_gain_crossover(p.omega, p.l.im.atan2(p.l.re));
        }
        if (prev.l.im <= T::zero()) != (next.l.im <= T::zero()) && j < n {
            let p = bisect(&eval, prev, next, opts.bisection_steps, |p| p.l.im)?;
            if p.l.re < T::zero() {
                out.add_phase_crossover(p.omega, -p.l.re);
            }
        }
        prev = next;
    }
    // At the Nyquist frequency L is real (a real system at z = -1).
    if prev.l.re < T::zero() {
        out.add_phase_crossover(nyquist, -prev.l.re);
    }
    Ok(out)
}

/// Bisection in `log omega` on the sign of `g` between `lo` and `hi`
/// (`g` of opposite signs there), `steps` halvings.
fn bisect<T: Real>(
    eval: &impl Fn(T) -> Result<Point<T>, MarginError>,
    mut lo: Point<T>,
    mut hi: Point<T>,
    steps: usize,
    g: impl Fn(&Point<T>) -> T,
) -> Result<Point<T>, MarginError> {
    let lo_sign = g(&lo) <= T::zero();
    for _ in 0..steps {
        let mid = eval((lo.omega * hi.omega).sqrt())?;
        if (g(&mid) <= T::zero()) == lo_sign {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    // The end nearer the root.
    Ok(if g(&lo).abs() <= g(&hi).abs() { lo } else { hi })
}

impl<T: Real> ChannelMargins<T> {
    /// Takes a gain crossover at `omega` with `arg L = phase` into account.
    fn add_gain_crossover(&mut self, omega: T, phase: T) {
        let two_pi = T::two_pi();
        // Phase margin pi + arg L, in (-pi, pi].
        let mut pm = T::pi() + phase;
        if pm > T::pi() {
            pm -= two_pi;
        }
        // The delay that brings this crossover onto -1 first: it lowers the
        // phase by omega tau, so it needs pm modulo 2 pi.
        let lag = if pm < T::zero() { pm + two_pi } else { pm };
        let tau = lag / omega;
        if self.phase_margin.is_none_or(|m| pm < m) {
            self.phase_margin = Some(pm);
        }
        if self.delay_margin.is_none_or(|d| tau < d) {
            self.delay_margin = Some(tau);
            self.crossover = Some(omega);
        }
    }

    /// Takes a phase crossover at `omega` with `L = -r` into account.
    fn add_phase_crossover(&mut self, omega: T, r: T) {
        if r < T::one() {
            let g = T::one() / r;
            if self.gain_margin.is_none_or(|m| g < m) {
                self.gain_margin = Some(g);
                self.phase_crossover = Some(omega);
            }
        } else {
            let g = T::one() / r;
            if self.gain_reduction_margin.is_none_or(|m| g > m) {
                self.gain_reduction_margin = Some(g);
            }
        }
    }
}
