//! The plain C structs of the ABI (state, reference, command, weights,
//! gains), generic over the scalar; the header has one copy per scalar
//! (`QuadState_f64` and the alias `QuadStateF64`, and so on).

use crate::status::{AbiResult, QuadStatus};
use nalgebra::{SMatrix, Vector3, Vector4};
use quad_control::allocation::{Allocation, Limits};
use quad_control::supervisor::EstimatorHealth;
use quad_control::{Command, Diagnostics, Reference};
use quad_estimate::{
    index, Config, Covariance, Fusion, Gate, Health, ImuNoise, MeasurementNoise, Nominal,
    ResetReason, Uncertainty,
};
use quad_model::scalar::Real;
use quad_model::{State, Wrench};

/// Rigid-body state (the 12-vector of the thesis's eq. 38, in order): world
/// position (m) and velocity (m/s), Euler angles roll, pitch, yaw (rad,
/// Z-Y-X, body to world) and body rates p, q, r (rad/s). Layout-identical
/// to an array of 12 scalars.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuadState<T> {
    /// x, y, z (z up), m.
    pub position: [T; 3],
    /// World-frame velocity, m/s.
    pub velocity: [T; 3],
    /// Roll phi, pitch theta, yaw psi, rad.
    pub euler: [T; 3],
    /// Body rates p, q, r, rad/s.
    pub rates: [T; 3],
}

/// A reference sample: desired position and its derivatives (world frame)
/// and yaw with its derivatives. Zero derivatives for a set point.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuadReference<T> {
    /// Position, m.
    pub position: [T; 3],
    /// Velocity, m/s.
    pub velocity: [T; 3],
    /// Acceleration, m/s^2.
    pub acceleration: [T; 3],
    /// Jerk, m/s^3.
    pub jerk: [T; 3],
    /// Snap, m/s^4.
    pub snap: [T; 3],
    /// Yaw, rad.
    pub yaw: T,
    /// Yaw rate, rad/s.
    pub yaw_rate: T,
    /// Yaw acceleration, rad/s^2.
    pub yaw_acceleration: T,
}

/// Bit of a limits mask: rotor `i` (0..=3) ended at its lower speed limit
/// (`QUAD_LIMIT_LOW << i`).
pub const QUAD_LIMIT_LOW: u32 = 1;
/// Bit of a limits mask: rotor `i` ended at its upper speed limit
/// (`QUAD_LIMIT_HIGH << i`).
pub const QUAD_LIMIT_HIGH: u32 = 1 << 4;
/// Bit of a limits mask: roll and pitch torque were scaled down.
pub const QUAD_LIMIT_ROLL_PITCH_SCALED: u32 = 1 << 8;
/// Bit of a limits mask: thrust was moved away from the demand.
pub const QUAD_LIMIT_THRUST_SHIFTED: u32 = 1 << 9;
/// Bit of a limits mask: yaw torque was scaled down.
pub const QUAD_LIMIT_YAW_SCALED: u32 = 1 << 10;
/// Bit of a limits mask: no speeds met the limits with zero torque; the
/// speeds were clipped.
pub const QUAD_LIMIT_CLIPPED: u32 = 1 << 11;

fn limits_mask(l: &Limits) -> u32 {
    let mut m = 0;
    for i in 0..4 {
        m |= u32::from(l.low[i]) * (QUAD_LIMIT_LOW << i);
        m |= u32::from(l.high[i]) * (QUAD_LIMIT_HIGH << i);
    }
    m | (u32::from(l.roll_pitch_scaled) * QUAD_LIMIT_ROLL_PITCH_SCALED)
        | (u32::from(l.thrust_shifted) * QUAD_LIMIT_THRUST_SHIFTED)
        | (u32::from(l.yaw_scaled) * QUAD_LIMIT_YAW_SCALED)
        | (u32::from(l.clipped) * QUAD_LIMIT_CLIPPED)
}

/// What a controller commands at one update.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuadCommand<T> {
    /// Wrench the control law asked for: thrust (N) along body z, torques
    /// about body x, y, z (N m).
    pub wrench: [T; 4],
    /// Wrench the allocated rotor speeds produce.
    pub achieved: [T; 4],
    /// Rotor speeds inside their limits, rad/s: send these to the motors.
    pub rotor_speeds: [T; 4],
    /// Limits the allocation ran into (`QUAD_LIMIT_*` bits; 0 for none).
    pub limits: u32,
}

/// The result of an allocation.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuadAllocation<T> {
    /// Rotor speeds inside their limits, rad/s.
    pub rotor_speeds: [T; 4],
    /// The wrench they produce.
    pub achieved: [T; 4],
    /// Fraction of the demanded roll/pitch torque delivered.
    pub roll_pitch_scale: T,
    /// Fraction of the demanded yaw torque delivered.
    pub yaw_scale: T,
    /// `QUAD_LIMIT_*` bits.
    pub limits: u32,
}

/// Solver statistics of a controller's last update (zero for controllers
/// that do not iterate).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuadDiagnostics<T> {
    /// Iterations the last update used.
    pub iterations: u32,
    /// 1 if it stopped at its iteration cap, else 0.
    pub cap_hit: u32,
    /// Cost before optimisation (warm start).
    pub cost_before: T,
    /// Cost after optimisation.
    pub cost_after: T,
    /// Norm of the (projected) gradient at the end.
    pub gradient_norm: T,
    /// Worst soft-constraint violation over the horizon, rad.
    pub constraint_violation: T,
}

/// LQR weights of `J = integral x'Qx + u'Ru`: `q` is 12 x 12 (state order
/// of `QuadState`), `r` is 4 x 4 (wrench order), both row-major.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadLqrWeights<T> {
    /// State weight, row-major.
    pub q: [T; 144],
    /// Input weight, row-major.
    pub r: [T; 16],
}

/// The weights of one axis of the feedback-linearization LQR (a double
/// integrator): `Q = diag(q_pos, q_vel)`, `R = r`. Always double: the
/// gains are synthesized in the scalar of the controller from these.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadAxisWeights {
    /// Weight on the axis's position error.
    pub q_pos: f64,
    /// Weight on its rate error.
    pub q_vel: f64,
    /// Weight on its input.
    pub r: f64,
}

/// Gains of the inverse-dynamics controller (Beniak and Gudzenko, eq. 12
/// and 14) and the limits of its acceleration inversion.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadInverseDynamicsGains<T> {
    /// Position gain C1, 1/s^2.
    pub c1: T,
    /// Velocity gain C2, 1/s.
    pub c2: T,
    /// Angle gain C3, 1/s^2.
    pub c3: T,
    /// Angular-rate gain C4, 1/s.
    pub c4: T,
    /// Largest tilt of the thrust axis, rad.
    pub max_tilt: T,
    /// Smallest vertical specific force, fraction of g.
    pub min_lift: T,
}

/// Gains of the geometric SE(3) controller (Lee, Leok, McClamroch 2010),
/// per axis and normalised; the attitude error is the saturated one and
/// the lift floor 0.1 g (`GeometricGains::new`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadGeometricGains<T> {
    /// Position gain per world axis, 1/s^2.
    pub kx: [T; 3],
    /// Velocity gain per world axis, 1/s.
    pub kv: [T; 3],
    /// Attitude gain per body axis, 1/s^2.
    pub kr: [T; 3],
    /// Angular-rate gain per body axis, 1/s.
    pub kw: [T; 3],
}

/// Loop rates of the P/PID cascade, Hz: the rate loop runs at `base`
/// (the rate the controller is called at), attitude and position every
/// `round(base / rate)` calls.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadCascadeRates<T> {
    /// Rate-loop (call) rate, Hz.
    pub base: T,
    /// Attitude-loop rate, Hz.
    pub attitude: T,
    /// Position-loop rate, Hz.
    pub position: T,
}

/// When the supervisor switches from its primary to its fallback and back.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadSwitchPolicy<T> {
    /// Tilt beyond which the primary is abandoned, rad (default 1.0).
    pub max_tilt: T,
    /// Tilt under which the primary may take over again, rad (default 0.3).
    pub recover_tilt: T,
    /// Least time on the fallback before returning, s (default 1.0).
    pub dwell: T,
    /// Longest time the last good command is held while the state is not
    /// finite, s (default 0.1).
    pub max_hold: T,
    /// 1 to return to the primary at all (default), 0 never to.
    pub return_to_primary: u32,
}

/// The supervisor's switching state.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuadSupervisorStatus<T> {
    /// 0 while the primary is in charge, 1 on the fallback.
    pub active: u32,
    /// Switches so far (both directions).
    pub switches: u32,
    /// Updates answered with the held last good command.
    pub held: u32,
    /// Why it switched last: 0 never, 1 primary error, 2 non-finite
    /// command, 3 out of limits, 4 tilt envelope, 5 recovered, 6 state
    /// estimator health.
    pub last_reason: u32,
    /// Time of the last switch, s (0 if never).
    pub last_time: T,
    /// Updates at which the estimator's health (given by
    /// `quad_supervisor_set_estimator_health_*`) broke a bound of the
    /// health limits; the primary was not asked then.
    pub estimator_faults: u32,
}

/// What a CARE solve reports besides `P` and `K`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuadCareInfo<T> {
    /// Newton steps of the sign iteration (largest over the blocks).
    pub sign_iterations: u32,
    /// Newton-Kleinman refinement steps kept.
    pub refinement_steps: u32,
    /// Independent blocks the problem decoupled into.
    pub blocks: u32,
    /// Relative residual of the Riccati equation.
    pub residual: T,
}

pub(crate) fn finite<T: Real>(x: T) -> AbiResult<T> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(QuadStatus::NonFinite)
    }
}

pub(crate) fn all_finite<T: Real>(xs: &[T]) -> AbiResult {
    if xs.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(QuadStatus::NonFinite)
    }
}

pub(crate) fn v3<T: Real>(a: &[T; 3]) -> Vector3<T> {
    Vector3::new(a[0], a[1], a[2])
}

pub(crate) fn v4<T: Real>(a: &[T; 4]) -> Vector4<T> {
    Vector4::new(a[0], a[1], a[2], a[3])
}

pub(crate) fn a4<T: Real>(v: &Vector4<T>) -> [T; 4] {
    [v[0], v[1], v[2], v[3]]
}

pub(crate) fn wrench_array<T: Real>(w: &Wrench<T>) -> [T; 4] {
    a4(&w.to_vector())
}

/// A row-major `R x C` matrix from `R * C` scalars.
pub(crate) fn matrix<T: Real, const R: usize, const C: usize>(a: &[T]) -> SMatrix<T, R, C> {
    SMatrix::from_fn(|i, j| a[i * C + j])
}

/// Writes `m` row-major into `out` (`R * C` scalars).
pub(crate) fn store<T: Real, const R: usize, const C: usize>(m: &SMatrix<T, R, C>, out: &mut [T]) {
    for i in 0..R {
        for j in 0..C {
            out[i * C + j] = m[(i, j)];
        }
    }
}

impl<T: Real> QuadState<T> {
    /// The state, refused with `NonFinite` if any component is not finite.
    pub(crate) fn state(&self) -> AbiResult<State<T>> {
        let s = self.state_unchecked();
        if s.is_finite() {
            Ok(s)
        } else {
            Err(QuadStatus::NonFinite)
        }
    }

    /// The state as it is (for the supervisor, which handles non-finite
    /// states itself).
    pub(crate) fn state_unchecked(&self) -> State<T> {
        State {
            position: v3(&self.position),
            velocity: v3(&self.velocity),
            euler: v3(&self.euler),
            rates: v3(&self.rates),
        }
    }

    pub(crate) fn from_state(s: &State<T>) -> Self {
        let a = |v: &Vector3<T>| [v.x, v.y, v.z];
        Self {
            position: a(&s.position),
            velocity: a(&s.velocity),
            euler: a(&s.euler),
            rates: a(&s.rates),
        }
    }
}

impl<T: Real> QuadReference<T> {
    /// The reference, refused with `NonFinite` if any component is not
    /// finite.
    pub(crate) fn reference(&self) -> AbiResult<Reference<T>> {
        let r = Reference {
            position: v3(&self.position),
            velocity: v3(&self.velocity),
            acceleration: v3(&self.acceleration),
            jerk: v3(&self.jerk),
            snap: v3(&self.snap),
            yaw: self.yaw,
            yaw_rate: self.yaw_rate,
            yaw_acceleration: self.yaw_acceleration,
        };
        if r.is_finite() {
            Ok(r)
        } else {
            Err(QuadStatus::NonFinite)
        }
    }

    pub(crate) fn from_reference(r: &Reference<T>) -> Self {
        let a = |v: &Vector3<T>| [v.x, v.y, v.z];
        Self {
            position: a(&r.position),
            velocity: a(&r.velocity),
            acceleration: a(&r.acceleration),
            jerk: a(&r.jerk),
            snap: a(&r.snap),
            yaw: r.yaw,
            yaw_rate: r.yaw_rate,
            yaw_acceleration: r.yaw_acceleration,
        }
    }
}

impl<T: Real> From<Command<T>> for QuadCommand<T> {
    fn from(c: Command<T>) -> Self {
        Self {
            wrench: wrench_array(&c.wrench),
            achieved: wrench_array(&c.achieved),
            rotor_speeds: a4(&c.rotor_speeds),
            limits: limits_mask(&c.limits),
        }
    }
}

impl<T: Real> From<Allocation<T>> for QuadAllocation<T> {
    fn from(a: Allocation<T>) -> Self {
        Self {
            rotor_speeds: a4(&a.rotor_speeds),
            achieved: wrench_array(&a.achieved),
            roll_pitch_scale: a.roll_pitch_scale,
            yaw_scale: a.yaw_scale,
            limits: limits_mask(&a.limits),
        }
    }
}

impl<T: Real> From<Diagnostics<T>> for QuadDiagnostics<T> {
    fn from(d: Diagnostics<T>) -> Self {
        Self {
            iterations: d.iterations,
            cap_hit: u32::from(d.cap_hit),
            cost_before: d.cost_before,
            cost_after: d.cost_after,
            gradient_norm: d.gradient_norm,
            constraint_violation: d.constraint_violation,
        }
    }
}

/// One rotor of a symmetric frame (all four are alike).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadRotorSpec<T> {
    /// Thrust coefficient, N s^2 (thrust = k_thrust w^2).
    pub k_thrust: T,
    /// Drag-torque coefficient, N m s^2.
    pub k_torque: T,
    /// Lowest speed, rad/s.
    pub speed_min: T,
    /// Highest speed, rad/s.
    pub speed_max: T,
    /// Rotor plus motor inertia, kg m^2.
    pub inertia: T,
    /// First-order motor time constant, s; 0 for none (speeds follow
    /// commands at once).
    pub time_constant: T,
}

/// The airframe presets (`quad_params_preset_*`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuadAirframe {
    /// Belkheiri et al. 2012, Table I ("+" frame).
    Belkheiri2012 = 0,
    /// The same with the thesis's aerodynamic drag.
    Belkheiri2012WithDrag = 1,
    /// Beniak and Gudzenko 2016, the asymmetric frame as published.
    Beniak2016 = 2,
    /// The Beniak frame with rotor limits that allow hover.
    Beniak2016Hoverable = 3,
}

/// Rotor layout of a symmetric frame (`quad_params_symmetric_*`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuadFrameShape {
    /// Rotors on the body axes ("+").
    Plus = 0,
    /// Rotors at 45 degrees to the body axes ("x").
    X = 1,
}

/// Configuration of the error-state EKF (quad-estimate's `Config`) and its
/// initial standard deviations (`Uncertainty`), flat.
/// `quad_eskf_config_default_*` fills the defaults: a BMI088-class IMU,
/// mocap at 1 mm and 0.2 deg, a consumer GNSS, a MEMS barometer, gates at
/// the 99.9 % points of chi-square.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadEskfConfig<T> {
    /// Gyro white noise density, rad/s/sqrt(Hz).
    pub gyro_density: T,
    /// Accelerometer white noise density, m/s^2/sqrt(Hz).
    pub accel_density: T,
    /// Gyro bias random walk, rad/s^2/sqrt(Hz).
    pub gyro_bias_walk: T,
    /// Accelerometer bias random walk, m/s^3/sqrt(Hz).
    pub accel_bias_walk: T,
    /// Mocap position deviation, per axis, m.
    pub mocap_position: T,
    /// Mocap attitude deviation, per axis of the rotation vector, rad.
    pub mocap_attitude: T,
    /// GPS horizontal position deviation, per axis, m.
    pub gps_horizontal: T,
    /// GPS vertical position deviation, m.
    pub gps_vertical: T,
    /// GPS velocity deviation, per axis, m/s.
    pub gps_velocity: T,
    /// Barometric altitude deviation, m.
    pub baro: T,
    /// NIS gate by measurement dimension `m` (index `m - 1`): a
    /// measurement whose `y^T S^-1 y` exceeds it is rejected.
    pub gate: [T; 6],
    /// Largest variance of an observed error component (SI units squared)
    /// before a measurement resets what it observes instead of fusing.
    pub max_variance: T,
    /// Gravitational acceleration along world -z, m/s^2.
    pub gravity: T,
    /// Longest accepted IMU interval, s.
    pub max_dt: T,
    /// Largest accepted gyro component, rad/s.
    pub max_gyro: T,
    /// Largest accepted accelerometer component, m/s^2.
    pub max_accel: T,
    /// Initial position deviation, per axis, m.
    pub initial_position: T,
    /// Initial velocity deviation, per axis, m/s.
    pub initial_velocity: T,
    /// Initial attitude deviation, per axis, rad.
    pub initial_attitude: T,
    /// Initial gyro bias deviation, per axis, rad/s.
    pub initial_gyro_bias: T,
    /// Initial accelerometer bias deviation, per axis, m/s^2.
    pub initial_accel_bias: T,
    /// Consecutive rejections of one source after which its next
    /// measurement resets what it observes (at least 1).
    pub max_rejections: u32,
}

impl<T: Real> QuadEskfConfig<T> {
    /// The flat form of a configuration and initial deviations.
    pub(crate) fn from_parts(c: &Config<T>, u: &Uncertainty<T>) -> Self {
        Self {
            gyro_density: c.imu.gyro_density,
            accel_density: c.imu.accel_density,
            gyro_bias_walk: c.imu.gyro_bias_walk,
            accel_bias_walk: c.imu.accel_bias_walk,
            mocap_position: c.noise.mocap_position,
            mocap_attitude: c.noise.mocap_attitude,
            gps_horizontal: c.noise.gps_horizontal,
            gps_vertical: c.noise.gps_vertical,
            gps_velocity: c.noise.gps_velocity,
            baro: c.noise.baro,
            gate: c.gate.threshold,
            max_variance: c.health.max_variance,
            gravity: c.gravity,
            max_dt: c.max_dt,
            max_gyro: c.max_gyro,
            max_accel: c.max_accel,
            initial_position: u.position,
            initial_velocity: u.velocity,
            initial_attitude: u.attitude,
            initial_gyro_bias: u.gyro_bias,
            initial_accel_bias: u.accel_bias,
            max_rejections: c.health.max_rejections,
        }
    }

    /// The configuration and initial deviations, refused with `NonFinite`
    /// if a number is not finite (ranges are the filter's to check).
    pub(crate) fn parts(&self) -> AbiResult<(Config<T>, Uncertainty<T>)> {
        all_finite(&[
            self.gyro_density,
            self.accel_density,
            self.gyro_bias_walk,
            self.accel_bias_walk,
            self.mocap_position,
            self.mocap_attitude,
            self.gps_horizontal,
            self.gps_vertical,
            self.gps_velocity,
            self.baro,
            self.max_variance,
            self.gravity,
            self.max_dt,
            self.max_gyro,
            self.max_accel,
            self.initial_position,
            self.initial_velocity,
            self.initial_attitude,
            self.initial_gyro_bias,
            self.initial_accel_bias,
        ])?;
        all_finite(&self.gate)?;
        let config = Config {
            imu: ImuNoise {
                gyro_density: self.gyro_density,
                accel_density: self.accel_density,
                gyro_bias_walk: self.gyro_bias_walk,
                accel_bias_walk: self.accel_bias_walk,
            },
            noise: MeasurementNoise {
                mocap_position: self.mocap_position,
                mocap_attitude: self.mocap_attitude,
                gps_horizontal: self.gps_horizontal,
                gps_vertical: self.gps_vertical,
                gps_velocity: self.gps_velocity,
                baro: self.baro,
            },
            gate: Gate {
                threshold: self.gate,
            },
            health: Health {
                max_rejections: self.max_rejections,
                max_variance: self.max_variance,
            },
            gravity: self.gravity,
            max_dt: self.max_dt,
            max_gyro: self.max_gyro,
            max_accel: self.max_accel,
        };
        let uncertainty = Uncertainty {
            position: self.initial_position,
            velocity: self.initial_velocity,
            attitude: self.initial_attitude,
            gyro_bias: self.initial_gyro_bias,
            accel_bias: self.initial_accel_bias,
        };
        Ok((config, uncertainty))
    }
}

/// The EKF's nominal state: the estimate, with the attitude as a
/// quaternion and the IMU bias estimates.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuadEskfNominal<T> {
    /// Position, world frame, m.
    pub position: [T; 3],
    /// Velocity, world frame, m/s.
    pub velocity: [T; 3],
    /// Attitude, body to world, unit quaternion `[w, x, y, z]` (Hamilton).
    pub attitude: [T; 4],
    /// Gyro bias, rad/s.
    pub gyro_bias: [T; 3],
    /// Accelerometer bias, m/s^2.
    pub accel_bias: [T; 3],
}

impl<T: Real> From<&Nominal<T>> for QuadEskfNominal<T> {
    fn from(n: &Nominal<T>) -> Self {
        let a = |v: &Vector3<T>| [v.x, v.y, v.z];
        let q = n.attitude.quaternion();
        Self {
            position: a(&n.position),
            velocity: a(&n.velocity),
            attitude: [q.w, q.i, q.j, q.k],
            gyro_bias: a(&n.gyro_bias),
            accel_bias: a(&n.accel_bias),
        }
    }
}

/// Standard deviations of the EKF's error state (square roots of the
/// covariance's diagonal), per axis.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuadEskfDeviations<T> {
    /// Position, m.
    pub position: [T; 3],
    /// Velocity, m/s.
    pub velocity: [T; 3],
    /// Attitude (rotation vector in the body frame), rad.
    pub attitude: [T; 3],
    /// Gyro bias, rad/s.
    pub gyro_bias: [T; 3],
    /// Accelerometer bias, m/s^2.
    pub accel_bias: [T; 3],
}

impl<T: Real> From<&Covariance<T>> for QuadEskfDeviations<T> {
    fn from(p: &Covariance<T>) -> Self {
        let s = |k: usize| quad_estimate::monitor::deviations3(p, k);
        Self {
            position: s(index::POSITION),
            velocity: s(index::VELOCITY),
            attitude: s(index::ATTITUDE),
            gyro_bias: s(index::GYRO_BIAS),
            accel_bias: s(index::ACCEL_BIAS),
        }
    }
}

/// What became of a measurement (`quad_eskf_fuse_*`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuadFusion<T> {
    /// A `QuadFusionOutcome`: accepted, rejected by the gate (the filter
    /// unchanged but for the source's rejection count) or reset from it.
    pub outcome: u32,
    /// For a reset, a `QuadResetReason`; 0 otherwise.
    pub reset_reason: u32,
    /// For a reset after rejections: the `QuadSource` whose measurements
    /// were rejected (0 otherwise).
    pub reset_source: u32,
    /// Consecutive rejections that caused a reset (0 otherwise).
    pub reset_count: u32,
    /// For a reset by variance: the error-state index (0..15: position,
    /// velocity, attitude, gyro bias, accel bias, 3 each).
    pub reset_index: u32,
    /// Normalized innovation squared `y^T S^-1 y` (accepted or rejected;
    /// 0 for a reset).
    pub nis: T,
    /// The gate it exceeded (rejected; 0 otherwise).
    pub threshold: T,
    /// For a reset by variance: the variance (0 otherwise).
    pub reset_variance: T,
}

impl<T: Real> From<Fusion<T>> for QuadFusion<T> {
    fn from(f: Fusion<T>) -> Self {
        let z = Self {
            outcome: 0,
            reset_reason: 0,
            reset_source: 0,
            reset_count: 0,
            reset_index: 0,
            nis: T::zero(),
            threshold: T::zero(),
            reset_variance: T::zero(),
        };
        match f {
            Fusion::Accepted { nis } => Self {
                outcome: QuadFusionOutcome::Accepted as u32,
                nis,
                ..z
            },
            Fusion::Rejected { nis, threshold } => Self {
                outcome: QuadFusionOutcome::Rejected as u32,
                nis,
                threshold,
                ..z
            },
            Fusion::Reset { reason } => {
                let outcome = QuadFusionOutcome::Reset as u32;
                match reason {
                    ResetReason::Requested => Self {
                        outcome,
                        reset_reason: QuadResetReason::Requested as u32,
                        ..z
                    },
                    ResetReason::Rejections { source, count } => Self {
                        outcome,
                        reset_reason: QuadResetReason::Rejections as u32,
                        reset_source: source as u32,
                        reset_count: count,
                        ..z
                    },
                    ResetReason::Variance { index, variance } => Self {
                        outcome,
                        reset_reason: QuadResetReason::Variance as u32,
                        reset_index: u32::try_from(index).unwrap_or(u32::MAX),
                        reset_variance: variance,
                        ..z
                    },
                }
            }
        }
    }
}

/// `QuadFusion::outcome`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuadFusionOutcome {
    /// Fused.
    Accepted = 0,
    /// Outside the gate: not fused.
    Rejected = 1,
    /// The observed components were reinitialized from the measurement.
    Reset = 2,
}

/// `QuadFusion::reset_reason`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuadResetReason {
    /// Not a reset.
    None = 0,
    /// Asked for.
    Requested = 1,
    /// The source was rejected `max_rejections` times in a row.
    Rejections = 2,
    /// An observed variance exceeded `max_variance`.
    Variance = 3,
}

/// Where a measurement comes from (`QuadFusion::reset_source`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuadSource {
    /// Mocap pose.
    Mocap = 0,
    /// GPS position.
    GpsPosition = 1,
    /// GPS velocity.
    GpsVelocity = 2,
    /// Barometer.
    Baro = 3,
}

/// The state estimator's health, the fault signal of the supervisor
/// (quad-control's `EstimatorHealth`): `quad_eskf_health_*` computes it,
/// `quad_supervisor_set_estimator_health_*` hands it over.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuadEstimatorHealth<T> {
    /// Recent normalized innovation squared per degree of freedom of the
    /// position source (1 for a consistent filter).
    pub nis_per_dof: T,
    /// Largest position standard deviation, m.
    pub position_sigma: T,
    /// Largest attitude standard deviation, rad.
    pub attitude_sigma: T,
    /// Consecutive rejections of the most-rejected source.
    pub consecutive_rejections: u32,
}

impl<T: Real> QuadEstimatorHealth<T> {
    pub(crate) fn health(&self) -> EstimatorHealth<T> {
        EstimatorHealth {
            nis_per_dof: self.nis_per_dof,
            position_sigma: self.position_sigma,
            attitude_sigma: self.attitude_sigma,
            consecutive_rejections: self.consecutive_rejections,
        }
    }
}

/// Bounds on the estimator's health beyond which the supervisor hands
/// over to its fallback (quad-control's `HealthLimits`; the bounds are
/// inclusive). Defaults: NIS per dof 4, position deviation 1 m, attitude
/// deviation 0.1 rad, 5 rejections.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadHealthLimits<T> {
    /// Largest recent NIS per degree of freedom.
    pub max_nis_per_dof: T,
    /// Largest position deviation, m.
    pub max_position_sigma: T,
    /// Largest attitude deviation, rad.
    pub max_attitude_sigma: T,
    /// Most consecutive rejections.
    pub max_rejections: u32,
}
