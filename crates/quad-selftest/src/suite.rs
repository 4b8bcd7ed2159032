//! The firmware's suite: each controller built on the device from the
//! airframe, flown through its [`HoverRecovery`] and judged by its bounds.

use crate::{Bounds, HoverRecovery, Meter, NoMeter, RecoveryReport};
use nalgebra::{Matrix1, Matrix2, Matrix4, SMatrix, Vector2};
use quad_control::care::{self, CareOptions};
use quad_control::feedback_linearization::{AxisWeights, FlLqr};
use quad_control::geometric::Geometric;
use quad_control::lqr::{hover_linearization, Lqr};
use quad_control::nmpc::{HoldReference, Nmpc, RtiNmpc};
use quad_control::pid_cascade::PidCascade;
use quad_control::ControlError;
// What only some subjects' runs use (and the documentation links to).
#[cfg(any(doc, feature = "fl-lqr"))]
use quad_control::feedback_linearization::FlLqrGains;
#[cfg(any(doc, feature = "geometric"))]
use quad_control::geometric::GeometricGains;
#[cfg(any(doc, feature = "lqr"))]
use quad_control::lqr::LqrWeights;
#[cfg(any(doc, feature = "nmpc", feature = "nmpc-rti"))]
use quad_control::nmpc::NmpcConfig;
#[cfg(any(doc, feature = "nmpc-rti"))]
use quad_control::nmpc::RtiOptions;
#[cfg(feature = "pid-cascade")]
use quad_control::pid_cascade::{CascadeRates, PidCascadeGains};
use quad_model::scalar::{c, Real};
use quad_model::Params;

/// The relative CARE residual of the centralized hover LQR problem of
/// `params` with weights `q`, `r` (the problem [`quad_control::lqr::Lqr::new`]
/// solves, and the one behind the NMPC's [`quad_control::nmpc::Terminal::Lqr`]),
/// together with its solution `P`.
///
/// # Errors
///
/// As [`hover_linearization`] and [`care::solve_lqr`].
// Not inlined: its linearization and CARE would otherwise stay in the
// frame of the NMPC runs, under the controller for the whole flight.
#[inline(never)]
pub fn hover_care<T: Real>(
    params: &Params<T>,
    q: &SMatrix<T, 12, 12>,
    r: &Matrix4<T>,
) -> Result<(T, SMatrix<T, 12, 12>), ControlError> {
    let (lin, _) = hover_linearization(params)?;
    let sol = care::solve_lqr(&lin.a, &lin.b, q, r, &CareOptions::default())?;
    Ok((sol.residual, sol.p))
}

/// The relative CARE residual of one axis of the feedback-linearization
/// LQR: the double integrator `A = [[0, 1], [0, 0]]`, `B = [0; 1]` with the
/// weights `w` (the problem [`AxisWeights::gain`] solves).
///
/// # Errors
///
/// As [`care::solve_lqr`].
pub fn axis_care_residual<T: Real>(w: &AxisWeights<T>) -> Result<T, ControlError> {
    let a = Matrix2::new(T::zero(), T::one(), T::zero(), T::zero());
    let b = Vector2::new(T::zero(), T::one());
    let q = Matrix2::from_diagonal(&Vector2::new(w.q_pos, w.q_vel));
    let sol = care::solve_lqr(&a, &b, &q, &Matrix1::new(w.r), &CareOptions::default())?;
    Ok(sol.residual)
}

/// Largest tilt the geometric controller may reach in its recovery, rad:
/// it has no tilt limit, and with the agile Belkheiri gains it leans into
/// the 1.7 m offset at up to 1.30 rad.
const GEOMETRIC_MAX_TILT: f64 = 1.4;

/// Largest tilt the cascade may reach in its recovery, rad: its 45-degree
/// limit (it stays at the initial 0.42 rad).
const CASCADE_MAX_TILT: f64 = 0.8;

/// Horizon of the NMPC in the self-test suite.
pub const NMPC_HORIZON: usize = 10;

/// The NMPC of the self-test suite.
pub type SuiteNmpc<T> = Nmpc<T, NMPC_HORIZON, HoldReference>;

/// The RTI NMPC of the self-test suite (same problem and horizon as
/// [`SuiteNmpc`]).
pub type SuiteRtiNmpc<T> = RtiNmpc<T, NMPC_HORIZON, HoldReference>;

/// The controllers of the self-test suite, each built on the device from the
/// airframe (gains by the CARE solver at construction).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Subject {
    /// Centralized hover LQR, [`LqrWeights::thesis`].
    Lqr,
    /// Feedback-linearization LQR with [`Subject::fl_lqr_weights`].
    FlLqr,
    /// NMPC, [`NmpcConfig::standard`], horizon [`NMPC_HORIZON`], set point
    /// held over the horizon.
    Nmpc,
    /// The same NMPC problem solved by the real-time iteration
    /// ([`RtiNmpc`], [`RtiOptions::default`]: one SQP iteration, at most
    /// 8 QP iterations per update).
    NmpcRti,
    /// Geometric SE(3) control, [`GeometricGains::belkheiri`] (no CARE).
    Geometric,
    /// The P/PID cascade, [`PidCascadeGains::px4`], called at 1 kHz with
    /// its attitude loop at 250 Hz and position loop at 100 Hz (no CARE).
    PidCascade,
}

impl Subject {
    /// Every subject, in the order the firmware runs them.
    pub const ALL: [Subject; 6] = [
        Subject::Lqr,
        Subject::FlLqr,
        Subject::Nmpc,
        Subject::NmpcRti,
        Subject::Geometric,
        Subject::PidCascade,
    ];

    /// Whether the subject is compiled in (its cargo feature of
    /// quad-selftest, all on by default); [`run_subject`] refuses the
    /// others with [`ControlError::Config`].
    pub fn available(self) -> bool {
        match self {
            Subject::Lqr => cfg!(feature = "lqr"),
            Subject::FlLqr => cfg!(feature = "fl-lqr"),
            Subject::Nmpc => cfg!(feature = "nmpc"),
            Subject::NmpcRti => cfg!(feature = "nmpc-rti"),
            Subject::Geometric => cfg!(feature = "geometric"),
            Subject::PidCascade => cfg!(feature = "pid-cascade"),
        }
    }

    /// The controller's [`quad_control::Controller::name`].
    pub fn name(self) -> &'static str {
        match self {
            Subject::Lqr => "lqr",
            Subject::FlLqr => "fl-lqr",
            Subject::Nmpc => "nmpc",
            Subject::NmpcRti => "nmpc-rti",
            Subject::Geometric => "geometric",
            Subject::PidCascade => "pid-cascade",
        }
    }

    /// The pass/fail bounds: [`Bounds::standard`] (tilt at most 0.6 rad)
    /// for the FL-LQR, whose acceleration inversion limits the commanded
    /// tilt to 0.6 rad (it peaks at the initial 0.44); 0.7 rad for the
    /// NMPC, whose limit on roll and pitch (0.5 rad) is soft and is
    /// overshot during the recovery (peaks of 0.53-0.58 rad), and for its
    /// RTI solver; 1.2 rad for
    /// the LQR with the thesis's weights, which has no tilt limit and peaks
    /// at 1.06 rad while its torque saturates; 1.4 rad for the geometric
    /// controller, which has none either and peaks at 1.30 rad; 0.8 rad for
    /// the cascade, whose limit is 45 degrees.
    pub fn bounds<T: Real>(self) -> Bounds<T> {
        let b = Bounds::standard();
        let max_tilt = match self {
            Subject::Lqr => c(1.2),
            Subject::FlLqr => b.max_tilt,
            Subject::Nmpc | Subject::NmpcRti => c(0.7),
            Subject::Geometric => c(GEOMETRIC_MAX_TILT),
            Subject::PidCascade => c(CASCADE_MAX_TILT),
        };
        Bounds { max_tilt, ..b }
    }

    /// The FL-LQR's per-axis weights (x, y, z, roll, pitch, yaw):
    /// Belkheiri's position weights `Q = diag(10, 10)`, `R = 1`, and the
    /// attitude weights `Q = diag(1e4, 100)`, `R = 1`: the weights of
    /// [`FlLqrGains::agile`] (kept here too, for the CARE residuals). With Belkheiri's own attitude weights
    /// ([`FlLqrGains::belkheiri`]) the attitude loop has a pole at -1 rad/s,
    /// as slow as the position loop, and from the standard start the
    /// cascade swings through metres instead of settling (1.2 m off after
    /// 5 s, 2.4 m after 10 s).
    pub fn fl_lqr_weights<T: Real>() -> [AxisWeights<T>; 6] {
        let pos = AxisWeights::new(10.0, 10.0, 1.0);
        let att = AxisWeights::new(1e4, 100.0, 1.0);
        [pos, pos, pos, att, att, att]
    }

    /// Plant steps (1 kHz) per controller update: 5 (200 Hz) for the
    /// explicit control laws, 10 (100 Hz) for the NMPCs, whose prediction
    /// step is 50 ms and whose solve costs far more.
    pub fn control_every(self) -> u32 {
        match self {
            Subject::Lqr | Subject::FlLqr | Subject::Geometric => 5,
            Subject::Nmpc | Subject::NmpcRti => 10,
            Subject::PidCascade => 1,
        }
    }

    /// The subject's scenario: [`HoverRecovery::standard`] at its
    /// [`Subject::control_every`].
    pub fn scenario<T: Real>(self) -> HoverRecovery<T> {
        HoverRecovery::standard().with_control_every(self.control_every())
    }

    /// `core::mem::size_of` of the subject's controller for scalar `T`:
    /// all the memory it keeps between updates.
    pub fn controller_size<T: Real>(self) -> usize {
        match self {
            Subject::Lqr => core::mem::size_of::<Lqr<T>>(),
            Subject::FlLqr => core::mem::size_of::<FlLqr<T>>(),
            Subject::Nmpc => core::mem::size_of::<SuiteNmpc<T>>(),
            Subject::NmpcRti => core::mem::size_of::<SuiteRtiNmpc<T>>(),
            Subject::Geometric => core::mem::size_of::<Geometric<T>>(),
            Subject::PidCascade => core::mem::size_of::<PidCascade<T>>(),
        }
    }
}

/// What [`run_subject`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubjectReport<T> {
    /// Which controller.
    pub subject: Subject,
    /// The closed-loop run.
    pub recovery: RecoveryReport<T>,
    /// Relative residual of the CARE behind the controller's gains (the
    /// largest over the FL-LQR's axes; the NMPC's terminal weight).
    pub care_residual: T,
    /// `core::mem::size_of` of the controller.
    pub controller_size: usize,
    /// The bounds it was judged by.
    pub bounds: Bounds<T>,
}

impl<T: Real> SubjectReport<T> {
    /// The first bound violated (CARE residual included), or `None`.
    pub fn violation(&self) -> Option<&'static str> {
        if !(self.care_residual <= self.bounds.care_residual) {
            return Some("CARE residual");
        }
        self.recovery.violation(&self.bounds)
    }
}

/// Builds `subject`'s controller for `params` (solving its CAREs) and flies
/// its [`Subject::scenario`].
///
/// # Errors
///
/// Any error of the controller's construction, of the CARE or of
/// [`hover_recovery`](crate::hover_recovery).
pub fn run_subject<T: Real>(
    params: &Params<T>,
    subject: Subject,
) -> Result<SubjectReport<T>, ControlError> {
    run_subject_metered(params, subject, &mut NoMeter)
}

/// [`run_subject`], with every controller update measured on `meter`
/// ([`RecoveryReport::update_cost`](crate::RecoveryReport::update_cost)).
///
/// # Errors
///
/// As [`run_subject`].
#[cfg_attr(
    not(any(
        feature = "lqr",
        feature = "fl-lqr",
        feature = "nmpc",
        feature = "nmpc-rti",
        feature = "geometric",
        feature = "pid-cascade"
    )),
    allow(unused_variables)
)]
pub fn run_subject_metered<T: Real>(
    params: &Params<T>,
    subject: Subject,
    meter: &mut dyn Meter,
) -> Result<SubjectReport<T>, ControlError> {
    let scenario: HoverRecovery<T> = subject.scenario();
    // One frame per controller (not inlined together), so the stack needed
    // is that of the largest controller, not of all three.
    let flown: Result<(RecoveryReport<T>, T), ControlError> = match subject {
        #[cfg(feature = "lqr")]
        Subject::Lqr => run_lqr(params, &scenario, meter),
        #[cfg(feature = "fl-lqr")]
        Subject::FlLqr => run_fl_lqr(params, &scenario, meter),
        #[cfg(feature = "nmpc")]
        Subject::Nmpc => run_nmpc(params, &scenario, meter),
        #[cfg(feature = "nmpc-rti")]
        Subject::NmpcRti => run_nmpc_rti(params, &scenario, meter),
        #[cfg(any(feature = "geometric", feature = "pid-cascade"))]
        Subject::Geometric | Subject::PidCascade if subject.available() => {
            run_law(params, &scenario, subject, meter).map(|r| (r, T::zero()))
        }
        #[allow(unreachable_patterns)]
        _ => Err(ControlError::Config {
            reason: "subject not compiled in (cargo feature of quad-selftest)",
        }),
    };
    let (recovery, care_residual) = flown?;
    Ok(SubjectReport {
        subject,
        recovery,
        care_residual,
        controller_size: subject.controller_size::<T>(),
        bounds: subject.bounds(),
    })
}

/// The controllers without a CARE.
#[cfg(any(feature = "geometric", feature = "pid-cascade"))]
#[inline(never)]
fn run_law<T: Real>(
    params: &Params<T>,
    scenario: &HoverRecovery<T>,
    subject: Subject,
    meter: &mut dyn Meter,
) -> Result<RecoveryReport<T>, ControlError> {
    match subject {
        #[cfg(feature = "geometric")]
        Subject::Geometric => {
            let mut ctrl = Geometric::new(params, &GeometricGains::belkheiri())?;
            fly(params, scenario, &mut ctrl, meter)
        }
        #[cfg(not(feature = "pid-cascade"))]
        _ => Err(ControlError::Config {
            reason: "subject not compiled in (cargo feature of quad-selftest)",
        }),
        #[cfg(feature = "pid-cascade")]
        _ => {
            let rates = CascadeRates::new(c(1000.0), c(250.0), c(100.0));
            let mut ctrl = PidCascade::new(params, &PidCascadeGains::px4(), &rates)?;
            fly(params, scenario, &mut ctrl, meter)
        }
    }
}

/// Every subject flies through one `dyn Controller` instance of the
/// closed loop: one copy of its code in the firmware's flash instead of
/// one per controller (with five controllers, the copies no longer fit in
/// 256 KiB).
#[cfg(any(
    feature = "lqr",
    feature = "fl-lqr",
    feature = "nmpc",
    feature = "nmpc-rti",
    feature = "geometric",
    feature = "pid-cascade"
))]
fn fly<T: Real>(
    params: &Params<T>,
    scenario: &HoverRecovery<T>,
    ctrl: &mut dyn quad_control::Controller<T>,
    meter: &mut dyn Meter,
) -> Result<RecoveryReport<T>, ControlError> {
    scenario.run_metered(params, ctrl, meter)
}

#[cfg(feature = "lqr")]
#[inline(never)]
fn run_lqr<T: Real>(
    params: &Params<T>,
    scenario: &HoverRecovery<T>,
    meter: &mut dyn Meter,
) -> Result<(RecoveryReport<T>, T), ControlError> {
    let mut ctrl = Lqr::new(params, &LqrWeights::thesis())?;
    Ok((
        fly(params, scenario, &mut ctrl, meter)?,
        ctrl.care_residual(),
    ))
}

#[cfg(feature = "fl-lqr")]
#[inline(never)]
fn run_fl_lqr<T: Real>(
    params: &Params<T>,
    scenario: &HoverRecovery<T>,
    meter: &mut dyn Meter,
) -> Result<(RecoveryReport<T>, T), ControlError> {
    let w = Subject::fl_lqr_weights();
    let mut ctrl = FlLqr::new(params, &FlLqrGains::from_weights(&w)?)?;
    let mut res = T::zero();
    for wi in &w {
        res = res.max(axis_care_residual(wi)?);
    }
    Ok((fly(params, scenario, &mut ctrl, meter)?, res))
}

#[cfg(feature = "nmpc")]
#[inline(never)]
fn run_nmpc<T: Real>(
    params: &Params<T>,
    scenario: &HoverRecovery<T>,
    meter: &mut dyn Meter,
) -> Result<(RecoveryReport<T>, T), ControlError> {
    let cfg = NmpcConfig::standard(params);
    let (res, _) = hover_care(params, &cfg.q, &cfg.r)?;
    // The controller is used where it was built, inside the `Result`:
    // moving it out would cost another copy of it on the stack.
    let mut built = build_nmpc(params, &cfg);
    let ctrl = match &mut built {
        Ok(c) => c,
        Err(e) => return Err(*e),
    };
    Ok((fly(params, scenario, ctrl, meter)?, res))
}

/// The iteration caps [`nmpc_cap_costs`] measures the suite's NMPC at
/// (40 is [`NmpcConfig::standard`]'s).
#[cfg(feature = "nmpc")]
pub const NMPC_CAPS: [u32; 5] = [1, 2, 5, 10, 40];

/// One update of the suite's NMPC ([`SuiteNmpc`], N = [`NMPC_HORIZON`])
/// for each cap of [`NMPC_CAPS`]: its cost on `meter` and the iterations
/// it ran. Measured at the step onset, where the solver runs to its cap:
/// the second update (warm-started from the first, at `t = 0`) at the
/// standard recovery's initial state, `t = 0.01` s.
///
/// # Errors
///
/// As [`run_subject`] for [`Subject::Nmpc`].
#[cfg(feature = "nmpc")]
pub fn nmpc_cap_costs<T: Real>(
    params: &Params<T>,
    meter: &mut dyn Meter,
) -> Result<[(u64, u32); NMPC_CAPS.len()], ControlError> {
    let mut out = [(0, 0); NMPC_CAPS.len()];
    for (o, cap) in out.iter_mut().zip(NMPC_CAPS) {
        let mut cfg = NmpcConfig::standard(params);
        cfg.max_iterations = cap;
        *o = nmpc_update_cost(params, &cfg, meter)?;
    }
    Ok(out)
}

#[cfg(feature = "nmpc")]
#[inline(never)]
fn nmpc_update_cost<T: Real>(
    params: &Params<T>,
    cfg: &NmpcConfig<T>,
    meter: &mut dyn Meter,
) -> Result<(u64, u32), ControlError> {
    use quad_control::Controller;
    let s = HoverRecovery::<T>::standard();
    let mut built = build_nmpc(params, cfg);
    let ctrl = match &mut built {
        Ok(c) => c,
        Err(e) => return Err(*e),
    };
    ctrl.update(T::zero(), &s.x0, &s.reference)?;
    let start = meter.now();
    let r = ctrl.update(c(0.01), &s.x0, &s.reference);
    let end = meter.now();
    r?;
    Ok((meter.cost(start, end), ctrl.diagnostics().iterations))
}

/// Construction in a frame of its own, so its temporaries are gone before
/// the closed loop runs.
#[cfg(feature = "nmpc")]
#[inline(never)]
fn build_nmpc<T: Real>(
    params: &Params<T>,
    cfg: &NmpcConfig<T>,
) -> Result<SuiteNmpc<T>, ControlError> {
    SuiteNmpc::holding(params, cfg)
}

/// The RTI NMPC is built where it flies: an unconfigured controller in
/// this frame, configured in place by [`configure_nmpc_rti`] (its 25 KB
/// are never moved; built by value, `RtiNmpc::new` inlined into a
/// construction frame of 59,648 B).
#[cfg(feature = "nmpc-rti")]
#[inline(never)]
fn run_nmpc_rti<T: Real>(
    params: &Params<T>,
    scenario: &HoverRecovery<T>,
    meter: &mut dyn Meter,
) -> Result<(RecoveryReport<T>, T), ControlError> {
    let cfg = NmpcConfig::standard(params);
    let (res, _) = hover_care(params, &cfg.q, &cfg.r)?;
    let mut ctrl = SuiteRtiNmpc::unconfigured(params, HoldReference);
    configure_nmpc_rti(&mut ctrl, params, &cfg)?;
    Ok((fly(params, scenario, &mut ctrl, meter)?, res))
}

/// The configuration (the problem's CARE) in a frame of its own, gone
/// before the closed loop runs.
#[cfg(feature = "nmpc-rti")]
#[inline(never)]
fn configure_nmpc_rti<T: Real>(
    ctrl: &mut SuiteRtiNmpc<T>,
    params: &Params<T>,
    cfg: &NmpcConfig<T>,
) -> Result<(), ControlError> {
    ctrl.configure(params, cfg, &RtiOptions::default())
}
