//! The fixed random-number protocol and the action-selection rules built on it
//! (§6.3 for ε-greedy and softmax, §5 for R-FALCON ties and fallback).
//!
//! The optimized core is run in lockstep against this reference, so the exact sequence of
//! `next_u32` calls is part of the contract:
//!
//! - [`uniform01`]: one draw, `(next_u32 >> 8) · 2^-24`, a value in `[0, 1)`;
//! - [`below`]: one draw, `(next_u32 · n) >> 32`, a value in `0..n`;
//! - [`epsilon_greedy`]: one `uniform01`; if it is `< ε`, one `below(|V|)` picks the k-th valid
//!   action; otherwise the greedy rule [`pick_max`] (a `below(count)` draw only when more than
//!   one action is maximal);
//! - [`softmax`]: one `uniform01`.
//!
//! Candidate lists are always in increasing action index order.

use rand_core::Rng;

/// One uniform value in `[0, 1)` with 24 bits: `(rng.next_u32() >> 8) as f64 * 2^-24`.
pub fn uniform01<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    f64::from(rng.next_u32() >> 8) * (1.0 / 16_777_216.0)
}

/// One uniform index in `0..n`: `((rng.next_u32() as u64 * n as u64) >> 32) as usize`.
///
/// # Panics
/// If `n == 0`.
pub fn below<R: Rng + ?Sized>(rng: &mut R, n: usize) -> usize {
    assert!(n > 0, "below(0) has no value");
    ((u64::from(rng.next_u32()) * n as u64) >> 32) as usize
}

/// The valid action indices of bitmask `valid` (bit `a` set = action `a` valid), in increasing
/// order, restricted to `0..n_actions`.
pub fn valid_actions(valid: u8, n_actions: usize) -> Vec<usize> {
    (0..n_actions.min(8))
        .filter(|&a| valid & (1u8 << a) != 0)
        .collect()
}

/// The bitmask of a boolean validity slice (`valid[a]` = action `a` valid).
///
/// # Panics
/// If `valid` has more than 8 entries.
pub fn mask_from_bools(valid: &[bool]) -> u8 {
    assert!(valid.len() <= 8, "at most 8 actions fit a u8 mask");
    valid
        .iter()
        .enumerate()
        .filter(|(_, v)| **v)
        .fold(0u8, |m, (a, _)| m | (1u8 << a))
}

/// Greedy choice with random tie-breaking: among the candidates `(action, value)` (increasing
/// action order) with the maximal value (exact comparison), the single one without a draw, or
/// the `below(count)`-th of them.
///
/// # Panics
/// If `candidates` is empty.
pub fn pick_max<R: Rng + ?Sized>(candidates: &[(usize, f64)], rng: &mut R) -> usize {
    let best = max_ties(candidates);
    if best.len() == 1 {
        best[0]
    } else {
        best[below(rng, best.len())]
    }
}

/// The actions of `candidates` whose value equals the maximum (exact comparison), in order.
///
/// # Panics
/// If `candidates` is empty.
pub fn max_ties(candidates: &[(usize, f64)]) -> Vec<usize> {
    assert!(!candidates.is_empty(), "no candidate action");
    let max = candidates
        .iter()
        .map(|&(_, v)| v)
        .fold(f64::NEG_INFINITY, f64::max);
    candidates
        .iter()
        .filter(|&&(_, v)| v == max)
        .map(|&(a, _)| a)
        .collect()
}

/// ε-greedy over `candidates` = `(action, Q)` for the valid actions in increasing order
/// (§6.3 with the protocol of the module docs).
///
/// # Panics
/// If `candidates` is empty.
pub fn epsilon_greedy<R: Rng + ?Sized>(
    candidates: &[(usize, f64)],
    epsilon: f64,
    rng: &mut R,
) -> usize {
    assert!(!candidates.is_empty(), "no valid action");
    let u = uniform01(rng);
    if u < epsilon {
        candidates[below(rng, candidates.len())].0
    } else {
        pick_max(candidates, rng)
    }
}

/// Softmax, Eq.(8), over `candidates` = `(action, Q)` in increasing order, with temperature
/// `tau > 0`: weights `exp((Q_a − max Q)/τ)`, one `u = uniform01`, and the first action whose
/// cumulative weight exceeds `u · total` (the last one if rounding leaves none).
///
/// # Panics
/// If `candidates` is empty.
pub fn softmax<R: Rng + ?Sized>(candidates: &[(usize, f64)], tau: f64, rng: &mut R) -> usize {
    assert!(!candidates.is_empty(), "no valid action");
    let max = candidates
        .iter()
        .map(|&(_, v)| v)
        .fold(f64::NEG_INFINITY, f64::max);
    let weights: Vec<f64> = candidates
        .iter()
        .map(|&(_, q)| ((q - max) / tau).exp())
        .collect();
    let total: f64 = weights.iter().sum();
    let threshold = uniform01(rng) * total;
    let mut cumulative = 0.0;
    for (&(a, _), w) in candidates.iter().zip(&weights) {
        cumulative += w;
        if cumulative > threshold {
            return a;
        }
    }
    candidates[candidates.len() - 1].0
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use core::convert::Infallible;
    use rand_core::TryRng;

    /// A scripted generator: returns the listed values in order and counts the draws.
    #[derive(Debug)]
    pub(crate) struct Script {
        pub values: Vec<u32>,
        pub used: usize,
    }

    impl Script {
        pub(crate) fn new(values: &[u32]) -> Self {
            Self {
                values: values.to_vec(),
                used: 0,
            }
        }
    }

    impl TryRng for Script {
        type Error = Infallible;
        fn try_next_u32(&mut self) -> Result<u32, Infallible> {
            let v = self.values[self.used];
            self.used += 1;
            Ok(v)
        }
        fn try_next_u64(&mut self) -> Result<u64, Infallible> {
            panic!("the protocol only uses next_u32")
        }
        fn try_fill_bytes(&mut self, _dst: &mut [u8]) -> Result<(), Infallible> {
            panic!("the protocol only uses next_u32")
        }
    }

    #[test]
    fn uniform01_and_below_follow_the_protocol() {
        let mut r = Script::new(&[0, 0xFFFF_FFFF, 0x8000_0000, 0x8000_0000, 0xFFFF_FFFF, 0]);
        assert_eq!(uniform01(&mut r), 0.0);
        assert_eq!(uniform01(&mut r), (16_777_215.0) / 16_777_216.0);
        assert_eq!(uniform01(&mut r), 0.5);
        // 2^31 * 5 / 2^32 = 2.5 -> 2
        assert_eq!(below(&mut r, 5), 2);
        // (2^32 - 1) * 5 >> 32 = 4
        assert_eq!(below(&mut r, 5), 4);
        assert_eq!(below(&mut r, 5), 0);
        assert_eq!(r.used, 6);
    }

    #[test]
    fn masks() {
        assert_eq!(valid_actions(0b10110, 5), vec![1, 2, 4]);
        assert_eq!(valid_actions(0xFF, 5), vec![0, 1, 2, 3, 4]);
        assert_eq!(mask_from_bools(&[false, true, true, false, true]), 0b10110);
    }

    #[test]
    fn epsilon_greedy_draws() {
        let c = [(1, 0.2), (2, 0.7), (4, 0.7)];
        // explore: u = 0 < 0.5, then below(3) with 0xFFFF_FFFF -> 2 -> action 4
        let mut r = Script::new(&[0, 0xFFFF_FFFF]);
        assert_eq!(epsilon_greedy(&c, 0.5, &mut r), 4);
        assert_eq!(r.used, 2);
        // exploit with a tie: u = 0.5 (not < 0.5), then below(2) with 0 -> first tie = 2
        let mut r = Script::new(&[0x8000_0000, 0]);
        assert_eq!(epsilon_greedy(&c, 0.5, &mut r), 2);
        assert_eq!(r.used, 2);
        // exploit with a unique maximum: one draw only
        let c = [(0, 0.9), (3, 0.1)];
        let mut r = Script::new(&[0xFFFF_FFFF]);
        assert_eq!(epsilon_greedy(&c, 0.5, &mut r), 0);
        assert_eq!(r.used, 1);
        // epsilon 0 still consumes the uniform draw
        let mut r = Script::new(&[0]);
        assert_eq!(epsilon_greedy(&c, 0.0, &mut r), 0);
        assert_eq!(r.used, 1);
    }

    #[test]
    fn softmax_draws() {
        // Equal Q: weights 1, 1; total 2.
        let c = [(0, 0.3), (3, 0.3)];
        // u = 0: threshold 0, first cumulative 1 > 0 -> action 0.
        let mut r = Script::new(&[0]);
        assert_eq!(softmax(&c, 0.1, &mut r), 0);
        // u = 0.5: threshold 1, cumulative 1 is not > 1, 2 > 1 -> action 3.
        let mut r = Script::new(&[0x8000_0000]);
        assert_eq!(softmax(&c, 0.1, &mut r), 3);
        assert_eq!(r.used, 1);
        // Q = (1, 0) with tau = 1: weights (1, e^-1); u just below 1/(1+e^-1) = 0.7311 picks 0.
        let c = [(0, 1.0), (1, 0.0)];
        let mut r = Script::new(&[(0.73_f64 * 4_294_967_296.0) as u32]);
        assert_eq!(softmax(&c, 1.0, &mut r), 0);
        let mut r = Script::new(&[(0.74_f64 * 4_294_967_296.0) as u32]);
        assert_eq!(softmax(&c, 1.0, &mut r), 1);
    }
}
