//! The bodies of the ABI's functions, generic over the scalar: the `f64`
//! and `f32` entry points (`api_f64`, `api_f32`) only name their types and
//! call these, inside [`guard`].

use crate::memory::{get, get_mut, init, init_in_place, out, put, read, Object};
use crate::status::{guard, AbiResult, QuadStatus};
use crate::types::*;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use quad_control::care::{self, CareOptions};
use quad_control::cascade::TiltLimits;
use quad_control::feedback_linearization::{AxisWeights, FlLqrGains};
use quad_control::geometric::GeometricGains;
use quad_control::inverse_dynamics::InverseDynamicsGains;
use quad_control::lqr::LqrWeights;
use quad_control::nmpc::rti::{RtiNmpc, RtiOptions};
use quad_control::nmpc::{HoldReference, NmpcConfig};
use quad_control::pid_cascade::CascadeRates;
use quad_control::supervisor::{Active, HealthLimits, Supervisor, SwitchPolicy, SwitchReason};
use quad_control::{Allocator, ControlError, Controller};
use quad_estimate::monitor::position_nis_per_dof;
use quad_estimate::{Config, Eskf, ImuSample, Measurement, NisAverage, Nominal, Uncertainty};
use quad_model::scalar::Real;
use quad_model::{Airframe, Disturbance, Params, RigidState, RotorSpec, Wrench};

/// Runs `body` in the guard with its errors converted to a status.
pub(crate) fn call(body: impl FnOnce() -> AbiResult) -> QuadStatus {
    guard(body)
}

/// `ControlError` to status, for `?`.
pub(crate) fn ctl<V>(r: Result<V, ControlError>) -> AbiResult<V> {
    r.map_err(QuadStatus::from)
}

// ---- airframe -------------------------------------------------------------

pub(crate) unsafe fn params_preset<T: Real>(
    p: *mut <Params<T> as Object>::Opaque,
    size: usize,
    preset: u32,
) -> QuadStatus
where
    Params<T>: Object,
{
    call(|| unsafe {
        init(p, size, || match preset {
            0 => Ok(Params::belkheiri2012()),
            1 => Ok(Params::belkheiri2012_with_drag()),
            2 => Ok(Params::beniak2016()),
            3 => Ok(Params::beniak2016_hoverable()),
            _ => Err(QuadStatus::InvalidArgument),
        })
    })
}

#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn params_symmetric<T: Real>(
    p: *mut <Params<T> as Object>::Opaque,
    size: usize,
    shape: u32,
    mass: T,
    inertia: *const [T; 3],
    arm: T,
    rotor: *const QuadRotorSpec<T>,
) -> QuadStatus
where
    Params<T>: Object,
{
    call(|| unsafe {
        init(p, size, || {
            let inertia = read(inertia)?;
            let r = read(rotor)?;
            all_finite(&[mass, arm, r.k_thrust, r.k_torque, r.speed_min])?;
            all_finite(&[r.speed_max, r.inertia, r.time_constant])?;
            all_finite(inertia)?;
            let spec = RotorSpec {
                k_thrust: r.k_thrust,
                k_torque: r.k_torque,
                speed_min: r.speed_min,
                speed_max: r.speed_max,
                inertia: r.inertia,
                time_constant: (r.time_constant != T::zero()).then_some(r.time_constant),
            };
            let frame = match shape {
                0 => Airframe::symmetric_plus(mass, v3(inertia), arm, spec),
                1 => Airframe::symmetric_x(mass, v3(inertia), arm, spec),
                _ => return Err(QuadStatus::InvalidArgument),
            };
            Ok(Params::new(frame)?)
        })
    })
}

pub(crate) unsafe fn params_hover<T: Real>(
    p: *const <Params<T> as Object>::Opaque,
    speeds: *mut [T; 4],
) -> QuadStatus
where
    Params<T>: Object,
{
    call(|| unsafe {
        let params = get::<Params<T>>(p)?;
        let o = out(speeds)?;
        put(o, a4(&params.hover()?));
        Ok(())
    })
}

pub(crate) unsafe fn params_mass<T: Real>(
    p: *const <Params<T> as Object>::Opaque,
    mass: *mut T,
) -> QuadStatus
where
    Params<T>: Object,
{
    call(|| unsafe {
        let params = get::<Params<T>>(p)?;
        let o = out(mass)?;
        put(o, params.mass());
        Ok(())
    })
}

#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn plant_step<T: Real>(
    p: *const <Params<T> as Object>::Opaque,
    state: *const QuadState<T>,
    speeds: *const [T; 4],
    command: *const [T; 4],
    dt: T,
    state_out: *mut QuadState<T>,
    speeds_out: *mut [T; 4],
) -> QuadStatus
where
    Params<T>: Object,
{
    call(|| unsafe {
        let params = get::<Params<T>>(p)?;
        let x = read(state)?.state()?;
        // Copies: the outputs may be the inputs (an update in place).
        let w = *read(speeds)?;
        let u = *read(command)?;
        all_finite(&w)?;
        all_finite(&u)?;
        finite(dt)?;
        let (xo, wo) = (out(state_out)?, out(speeds_out)?);
        let (x2, w2) =
            quad_model::plant_step(params, &x, &v4(&w), &v4(&u), &Disturbance::none(), dt)?;
        put(xo, QuadState::from_state(&x2));
        put(wo, a4(&w2));
        Ok(())
    })
}

pub(crate) unsafe fn state_tilt<T: Real>(state: *const QuadState<T>, tilt: *mut T) -> QuadStatus {
    call(|| unsafe {
        let x = read(state)?.state()?;
        let o = out(tilt)?;
        put(o, x.tilt());
        Ok(())
    })
}

pub(crate) unsafe fn state_attitude<T: Real>(
    state: *const QuadState<T>,
    attitude: *mut [T; 4],
) -> QuadStatus {
    call(|| unsafe {
        let x = read(state)?.state()?;
        let o = out(attitude)?;
        let q = RigidState::from_euler(&x)?.attitude;
        let q = q.quaternion();
        put(o, [q.w, q.i, q.j, q.k]);
        Ok(())
    })
}

pub(crate) unsafe fn reference_hover<T: Real>(
    position: *const [T; 3],
    yaw: T,
    r: *mut QuadReference<T>,
) -> QuadStatus {
    call(|| unsafe {
        let p = read(position)?;
        all_finite(p)?;
        finite(yaw)?;
        let o = out(r)?;
        let reference = quad_control::Reference::hover_at(v3(p), yaw);
        put(o, QuadReference::from_reference(&reference));
        Ok(())
    })
}

// ---- allocation -----------------------------------------------------------

pub(crate) unsafe fn allocator_init<T: Real>(
    a: *mut <Allocator<T> as Object>::Opaque,
    size: usize,
    p: *const <Params<T> as Object>::Opaque,
) -> QuadStatus
where
    Params<T>: Object,
    Allocator<T>: Object,
{
    call(|| unsafe { init(a, size, || Ok(Allocator::new(get::<Params<T>>(p)?))) })
}

pub(crate) unsafe fn allocate<T: Real>(
    a: *const <Allocator<T> as Object>::Opaque,
    wrench: *const [T; 4],
    result: *mut QuadAllocation<T>,
) -> QuadStatus
where
    Allocator<T>: Object,
{
    call(|| unsafe {
        let alloc = get::<Allocator<T>>(a)?;
        let w = *read(wrench)?;
        all_finite(&w)?;
        let o = out(result)?;
        let r = ctl(alloc.allocate(&Wrench::new(w[0], w[1], w[2], w[3])))?;
        put(o, r.into());
        Ok(())
    })
}

// ---- controllers ------------------------------------------------------------

pub(crate) unsafe fn lqr_weights_preset<T: Real>(
    preset: u32,
    w: *mut QuadLqrWeights<T>,
) -> QuadStatus {
    call(|| unsafe {
        let o = out(w)?;
        let lw = match preset {
            0 => LqrWeights::thesis(),
            1 => LqrWeights::belkheiri(),
            _ => return Err(QuadStatus::InvalidArgument),
        };
        let mut c = QuadLqrWeights {
            q: [T::zero(); 144],
            r: [T::zero(); 16],
        };
        store(&lw.q, &mut c.q);
        store(&lw.r, &mut c.r);
        put(o, c);
        Ok(())
    })
}

/// The weights at `w`, or `default` for NULL.
pub(crate) unsafe fn lqr_weights<T: Real>(
    w: *const QuadLqrWeights<T>,
    default: LqrWeights<T>,
) -> AbiResult<LqrWeights<T>> {
    if w.is_null() {
        return Ok(default);
    }
    // SAFETY: non-null, by the contract readable.
    let w = unsafe { read(w)? };
    all_finite(&w.q)?;
    all_finite(&w.r)?;
    Ok(LqrWeights {
        q: matrix(&w.q),
        r: matrix(&w.r),
    })
}

/// The FL-LQR gains from six axis weights at `w`, or
/// `FlLqrGains::agile` (the self-test's) for NULL.
pub(crate) unsafe fn fl_lqr_gains<T: Real>(
    w: *const [QuadAxisWeights; 6],
) -> AbiResult<FlLqrGains<T>> {
    if w.is_null() {
        return ctl(FlLqrGains::agile());
    }
    // SAFETY: non-null, by the contract readable.
    let w = unsafe { read(w)? };
    let mut axes = [AxisWeights::new(1.0, 1.0, 1.0); 6];
    for (a, wi) in axes.iter_mut().zip(w.iter()) {
        all_finite(&[wi.q_pos, wi.q_vel, wi.r])?;
        *a = AxisWeights::new(wi.q_pos, wi.q_vel, wi.r);
    }
    ctl(FlLqrGains::from_weights(&axes))
}

/// The inverse-dynamics gains at `g`, or `default` for NULL.
pub(crate) unsafe fn inverse_dynamics_gains<T: Real>(
    g: *const QuadInverseDynamicsGains<T>,
    default: InverseDynamicsGains<T>,
) -> AbiResult<InverseDynamicsGains<T>> {
    if g.is_null() {
        return Ok(default);
    }
    // SAFETY: non-null, by the contract readable.
    let g = unsafe { read(g)? };
    all_finite(&[g.c1, g.c2, g.c3, g.c4, g.max_tilt, g.min_lift])?;
    Ok(InverseDynamicsGains {
        c1: g.c1,
        c2: g.c2,
        c3: g.c3,
        c4: g.c4,
        limits: TiltLimits {
            max_tilt: g.max_tilt,
            min_lift: g.min_lift,
        },
    })
}

/// The geometric gains at `g` (`GeometricGains::new`), or `default` for
/// NULL.
pub(crate) unsafe fn geometric_gains<T: Real>(
    g: *const QuadGeometricGains<T>,
    default: GeometricGains<T>,
) -> AbiResult<GeometricGains<T>> {
    if g.is_null() {
        return Ok(default);
    }
    // SAFETY: non-null, by the contract readable.
    let g = unsafe { read(g)? };
    for k in [&g.kx, &g.kv, &g.kr, &g.kw] {
        all_finite(k)?;
    }
    Ok(GeometricGains::new(
        v3(&g.kx),
        v3(&g.kv),
        v3(&g.kr),
        v3(&g.kw),
    ))
}

/// The cascade rates at `r`, or `default` for NULL.
pub(crate) unsafe fn cascade_rates<T: Real>(
    r: *const QuadCascadeRates<T>,
    default: CascadeRates<T>,
) -> AbiResult<CascadeRates<T>> {
    if r.is_null() {
        return Ok(default);
    }
    // SAFETY: non-null, by the contract readable.
    let r = unsafe { read(r)? };
    all_finite(&[r.base, r.attitude, r.position])?;
    if !(r.base > T::zero() && r.attitude > T::zero() && r.position > T::zero()) {
        return Err(QuadStatus::InvalidArgument);
    }
    Ok(CascadeRates::new(r.base, r.attitude, r.position))
}

/// `NmpcConfig::standard` with the iteration cap `max_iterations` (0: the
/// standard one).
pub(crate) fn nmpc_config<T: Real>(p: &Params<T>, max_iterations: u32) -> NmpcConfig<T> {
    let mut cfg = NmpcConfig::standard(p);
    if max_iterations != 0 {
        cfg.max_iterations = max_iterations;
    }
    cfg
}

/// RTI options with the caps given (0: the defaults).
pub(crate) fn rti_options(sqp_iterations: u32, qp_iterations: u32) -> RtiOptions {
    let d = RtiOptions::default();
    RtiOptions {
        sqp_iterations: if sqp_iterations == 0 {
            d.sqp_iterations
        } else {
            sqp_iterations
        },
        qp_iterations: if qp_iterations == 0 {
            d.qp_iterations
        } else {
            qp_iterations
        },
    }
}

/// Builds a controller from the airframe at `p` into the object at `c`.
pub(crate) unsafe fn controller_init<T: Real, C: Object>(
    c: *mut C::Opaque,
    size: usize,
    p: *const <Params<T> as Object>::Opaque,
    make: impl FnOnce(&Params<T>) -> AbiResult<C>,
) -> QuadStatus
where
    Params<T>: Object,
{
    call(|| unsafe { init(c, size, || make(get::<Params<T>>(p)?)) })
}

/// Builds the RTI NMPC of horizon `N` (`NmpcConfig::standard`, the
/// options of [`rti_options`]) for the airframe at `p` into the object at
/// `c`, in place: `RtiNmpc::unconfigured` written into the object, then
/// `configure`d there (as the firmware builds it), where a controller
/// built by value is moved through the stack.
pub(crate) unsafe fn rti_init<T: Real, const N: usize>(
    c: *mut <RtiNmpc<T, N, HoldReference> as Object>::Opaque,
    size: usize,
    p: *const <Params<T> as Object>::Opaque,
    sqp_iterations: u32,
    qp_iterations: u32,
) -> QuadStatus
where
    Params<T>: Object,
    RtiNmpc<T, N, HoldReference>: Object,
{
    call(|| unsafe {
        init_in_place(c, size, |v: *mut RtiNmpc<T, N, HoldReference>| {
            let params = get::<Params<T>>(p)?;
            v.write(RtiNmpc::unconfigured(params, HoldReference));
            let opts = rti_options(sqp_iterations, qp_iterations);
            ctl((*v).configure(params, &NmpcConfig::standard(params), &opts))
        })
    })
}

/// One update of the controller at `c`: the state and reference are
/// checked for NaN and infinity first (the supervisor takes non-finite
/// states: it holds its last good command through them).
pub(crate) unsafe fn update<T: Real, C: Object + Controller<T>>(
    c: *mut C::Opaque,
    t: T,
    state: *const QuadState<T>,
    reference: *const QuadReference<T>,
    command: *mut QuadCommand<T>,
    checked_state: bool,
) -> QuadStatus {
    call(|| unsafe {
        let ctrl = get_mut::<C>(c)?;
        let s = read(state)?;
        let x = if checked_state {
            s.state()?
        } else {
            s.state_unchecked()
        };
        let r = read(reference)?.reference()?;
        finite(t)?;
        let o = out(command)?;
        put(o, ctl(ctrl.update(t, &x, &r))?.into());
        Ok(())
    })
}

/// Forgets the controller's memory (warm starts, integrators).
pub(crate) unsafe fn reset<T: Real, C: Object + Controller<T>>(c: *mut C::Opaque) -> QuadStatus {
    call(|| unsafe {
        get_mut::<C>(c)?.reset();
        Ok(())
    })
}

/// The statistics of the controller's last update.
pub(crate) unsafe fn diagnostics<T: Real, C: Object + Controller<T>>(
    c: *const C::Opaque,
    d: *mut QuadDiagnostics<T>,
) -> QuadStatus {
    call(|| unsafe {
        let ctrl = get::<C>(c)?;
        let o = out(d)?;
        put(o, ctrl.diagnostics().into());
        Ok(())
    })
}

/// The switch policy at `p`, or the default for NULL.
pub(crate) unsafe fn switch_policy<T: Real>(
    p: *const QuadSwitchPolicy<T>,
) -> AbiResult<SwitchPolicy<T>> {
    if p.is_null() {
        return Ok(SwitchPolicy::default());
    }
    // SAFETY: non-null, by the contract readable.
    let p = unsafe { read(p)? };
    all_finite(&[p.max_tilt, p.recover_tilt, p.dwell, p.max_hold])?;
    Ok(SwitchPolicy {
        max_tilt: p.max_tilt,
        recover_tilt: p.recover_tilt,
        dwell: p.dwell,
        max_hold: p.max_hold,
        return_to_primary: p.return_to_primary != 0,
    })
}

pub(crate) unsafe fn supervisor_status<T: Real, P, F>(
    c: *const <Supervisor<T, P, F> as Object>::Opaque,
    status: *mut QuadSupervisorStatus<T>,
) -> QuadStatus
where
    P: Controller<T>,
    F: Controller<T>,
    Supervisor<T, P, F>: Object,
{
    call(|| unsafe {
        let s = get::<Supervisor<T, P, F>>(c)?.status();
        let o = out(status)?;
        let (last_time, last_reason) = match s.last_switch {
            None => (T::zero(), 0),
            Some((t, why)) => (
                t,
                match why {
                    SwitchReason::PrimaryError(_) => 1,
                    SwitchReason::NonFiniteCommand => 2,
                    SwitchReason::OutOfLimits => 3,
                    SwitchReason::TiltEnvelope => 4,
                    SwitchReason::Recovered => 5,
                    SwitchReason::EstimatorFault => 6,
                },
            ),
        };
        put(
            o,
            QuadSupervisorStatus {
                active: u32::from(s.active == Active::Fallback),
                switches: s.switches,
                held: s.held,
                last_reason,
                last_time,
                estimator_faults: s.estimator_faults,
            },
        );
        Ok(())
    })
}

/// Hands the estimator's health to the supervisor for its next updates.
/// Not refused when a figure is NaN: that is a fault the supervisor acts
/// on (it switches to the fallback).
pub(crate) unsafe fn supervisor_set_health<T: Real, P, F>(
    c: *mut <Supervisor<T, P, F> as Object>::Opaque,
    health: *const QuadEstimatorHealth<T>,
) -> QuadStatus
where
    P: Controller<T>,
    F: Controller<T>,
    Supervisor<T, P, F>: Object,
{
    call(|| unsafe {
        let sup = get_mut::<Supervisor<T, P, F>>(c)?;
        let h = read(health)?.health();
        sup.set_estimator_health(&h);
        Ok(())
    })
}

/// Replaces the supervisor's health limits.
pub(crate) unsafe fn supervisor_set_limits<T: Real, P, F>(
    c: *mut <Supervisor<T, P, F> as Object>::Opaque,
    limits: *const QuadHealthLimits<T>,
) -> QuadStatus
where
    P: Controller<T> + Clone,
    F: Controller<T> + Clone,
    Supervisor<T, P, F>: Object,
{
    call(|| unsafe {
        let sup = get_mut::<Supervisor<T, P, F>>(c)?;
        let l = read(limits)?;
        all_finite(&[
            l.max_nis_per_dof,
            l.max_position_sigma,
            l.max_attitude_sigma,
        ])?;
        let limits = HealthLimits {
            max_nis_per_dof: l.max_nis_per_dof,
            max_position_sigma: l.max_position_sigma,
            max_attitude_sigma: l.max_attitude_sigma,
            max_rejections: l.max_rejections,
        };
        *sup = ctl(sup.clone().with_health_limits(limits))?;
        Ok(())
    })
}

// ---- estimator --------------------------------------------------------------

/// The error-state EKF of the ABI: quad-estimate's [`Eskf`], the last gyro
/// sample (the body rates of the state, bias-corrected) and the running
/// NIS average of its health.
#[derive(Clone, Debug)]
pub(crate) struct EskfCell<T: Real> {
    eskf: Eskf<T>,
    gyro: Vector3<T>,
    /// The recent NIS of the position source, for the health figures
    /// (the same average as quad-sim's estimator loop).
    nis_average: NisAverage<T>,
}

pub(crate) unsafe fn eskf_config_default<T: Real>(config: *mut QuadEskfConfig<T>) -> QuadStatus {
    call(|| unsafe {
        let o = out(config)?;
        put(
            o,
            QuadEskfConfig::from_parts(&Config::default(), &Uncertainty::default()),
        );
        Ok(())
    })
}

pub(crate) unsafe fn eskf_init<T: Real>(
    e: *mut <EskfCell<T> as Object>::Opaque,
    size: usize,
    config: *const QuadEskfConfig<T>,
    initial: *const QuadState<T>,
) -> QuadStatus
where
    EskfCell<T>: Object,
{
    call(|| unsafe {
        init(e, size, || {
            let (cfg, u) = if config.is_null() {
                (Config::default(), Uncertainty::default())
            } else {
                read(config)?.parts()?
            };
            let x = read(initial)?.state()?;
            let rigid = RigidState::from_euler(&x)?;
            let nominal = Nominal {
                position: rigid.position,
                velocity: rigid.velocity,
                attitude: rigid.attitude,
                ..Nominal::default()
            };
            Ok(EskfCell {
                eskf: Eskf::new(cfg, nominal, u)?,
                gyro: rigid.rates,
                nis_average: NisAverage::default(),
            })
        })
    })
}

pub(crate) unsafe fn eskf_propagate<T: Real>(
    e: *mut <EskfCell<T> as Object>::Opaque,
    gyro: *const [T; 3],
    accel: *const [T; 3],
    dt: T,
) -> QuadStatus
where
    EskfCell<T>: Object,
{
    call(|| unsafe {
        let cell = get_mut::<EskfCell<T>>(e)?;
        let (g, a) = (read(gyro)?, read(accel)?);
        all_finite(g)?;
        all_finite(a)?;
        finite(dt)?;
        if !(dt > T::zero()) {
            return Err(QuadStatus::InvalidArgument);
        }
        let imu = ImuSample::new(v3(g), v3(a));
        cell.eskf.propagate(&imu, dt)?;
        cell.gyro = imu.gyro;
        Ok(())
    })
}

/// Fuses the measurement `m` builds (reading and checking the caller's
/// arrays) and writes the verdict.
pub(crate) unsafe fn eskf_fuse<T: Real>(
    e: *mut <EskfCell<T> as Object>::Opaque,
    m: impl FnOnce() -> AbiResult<Measurement<T>>,
    fusion: *mut QuadFusion<T>,
) -> QuadStatus
where
    EskfCell<T>: Object,
{
    call(|| unsafe {
        let cell = get_mut::<EskfCell<T>>(e)?;
        let m = m()?;
        let o = out(fusion)?;
        let f = cell.eskf.fuse(&m)?;
        if let Some(per_dof) = f.nis().and_then(|n| position_nis_per_dof(&m, n)) {
            cell.nis_average.add(per_dof);
        }
        put(o, f.into());
        Ok(())
    })
}

/// A mocap pose: `position` (m) and `attitude` `[w, x, y, z]`
/// (renormalized by the filter).
pub(crate) unsafe fn pose<T: Real>(
    position: *const [T; 3],
    attitude: *const [T; 4],
) -> AbiResult<Measurement<T>> {
    // SAFETY: by the contract, readable when non-null and aligned.
    let (p, q) = unsafe { (read(position)?, read(attitude)?) };
    all_finite(p)?;
    all_finite(q)?;
    Ok(Measurement::Pose {
        position: v3(p),
        attitude: UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3])),
    })
}

/// A 3-vector measurement (`GpsPosition` or `GpsVelocity`).
pub(crate) unsafe fn vector3<T: Real>(
    v: *const [T; 3],
    make: fn(Vector3<T>) -> Measurement<T>,
) -> AbiResult<Measurement<T>> {
    // SAFETY: by the contract, readable when non-null and aligned.
    let v = unsafe { read(v)? };
    all_finite(v)?;
    Ok(make(v3(v)))
}

/// A barometric altitude.
pub(crate) fn baro<T: Real>(z: T) -> AbiResult<Measurement<T>> {
    Ok(Measurement::Baro(finite(z)?))
}

pub(crate) unsafe fn eskf_state<T: Real>(
    e: *const <EskfCell<T> as Object>::Opaque,
    near: *const [T; 3],
    state: *mut QuadState<T>,
    deviations: *mut QuadEskfDeviations<T>,
) -> QuadStatus
where
    EskfCell<T>: Object,
{
    call(|| unsafe {
        let cell = get::<EskfCell<T>>(e)?;
        let near = if near.is_null() {
            None
        } else {
            let n = read(near)?;
            all_finite(n)?;
            Some(v3(n))
        };
        let so = out(state)?;
        let dev = if deviations.is_null() {
            None
        } else {
            Some(out(deviations)?)
        };
        let rigid = cell.eskf.nominal().rigid(&cell.gyro);
        let x = match near {
            None => rigid.to_euler()?,
            Some(n) => rigid.to_euler_near(&n)?,
        };
        put(so, QuadState::from_state(&x));
        if let Some(d) = dev {
            put(d, cell.eskf.covariance().into());
        }
        Ok(())
    })
}

pub(crate) unsafe fn eskf_nominal<T: Real>(
    e: *const <EskfCell<T> as Object>::Opaque,
    nominal: *mut QuadEskfNominal<T>,
) -> QuadStatus
where
    EskfCell<T>: Object,
{
    call(|| unsafe {
        let cell = get::<EskfCell<T>>(e)?;
        let o = out(nominal)?;
        put(o, cell.eskf.nominal().into());
        Ok(())
    })
}

pub(crate) unsafe fn eskf_health<T: Real>(
    e: *const <EskfCell<T> as Object>::Opaque,
    health: *mut QuadEstimatorHealth<T>,
) -> QuadStatus
where
    EskfCell<T>: Object,
{
    call(|| unsafe {
        let cell = get::<EskfCell<T>>(e)?;
        let o = out(health)?;
        let h = cell.eskf.health_figures(&cell.nis_average);
        put(
            o,
            QuadEstimatorHealth {
                nis_per_dof: h.nis_per_dof,
                position_sigma: h.position_sigma,
                attitude_sigma: h.attitude_sigma,
                consecutive_rejections: h.consecutive_rejections,
            },
        );
        Ok(())
    })
}

// ---- CARE -------------------------------------------------------------------

/// Solves one CARE of a size the library instantiates.
///
/// # Safety
/// The pointers hold the row-major matrices of the sizes `n`, `m` name.
#[allow(clippy::too_many_arguments)]
unsafe fn care_sized<T: Real, const N: usize, const M: usize>(
    a: *const T,
    b: *const T,
    q: *const T,
    r: *const T,
    p_out: *mut T,
    k_out: *mut T,
    info: *mut QuadCareInfo<T>,
) -> AbiResult {
    let slice = |p: *const T, len: usize| -> AbiResult<&[T]> {
        // SAFETY: checked non-null and aligned; `len` readable by the contract.
        unsafe {
            read(p)?;
            Ok(core::slice::from_raw_parts(p, len))
        }
    };
    let (a, b) = (slice(a, N * N)?, slice(b, N * M)?);
    let (q, r) = (slice(q, N * N)?, slice(r, M * M)?);
    let (po, ko, io) = (out(p_out)?, out(k_out)?, out(info)?);
    let sol = care::solve::<T, N, M>(
        &matrix(a),
        &matrix(b),
        &matrix(q),
        &matrix(r),
        &CareOptions::default(),
    )?;
    // SAFETY: checked non-null and aligned; writable by the contract.
    unsafe {
        store(&sol.p, core::slice::from_raw_parts_mut(po, N * N));
        store(&sol.k, core::slice::from_raw_parts_mut(ko, M * N));
        put(
            io,
            QuadCareInfo {
                sign_iterations: sol.sign_iterations,
                refinement_steps: sol.refinement_steps,
                blocks: u32::try_from(sol.blocks).unwrap_or(u32::MAX),
                residual: sol.residual,
            },
        );
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn care_solve<T: Real>(
    n: usize,
    m: usize,
    a: *const T,
    b: *const T,
    q: *const T,
    r: *const T,
    p_out: *mut T,
    k_out: *mut T,
    info: *mut QuadCareInfo<T>,
) -> QuadStatus {
    call(|| unsafe {
        match (n, m) {
            (2, 1) => care_sized::<T, 2, 1>(a, b, q, r, p_out, k_out, info),
            (12, 4) => care_sized::<T, 12, 4>(a, b, q, r, p_out, k_out, info),
            (16, 4) => care_sized::<T, 16, 4>(a, b, q, r, p_out, k_out, info),
            _ => Err(QuadStatus::Unsupported),
        }
    })
}
