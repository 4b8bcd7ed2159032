//! Recovery from any attitude: a scenario (normally `inverted-recovery`)
//! flown from starts spread over the whole attitude space.
//!
//! Start `i` of a sweep with seed `S` draws, from its own random stream
//! `(S, i)`:
//! - an attitude uniform on SO(3): the unit quaternion of Shoemake's
//!   subgroup algorithm ("Uniform random rotations", Graphics Gems III,
//!   1992), `q = (sqrt(u1) cos 2 pi u3, sqrt(1 - u1) sin 2 pi u2,
//!   sqrt(1 - u1) cos 2 pi u2, sqrt(u1) sin 2 pi u3)` for `u1, u2, u3`
//!   uniform in `[0, 1)`;
//! - body rates uniform in the ball `|w| <= max_rate`: a direction
//!   uniform on the sphere (a normalized standard normal 3-vector) times
//!   `max_rate u^(1/3)`;
//!
//! and is otherwise the scenario's start (position, zero velocity). The
//! plant flies on SO(3), so every start is a valid state; the Euler view a
//! controller reads is the quaternion's
//! ([`quad_model::RigidState::to_euler`]).
//!
//! A run has **recovered** at the first recorded sample from which, until
//! the end of a completed run, the attitude is within
//! [`Tolerance::attitude`] of hover (the geodesic angle between the
//! attitude and the level attitude at the reference yaw) and the position
//! within [`Tolerance::distance`] of the reference. Its **altitude loss**
//! is the start altitude minus the lowest recorded altitude (zero if it
//! never went below the start). Both are read from the recorded samples,
//! so their resolution is the scenario's record period.

use crate::error::SimError;
use crate::registry::Registry;
use crate::rng::Rng;
use crate::scenario::Scenario;
use crate::series::Sample;
use crate::sweep::percentile;
use nalgebra::{Quaternion, Rotation3, Vector3};
use quad_model::rotation::rotation;
use quad_model::{attitude, RigidState};
use serde::Serialize;

/// How close to hover counts as recovered.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Tolerance {
    /// Largest attitude error from level at the reference yaw, rad.
    pub attitude: f64,
    /// Largest distance from the reference position, m.
    pub distance: f64,
}

impl Default for Tolerance {
    /// 0.05 rad and 0.1 m.
    fn default() -> Self {
        Self {
            attitude: 0.05,
            distance: 0.1,
        }
    }
}

/// What to sweep.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RecoveryConfig {
    /// Number of starts.
    pub starts: usize,
    /// Seed of the whole sweep.
    pub seed: u64,
    /// Radius of the ball of initial body rates, rad/s.
    pub max_rate: f64,
    /// What counts as recovered.
    pub tolerance: Tolerance,
    /// Worker threads (0: one per core).
    #[serde(skip)]
    pub threads: usize,
}

impl Default for RecoveryConfig {
    /// 10,000 starts, seed 0, rates up to 5 rad/s, the default tolerance.
    fn default() -> Self {
        Self {
            starts: 10_000,
            seed: 0,
            max_rate: 5.0,
            tolerance: Tolerance::default(),
            threads: 0,
        }
    }
}

impl RecoveryConfig {
    fn validate(&self) -> Result<(), SimError> {
        let bad = |what: &str, value: f64, expected: &str| SimError::BadNumber {
            what: what.to_string(),
            value: value.to_string(),
            expected: expected.to_string(),
        };
        if self.starts == 0 {
            return Err(bad("--starts", 0.0, "at least 1"));
        }
        if !(self.max_rate.is_finite() && (0.0..=100.0).contains(&self.max_rate)) {
            return Err(bad("--max-rate", self.max_rate, "a rate in [0, 100] rad/s"));
        }
        let t = &self.tolerance;
        if !(t.attitude.is_finite() && t.attitude > 0.0 && t.attitude <= std::f64::consts::PI) {
            return Err(bad(
                "--attitude-tolerance",
                t.attitude,
                "an angle in (0, pi] rad",
            ));
        }
        if !(t.distance.is_finite() && t.distance > 0.0) {
            return Err(bad(
                "--distance-tolerance",
                t.distance,
                "a positive distance in m",
            ));
        }
        Ok(())
    }
}

/// A start: attitude and body rates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Start {
    /// Unit quaternion `(w, x, y, z)`, body to world.
    pub attitude: [f64; 4],
    /// Body rates, rad/s.
    pub rates: [f64; 3],
}

/// Start `index` of a sweep with `seed` (see the module documentation).
pub fn draw_start(seed: u64, index: usize, max_rate: f64) -> Start {
    let mut rng = Rng::stream(seed, 2000 + index as u64);
    let (u1, u2, u3) = (rng.uniform(), rng.uniform(), rng.uniform());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let attitude = [
        b * (tau * u3).cos(),
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
    ];
    let mut dir = Vector3::new(rng.normal(), rng.normal(), rng.normal());
    // A zero normal vector has probability zero; any direction will do.
    dir = dir.try_normalize(0.0).unwrap_or_else(Vector3::x);
    let w = dir * (max_rate * rng.uniform().cbrt());
    Start {
        attitude,
        rates: [w.x, w.y, w.z],
    }
}

/// `scenario` started at `start` (its position, zero velocity).
pub fn started_at(scenario: &Scenario, start: &Start) -> Result<Scenario, SimError> {
    let [w, x, y, z] = start.attitude;
    let rigid = RigidState {
        position: scenario.initial.position,
        velocity: Vector3::zeros(),
        attitude: attitude(Quaternion::new(w, x, y, z))?,
        rates: Vector3::from(start.rates),
    };
    let mut s = scenario.clone();
    s.initial = rigid.to_euler()?;
    Ok(s)
}

/// One start of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RecoveryRun {
    /// Start index.
    pub index: usize,
    /// The start.
    pub start: Start,
    /// `"completed"` or the error kind that ended the run.
    pub end: String,
    /// The error message, if it stopped early.
    pub error: Option<String>,
    /// When it recovered, s (`None`: it did not).
    pub recovery_time: Option<f64>,
    /// Start altitude minus the lowest altitude, m.
    pub altitude_loss: f64,
}

/// The geodesic angle between the attitude of `s` and level at the
/// reference yaw, rad.
fn attitude_error(s: &Sample) -> f64 {
    let e = &s.state.euler;
    let r = rotation(e[0], e[1], e[2]);
    let hover = rotation(0.0, 0.0, s.reference.yaw);
    Rotation3::from_matrix_unchecked(hover.transpose() * r).angle()
}

/// The recovery time and the altitude loss of a run's samples.
fn judge(samples: &[Sample], completed: bool, tol: &Tolerance) -> (Option<f64>, f64) {
    let z0 = samples.first().map_or(0.0, |s| s.state.position.z);
    let lowest = samples
        .iter()
        .map(|s| s.state.position.z)
        .fold(z0, f64::min);
    let near =
        |s: &Sample| attitude_error(s) <= tol.attitude && s.position_error().norm() <= tol.distance;
    let recovered = if completed {
        let outside = samples.iter().rposition(|s| !near(s));
        match outside {
            None => samples.first().map(|s| s.t),
            Some(k) => samples.get(k + 1).map(|s| s.t),
        }
    } else {
        None
    };
    (recovered, (z0 - lowest).max(0.0))
}

/// A distribution's summary, over the recovered runs (recovery time) or
/// over every run (altitude loss).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Spread {
    /// Median.
    pub median: f64,
    /// 90th percentile (nearest rank).
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest value.
    pub worst: f64,
}

impl Spread {
    fn of(mut v: Vec<f64>) -> Self {
        v.sort_by(f64::total_cmp);
        Self {
            median: percentile(&v, 0.5),
            p90: percentile(&v, 0.9),
            p99: percentile(&v, 0.99),
            worst: v.last().copied().unwrap_or(f64::NAN),
        }
    }
}

/// The outcome of a recovery sweep for one controller.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RecoveryResult {
    /// Scenario name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// What was swept.
    pub config: RecoveryConfig,
    /// Starts that recovered.
    pub recovered: usize,
    /// Runs that did not recover, counted by how they ended
    /// (`"completed"`: flew to the end without meeting the tolerance).
    pub failures: Vec<(String, usize)>,
    /// Recovery time over the recovered runs, s.
    pub recovery_time: Spread,
    /// Altitude loss over every run, m.
    pub altitude_loss: Spread,
    /// Every run, by index.
    pub runs: Vec<RecoveryRun>,
}

impl RecoveryResult {
    /// Share of the starts that recovered, 0..=1.
    pub fn recovered_share(&self) -> f64 {
        self.recovered as f64 / self.runs.len().max(1) as f64
    }
}

/// Flies `scenario` with `controller` from `config.starts` starts (see the
/// module documentation). `on_done` is called after each run.
///
/// Errors: a bad configuration, an unknown controller, or a scenario or
/// controller that cannot be set up (checked once before the workers
/// start). Whatever happens in flight is a run's outcome.
pub fn recovery_sweep(
    scenario: &Scenario,
    controller: &str,
    registry: &Registry,
    config: &RecoveryConfig,
    on_done: &(dyn Fn() + Sync),
) -> Result<RecoveryResult, SimError> {
    config.validate()?;
    let entry = registry.get(controller)?;
    let rate = scenario.controller_rate.unwrap_or(entry.default_rate);
    scenario.validate(rate)?;
    registry.build(controller, scenario, rate)?;
    let one = |i: usize| -> RecoveryRun {
        let start = draw_start(config.seed, i, config.max_rate);
        let run = started_at(scenario, &start).and_then(|s| {
            let s = s.with_seed(config.seed.wrapping_add(i as u64));
            crate::engine::simulate(&s, controller, registry)
        });
        match run {
            Ok(run) => {
                let completed = run.end.is_completed();
                let (recovery_time, altitude_loss) =
                    judge(&run.series.samples, completed, &config.tolerance);
                RecoveryRun {
                    index: i,
                    start,
                    end: run.end.label().to_string(),
                    error: run.result().err().map(|e| e.to_string()),
                    recovery_time,
                    altitude_loss,
                }
            }
            Err(e) => RecoveryRun {
                index: i,
                start,
                end: e.kind().to_string(),
                error: Some(e.to_string()),
                recovery_time: None,
                altitude_loss: f64::NAN,
            },
        }
    };
    let runs = crate::parallel::map_indices(config.starts, config.threads, one, on_done);
    let mut failures: Vec<(String, usize)> = Vec::new();
    for r in runs.iter().filter(|r| r.recovery_time.is_none()) {
        match failures.iter_mut().find(|(k, _)| *k == r.end) {
            Some(e) => e.1 += 1,
            None => failures.push((r.end.clone(), 1)),
        }
    }
    failures.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let times: Vec<f64> = runs.iter().filter_map(|r| r.recovery_time).collect();
    let losses: Vec<f64> = runs
        .iter()
        .map(|r| r.altitude_loss)
        .filter(|x| x.is_finite())
        .collect();
    Ok(RecoveryResult {
        scenario: scenario.name.clone(),
        controller: controller.to_string(),
        config: *config,
        recovered: times.len(),
        failures,
        recovery_time: Spread::of(times),
        altitude_loss: Spread::of(losses),
        runs,
    })
}

/// The terminal table of a recovery sweep: one row per controller.
pub fn recovery_table(results: &[RecoveryResult]) -> String {
    let f = crate::report::format_number;
    let mut out = String::new();
    if let Some(r) = results.first() {
        let c = &r.config;
        out.push_str(&format!(
            "{}: {} starts per controller (seed {}): attitudes uniform on SO(3),\n\
             body rates uniform in |w| <= {} rad/s; recovered: within {} rad of level at the\n\
             reference yaw and {} m of the reference, until the end\n\n",
            r.scenario,
            c.starts,
            c.seed,
            f(c.max_rate),
            f(c.tolerance.attitude),
            f(c.tolerance.distance)
        ));
    }
    let header = [
        "controller",
        "recovered",
        "t_rec median [s]",
        "p99 [s]",
        "worst [s]",
        "alt. loss median [m]",
        "p99 [m]",
        "worst [m]",
        "not recovered",
    ];
    let mut t = crate::report::terminal_table(header.iter().map(|h| h.to_string()).collect());
    for r in results {
        let failed: Vec<String> = r.failures.iter().map(|(k, n)| format!("{n} {k}")).collect();
        t.add_row(vec![
            r.controller.clone(),
            format!("{:.2} %", 100.0 * r.recovered_share()),
            f(r.recovery_time.median),
            f(r.recovery_time.p99),
            f(r.recovery_time.worst),
            f(r.altitude_loss.median),
            f(r.altitude_loss.p99),
            f(r.altitude_loss.worst),
            if failed.is_empty() {
                "-".to_string()
            } else {
                failed.join(", ")
            },
        ]);
    }
    out.push_str(&t.to_string());
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GIVEN many draws WHEN their quaternions and rates are checked THEN
    /// each is a unit quaternion with `|w| <= max_rate`, the same index
    /// gives the same start, and the attitudes cover SO(3) evenly: the
    /// rotation angle of a uniform rotation has density
    /// `(1 - cos a) / pi` on `[0, pi]`, so its mean is `pi/2 + 2/pi`
    /// (Miles 1965), and every component of the quaternion (uniform on
    /// the 3-sphere) has `E[q_k^2] = 1/4`.
    #[test]
    fn starts_are_uniform_on_so3_and_inside_the_rate_ball() {
        let n = 20_000;
        let (mut angle, mut squares) = (0.0, [0.0; 4]);
        for i in 0..n {
            let s = draw_start(3, i, 5.0);
            let q = Quaternion::new(s.attitude[0], s.attitude[1], s.attitude[2], s.attitude[3]);
            assert!((q.norm() - 1.0).abs() < 1e-15, "{q:?}");
            assert!(Vector3::from(s.rates).norm() <= 5.0);
            let a = 2.0 * q.w.abs().min(1.0).acos();
            angle += a;
            for (k, c) in s.attitude.iter().enumerate() {
                squares[k] += c * c;
            }
        }
        assert_eq!(draw_start(3, 7, 5.0), draw_start(3, 7, 5.0));
        assert_ne!(draw_start(3, 7, 5.0), draw_start(4, 7, 5.0));
        let mean = angle / n as f64;
        let expected = std::f64::consts::FRAC_PI_2 + 2.0 / std::f64::consts::PI;
        // Standard deviation of the angle is about 0.67 rad: 5 sigma of the mean.
        assert!(
            (mean - expected).abs() < 5.0 * 0.67 / (n as f64).sqrt(),
            "{mean} vs {expected}"
        );
        // q_k^2 has standard deviation 1/4 (E[q_k^4] = 1/8): 5.6 sigma of the mean.
        for sq in squares {
            assert!((sq / n as f64 - 0.25).abs() < 0.01, "{squares:?}");
        }
    }

    #[test]
    fn a_start_keeps_the_drawn_rotation_in_the_euler_view() {
        let s = crate::catalog::scenario("inverted-recovery").unwrap();
        for i in 0..200 {
            let start = draw_start(1, i, 5.0);
            let x = started_at(&s, &start).unwrap().initial;
            let [w, qx, qy, qz] = start.attitude;
            let q = nalgebra::UnitQuaternion::from_quaternion(Quaternion::new(w, qx, qy, qz));
            let r = rotation(x.euler[0], x.euler[1], x.euler[2]);
            assert!((r - q.to_rotation_matrix().matrix()).amax() < 1e-12);
            assert_eq!(x.rates, Vector3::from(start.rates));
            assert_eq!(x.position, s.initial.position);
        }
    }

    #[test]
    fn bad_configurations_are_refused() {
        let s = crate::catalog::scenario("inverted-recovery").unwrap();
        let reg = Registry::builtin();
        for bad in [
            RecoveryConfig {
                starts: 0,
                ..RecoveryConfig::default()
            },
            RecoveryConfig {
                max_rate: f64::NAN,
                ..RecoveryConfig::default()
            },
            RecoveryConfig {
                max_rate: -1.0,
                ..RecoveryConfig::default()
            },
            RecoveryConfig {
                tolerance: Tolerance {
                    attitude: 0.0,
                    distance: 0.1,
                },
                ..RecoveryConfig::default()
            },
            RecoveryConfig {
                tolerance: Tolerance {
                    attitude: 0.05,
                    distance: f64::INFINITY,
                },
                ..RecoveryConfig::default()
            },
        ] {
            let e = recovery_sweep(&s, "geometric", &reg, &bad, &|| ()).unwrap_err();
            assert!(matches!(e, SimError::BadNumber { .. }), "{e}");
        }
        let e = recovery_sweep(&s, "nope", &reg, &RecoveryConfig::default(), &|| ());
        assert!(matches!(e, Err(SimError::UnknownController { .. })));
    }
}
