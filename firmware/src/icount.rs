//! Exact instruction counts on QEMU: `-icount shift=7` and the CMSDK APB
//! timer 0 of the mps2-an386 board.
//!
//! With `-icount shift=S` QEMU advances its virtual clock by exactly `2^S`
//! ns per executed guest instruction, and the board's timers count that
//! clock: timer 0 (a 32-bit down counter at `0x4000_0000`, ARM CMSDK APB
//! timer, clocked by the 25 MHz system clock) moves by `25e6 * 2^S / 1e9 =
//! 2^S / 40` ticks per instruction. Across a region of `n` instructions the
//! timer moves by `floor(3.2 n + phase)` ticks for `S = 7`, that is by
//! `3.2 n` within one tick, so `round(ticks / 3.2)` is `n` exactly (the
//! error is below 1 / 3.2 < 1/2 of an instruction). `S = 6` would leave
//! 1.6 ticks per instruction, too few to round exactly; `S = 7` still
//! counts `2^32 / 3.2 = 1.3e9` instructions before the 32-bit counter
//! wraps, which no measured region comes near.
//!
//! SysTick counts the same clock but has 24 bits (5.2 million instructions
//! at `S = 7`, less than a CARE solve can take); the Cortex-M4's DWT cycle
//! counter is not modelled by QEMU. What is counted is instructions, not
//! cycles: a real Cortex-M4F takes at least one cycle for each, more for
//! loads, branches and divisions, and wait states depend on the part.
//!
//! The cost of reading the counter is measured once ([`Icount::calibrate`])
//! and taken off every measurement, and the calibration is checked against
//! counted loops of known length; without `-icount` (QEMU then
//! runs the timer on the host's clock) the check fails and no count is
//! reported.

use quad_selftest::Meter;

/// The `-icount` shift the counts assume; scripts/test-firmware and the
/// cargo runner pass `-icount shift=7`.
pub const SHIFT: u32 = 7;

const TIMER0_CTRL: *mut u32 = 0x4000_0000 as *mut u32;
const TIMER0_VALUE: *mut u32 = 0x4000_0004 as *mut u32;
const TIMER0_RELOAD: *mut u32 = 0x4000_0008 as *mut u32;

/// Timer ticks per instruction is `2^SHIFT / 40`, so instructions are
/// `ticks * 40 / 2^SHIFT = ticks * 5 / 16`.
const NUM: u64 = 5;
const DEN: u64 = 16;

/// The instruction counter.
pub struct Icount {
    /// Instructions of one reading, taken off every cost.
    overhead: u64,
}

/// Why no instruction count is available.
#[derive(Clone, Copy, Debug)]
pub struct NotExact {
    /// Cost measured for the loops of 1001 and of 2001 instructions, over
    /// an empty call.
    pub measured: [u64; 2],
}

impl Icount {
    /// Starts timer 0 free-running from `u32::MAX` and measures what a
    /// reading costs; then checks that counted loops of 1001 and 2001
    /// instructions cost exactly that much more than an empty call.
    pub fn calibrate() -> Result<Self, NotExact> {
        // SAFETY: the CMSDK APB timer 0 of mps2-an386 is at 0x4000_0000
        // (AN386 memory map); nothing else uses it. RELOAD, then VALUE,
        // then CTRL.enable, as the CMSDK timer manual orders.
        unsafe {
            core::ptr::write_volatile(TIMER0_RELOAD, u32::MAX);
            core::ptr::write_volatile(TIMER0_VALUE, u32::MAX);
            core::ptr::write_volatile(TIMER0_CTRL, 1);
        }
        let mut m = Icount { overhead: 0 };
        let meter: &mut dyn Meter = &mut m;
        let a = meter.now();
        let b = meter.now();
        let overhead = to_instructions(b.wrapping_sub(a));
        m.overhead = overhead;
        let base = measure(&mut m, empty);
        let a = measure(&mut m, spin500);
        let b = measure(&mut m, spin1000);
        let measured = [a.wrapping_sub(base), b.wrapping_sub(base)];
        if measured == [1001, 2001] {
            Ok(m)
        } else {
            Err(NotExact { measured })
        }
    }

    /// Instructions of one reading of the counter (taken off every cost).
    pub fn overhead(&self) -> u64 {
        self.overhead
    }
}

impl Meter for Icount {
    #[inline(never)]
    fn now(&mut self) -> u64 {
        // SAFETY: a volatile read of the timer's VALUE register.
        // The timer counts down: flip it so the reading grows.
        u64::from(!unsafe { core::ptr::read_volatile(TIMER0_VALUE) })
    }

    fn cost(&self, start: u64, end: u64) -> u64 {
        // 32-bit counter: the difference modulo 2^32.
        to_instructions(end.wrapping_sub(start) & u64::from(u32::MAX)).saturating_sub(self.overhead)
    }
}

fn to_instructions(ticks: u64) -> u64 {
    (ticks * NUM + DEN / 2) / DEN
}

/// The cost of one call of `f` through the meter as the self-test reads it.
fn measure(m: &mut Icount, f: fn()) -> u64 {
    let meter: &mut dyn Meter = m;
    let a = meter.now();
    f();
    let b = meter.now();
    meter.cost(a, b)
}

#[inline(never)]
fn empty() {
    // SAFETY: an empty asm block.
    unsafe { core::arch::asm!("", options(nomem, nostack)) }
}

/// Executes exactly `1 + 2 n` instructions (a `mov` and `n` times `subs`,
/// `bne`; `n >= 1`) between the call and the return.
#[inline(always)]
fn spin<const N: u32>() {
    // SAFETY: a counted loop on a scratch register.
    unsafe {
        core::arch::asm!(
            "movw {r}, #{n}",
            "2:",
            "subs {r}, {r}, #1",
            "bne 2b",
            r = out(reg) _,
            n = const N,
            options(nomem, nostack),
        )
    }
}

#[inline(never)]
fn spin500() {
    spin::<500>();
}

#[inline(never)]
fn spin1000() {
    spin::<1000>();
}
