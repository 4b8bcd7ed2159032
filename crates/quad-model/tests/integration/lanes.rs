//! The batched plant step (`rigid_plant_step_lanes`) against the scalar
//! `rigid_plant_step`, bit for bit, on random airframes (drag-free, the
//! thesis's drag terms, Beniak's quadratic resistance and asymmetric
//! inertia; with and without motor lag, mass and inertia scaled per
//! vehicle), states, rotor speeds, commands beyond the limits and
//! disturbances, lanes mixing them, empty lanes, and inputs the step
//! refuses.

use nalgebra::{Quaternion, Vector3, Vector4};
use quad_model::*;
use quad_testkit::fixtures::random_preset_airframe;
use quad_testkit::rng::Rng;

/// The bits of a step's result, or its error.
fn bits(r: &LaneStep<f64>) -> Result<Vec<u64>, ModelError> {
    r.as_ref()
        .map(|(x, w)| {
            x.to_vector()
                .iter()
                .chain(w.iter())
                .map(|v| v.to_bits())
                .collect()
        })
        .map_err(|e| *e)
}

/// A random airframe near the presets, its motors lagged or not.
fn airframe(rng: &mut Rng) -> Params<f64> {
    let mut frame = *random_preset_airframe(rng).airframe();
    let tau = match rng.next_u64() % 3 {
        0 => None,
        _ => Some(rng.range(0.005, 0.05)),
    };
    for r in frame.rotors.iter_mut() {
        r.time_constant = tau;
    }
    Params::new(frame).expect("a scaled preset is valid")
}

struct Case {
    p: Params<f64>,
    x: RigidState<f64>,
    w: Vector4<f64>,
    cmd: Vector4<f64>,
    d: Disturbance<f64>,
}

fn case(rng: &mut Rng) -> Case {
    let p = airframe(rng);
    let (lo, hi) = (p.speed_min(), p.speed_max());
    let q = Quaternion::new(rng.signed(), rng.signed(), rng.signed(), rng.signed());
    let x = RigidState {
        position: Vector3::from_fn(|_, _| 5.0 * rng.signed()),
        velocity: Vector3::from_fn(|_, _| 5.0 * rng.signed()),
        attitude: attitude(q).expect("a random quaternion is not degenerate"),
        rates: Vector3::from_fn(|_, _| 4.0 * rng.signed()),
    };
    let w = Vector4::from_fn(|i, _| rng.range(lo[i], hi[i]));
    // Some commands beyond the limits (clamped), some equal to the speeds
    // (the lag then leaves them constant over the step).
    let cmd = match rng.next_u64() % 3 {
        0 => w,
        _ => Vector4::from_fn(|i, _| rng.range(0.8 * lo[i], 1.1 * hi[i])),
    };
    let d = match rng.next_u64() % 3 {
        0 => Disturbance::none(),
        _ => Disturbance {
            force: Vector3::from_fn(|_, _| rng.signed()),
            torque: Vector3::from_fn(|_, _| 0.01 * rng.signed()),
            wind: Vector3::from_fn(|_, _| 3.0 * rng.signed()),
        },
    };
    Case { p, x, w, cmd, d }
}

fn lane(c: &Case) -> PlantLane<'_, f64> {
    PlantLane {
        params: &c.p,
        state: &c.x,
        speeds: &c.w,
        command: &c.cmd,
        dist: &c.d,
    }
}

fn check<const L: usize>(cases: &[Case], present: [bool; L], dt: f64) {
    let lanes: [Option<PlantLane<'_, f64>>; L] =
        core::array::from_fn(|l| present[l].then(|| lane(&cases[l])));
    let got = rigid_plant_step_lanes(lanes, dt);
    for (l, g) in got.iter().enumerate() {
        match g {
            None => assert!(!present[l], "lane {l} holds a vehicle but has no result"),
            Some(g) => {
                assert!(present[l], "lane {l} is empty but has a result");
                let c = &cases[l];
                let want = rigid_plant_step(&c.p, &c.x, &c.w, &c.cmd, &c.d, dt);
                assert_eq!(bits(g), bits(&want), "lane {l} of {L}");
            }
        }
    }
}

#[test]
fn every_lane_is_the_scalar_step_bit_for_bit() {
    let mut rng = Rng::new(0x1a2e5);
    for round in 0..500 {
        let cases: Vec<Case> = (0..8).map(|_| case(&mut rng)).collect();
        let dt = [1e-3, 2e-3, 1e-2][round % 3];
        check::<4>(&cases, [true; 4], dt);
        check::<8>(
            &cases,
            core::array::from_fn(|_| !rng.next_u64().is_multiple_of(4)),
            dt,
        );
        check::<2>(&cases, [true, round % 2 == 0], dt);
        check::<1>(&cases, [true], dt);
    }
}

/// Lanes stepped along trajectories (the way the environment steps them),
/// so that the states visited are the plant's own, not only random ones.
#[test]
fn lanes_follow_the_scalar_trajectories() {
    let mut rng = Rng::new(0xbeef);
    let mut cases: Vec<Case> = (0..4).map(|_| case(&mut rng)).collect();
    for c in cases.iter_mut() {
        c.cmd = c.p.hover().unwrap_or(c.w) * rng.range(0.95, 1.05);
    }
    let mut scalar: Vec<(RigidState<f64>, Vector4<f64>)> =
        cases.iter().map(|c| (c.x, c.w)).collect();
    // Packed once, as the environment packs its vehicles for the plant
    // steps of an environment step.
    let mut lanes =
        PlantLanes::<f64, 4>::new(core::array::from_fn(|l| Some((&cases[l].p, &cases[l].d))));
    for _ in 0..2000 {
        let got = lanes.step(
            core::array::from_fn(|l| {
                Some(LaneState {
                    params: &cases[l].p,
                    state: &cases[l].x,
                    speeds: &cases[l].w,
                    command: &cases[l].cmd,
                })
            }),
            1e-3,
        );
        for (l, c) in cases.iter_mut().enumerate() {
            let (sx, sw) = &mut scalar[l];
            let want = rigid_plant_step(&c.p, sx, sw, &c.cmd, &c.d, 1e-3);
            let g = got[l].expect("a vehicle's lane has a result");
            assert_eq!(bits(&g), bits(&want));
            if let Ok((x, w)) = want {
                (*sx, *sw) = (x, w);
                (c.x, c.w) = (x, w);
            }
        }
    }
}

/// Refused inputs give the scalar step's error in their lane and leave
/// the other lanes alone; a lane whose step overflows is stepped again by
/// the scalar step, which names the error.
#[test]
fn refused_lanes_give_the_scalar_error() {
    let mut rng = Rng::new(77);
    let mut cases: Vec<Case> = (0..4).map(|_| case(&mut rng)).collect();
    cases[0].x.position.x = f64::NAN;
    cases[1].cmd[2] = f64::INFINITY;
    cases[2].x.rates = Vector3::new(1e200, -1e200, 1e200);
    let got = rigid_plant_step_lanes(
        core::array::from_fn::<_, 4, _>(|l| Some(lane(&cases[l]))),
        1e-3,
    );
    for (l, g) in got.iter().enumerate() {
        let c = &cases[l];
        let want = rigid_plant_step(&c.p, &c.x, &c.w, &c.cmd, &c.d, 1e-3);
        assert_eq!(l < 3, want.is_err(), "lane {l}: {want:?}");
        assert_eq!(bits(g.as_ref().unwrap()), bits(&want), "lane {l}");
    }
    // A bad step length is refused in every lane.
    let got = rigid_plant_step_lanes([Some(lane(&cases[3]))], -1.0);
    assert!(matches!(got[0], Some(Err(ModelError::BadTimeStep { .. }))));
}

/// A reloaded lane steps its new airframe and disturbance; an emptied one
/// has no result; a lane past the last is ignored.
#[test]
fn reloaded_lanes_step_their_new_vehicles() {
    let mut rng = Rng::new(4242);
    let cases: Vec<Case> = (0..4).map(|_| case(&mut rng)).collect();
    let mut lanes = PlantLanes::<f64, 2>::new([Some((&cases[0].p, &cases[0].d)), None]);
    lanes.load(0, Some((&cases[2].p, &cases[2].d)));
    lanes.load(1, Some((&cases[3].p, &cases[3].d)));
    lanes.load(2, Some((&cases[1].p, &cases[1].d)));
    fn state<'a>(c: &'a Case, p: &'a Params<f64>) -> Option<LaneState<'a, f64>> {
        Some(LaneState {
            params: p,
            state: &c.x,
            speeds: &c.w,
            command: &c.cmd,
        })
    }
    // Lane 0 is given case 0's state but steps case 2's airframe.
    let mut c0 = case(&mut rng);
    (c0.x, c0.w, c0.cmd) = (cases[0].x, cases[0].w, cases[0].cmd);
    let got = lanes.step(
        [state(&c0, &cases[2].p), state(&cases[3], &cases[3].p)],
        1e-3,
    );
    let c = &cases[2];
    let want = rigid_plant_step(&c.p, &c0.x, &c0.w, &c0.cmd, &c.d, 1e-3);
    assert_eq!(bits(got[0].as_ref().unwrap()), bits(&want));
    let c = &cases[3];
    let want = rigid_plant_step(&c.p, &c.x, &c.w, &c.cmd, &c.d, 1e-3);
    assert_eq!(bits(got[1].as_ref().unwrap()), bits(&want));
    lanes.load(1, None);
    let got = lanes.step(
        [state(&cases[2], &cases[2].p), state(&cases[3], &cases[3].p)],
        1e-3,
    );
    assert!(got[0].is_some() && got[1].is_none());
}

/// States held in the lanes over many steps (`set_state` once, then
/// `advance`, read back by `state`) follow the scalar trajectories bit
/// for bit; a lane whose command turns non-finite midway gets the scalar
/// error and keeps its last state, and the other lanes go on.
#[test]
fn held_states_follow_the_scalar_trajectories() {
    let mut rng = Rng::new(0x5eed);
    let mut cases: Vec<Case> = (0..4).map(|_| case(&mut rng)).collect();
    for c in cases.iter_mut() {
        c.cmd = c.p.hover().unwrap_or(c.w) * rng.range(0.95, 1.05);
    }
    let mut lanes =
        PlantLanes::<f64, 4>::new(core::array::from_fn(|l| Some((&cases[l].p, &cases[l].d))));
    for (l, c) in cases.iter().enumerate() {
        lanes.set_state(l, &c.x, &c.w);
    }
    for k in 0..1000 {
        if k == 500 {
            cases[1].cmd[0] = f64::NAN;
        }
        let got = lanes.advance(
            core::array::from_fn(|l| Some((&cases[l].p, &cases[l].cmd))),
            1e-3,
        );
        for (l, c) in cases.iter_mut().enumerate() {
            let want = rigid_plant_step(&c.p, &c.x, &c.w, &c.cmd, &c.d, 1e-3);
            let g = got[l].expect("a vehicle's lane has a result");
            assert_eq!(g.is_err(), want.is_err(), "lane {l} step {k}");
            if let Err(e) = g {
                assert_eq!(Err(e), want.map(|_| ()), "lane {l} step {k}");
            }
            if let Ok((x, w)) = want {
                (c.x, c.w) = (x, w);
            }
            assert_eq!(bits(&Ok(lanes.state(l))), bits(&Ok((c.x, c.w))));
        }
    }
}
