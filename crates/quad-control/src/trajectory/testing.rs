//! Test helpers shared by the trajectory tests.

use super::Trajectory;
use crate::reference::Reference;

/// Checks the analytic velocity, acceleration, jerk and snap (and yaw rate
/// and yaw acceleration) of `tr` against central finite differences of its
/// position (and yaw) at each of `times`, which must lie at least 20 h away
/// from any discontinuity.
///
/// `m[k - 3]` bounds |d^k p / dt^k| (k = 3..=6) near the sample times. With
/// step h the stencils' truncation errors are h^2/6 m[0] (velocity, points at
/// +-h), h^2/12 m[1] (acceleration, 3 points), h^2/4 m[2] (jerk, points at
/// +-h, +-2h) and H^2/6 m[3] (snap, 5 points with the coarser step H = 10 h
/// so that its roundoff does not swamp it); the roundoff errors are about
/// 2 eps |p| / h, 4 eps |p| / h^2, 3 eps |p| / h^3 and 16 eps |p| / H^4. For
/// h = 1e-3 and |p| ~ 1 the roundoff is below 1e-6 for every order. Each
/// tolerance is twice the sum of the two estimates, plus 1e-9.
pub(crate) fn check_derivatives<Tr: Trajectory<f64>>(tr: &Tr, times: &[f64], h: f64, m: [f64; 4]) {
    let eps = f64::EPSILON;
    for &t in times {
        let at = |dt: f64| -> Reference<f64> {
            match tr.sample(t + dt) {
                Ok(r) => r,
                Err(e) => panic!("sample({}) failed: {e}", t + dt),
            }
        };
        let r = at(0.0);
        let scale = r.position.norm().max(1.0) + 1.0;
        let tol = |trunc: f64, round: f64| 2.0 * (trunc + round * eps * scale) + 1e-9;

        let (p1, m1, p2, m2) = (at(h), at(-h), at(2.0 * h), at(-2.0 * h));
        let fd_v = (p1.position - m1.position) / (2.0 * h);
        let fd_a = (p1.position - 2.0 * r.position + m1.position) / (h * h);
        let fd_j =
            (p2.position - 2.0 * p1.position + 2.0 * m1.position - m2.position) / (2.0 * h * h * h);
        let tv = tol(h * h / 6.0 * m[0], 2.0 / h);
        let ta = tol(h * h / 12.0 * m[1], 4.0 / (h * h));
        let tj = tol(h * h / 4.0 * m[2], 3.0 / (h * h * h));
        let name = tr.name();
        let ev = (fd_v - r.velocity).norm();
        let ea = (fd_a - r.acceleration).norm();
        let ej = (fd_j - r.jerk).norm();
        assert!(
            ev < tv,
            "{name} t={t}: velocity {:?} vs fd {:?} ({ev} > {tv})",
            r.velocity,
            fd_v
        );
        assert!(
            ea < ta,
            "{name} t={t}: acceleration {:?} vs fd {:?} ({ea} > {ta})",
            r.acceleration,
            fd_a
        );
        assert!(
            ej < tj,
            "{name} t={t}: jerk {:?} vs fd {:?} ({ej} > {tj})",
            r.jerk,
            fd_j
        );

        let fd_yr = (p1.yaw - m1.yaw) / (2.0 * h);
        let fd_ya = (p1.yaw - 2.0 * r.yaw + m1.yaw) / (h * h);
        assert!((fd_yr - r.yaw_rate).abs() < tv, "{name} t={t}: yaw rate");
        assert!(
            (fd_ya - r.yaw_acceleration).abs() < ta,
            "{name} t={t}: yaw acceleration"
        );

        let hs = 10.0 * h;
        let (p1, m1, p2, m2) = (at(hs), at(-hs), at(2.0 * hs), at(-2.0 * hs));
        let fd_s = (p2.position - 4.0 * p1.position + 6.0 * r.position - 4.0 * m1.position
            + m2.position)
            / (hs * hs * hs * hs);
        let ts = tol(hs * hs / 6.0 * m[3], 16.0 / (hs * hs * hs * hs));
        let es = (fd_s - r.snap).norm();
        assert!(
            es < ts,
            "{name} t={t}: snap {:?} vs fd {:?} ({es} > {ts})",
            r.snap,
            fd_s
        );
    }
}

/// Checks that the f32 and f64 instances of a trajectory agree to `tol`
/// (relative to the magnitude of each quantity, at least 1) at `times`.
pub(crate) fn check_f32_agrees<A: Trajectory<f32>, B: Trajectory<f64>>(
    a: &A,
    b: &B,
    times: &[f64],
    tol: f64,
) {
    for &t in times {
        let ra = a.sample(t as f32).unwrap();
        let rb = b.sample(t).unwrap();
        let pairs = [
            (ra.position, rb.position),
            (ra.velocity, rb.velocity),
            (ra.acceleration, rb.acceleration),
            (ra.jerk, rb.jerk),
            (ra.snap, rb.snap),
        ];
        for (k, (x, y)) in pairs.iter().enumerate() {
            let xd = x.map(f64::from);
            let err = (xd - y).norm();
            assert!(
                err <= tol * y.norm().max(1.0),
                "{} t={t} derivative {k}: f32 {xd:?} vs f64 {y:?}",
                b.name()
            );
        }
        assert!((f64::from(ra.yaw) - rb.yaw).abs() <= tol * rb.yaw.abs().max(1.0));
    }
}
