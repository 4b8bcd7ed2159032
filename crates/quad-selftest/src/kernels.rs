//! The cost of one call of each building block of a control loop, measured
//! on a [`Meter`]: the allocation, the pieces of an LQR update, the CARE
//! solve behind the hover LQR's gain and one step of the error-state EKF.
//!
//! The firmware prints these next to the per-update costs of the suite and
//! `scripts/test-firmware` holds them to the budgets of
//! `firmware/budgets.tsv`. Every input is a fixed point of the standard
//! recovery ([`HoverRecovery::standard`]): its initial state and set point,
//! the airframe's hover wrench, so the counts are reproducible to the
//! instruction.

use crate::{HoverRecovery, Meter};
use core::hint::black_box;
#[cfg(feature = "estimator")]
use nalgebra::UnitQuaternion;
use nalgebra::Vector3;
use quad_control::care::{self, CareOptions};
use quad_control::lqr::{hover_error, hover_law, hover_linearization, Lqr, LqrWeights};
use quad_control::{ControlError, Controller};
#[cfg(feature = "estimator")]
use quad_estimate::{Config, Eskf, ImuSample, Measurement, Nominal, Uncertainty};
use quad_model::scalar::{c, sin_cos, sqrt, Real};
use quad_model::{Params, State};

/// What a kernel measurement can fail with: the error of the kernel itself
/// (a measured call that fails is a failed self-test, not a cost).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KernelError {
    /// A quad-control call failed.
    Control(ControlError),
    /// A quad-estimate call failed.
    #[cfg(feature = "estimator")]
    Estimate(quad_estimate::EstimateError),
}

impl From<ControlError> for KernelError {
    fn from(e: ControlError) -> Self {
        Self::Control(e)
    }
}

#[cfg(feature = "estimator")]
impl From<quad_estimate::EstimateError> for KernelError {
    fn from(e: quad_estimate::EstimateError) -> Self {
        Self::Estimate(e)
    }
}

impl core::fmt::Display for KernelError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Control(e) => write!(f, "{e}"),
            #[cfg(feature = "estimator")]
            Self::Estimate(e) => write!(f, "{e}"),
        }
    }
}

/// One measured kernel: its name (as printed and as in the budgets file)
/// and its cost in the meter's unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KernelCost {
    /// Name, e.g. `"alloc"`.
    pub name: &'static str,
    /// What it is, for the report.
    pub what: &'static str,
    /// Cost of one call.
    pub cost: u64,
}

/// Number of kernels [`measure_kernels`] reports.
pub const KERNELS: usize = 8;

/// Number of kernels [`measure_estimator`] reports.
#[cfg(feature = "estimator")]
pub const ESTIMATOR_KERNELS: usize = 3;

/// Runs `f` once between two readings of `meter`; its cost and its result.
fn metered<R>(meter: &mut dyn Meter, f: impl FnOnce() -> R) -> (u64, R) {
    let start = meter.now();
    let r = black_box(f());
    let end = meter.now();
    (meter.cost(start, end), r)
}

/// Measures one call of each kernel, in order:
///
/// - `alloc`: [`quad_control::allocation::Allocator::allocate`] of the
///   hover wrench (inside the rotor box: the common case);
/// - `alloc-saturated`: the same with a roll torque the rotors cannot
///   give (the Fourier-Motzkin path that scales torques and shifts thrust);
/// - `sin-cos`, `sqrt`: one [`sin_cos`] and one [`sqrt`] of
///   `quad_model::scalar` (what the error's yaw rotation and the
///   allocation's rotor speeds call: for `f32`, `quad_model::f32math`'s
///   single-precision kernels and, on the device, `vsqrt.f32`);
/// - `lqr-error`: [`hover_error`] 1 cm and 0.01 rad off the recovery's set
///   point (where the recovery spends most of its updates);
/// - `lqr-gain`: `u_hover - K e`, the 4 x 12 gain product
///   ([`hover_law`], as the controller computes it);
/// - `lqr-update`: the whole [`Controller::update`] of the centralized LQR
///   (error, gain, allocation, command) from the same state;
/// - `care-hover`: [`care::solve`] of the 12-state hover problem with
///   [`LqrWeights::thesis`] (the equation [`Lqr::new`] solves through
///   [`care::solve_lqr`], without that function's check that `Q >= 0`).
///
/// # Errors
///
/// The first error of a measured call ([`KernelError`]).
pub fn measure_kernels<T: Real>(
    params: &Params<T>,
    meter: &mut dyn Meter,
) -> Result<[KernelCost; KERNELS], KernelError> {
    let reference = HoverRecovery::<T>::standard().reference;
    // Near the set point, where the recovery spends most of its updates.
    let mut x0 = State::at_rest(
        reference.position + Vector3::new(c(0.01), c(-0.01), c(0.01)),
        reference.yaw + c(0.01),
    );
    x0.euler[0] = c(0.01);
    x0.euler[1] = c(-0.01);
    let lqr = Lqr::new(params, &LqrWeights::thesis())?;
    let allocator = quad_control::allocation::Allocator::new(params);
    let hover = params.hover_wrench();
    let mut saturating = hover;
    saturating.torque.x = hover.thrust;

    let (alloc, a) = metered(meter, || allocator.allocate(black_box(&hover)));
    a?;
    let (alloc_saturated, a) = metered(meter, || allocator.allocate(black_box(&saturating)));
    let a = a?;
    if !a.limits.any() {
        return Err(ControlError::Solver {
            reason: "the saturating wrench of the kernel measurement did not saturate",
        }
        .into());
    }
    let (lqr_error, e) = metered(meter, || hover_error(black_box(&x0), black_box(&reference)));
    let e = e?;
    let (lqr_gain, _) = metered(meter, || {
        hover_law(black_box(&hover), black_box(lqr.gain()), black_box(&e))
    });
    let yaw = x0.yaw();
    let (sin_cos, _) = metered(meter, || sin_cos(black_box(yaw)));
    let (sqrt, _) = metered(meter, || sqrt(black_box(yaw)));
    let mut ctrl = lqr;
    let (lqr_update, cmd) = metered(meter, || {
        ctrl.update(T::zero(), black_box(&x0), black_box(&reference))
    });
    cmd?;

    let care_hover = care_cost(params, meter)?;

    let k = |name, what, cost| KernelCost { name, what, cost };
    Ok([
        k("alloc", "allocation of the hover wrench", alloc),
        k(
            "alloc-saturated",
            "allocation of a saturating roll torque",
            alloc_saturated,
        ),
        k("sin-cos", "one scalar::sin_cos (f32math in f32)", sin_cos),
        k("sqrt", "one scalar::sqrt (vsqrt.f32 on the M4F)", sqrt),
        k("lqr-error", "hover_error (LQR step 1)", lqr_error),
        k("lqr-gain", "u_hover - K e (LQR step 2)", lqr_gain),
        k("lqr-update", "LQR update with allocation", lqr_update),
        k(
            "care-hover",
            "CARE of the 12-state hover problem",
            care_hover,
        ),
    ])
}

/// Measures one call of each step of the error-state EKF
/// ([`quad_estimate::Eskf`], default configuration, from the recovery's
/// set point), in order:
///
/// - `ekf-propagate`: [`Eskf::propagate`] with a hover IMU sample over 1 ms;
/// - `ekf-pose`: [`Eskf::fuse`] of a mocap pose 1 cm and 0.01 rad off (an
///   accepted 6-dimensional update);
/// - `ekf-step`: one propagation and one pose update together (an
///   estimator step at the rate of the pose source).
///
/// # Errors
///
/// The first error of a measured call ([`KernelError`]).
#[cfg(feature = "estimator")]
pub fn measure_estimator<T: Real>(
    meter: &mut dyn Meter,
) -> Result<[KernelCost; ESTIMATOR_KERNELS], KernelError> {
    let (ekf_propagate, ekf_pose, ekf_step) = ekf_costs::<T>(meter)?;
    let k = |name, what, cost| KernelCost { name, what, cost };
    Ok([
        k(
            "ekf-propagate",
            "ESKF IMU propagation (1 ms)",
            ekf_propagate,
        ),
        k("ekf-pose", "ESKF mocap pose update (6-dim)", ekf_pose),
        k("ekf-step", "ESKF propagation + pose update", ekf_step),
    ])
}

/// The CARE solve alone (the linearization outside the measured region),
/// in a frame of its own: the solver's frames are the deepest here.
#[inline(never)]
fn care_cost<T: Real>(params: &Params<T>, meter: &mut dyn Meter) -> Result<u64, KernelError> {
    let (lin, _) = hover_linearization(params)?;
    let w = LqrWeights::<T>::thesis();
    let opts = CareOptions::default();
    let (cost, sol) = metered(meter, || {
        care::solve(
            black_box(&lin.a),
            black_box(&lin.b),
            black_box(&w.q),
            black_box(&w.r),
            &opts,
        )
    });
    sol.map_err(ControlError::from)?;
    Ok(cost)
}

/// Costs of an ESKF propagation, a pose update and the two together, from
/// the recovery's set point with the default configuration.
#[cfg(feature = "estimator")]
#[inline(never)]
fn ekf_costs<T: Real>(meter: &mut dyn Meter) -> Result<(u64, u64, u64), KernelError> {
    let cfg = Config::<T>::default();
    let g = cfg.gravity;
    let at = Vector3::new(T::zero(), T::zero(), c(2.0));
    let q = UnitQuaternion::from_euler_angles(T::zero(), T::zero(), c(0.5));
    let mut f = Eskf::new(cfg, Nominal::at_rest(at, q), Uncertainty::default())?;
    let imu = ImuSample::new(
        Vector3::new(c(0.01), c(-0.01), c(0.02)),
        Vector3::new(c(0.05), c(-0.05), g),
    );
    let dt = c::<T>(1e-3);
    let pose = Measurement::Pose {
        position: at + Vector3::new(c(0.01), c(-0.01), c(0.01)),
        attitude: UnitQuaternion::from_euler_angles(c(0.01), c(-0.01), c(0.51)),
    };
    let (propagate, r) = metered(meter, || f.propagate(black_box(&imu), dt));
    r?;
    let (update, r) = metered(meter, || f.fuse(black_box(&pose)));
    expect_accepted(r?)?;
    let (step, r) = metered(meter, || {
        f.propagate(black_box(&imu), dt)
            .and_then(|()| f.fuse(black_box(&pose)))
    });
    expect_accepted(r?)?;
    Ok((propagate, update, step))
}

#[cfg(feature = "estimator")]
fn expect_accepted<T: Copy>(f: quad_estimate::Fusion<T>) -> Result<(), KernelError> {
    if f.accepted() {
        Ok(())
    } else {
        Err(ControlError::Solver {
            reason: "the ESKF did not accept the kernel measurement's pose",
        }
        .into())
    }
}

#[cfg(all(test, feature = "estimator"))]
mod tests {
    use super::*;
    use crate::meter::Ticks;

    #[test]
    fn every_kernel_is_measured_once_and_succeeds() {
        for r in [
            measure_kernels(&Params::<f64>::belkheiri2012(), &mut Ticks(0))
                .map(|k| k.map(|k| k.cost)),
            measure_kernels(&Params::<f32>::belkheiri2012(), &mut Ticks(0))
                .map(|k| k.map(|k| k.cost)),
        ] {
            assert_eq!(r, Ok([1; KERNELS]));
        }
        for r in [
            measure_estimator::<f64>(&mut Ticks(0)).map(|k| k.map(|k| k.cost)),
            measure_estimator::<f32>(&mut Ticks(0)).map(|k| k.map(|k| k.cost)),
        ] {
            assert_eq!(r, Ok([1; ESTIMATOR_KERNELS]));
        }
        let names = measure_kernels(&Params::<f64>::belkheiri2012(), &mut Ticks(0))
            .unwrap()
            .map(|k| k.name);
        for (i, n) in names.iter().enumerate() {
            assert!(!names[..i].contains(n), "{n} twice");
        }
    }
}
