//! The controller registry: a name to a constructor from the scenario, the
//! airframe the controller believes and the trajectory.
//!
//! [`Registry::builtin`] holds every controller of quad-control. A name
//! that is not registered is unknown: [`SimError::UnknownController`]
//! lists the ones that are.
//! Library users add their own with [`Registry::register`].

use crate::error::SimError;
use crate::flown::SimController;
use crate::scenario::SharedTrajectory;
use crate::scenario::{Scenario, Tuning};
use quad_control::disturbance::ObserverConfig;
use quad_control::feedback_linearization::{FlLqr, FlLqrGains};
use quad_control::geometric::{Geometric, GeometricGains};
use quad_control::inverse_dynamics::{InverseDynamics, InverseDynamicsGains};
use quad_control::lqi::{DecentralizedLqi, Lqi, LqiWeights};
use quad_control::lqr::{DecentralizedLqr, Lqr, LqrWeights};
use quad_control::nmpc::{Nmpc, NmpcConfig, RtiNmpc, RtiOptions, Tracking};
use quad_control::observed::{DisturbanceFeedForward, Observed};
use quad_control::pid_cascade::{CascadeRates, PidCascade, PidCascadeGains};
use quad_control::supervisor::{Supervisor, SwitchPolicy};
use quad_control::trajectory::{Trajectory, TrajectoryError};
use quad_control::tvlqr::{TvLqr, TvLqrConfig};
use quad_control::{ControlError, Reference};
use quad_model::Params;

/// What a constructor gets.
pub struct ControllerSetup<'a> {
    /// The scenario being run (its tuning, rates, duration).
    pub scenario: &'a Scenario,
    /// The airframe the controller is designed for (may differ from the plant).
    pub believed: &'a Params<f64>,
    /// The trajectory it will track (time-varying designs precompute along it).
    pub trajectory: &'a dyn Trajectory<f64>,
    /// The controller's update period, s (zero-order hold in between).
    pub period: f64,
}

/// A constructor.
pub type BuildFn = fn(&ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError>;

/// One registered controller.
#[derive(Clone, Copy)]
pub struct ControllerEntry {
    /// The name used on the command line and in tables.
    pub name: &'static str,
    /// One line on what it is.
    pub summary: &'static str,
    /// Update rate used when the scenario does not set one, Hz.
    pub default_rate: f64,
    /// The constructor.
    pub build: BuildFn,
}

impl std::fmt::Debug for ControllerEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ControllerEntry")
            .field("name", &self.name)
            .field("default_rate", &self.default_rate)
            .finish_non_exhaustive()
    }
}

/// Name -> constructor.
#[derive(Clone, Debug, Default)]
pub struct Registry {
    entries: Vec<ControllerEntry>,
}

/// The LQR weights of a tuning: Belkheiri's on Belkheiri scenarios, the
/// thesis's elsewhere.
pub(crate) fn lqr_weights(tuning: Tuning) -> LqrWeights<f64> {
    match tuning {
        Tuning::Belkheiri => LqrWeights::belkheiri(),
        Tuning::Thesis | Tuning::Beniak => LqrWeights::thesis(),
    }
}

fn build_lqr(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    Ok(Box::new(Lqr::new(
        s.believed,
        &lqr_weights(s.scenario.tuning),
    )?))
}

fn build_dlqr(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    Ok(Box::new(DecentralizedLqr::new(
        s.believed,
        &lqr_weights(s.scenario.tuning),
    )?))
}

/// The thesis tuning flies [`LqiWeights::offset_free`], the thesis's `Q`
/// stiffened so that the integrals remove a constant disturbance within
/// 3 s of a step (issue 16's `step-1m-heavy` target).
fn lqi_weights(tuning: Tuning) -> LqiWeights<f64> {
    match tuning {
        Tuning::Belkheiri => LqiWeights::belkheiri(),
        Tuning::Thesis | Tuning::Beniak => LqiWeights::offset_free(),
    }
}

fn build_lqi(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    Ok(Box::new(Lqi::new(
        s.believed,
        &lqi_weights(s.scenario.tuning),
    )?))
}

fn build_dlqi(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    Ok(Box::new(DecentralizedLqi::new(
        s.believed,
        &lqi_weights(s.scenario.tuning),
    )?))
}

fn fl_lqr(s: &ControllerSetup<'_>) -> Result<FlLqr<f64>, ControlError> {
    let gains = match s.scenario.tuning {
        Tuning::Belkheiri => FlLqrGains::belkheiri()?,
        // The thesis's printed FL gains leave a -0.14 rad/s attitude pole
        // and drift away in closed loop; fly the agile preset instead.
        Tuning::Thesis | Tuning::Beniak => FlLqrGains::agile()?,
    };
    FlLqr::new(s.believed, &gains)
}

fn build_fl_lqr(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    Ok(Box::new(fl_lqr(s)?))
}

fn id(s: &ControllerSetup<'_>) -> Result<InverseDynamics<f64>, ControlError> {
    InverseDynamics::new(s.believed, &InverseDynamicsGains::published())
}

fn build_id(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    Ok(Box::new(id(s)?))
}

/// `inner` with the disturbance observer of the believed airframe
/// ([`ObserverConfig::standard`]) feeding its estimate forward.
fn observed<C>(s: &ControllerSetup<'_>, inner: C) -> Result<Box<dyn SimController>, ControlError>
where
    C: SimController + DisturbanceFeedForward<f64> + 'static,
{
    observed_with(s, &ObserverConfig::standard(s.believed), inner)
}

fn observed_with<C>(
    s: &ControllerSetup<'_>,
    cfg: &ObserverConfig<f64>,
    inner: C,
) -> Result<Box<dyn SimController>, ControlError>
where
    C: SimController + DisturbanceFeedForward<f64> + 'static,
{
    Ok(Box::new(Observed::new(s.believed, cfg, inner)?))
}

/// Torque bandwidth of the observer of `nmpc-obs`, rad/s (the force keeps
/// the standard 10 rad/s). A wrong inertia shows as a roll/pitch torque
/// estimate proportional to the commanded torque, which the NMPC then
/// holds constant over its horizon; 5 rad/s keeps that estimate about a
/// decade below the attitude loop's 2 Hz. With the body-rate weight of
/// [`NMPC_OBS_RATE_WEIGHT`] the 200 dispersed runs of
/// `tests/integration/observer.rs` settle alike at 2.5, 5 and 10 rad/s
/// (worst error over 5 to 6 s 0.36, 0.37 and 0.37 mm); with the standard
/// weight no bandwidth was safe (1 rad/s with a 100-iteration cap left
/// one run swinging by 7.9 cm), see there.
pub const NMPC_OBS_TORQUE_BANDWIDTH: f64 = 5.0;

fn build_fl_lqr_obs(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    observed(s, fl_lqr(s)?)
}

fn build_id_obs(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    observed(s, id(s)?)
}

/// Weight of `nmpc-obs` on each body rate `p`, `q`, `r` in the NMPC's
/// stage cost, per (rad/s)^2: four times [`NmpcConfig::standard`]'s 0.1.
///
/// With the standard 0.1 the gradient NMPC, whose solves are capped, has
/// a second attractor besides the hover: a roll/pitch coning of about
/// 0.2 rad and 2.5 rad/s at 2 Hz (with a yaw swing). Its problems there
/// are so badly conditioned that every solve ends at the cap with damped
/// projected steps (step lengths 0.01 to 1, costs of 5 to 15 left at 2 cm
/// errors; the same solve run for 4000 iterations still moves the first
/// torque by 0.2 N m), and the lagging plans keep the coning going. The
/// 1 m step's transient (tilt 0.5 rad, every solve capped for the first
/// second) falls into it or not by a hair. On the 200 dispersed plants of
/// `tests/integration/observer.rs` (the caught draws mostly with the
/// inertia 16 to 27 % above the believed) which runs are caught changes
/// with the last bits of the CARE's `P`, with the torque bandwidth
/// (5 rad/s: 1 caught, 10: 5, 2: 1, 1 with a 100-iteration cap: 1) and
/// with the cap (100 iterations: 9; 300 to 1000 free run 116 of it); the
/// plain `nmpc` shows it too (4 runs still swinging at 5 to 6 s).
///
/// Damping the body rates four times more removes it: no run swings
/// (largest rate over 5 to 6 s below 0.1 rad/s) at caps of 20, 30, 40 and
/// 100 and torque bandwidths of 2.5, 5 and 10 rad/s; the transient peaks
/// at 0.34 rad instead of 0.5 and its solves stop capping after about
/// 1.5 s (run 88; at 0.1 they capped for good). Twice the weight was not
/// enough margin (a 30-iteration cap caught 2 runs). The plain `nmpc`
/// keeps the standard weights, which the benchmarks and the IPOPT
/// comparison are measured on.
pub const NMPC_OBS_RATE_WEIGHT: f64 = 0.4;

fn build_nmpc_obs(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    let mut obs = ObserverConfig::standard(s.believed);
    obs.torque_bandwidth = NMPC_OBS_TORQUE_BANDWIDTH;
    let mut cfg = NmpcConfig::standard(s.believed);
    for i in 9..12 {
        cfg.q[(i, i)] = NMPC_OBS_RATE_WEIGHT;
    }
    observed_with(s, &obs, nmpc_with(s, &cfg)?)
}

fn build_tvlqr_obs(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    observed(s, tvlqr(s)?)
}

fn build_geometric(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    let gains = match s.scenario.tuning {
        Tuning::Beniak => GeometricGains::beniak(),
        Tuning::Belkheiri | Tuning::Thesis => GeometricGains::belkheiri(),
    };
    Ok(Box::new(Geometric::new(s.believed, &gains)?))
}

/// Attitude- and position-loop rates of the registered cascade, Hz (its
/// rate loop runs at the controller rate).
pub const CASCADE_LOOP_RATES: (f64, f64) = (250.0, 100.0);

fn build_pid_cascade(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    let (attitude, position) = CASCADE_LOOP_RATES;
    let rates = CascadeRates::new(1.0 / s.period, attitude, position);
    Ok(Box::new(PidCascade::new(
        s.believed,
        &PidCascadeGains::px4(),
        &rates,
    )?))
}

/// The scenario's trajectory as an owned [`Trajectory`] for controllers
/// that keep one (the NMPC samples it over its horizon).
#[derive(Clone)]
pub struct OwnedTrajectory(pub SharedTrajectory);

impl Trajectory<f64> for OwnedTrajectory {
    fn sample(&self, t: f64) -> Result<Reference<f64>, TrajectoryError> {
        self.0.sample(t)
    }
    fn duration(&self) -> Option<f64> {
        self.0.duration()
    }
    fn name(&self) -> &'static str {
        self.0.name()
    }
}

/// Prediction steps of the registered NMPC (20 x 0.05 s = 1 s ahead).
pub const NMPC_HORIZON: usize = 20;

/// The registered NMPC.
type RegisteredNmpc = Nmpc<f64, NMPC_HORIZON, Tracking<OwnedTrajectory>>;

fn nmpc(s: &ControllerSetup<'_>) -> Result<RegisteredNmpc, ControlError> {
    nmpc_with(s, &NmpcConfig::standard(s.believed))
}

/// The registered NMPC with the configuration `cfg`.
fn nmpc_with(
    s: &ControllerSetup<'_>,
    cfg: &NmpcConfig<f64>,
) -> Result<RegisteredNmpc, ControlError> {
    let tr = OwnedTrajectory(s.scenario.trajectory.clone());
    Nmpc::tracking(s.believed, cfg, tr)
}

fn build_nmpc(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    Ok(Box::new(nmpc(s)?))
}

/// The same problem as `nmpc`, solved by one Gauss-Newton SQP iteration in
/// real-time-iteration form per update.
fn build_nmpc_rti(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    let cfg = NmpcConfig::standard(s.believed);
    let tr = OwnedTrajectory(s.scenario.trajectory.clone());
    let c: RtiNmpc<f64, NMPC_HORIZON, _> =
        RtiNmpc::tracking(s.believed, &cfg, &RtiOptions::default(), tr)?;
    Ok(Box::new(c))
}

/// The LQR the supervised entries fall back to: the centralized hover LQR
/// with the scenario's weights, the simplest controller that recovers from
/// large tilts on every shipped airframe.
fn fallback_lqr(s: &ControllerSetup<'_>) -> Result<Lqr<f64>, ControlError> {
    Lqr::new(s.believed, &lqr_weights(s.scenario.tuning))
}

fn build_nmpc_sup(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    Ok(Box::new(Supervisor::new(
        s.believed,
        nmpc(s)?,
        fallback_lqr(s)?,
        &SwitchPolicy::default(),
    )?))
}

fn build_fl_lqr_sup(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    Ok(Box::new(Supervisor::new(
        s.believed,
        fl_lqr(s)?,
        fallback_lqr(s)?,
        &SwitchPolicy::default(),
    )?))
}

/// How far past the scenario's end the time-varying LQR plans: its
/// Riccati recursion ends with `R(T) = 0`, so the gains fade over the last
/// few tenths of a second of a plan, and it refuses to command past it.
pub const TVLQR_PLAN_MARGIN: f64 = 0.5;

fn build_tvlqr(s: &ControllerSetup<'_>) -> Result<Box<dyn SimController>, ControlError> {
    Ok(Box::new(tvlqr(s)?))
}

fn tvlqr(s: &ControllerSetup<'_>) -> Result<TvLqr, ControlError> {
    let mut cfg = TvLqrConfig::new(s.believed)?;
    // The schedule's grid is the rate the engine runs the controller at.
    cfg.control_period = s.period;
    let (c, _report) = TvLqr::synthesize(
        s.believed,
        s.trajectory,
        &s.scenario.initial,
        s.scenario.duration + TVLQR_PLAN_MARGIN,
        &cfg,
    )?;
    Ok(c)
}

impl Registry {
    /// No controllers (add some with [`Registry::register`]).
    pub fn empty() -> Self {
        Self::default()
    }

    /// Every controller of quad-control:
    ///
    /// - `lqr`: centralized LQR on the hover linearization (thesis 2.1,
    ///   Belkheiri III.A); Belkheiri's weights on Belkheiri scenarios, the
    ///   thesis's elsewhere;
    /// - `dlqr`: Belkheiri's decentralized LQR (III.B), same weights;
    /// - `fl-lqr`: feedback linearization with LQR outer loops (thesis 2.2,
    ///   Belkheiri III.C); Belkheiri's Table II gains on Belkheiri scenarios,
    ///   [`FlLqrGains::agile`] elsewhere (the thesis's printed gains drift
    ///   away in closed loop);
    /// - `id`: Beniak and Gudzenko's inverse dynamics with the published
    ///   coefficients;
    /// - `tvlqr`: Beniak and Gudzenko's time-varying LQR along the
    ///   scenario's trajectory, synthesised at construction by iterative
    ///   LQR from the inverse-dynamics run on the believed airframe, planned
    ///   [`TVLQR_PLAN_MARGIN`] past the scenario's end, at 200 Hz;
    /// - `nmpc`: the thesis's nonlinear MPC (section 2.3) with the
    ///   workspace's standard problem, a 20-step horizon of 0.05 s sampled
    ///   from the trajectory, re-solved at 100 Hz;
    /// - `geometric`: Lee, Leok and McClamroch's SE(3) tracking control
    ///   with the flatness feed-forward, [`GeometricGains::beniak`] on
    ///   Beniak scenarios and [`GeometricGains::belkheiri`] elsewhere;
    /// - `pid-cascade`: the PX4-style P/PID cascade with
    ///   [`PidCascadeGains::px4`], its rate loop at the controller rate
    ///   (1 kHz by default), attitude and position loops at the nearest
    ///   divisors of [`CASCADE_LOOP_RATES`];
    /// - `nmpc-sup`, `fl-lqr-sup`: the NMPC and the FL-LQR inside a
    ///   [`Supervisor`] with the default envelope (1 rad tilt, 0.1 s hold of
    ///   the last good command on a non-finite state estimate) that falls
    ///   back to `lqr`;
    /// - `nmpc-obs`, `fl-lqr-obs`, `id-obs`, `tvlqr-obs`: the NMPC, the
    ///   FL-LQR, inverse dynamics and the time-varying LQR inside
    ///   [`Observed`], the momentum-based disturbance observer of the
    ///   believed airframe ([`ObserverConfig::standard`], 10 rad/s; the
    ///   NMPC's torque estimate at [`NMPC_OBS_TORQUE_BANDWIDTH`]) feeding
    ///   its force and torque estimate forward at each update; the NMPC
    ///   of `nmpc-obs` weights the body rates by [`NMPC_OBS_RATE_WEIGHT`].
    pub fn builtin() -> Self {
        let mut r = Self::empty();
        r.register(ControllerEntry {
            name: "lqr",
            summary: "centralized LQR on the hover linearization (thesis 2.1, Belkheiri III.A)",
            default_rate: 1000.0,
            build: build_lqr,
        });
        r.register(ControllerEntry {
            name: "dlqr",
            summary: "decentralized LQR, four decoupled subsystems (Belkheiri III.B)",
            default_rate: 1000.0,
            build: build_dlqr,
        });
        r.register(ControllerEntry {
            name: "lqi",
            summary: "centralized LQR with position and yaw integral action (LQI)",
            default_rate: 1000.0,
            build: build_lqi,
        });
        r.register(ControllerEntry {
            name: "dlqi",
            summary: "decentralized LQR with position and yaw integral action",
            default_rate: 1000.0,
            build: build_dlqi,
        });
        r.register(ControllerEntry {
            name: "fl-lqr",
            summary: "feedback linearization with LQR outer loops (thesis 2.2, Belkheiri III.C)",
            default_rate: 1000.0,
            build: build_fl_lqr,
        });
        r.register(ControllerEntry {
            name: "id",
            summary: "inverse dynamics with the published coefficients (Beniak and Gudzenko)",
            default_rate: 1000.0,
            build: build_id,
        });
        r.register(ControllerEntry {
            name: "tvlqr",
            summary:
                "time-varying LQR along the trajectory, by iterative LQR (Beniak and Gudzenko 3.2)",
            default_rate: 200.0,
            build: build_tvlqr,
        });
        r.register(ControllerEntry {
            name: "nmpc",
            summary: "nonlinear MPC by projected gradient, soft roll/pitch limits (thesis 2.3)",
            default_rate: 100.0,
            build: build_nmpc,
        });
        r.register(ControllerEntry {
            name: "nmpc-rti",
            summary: "the NMPC's problem by Gauss-Newton SQP, real-time iteration, Riccati QP",
            default_rate: 100.0,
            build: build_nmpc_rti,
        });
        r.register(ControllerEntry {
            name: "geometric",
            summary:
                "geometric SE(3) tracking with flatness feed-forward (Lee, Leok, McClamroch 2010)",
            default_rate: 1000.0,
            build: build_geometric,
        });
        r.register(ControllerEntry {
            name: "pid-cascade",
            summary: "PX4-style P/PID cascade, tilt-prioritized attitude (Brescianini et al. 2013)",
            default_rate: 1000.0,
            build: build_pid_cascade,
        });
        r.register(ControllerEntry {
            name: "nmpc-sup",
            summary: "the NMPC supervised: LQR fallback on error, bad command or 1 rad tilt",
            default_rate: 100.0,
            build: build_nmpc_sup,
        });
        r.register(ControllerEntry {
            name: "fl-lqr-sup",
            summary: "the FL-LQR supervised: LQR fallback on error, bad command or 1 rad tilt",
            default_rate: 1000.0,
            build: build_fl_lqr_sup,
        });
        r.register(ControllerEntry {
            name: "nmpc-obs",
            summary: "the NMPC with the disturbance observer's force and torque fed forward",
            default_rate: 100.0,
            build: build_nmpc_obs,
        });
        r.register(ControllerEntry {
            name: "fl-lqr-obs",
            summary: "the FL-LQR with the disturbance observer's force and torque fed forward",
            default_rate: 1000.0,
            build: build_fl_lqr_obs,
        });
        r.register(ControllerEntry {
            name: "id-obs",
            summary:
                "inverse dynamics with the disturbance observer's force and torque fed forward",
            default_rate: 1000.0,
            build: build_id_obs,
        });
        r.register(ControllerEntry {
            name: "tvlqr-obs",
            summary:
                "the time-varying LQR with the observer's thrust-axis force and torque fed forward",
            default_rate: 200.0,
            build: build_tvlqr_obs,
        });
        r
    }

    /// Adds `entry`, replacing a registered one of the same name.
    pub fn register(&mut self, entry: ControllerEntry) {
        match self.entries.iter_mut().find(|e| e.name == entry.name) {
            Some(e) => *e = entry,
            None => self.entries.push(entry),
        }
    }

    /// The registered names, in registration order.
    pub fn names(&self) -> Vec<String> {
        self.entries.iter().map(|e| e.name.to_string()).collect()
    }

    /// Every entry.
    pub fn entries(&self) -> &[ControllerEntry] {
        &self.entries
    }

    /// The entry called `name`, or [`SimError::UnknownController`].
    pub fn get(&self, name: &str) -> Result<&ControllerEntry, SimError> {
        self.entries
            .iter()
            .find(|e| e.name == name)
            .ok_or_else(|| SimError::UnknownController {
                name: name.to_string(),
                available: self.names(),
            })
    }

    /// Builds controller `name` for `scenario` at `rate` Hz.
    pub fn build(
        &self,
        name: &str,
        scenario: &Scenario,
        rate: f64,
    ) -> Result<Box<dyn SimController>, SimError> {
        let entry = self.get(name)?;
        let setup = ControllerSetup {
            scenario,
            believed: &scenario.believed,
            trajectory: &*scenario.trajectory,
            period: 1.0 / rate,
        };
        (entry.build)(&setup).map_err(|error| SimError::ControllerSetup {
            controller: name.to_string(),
            error,
        })
    }
}
