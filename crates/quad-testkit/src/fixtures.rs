//! Problems the tests and benches set up again and again.
//!
//! The weights need no fixture: the thesis's and Belkheiri's are
//! `quad_control::lqr::LqrWeights::thesis()` and `::belkheiri()`, which
//! every test and bench uses directly.

use crate::rng::Rng;
use nalgebra::{RealField, SMatrix};
use quad_control::trajectory::Trajectory;
use quad_model::{Params, State};

/// The two airframes the controllers fly in the fuzz harness, the
/// allocator tests and the closed-loop tests: Belkheiri et al.'s symmetric
/// "+" frame (`Params::belkheiri2012`) and Beniak and Gudzenko's
/// asymmetric one in its variant that can hover
/// (`Params::beniak2016_hoverable`).
pub fn airframes() -> [Params<f64>; 2] {
    [Params::belkheiri2012(), Params::beniak2016_hoverable()]
}

/// A random airframe near the presets, for tests that compare batched and
/// scalar code over many airframes: one of the four presets
/// (`belkheiri2012`, with drag, `beniak2016_hoverable`, `beniak2016`)
/// with its mass and inertia scaled by factors drawn from `[0.8, 1.2]`.
pub fn random_preset_airframe(rng: &mut Rng) -> Params<f64> {
    let presets = [
        Params::belkheiri2012(),
        Params::belkheiri2012_with_drag(),
        Params::beniak2016_hoverable(),
        Params::beniak2016(),
    ];
    let mut frame = *presets[(rng.next_u64() % 4) as usize].airframe();
    frame.mass *= rng.range(0.8, 1.2);
    frame.inertia *= rng.range(0.8, 1.2);
    Params::new(frame).expect("a preset scaled by at most 20% is valid")
}

/// The hover linearization of the Belkheiri airframe, written out by hand
/// from its Table I (`m = 1 kg`, `Ix = Iy = 8.1e-3`, `Iz = 14.2e-3 kg m^2`,
/// `g = 9.81 m/s^2`), wrench input `[T, tau_x, tau_y, tau_z]`, state
/// `[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]`:
///
/// ```text
/// d(p)/dt = v,   d(vx)/dt = g theta,   d(vy)/dt = -g phi,   d(vz)/dt = T / m,
/// d(euler)/dt = omega,   d(omega)/dt = I^-1 tau
/// ```
///
/// (Belkheiri, Rabhi, El Hajjaji, Pegard, "Different Linearization Control
/// Techniques for a Quadrotor System", 2012, sec. III; the thesis's eq. 46
/// drops the gravity coupling). Independent of quad-model's `linearize`,
/// which the model's tests check against it; the CARE tests and benches
/// solve it.
pub fn belkheiri_hover<T: RealField + Copy>() -> (SMatrix<T, 12, 12>, SMatrix<T, 12, 4>) {
    let f = |x: f64| nalgebra::convert::<f64, T>(x);
    let (m, ix, iy, iz, g) = (1.0, 8.1e-3, 8.1e-3, 14.2e-3, 9.81);
    let mut a = SMatrix::<T, 12, 12>::zeros();
    a[(0, 3)] = f(1.0);
    a[(1, 4)] = f(1.0);
    a[(2, 5)] = f(1.0);
    a[(3, 7)] = f(g);
    a[(4, 6)] = f(-g);
    a[(6, 9)] = f(1.0);
    a[(7, 10)] = f(1.0);
    a[(8, 11)] = f(1.0);
    let mut b = SMatrix::<T, 12, 4>::zeros();
    b[(5, 0)] = f(1.0 / m);
    b[(9, 1)] = f(1.0 / ix);
    b[(10, 2)] = f(1.0 / iy);
    b[(11, 3)] = f(1.0 / iz);
    (a, b)
}

/// A CARE problem `(A, B, Q, R)`.
pub type CareProblem<const N: usize, const M: usize> = (
    SMatrix<f64, N, N>,
    SMatrix<f64, N, M>,
    SMatrix<f64, N, N>,
    SMatrix<f64, M, M>,
);

/// A random dense stabilizable CARE problem: `A` uniform in `[-2, 2)`
/// (generically with unstable eigenvalues, and controllable), `B` uniform
/// in `[-1, 1)`, `Q = C'C + 0.01 I`, `R = D'D + 0.1 I` with `C`, `D`
/// uniform: nothing for the solver's decoupling to exploit.
pub fn random_care_problem<const N: usize, const M: usize>(rng: &mut Rng) -> CareProblem<N, M> {
    let a = rng.matrix::<N, N>() * 2.0;
    let b = rng.matrix::<N, M>();
    let c = rng.matrix::<N, N>();
    let d = rng.matrix::<M, M>();
    (
        a,
        b,
        c.transpose() * c + SMatrix::<f64, N, N>::identity() * 0.01,
        d.transpose() * d + SMatrix::<f64, M, M>::identity() * 0.1,
    )
}

/// At rest on the trajectory's start (position and yaw at `t = 0`) with
/// its initial velocity: where a tracking run begins.
///
/// # Panics
/// If the trajectory cannot be sampled at 0.
pub fn start_on(traj: &dyn Trajectory<f64>) -> State<f64> {
    let r0 = traj.sample(0.0).expect("trajectory sample at t = 0");
    let mut x = State::at_rest(r0.position, r0.yaw);
    x.velocity = r0.velocity;
    x
}
