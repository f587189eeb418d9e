//! Instruction counts from SysTick under QEMU's `-icount` (see `shared/embedded/README.md`).
//!
//! With `-icount shift=N` QEMU advances virtual time by exactly 2^N ns per executed instruction,
//! and SysTick (clock source: the core clock, reload 0xFF_FFFF) counts down with virtual time. So
//! SysTick ticks are proportional to *instructions executed*, not to cycles: a Cortex-M0 needs
//! more cycles than instructions (loads, branches, multi-cycle multiplies), and these counts do
//! not show it. They are instruction counts, repeatable to the tick.
//!
//! The ticks-per-instruction ratio depends on the board's SysTick clock (25 MHz on mps2-an386,
//! 16 MHz on the micro:bit) and on N; [`Meter::new`] measures it with a loop of a known number
//! of instructions instead of assuming either. Each measured region must stay under 2^24 ticks
//! (the counter is 24 bits): regions are single steps, far below that; [`Meter::max_ticks`] lets
//! the caller check it.

use cortex_m::peripheral::{SYST, syst::SystClkSource};

/// The SysTick counter's range.
const RANGE: u32 = 1 << 24;

/// Instructions in the calibration difference: two loops of `subs; bne` whose iteration counts
/// differ by `CAL_ITERATIONS`.
const CAL_ITERATIONS: u32 = 500_000;

/// SysTick as an instruction counter.
pub struct Meter {
    _syst: SYST,
    /// Ticks of an empty measured region (the two counter reads).
    overhead: u32,
    /// Ticks for `CAL_INSNS` instructions.
    cal_ticks: u32,
    /// The largest region measured, in ticks (with the overhead).
    max_ticks: u32,
}

/// Instructions the calibration ticks stand for.
pub const CAL_INSNS: u64 = 2 * CAL_ITERATIONS as u64;

#[inline(always)]
fn now() -> u32 {
    SYST::get_current()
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

impl Meter {
    /// Starts SysTick free-running over its full range and calibrates.
    pub fn new(mut syst: SYST) -> Self {
        syst.disable_interrupt();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RANGE - 1);
        syst.clear_current();
        syst.enable_counter();
        let mut meter = Self {
            _syst: syst,
            overhead: 0,
            cal_ticks: 1,
            max_ticks: 0,
        };
        let ((), empty) = meter.time(|| ());
        meter.overhead = empty;
        let ((), short) = meter.time(|| spin(1_000));
        let ((), long) = meter.time(|| spin(1_000 + CAL_ITERATIONS));
        meter.cal_ticks = long.saturating_sub(short).max(1);
        meter.max_ticks = 0;
        meter
    }

    /// Runs `f` and returns its result and the SysTick ticks it took (overhead removed).
    #[inline(always)]
    pub fn time<T>(&mut self, f: impl FnOnce() -> T) -> (T, u32) {
        let t0 = now();
        let r = f();
        let t1 = now();
        // The counter counts down; at most one wrap fits in a region below 2^24 ticks.
        let ticks = t0.wrapping_sub(t1) & (RANGE - 1);
        self.max_ticks = self.max_ticks.max(ticks);
        (r, ticks.saturating_sub(self.overhead))
    }

    /// Ticks per `CAL_INSNS` instructions, as calibrated.
    pub fn cal_ticks(&self) -> u32 {
        self.cal_ticks
    }

    /// The ticks of an empty region (subtracted from every measurement).
    pub fn overhead(&self) -> u32 {
        self.overhead
    }

    /// The longest region measured since calibration, in ticks. Above half the counter's range
    /// a region might have wrapped twice unnoticed: the caller treats that as a failure.
    pub fn max_ticks(&self) -> u32 {
        self.max_ticks
    }

    /// Whether every region so far stayed safely inside the counter's range.
    pub fn in_range(&self) -> bool {
        self.max_ticks < RANGE / 2
    }

    /// Converts ticks to instructions.
    pub fn insns(&self, ticks: u64) -> u64 {
        (ticks * CAL_INSNS + u64::from(self.cal_ticks) / 2) / u64::from(self.cal_ticks)
    }
}
