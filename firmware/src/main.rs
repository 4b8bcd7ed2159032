//! Proof of embedding: the quad controllers on a Cortex-M4F, in `f32`.
//!
//! Runs under QEMU (`mps2-an386`) with semihosting. On the device it builds
//! the Belkheiri airframe, computes each controller's gains with the CARE
//! solver, flies the 5 s hover recovery of `quad_selftest` against
//! the quad-model plant integrated on the device (RK4 with motor lag at
//! 1 kHz; LQR and FL-LQR at 200 Hz, NMPC with N = 10 at 100 Hz, zero-order
//! hold), prints per controller the final errors, the largest tilt and the
//! CARE residual, and exits through semihosting with success only if every
//! controller meets its bounds (`Subject::bounds`) and the stack stayed in
//! its region.
//!
//! Every controller update is measured in executed instructions
//! ([`icount`]: QEMU `-icount shift=7` and the board's 32-bit timer, exact
//! to the instruction) and the figures are printed per controller.
//!
//! No allocator, no `alloc`, no `std`: all memory is the stack and the
//! controllers' own structs, whose sizes are printed. The stack is painted
//! by cortex-m-rt (`paint-stack`) before `main` and repainted before each
//! controller, so each peak is measured separately.

#![no_std]
#![no_main]

use core::fmt::Write as _;
use core::panic::PanicInfo;
use cortex_m_rt::{entry, exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hio, hprintln};
use quad_selftest::{run_subject_metered, Bounds, Meter, Subject, SubjectReport};

mod icount;
use quad_model::{Params, State};

/// The value cortex-m-rt paints the stack with (`STACK_PAINT_VALUE`).
const PAINT: u32 = cortex_m_rt::STACK_PAINT_VALUE;

extern "C" {
    /// Top of the stack (highest address + 1), from cortex-m-rt's `link.x`.
    static _stack_start: u32;
    /// Lowest address of the stack region: the end of .data, .bss, .uninit.
    static _stack_end: u32;
    static __sdata: u32;
    static __edata: u32;
    static __sbss: u32;
    static __ebss: u32;
}

fn stack_region() -> (usize, usize) {
    (
        core::ptr::addr_of!(_stack_end) as usize,
        core::ptr::addr_of!(_stack_start) as usize,
    )
}

/// Repaints the unused part of the stack, from its lowest address up to
/// just below the current stack pointer. Interrupts are off and nothing
/// else runs, so no live data is below the stack pointer.
#[inline(never)]
fn repaint() {
    let (lo, _) = stack_region();
    let sp = cortex_m::register::msp::read() as usize;
    let hi = sp.saturating_sub(64) & !3;
    let mut p = lo;
    while p < hi {
        // SAFETY: [lo, hi) is inside the stack region and below the stack
        // pointer (minus a margin for this leaf function's own frame).
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// Bytes of stack used since the last paint: from the top down to the
/// lowest word that is no longer the paint value. Also says whether the
/// lowest word was overwritten, i.e. the stack may have overflowed into the
/// static RAM below it.
fn stack_peak() -> (usize, bool) {
    let (lo, hi) = stack_region();
    let mut p = lo;
    while p < hi {
        // SAFETY: reads inside the stack region.
        if unsafe { core::ptr::read_volatile(p as *const u32) } != PAINT {
            break;
        }
        p += 4;
    }
    (hi - p, p == lo)
}

fn print_state(label: &str, x: &State<f32>) {
    hprintln!(
        "    {}: p = ({:+.5}, {:+.5}, {:+.5}) m, euler = ({:+.5}, {:+.5}, {:+.5}) rad",
        label,
        x.position.x,
        x.position.y,
        x.position.z,
        x.euler.x,
        x.euler.y,
        x.euler.z
    );
}

/// What the run found so far: whether everything passed, and the largest
/// peak stack of the regions measured (the kernels' included: the RAM
/// figure is the largest of them all).
struct Verdict {
    ok: bool,
    peak: usize,
}

impl Verdict {
    /// [`stack_peak`] of the region just run, with the check every
    /// measured region makes: a stack that reached the bottom of its region
    /// prints a failure and fails the run.
    fn stack(&mut self) -> usize {
        let (stack, overflow) = stack_peak();
        self.peak = self.peak.max(stack);
        if overflow {
            hprintln!("  FAIL: the stack reached the bottom of its region");
            self.ok = false;
        }
        stack
    }
}

fn print_report(r: &SubjectReport<f32>, stack: usize) {
    let rec = &r.recovery;
    let b: &Bounds<f32> = &r.bounds;
    hprintln!(
        "  final position error  {:.3e} m    (bound {:.3e})",
        rec.final_position_error,
        b.final_position_error
    );
    hprintln!(
        "  final attitude error  {:.3e} rad  (bound {:.3e})",
        rec.final_attitude_error,
        b.final_attitude_error
    );
    hprintln!(
        "  max tilt              {:.4} rad   (bound {:.4})",
        rec.max_tilt,
        b.max_tilt
    );
    hprintln!(
        "  CARE residual         {:.3e}      (bound {:.1e})",
        r.care_residual,
        b.care_residual
    );
    hprintln!(
        "  settled (5 cm) at     {:.3} s; final speed error {:.3e} m/s",
        rec.settle_time,
        rec.final_velocity_error
    );
    hprintln!(
        "  {} plant steps, {} updates, {} saturated, max {} iterations, {} at cap",
        rec.plant_steps,
        rec.control_updates,
        rec.saturated_updates,
        rec.max_iterations,
        rec.cap_hits
    );
    let cost = &rec.update_cost;
    hprintln!(
        "  instructions/update   mean {}, first {}, max after the first {}",
        cost.mean(),
        cost.first,
        cost.max_after_first
    );
    print_state("final", &rec.final_state);
    hprintln!(
        "  size_of controller    {} B; peak stack {} B",
        r.controller_size,
        stack
    );
}

/// `run_subject` in a frame of its own (not inlined into the caller, so the
/// stack it needs is not mixed with `run`'s), after repainting the stack.
#[inline(never)]
fn measured(
    params: &Params<f32>,
    s: Subject,
    meter: &mut dyn Meter,
) -> Result<SubjectReport<f32>, quad_control::ControlError> {
    repaint();
    run_subject_metered(params, s, meter)
}

/// The LQR on the ESKF's estimate, in a frame of its own.
#[cfg(feature = "estimator")]
#[inline(never)]
fn estimated(
    params: &Params<f32>,
    meter: &mut dyn Meter,
) -> Result<SubjectReport<f32>, quad_control::ControlError> {
    quad_selftest::run_lqr_estimated(params, meter)
}

fn describe(s: Subject) -> &'static str {
    match s {
        Subject::Lqr => "gain by CARE on the hover linearization, thesis weights",
        Subject::FlLqr => {
            "axis gains by CARE: position Q = diag(10, 10), attitude Q = diag(1e4, 100), R = 1"
        }
        Subject::Nmpc => "NmpcConfig::standard, N = 10 x 50 ms, terminal weight by CARE",
        Subject::NmpcRti => {
            "the same problem by the real-time iteration: Gauss-Newton SQP, Riccati QP, 1 SQP / <= 8 QP iterations"
        }
        Subject::Geometric => "Lee et al. SE(3), GeometricGains::belkheiri, no CARE",
        Subject::PidCascade => "PX4-style cascade: rate 1 kHz, attitude 250 Hz, position 100 Hz",
    }
}

/// One call of each building block (allocation, the LQR's steps, the
/// hover CARE; the ESKF's steps in an image with the `estimator` feature),
/// measured in instructions after repainting the stack, printed as
/// `icount-kernel` lines; fails `v` on an error or a stack overflow.
#[inline(never)]
fn kernels(params: &Params<f32>, meter: &mut dyn Meter, v: &mut Verdict) {
    #[cfg(feature = "kernels")]
    {
        hprintln!(
            "[kernels] one call each of the building blocks (quad_selftest::measure_kernels)"
        );
        repaint();
        let r = quad_selftest::measure_kernels(params, meter);
        report_kernels(r.as_ref().map(|k| &k[..]), v);
    }
    #[cfg(feature = "estimator")]
    {
        hprintln!(
            "[estimator] one call each of the ESKF's steps (quad_selftest::measure_estimator)"
        );
        repaint();
        let r = quad_selftest::measure_estimator::<f32>(meter);
        report_kernels(r.as_ref().map(|k| &k[..]), v);
    }
    #[cfg(feature = "nmpc")]
    {
        hprintln!("[nmpc caps] one NMPC update (N = 10) at the step onset per iteration cap");
        repaint();
        let r = quad_selftest::nmpc_cap_costs(params, meter);
        hprintln!("  peak stack {} B", v.stack());
        match r {
            Ok(costs) => {
                for (cap, (cost, it)) in quad_selftest::NMPC_CAPS.iter().zip(costs) {
                    hprintln!(
                        "icount-kernel nmpc-cap{:<7} {:10}  NMPC N = 10 update at the step onset, cap {}: {} iterations",
                        cap,
                        cost,
                        cap,
                        it
                    );
                }
                hprintln!("  PASS");
            }
            Err(e) => {
                hprintln!("  FAIL: {}", e);
                v.ok = false;
            }
        }
    }
    let _ = (params, meter, v);
}

#[cfg(feature = "kernels")]
fn report_kernels(
    r: Result<&[quad_selftest::KernelCost], &quad_selftest::KernelError>,
    v: &mut Verdict,
) {
    hprintln!("  peak stack {} B", v.stack());
    match r {
        Ok(ks) => {
            for k in ks {
                hprintln!("icount-kernel {:16} {:10}  {}", k.name, k.cost, k.what);
            }
            hprintln!("  PASS");
        }
        Err(e) => {
            hprintln!("  FAIL: {}", e);
            v.ok = false;
        }
    }
}

/// Runs the suite; `true` when everything passed.
#[inline(never)]
fn run() -> bool {
    hprintln!("quad firmware self-test: Cortex-M4F (thumbv7em-none-eabihf), f32, no alloc");
    let params = Params::<f32>::belkheiri2012();
    hprintln!(
        "airframe belkheiri2012: mass {} kg, size_of Params<f32> {} B",
        params.mass(),
        core::mem::size_of::<Params<f32>>()
    );
    for s in Subject::ALL.into_iter().filter(|s| s.available()) {
        hprintln!("size_of {:7} {:6} B", s.name(), s.controller_size::<f32>());
    }
    let (lo, hi) = stack_region();
    hprintln!("stack region 0x{:08x}..0x{:08x} ({} B)", lo, hi, hi - lo);

    let mut v = Verdict { ok: true, peak: 0 };
    let mut meter = match icount::Icount::calibrate() {
        Ok(m) => {
            hprintln!(
                "instruction counter: QEMU -icount shift={} and timer 0, exact (checked on loops of 1001 and 2001 instructions); a reading costs {} instructions, taken off",
                icount::SHIFT,
                m.overhead()
            );
            Some(m)
        }
        Err(e) => {
            hprintln!(
                "FAIL: instruction counts not exact (loops of 1001 and 2001 instructions measured as {} and {}): run QEMU with -icount shift={}",
                e.measured[0],
                e.measured[1],
                icount::SHIFT
            );
            v.ok = false;
            None
        }
    };
    let mut none = quad_selftest::NoMeter;
    if let Some(m) = &mut meter {
        kernels(&params, m, &mut v);
    }
    let mut costs = [quad_selftest::UpdateCost::default(); Subject::ALL.len()];
    for (i, s) in Subject::ALL.into_iter().enumerate() {
        if !s.available() {
            hprintln!("[{}] not in this image (cargo feature)", s.name());
            continue;
        }
        hprintln!(
            "[{}] hover recovery, 5 s, plant 1 kHz, controller {} Hz",
            s.name(),
            1000 / s.control_every()
        );
        hprintln!("  {}", describe(s));
        let m: &mut dyn Meter = match &mut meter {
            Some(m) => m,
            None => &mut none,
        };
        let result = measured(&params, s, m);
        let stack = v.stack();
        match result {
            Ok(r) => {
                print_report(&r, stack);
                costs[i] = r.recovery.update_cost;
                match r.violation() {
                    None => hprintln!("  PASS"),
                    Some(what) => {
                        hprintln!("  FAIL: {} out of bounds", what);
                        v.ok = false;
                    }
                }
            }
            Err(e) => {
                hprintln!("  FAIL: {}", e);
                v.ok = false;
            }
        }
    }
    #[cfg(feature = "estimator")]
    let estimated_cost = {
        hprintln!(
            "[lqr-ekf] hover recovery, 5 s, plant 1 kHz, controller 200 Hz, on the ESKF's estimate"
        );
        hprintln!("  ESKF: IMU propagation at 1 kHz, mocap pose at 200 Hz (noise-free, synthesized from the plant)");
        repaint();
        let m: &mut dyn Meter = match &mut meter {
            Some(m) => m,
            None => &mut none,
        };
        let result = estimated(&params, m);
        let stack = v.stack();
        match result {
            Ok(r) => {
                print_report(&r, stack);
                match r.violation() {
                    None => hprintln!("  PASS"),
                    Some(what) => {
                        hprintln!("  FAIL: {} out of bounds", what);
                        v.ok = false;
                    }
                }
                Some(r.recovery.update_cost)
            }
            Err(e) => {
                hprintln!("  FAIL: {}", e);
                v.ok = false;
                None
            }
        }
    };
    let (data, bss) = (
        core::ptr::addr_of!(__edata) as usize - core::ptr::addr_of!(__sdata) as usize,
        core::ptr::addr_of!(__ebss) as usize - core::ptr::addr_of!(__sbss) as usize,
    );
    let (total_peak, _) = stack_peak();
    hprintln!(
        "static RAM: .data {} B, .bss {} B; peak stack {} B (over the whole run {} B)",
        data,
        bss,
        v.peak,
        total_peak.max(v.peak)
    );
    hprintln!(
        "RAM in use: {} B of 65536",
        data + bss + total_peak.max(v.peak)
    );
    if meter.is_some() {
        hprintln!("instructions per update (f32, Cortex-M4F):");
        hprintln!("icount controller      Hz         mean        first max-after-1st");
        for (s, c) in Subject::ALL.into_iter().zip(costs.iter()) {
            if !s.available() {
                continue;
            }
            hprintln!(
                "icount {:11} {:7} {:12} {:12} {:14}",
                s.name(),
                1000 / s.control_every(),
                c.mean(),
                c.first,
                c.max_after_first
            );
        }
        #[cfg(feature = "estimator")]
        if let Some(c) = estimated_cost {
            hprintln!(
                "icount {:11} {:7} {:12} {:12} {:14}",
                "lqr-ekf",
                1000 / Subject::Lqr.control_every(),
                c.mean(),
                c.first,
                c.max_after_first
            );
        }
    }
    hprintln!(
        "{}",
        if v.ok {
            "SELFTEST PASS"
        } else {
            "SELFTEST FAIL"
        }
    );
    v.ok
}

#[entry]
fn main() -> ! {
    let ok = run();
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::bkpt();
    }
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    if let Ok(mut out) = hio::hstderr() {
        let _ = writeln!(out, "PANIC: {info}");
    }
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    if let Ok(mut out) = hio::hstderr() {
        let _ = writeln!(out, "HARD FAULT: {frame:?}");
    }
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}
