//! Stability margins of a sampled static state feedback: gain, phase and
//! delay margins of the loop broken at the plant input, and the lowest
//! controller rate at which the sampled loop stays stable.
//!
//! # The loop
//!
//! A linear(ized) plant `x' = A x + B u_a` (the hover linearization of
//! [`crate::lqr::hover_linearization`], or an LQI's augmented one), a motor
//! lag `u_a' = Lambda (u_c - u_a)` between the command and what acts on the
//! plant (first-order rotor lag of time constant `tau` per rotor, which in
//! wrench coordinates is `Lambda = E diag(1/tau_i) E^-1` with `E` the mixer's
//! effectiveness: the linearized wrench is `E diag(2 w0) dw` and diagonal
//! matrices commute, so the trim drops out; `I / tau` when all rotors are
//! alike), and any static state feedback `u_c = -K x` computed every `T`
//! seconds and held in between (zero-order hold). Whatever synthesised `K`
//! (LQR, decentralized LQR, LQI...) does not matter: the API takes `K` and
//! a [`LoopModel`] `(A, B, Lambda)`.
//!
//! # Algorithm
//!
//! 1. **Discretize** plant and lag exactly for a piecewise-constant command
//!    (ZOH) by Van Loan's block exponential (Franklin, Powell & Workman,
//!    "Digital Control of Dynamic Systems", 3rd ed., 1998, section 4.3.3):
//!    `exp([Ac Bc; 0 0] T) = [Phi Gamma; 0 I]`, the exponential by scaling
//!    and squaring with a Padé approximant (Higham 2005; nalgebra's own is
//!    std-only and may panic).
//! 2. **Nominal stability**: the spectral radius of `Phi - Gamma K` (Schur
//!    form) must be below one, or there are no margins to speak of
//!    ([`MarginError::Unstable`]).
//! 3. **Loop at a time** (Skogestad & Postlethwaite, "Multivariable Feedback
//!    Control", 2nd ed., 2005, section 9.1): for each input channel `i`,
//!    break the loop at that plant input, keep every other channel closed,
//!    and take the return ratio `L_i(z) = K_i (zI - Phi_i)^-1 Gamma_i`,
//!    `Phi_i = Phi - sum_{j != i} Gamma_j K_j`. These margins say how much
//!    gain, phase or delay one channel tolerates alone; simultaneous
//!    perturbations of all channels may tolerate less (a disk margin would
//!    bound that; it is not computed here). For the hover loop of a
//!    symmetric airframe the four channels (`T`; `tau_x` with `y`-roll;
//!    `tau_y` with `x`-pitch; `tau_z`) are decoupled, so loop-at-a-time and
//!    simultaneous margins agree.
//! 4. **Sweep** `omega` on a logarithmic grid of
//!    [`MarginOptions::points_per_decade`] over [`MarginOptions::decades`]
//!    decades below the Nyquist frequency `pi / T`, evaluating
//!    `L_i(exp(j omega T))` by a complex LU solve; sign changes of
//!    `|L_i| - 1` bracket gain crossovers and sign changes of `Im L_i` with
//!    `Re L_i < 0` phase crossovers (at `omega = pi / T` the loop is real
//!    and checked directly). Each bracket is refined by
//!    [`MarginOptions::bisection_steps`] bisections in `log omega`. Two
//!    crossovers closer than one grid step can hide each other; the default
//!    grid is 1.2 % wide.
//! 5. **Margins** (the classical definitions, Skogestad & Postlethwaite
//!    section 2.4.3; Franklin, Powell & Workman section 7.4):
//!    - gain margin `GM = 1 / r` at the phase crossover `L = -r` with the
//!      smallest `GM > 1` (how much the loop gain may grow), and the gain
//!      reduction margin, the largest `1 / r < 1` (how much it may shrink;
//!      the LQR's tilt loops have one);
//!    - phase margin `PM = pi + arg L` in `(-pi, pi]` at a gain crossover,
//!      the smallest over the crossovers;
//!    - delay margin: a pure delay `tau` multiplies `L` by
//!      `exp(-j omega tau)`, so a crossover at `omega_c` reaches `-1` first
//!      at `tau = (PM mod 2 pi) / omega_c`; the smallest over the
//!      crossovers. In the sampled loop a delay of `d` whole periods is
//!      `z^-d = exp(-j omega d T)` exactly, so the margin is exact for
//!      delays that are multiples of `T`; a fraction of a period adds the
//!      modified z-transform's aliasing terms (Franklin, Powell & Workman
//!      section 4.4.4), negligible while `omega_c T` is small.
//!
//! [`min_rate`] finds the lowest controller rate at which the sampled loop
//! is stable by a geometric scan down from a stable rate and bisection.
//!
//! # Example
//!
//! A first-order plant `x' = a x + b u` under `u = -k x`, sampled fast: the
//! continuous loop `L(s) = k b / (s - a)` crosses over at
//! `omega_c = sqrt((k b)^2 - a^2)` with `PM = pi - atan2(omega_c, -a)`, so
//! the delay margin is `PM / omega_c`.
//!
//! ```
//! use nalgebra::{Matrix1, SMatrix};
//! use quad_control::margins::{loop_margins, LoopModel, MarginOptions};
//!
//! let (a, b, k) = (1.0_f64, 1.0, 3.0);
//! let model = LoopModel::new(Matrix1::new(a), Matrix1::new(b));
//! let m = loop_margins(&model, &Matrix1::new(k), 1e5, &MarginOptions::default())?;
//! let wc = ((k * b) * (k * b) - a * a).sqrt();
//! let pm = core::f64::consts::PI - wc.atan2(-a);
//! let ch = &m.channels[0];
//! assert!((ch.phase_margin.unwrap() - pm).abs() < 1e-3);
//! assert!((ch.delay_margin.unwrap() - pm / wc).abs() < 1e-3 * pm / wc);
//! # Ok::<(), quad_control::margins::MarginError>(())
//! ```
//!
//! # Sizes and cost
//!
//! The work arrays are `W x W` with `W = 24` (a 12-state model with four
//! lagged inputs needs `N + 2M = 20`, an LQI with four integrators 24), so
//! `N + 2M <= 24` is checked at compile time. Each frequency costs one
//! 24 x 24 complex LU; the default sweep is 721 frequencies per channel
//! plus 60 per crossover. The loops are bounded by the options. It is a
//! design-time computation (tens of milliseconds on a PC; about 60 KB of
//! stack in f64), not flight code.
//!
//! # References
//!
//! - S. Skogestad, I. Postlethwaite, "Multivariable Feedback Control:
//!   Analysis and Design", 2nd ed., Wiley, 2005, sections 2.4.3 and 9.1.
//! - G. F. Franklin, J. D. Powell, M. L. Workman, "Digital Control of
//!   Dynamic Systems", 3rd ed., Addison-Wesley, 1998, sections 4.3-4.4, 7.4.
//! - C. F. Van Loan, "Computing integrals involving the matrix
//!   exponential", IEEE Trans. Automatic Control 23(3), 1978.
//! - N. J. Higham, "The scaling and squaring method for the matrix
//!   exponential revisited", SIAM J. Matrix Anal. Appl. 26(4), 2005.

mod expm;
mod sampled;
mod sweep;
#[cfg(test)]
mod tests;

use crate::error::ControlError;
use core::fmt;
use nalgebra::{Matrix4, SMatrix};
use quad_model::scalar::{all_finite, c, to_f64, Real};
use quad_model::Params;
use sampled::Sampled;

/// Order of the work arrays: `N + 2M <= W`.
pub(crate) const W: usize = 24;

/// The continuous loop around a static state feedback: `x' = A x + B u_a`
/// and, if `lag` is set, `u_a' = Lambda (u_c - u_a)` (otherwise `u_a = u_c`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopModel<T, const N: usize, const M: usize> {
    /// State matrix `A` (N x N).
    pub a: SMatrix<T, N, N>,
    /// Input matrix `B` (N x M).
    pub b: SMatrix<T, N, M>,
    /// Rate matrix `Lambda` of the actuator lag (M x M), 1/s; `None`: the
    /// actuators follow the command instantly.
    pub lag: Option<SMatrix<T, M, M>>,
}

impl<T: Real, const N: usize, const M: usize> LoopModel<T, N, M> {
    /// `(A, B)` without actuator lag.
    pub fn new(a: SMatrix<T, N, N>, b: SMatrix<T, N, M>) -> Self {
        Self { a, b, lag: None }
    }

    /// The same with a first-order lag of time constant `tau` s on every
    /// input (`Lambda = I / tau`).
    ///
    /// # Errors
    /// [`MarginError::BadTimeConstant`] unless `tau` is positive and finite.
    pub fn with_time_constant(mut self, tau: T) -> Result<Self, MarginError> {
        if !(tau > T::zero() && tau.is_finite()) {
            return Err(MarginError::BadTimeConstant { value: to_f64(tau) });
        }
        self.lag = Some(SMatrix::identity() / tau);
        Ok(self)
    }

    /// Number of states of the continuous loop: `N`, plus `M` with a lag.
    fn order(&self) -> usize {
        N + if self.lag.is_some() { M } else { 0 }
    }
}

impl<T: Real> LoopModel<T, 12, 4> {
    /// The hover loop of `params` with the wrench as input: its hover
    /// linearization and, if its rotors have time constants, their lag in
    /// wrench coordinates `Lambda = E diag(1/tau_i) E^-1` (see the
    /// [module documentation](self)).
    ///
    /// # Errors
    /// [`MarginError::Control`] if the airframe cannot hover;
    /// [`MarginError::MixedMotorLag`] if some rotors lag and others do not
    /// (an instantaneous rotor has no finite rate).
    pub fn hover(params: &Params<T>) -> Result<Self, MarginError> {
        let (lin, _) = crate::lqr::hover_linearization(params).map_err(MarginError::Control)?;
        let taus = params.rotors().map(|r| r.time_constant);
        let lag = match taus {
            [None, None, None, None] => None,
            _ => {
                let mut d = Matrix4::zeros();
                for (i, tau) in taus.iter().enumerate() {
                    match tau {
                        Some(t) => d[(i, i)] = T::one() / *t,
                        None => return Err(MarginError::MixedMotorLag),
                    }
                }
                let m = params.mixer();
                Some(m.effectiveness() * d * m.inverse())
            }
        };
        Ok(Self {
            a: lin.a,
            b: lin.b,
            lag,
        })
    }
}

/// Grid and refinement of the frequency sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MarginOptions {
    /// Decades swept below the Nyquist frequency. Default 6.
    pub decades: usize,
    /// Grid points per decade. Default 120.
    pub points_per_decade: usize,
    /// Bisections per crossover. Default 60.
    pub bisection_steps: usize,
}

impl Default for MarginOptions {
    fn default() -> Self {
        Self {
            decades: 6,
            points_per_decade: 120,
            bisection_steps: 60,
        }
    }
}

impl MarginOptions {
    /// Checks the grid: 1 to 12 decades, 4 to 10 000 points per decade, at
    /// most 200 bisections.
    pub fn validate(&self) -> Result<(), MarginError> {
        if !((1..=12).contains(&self.decades)
            && (4..=10_000).contains(&self.points_per_decade)
            && self.bisection_steps <= 200)
        {
            return Err(MarginError::BadOptions);
        }
        Ok(())
    }
}

/// The margins of one input channel, broken at the plant input with the
/// other channels closed. `None` means the loop has no such crossover in
/// the swept band (an unbounded margin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelMargins<T> {
    /// Smallest factor above one on the channel's gain that reaches
    /// instability.
    pub gain_margin: Option<T>,
    /// Largest factor below one on the channel's gain that reaches
    /// instability (a conditionally stable loop).
    pub gain_reduction_margin: Option<T>,
    /// Frequency of the phase crossover that sets `gain_margin`, rad/s.
    pub phase_crossover: Option<T>,
    /// Smallest phase margin over the gain crossovers, rad, in (-pi, pi].
    pub phase_margin: Option<T>,
    /// Smallest pure delay at the channel's input that reaches
    /// instability, s.
    pub delay_margin: Option<T>,
    /// The gain crossover that sets `delay_margin`, rad/s.
    pub crossover: Option<T>,
}

impl<T> Default for ChannelMargins<T> {
    /// No crossover found yet: every margin unbounded.
    fn default() -> Self {
        Self {
            gain_margin: None,
            gain_reduction_margin: None,
            phase_crossover: None,
            phase_margin: None,
            delay_margin: None,
            crossover: None,
        }
    }
}

/// The margins of every input channel of a sampled loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins<T, const M: usize> {
    /// Loop-at-a-time margins per input channel.
    pub channels: [ChannelMargins<T>; M],
    /// Spectral radius of the nominal sampled closed loop (below one).
    pub spectral_radius: T,
    /// Controller rate, Hz.
    pub rate: T,
}

impl<T: Real, const M: usize> Margins<T, M> {
    /// The smallest delay margin over the channels and its channel, or
    /// `None` if no channel crosses over.
    pub fn delay_margin(&self) -> Option<(usize, T)> {
        self.smallest(|c| c.delay_margin)
    }

    /// The smallest gain margin over the channels and its channel.
    pub fn gain_margin(&self) -> Option<(usize, T)> {
        self.smallest(|c| c.gain_margin)
    }

    /// The smallest phase margin over the channels and its channel.
    pub fn phase_margin(&self) -> Option<(usize, T)> {
        self.smallest(|c| c.phase_margin)
    }

    fn smallest(&self, f: impl Fn(&ChannelMargins<T>) -> Option<T>) -> Option<(usize, T)> {
        self.channels
            .iter()
            .enumerate()
            .filter_map(|(i, ch)| f(ch).map(|v| (i, v)))
            .fold(None, |best: Option<(usize, T)>, (i, v)| match best {
                Some((_, b)) if b <= v => best,
                _ => Some((i, v)),
            })
    }
}

/// Why margins could not be computed.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum MarginError {
    /// An input contains NaN or infinity.
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// The controller rate is not positive and finite, Hz.
    BadRate {
        /// The rate given.
        value: f64,
    },
    /// A motor time constant is not positive and finite, s.
    BadTimeConstant {
        /// The value given.
        value: f64,
    },
    /// Some rotors have a time constant and others none.
    MixedMotorLag,
    /// The sweep or scan options are out of range
    /// ([`MarginOptions::validate`]).
    BadOptions,
    /// The nominal sampled closed loop is not stable at this rate: its
    /// spectral radius is not below one.
    Unstable {
        /// The controller rate, Hz.
        rate: f64,
        /// Spectral radius of the sampled closed loop.
        spectral_radius: f64,
    },
    /// A numerical step failed.
    Numerical {
        /// Which.
        what: &'static str,
    },
    /// The hover linearization failed.
    Control(ControlError),
}

impl fmt::Display for MarginError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MarginError::NonFinite { what } => write!(f, "{what} contains NaN or infinity"),
            MarginError::BadRate { value } => {
                write!(f, "controller rate {value} Hz must be positive and finite")
            }
            MarginError::BadTimeConstant { value } => {
                write!(
                    f,
                    "motor time constant {value} s must be positive and finite"
                )
            }
            MarginError::MixedMotorLag => {
                write!(f, "some rotors have a motor time constant and others none")
            }
            MarginError::BadOptions => write!(f, "margin sweep options out of range"),
            MarginError::Unstable {
                rate,
                spectral_radius,
            } => write!(
                f,
                "the sampled loop is unstable at {rate} Hz (spectral radius {spectral_radius})"
            ),
            MarginError::Numerical { what } => write!(f, "margins: {what}"),
            MarginError::Control(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for MarginError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            MarginError::Control(e) => Some(e),
            _ => None,
        }
    }
}

/// Checks the inputs shared by [`loop_margins`] and [`min_rate`].
fn check<T: Real, const N: usize, const M: usize>(
    model: &LoopModel<T, N, M>,
    k: &SMatrix<T, M, N>,
    rate: T,
) -> Result<(), MarginError> {
    const {
        assert!(
            N >= 1 && M >= 1 && N + 2 * M <= W,
            "N + 2M must be at most 24"
        )
    };
    if !(rate > T::zero() && rate.is_finite()) {
        return Err(MarginError::BadRate {
            value: to_f64(rate),
        });
    }
    if !(all_finite(&model.a) && all_finite(&model.b)) {
        return Err(MarginError::NonFinite { what: "plant" });
    }
    if !model.lag.as_ref().is_none_or(all_finite) {
        return Err(MarginError::NonFinite { what: "motor lag" });
    }
    if !all_finite(k) {
        return Err(MarginError::NonFinite { what: "gain" });
    }
    Ok(())
}

/// The sampled loop at `rate` Hz and its spectral radius.
fn sampled<T: Real, const N: usize, const M: usize>(
    model: &LoopModel<T, N, M>,
    k: &SMatrix<T, M, N>,
    rate: T,
) -> Result<(Sampled<T, M>, T), MarginError> {
    let s = Sampled::new(model, k, T::one() / rate)?;
    let rho = s.spectral_radius()?;
    Ok((s, rho))
}

/// Gain, phase and delay margins of every input channel of `u = -k x` on
/// `model`, sampled at `rate` Hz with a zero-order hold (see the
/// [module documentation](self) for the definitions and the algorithm).
///
/// # Errors
/// [`MarginError::BadRate`], [`MarginError::NonFinite`],
/// [`MarginError::BadOptions`] for bad input; [`MarginError::Unstable`] if
/// the nominal sampled loop is not stable; [`MarginError::Numerical`] if a
/// pole of a channel's loop lies on the unit circle.
pub fn loop_margins<T: Real, const N: usize, const M: usize>(
    model: &LoopModel<T, N, M>,
    k: &SMatrix<T, M, N>,
    rate: T,
    opts: &MarginOptions,
) -> Result<Margins<T, M>, MarginError> {
    check(model, k, rate)?;
    opts.validate()?;
    let (s, rho) = sampled(model, k, rate)?;
    if !(rho < T::one()) {
        return Err(MarginError::Unstable {
            rate: to_f64(rate),
            spectral_radius: to_f64(rho),
        });
    }
    let mut channels = [ChannelMargins::default(); M];
    for (i, ch) in channels.iter_mut().enumerate() {
        *ch = sweep::channel_margins(&s.channel(i), T::one() / rate, opts)?;
    }
    Ok(Margins {
        channels,
        spectral_radius: rho,
        rate,
    })
}

/// Ratio of two rates of [`min_rate`]'s downward scan: 2^(1/8).
const SCAN_RATIO: f64 = 1.090_507_732_665_257_7;
/// Scan steps: 2^(-25) of the starting rate at the lowest.
const SCAN_STEPS: usize = 200;
/// Bisections between the last stable and the first unstable rate.
const RATE_BISECTIONS: usize = 50;

/// The lowest controller rate, Hz, at which `u = -k x` on `model` stays
/// stable when sampled with a zero-order hold, scanning down from `rate`
/// (which must be stable) by factors of `2^(1/8)` to the first unstable
/// rate and bisecting in between (relative precision `2^(1/8)` / 2^50).
/// Stability need not be monotonic in the rate; this is the lowest rate of
/// the stable band that contains `rate`. `None` if the loop is stable down
/// to `rate / 2^25` (a stable continuous plant stays stable however slowly
/// its controller runs).
///
/// ```
/// use nalgebra::Matrix1;
/// use quad_control::margins::{min_rate, LoopModel};
/// // x' = x + u, u = -3 x: Phi - Gamma k = e^T - 3 (e^T - 1) is inside the
/// // unit circle while e^T < 2, i.e. T < ln 2.
/// let model = LoopModel::new(Matrix1::new(1.0_f64), Matrix1::new(1.0));
/// let f = min_rate(&model, &Matrix1::new(3.0), 100.0)?.unwrap();
/// assert!((f - 1.0 / 2f64.ln()).abs() < 1e-9);
/// # Ok::<(), quad_control::margins::MarginError>(())
/// ```
///
/// # Errors
/// As [`loop_margins`]; [`MarginError::Unstable`] if the loop is not stable
/// at `rate`.
pub fn min_rate<T: Real, const N: usize, const M: usize>(
    model: &LoopModel<T, N, M>,
    k: &SMatrix<T, M, N>,
    rate: T,
) -> Result<Option<T>, MarginError> {
    check(model, k, rate)?;
    let stable = |f: T| -> Result<bool, MarginError> { Ok(sampled(model, k, f)?.1 < T::one()) };
    let (_, rho) = sampled(model, k, rate)?;
    if !(rho < T::one()) {
        return Err(MarginError::Unstable {
            rate: to_f64(rate),
            spectral_radius: to_f64(rho),
        });
    }
    let ratio: T = c(SCAN_RATIO);
    let mut hi = rate;
    let mut lo = None;
    for _ in 0..SCAN_STEPS {
        let f = hi / ratio;
        if stable(f)? {
            hi = f;
        } else {
            lo = Some(f);
            break;
        }
    }
    let Some(mut lo) = lo else {
        return Ok(None);
    };
    for _ in 0..RATE_BISECTIONS {
        let mid = (lo * hi).sqrt();
        if mid <= lo || mid >= hi {
            break;
        }
        if stable(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(Some(hi))
}
