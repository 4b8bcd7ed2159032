//! The SO(3) plant step of `L` vehicles at once ([`rigid_plant_step_lanes`]),
//! bit for bit [`crate::rigid_plant_step`] of each.
//!
//! The scalar step spends most of its time in the RK4 stages' right-hand
//! side: a few hundred dependent multiplications and additions on one
//! vehicle, which a CPU cannot spread over its vector units. Here the
//! stages run on structure-of-arrays lanes (`[T; L]`, one vehicle per
//! lane): every operation of `rigid`'s right-hand side and of
//! [`crate::rk4`], in the same order and with the same operands, applied
//! lane by lane in loops the compiler vectorizes (SSE2 on the x86-64
//! baseline; AVX2 where a caller enables it). IEEE 754 rounds each lane as
//! it would round the scalar operation, and Rust never contracts `a * b +
//! c` into a fused multiply-add, so each lane gets the scalar step's bits.
//! (A caller that enables `fma` for the code would lose that guarantee:
//! the compiler still does not contract, but do not rely on it.)
//!
//! What comes before the integration (`integrate::lag_points`: the
//! checks, the clamp, the exact motor lag at the stage points and the
//! forcing there) runs in lanes too, operation for operation; a lane that
//! does not pass the checks by a margin takes `lag_points` itself, so its
//! error is the scalar step's. The quaternion's renormalization after the
//! step runs in lanes too, by [`crate::attitude`]'s operations. A lane
//! whose stage or result is not finite, or whose quaternion degenerates,
//! is stepped again by the scalar step, which then returns its error
//! exactly as it would have on its own.
//!
//! [`Wide`] (with [`mat_vec`] and [`cross`]) is the lane arithmetic; the
//! batched rate loop and allocator of quad-control (`quad_control::lanes`)
//! are written on it too.

use crate::error::ModelError;
use crate::integrate::{lag_points, lagged_step};
use crate::params::Params;
use crate::rigid::RigidState;
use crate::scalar::Real;
use crate::state::Disturbance;
use nalgebra::{Quaternion, UnitQuaternion, Vector3, Vector4};

mod pack;
mod wide;
use pack::Pack;
pub use wide::{all_on, any_on, cross, mat_vec, Wide, M3, V3};

/// One vehicle's plant step: the arguments of [`crate::rigid_plant_step`]
/// but the step length, which the lanes share.
#[derive(Clone, Copy, Debug)]
pub struct PlantLane<'a, T: Real> {
    /// The airframe.
    pub params: &'a Params<T>,
    /// The state at the start of the step.
    pub state: &'a RigidState<T>,
    /// The rotor speeds at the start of the step, rad/s.
    pub speeds: &'a Vector4<T>,
    /// The rotor command held over the step, rad/s.
    pub command: &'a Vector4<T>,
    /// The disturbance over the step.
    pub dist: &'a Disturbance<T>,
}

/// A lane's state for [`PlantLanes::step`]: the state, the rotor speeds
/// and the command of [`crate::rigid_plant_step`].
#[derive(Clone, Copy, Debug)]
pub struct LaneState<'a, T: Real> {
    /// The airframe loaded in the lane ([`PlantLanes::load`]): the lanes
    /// step their packed copy of it, and a lane the scalar step takes over
    /// (see [`PlantLanes`]) steps this one, so it must be the same.
    pub params: &'a Params<T>,
    /// The state at the start of the step.
    pub state: &'a RigidState<T>,
    /// The rotor speeds at the start of the step, rad/s.
    pub speeds: &'a Vector4<T>,
    /// The rotor command held over the step, rad/s.
    pub command: &'a Vector4<T>,
}

/// The result of one lane: [`crate::rigid_plant_step`]'s.
pub type LaneStep<T> = Result<(RigidState<T>, Vector4<T>), ModelError>;

/// [`crate::rigid_plant_step`] of every lane that holds a vehicle, with
/// step length `dt`; `None` lanes are left out (their result is `None`).
/// [`PlantLanes`] does the same for vehicles that take many steps on the
/// same airframes, packing them once.
///
/// Each result is the scalar step's, bit for bit and error for error (see
/// [`PlantLanes`]); the lanes only share the work. `L` of 4 suits 256-bit
/// vector units, 2 the x86-64 baseline's 128 bits.
///
/// ```
/// use quad_model::{rigid_plant_step, rigid_plant_step_lanes, Disturbance, Params, PlantLane, RigidState};
/// let p = Params::<f64>::belkheiri2012();
/// let (x, w, d) = (RigidState::default(), p.hover()?, Disturbance::none());
/// let cmd = w * 1.01;
/// let lane = PlantLane { params: &p, state: &x, speeds: &w, command: &cmd, dist: &d };
/// let [a, b] = rigid_plant_step_lanes([Some(lane), None], 1e-3);
/// assert_eq!(a, Some(rigid_plant_step(&p, &x, &w, &cmd, &d, 1e-3)));
/// assert!(b.is_none());
/// # Ok::<(), quad_model::ModelError>(())
/// ```
#[inline(always)]
pub fn rigid_plant_step_lanes<T: Real, const L: usize>(
    lanes: [Option<PlantLane<'_, T>>; L],
    dt: T,
) -> [Option<LaneStep<T>>; L] {
    let mut p = PlantLanes::new(lanes.map(|l| l.map(|l| (l.params, l.dist))));
    p.step(
        lanes.map(|l| {
            l.map(|l| LaneState {
                params: l.params,
                state: l.state,
                speeds: l.speeds,
                command: l.command,
            })
        }),
        dt,
    )
}

/// `L` vehicles' airframes and disturbances, packed in lanes once for the
/// many plant steps they take ([`PlantLanes::step`]), and their states:
/// a caller can keep these in the lanes over many steps
/// ([`PlantLanes::set_state`], [`PlantLanes::advance`],
/// [`PlantLanes::state`]) rather than convert them in and out at each.
///
/// The RK4 stages of the SO(3) right-hand side run on structure-of-arrays
/// lanes (`[T; L]`, one vehicle per lane): every operation of the scalar
/// step's right-hand side and of [`crate::rk4`], in the same order and on
/// the same operands, lane by lane in loops the compiler vectorizes (SSE2
/// on the x86-64 baseline; AVX2 where a caller compiles it so, as the
/// Gymnasium environment does). IEEE 754 rounds each lane as it rounds
/// the scalar operation, and Rust does not contract `a * b + c` into a
/// fused multiply-add, so each lane gets [`crate::rigid_plant_step`]'s
/// bits. The checks, the clamp, the exact motor lag and the forcing run
/// in lanes as `lag_points` does them (a lane that fails a check, or
/// passes it by less than a margin, takes `lag_points` itself); the
/// quaternion's renormalization runs in lanes by [`crate::attitude`]'s
/// operations. A lane whose stage or result
/// is not finite, or whose quaternion degenerates, is stepped again by the
/// scalar step, which returns its error as it would have on its own.
#[derive(Clone, Debug)]
pub struct PlantLanes<T: Real, const L: usize> {
    /// Which lanes hold a vehicle (the airframes themselves are the
    /// caller's, [`LaneState::params`]: a copy per lane cost a kilobyte).
    held: [bool; L],
    dist: [Disturbance<T>; L],
    pack: Pack<T, L>,
}

impl<T: Real, const L: usize> PlantLanes<T, L> {
    /// The lanes of `bodies`' airframes and disturbances; `None` lanes
    /// hold no vehicle.
    pub fn new(bodies: [Option<(&Params<T>, &Disturbance<T>)>; L]) -> Self {
        let mut lanes = Self {
            held: [false; L],
            dist: [Disturbance::none(); L],
            pack: Pack::idle(),
        };
        for (l, b) in bodies.into_iter().enumerate() {
            lanes.load(l, b);
        }
        lanes
    }

    /// Lane `l` holds `body`'s airframe and disturbance from now on (no
    /// vehicle for `None`); a lane `l >= L` does not exist and is left
    /// alone. Packs in place: a caller that steps many groups of vehicles
    /// reloads one `PlantLanes` rather than building one per group.
    pub fn load(&mut self, l: usize, body: Option<(&Params<T>, &Disturbance<T>)>) {
        if l >= L {
            return;
        }
        match body {
            Some((p, d)) => {
                self.pack.set_body(l, p, d);
                self.held[l] = true;
                self.dist[l] = *d;
            }
            None => {
                self.pack.clear_body(l);
                self.held[l] = false;
            }
        }
    }

    /// [`crate::rigid_plant_step`] of each lane that holds a vehicle and
    /// a state in `lanes`, with its airframe and disturbance and step
    /// length `dt`; the other lanes' results are `None`. The lanes'
    /// states are [`PlantLanes::set_state`]'s and the step
    /// [`PlantLanes::advance`]'s.
    #[inline(always)]
    pub fn step(
        &mut self,
        lanes: [Option<LaneState<'_, T>>; L],
        dt: T,
    ) -> [Option<LaneStep<T>>; L] {
        for (l, lane) in lanes.iter().enumerate() {
            if let Some(lane) = lane {
                self.set_state(l, lane.state, lane.speeds);
            }
        }
        let stepped = self.advance(lanes.map(|l| l.map(|l| (l.params, l.command))), dt);
        let mut out: [Option<LaneStep<T>>; L] = [None; L];
        for (l, (o, r)) in out.iter_mut().zip(stepped).enumerate() {
            *o = r.map(|r| r.map(|()| self.state(l)));
        }
        out
    }

    /// Lane `l` holds `state` and rotor speeds `speeds` (rad/s) for the
    /// next [`PlantLanes::advance`]; a lane `l >= L` is left alone.
    #[inline(always)]
    pub fn set_state(&mut self, l: usize, state: &RigidState<T>, speeds: &Vector4<T>) {
        if l < L {
            self.pack.set_state(l, state);
            for i in 0..4 {
                self.pack.speeds[i].0[l] = speeds[i];
            }
        }
    }

    /// Lane `l`'s state and rotor speeds: [`PlantLanes::set_state`]'s,
    /// moved on by each step [`PlantLanes::advance`] took without error.
    /// A lane `l >= L` reads as lane `L - 1`.
    #[inline(always)]
    pub fn state(&self, l: usize) -> (RigidState<T>, Vector4<T>) {
        let l = l.min(L - 1);
        let x = &self.pack.x;
        let v = |r: usize| Vector3::new(x[r].0[l], x[r + 1].0[l], x[r + 2].0[l]);
        let w = &self.pack.speeds;
        (
            RigidState {
                position: v(0),
                velocity: v(3),
                attitude: UnitQuaternion::new_unchecked(Quaternion::new(
                    x[6].0[l], x[7].0[l], x[8].0[l], x[9].0[l],
                )),
                rates: v(10),
            },
            Vector4::new(w[0].0[l], w[1].0[l], w[2].0[l], w[3].0[l]),
        )
    }

    /// The lanes' body rates, rad/s (the last three coordinates of
    /// [`PlantLanes::state`]), as lanes.
    #[inline(always)]
    pub fn rates(&self) -> V3<T, L> {
        let x = &self.pack.x;
        [x[10], x[11], x[12]]
    }

    /// [`crate::rigid_plant_step`] of each lane that holds a vehicle and
    /// an airframe and rotor command in `lanes` (`(params, command)`, as
    /// in [`LaneState`]), from the state it holds
    /// ([`PlantLanes::set_state`]), which the step's result replaces; the
    /// error of a lane whose step fails (its state left as it was) is the
    /// scalar step's. The other lanes' results are `None`. A caller that
    /// takes many steps reads its states back ([`PlantLanes::state`]) only
    /// when it needs them.
    #[inline(always)]
    pub fn advance(
        &mut self,
        lanes: [Option<(&Params<T>, &Vector4<T>)>; L],
        dt: T,
    ) -> [Option<Result<(), ModelError>>; L] {
        let mut command = [Wide::splat(T::zero()); 4];
        for (l, lane) in lanes.iter().enumerate() {
            if let Some((_, cmd)) = lane {
                for i in 0..4 {
                    command[i].0[l] = cmd[i];
                }
            }
        }
        self.advance_lanes(lanes.map(|l| l.map(|(p, _)| p)), &command, dt)
    }

    /// [`PlantLanes::advance`] with the rotor commands in lanes
    /// (`command[i]` rotor `i`'s, rad/s; read in the lanes that hold a
    /// vehicle and an airframe in `params` only): a caller whose commands
    /// are in lanes already saves their round trip through memory.
    #[inline(always)]
    pub fn advance_lanes(
        &mut self,
        params: [Option<&Params<T>>; L],
        command: &[Wide<T, L>; 4],
        dt: T,
    ) -> [Option<Result<(), ModelError>>; L] {
        let mut out: [Option<Result<(), ModelError>>; L] = [None; L];
        let mut live = [false; L];
        let mut present = [false; L];
        // Counted as they are set: a mask read back whole right after its
        // lanes were written one by one waits for the writes.
        let mut all_present = true;
        let mut any_live = false;
        for (l, p) in params.iter().enumerate() {
            all_present &= p.is_some() & self.held[l];
            present[l] = p.is_some() & self.held[l];
        }
        let lane_command = |l: usize| {
            Vector4::new(
                command[0].0[l],
                command[1].0[l],
                command[2].0[l],
                command[3].0[l],
            )
        };
        // The lanes whose checks pass (by a margin) take the lag and the
        // forcing in lanes; the others `lag_points` itself, which returns
        // their error (or, should a margin have been too strict, their
        // points) as the scalar step does.
        let (fast, mut end) = self.pack.lag(command, &present, all_present, dt);
        for (l, lane) in params.iter().enumerate() {
            let (Some(params), true) = (lane, present[l]) else {
                continue;
            };
            if fast[l] {
                live[l] = true;
                any_live = true;
                continue;
            }
            let (state, speeds) = self.state(l);
            let cmd = lane_command(l);
            match lag_points(params, &state, &speeds, &cmd, &self.dist[l], dt) {
                Ok((points, e)) => {
                    self.pack.set_forcing(l, &points);
                    for i in 0..4 {
                        end[i].0[l] = e[i];
                    }
                    live[l] = true;
                    any_live = true;
                }
                Err(e) => out[l] = Some(Err(e)),
            }
        }
        if !any_live {
            return out;
        }
        let (x, ok) = self.pack.rk4(dt);
        let (x, good) = finish(&x, ok);
        let mut done = [false; L];
        for ((d, lv), g) in done.iter_mut().zip(&live).zip(&good) {
            *d = *lv & *g;
        }
        // Every lane stepped (the usual case): no blends, no lane for the
        // scalar step (and, every lane live, none with an error).
        if all_on(&done) {
            self.pack.x = x;
            self.pack.speeds = end;
            for o in out.iter_mut() {
                *o = Some(Ok(()));
            }
            return out;
        }
        // The stepped lanes' states straight from the result (the others
        // keep theirs, which the scalar step below reads).
        for (xk, nk) in self.pack.x.iter_mut().zip(&x) {
            *xk = nk.select(&done, *xk);
        }
        // The lanes whose result is not finite or whose quaternion
        // degenerates: the scalar step from their state (still held).
        for (l, lane) in params.iter().enumerate() {
            let (Some(params), true, false) = (lane, live[l], done[l]) else {
                continue;
            };
            let (state, speeds) = self.state(l);
            let cmd = lane_command(l);
            out[l] = Some(
                lagged_step(params, &state, &speeds, &cmd, &self.dist[l], dt).map(|(s, w)| {
                    self.set_state(l, &s, &w);
                }),
            );
        }
        for (wk, ek) in self.pack.speeds.iter_mut().zip(&end) {
            *wk = ek.select(&done, *wk);
        }
        for (o, d) in out.iter_mut().zip(done) {
            if d {
                *o = Some(Ok(()));
            }
        }
        out
    }
}

/// [`RigidState::from_vector`]'s coordinates of each lane (the quaternion
/// renormalized as by [`crate::attitude`]: divided by its largest
/// magnitude, then by its norm), and whether they are good: not where a
/// stage or the result was not finite (`ok`) or the quaternion is
/// degenerate (those lanes are stepped again by the scalar step).
#[inline(always)]
fn finish<T: Real, const L: usize>(
    x: &[Wide<T, L>; 13],
    ok: [bool; L],
) -> ([Wide<T, L>; 13], [bool; L]) {
    let zero = Wide::splat(T::zero());
    let (w, i, j, k) = (x[6], x[7], x[8], x[9]);
    let abs = |v: Wide<T, L>| v.map(|v| v.abs());
    // nalgebra's `amax`, over the coordinates `[i, j, k, w]`: for finite
    // numbers the largest magnitude whatever the order.
    let m = abs(i)
        .zip(abs(j), T::max)
        .zip(abs(k), T::max)
        .zip(abs(w), T::max);
    let (i, j, k, w) = (i / m, j / m, k / m, w / m);
    let n = (zero + ((i * i + k * k) + (j * j + w * w))).map(|v| v.sqrt());
    let eps = T::default_epsilon();
    let mut out = *x;
    (out[6], out[7], out[8], out[9]) = (w / n, i / n, j / n, k / n);
    // Loops, not `core::array::from_fn`: the hot path's helpers must
    // inline into a caller compiled for wider vectors (see `Pack::rk4`).
    let mut good = [false; L];
    for (l, g) in good.iter_mut().enumerate() {
        *g = ok[l] & (m.0[l] >= eps);
    }
    (out, good)
}
