//! Sensor models: what a vehicle measures of the truth. An IMU (gyro and
//! accelerometer), a motion-capture pose, a GPS-like position and velocity
//! and a barometer, each seeded, configurable per scenario and
//! fault-injectable (dropout, outlier, frozen value).
//!
//! The generation functions ([`Imu::sample`], [`pose`], [`gps_position`],
//! [`gps_velocity`], [`baro`]) are the one place measurements are drawn:
//! the simulator's streams ([`SensorStreams`]) and quad-estimate's tests
//! both call them, with their own random source ([`Normal`]).
//!
//! # Models
//!
//! **IMU** (the model the filter assumes, quad-estimate's crate
//! documentation, plus a scale error it does not estimate):
//!
//! ```text
//! w_m = (I + S_g) w + b_g + n_g,      a_m = (I + S_a) f + b_a + n_a
//! b_g <- b_g + s_bg sqrt(dt) n,       b_a <- b_a + s_ba sqrt(dt) n
//! ```
//!
//! with `f = R^T (a - g)` the specific force in the body, `n_g`, `n_a`
//! white of deviation `s / sqrt(dt)` for a density `s` sampled every `dt`
//! (Solà 2017, sec. 5.4.3), `S_g`, `S_a` diagonal scale errors. Default
//! magnitudes, those of a small MEMS IMU of the Bosch BMI088 class
//! ([`quad_estimate::ImuNoise::default`]: gyro 0.014 deg/s/sqrt(Hz),
//! accelerometer 175 ug/sqrt(Hz), bias walks of a few times the Allan
//! floor), turn-on biases of 0.1 deg/s and 20 mg deviation (BMI088
//! datasheet: gyro zero-rate offset up to 1 deg/s, accelerometer offset up
//! to 20 mg, of which calibration leaves a fraction), scale errors
//! +-0.2 % (datasheet sensitivity tolerance 1-2 %, calibrated).
//!
//! In the closed loop the IMU reports, for the interval `(t0, t1]` it
//! integrates, the mean body rate `Log(q0^-1 q1) / dt` and the mean
//! specific force `R0^T ((v1 - v0) / dt - g)` of the truth: the
//! delta-angle and delta-velocity a real IMU accumulates, so that the
//! filter's zero-order hold over the interval is exact but for the noise.
//!
//! **Mocap**: position plus white noise per axis, attitude `q Exp(n)`;
//! **GPS**: position (horizontal and vertical deviations) and velocity
//! plus white noise; **barometer**: altitude plus white noise. The
//! deviations are [`quad_estimate::MeasurementNoise`]'s (1 mm and 0.2 deg
//! for mocap; 1 m, 1.5 m and 0.1 m/s for GPS; 0.3 m for the barometer).
//!
//! # Streams, latency and faults
//!
//! A [`StreamConfig`] samples the truth at its rate (a multiple of the
//! plant step) and delivers each measurement `latency` seconds later,
//! stamped with its capture time, so the filter fuses it at that time
//! ([`quad_estimate::Delayed`]). Faults act on the captured value: a
//! [`StreamFault::Dropout`] loses every capture in its window, a
//! [`StreamFault::Outlier`] adds an offset to the captures in its window, a
//! [`StreamFault::Frozen`] repeats the last value captured before the window
//! (a sensor stuck on its last reading). `drop_probability` loses captures
//! at random.

use crate::error::SimError;
use crate::rng::Rng;
use nalgebra::{UnitQuaternion, Vector3};
use quad_estimate::{ImuNoise, ImuSample, Measurement, MeasurementNoise};
use std::collections::VecDeque;

/// A source of standard normal numbers.
pub trait Normal {
    /// One draw of `N(0, 1)`.
    fn normal(&mut self) -> f64;
}

impl Normal for Rng {
    fn normal(&mut self) -> f64 {
        Rng::normal(self)
    }
}

/// `sigma * n`, `n` standard normal per axis (drawn x, y, z).
pub fn noise3(rng: &mut dyn Normal, sigma: &Vector3<f64>) -> Vector3<f64> {
    let n = Vector3::new(rng.normal(), rng.normal(), rng.normal());
    n.component_mul(sigma)
}

/// The IMU's error model (see the [module documentation](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuModel {
    /// Noise densities and bias random walks.
    pub noise: ImuNoise<f64>,
    /// Deviation of the turn-on biases (gyro \[rad/s\], accelerometer
    /// \[m/s^2\]), drawn per axis at the start of a run.
    pub bias_sigma: (f64, f64),
    /// Scale errors per axis, gyro and accelerometer (0.002 = +0.2 %).
    pub gyro_scale: Vector3<f64>,
    /// Accelerometer scale errors per axis.
    pub accel_scale: Vector3<f64>,
    /// Sample rate \[Hz\]; must divide the plant rate.
    pub rate: f64,
}

impl Default for ImuModel {
    /// BMI088-class noise, turn-on biases 0.1 deg/s and 20 mg, scale
    /// errors of +-0.2 % on alternating axes, 1 kHz.
    fn default() -> Self {
        Self {
            noise: ImuNoise::default(),
            bias_sigma: (0.1_f64.to_radians(), 0.02 * 9.81),
            gyro_scale: Vector3::new(0.002, -0.002, 0.002),
            accel_scale: Vector3::new(-0.002, 0.002, -0.002),
            rate: 1000.0,
        }
    }
}

impl ImuModel {
    /// The model without scale errors (what the filter assumes).
    pub fn without_scale_errors(mut self) -> Self {
        self.gyro_scale = Vector3::zeros();
        self.accel_scale = Vector3::zeros();
        self
    }

    fn validate(&self) -> Result<(), SimError> {
        let n = &self.noise;
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        let all = [
            n.gyro_density,
            n.accel_density,
            n.gyro_bias_walk,
            n.accel_bias_walk,
            self.bias_sigma.0,
            self.bias_sigma.1,
        ];
        if !all.iter().all(|&v| ok(v)) {
            return Err(SimError::invalid(
                "IMU noise densities, walks and bias deviations must be finite and non-negative",
            ));
        }
        let scale_ok = |s: &Vector3<f64>| s.iter().all(|v| v.is_finite() && v.abs() < 0.5);
        if !(scale_ok(&self.gyro_scale) && scale_ok(&self.accel_scale)) {
            return Err(SimError::invalid(
                "IMU scale errors must be finite and below 50 %",
            ));
        }
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(SimError::invalid(format!(
                "IMU rate must be positive and finite, got {}",
                self.rate
            )));
        }
        Ok(())
    }
}

/// An IMU: its model and its present biases.
#[derive(Clone, Debug, PartialEq)]
pub struct Imu {
    /// The error model.
    pub model: ImuModel,
    /// Present gyro bias \[rad/s\].
    pub gyro_bias: Vector3<f64>,
    /// Present accelerometer bias \[m/s^2\].
    pub accel_bias: Vector3<f64>,
}

impl Imu {
    /// An IMU of `model` with turn-on biases drawn from its
    /// `bias_sigma` (gyro x, y, z, then accelerometer x, y, z).
    pub fn new(model: ImuModel, rng: &mut dyn Normal) -> Self {
        let gyro_bias = noise3(rng, &Vector3::repeat(model.bias_sigma.0));
        let accel_bias = noise3(rng, &Vector3::repeat(model.bias_sigma.1));
        Self {
            model,
            gyro_bias,
            accel_bias,
        }
    }

    /// The sample of true body rate `omega` and specific force `f` (body
    /// frame) over an interval `dt`, then the biases walked over `dt`.
    /// Draws: gyro noise, accelerometer noise, gyro walk, accelerometer
    /// walk (x, y, z each).
    pub fn sample(
        &mut self,
        omega: &Vector3<f64>,
        f: &Vector3<f64>,
        dt: f64,
        rng: &mut dyn Normal,
    ) -> ImuSample<f64> {
        let n = self.model.noise;
        let root = dt.sqrt();
        let gyro = omega
            + omega.component_mul(&self.model.gyro_scale)
            + self.gyro_bias
            + noise3(rng, &Vector3::repeat(n.gyro_density / root));
        let accel = f
            + f.component_mul(&self.model.accel_scale)
            + self.accel_bias
            + noise3(rng, &Vector3::repeat(n.accel_density / root));
        self.gyro_bias += noise3(rng, &Vector3::repeat(n.gyro_bias_walk * root));
        self.accel_bias += noise3(rng, &Vector3::repeat(n.accel_bias_walk * root));
        ImuSample::new(gyro, accel)
    }
}

/// A mocap pose of the true `position` and `attitude`: position noise per
/// axis, attitude `q Exp(n)` (draws: position x, y, z, then attitude).
pub fn pose(
    n: &MeasurementNoise<f64>,
    position: &Vector3<f64>,
    attitude: &UnitQuaternion<f64>,
    rng: &mut dyn Normal,
) -> Measurement<f64> {
    let dp = noise3(rng, &Vector3::repeat(n.mocap_position));
    let dth = noise3(rng, &Vector3::repeat(n.mocap_attitude));
    Measurement::Pose {
        position: position + dp,
        attitude: attitude * UnitQuaternion::from_scaled_axis(dth),
    }
}

/// A GPS position of the true `position`.
pub fn gps_position(
    n: &MeasurementNoise<f64>,
    position: &Vector3<f64>,
    rng: &mut dyn Normal,
) -> Measurement<f64> {
    let s = Vector3::new(n.gps_horizontal, n.gps_horizontal, n.gps_vertical);
    Measurement::GpsPosition(position + noise3(rng, &s))
}

/// A GPS velocity of the true `velocity`.
pub fn gps_velocity(
    n: &MeasurementNoise<f64>,
    velocity: &Vector3<f64>,
    rng: &mut dyn Normal,
) -> Measurement<f64> {
    let s = Vector3::repeat(n.gps_velocity);
    Measurement::GpsVelocity(velocity + noise3(rng, &s))
}

/// A barometric altitude of the true altitude `z`.
pub fn baro(n: &MeasurementNoise<f64>, z: f64, rng: &mut dyn Normal) -> Measurement<f64> {
    Measurement::Baro(z + n.baro * rng.normal())
}

/// A fault of one measurement stream, over `[start, start + duration)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StreamFault {
    /// No measurement captured in the window.
    Dropout {
        /// Start \[s\].
        start: f64,
        /// Length \[s\].
        duration: f64,
    },
    /// Every capture in the window offset by `offset` (position \[m\] for
    /// mocap and GPS position, velocity \[m/s\] for GPS velocity, its z
    /// for the barometer).
    Outlier {
        /// Start \[s\].
        start: f64,
        /// Length \[s\] (one sample: anything up to the sample period).
        duration: f64,
        /// The offset.
        offset: Vector3<f64>,
    },
    /// Every capture in the window repeats the last value captured before
    /// it (a stuck sensor).
    Frozen {
        /// Start \[s\].
        start: f64,
        /// Length \[s\].
        duration: f64,
    },
}

impl StreamFault {
    fn window(&self) -> (f64, f64) {
        match *self {
            StreamFault::Dropout { start, duration }
            | StreamFault::Outlier {
                start, duration, ..
            }
            | StreamFault::Frozen { start, duration } => (start, duration),
        }
    }

    fn active(&self, t: f64) -> bool {
        let (s, d) = self.window();
        t >= s && t < s + d
    }

    fn validate(&self) -> Result<(), SimError> {
        let (s, d) = self.window();
        let offset_ok = match self {
            StreamFault::Outlier { offset, .. } => offset.iter().all(|v| v.is_finite()),
            _ => true,
        };
        if !(s.is_finite() && d.is_finite() && d > 0.0 && offset_ok) {
            return Err(SimError::invalid(format!(
                "sensor stream fault {self:?} needs a finite start, a positive length and a finite offset"
            )));
        }
        Ok(())
    }
}

/// One measurement stream: rate, latency, random drops and faults.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamConfig {
    /// Capture rate \[Hz\]; must divide the plant rate.
    pub rate: f64,
    /// Delay from capture to delivery \[s\] (whole plant steps).
    pub latency: f64,
    /// Probability of losing a capture.
    pub drop_probability: f64,
    /// Faults.
    pub faults: Vec<StreamFault>,
}

impl StreamConfig {
    /// `rate` Hz, `latency` s, no drops or faults.
    pub fn new(rate: f64, latency: f64) -> Self {
        Self {
            rate,
            latency,
            drop_probability: 0.0,
            faults: Vec::new(),
        }
    }

    /// This stream with one more fault.
    #[must_use]
    pub fn with_fault(mut self, fault: StreamFault) -> Self {
        self.faults.push(fault);
        self
    }

    fn validate(&self, what: &str) -> Result<(), SimError> {
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(SimError::invalid(format!(
                "{what} rate must be positive and finite, got {}",
                self.rate
            )));
        }
        if !(self.latency.is_finite() && self.latency >= 0.0) {
            return Err(SimError::invalid(format!(
                "{what} latency must be finite and non-negative, got {}",
                self.latency
            )));
        }
        if !(0.0..=1.0).contains(&self.drop_probability) {
            return Err(SimError::invalid(format!(
                "{what} drop probability must be in [0, 1], got {}",
                self.drop_probability
            )));
        }
        self.faults.iter().try_for_each(StreamFault::validate)
    }
}

/// Every sensor of a vehicle (see the [module documentation](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorSuite {
    /// The IMU.
    pub imu: ImuModel,
    /// Deviations of the position sensors.
    pub noise: MeasurementNoise<f64>,
    /// Motion capture, if fitted.
    pub mocap: Option<StreamConfig>,
    /// GPS position and velocity, if fitted (one stream, two measurements).
    pub gps: Option<StreamConfig>,
    /// Barometer, if fitted.
    pub baro: Option<StreamConfig>,
}

impl SensorSuite {
    /// IMU at 1 kHz and mocap at 100 Hz with 10 ms latency (inside the
    /// 5-20 ms of Vicon and OptiTrack systems over a radio link).
    pub fn mocap() -> Self {
        Self {
            imu: ImuModel::default(),
            noise: MeasurementNoise::default(),
            mocap: Some(StreamConfig::new(100.0, 0.010)),
            gps: None,
            baro: None,
        }
    }

    /// IMU at 1 kHz, GPS position and velocity at 10 Hz with 100 ms
    /// latency, a barometer at 50 Hz with 20 ms.
    pub fn gps() -> Self {
        Self {
            imu: ImuModel::default(),
            noise: MeasurementNoise::default(),
            mocap: None,
            gps: Some(StreamConfig::new(10.0, 0.100)),
            baro: Some(StreamConfig::new(50.0, 0.020)),
        }
    }

    /// The suite called `name` (`mocap` or `gps`).
    pub fn named(name: &str) -> Result<Self, SimError> {
        match name {
            "mocap" => Ok(Self::mocap()),
            "gps" => Ok(Self::gps()),
            _ => Err(SimError::BadNumber {
                what: "sensor suite".to_string(),
                value: name.to_string(),
                expected: "mocap or gps".to_string(),
            }),
        }
    }

    /// Checks every number; `plant_rate` must be a multiple of every rate.
    pub fn validate(&self, plant_rate: f64) -> Result<(), SimError> {
        self.imu.validate()?;
        self.noise
            .validate()
            .map_err(|e| SimError::invalid(format!("sensor noise: {e}")))?;
        divides("IMU", self.imu.rate, plant_rate)?;
        for (what, s) in [
            ("mocap", &self.mocap),
            ("GPS", &self.gps),
            ("barometer", &self.baro),
        ] {
            if let Some(s) = s {
                s.validate(what)?;
                divides(what, s.rate, plant_rate)?;
            }
        }
        if self.mocap.is_none() && self.gps.is_none() {
            return Err(SimError::invalid(
                "a sensor suite needs a position source (mocap or GPS)",
            ));
        }
        Ok(())
    }

    /// The longest latency of its streams \[s\].
    pub fn max_latency(&self) -> f64 {
        [&self.mocap, &self.gps, &self.baro]
            .iter()
            .filter_map(|s| s.as_ref().map(|s| s.latency))
            .fold(0.0, f64::max)
    }
}

fn divides(what: &str, rate: f64, plant_rate: f64) -> Result<u64, SimError> {
    let n = plant_rate / rate;
    let k = n.round();
    if k < 1.0 || (n - k).abs() > 1e-9 * n {
        return Err(SimError::invalid(format!(
            "{what} rate {rate} Hz must divide the plant rate {plant_rate} Hz"
        )));
    }
    Ok(k as u64)
}

/// Which stream a measurement came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StreamKind {
    /// Motion capture.
    Mocap,
    /// GPS (position and velocity).
    Gps,
    /// Barometer.
    Baro,
}

/// A measurement on its way: captured at `stamp`, delivered at `arrival`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Delivery {
    /// The stream.
    pub kind: StreamKind,
    /// Capture time \[s\].
    pub stamp: f64,
    /// Delivery time \[s\].
    pub arrival: f64,
    /// The measurement.
    pub measurement: Measurement<f64>,
    /// Whether a fault (outlier, frozen) altered it.
    pub faulted: bool,
}

/// One stream in flight: its configuration, period in plant steps, the
/// last capture (for a frozen fault) and the queue of captures not yet
/// delivered.
#[derive(Clone, Debug)]
struct Stream {
    kind: StreamKind,
    config: StreamConfig,
    every: u64,
    delay: u64,
    last: Option<[Measurement<f64>; 2]>,
    queue: VecDeque<(u64, Delivery)>,
}

impl Stream {
    fn new(kind: StreamKind, config: &StreamConfig, h: f64) -> Self {
        Self {
            kind,
            config: config.clone(),
            every: (1.0 / (config.rate * h)).round().max(1.0) as u64,
            delay: (config.latency / h).round() as u64,
            last: None,
            queue: VecDeque::new(),
        }
    }
}

/// The true state the sensors read at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// Position, world \[m\].
    pub position: Vector3<f64>,
    /// Velocity, world \[m/s\].
    pub velocity: Vector3<f64>,
    /// Attitude, body to world.
    pub attitude: UnitQuaternion<f64>,
}

/// The sensors of a run: the IMU with its integration interval and the
/// position streams with their queues (see the [module documentation](self)).
#[derive(Clone, Debug)]
pub struct SensorStreams {
    imu: Imu,
    imu_every: u64,
    imu_start: Option<Truth>,
    noise: MeasurementNoise<f64>,
    gravity: f64,
    h: f64,
    streams: Vec<Stream>,
    rng: Rng,
}

impl SensorStreams {
    /// The suite on a plant stepped every `h` s with gravity `gravity`,
    /// its noise drawn from `rng` (the turn-on biases first).
    pub fn new(suite: &SensorSuite, h: f64, gravity: f64, mut rng: Rng) -> Self {
        let imu = Imu::new(suite.imu, &mut rng);
        let mut streams = Vec::new();
        for (kind, s) in [
            (StreamKind::Mocap, &suite.mocap),
            (StreamKind::Gps, &suite.gps),
            (StreamKind::Baro, &suite.baro),
        ] {
            if let Some(s) = s {
                streams.push(Stream::new(kind, s, h));
            }
        }
        Self {
            imu,
            imu_every: (1.0 / (suite.imu.rate * h)).round().max(1.0) as u64,
            imu_start: None,
            noise: suite.noise,
            gravity,
            h,
            streams,
            rng,
        }
    }

    /// The IMU (its present biases are the truth the filter estimates).
    pub fn imu(&self) -> &Imu {
        &self.imu
    }

    /// Bytes these streams hold on the heap: their queues' capacity (the
    /// allocator's own overhead not counted).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        self.streams.capacity() * size_of::<Stream>()
            + self
                .streams
                .iter()
                .map(|s| {
                    s.queue.capacity() * size_of::<(u64, Delivery)>()
                        + s.config.faults.capacity() * size_of::<StreamFault>()
                })
                .sum::<usize>()
    }

    /// IMU period \[s\].
    pub fn imu_period(&self) -> f64 {
        self.imu_every as f64 * self.h
    }

    /// The truth at plant step `k`: the IMU sample of the interval ending
    /// there when one is due, and the measurements captured there put in
    /// flight. Call it at every plant step, from `k = 0`, in order.
    pub fn observe(&mut self, k: u64, truth: &Truth) -> Option<ImuSample<f64>> {
        let t = k as f64 * self.h;
        for i in 0..self.streams.len() {
            if k.is_multiple_of(self.streams[i].every) {
                self.capture(i, k, t, truth);
            }
        }
        if !k.is_multiple_of(self.imu_every) {
            return None;
        }
        let start = self.imu_start.replace(*truth)?;
        let dt = self.imu_period();
        let omega = (start.attitude.inverse() * truth.attitude).scaled_axis() / dt;
        let a = (truth.velocity - start.velocity) / dt;
        let f = start.attitude.inverse() * (a + Vector3::new(0.0, 0.0, self.gravity));
        Some(self.imu.sample(&omega, &f, dt, &mut self.rng))
    }

    fn capture(&mut self, i: usize, k: u64, t: f64, truth: &Truth) {
        let n = self.noise;
        let rng = &mut self.rng;
        let s = &mut self.streams[i];
        let drawn: [Measurement<f64>; 2] = match s.kind {
            StreamKind::Mocap => {
                let m = pose(&n, &truth.position, &truth.attitude, rng);
                [m, m]
            }
            StreamKind::Gps => [
                gps_position(&n, &truth.position, rng),
                gps_velocity(&n, &truth.velocity, rng),
            ],
            StreamKind::Baro => {
                let m = baro(&n, truth.position.z, rng);
                [m, m]
            }
        };
        let dropped = s.config.drop_probability > 0.0 && rng.uniform() < s.config.drop_probability;
        let mut out = drawn;
        let mut faulted = false;
        for f in s.config.faults.iter().filter(|f| f.active(t)) {
            match *f {
                StreamFault::Dropout { .. } => return,
                StreamFault::Outlier { offset, .. } => {
                    faulted = true;
                    for m in out.iter_mut() {
                        *m = offset_by(m, &offset);
                    }
                }
                StreamFault::Frozen { .. } => {
                    if let Some(last) = s.last {
                        faulted = true;
                        out = last;
                    }
                }
            }
        }
        if dropped {
            return;
        }
        if !faulted || s.last.is_none() {
            s.last = Some(out);
        }
        let count = if s.kind == StreamKind::Gps { 2 } else { 1 };
        for m in out.iter().take(count) {
            s.queue.push_back((
                k + s.delay,
                Delivery {
                    kind: s.kind,
                    stamp: t,
                    arrival: (k + s.delay) as f64 * self.h,
                    measurement: *m,
                    faulted,
                },
            ));
        }
    }

    /// The measurements delivered at plant step `k`, in capture order.
    pub fn deliver(&mut self, k: u64, out: &mut Vec<Delivery>) {
        for s in self.streams.iter_mut() {
            while s.queue.front().is_some_and(|(due, _)| *due <= k) {
                if let Some((_, d)) = s.queue.pop_front() {
                    out.push(d);
                }
            }
        }
        out.sort_by(|a, b| a.stamp.total_cmp(&b.stamp));
    }
}

/// `m` with `offset` added to what it measures.
fn offset_by(m: &Measurement<f64>, offset: &Vector3<f64>) -> Measurement<f64> {
    match *m {
        Measurement::Pose { position, attitude } => Measurement::Pose {
            position: position + offset,
            attitude,
        },
        Measurement::GpsPosition(p) => Measurement::GpsPosition(p + offset),
        Measurement::GpsVelocity(v) => Measurement::GpsVelocity(v + offset),
        Measurement::Baro(z) => Measurement::Baro(z + offset.z),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_rest() -> Truth {
        Truth {
            position: Vector3::new(0.0, 0.0, 1.0),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
        }
    }

    #[test]
    fn an_imu_at_rest_reads_gravity_up_plus_its_biases() {
        let mut suite = SensorSuite::mocap();
        suite.imu.gyro_scale = Vector3::zeros();
        let mut s = SensorStreams::new(&suite, 1e-3, 9.81, Rng::new(3));
        assert!(s.observe(0, &at_rest()).is_none(), "no interval yet");
        let (mut g, mut a) = (Vector3::zeros(), Vector3::zeros());
        let n = 2000;
        for k in 1..=n {
            let imu = s.observe(k, &at_rest()).unwrap();
            g += imu.gyro;
            a += imu.accel;
        }
        let (g, a) = (g / n as f64, a / n as f64);
        let bias = s.imu().gyro_bias;
        // Mean of 2000 samples of 0.44 deg/s: 1e-2 deg/s deviation.
        assert!((g - bias).norm() < 1e-3, "{g} vs {bias}");
        let expect = Vector3::new(0.0, 0.0, 9.81 * (1.0 - 0.002)) + s.imu().accel_bias;
        assert!((a - expect).norm() < 5e-3, "{a} vs {expect}");
    }

    #[test]
    fn mocap_arrives_after_its_latency_stamped_at_capture_and_faults_act() {
        let mut suite = SensorSuite::mocap();
        let m = suite.mocap.as_mut().unwrap();
        // Windows between capture instants, so rounding cannot move one
        // across an edge: captures at 0.10..=0.14 s lost, 0.20 s offset.
        m.faults.push(StreamFault::Dropout {
            start: 0.095,
            duration: 0.05,
        });
        m.faults.push(StreamFault::Outlier {
            start: 0.195,
            duration: 0.01,
            offset: Vector3::new(1.0, 0.0, 0.0),
        });
        let mut s = SensorStreams::new(&suite, 1e-3, 9.81, Rng::new(3));
        let mut got = Vec::new();
        for k in 0..=300 {
            s.observe(k, &at_rest());
            s.deliver(k, &mut got);
        }
        // 100 Hz over 0..0.29 s delivered (captures at 0.30 arrive at 0.31),
        // 5 lost to the dropout.
        assert_eq!(got.len(), 30 - 5);
        assert!(got
            .iter()
            .all(|d| (d.arrival - d.stamp - 0.010).abs() < 1e-12));
        assert!(!got.iter().any(|d| d.stamp > 0.095 && d.stamp < 0.145));
        let bad: Vec<_> = got.iter().filter(|d| d.faulted).collect();
        assert_eq!(bad.len(), 1);
        assert!((bad[0].stamp - 0.2).abs() < 1e-12);
        match bad[0].measurement {
            Measurement::Pose { position, .. } => assert!((position.x - 1.0).abs() < 0.01),
            _ => panic!("not a pose"),
        }
    }

    #[test]
    fn a_frozen_barometer_repeats_its_last_reading() {
        let mut suite = SensorSuite::gps();
        suite.baro = Some(
            StreamConfig::new(50.0, 0.0).with_fault(StreamFault::Frozen {
                start: 0.1,
                duration: 1.0,
            }),
        );
        let mut s = SensorStreams::new(&suite, 1e-3, 9.81, Rng::new(5));
        let mut got = Vec::new();
        for k in 0..=200 {
            s.observe(k, &at_rest());
            s.deliver(k, &mut got);
        }
        let baro: Vec<f64> = got
            .iter()
            .filter(|d| d.kind == StreamKind::Baro)
            .map(|d| match d.measurement {
                Measurement::Baro(z) => z,
                _ => f64::NAN,
            })
            .collect();
        assert_eq!(baro.len(), 11);
        // Captures at 0.00..0.08 are fresh, from 0.10 on the 0.08 value.
        assert!(baro[5..].iter().all(|&z| z == baro[4]));
        assert!(baro[..5].windows(2).all(|w| w[0] != w[1]));
    }

    #[test]
    fn bad_settings_are_refused_naming_them() {
        let mut suite = SensorSuite::mocap();
        suite.mocap.as_mut().unwrap().rate = 300.0;
        let e = suite.validate(1000.0).unwrap_err().to_string();
        assert!(e.contains("mocap rate 300"), "{e}");
        let mut suite = SensorSuite::gps();
        suite.gps = None;
        assert!(suite.validate(1000.0).is_err());
        let mut suite = SensorSuite::mocap();
        suite.imu.noise.gyro_density = f64::NAN;
        assert!(suite.validate(1000.0).is_err());
        assert!(SensorSuite::named("lidar").is_err());
    }
}
