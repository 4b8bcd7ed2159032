//! The `controllers` target: sequences of updates with arbitrary times,
//! states and references, against controllers designed once per airframe.
//!
//! Designing is slow (CAREs, the NMPC's terminal weight, the time-varying
//! LQR's synthesis) and is fuzzed by the `construction` target; here every
//! controller is designed once per airframe class ([`Suite::all`]) and
//! each input runs the one it picks on a fresh clone of that pristine
//! design. Nothing an input does is seen by the next one (no controller
//! holds shared or global state, and the clone is deep), so a crash
//! replays from its input alone.
//!
//! The contract checked: no panic; an `Ok` command is finite with rotor
//! speeds inside their limits (`allocation::within_limits`), and the wrench
//! it reports as achieved is the one its rotor speeds produce; a leaf
//! controller refuses a non-finite state or reference (an autopilot on its
//! first update, see [`Role::Held`]); `Err` is a typed error with a
//! message.

use super::allocator::{check_achieved, wrench};
use super::decode::Bytes;
use super::model::{message, state};
use crate::fixtures::airframes;
use nalgebra::{Vector3, Vector4};
use quad_control::allocation::within_limits;
use quad_control::autopilot::{Autopilot, AutopilotGains, AutopilotRates};
use quad_control::disturbance::ObserverConfig;
use quad_control::feedback_linearization::{FlLqr, FlLqrGains};
use quad_control::geometric::{Geometric, GeometricGains};
use quad_control::inverse_dynamics::{InverseDynamics, InverseDynamicsGains};
use quad_control::lqi::{DecentralizedLqi, Lqi, LqiWeights};
use quad_control::lqr::{DecentralizedLqr, Lqr, LqrWeights};
use quad_control::nmpc::{HoldReference, Nmpc, NmpcConfig};
use quad_control::observed::{DisturbanceFeedForward, Observed};
use quad_control::pid_cascade::{CascadeRates, PidCascade, PidCascadeGains};
use quad_control::setpoint::Level;
use quad_control::supervisor::{Supervisor, SwitchPolicy};
use quad_control::trajectory::Setpoint;
use quad_control::tvlqr::{TvLqr, TvLqrConfig};
use quad_control::{Command, ControlError, Controller, Limits, Reference};
use quad_model::{Params, State};
use std::cell::Cell;
use std::rc::Rc;
use std::sync::OnceLock;

/// NMPC horizon of the harness: short, so that an update stays cheap
/// (every code path of the solver is there at any horizon).
pub const NMPC_STEPS: usize = 5;

/// Iteration cap of the harness's NMPCs: the tight real-time budget
/// `NmpcConfig::standard` names (its 40 at most five times the cost of an
/// update far from the reference, where the fuzzer's states are, for the
/// same code: an iteration is the same at any count). Caps up to 64 are
/// the `construction` target's.
pub const NMPC_MAX_ITERATIONS: u32 = 8;

type NmpcHold = Nmpc<f64, NMPC_STEPS, HoldReference>;

/// Rate loop of the harness's autopilots, Hz.
pub const AUTOPILOT_RATE: f64 = 1000.0;

/// Outer-loop rate of the harness's autopilots, Hz: every second call, so
/// that the [`MAX_UPDATES`] of a case run the outer loop more than once and
/// propagate the set point in between.
pub const AUTOPILOT_OUTER_RATE: f64 = 500.0;

/// One of every controller, designed once per airframe and cloned for each
/// input (so that an input's result does not depend on the inputs before
/// it, and a crash replays from the input alone).
#[derive(Clone)]
pub struct Suite {
    /// The airframe.
    pub params: Params<f64>,
    lqr: Lqr<f64>,
    dlqr: DecentralizedLqr<f64>,
    fl: FlLqr<f64>,
    id: InverseDynamics<f64>,
    nmpc_wrench: NmpcHold,
    nmpc_rotors: NmpcHold,
    supervised: Supervisor<f64, NmpcHold, Lqr<f64>>,
    tvlqr: TvLqr,
    geometric: Geometric<f64>,
    cascade: PidCascade<f64>,
    /// Refused on the asymmetric airframe: its hover blocks with their
    /// integrals couple beyond the CARE's largest block (13 states).
    lqi: Result<Lqi<f64>, ControlError>,
    dlqi: DecentralizedLqi<f64>,
    nmpc_obs: Observed<f64, NmpcHold>,
    fl_obs: Observed<f64, FlLqr<f64>>,
    id_obs: Observed<f64, InverseDynamics<f64>>,
    tvlqr_obs: Observed<f64, TvLqr>,
    /// The LQR through each [`Level`], in the order of [`Level::ALL`].
    autopilots: [Autopilot<f64, Lqr<f64>>; 4],
}

/// Horizon of the harness's time-varying LQR plan, s.
pub const TVLQR_HORIZON: f64 = 1.0;

impl Suite {
    /// Designs every controller for `p`: the gains the simulator registers
    /// (thesis LQR weights, agile FL gains, published inverse-dynamics
    /// gains, the standard NMPC problem in wrench and in rotor-speed mode
    /// with [`NMPC_MAX_ITERATIONS`], the NMPC supervised by the LQR, the
    /// standard geometric gains, the PX4-style cascade at its PX4 rates,
    /// the LQIs with the weights the simulator flies under the thesis
    /// tuning, [`LqiWeights::offset_free`]), a time-varying LQR planned
    /// over [`TVLQR_HORIZON`] from half a metre off a set point, the NMPC
    /// (wrench), FL-LQR, inverse dynamics and time-varying LQR each under
    /// the standard disturbance observer (as the simulator's registry
    /// builds its `-obs` controllers), and the LQR flown through every
    /// setpoint [`Level`] by an [`Autopilot`] with the PX4 gains at
    /// [`AUTOPILOT_RATE`] and [`AUTOPILOT_OUTER_RATE`].
    ///
    /// # Panics
    /// If a design fails on a preset airframe (that is a bug too), except
    /// the centralized LQI, which may refuse with a typed error (see
    /// [`Suite`]'s field).
    pub fn new(p: &Params<f64>) -> Self {
        let lqr = Lqr::new(p, &LqrWeights::thesis()).expect("lqr");
        let cfg = NmpcConfig {
            max_iterations: NMPC_MAX_ITERATIONS,
            ..NmpcConfig::standard(p)
        };
        let nmpc_wrench = Nmpc::holding(p, &cfg).expect("nmpc");
        let nmpc_rotors =
            Nmpc::holding(p, &cfg.to_rotor_speeds(p).expect("rotor config")).expect("nmpc rotors");
        let setpoint = Setpoint::new(Vector3::new(0.0, 0.0, 1.0), 0.0).expect("setpoint");
        let start = State::at_rest(Vector3::new(0.5, -0.3, 0.7), 0.2);
        let tcfg = TvLqrConfig::new(p)
            .expect("tvlqr config")
            .with_max_iterations(2);
        let (tvlqr, _) =
            TvLqr::synthesize(p, &setpoint, &start, TVLQR_HORIZON, &tcfg).expect("tvlqr");
        let fl = FlLqr::new(p, &FlLqrGains::agile().expect("gains")).expect("fl-lqr");
        let id = InverseDynamics::new(p, &InverseDynamicsGains::published()).expect("id");
        let rates = AutopilotRates::new(AUTOPILOT_RATE, AUTOPILOT_OUTER_RATE).expect("rates");
        let autopilots = Level::ALL.map(|level| {
            Autopilot::new(p, lqr, level, &AutopilotGains::px4(), &rates).expect("autopilot")
        });
        Self {
            params: *p,
            lqr,
            dlqr: DecentralizedLqr::new(p, &LqrWeights::thesis()).expect("dlqr"),
            fl,
            id,
            nmpc_obs: observed(p, nmpc_wrench.clone()),
            nmpc_wrench: nmpc_wrench.clone(),
            nmpc_rotors,
            supervised: Supervisor::new(p, nmpc_wrench, lqr, &SwitchPolicy::default())
                .expect("supervisor"),
            tvlqr_obs: observed(p, tvlqr.clone()),
            tvlqr,
            geometric: Geometric::new(p, &GeometricGains::belkheiri()).expect("geometric"),
            cascade: PidCascade::new(p, &PidCascadeGains::px4(), &CascadeRates::px4())
                .expect("pid-cascade"),
            lqi: Lqi::new(p, &LqiWeights::offset_free()),
            dlqi: DecentralizedLqi::new(p, &LqiWeights::offset_free()).expect("dlqi"),
            fl_obs: observed(p, fl),
            id_obs: observed(p, id),
            autopilots,
        }
    }

    /// The suites of [`airframes`], built on first use.
    pub fn all() -> &'static [Suite; 2] {
        static SUITES: OnceLock<[Suite; 2]> = OnceLock::new();
        SUITES.get_or_init(|| {
            let [a, b] = airframes();
            [Suite::new(&a), Suite::new(&b)]
        })
    }
}

/// `inner` under the standard disturbance observer of `p`.
///
/// # Panics
/// If the observer refuses its standard configuration (a bug).
fn observed<C: Controller<f64> + DisturbanceFeedForward<f64>>(
    p: &Params<f64>,
    inner: C,
) -> Observed<f64, C> {
    Observed::new(p, &ObserverConfig::standard(p), inner).expect("observer")
}

/// A primary controller that returns whatever the test sets in its cell
/// (anything at all, so that every check of the supervisor is exercised).
/// The cell is shared because a supervisor hands out its primary only
/// immutably.
#[derive(Clone, Debug)]
pub struct Scripted(pub Rc<Cell<Result<Command<f64>, ControlError>>>);

impl Controller<f64> for Scripted {
    fn update(
        &mut self,
        _t: f64,
        _state: &State<f64>,
        _reference: &Reference<f64>,
    ) -> Result<Command<f64>, ControlError> {
        self.0.get()
    }

    fn name(&self) -> &'static str {
        "scripted"
    }
}

/// One update's arguments.
#[derive(Clone, Copy, Debug)]
pub struct Update {
    /// Time, s.
    pub t: f64,
    /// Measured state.
    pub state: State<f64>,
    /// Reference sample.
    pub reference: Reference<f64>,
    /// What the scripted primary returns at this update.
    pub scripted: Result<Command<f64>, ControlError>,
}

fn vec3(b: &mut Bytes, spread: f64) -> Vector3<f64> {
    Vector3::from_fn(|_, _| b.near(0.0, spread))
}

/// A reference sample near hover at (0, 0, 1).
pub fn reference(b: &mut Bytes) -> Reference<f64> {
    Reference {
        position: Vector3::new(b.near(0.0, 2.0), b.near(0.0, 2.0), b.near(1.0, 2.0)),
        velocity: vec3(b, 2.0),
        acceleration: vec3(b, 3.0),
        jerk: vec3(b, 5.0),
        snap: vec3(b, 10.0),
        yaw: b.near(0.0, 4.0),
        yaw_rate: b.near(0.0, 1.0),
        yaw_acceleration: b.near(0.0, 1.0),
    }
}

fn scripted(b: &mut Bytes, mg: f64) -> Result<Command<f64>, ControlError> {
    if b.byte() % 8 == 7 {
        return Err(ControlError::Solver {
            reason: "scripted failure",
        });
    }
    let demanded = wrench(b, mg);
    let achieved = wrench(b, mg);
    Ok(Command {
        wrench: demanded,
        achieved,
        rotor_speeds: Vector4::from_fn(|_, _| b.near(250.0, 300.0)),
        limits: Limits::default(),
    })
}

/// What a command is checked against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// A controller of quad-control: it must refuse a non-finite state or
    /// reference, and the wrench it reports as achieved is the one its
    /// rotor speeds produce.
    Leaf,
    /// A supervisor over leaf controllers: may answer a non-finite state
    /// from its own memory (a held command), otherwise as a leaf.
    Supervisor,
    /// A supervisor over the scripted primary, which may lie about the
    /// wrench it achieved; the supervisor checks finiteness and limits, not
    /// that (its documented checks), so only those are required.
    Scripted,
    /// An outer controller flown through an [`Autopilot`]: a leaf on its
    /// first update (the outer loop always runs then); later, between
    /// outer updates, it answers from the set point it holds without
    /// looking at the reference, and passes the outer controller's held
    /// command through a non-finite state, so only a supervisor's checks
    /// apply. [`drive`] makes the first update a leaf's.
    Held,
}

/// Checks one controller's result: `Ok` => rotor speeds finite and within
/// limits, wrenches finite, and what [`Role`] adds; `Err` => a message.
pub fn check_command(
    name: &str,
    p: &Params<f64>,
    u: &Update,
    result: &Result<Command<f64>, ControlError>,
    role: Role,
) {
    match result {
        Ok(cmd) => {
            if role == Role::Leaf {
                assert!(
                    u.state.is_finite() && u.reference.is_finite(),
                    "{name} accepted a non-finite state or reference: {u:?}"
                );
            }
            assert!(
                within_limits(p, &cmd.rotor_speeds),
                "{name}: rotor speeds outside the limits or non-finite: {:?}",
                cmd.rotor_speeds
            );
            assert!(
                cmd.wrench.is_finite() && cmd.achieved.is_finite(),
                "{name}: non-finite wrench in {cmd:?}"
            );
            if role != Role::Scripted {
                check_achieved(p, &cmd.rotor_speeds, &cmd.achieved, name);
            }
        }
        Err(e) => {
            message(e);
        }
    }
}

/// The controllers of a [`Suite`], in the order a case picks them by (new
/// ones at the end, so that a corpus input's first byte below the old
/// count still picks the controller it was written for).
pub const CONTROLLERS: [&str; 21] = [
    "lqr",
    "dlqr",
    "fl-lqr",
    "id",
    "nmpc (wrench)",
    "nmpc (rotors)",
    "tvlqr",
    "supervisor (nmpc, lqr)",
    "supervisor (scripted, lqr)",
    "geometric",
    "pid-cascade",
    "lqi",
    "dlqi",
    "nmpc-obs (wrench)",
    "fl-lqr-obs",
    "id-obs",
    "tvlqr-obs",
    "autopilot (lqr@rotor-speeds)",
    "autopilot (lqr@normalized-wrench)",
    "autopilot (lqr@ctbr)",
    "autopilot (lqr@thrust-attitude)",
];

/// Index in [`CONTROLLERS`] of the first autopilot (then one per
/// [`Level::ALL`]).
const FIRST_AUTOPILOT: usize = 17;

/// Most updates one case runs.
pub const MAX_UPDATES: usize = 4;

/// A case of the `controllers` target: which controller, which airframe,
/// and one to [`MAX_UPDATES`] updates in a row (warm starts, integrators,
/// switching and the held command are state).
#[derive(Clone, Debug)]
pub struct ControllersCase {
    /// Index into [`CONTROLLERS`].
    pub controller: usize,
    /// Index into [`airframes`].
    pub airframe: usize,
    /// The updates.
    pub updates: Vec<Update>,
}

impl ControllersCase {
    /// Decodes a controller, an airframe and the updates, nominally 10 ms
    /// apart (each time, state and reference may be anything).
    pub fn decode(b: &mut Bytes) -> Self {
        let controller = b.choose(CONTROLLERS.len());
        let airframe = b.choose(2);
        let mg = {
            let p = &airframes()[airframe];
            p.mass() * p.gravity()
        };
        let n = 1 + b.choose(MAX_UPDATES);
        let updates = (0..n)
            .map(|k| Update {
                t: b.near(0.01 * k as f64, 0.5),
                state: state(b),
                reference: reference(b),
                scripted: scripted(b, mg),
            })
            .collect();
        Self {
            controller,
            airframe,
            updates,
        }
    }
}

/// What one controller answered to each update.
pub type Trace = Vec<Result<Command<f64>, ControlError>>;

/// Runs `ctrl` through the updates, checking each result as `role` (the
/// first as [`Role::Leaf`] when `role` is [`Role::Held`]).
pub fn drive(
    name: &str,
    p: &Params<f64>,
    ctrl: &mut dyn Controller<f64>,
    updates: &[Update],
    role: Role,
) -> Trace {
    updates
        .iter()
        .enumerate()
        .map(|(i, u)| {
            let r = ctrl.update(u.t, &u.state, &u.reference);
            let role = if role == Role::Held && i == 0 {
                Role::Leaf
            } else {
                role
            };
            check_command(name, p, u, &r, role);
            r
        })
        .collect()
}

/// Runs controller `k` of [`CONTROLLERS`], cloned from `suite`, through
/// the updates and returns its answers.
///
/// # Panics
/// When a check fails, and for `k >= CONTROLLERS.len()`.
pub fn check_controller(suite: &Suite, k: usize, updates: &[Update]) -> Trace {
    let p = &suite.params;
    let name = CONTROLLERS[k];
    match k {
        0 => drive(name, p, &mut suite.lqr.clone(), updates, Role::Leaf),
        1 => drive(name, p, &mut suite.dlqr.clone(), updates, Role::Leaf),
        2 => drive(name, p, &mut suite.fl.clone(), updates, Role::Leaf),
        3 => drive(name, p, &mut suite.id.clone(), updates, Role::Leaf),
        4 => drive(name, p, &mut suite.nmpc_wrench.clone(), updates, Role::Leaf),
        5 => drive(name, p, &mut suite.nmpc_rotors.clone(), updates, Role::Leaf),
        6 => drive(name, p, &mut suite.tvlqr.clone(), updates, Role::Leaf),
        7 => drive(
            name,
            p,
            &mut suite.supervised.clone(),
            updates,
            Role::Supervisor,
        ),
        8 => {
            // Whatever the scripted primary returns, the supervisor's
            // command is either the primary's when that passed every
            // check, or the fallback's, or an error.
            let script = Rc::new(Cell::new(Err(ControlError::Solver { reason: "unset" })));
            let mut sup = Supervisor::new(
                p,
                Scripted(Rc::clone(&script)),
                suite.lqr,
                &SwitchPolicy::default(),
            )
            .expect("supervisor");
            updates
                .iter()
                .map(|u| {
                    script.set(u.scripted);
                    let r = sup.update(u.t, &u.state, &u.reference);
                    check_command(name, p, u, &r, Role::Scripted);
                    r
                })
                .collect()
        }
        9 => drive(name, p, &mut suite.geometric.clone(), updates, Role::Leaf),
        10 => drive(name, p, &mut suite.cascade.clone(), updates, Role::Leaf),
        11 => match &suite.lqi {
            Ok(c) => drive(name, p, &mut c.clone(), updates, Role::Leaf),
            Err(e) => {
                message(e);
                vec![Err(*e); updates.len()]
            }
        },
        12 => drive(name, p, &mut suite.dlqi.clone(), updates, Role::Leaf),
        13 => drive(name, p, &mut suite.nmpc_obs.clone(), updates, Role::Leaf),
        14 => drive(name, p, &mut suite.fl_obs.clone(), updates, Role::Leaf),
        15 => drive(name, p, &mut suite.id_obs.clone(), updates, Role::Leaf),
        16 => drive(name, p, &mut suite.tvlqr_obs.clone(), updates, Role::Leaf),
        FIRST_AUTOPILOT..=20 => {
            let mut ap = suite.autopilots[k - FIRST_AUTOPILOT];
            drive(name, p, &mut ap, updates, Role::Held)
        }
        _ => panic!("no controller {k}"),
    }
}

/// Runs every controller of `suite`, each on its own clone, through the
/// updates (the property tests' way; a fuzz input runs one).
pub fn check_controllers(suite: &Suite, updates: &[Update]) -> Vec<Trace> {
    (0..CONTROLLERS.len())
        .map(|k| check_controller(suite, k, updates))
        .collect()
}

/// Runs a decoded case and returns its controller's answers.
pub fn run_controllers(case: &ControllersCase) -> Trace {
    check_controller(&Suite::all()[case.airframe], case.controller, &case.updates)
}

/// Decodes and runs one `controllers` input.
pub fn fuzz_controllers(data: &[u8]) {
    run_controllers(&ControllersCase::decode(&mut Bytes::new(data)));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// An input for controller `pick`: mostly zero bytes (nominal
    /// numbers: hover-like states the controllers answer), the rest
    /// random, eight updates.
    fn bytes(rng: &mut Rng, pick: usize) -> Vec<u8> {
        let mut v: Vec<u8> = (0..600)
            .map(|_| {
                if rng.unit() < 0.6 {
                    0
                } else {
                    rng.next_u64() as u8
                }
            })
            .collect();
        v[0] = pick as u8;
        v[2] = 7;
        v
    }

    #[test]
    fn autopilot_names_follow_the_levels() {
        for (i, level) in Level::ALL.iter().enumerate() {
            let name = CONTROLLERS[FIRST_AUTOPILOT + i];
            assert!(name.ends_with(&format!("@{level})")), "{name}");
        }
        assert_eq!(FIRST_AUTOPILOT + Level::ALL.len(), CONTROLLERS.len());
    }

    /// Nothing of one input reaches the next: an input run again after
    /// others (on the same pristine controller) gives the same answers, so
    /// a crash replays from its input alone.
    #[test]
    fn an_input_answers_the_same_after_other_inputs() {
        let mut rng = Rng::new(0xc0ffee);
        for (k, name) in CONTROLLERS.iter().enumerate() {
            let (a, b) = (bytes(&mut rng, k), bytes(&mut rng, k));
            let case = |d: &[u8]| ControllersCase::decode(&mut Bytes::new(d));
            assert_eq!(case(&a).controller, k);
            let first = run_controllers(&case(&a));
            run_controllers(&case(&b));
            assert_eq!(run_controllers(&case(&a)), first, "{name}");
        }
    }
}
