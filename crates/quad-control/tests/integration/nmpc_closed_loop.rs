//! The NMPC in closed loop on the nonlinear plant: hover recovery, steps,
//! the Beniak circle, the soft tilt limit, a long horizon, and what the
//! default iteration cap costs in tracking. (The sweep of the cap in
//! BENCHMARKS.md is printed by `examples/nmpc_cap_sweep.rs`.)
//!
//! Every loop is `quad_testkit::closed_loop`: `plant_step` (RK4) at 1 kHz,
//! the controller at `1 / ctrl_dt` Hz with zero-order hold, rotor speeds
//! checked against the limits at every update.

use nalgebra::Vector3;
use quad_control::nmpc::{AttitudeReference, Horizon, Nmpc, NmpcConfig, Terminal, Tracking};
use quad_control::trajectory::{beniak_circle_smooth, Beniak, Setpoint, Trajectory};
use quad_control::{Controller, Reference};
use quad_model::{Params, State};
use quad_testkit::closed_loop::{ClosedLoop, Rates};

/// Outcome of a closed-loop run (also of the RTI solver's, `nmpc_rti`).
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct Run {
    /// Largest position error after `settle` s, m.
    pub max_err: f64,
    /// Root-mean-square position error after `settle` s, m.
    pub rms_err: f64,
    /// Position error at the end, m.
    pub final_err: f64,
    /// Largest |roll| or |pitch| over the run, rad.
    pub max_angle: f64,
    /// Mean iterations per solve.
    pub mean_iters: f64,
    /// Solves that hit the cap (for the RTI: whose QP was not certified).
    pub capped: u32,
    pub solves: u32,
    /// Largest excursion past the final reference along the direction
    /// from the start to it, m.
    pub overshoot: f64,
}

/// Flies `ctrl` from `x0` after `reference` for `t_end` s with the
/// controller every `ctrl_dt` s; errors after `settle` s count towards the
/// largest and RMS error.
pub(super) fn closed_loop<C: Controller<f64>>(
    params: &Params<f64>,
    ctrl: &mut C,
    x0: State<f64>,
    reference: impl Fn(f64) -> Reference<f64>,
    t_end: f64,
    ctrl_dt: f64,
    settle: f64,
) -> Run {
    let mut run = Run::default();
    let (mut se, mut ne, mut iters) = (0.0, 0usize, 0u64);
    let goal = reference(t_end).position;
    let dir = (goal - x0.position)
        .try_normalize(1e-9)
        .unwrap_or(Vector3::zeros());
    let flight = ClosedLoop::new(params, x0, t_end).with_rates(Rates::new(1e-3, ctrl_dt));
    flight.fly(ctrl, &reference, |ctrl, s| {
        if s.updated {
            let rep = ctrl.diagnostics();
            iters += rep.iterations as u64;
            run.capped += rep.cap_hit as u32;
            run.solves += 1;
        }
        let x = s.state;
        let e = (x.position - s.reference.position).norm();
        if s.t >= settle {
            run.max_err = run.max_err.max(e);
            se += e * e;
            ne += 1;
        }
        run.final_err = e;
        run.overshoot = run.overshoot.max((x.position - goal).dot(&dir));
        run.max_angle = run.max_angle.max(x.euler[0].abs()).max(x.euler[1].abs());
    });
    run.rms_err = (se / ne.max(1) as f64).sqrt();
    run.mean_iters = iters as f64 / run.solves.max(1) as f64;
    run
}

/// [`closed_loop`] from rest at the origin to hover at `target`.
fn step<H: Horizon<f64>, const N: usize>(
    params: &Params<f64>,
    ctrl: &mut Nmpc<f64, N, H>,
    target: Vector3<f64>,
    t_end: f64,
    ctrl_dt: f64,
    settle: f64,
) -> Run {
    let goal = Reference::hover_at(target, 0.0);
    closed_loop(
        params,
        ctrl,
        State::default(),
        |_| goal,
        t_end,
        ctrl_dt,
        settle,
    )
}

/// `NmpcConfig::standard`'s cap (40 iterations) costs at most 5 % of RMS
/// position error on the standard step, against solves capped at 2000
/// iterations, most of which stop at the gradient tolerance (BENCHMARKS.md:
/// "NMPC: memory, cap sweep, optimality" for the whole sweep, and the
/// closed loop against IPOPT's exact solutions).
#[test]
fn default_cap_tracks_within_5_percent_of_converged_solves() {
    let params = Params::<f64>::belkheiri2012();
    let target = Vector3::new(1.0, 1.0, 1.0);
    let standard = NmpcConfig::standard(&params);
    let rms = |max_iterations| {
        let cfg = NmpcConfig {
            max_iterations,
            ..standard
        };
        let mut ctrl = standard_ctrl::<20>(&params, &cfg, target);
        step(&params, &mut ctrl, target, 5.0, cfg.dt, 0.0)
    };
    let capped = rms(standard.max_iterations);
    let converged = rms(2000);
    println!("default cap: {capped:?}\n2000 iterations: {converged:?}");
    assert!(converged.capped < capped.capped, "{converged:?}");
    assert!(
        capped.rms_err <= 1.05 * converged.rms_err,
        "cap {}: RMS {} against {} converged",
        standard.max_iterations,
        capped.rms_err,
        converged.rms_err
    );
}

fn standard_ctrl<const N: usize>(
    params: &Params<f64>,
    cfg: &NmpcConfig<f64>,
    target: Vector3<f64>,
) -> Nmpc<f64, N, Tracking<Setpoint<f64>>> {
    Nmpc::tracking(params, cfg, Setpoint::new(target, 0.0).unwrap()).unwrap()
}

#[test]
fn one_metre_step() {
    let params = Params::<f64>::belkheiri2012();
    let cfg = NmpcConfig::standard(&params);
    let target = Vector3::new(1.0, 0.0, 0.0);
    let mut ctrl = standard_ctrl::<20>(&params, &cfg, target);
    let run = step(&params, &mut ctrl, target, 4.0, 0.02, 2.5);
    println!("1 m step: {run:?}");
    assert!(run.max_err < 0.01, "{run:?}");
    assert!(run.overshoot < 0.05, "{run:?}");
}

#[test]
fn beniak_circle_is_tracked() {
    // The asymmetric airframe, exact motor limits (rotor-speed decisions),
    // flatness attitude references; one lap after the climb.
    let params = Params::<f64>::beniak2016_hoverable();
    let cfg = NmpcConfig {
        attitude: AttitudeReference::Flat,
        ..NmpcConfig::standard(&params)
    }
    .to_rotor_speeds(&params)
    .unwrap();
    let traj = beniak_circle_smooth::<f64>();
    let mut ctrl = Nmpc::<f64, 20, _>::tracking(&params, &cfg, traj).unwrap();
    let x0 = State::at_rest(traj.sample(0.0).unwrap().position, 0.0);
    let run = closed_loop(
        &params,
        &mut ctrl,
        x0,
        |t| traj.sample(t).unwrap(),
        Beniak::<f64>::lap_end(),
        0.02,
        1.0,
    );
    println!("Beniak circle: {run:?}");
    assert!(run.max_err < 0.04, "{run:?}");
    assert!(run.rms_err < 0.015, "{run:?}");
}

#[test]
fn soft_limit_holds_roll_and_pitch_near_the_limit() {
    let params = Params::<f64>::belkheiri2012();
    let target = Vector3::new(3.0, -3.0, 0.0);
    let limit = 0.25;
    let mut worst = [0.0; 2];
    for (n, weight) in [1e4, 0.0].into_iter().enumerate() {
        // Stage terminal weight: the LQR cost-to-go of a 4 m offset is that
        // of an unconstrained LQR which tilts far past the limit beyond the
        // horizon, where the soft limit cannot act, and it outweighs any
        // moderate penalty inside the horizon.
        let cfg = NmpcConfig {
            angle_limit: limit,
            angle_weight: weight,
            terminal: Terminal::Stage,
            ..NmpcConfig::standard(&params)
        };
        let mut ctrl = standard_ctrl::<20>(&params, &cfg, target);
        let run = step(&params, &mut ctrl, target, 5.0, 0.02, 4.0);
        println!("aggressive step, soft weight {weight}: {run:?}");
        worst[n] = run.max_angle;
    }
    assert!(worst[0] < limit + 0.05, "with the penalty: {}", worst[0]);
    assert!(worst[1] > limit + 0.15, "without: {}", worst[1]);
}

/// A 2 s horizon (N = 40): far from hover the hover metric is a poor guide
/// over so long a horizon, and the solver must notice and fall back.
#[test]
fn long_horizon_step() {
    let params = Params::<f64>::belkheiri2012();
    let target = Vector3::new(1.0, 1.0, 1.0);
    let cfg = NmpcConfig::standard(&params);
    let mut ctrl = standard_ctrl::<40>(&params, &cfg, target);
    let run = step(&params, &mut ctrl, target, 4.0, 0.05, 3.5);
    println!("N = 40 step: {run:?}");
    assert!(run.max_err < 0.05, "{run:?}");
}
