//! The rigid body on SO(3): quad-model's quaternion state, its conversions
//! to and from the Euler state, its dynamics and steps, as functions on
//! (batched) numpy arrays.
//!
//! One policy for quaternions from Python, the core's own
//! ([`quad_model::attitude`], which [`RigidState::from_vector`] applies):
//! any finite quaternion whose largest component is at least the float64
//! epsilon is renormalized to unit norm (scaled by that component first, so
//! huge and tiny ones neither overflow nor underflow; the sign is kept);
//! zero, subnormal and smaller ones raise `quadctl.QuaternionError`, NaN
//! and infinity `ValueError`. Nothing here renormalizes by itself.

use super::params::Params;
use super::plant::{
    batch_pair, dynamics_in, each_pair, out_batch, plant_step_in, rk4_step_in, Arr1, Chart,
    Disturbance,
};
use crate::convert::{guarded, value_error, vector_or_batch};
use crate::errors;
use nalgebra::{Quaternion, SVector, Vector3, Vector4};
use pyo3::prelude::*;
use quad_model::{self as qm, RigidState, State};

/// `f` on each row of a vector or batch `(k, N)` argument; the output is
/// batched as the input.
fn each_row<'py, const N: usize, const M: usize>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    name: &str,
    mut f: impl FnMut(&SVector<f64, N>) -> PyResult<SVector<f64, M>>,
) -> PyResult<Bound<'py, PyAny>> {
    let (rows, k) = vector_or_batch::<N>(obj, name)?;
    let out = rows.iter().map(&mut f).collect::<PyResult<Vec<_>>>()?;
    Ok(out_batch(py, out, k))
}

/// The rigid state of a 13-vector under the module's quaternion policy.
fn rigid(x: &SVector<f64, 13>) -> PyResult<RigidState<f64>> {
    RigidState::from_vector(x).map_err(errors::model)
}

/// The SO(3) chart, `[x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r]`.
const RIGID: Chart<RigidState<f64>, 13> = Chart {
    read: rigid,
    write: RigidState::to_vector,
    dynamics: qm::rigid_dynamics,
    rk4_step: qm::rigid_rk4_step,
    plant_step: qm::rigid_plant_step,
};

/// The unit quaternion of four components under the module's policy.
fn unit(q: &Vector4<f64>) -> PyResult<RigidState<f64>> {
    let attitude = qm::attitude(Quaternion::new(q[0], q[1], q[2], q[3])).map_err(errors::model)?;
    Ok(RigidState {
        attitude,
        ..RigidState::default()
    })
}

fn quaternion_of(x: &RigidState<f64>) -> Vector4<f64> {
    x.to_vector().fixed_rows::<4>(6).into_owned()
}

/// Euler angles of `x`, on the branch nearest `near` when given.
fn euler_of(x: &RigidState<f64>, near: Option<&Vector3<f64>>) -> PyResult<State<f64>> {
    match near {
        None => x.to_euler(),
        Some(n) => x.to_euler_near(n),
    }
    .map_err(errors::model)
}

/// `f` on the rows of `x` (`N` columns), with the rows of `near` (3
/// columns) when given.
fn with_near<'py, const N: usize, const M: usize>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    name: &str,
    near: Option<&Bound<'py, PyAny>>,
    f: impl Fn(&SVector<f64, N>, Option<&Vector3<f64>>) -> PyResult<SVector<f64, M>>,
) -> PyResult<Bound<'py, PyAny>> {
    match near.filter(|n| !n.is_none()) {
        None => each_row::<N, M>(py, x, name, |r| f(r, None)),
        Some(n) => {
            let batch = batch_pair::<N, 3>(x, name, n, "near")?;
            let out = each_pair(&batch, |r, e| f(r, Some(e)))?;
            Ok(out_batch(py, out, batch.2))
        }
    }
}

/// The rigid-body state (13,) ``[x, y, z, vx, vy, vz, qw, qx, qy, qz, p,
/// q, r]`` of the Euler state (12,): the unit quaternion ``q_z(psi)
/// q_y(theta) q_x(phi)`` of the same attitude, the other components as
/// they are. Any finite angles are accepted (the quaternion has no
/// singularity); NaN or infinity raises ValueError. Batched: (k, 12) gives
/// (k, 13), e.g. ``rigid_from_euler(result.state)[:, 6:10]`` is the
/// attitude of a simulation's true states (quad-sim records the Euler
/// angles of its quaternion truth, which rebuild it to their rounding;
/// the sign of the quaternion is this function's, not the truth's).
///
/// >>> import numpy as np, quadctl
/// >>> x = quadctl.rigid_from_euler([0, 0, 1, 0, 0, 0, 0, 0, np.pi / 2, 0, 0, 0])
/// >>> np.round(x[6:10], 6).tolist()   # a quarter turn of yaw
/// [0.707107, 0.0, 0.0, 0.707107]
#[pyfunction]
pub fn rigid_from_euler<'py>(
    py: Python<'py>,
    state: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    guarded(|| {
        each_row::<12, 13>(py, state, "state", |s| {
            RigidState::from_euler(&State::from_vector(s))
                .map(|x| x.to_vector())
                .map_err(errors::model)
        })
    })
}

/// The Euler state (12,) of the rigid-body state (13,): ``theta`` in
/// ``[-pi/2, pi/2]``, ``phi`` and ``psi`` in ``(-pi, pi]``, at gimbal lock
/// yaw 0 and the rotation about the vertical in roll; never NaN. With
/// ``near`` (3,), Euler angles to stay close to (the previous sample of a
/// history), the branch nearest them, free to leave those ranges, so that
/// a history through any attitude stays continuous; the angles then carry
/// an absolute error of about ``eps * |near|``. The quaternion is
/// renormalized by the core's policy (see :class:`QuaternionError`).
/// Batched: ``state`` and/or ``near`` with k rows.
///
/// >>> import numpy as np, quadctl
/// >>> x = np.zeros(13); x[6:10] = [0.0, 2.0, 0.0, 0.0]   # upside down, |q| = 2
/// >>> (quadctl.rigid_to_euler(x)[6:9] + 0.0).round(9).tolist()
/// [3.141592654, 0.0, 0.0]
/// >>> (quadctl.rigid_to_euler(x, near=[-3.0, 0.0, 0.0])[6:9] + 0.0).round(9).tolist()
/// [-3.141592654, 0.0, 0.0]
#[pyfunction]
#[pyo3(signature = (state, near = None))]
pub fn rigid_to_euler<'py>(
    py: Python<'py>,
    state: &Bound<'py, PyAny>,
    near: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    guarded(|| {
        with_near::<13, 12>(py, state, "state", near, |x, n| {
            Ok(euler_of(&rigid(x)?, n)?.to_vector())
        })
    })
}

/// The unit quaternion ``[w, x, y, z]`` (4,) of the Z-Y-X Euler angles
/// ``[phi, theta, psi]`` (3,), ``q_z(psi) q_y(theta) q_x(phi)``; batched
/// (k, 3) gives (k, 4).
///
/// >>> import numpy as np, quadctl
/// >>> quadctl.quaternion_from_euler([np.pi, 0.0, 0.0]).round(12).tolist()
/// [0.0, 1.0, 0.0, 0.0]
#[pyfunction]
pub fn quaternion_from_euler<'py>(
    py: Python<'py>,
    euler: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    guarded(|| {
        each_row::<3, 4>(py, euler, "euler", |e| {
            let s = State {
                euler: *e,
                ..State::default()
            };
            let x = RigidState::from_euler(&s)
                .map_err(|_| value_error("euler contains NaN or infinity"))?;
            Ok(quaternion_of(&x))
        })
    })
}

/// The Euler angles ``[phi, theta, psi]`` (3,) of the quaternion ``[w, x,
/// y, z]`` (4,), renormalized by the core's policy, with the ranges and the
/// optional ``near`` of :func:`rigid_to_euler`. Batched like it.
///
/// >>> import quadctl
/// >>> (quadctl.euler_from_quaternion([1.0, 0.0, 0.0, 1.0]) + 0.0).round(12).tolist()
/// [0.0, 0.0, 1.570796326795]
#[pyfunction]
#[pyo3(signature = (quaternion, near = None))]
pub fn euler_from_quaternion<'py>(
    py: Python<'py>,
    quaternion: &Bound<'py, PyAny>,
    near: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    guarded(|| {
        with_near::<4, 3>(py, quaternion, "quaternion", near, |q, n| {
            Ok(euler_of(&unit(q)?, n)?.euler)
        })
    })
}

/// The quaternion ``[w, x, y, z]`` (4,) renormalized by the policy every
/// function of this module applies to its inputs (the core's
/// ``quad_model::attitude``): a finite quaternion whose largest component
/// is at least the float64 epsilon is divided by that component and then
/// by its norm (no overflow or underflow; the sign is kept, the rotation
/// unchanged); zero, subnormal and smaller ones raise
/// :class:`QuaternionError`, NaN and infinity ValueError. Batched (k, 4).
///
/// >>> import quadctl
/// >>> quadctl.unit_quaternion([1e300, 0.0, 0.0, -1e300]).round(12).tolist()
/// [0.707106781187, 0.0, 0.0, -0.707106781187]
#[pyfunction]
pub fn unit_quaternion<'py>(
    py: Python<'py>,
    quaternion: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    guarded(|| {
        each_row::<4, 4>(py, quaternion, "quaternion", |q| {
            Ok(quaternion_of(&unit(q)?))
        })
    })
}

/// Derivative (13,) of the rigid-body state (13,) with rotor speeds (4,)
/// in rad/s: the forces, torques, drag, gyroscopics and disturbance of
/// :func:`dynamics`, and ``q' = 1/2 q (x) (0, omega)``. The quaternion is
/// renormalized first (see :func:`unit_quaternion`), so the derivative is
/// that of the unit-quaternion state; no attitude is refused. Batched
/// like :func:`dynamics`.
///
/// >>> import numpy as np, quadctl
/// >>> p = quadctl.Params.belkheiri2012()
/// >>> x = quadctl.rigid_from_euler(np.zeros(12))
/// >>> float(np.abs(quadctl.rigid_dynamics(p, x, p.hover())).max()) < 1e-12
/// True
#[pyfunction]
#[pyo3(signature = (params, state, rotor_speeds, disturbance = None))]
pub fn rigid_dynamics<'py>(
    py: Python<'py>,
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: &Bound<'py, PyAny>,
    disturbance: Option<&Disturbance>,
) -> PyResult<Bound<'py, PyAny>> {
    dynamics_in(&RIGID, py, params, state, rotor_speeds, disturbance)
}

/// One RK4 step of length ``dt`` of the rigid body holding
/// ``rotor_speeds`` constant, the quaternion renormalized at the end:
/// :func:`rk4_step` on SO(3), through any attitude. The input quaternion
/// is renormalized first (see :func:`unit_quaternion`). Returns the new
/// state (13,); batched like :func:`rk4_step`.
///
/// >>> import numpy as np, quadctl
/// >>> p = quadctl.Params.belkheiri2012()
/// >>> x = quadctl.rigid_from_euler([0, 0, 2, 0, 0, 0, np.pi, 0, 0, 0, 0, 0])
/// >>> for _ in range(100):
/// ...     x = quadctl.rigid_rk4_step(p, x, p.hover(), 0.01)
/// >>> round(float(x[2]), 9)   # upside down: falls at 2 g, z = 2 - g t^2
/// -7.81
#[pyfunction]
#[pyo3(signature = (params, state, rotor_speeds, dt, disturbance = None))]
pub fn rigid_rk4_step<'py>(
    py: Python<'py>,
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: &Bound<'py, PyAny>,
    dt: f64,
    disturbance: Option<&Disturbance>,
) -> PyResult<Bound<'py, PyAny>> {
    rk4_step_in(&RIGID, py, params, state, rotor_speeds, dt, disturbance)
}

/// One step of the physical plant on SO(3), :func:`plant_step` for the
/// rigid body: the command clamped to the rotor limits, each rotor
/// following its motor lag, RK4, the quaternion renormalized at the end
/// (the input quaternion first, see :func:`unit_quaternion`). Returns
/// ``(state, rotor_speeds)`` (13,), (4,) at the end of the step.
#[pyfunction]
#[pyo3(signature = (params, state, rotor_speeds, command, dt, disturbance = None))]
pub fn rigid_plant_step<'py>(
    params: &Params,
    state: &Bound<'py, PyAny>,
    rotor_speeds: &Bound<'py, PyAny>,
    command: &Bound<'py, PyAny>,
    dt: f64,
    disturbance: Option<&Disturbance>,
) -> PyResult<(Arr1<'py>, Arr1<'py>)> {
    plant_step_in(
        &RIGID,
        params,
        state,
        rotor_speeds,
        command,
        dt,
        disturbance,
    )
}
