//! The batched rate loop and allocator (`quad_control::lanes`) against the
//! scalar `RateLoop` and `Allocator`, bit for bit: random airframes (the
//! presets scaled per vehicle), random gains, set points from gentle to
//! far beyond what the rotors give (so that the allocator desaturates and
//! the integrator is frozen), thrusts below zero and above the largest,
//! non-finite wrenches, lanes left out, over sequences of steps that carry
//! the PID memory.

use nalgebra::Vector3;
use quad_control::allocation::Allocator;
use quad_control::lanes::{AllocationLanes, AllocatorLanes, RateLoopLanes};
use quad_control::pid_cascade::PidCascadeGains;
use quad_control::rate_loop::RateLoop;
use quad_model::lanes::{Wide, V3};
use quad_model::{Params, Wrench};
use quad_testkit::fixtures::random_preset_airframe as airframe;
use quad_testkit::rng::Rng;

const L: usize = 4;

fn rate_loop(rng: &mut Rng, p: &Params<f64>) -> RateLoop<f64> {
    let mut g = PidCascadeGains::<f64>::px4().rate;
    g.kp *= rng.range(0.5, 2.0);
    g.ki *= rng.range(0.0, 3.0);
    g.kd *= rng.range(0.0, 2.0);
    g.integral_limit *= rng.range(0.1, 2.0);
    g.derivative_cutoff *= rng.range(0.5, 2.0);
    RateLoop::new(p.inertia(), &g).expect("scaled gains are valid")
}

/// A vector from gentle to far beyond the rotors' reach.
fn vector(rng: &mut Rng) -> Vector3<f64> {
    let scale = [0.1, 1.0, 10.0, 100.0][(rng.next_u64() % 4) as usize];
    Vector3::from_fn(|_, _| scale * rng.signed())
}

fn lanes(v: &[Vector3<f64>; L]) -> V3<f64, L> {
    [0, 1, 2].map(|k| Wide(v.map(|v| v[k])))
}

fn bits(v: &Vector3<f64>) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

/// GIVEN four vehicles' random rate loops and allocators, stepped with
/// random set points, rates and thrusts (a third of them saturating, some
/// not finite, some lanes left out) WHEN the lanes step them THEN every
/// lane's torque, allocation (speeds, achieved wrench, scales, limits) or
/// error and PID memory equal the scalar code's bit for bit.
#[test]
fn the_lanes_are_the_scalar_rate_loop_and_allocator_bit_for_bit() {
    let mut rng = Rng::new(20);
    let (mut saturated, mut exact, mut refused) = (0, 0, 0);
    for _ in 0..200 {
        let params: [Params<f64>; L] = core::array::from_fn(|_| airframe(&mut rng));
        let mut scalar: [RateLoop<f64>; L] =
            core::array::from_fn(|l| rate_loop(&mut rng, &params[l]));
        let allocs = params.each_ref().map(Allocator::new);
        let mut rl = RateLoopLanes::<f64, L>::new();
        let mut al = AllocatorLanes::<f64, L>::new();
        for l in 0..L {
            rl.load(l, &scalar[l]);
            al.load(l, &allocs[l]);
        }
        let mut out = AllocationLanes::new();
        let dt = rng.range(1e-4, 1e-2);
        for _ in 0..20 {
            let live: [bool; L] = core::array::from_fn(|_| !rng.next_u64().is_multiple_of(8));
            let sp: [Vector3<f64>; L] = core::array::from_fn(|_| vector(&mut rng));
            let rates: [Vector3<f64>; L] = core::array::from_fn(|_| vector(&mut rng));
            let thrust: [f64; L] = core::array::from_fn(|l| {
                let hover = params[l].mass() * params[l].gravity();
                match rng.next_u64() % 20 {
                    0 => f64::NAN,
                    1 => f64::INFINITY,
                    _ => hover * rng.range(-0.5, 3.0),
                }
            });
            let zero = [Vector3::zeros(); L];
            let m = rl.torque_along(
                &lanes(&sp),
                &lanes(&zero),
                &lanes(&rates),
                &lanes(&zero),
                dt,
            );
            let errors = al.allocate(&Wide(thrust), &m, &live, &mut out);
            let mut integrate = live;
            for l in 0..L {
                let ml = Vector3::new(m[0].0[l], m[1].0[l], m[2].0[l]);
                let want = scalar[l].torque(&sp[l], &rates[l], &Vector3::zeros(), dt);
                assert_eq!(bits(&ml), bits(&want), "torque of lane {l}");
                if !live[l] {
                    continue;
                }
                match allocs[l].allocate(&Wrench {
                    thrust: thrust[l],
                    torque: want,
                }) {
                    Ok(a) => {
                        assert!(errors[l].is_ok(), "lane {l} refused {errors:?}");
                        let got = out.lane(l);
                        // Bits, so that -0 and NaN compare too.
                        let b = |a: &quad_control::Allocation<f64>| {
                            let w = a.achieved;
                            let v = [
                                a.rotor_speeds[0],
                                a.rotor_speeds[1],
                                a.rotor_speeds[2],
                                a.rotor_speeds[3],
                                w.thrust,
                                w.torque.x,
                                w.torque.y,
                                w.torque.z,
                                a.roll_pitch_scale,
                                a.yaw_scale,
                            ];
                            v.map(f64::to_bits)
                        };
                        assert_eq!(b(&got), b(&a), "allocation of lane {l}");
                        assert_eq!(got.limits, a.limits, "limits of lane {l}");
                        if a.limits.any() && a.roll_pitch_scale < 1.0 {
                            saturated += 1;
                        } else {
                            exact += 1;
                        }
                        scalar[l].integrate(&sp[l], &rates[l], &want, &a, dt);
                    }
                    Err(e) => {
                        assert_eq!(errors[l], Err(e), "error of lane {l}");
                        integrate[l] = false;
                        refused += 1;
                    }
                }
            }
            rl.integrate(&lanes(&sp), &lanes(&rates), &m, &out, &integrate, dt);
            for (l, s) in scalar.iter().enumerate() {
                let mut back = *s;
                back.reset();
                rl.store(l, &mut back);
                assert_eq!(back, *s, "memory of lane {l}");
                assert_eq!(bits(back.integral()), bits(s.integral()));
            }
        }
    }
    // The draws reach every path.
    assert!(
        saturated > 500 && exact > 500 && refused > 50,
        "{saturated} {exact} {refused}"
    );
}
