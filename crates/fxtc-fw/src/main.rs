//! Firmware example for a Cortex-M4F: the Example A closed loop of `docs/law.md` §14 (20 s at
//! 1 kHz, incipient fault at `T0 = 10 s`, both modes), the controller and the plant computed
//! on the target in `f32` (the default) or in `f64` (feature `f64`, software double
//! precision). It reports through semihosting and exits:
//!
//! * the final `|z1|`, the step count and the figures of each mode;
//! * the instructions per controller step: SysTick (processor clock) is read around every
//!   `step`, and the ticks are turned into instructions by a calibration loop of a known
//!   instruction count; run under QEMU with `-icount shift=0`, where the virtual clock
//!   advances by one nanosecond per executed instruction, this counts instructions;
//! * the peak stack, measured by painting the free RAM below the stack before the runs and
//!   finding the lowest overwritten word after them;
//! * `size_of` of one controller for Example A and for the electromechanical system.
//!
//! ```text
//! qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -icount shift=0 \
//!     -semihosting-config enable=on,target=native -kernel <elf>
//! ```
//!
//! On a real board, the body of the step closure is the interrupt handler of the sample
//! timer: read the sensors, `ctrl.step(..)`, write `u` to the actuator.
#![no_std]
#![no_main]

#[path = "../../fxtc-core/examples/shared/example_a_loop.rs"]
mod example_a_loop;

use core::panic::PanicInfo;
use core::ptr;

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use example_a_loop::{run, Figures, LoopError};
use fxtc_core::{presets, Mode, Real};

/// The precision of this build.
#[cfg(not(feature = "f64"))]
type R = f32;
/// The precision of this build.
#[cfg(feature = "f64")]
type R = f64;

/// The pattern painted below the stack.
const PAINT: u32 = 0xA5A5_A5A5;
/// How much RAM below the stack pointer is painted (the measurement saturates here).
const PAINT_WINDOW: usize = 64 * 1024;
/// SysTick is a 24-bit down-counter.
const SYST_MASK: u32 = 0x00FF_FFFF;
/// Iterations of the calibration loop [`spin`] (two instructions each).
const CAL_ITERATIONS: u32 = 2_000_000;

extern "C" {
    /// The end of `.bss` and `.uninit` (the start of free RAM), from cortex-m-rt's `link.x`.
    static __sheap: u32;
    /// The initial stack pointer (the top of RAM), from `link.x`.
    static _stack_start: u32;
}

fn sheap() -> usize {
    // Only the address of the linker symbol is taken.
    ptr::addr_of!(__sheap) as usize
}

fn stack_top() -> usize {
    ptr::addr_of!(_stack_start) as usize
}

/// The lowest address of the painted window: `[bottom, sp - 64)` is painted.
fn paint_bottom(sp: usize) -> usize {
    sp.saturating_sub(PAINT_WINDOW).max(sheap()) & !3
}

/// Paints the free RAM below the current stack pointer; returns the stack pointer.
#[inline(never)]
fn paint_stack() -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    let mut a = paint_bottom(sp);
    while a < sp - 64 {
        // SAFETY: `[__sheap, sp - 64)` is free RAM below every live stack frame (no
        // interrupt is enabled), word-aligned.
        unsafe { ptr::write_volatile(a as *mut u32, PAINT) };
        a += 4;
    }
    sp
}

/// The peak stack use in bytes since [`paint_stack`] (from the top of RAM).
#[inline(never)]
fn stack_peak(sp_at_paint: usize) -> usize {
    let mut a = paint_bottom(sp_at_paint);
    // SAFETY: reads of the painted, word-aligned window.
    while a < sp_at_paint && unsafe { ptr::read_volatile(a as *const u32) } == PAINT {
        a += 4;
    }
    stack_top() - a
}

/// `n >= 1` iterations of `subs; bne`: exactly `2 n` instructions (plus at most three
/// alignment `nop`s before the loop).
#[inline(never)]
fn spin(n: u32) {
    // SAFETY: the loop only counts a register down; it touches no memory and no stack.
    unsafe {
        core::arch::asm!(
            ".p2align 3",
            "2:",
            "subs {0}, #1",
            "bne 2b",
            inout(reg) n.max(1) => _,
            options(nomem, nostack),
        );
    }
}

/// A number printed with `digits` decimals from integers only (no float formatting code in
/// the firmware: `core`'s float formatting alone takes about 25 KiB of flash).
struct Fixed(f64, u32);

impl core::fmt::Display for Fixed {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let Self(v, digits) = *self;
        if !v.is_finite() {
            return f.write_str("nan");
        }
        let scale = 10_u64.pow(digits);
        // Rounded to nearest; |v| < 1.8e19 / scale is far above any figure printed here.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = libm::round(libm::fabs(v) * scale as f64) as u64;
        let sign = if v < 0.0 { "-" } else { "" };
        write!(
            f,
            "{sign}{}.{:0width$}",
            n / scale,
            n % scale,
            width = digits as usize
        )
    }
}

/// SysTick ticks from `earlier` to `later` readings (a down-counter, modulo 2^24).
fn elapsed(earlier: u32, later: u32) -> u64 {
    u64::from(earlier.wrapping_sub(later) & SYST_MASK)
}

/// One run, timing only the controller steps; returns the figures and the ticks spent in
/// `step`.
fn timed_run(mode: Mode) -> Result<(Figures, u64), LoopError> {
    let mut ticks: u64 = 0;
    let fig = run::<R>(mode, 20.0, |ctrl, x, r, dt| {
        let before = SYST::get_current();
        let out = ctrl.step(x, r[0], r[1], r[2], dt);
        let after = SYST::get_current();
        ticks += elapsed(before, after);
        let out = out?;
        Ok((out.u, out.terms[0].z))
    })?;
    Ok((fig, ticks))
}

/// Instructions per step times 10 (one decimal), from ticks and the calibration.
fn per_step_x10(ticks: u64, steps: u32, cal_insns: u64, cal_ticks: u64) -> u64 {
    (ticks * cal_insns * 10) / (cal_ticks.max(1) * u64::from(steps.max(1)))
}

#[entry]
fn main() -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else {
        fail("peripherals taken twice")
    };
    let mut syst = cp.SYST;
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(SYST_MASK);
    syst.clear_current();
    syst.enable_counter();

    // Calibration: a loop of a known instruction count (the call and return add a few).
    let t0 = SYST::get_current();
    spin(CAL_ITERATIONS);
    let t1 = SYST::get_current();
    let cal_ticks = elapsed(t0, t1);
    let cal_insns = 2 * u64::from(CAL_ITERATIONS);
    // The cost of the two reads themselves (subtracted per step).
    let r0 = SYST::get_current();
    let r1 = SYST::get_current();
    let read_ticks = elapsed(r0, r1);

    let sp = paint_stack();
    let runs = [Mode::Paper, Mode::Compensated].map(|mode| (mode, timed_run(mode)));
    let peak = stack_peak(sp);

    hprintln!("fxtc-fw: Example A, 20 s, {}", <R as Real>::NAME);
    hprintln!(
        "calibration: {} instructions in {} ticks; two reads {} ticks",
        cal_insns,
        cal_ticks,
        read_ticks
    );
    for (mode, result) in runs {
        match result {
            Ok((fig, ticks)) => {
                let x10 = per_step_x10(
                    ticks.saturating_sub(read_ticks * u64::from(fig.steps)),
                    fig.steps,
                    cal_insns,
                    cal_ticks,
                );
                hprintln!(
                    "mode {} steps {} final_abs_z1 {} max_abs_z1_after_fault {} t_c {} u_min {} u_max {}",
                    mode.name(),
                    fig.steps,
                    Fixed(fig.final_abs_z1, 12),
                    Fixed(fig.max_abs_z1_after_fault, 9),
                    Fixed(fig.t_c.unwrap_or(f64::NAN), 3),
                    Fixed(fig.u_min, 4),
                    Fixed(fig.u_max, 4)
                );
                hprintln!(
                    "mode {} step_ticks {} instructions_per_step {}.{}",
                    mode.name(),
                    ticks,
                    x10 / 10,
                    x10 % 10
                );
            }
            Err(e) => fail_with(mode, e),
        }
    }
    hprintln!("stack_peak_bytes {}", peak);
    hprintln!(
        "size_of ExampleA<f32> {} ExampleA<f64> {} Electromechanical<f32> {} Electromechanical<f64> {}",
        core::mem::size_of::<presets::ExampleA<f32>>(),
        core::mem::size_of::<presets::ExampleA<f64>>(),
        core::mem::size_of::<presets::Electromechanical<f32>>(),
        core::mem::size_of::<presets::Electromechanical<f64>>()
    );
    hprintln!("done");
    debug::exit(debug::EXIT_SUCCESS);
    halt()
}

fn fail_with(mode: Mode, e: LoopError) -> ! {
    match e {
        LoopError::Config(e) => hprintln!("error in mode {}: {}", mode.name(), e.field.name()),
        LoopError::Step(k, _) => hprintln!("error in mode {}: step {} failed", mode.name(), k),
    }
    debug::exit(debug::EXIT_FAILURE);
    halt()
}

fn fail(why: &str) -> ! {
    hprintln!("error: {}", why);
    debug::exit(debug::EXIT_FAILURE);
    halt()
}

fn halt() -> ! {
    loop {
        cortex_m::asm::bkpt();
    }
}

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    hprintln!("panic");
    debug::exit(debug::EXIT_FAILURE);
    halt()
}
