//! Instruction counts from SysTick under QEMU's `-icount` (see `shared/embedded/README.md`).
//!
//! With `-icount shift=N` QEMU advances virtual time by exactly 2^N ns per executed instruction,
//! and SysTick (clock source: the core clock, reload 0xFF_FFFF) counts down with virtual time. So
//! SysTick ticks are proportional to *instructions executed*, not to cycles: a Cortex-M0 needs
//! more cycles than instructions (loads, branches, multi-cycle multiplies), and these counts do
//! not show it. They are instruction counts, repeatable to the tick.
//!
//! The counter is 24 bits wide. The SysTick exception counts its wraps, so a measured region may
//! be of any length (an eviction search of a full 256-node network takes millions of
//! instructions); the handler's few instructions per 2^24 ticks (about 10 million instructions
//! at shift 6) are counted with the region, a few parts per million.
//!
//! The ticks-per-instruction ratio depends on the board's SysTick clock (25 MHz on mps2-an386,
//! 16 MHz on the micro:bit) and on N; [`Meter::new`] measures it with a loop of a known number
//! of instructions instead of assuming either.

use core::sync::atomic::{AtomicU32, Ordering, compiler_fence};

use cortex_m::peripheral::{SCB, SYST, syst::SystClkSource};
use cortex_m_rt::exception;

/// The SysTick counter's range.
const RANGE: u32 = 1 << 24;

/// Instructions in the calibration difference: two loops of `subs; bne` whose iteration counts
/// differ by `CAL_ITERATIONS`.
const CAL_ITERATIONS: u32 = 500_000;

/// Instructions the calibration ticks stand for.
pub const CAL_INSNS: u64 = 2 * CAL_ITERATIONS as u64;

/// SysTick wraps so far (written by the exception handler only).
static WRAPS: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    WRAPS.store(
        WRAPS.load(Ordering::Relaxed).wrapping_add(1),
        Ordering::Relaxed,
    );
}

/// Ticks since the counter started, extended to 64 bits by the wrap count.
#[inline(always)]
fn now() -> u64 {
    loop {
        let wraps = WRAPS.load(Ordering::Relaxed);
        compiler_fence(Ordering::SeqCst);
        let value = SYST::get_current();
        // A wrap whose exception has not run yet: the value read is already the reloaded one.
        let pending = SCB::is_pendst_pending();
        compiler_fence(Ordering::SeqCst);
        if WRAPS.load(Ordering::Relaxed) != wraps {
            continue; // the handler ran in between: read again
        }
        let wraps = u64::from(wraps) + u64::from(pending && value > RANGE / 2);
        return (wraps << 24) | u64::from(RANGE - 1 - value);
    }
}

/// Runs `n` iterations of a two-instruction loop: 2n instructions (plus a constant).
#[inline(never)]
fn spin(n: u32) {
    // SAFETY: a register-only countdown loop; no memory, no stack.
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {n}, #1",
            "bne 2b",
            n = inout(reg) n => _,
            options(nomem, nostack),
        );
    }
}

/// An empty out-of-line function: the calibration's empty region.
#[inline(never)]
fn nothing() {
    compiler_fence(Ordering::SeqCst);
}

/// SysTick as an instruction counter.
pub struct Meter {
    _syst: SYST,
    /// Ticks of an empty measured region (the two counter reads).
    overhead: u64,
    /// Ticks for `CAL_INSNS` instructions.
    cal_ticks: u64,
    /// The longest region measured since calibration, in ticks.
    max_ticks: u64,
}

impl Meter {
    /// Starts SysTick free-running over its full range, its exception counting the wraps, and
    /// calibrates.
    pub fn new(mut syst: SYST) -> Self {
        syst.disable_counter();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RANGE - 1);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
        let mut meter = Self {
            _syst: syst,
            overhead: 0,
            cal_ticks: 1,
            max_ticks: 0,
        };
        // The overhead of a region around an out-of-line call, as the measured calls are.
        let ((), empty) = meter.time(nothing);
        meter.overhead = empty;
        let ((), short) = meter.time(|| spin(1_000));
        let ((), long) = meter.time(|| spin(1_000 + CAL_ITERATIONS));
        meter.cal_ticks = long.saturating_sub(short).max(1);
        meter.max_ticks = 0;
        meter
    }

    /// Runs `f` and returns its result and the SysTick ticks it took (overhead removed).
    #[inline(always)]
    pub fn time<T>(&mut self, f: impl FnOnce() -> T) -> (T, u64) {
        let t0 = now();
        let r = f();
        let ticks = now().saturating_sub(t0).saturating_sub(self.overhead);
        self.max_ticks = self.max_ticks.max(ticks);
        (r, ticks)
    }

    /// Ticks per `CAL_INSNS` instructions, as calibrated.
    pub fn cal_ticks(&self) -> u64 {
        self.cal_ticks
    }

    /// The ticks of an empty region (subtracted from every measurement).
    pub fn overhead(&self) -> u64 {
        self.overhead
    }

    /// The longest region measured since calibration, in instructions.
    pub fn max_insns(&self) -> u64 {
        self.insns(self.max_ticks)
    }

    /// Converts ticks to instructions.
    pub fn insns(&self, ticks: u64) -> u64 {
        (ticks * CAL_INSNS + self.cal_ticks / 2) / self.cal_ticks
    }
}
