//! Tests of the NMPC: exact gradient, closed loop on the nonlinear plant,
//! soft limits, optimality, input limits under any input, memory.

extern crate std;

use super::*;
use crate::allocation::within_limits;
use crate::trajectory::{beniak_circle_smooth, Beniak, Setpoint};
use nalgebra::{Vector3, Vector4};
use quad_model::{plant_step, Disturbance, Params, State};
use std::println;

/// xorshift64 (Marsaglia 2003): deterministic and dependency-free.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn random_state(rng: &mut Rng, tilt: f64) -> State<f64> {
    let mut s = State::default();
    for i in 0..3 {
        s.position[i] = rng.range(-1.0, 1.0);
        s.velocity[i] = rng.range(-1.0, 1.0);
        s.euler[i] = rng.range(-tilt, tilt);
        s.rates[i] = rng.range(-0.5, 0.5);
    }
    s
}

fn random_refs<const N: usize>(rng: &mut Rng) -> [Reference<f64>; N] {
    let mut r = [Reference::default(); N];
    let base = Vector3::new(
        rng.range(-2.0, 2.0),
        rng.range(-2.0, 2.0),
        rng.range(0.0, 2.0),
    );
    let v = Vector3::new(
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    );
    let a = Vector3::new(
        rng.range(-2.0, 2.0),
        rng.range(-2.0, 2.0),
        rng.range(-1.0, 1.0),
    );
    for (k, rk) in r.iter_mut().enumerate() {
        let s = 0.05 * (k + 1) as f64;
        *rk = Reference::new(base + v * s, v, a, rng.range(-3.0, 3.0));
    }
    r
}

/// Central differences of the cost, entry by entry.
fn fd_gradient<const N: usize>(
    s: &mut NmpcSolver<f64, N>,
    u: &[Vector4<f64>; N],
) -> [Vector4<f64>; N] {
    let mut g = [Vector4::zeros(); N];
    for k in 0..N {
        for i in 0..4 {
            // Step relative to the scale of the variable (rotor speeds are
            // hundreds of rad/s, torques tenths of N m).
            let h = 1e-6 * (1.0 + u[k][i].abs());
            let mut up = *u;
            let mut dn = *u;
            up[k][i] += h;
            dn[k][i] -= h;
            let jp = s.cost_and_gradient(&up, None).unwrap();
            let jm = s.cost_and_gradient(&dn, None).unwrap();
            g[k][i] = (jp - jm) / (2.0 * h);
        }
    }
    g
}

#[test]
fn adjoint_gradient_matches_central_differences() {
    let mut rng = Rng(0x5eed);
    let mut worst: f64 = 0.0;
    for (frame, params) in [
        ("belkheiri+drag", Params::<f64>::belkheiri2012_with_drag()),
        ("beniak", Params::beniak2016_hoverable()),
    ] {
        for rotor_mode in [false, true] {
            let mut cfg = NmpcConfig::standard(&params);
            cfg.rate = Matrix4Diag::diag(0.3, 2.0, 2.0, 2.0);
            cfg.angle_limit = 0.15; // the random tilts cross it
            cfg.attitude = AttitudeReference::Flat;
            cfg.disturbance.wind = Vector3::new(1.0, -0.5, 0.2);
            if rotor_mode {
                cfg = cfg.to_rotor_speeds(&params).unwrap();
            }
            let mut s = NmpcSolver::<f64, 8>::new(&params, &cfg).unwrap();
            let (lo, hi) = s.bounds();
            for _ in 0..4 {
                let x0 = random_state(&mut rng, 0.4);
                let refs = random_refs::<8>(&mut rng);
                s.set_problem(&x0, &refs).unwrap();
                s.set_previous_input(&Vector4::from_fn(|i, _| rng.range(lo[i], hi[i])));
                let mut u = [Vector4::zeros(); 8];
                let h = s.hover_input();
                for uk in u.iter_mut() {
                    *uk = Vector4::from_fn(|i, _| {
                        h[i] + 0.3 * (hi[i] - lo[i]) * rng.range(-0.5, 0.5)
                    });
                }
                let mut g = [Vector4::zeros(); 8];
                s.cost_and_gradient(&u, Some(&mut g)).unwrap();
                let fd = fd_gradient(&mut s, &u);
                let num: f64 = (0..8).map(|k| (g[k] - fd[k]).norm_squared()).sum::<f64>();
                let den: f64 = (0..8).map(|k| fd[k].norm_squared()).sum::<f64>();
                let rel = (num / den).sqrt();
                worst = worst.max(rel);
                assert!(
                    rel < 1e-6,
                    "{frame} rotors={rotor_mode}: relative error {rel:e}"
                );
            }
        }
    }
    println!("adjoint vs central differences: worst relative error {worst:.2e}");
}

/// Diagonal 4x4 helper.
struct Matrix4Diag;
impl Matrix4Diag {
    fn diag(a: f64, b: f64, c: f64, d: f64) -> nalgebra::Matrix4<f64> {
        nalgebra::Matrix4::from_diagonal(&Vector4::new(a, b, c, d))
    }
}
