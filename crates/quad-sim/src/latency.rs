//! Pure transport delays in the loop: on the state the controller sees
//! (sensing, estimation, transmission) and on the command that reaches the
//! rotors (computation, bus, ESC), configured by a scenario's [`Latency`].
//!
//! A delay of `tau` seconds is applied as `d = round(tau / h)` whole plant
//! steps of length `h` (the nearest step, halves rounded up; so a delay is
//! exact when it is a multiple of the plant step, and off by at most `h / 2`
//! otherwise). The controller at step `k` sees the state of step `k - d_s`;
//! the rotors during step `k` are driven by the command held at step
//! `k - d_c`. Before the start the history is the initial state and the
//! initial (hover) command: the vehicle is taken to have rested there.
//!
//! With the controller running every `n` plant steps, the command it
//! computes at `k` still reaches the rotors at `k + d_c` (not at the next
//! update), so a delay need not be a multiple of the controller period.
//!
//! Each delay is a ring buffer of `d + 1` values ([`DelayLine`]), bounded
//! by [`MAX_DELAY_STEPS`].

use crate::error::SimError;

/// The largest delay in plant steps (65.5 s at the default 1 kHz): the ring
/// buffer holds one value per step of delay, so its memory is bounded.
pub const MAX_DELAY_STEPS: u64 = 1 << 16;

/// A scenario's transport delays, s. Both default to zero (no delay).
///
/// ```
/// use quad_sim::latency::Latency;
/// let l = Latency { state: 0.01, command: 0.005 };
/// assert_eq!(l.steps(1e-3)?, (10, 5));
/// // Rounded to the nearest plant step.
/// assert_eq!(Latency { state: 0.0104, command: 0.0 }.steps(1e-3)?, (10, 0));
/// assert!(Latency { state: -0.01, command: 0.0 }.steps(1e-3).is_err());
/// # Ok::<(), quad_sim::SimError>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Latency {
    /// Delay of the state the controller sees, s (after the plant, before
    /// the sensor noise and faults).
    pub state: f64,
    /// Delay of the command between the controller and the rotors, s.
    pub command: f64,
}

impl Latency {
    /// No delay.
    pub const NONE: Self = Self {
        state: 0.0,
        command: 0.0,
    };

    /// The delays in whole plant steps of length `h` s:
    /// `(round(state / h), round(command / h))`.
    ///
    /// # Errors
    /// [`SimError::InvalidDelay`] naming the delay and its value when it is
    /// negative, NaN or infinite, or longer than [`MAX_DELAY_STEPS`] steps.
    pub fn steps(&self, h: f64) -> Result<(u64, u64), SimError> {
        Ok((
            steps("state", self.state, h)?,
            steps("command", self.command, h)?,
        ))
    }
}

fn steps(which: &'static str, value: f64, h: f64) -> Result<u64, SimError> {
    let max = MAX_DELAY_STEPS as f64 * h;
    let d = (value / h).round();
    // Written as `!(...)` so that NaN is refused too.
    if !(value >= 0.0 && value.is_finite() && d <= MAX_DELAY_STEPS as f64) {
        return Err(SimError::InvalidDelay { which, value, max });
    }
    Ok(d as u64)
}

/// A pure delay of `d` pushes: [`DelayLine::push`] stores a value and
/// [`DelayLine::output`] is the one pushed `d` pushes before the latest
/// (the initial value until `d` values have been pushed).
#[derive(Clone, Debug)]
pub struct DelayLine<T> {
    /// `d + 1` slots; `next` is the slot the next push overwrites, which
    /// holds the oldest value: the output.
    slots: Vec<T>,
    next: usize,
}

impl<T: Copy> DelayLine<T> {
    /// A delay of `d` pushes whose history is `initial`. `d` is bounded by
    /// the caller ([`Latency::steps`] checks [`MAX_DELAY_STEPS`]).
    pub fn new(d: u64, initial: T) -> Self {
        let len = d.min(MAX_DELAY_STEPS) as usize + 1;
        Self {
            slots: vec![initial; len],
            next: 0,
        }
    }

    /// Stores `value` as the latest.
    pub fn push(&mut self, value: T) {
        if let Some(slot) = self.slots.get_mut(self.next) {
            *slot = value;
        }
        // `(next + 1) % len` without the division (`next < len`): the
        // gym pushes every vehicle's command at every plant step.
        self.next += 1;
        if self.next >= self.slots.len() {
            self.next = 0;
        }
    }

    /// The value pushed `d` pushes before the latest.
    pub fn output(&self) -> T {
        // `next` is always in range: the slots are never empty.
        self.slots[self.next]
    }

    /// The delay in pushes.
    pub fn delay(&self) -> usize {
        self.slots.len() - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_of_d_returns_the_value_pushed_d_pushes_before() {
        for d in 0..5u64 {
            let mut line = DelayLine::new(d, -1i64);
            for k in 0..20i64 {
                line.push(k);
                let expected = if k >= d as i64 { k - d as i64 } else { -1 };
                assert_eq!(line.output(), expected, "d = {d}, k = {k}");
            }
        }
    }

    #[test]
    fn bad_delays_name_themselves_and_their_value() {
        for (l, which) in [
            (
                Latency {
                    state: -1e-3,
                    command: 0.0,
                },
                "state",
            ),
            (
                Latency {
                    state: 0.0,
                    command: f64::NAN,
                },
                "command",
            ),
            (
                Latency {
                    state: f64::INFINITY,
                    command: 0.0,
                },
                "state",
            ),
            (
                Latency {
                    state: 0.0,
                    command: 1e3,
                },
                "command",
            ),
        ] {
            match l.steps(1e-3) {
                Err(SimError::InvalidDelay {
                    which: w, value, ..
                }) => {
                    assert_eq!(w, which);
                    let given = if which == "state" { l.state } else { l.command };
                    assert!(value == given || (value.is_nan() && given.is_nan()));
                }
                other => panic!("{l:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn delays_round_to_the_nearest_plant_step() {
        let s = |v: f64| {
            Latency {
                state: v,
                command: 0.0,
            }
            .steps(1e-3)
            .map(|s| s.0)
        };
        assert_eq!(s(0.0).ok(), Some(0));
        assert_eq!(s(0.0004).ok(), Some(0));
        assert_eq!(s(0.0006).ok(), Some(1));
        assert_eq!(s(0.005).ok(), Some(5));
    }
}
