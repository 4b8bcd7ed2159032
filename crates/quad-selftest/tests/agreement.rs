//! The firmware's self-test suite (`quad_selftest`), run on the
//! host in `f32` and `f64`: every subject passes its bounds in both, and the
//! `f32` run (what the Cortex-M4F computes) agrees with the `f64` run.
//!
//! Tolerances on `|f32 - f64|` of the position (m) and Euler angles (rad)
//! at the five checkpoints (t = 1..5 s), of the final position and
//! attitude errors, and of the largest tilt:
//!
//! - LQR, FL-LQR, geometric and P/PID cascade: `1e-4` everywhere
//!   (measured: below `5e-6` for the LQRs). The control laws are explicit,
//!   so the two runs differ by rounding only.
//! - NMPC: checkpoints `5e-2`, `5e-3`, then `1e-3` from t = 3 s; final
//!   errors `1e-3`; largest tilt `0.1` rad (measured: 1.8e-2 m / 2.1e-2 rad
//!   at 1 s, 4e-4 m / 1e-3 rad at 2 s, below 4e-5 after; tilt 0.035 rad).
//!   The solver stops at its iteration cap in many updates, and during the
//!   transient, with the soft tilt limit and the rotor limits active, an
//!   `f32` solve can accept a different step than the `f64` one: the runs
//!   apply slightly different, equally admissible inputs. The closed loop
//!   contracts, so the difference shrinks by an order of magnitude each
//!   second and both end at the set point.

use quad_model::Params;
use quad_selftest::{run_subject, RecoveryReport, Subject, CHECKPOINTS};

/// Tolerances on `|f32 - f64|`.
struct Tolerance {
    /// Position (m) and angle (rad) at each checkpoint.
    checkpoint: [f64; CHECKPOINTS],
    /// Final position error (m) and attitude error (rad).
    final_error: f64,
    /// Largest tilt (rad).
    tilt: f64,
}

fn tolerance(s: Subject) -> Tolerance {
    match s {
        Subject::Lqr | Subject::FlLqr | Subject::Geometric | Subject::PidCascade => Tolerance {
            checkpoint: [1e-4; CHECKPOINTS],
            final_error: 1e-4,
            tilt: 1e-4,
        },
        Subject::Nmpc | Subject::NmpcRti => Tolerance {
            checkpoint: [5e-2, 5e-3, 1e-3, 1e-3, 1e-3],
            final_error: 1e-3,
            tilt: 0.1,
        },
    }
}

/// Checks the f32 run against the f64 run; prints the deviations.
fn check_agreement(name: &str, a: &RecoveryReport<f32>, b: &RecoveryReport<f64>, tol: &Tolerance) {
    for (k, (x, y)) in a.checkpoints.iter().zip(b.checkpoints.iter()).enumerate() {
        let mut dp = 0.0_f64;
        let mut da = 0.0_f64;
        for i in 0..3 {
            dp = dp.max((f64::from(x.position[i]) - y.position[i]).abs());
            da = da.max((f64::from(x.euler[i]) - y.euler[i]).abs());
        }
        println!(
            "{name:7} |f32 - f64| at checkpoint {}: position {dp:.2e} m, angle {da:.2e} rad (tol {:.0e})",
            k + 1,
            tol.checkpoint[k]
        );
        assert!(
            dp <= tol.checkpoint[k],
            "{name}: checkpoint {}: position {dp}",
            k + 1
        );
        assert!(
            da <= tol.checkpoint[k],
            "{name}: checkpoint {}: angle {da}",
            k + 1
        );
    }
    let dpe = (f64::from(a.final_position_error) - b.final_position_error).abs();
    let dae = (f64::from(a.final_attitude_error) - b.final_attitude_error).abs();
    let dt = (f64::from(a.max_tilt) - b.max_tilt).abs();
    println!(
        "{name:7} |f32 - f64|: final errors {dpe:.2e} m, {dae:.2e} rad (tol {:.0e}); max tilt {dt:.2e} rad (tol {:.0e})",
        tol.final_error, tol.tilt
    );
    assert!(
        dpe <= tol.final_error && dae <= tol.final_error,
        "{name}: {dpe} {dae}"
    );
    assert!(dt <= tol.tilt, "{name}: max tilt {dt}");
}

/// Runs `subject` in f32 and f64 (in parallel: the NMPC takes a while in a
/// debug build), checks both against the bounds and each other.
fn check(subject: Subject) {
    let (a, b) = std::thread::scope(|sc| {
        let a = sc.spawn(|| run_subject(&Params::<f32>::belkheiri2012(), subject));
        let b = sc.spawn(|| run_subject(&Params::<f64>::belkheiri2012(), subject));
        (a.join().unwrap().unwrap(), b.join().unwrap().unwrap())
    });
    let name = subject.name();
    let line = |prec: &str, pe: f64, ae: f64, tilt: f64, settle: f64, res: f64, size: usize| {
        println!(
            "{name:7} {prec}: pos err {pe:.3e} m, att err {ae:.3e} rad, max tilt {tilt:.4} rad, \
             settle {settle:.3} s, CARE residual {res:.2e}, size {size} B"
        )
    };
    let r = &a.recovery;
    line(
        "f32",
        r.final_position_error.into(),
        r.final_attitude_error.into(),
        r.max_tilt.into(),
        r.settle_time.into(),
        a.care_residual.into(),
        a.controller_size,
    );
    let r = &b.recovery;
    line(
        "f64",
        r.final_position_error,
        r.final_attitude_error,
        r.max_tilt,
        r.settle_time,
        b.care_residual,
        b.controller_size,
    );
    assert_eq!(a.violation(), None, "{name} f32");
    assert_eq!(b.violation(), None, "{name} f64");
    assert!(a.recovery.settled && b.recovery.settled, "{name}");
    assert_eq!(a.recovery.plant_steps, 5000);
    assert_eq!(a.recovery.control_updates, 5000 / subject.control_every());
    // The f64 CARE is solved to rounding; the f32 one far below the bound.
    assert!(b.care_residual < 1e-14, "{name}: {}", b.care_residual);

    check_agreement(name, &a.recovery, &b.recovery, &tolerance(subject));
}

#[test]
fn lqr_f32_passes_and_agrees_with_f64() {
    check(Subject::Lqr);
}

#[test]
fn fl_lqr_f32_passes_and_agrees_with_f64() {
    check(Subject::FlLqr);
}

#[test]
fn geometric_f32_passes_and_agrees_with_f64() {
    check(Subject::Geometric);
}

#[test]
fn pid_cascade_f32_passes_and_agrees_with_f64() {
    check(Subject::PidCascade);
}

#[test]
fn nmpc_f32_passes_and_agrees_with_f64() {
    check(Subject::Nmpc);
}

#[test]
fn nmpc_rti_f32_passes_and_agrees_with_f64() {
    check(Subject::NmpcRti);
}

/// f32 controllers are smaller than f64 ones (sizes on a 64-bit host; the
/// firmware prints the 32-bit figures).
#[test]
fn f32_controllers_are_smaller() {
    for s in Subject::ALL {
        let (a, b) = (s.controller_size::<f32>(), s.controller_size::<f64>());
        assert!(a < b && a < 32 * 1024, "{}: {a} {b}", s.name());
    }
}
