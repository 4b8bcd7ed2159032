//! proptest strategies shared by the property tests of quad-model and
//! quad-control (feature `proptest`).
//!
//! Numbers are drawn the way the fuzz decoder draws them (see
//! [`crate::harness::decode`]): mostly a nominal value or a variation of
//! it, sometimes a special value (NaN, infinities, extremes, subnormals,
//! +-pi/2) or any `f64` at all. A purely uniform `f64` would almost never
//! give an airframe that validates, so the deep paths would go untested;
//! shrinking goes towards the nominal value, so a failure shrinks to the
//! few numbers that matter.

use crate::harness::decode;
use nalgebra::{Vector3, Vector4};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed};
use quad_model::{Aero, Airframe, BeniakGeometry, Disturbance, Params, Rotor, Spin, State, Wrench};

/// Values that break naive numeric code: sixteen of the fuzz decoder's
/// [`decode::SPECIAL`], in this order (what the property tests' fixed seed
/// was drawn against).
pub const SPECIAL: [f64; 16] = {
    let d = decode::SPECIAL;
    [
        d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7], d[9], d[10], d[11], d[12], d[13], d[19],
        d[20], d[16],
    ]
};

/// A fixed seed and no failure files: every run draws the same cases, so
/// `cargo test` is reproducible and a failure replays from its seed.
pub fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(0x9a5c_0de5),
        failure_persistence: None,
        ..Config::default()
    }
}

/// How one number is varied from its nominal value.
#[derive(Clone, Copy, Debug)]
pub enum Vary {
    /// Keep the nominal value.
    Keep,
    /// Multiply by this factor (2^-16 .. 2^16, either sign).
    Scale(f64),
    /// Add this times the spread.
    Offset(f64),
    /// Replace by this value (special or any f64).
    Replace(f64),
}

impl Vary {
    /// The varied value.
    pub fn apply(self, nominal: f64, spread: f64) -> f64 {
        match self {
            Vary::Keep => nominal,
            Vary::Scale(f) => nominal * f,
            Vary::Offset(u) => nominal + spread * u,
            Vary::Replace(x) => x,
        }
    }
}

/// Mostly [`Vary::Keep`], then small and large variations, rarely anything.
pub fn vary() -> impl Strategy<Value = Vary> {
    prop_oneof![
        10 => Just(Vary::Keep),
        3 => (-16.0..16.0f64, 0..8u8)
            .prop_map(|(e, s)| Vary::Scale(if s == 0 { -1.0 } else { 1.0 } * e.exp2())),
        3 => (-1.0..1.0f64).prop_map(Vary::Offset),
        1 => prop::sample::select(SPECIAL.to_vec()).prop_map(Vary::Replace),
        1 => any::<f64>().prop_map(Vary::Replace),
    ]
}

/// A number near `nominal` (additive spread).
pub fn near(nominal: f64, spread: f64) -> impl Strategy<Value = f64> {
    vary().prop_map(move |v| v.apply(nominal, spread))
}

/// Like [`near`] but never special: moderate numbers only.
pub fn moderate(nominal: f64, spread: f64) -> impl Strategy<Value = f64> {
    (-1.0..1.0f64).prop_map(move |u| nominal + spread * u)
}

/// A vector of numbers near `nominal`.
pub fn near3(nominal: Vector3<f64>, spread: f64) -> impl Strategy<Value = Vector3<f64>> {
    [
        near(nominal.x, spread),
        near(nominal.y, spread),
        near(nominal.z, spread),
    ]
    .prop_map(|[x, y, z]| Vector3::new(x, y, z))
}

/// [`near3`] when `wild`, else moderate numbers only. A state has twelve
/// numbers and a case several vectors: drawn wild every time, almost every
/// case would hold a NaN somewhere and stop at the first check, so half the
/// cases are kept finite to reach the arithmetic behind the checks.
pub fn vec3(wild: bool, nominal: Vector3<f64>, spread: f64) -> BoxedStrategy<Vector3<f64>> {
    if wild {
        near3(nominal, spread).boxed()
    } else {
        [
            moderate(nominal.x, spread),
            moderate(nominal.y, spread),
            moderate(nominal.z, spread),
        ]
        .prop_map(|[x, y, z]| Vector3::new(x, y, z))
        .boxed()
    }
}

/// A state near hover at the origin; any component may be anything.
pub fn state() -> impl Strategy<Value = State<f64>> {
    any::<bool>().prop_flat_map(state_with)
}

/// A state near hover, wild (see [`vec3`]) or moderate.
pub fn state_with(wild: bool) -> impl Strategy<Value = State<f64>> {
    (
        vec3(wild, Vector3::zeros(), 2.0),
        vec3(wild, Vector3::zeros(), 2.0),
        vec3(wild, Vector3::zeros(), 1.6),
        vec3(wild, Vector3::zeros(), 5.0),
    )
        .prop_map(|(position, velocity, euler, rates)| State {
            position,
            velocity,
            euler,
            rates,
        })
}

/// A wrench around the hover thrust `mg`.
pub fn wrench(mg: f64) -> impl Strategy<Value = Wrench<f64>> {
    (
        near(mg, 2.0 * mg),
        near(0.0, 1.0),
        near(0.0, 1.0),
        near(0.0, 0.3),
    )
        .prop_map(|(t, x, y, z)| Wrench::new(t, x, y, z))
}

/// A disturbance, usually none.
pub fn disturbance() -> impl Strategy<Value = Disturbance<f64>> {
    any::<bool>().prop_flat_map(disturbance_with)
}

/// A disturbance, wild or moderate (see [`vec3`]).
pub fn disturbance_with(wild: bool) -> impl Strategy<Value = Disturbance<f64>> {
    (
        vec3(wild, Vector3::zeros(), 5.0),
        vec3(wild, Vector3::zeros(), 0.5),
        vec3(wild, Vector3::zeros(), 10.0),
    )
        .prop_map(|(force, torque, wind)| Disturbance {
            force,
            torque,
            wind,
        })
}

/// Number of numbers [`perturb`] varies.
pub const AIRFRAME_NUMBERS: usize = 1 + 6 + 3 + 1 + 4 * 10 + 10;

/// `f` with every number varied by the next entry of `v` (length
/// [`AIRFRAME_NUMBERS`]; spins flip and time constants toggle on a negative
/// scale factor), the inertia kept symmetric.
pub fn perturb(f: &Airframe<f64>, v: &[Vary]) -> Airframe<f64> {
    let mut it = v.iter().copied().chain(core::iter::repeat(Vary::Keep));
    let mut next =
        |nominal: f64, spread: f64| it.next().unwrap_or(Vary::Keep).apply(nominal, spread);
    let mut out = *f;
    out.mass = next(f.mass, f.mass);
    for (i, j) in [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)] {
        let x = next(f.inertia[(i, j)], 1e-3);
        out.inertia[(i, j)] = x;
        out.inertia[(j, i)] = x;
    }
    out.com = Vector3::new(
        next(f.com.x, 0.01),
        next(f.com.y, 0.01),
        next(f.com.z, 0.01),
    );
    out.gravity = next(f.gravity, 1.0);
    for (r, o) in f.rotors.iter().zip(out.rotors.iter_mut()) {
        *o = Rotor {
            position: Vector3::new(
                next(r.position.x, 0.05),
                next(r.position.y, 0.05),
                next(r.position.z, 0.05),
            ),
            spin: if next(1.0, 0.0) < 0.0 {
                match r.spin {
                    Spin::Ccw => Spin::Cw,
                    Spin::Cw => Spin::Ccw,
                }
            } else {
                r.spin
            },
            k_thrust: next(r.k_thrust, r.k_thrust),
            k_torque: next(r.k_torque, r.k_torque),
            speed_min: next(r.speed_min, 50.0),
            speed_max: next(r.speed_max, 100.0),
            inertia: next(r.inertia, r.inertia),
            time_constant: match r.time_constant {
                Some(tau) => Some(next(tau, tau)),
                None if next(1.0, 0.0) < 0.0 => Some(0.02),
                None => None,
            },
        };
    }
    let a = &f.aero;
    out.aero = Aero {
        c_a: next(a.c_a, 0.01),
        c_b: next(a.c_b, 0.01),
        c_dx: next(a.c_dx, 0.01),
        c_dy: next(a.c_dy, 0.01),
        rho: next(a.rho, 1.0),
        c_drag: next(a.c_drag, 1.0),
        area: next(a.area, 0.03),
        quadratic: Vector3::new(
            next(a.quadratic.x, 0.01),
            next(a.quadratic.y, 0.01),
            next(a.quadratic.z, 0.01),
        ),
    };
    out
}

/// The presets whose airframes [`airframe`] perturbs.
pub fn presets() -> [Params<f64>; 3] {
    [
        Params::belkheiri2012(),
        Params::belkheiri2012_with_drag(),
        Params::beniak2016_hoverable(),
    ]
}

/// Up to `max` of `n` numbers varied, the others kept: with every number
/// varied at once almost no airframe would validate (one bad field of sixty
/// is enough), and the paths behind validation would go untested.
pub fn few_varied(n: usize, max: usize) -> impl Strategy<Value = Vec<Vary>> {
    prop::collection::vec((0..n, vary()), 0..=max).prop_map(move |picks| {
        let mut v = vec![Vary::Keep; n];
        for (i, x) in picks {
            v[i] = x;
        }
        v
    })
}

/// A preset airframe with a few of its numbers varied.
pub fn airframe() -> impl Strategy<Value = Airframe<f64>> {
    (0..3usize, few_varied(AIRFRAME_NUMBERS, 4))
        .prop_map(|(k, v)| perturb(presets()[k].airframe(), &v))
}

/// Beniak's component table with a few entries varied.
pub fn geometry() -> impl Strategy<Value = BeniakGeometry<f64>> {
    few_varied(20, 3).prop_map(|v| {
        let g = BeniakGeometry::<f64>::published();
        let n = |i: usize, x: f64| v[i].apply(x, x);
        BeniakGeometry {
            a: n(0, g.a),
            b: n(1, g.b),
            h1: n(2, g.h1),
            c: n(3, g.c),
            d: n(4, g.d),
            h2: n(5, g.h2),
            l: n(6, g.l),
            l1: n(7, g.l1),
            ls: n(8, g.ls),
            dl: n(9, g.dl),
            h3: n(10, g.h3),
            r: n(11, g.r),
            h5: n(12, g.h5),
            alpha: n(13, g.alpha),
            m1: n(14, g.m1),
            m2: n(15, g.m2),
            m3: n(16, g.m3),
            m5: n(17, g.m5),
            am: n(18, g.am),
            cm: n(19, g.cm),
        }
    })
}

/// Rotor speeds near the hover speed of the Belkheiri frame.
pub fn speeds() -> impl Strategy<Value = Vector4<f64>> {
    any::<bool>().prop_flat_map(speeds_with)
}

/// Rotor speeds, wild or moderate (see [`vec3`]).
pub fn speeds_with(wild: bool) -> BoxedStrategy<Vector4<f64>> {
    if wild {
        [
            near(212.0, 200.0),
            near(212.0, 200.0),
            near(212.0, 200.0),
            near(212.0, 200.0),
        ]
        .prop_map(Vector4::from)
        .boxed()
    } else {
        [
            moderate(212.0, 200.0),
            moderate(212.0, 200.0),
            moderate(212.0, 200.0),
            moderate(212.0, 200.0),
        ]
        .prop_map(Vector4::from)
        .boxed()
    }
}

/// Four quaternion components `[w, x, y, z]`: half the time each drawn on
/// its own ([`near`] the identity's, so special values and any `f64`
/// appear), half the time a random direction times one scale from zero
/// and the subnormals through epsilon to `f64::MAX`, so that whole
/// quaternions are zero, subnormal, tiny, huge or at the edge of the
/// renormalization's threshold.
pub fn quaternion() -> impl Strategy<Value = [f64; 4]> {
    const SCALES: [f64; 12] = [
        0.0,
        5e-324,
        1e-310,
        f64::MIN_POSITIVE,
        1e-17,
        f64::EPSILON,
        1e-8,
        1.0,
        3.0,
        1e155,
        1e300,
        f64::MAX,
    ];
    prop_oneof![
        [
            near(1.0, 1.0),
            near(0.0, 1.0),
            near(0.0, 1.0),
            near(0.0, 1.0)
        ],
        (
            [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64],
            prop::sample::select(SCALES.to_vec()),
        )
            .prop_map(|(d, s)| d.map(|c| c * s)),
    ]
}
