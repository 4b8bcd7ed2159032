//! The firmware's self-test suite (`quad_control::selftest`), run on the
//! host in `f32` and `f64`: every subject passes its bounds in both, and the
//! `f32` run (what the Cortex-M4F computes) agrees with the `f64` run.
//!
//! Tolerances on `|f32 - f64|`, over the five checkpoints of the trajectory
//! (position and Euler angles), the final position and attitude errors and
//! the largest tilt:
//!
//! - LQR and FL-LQR: `1e-4` m and `1e-4` rad (measured: below `5e-6`). The
//!   control laws are explicit, so the two runs differ by rounding only.
//! - NMPC: `1e-2` m and `1e-2` rad (measured: 3e-3 m, 2.5e-3 rad). The
//!   solver stops at its iteration cap in most updates, and where the
//!   line search of an `f32` solve accepts a different step than the `f64`
//!   one, the two runs apply slightly different (equally admissible)
//!   inputs; the closed loop is contracting, so the difference stays at
//!   millimetres and shrinks as both settle.

use quad_control::selftest::{run_subject, RecoveryReport, Subject, CHECKPOINTS};
use quad_model::Params;

struct Deviation {
    position: f64,
    angle: f64,
}

fn deviation(a: &RecoveryReport<f32>, b: &RecoveryReport<f64>) -> Deviation {
    let mut d = Deviation {
        position: 0.0,
        angle: 0.0,
    };
    for (x, y) in a.checkpoints.iter().zip(b.checkpoints.iter()) {
        for i in 0..3 {
            d.position = d
                .position
                .max((f64::from(x.position[i]) - y.position[i]).abs());
            d.angle = d.angle.max((f64::from(x.euler[i]) - y.euler[i]).abs());
        }
    }
    let fe = (f64::from(a.final_position_error) - b.final_position_error).abs();
    d.position = d.position.max(fe);
    for (u, v) in [
        (a.final_attitude_error, b.final_attitude_error),
        (a.max_tilt, b.max_tilt),
    ] {
        d.angle = d.angle.max((f64::from(u) - v).abs());
    }
    d
}

fn tolerance(s: Subject) -> Deviation {
    match s {
        Subject::Lqr | Subject::FlLqr => Deviation {
            position: 1e-4,
            angle: 1e-4,
        },
        Subject::Nmpc => Deviation {
            position: 1e-2,
            angle: 1e-2,
        },
    }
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

    let d = deviation(&a.recovery, &b.recovery);
    let tol = tolerance(subject);
    println!(
        "{name:7} |f32 - f64|: position {:.2e} m (tol {:.0e}), angle {:.2e} rad (tol {:.0e})",
        d.position, tol.position, d.angle, tol.angle
    );
    assert!(d.position <= tol.position, "{name}: {}", d.position);
    assert!(d.angle <= tol.angle, "{name}: {}", d.angle);
    assert_eq!(a.recovery.checkpoints.len(), CHECKPOINTS);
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
fn nmpc_f32_passes_and_agrees_with_f64() {
    check(Subject::Nmpc);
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
