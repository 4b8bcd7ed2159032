//! Measuring what a piece of the self-test costs, on whatever counter the
//! platform has: the firmware counts executed instructions (QEMU's
//! `-icount` and a hardware timer), a host run counts nothing.

/// A counter read before and after the code being measured.
///
/// The self-test reads it through `&mut dyn Meter`, so one copy of the
/// closed loop serves every meter (flash matters on the device).
pub trait Meter {
    /// The counter now, in the meter's raw unit.
    fn now(&mut self) -> u64;

    /// The cost of the code run between the readings `start` and `end`, in
    /// the meter's reporting unit, the cost of the readings themselves
    /// excluded.
    fn cost(&self, start: u64, end: u64) -> u64;
}

/// The meter that measures nothing: every cost is zero.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoMeter;

impl Meter for NoMeter {
    fn now(&mut self) -> u64 {
        0
    }

    fn cost(&self, _start: u64, _end: u64) -> u64 {
        0
    }
}

/// A meter that counts its own readings, for the tests: whatever is
/// measured between two readings costs exactly one unit (the reading after
/// it).
#[cfg(test)]
pub(crate) struct Ticks(pub(crate) u64);

#[cfg(test)]
impl Meter for Ticks {
    fn now(&mut self) -> u64 {
        self.0 += 1;
        self.0
    }

    fn cost(&self, start: u64, end: u64) -> u64 {
        end - start
    }
}

/// The costs of a run's controller updates, in the meter's unit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UpdateCost {
    /// The first update (it may warm up: an NMPC's first solve starts cold).
    pub first: u64,
    /// The most expensive update, the first included.
    pub max: u64,
    /// The most expensive update after the first: what a loop running
    /// since take-off is scheduled by.
    pub max_after_first: u64,
    /// Sum over all updates (the mean is `total / control_updates`).
    pub total: u64,
    /// Updates measured.
    pub count: u32,
}

impl UpdateCost {
    /// Records one update.
    pub fn add(&mut self, cost: u64) {
        if self.count == 0 {
            self.first = cost;
        } else {
            self.max_after_first = self.max_after_first.max(cost);
        }
        self.max = self.max.max(cost);
        self.total = self.total.saturating_add(cost);
        self.count = self.count.saturating_add(1);
    }

    /// The mean cost per update, rounded down (zero without updates).
    pub fn mean(&self) -> u64 {
        match self.count {
            0 => 0,
            n => self.total / u64::from(n),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_max_and_mean_are_kept_apart() {
        let mut c = UpdateCost::default();
        assert_eq!(c.mean(), 0);
        for x in [900, 100, 300, 200] {
            c.add(x);
        }
        assert_eq!(
            (c.first, c.max, c.max_after_first, c.total, c.count),
            (900, 900, 300, 1500, 4)
        );
        assert_eq!(c.mean(), 375);
    }
}
