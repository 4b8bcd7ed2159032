//! The lane groups of the fleet: [`PlantLanes`] and the CTBR action's
//! rate loops and allocators of four vehicles at a time, bit for bit the
//! scalar step of each (the parent module has the whole picture).

use super::{Config, Vehicle};
use nalgebra::Vector4;
use quad_control::lanes::{AllocationLanes, AllocatorLanes, RateLoopLanes};
use quad_model::lanes::{all_on, Wide, V3};
use quad_model::PlantLanes;

/// A lane group's packed vehicles, kept between environment steps
/// (repacking the airframes and allocators at every step cost a tenth of
/// the step): lane `l` of group `g` holds vehicle `LANES g + l` while that
/// vehicle is [`Vehicle::packed`].
pub(crate) struct Group {
    pub(super) plant: PlantLanes<f64, LANES>,
    pub(super) lanes: CtbrLanes,
}

impl Group {
    pub(crate) fn new() -> Self {
        Self {
            plant: PlantLanes::new([None; LANES]),
            lanes: CtbrLanes::new(),
        }
    }
}

/// The CTBR action of a lane group: [`Config::command`]'s
/// [`Action::Ctbr`] arm on quad-control's lanes, over the group's
/// vehicles' rate loops and allocators.
pub(super) struct CtbrLanes {
    rate: RateLoopLanes<f64, LANES>,
    alloc: AllocatorLanes<f64, LANES>,
    out: AllocationLanes<f64, LANES>,
    max_thrust: [f64; LANES],
    thrust: Wide<f64, LANES>,
    sp: V3<f64, LANES>,
}

impl CtbrLanes {
    fn new() -> Self {
        Self {
            rate: RateLoopLanes::new(),
            alloc: AllocatorLanes::new(),
            out: AllocationLanes::new(),
            max_thrust: [0.0; LANES],
            thrust: Wide::splat(0.0),
            sp: [Wide::splat(0.0); 3],
        }
    }

    /// Lane `l` holds `v`'s rate loop and allocator.
    pub(super) fn load(&mut self, l: usize, v: &Vehicle) {
        self.rate.load(l, &v.rate);
        self.alloc.load(l, &v.allocator);
        self.max_thrust[l] = v.adapter.max_thrust();
    }

    /// The thrust and rate set points of the actions `acts` of the lanes
    /// `stepping`, as `command` forms them.
    pub(super) fn act(&mut self, cfg: &Config, acts: &[[f64; 4]], stepping: &[bool; LANES]) {
        let half = |x: f64| 0.5 * (x + 1.0);
        for (l, a) in acts.iter().enumerate() {
            if stepping[l] {
                self.thrust.0[l] = half(a[0]) * self.max_thrust[l];
                for k in 0..3 {
                    self.sp[k].0[l] = a[k + 1] * cfg.max_rates[k];
                }
            }
        }
    }

    /// One plant step's commands of the live lanes into `drive` (through
    /// each vehicle's delay line), or the reason a lane stops; `truth` the
    /// lanes' true body rates (the plant's lanes hold the states).
    #[inline(always)]
    pub(super) fn command(
        &mut self,
        cfg: &Config,
        vs: &mut [Vehicle],
        truth: V3<f64, LANES>,
        stepping: &[bool; LANES],
        stop: &mut [Option<u8>; LANES],
        drive: &mut [Wide<f64, LANES>; 4],
    ) {
        let mut live = [false; LANES];
        let mut rates = [Wide::splat(0.0); 3];
        for ((lv, st), sp) in live.iter_mut().zip(stepping).zip(stop.iter()) {
            *lv = *st && sp.is_none();
        }
        for (r, t) in rates.iter_mut().zip(truth) {
            *r = t.select(&live, *r);
        }
        // What each vehicle sees (`Config::seen`): its estimate where it
        // has an estimator.
        for (l, v) in vs.iter().enumerate() {
            if let (true, Some(f)) = (live[l], &v.filter) {
                let w = f.estimate().rates;
                for k in 0..3 {
                    rates[k].0[l] = w[k];
                }
            }
        }
        let zero = [Wide::splat(0.0); 3];
        let torque = self
            .rate
            .torque_along(&self.sp, &zero, &rates, &zero, cfg.h);
        let mut ok = live;
        let mut finite = [true; LANES];
        for v in [self.thrust, torque[0], torque[1], torque[2]] {
            for (f, x) in finite.iter_mut().zip(v.0) {
                *f &= x.is_finite();
            }
        }
        if !all_on(&finite) {
            for l in 0..LANES {
                if ok[l] && !finite[l] {
                    ok[l] = false;
                    stop[l] = Some(3);
                }
            }
        }
        let errors = self
            .alloc
            .allocate(&self.thrust, &torque, &ok, &mut self.out);
        for (l, e) in errors.iter().enumerate() {
            if ok[l] && e.is_err() {
                ok[l] = false;
                stop[l] = Some(5);
            }
        }
        // A lane stopped here is not integrated, as `command` leaves it;
        // its vehicle is reset at its next step.
        self.rate
            .integrate(&self.sp, &rates, &torque, &self.out, &ok, cfg.h);
        // Without a delay a lane's command is what was just pushed: the
        // allocation's lanes as they are (a lane not `ok` is not stepped).
        let w = &self.out.rotor_speeds;
        *drive = *w;
        for (l, v) in vs.iter_mut().enumerate() {
            if ok[l] {
                v.delay
                    .push(Vector4::new(w[0].0[l], w[1].0[l], w[2].0[l], w[3].0[l]));
                if v.delay.delay() > 0 {
                    let out = v.delay.output();
                    for (d, o) in drive.iter_mut().zip(out.iter()) {
                        d.0[l] = *o;
                    }
                }
            }
        }
    }
}

/// Vehicles stepped together by [`PlantLanes`]:
/// four f64 lanes fill a 256-bit vector unit (two of the baseline's
/// 128-bit ones).
pub(super) const LANES: usize = 4;
