//! The random draws of the Gymnasium tasks, from each environment's own [`Pcg32`]: the two
//! maps every task module documents by name.
//!
//! - `below(n) = (next_u32() as u64 · n) >> 32`: an index in `0..n`, one `next_u32`, no
//!   rejection (the multiply-shift map of the minefield and the corridor; its bias is below
//!   `n / 2³²`).
//! - `uniform(low, high) = low + (high − low) · u`, `u = (next_u64() >> 11) · 2⁻⁵³` in
//!   `[0, 1)`: numpy's formula for `Generator.uniform` on one `next_u64` (two `next_u32`). The
//!   distribution is numpy's; the numbers are not, numpy's generator (PCG64) is not reproduced.

use rand_core::Rng;
use rand_pcg::Pcg32;

/// An index in `0..n` (`n ≥ 1`; 0 for `n = 0`).
pub(crate) fn below(rng: &mut Pcg32, n: u32) -> usize {
    // The product is below n · 2³² ≤ 2⁶⁴, so the shifted value is below n and fits back.
    ((u64::from(rng.next_u32()) * u64::from(n)) >> 32) as usize
}

/// A value in `[low, high)` for `low < high` (module docs).
pub(crate) fn uniform(rng: &mut Pcg32, low: f64, high: f64) -> f64 {
    let u = (rng.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0);
    low + (high - low) * u
}

#[cfg(test)]
mod tests {
    use rand_core::SeedableRng;

    use super::*;

    #[test]
    fn below_is_the_multiply_shift_map() {
        let mut a = Pcg32::seed_from_u64(5);
        let mut b = a.clone();
        for n in [1, 2, 3, 7, 48] {
            let expected = ((u64::from(b.next_u32()) * u64::from(n)) >> 32) as usize;
            assert_eq!(below(&mut a, n), expected);
        }
        assert_eq!(below(&mut a, 0), 0);
    }

    #[test]
    fn uniform_stays_in_its_half_open_range_and_fills_it() {
        let mut rng = Pcg32::seed_from_u64(1);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut sum = 0.0;
        for _ in 0..100_000 {
            let v = uniform(&mut rng, -0.05, 0.05);
            assert!((-0.05..0.05).contains(&v));
            lo = lo.min(v);
            hi = hi.max(v);
            sum += v;
        }
        assert!(lo < -0.0499 && hi > 0.0499, "{lo} {hi}");
        // The mean of 10⁵ draws: standard error 0.1 / √12 / √10⁵ ≈ 9·10⁻⁵.
        assert!((sum / 100_000.0).abs() < 5e-4);
    }
}
