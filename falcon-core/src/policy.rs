//! Action selection (§6.3) and the random-number protocol.
//!
//! Randomness comes only from a [`rand_core::Rng`] the caller passes into each call; the library
//! never owns or picks a generator. How many numbers a decision draws, and how they are mapped,
//! is part of the documented behaviour, so that an independent implementation fed the same
//! generator makes the same decisions (the host simulator's reference implementation does):
//!
//! - a uniform number in `[0, 1)` is `(next_u32() >> 8) · 2⁻²⁴` ([`uniform01`]);
//! - a uniform index below `n` is `(next_u32() · n) >> 32` in 64-bit arithmetic ([`below`]);
//! - **ε-greedy**: draw u; if u < ε, take the k-th valid action (increasing index) with
//!   k = below(|V|). Otherwise take the valid action of largest Q; if several tie exactly,
//!   k = below(number tied) picks among them in increasing index order; a unique maximum draws
//!   nothing;
//! - **greedy**: the ε-greedy rule without the first draw;
//! - **softmax** (Eq. 8): weights exp((Q_a − max Q)/τ) over the valid actions in increasing
//!   order; draw u and take the first action whose cumulative weight exceeds u times the total
//!   (the last valid action if rounding leaves none).
//!
//! The ε schedule is linear per trial: ε ← max(ε − Δε, ε_min) at every end of trial.

use rand_core::Rng;

use crate::field::ActionSet;
use crate::params::Exploration;
use crate::scalar::Scalar;

/// A uniform number in `[0, 1)` with 24 random bits (exact in `f32` and `f64`).
pub fn uniform01<R: Rng + ?Sized>(rng: &mut R) -> f32 {
    (rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// A uniform index in `0..n` (`n` > 0; `below(rng, 0)` returns 0).
pub fn below<R: Rng + ?Sized>(rng: &mut R, n: usize) -> usize {
    ((u64::from(rng.next_u32()) * n as u64) >> 32) as usize
}

/// The ε-greedy, greedy or softmax decision over the valid actions, given their Q values
/// (`None` for actions that are not valid). `epsilon` is used by ε-greedy only.
///
/// Returns `None` only when no action has a value.
pub fn select<S: Scalar, R: Rng + ?Sized>(
    exploration: &Exploration,
    epsilon: f32,
    q: &[Option<S>],
    rng: &mut R,
) -> Option<usize> {
    match *exploration {
        Exploration::EpsilonGreedy { .. } => {
            let valid = valid_of(q);
            if valid.is_empty() {
                return None;
            }
            if uniform01(rng) < epsilon {
                valid.nth(below(rng, valid.len()))
            } else {
                greedy(q, rng)
            }
        }
        Exploration::Greedy => greedy(q, rng),
        Exploration::Softmax { temperature } => softmax(q, temperature, rng),
    }
}

/// The valid action of largest value, exact ties broken uniformly at random.
pub fn greedy<S: Scalar, R: Rng + ?Sized>(q: &[Option<S>], rng: &mut R) -> Option<usize> {
    let best = q.iter().flatten().copied().reduce(S::max_of)?;
    let tied = ActionSet::from_flags_iter(q.iter().map(|v| *v == Some(best)));
    match tied.len() {
        1 => tied.nth(0),
        n => tied.nth(below(rng, n)),
    }
}

/// Softmax selection, Eq. (8), with the max-shift for numerical stability.
pub fn softmax<S: Scalar, R: Rng + ?Sized>(
    q: &[Option<S>],
    temperature: f32,
    rng: &mut R,
) -> Option<usize> {
    let best = q.iter().flatten().map(|v| v.to_f32()).reduce(f32::max)?;
    let weight = |v: S| libm::expf((v.to_f32() - best) / temperature);
    let total: f32 = q.iter().flatten().map(|&v| weight(v)).sum();
    let target = uniform01(rng) * total;
    let mut cumulative = 0.0;
    let mut last = None;
    for (a, v) in q.iter().enumerate() {
        let Some(v) = *v else { continue };
        cumulative += weight(v);
        last = Some(a);
        if cumulative > target {
            return last;
        }
    }
    last
}

fn valid_of<S>(q: &[Option<S>]) -> ActionSet {
    ActionSet::from_flags_iter(q.iter().map(Option::is_some))
}

/// The linear ε schedule of §6.3.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct EpsilonSchedule {
    value: f32,
    decay: f32,
    min: f32,
}

impl EpsilonSchedule {
    /// The schedule of an exploration policy (ε = 0 for greedy and softmax).
    pub fn new(exploration: &Exploration) -> Self {
        match *exploration {
            Exploration::EpsilonGreedy { start, decay, min } => Self {
                value: start,
                decay,
                min,
            },
            _ => Self {
                value: 0.0,
                decay: 0.0,
                min: 0.0,
            },
        }
    }

    /// The current ε.
    pub fn value(&self) -> f32 {
        self.value
    }

    /// Sets ε (clamped into `[0, 1]`), e.g. when an agent is restored from a snapshot.
    pub fn set(&mut self, value: f32) {
        self.value = if value.is_nan() {
            0.0
        } else {
            value.clamp(0.0, 1.0)
        };
    }

    /// One trial's decay: ε ← max(ε − Δε, ε_min).
    pub fn decay(&mut self) {
        self.value = (self.value - self.decay).max(self.min);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::SeedableRng;
    use rand_pcg::Pcg32;

    /// An "RNG" that replays fixed words, to check the protocol's mapping.
    struct Replay<'a>(&'a [u32]);
    impl rand_core::TryRng for Replay<'_> {
        type Error = core::convert::Infallible;
        fn try_next_u32(&mut self) -> Result<u32, Self::Error> {
            let (first, rest) = self.0.split_first().expect("replay exhausted");
            self.0 = rest;
            Ok(*first)
        }
        fn try_next_u64(&mut self) -> Result<u64, Self::Error> {
            Ok(u64::from(self.try_next_u32()?))
        }
        fn try_fill_bytes(&mut self, _: &mut [u8]) -> Result<(), Self::Error> {
            Ok(())
        }
    }

    #[test]
    fn protocol_mapping() {
        let mut r = Replay(&[0, u32::MAX, 0x8000_0000, u32::MAX]);
        assert_eq!(uniform01(&mut r), 0.0);
        assert_eq!(uniform01(&mut r), 16_777_215.0 / 16_777_216.0);
        assert_eq!(below(&mut r, 5), 2);
        assert_eq!(below(&mut r, 5), 4);
    }

    #[test]
    fn epsilon_greedy_draws_as_documented() {
        let eg = Exploration::EpsilonGreedy {
            start: 0.5,
            decay: 0.0,
            min: 0.0,
        };
        let q = [Some(0.2f32), None, Some(0.9), Some(0.9), None];
        // u = 0.0 < ε: explore, k = below(3) from 0xC000_0000 = 2 -> third valid action, 3.
        let mut r = Replay(&[0, 0xC000_0000]);
        assert_eq!(select(&eg, 0.5, &q, &mut r), Some(3));
        // u ≈ 1 ≥ ε: exploit; actions 2 and 3 tie, k = below(2) from 0 -> 2.
        let mut r = Replay(&[u32::MAX, 0]);
        assert_eq!(select(&eg, 0.5, &q, &mut r), Some(2));
        // A unique maximum draws nothing after u.
        let q = [Some(0.2f32), Some(0.3), None];
        let mut r = Replay(&[u32::MAX]);
        assert_eq!(select(&eg, 0.5, &q, &mut r), Some(1));
        assert_eq!(select::<f32, _>(&eg, 0.5, &[None, None], &mut r), None);
    }

    #[test]
    fn epsilon_zero_never_explores() {
        // u = 0 is a possible draw; with ε = 0 it must still exploit (u < ε, not u ≤ ε).
        let eg = Exploration::EpsilonGreedy {
            start: 0.0,
            decay: 0.0,
            min: 0.0,
        };
        let q = [Some(0.2f32), Some(0.9)];
        let mut r = Replay(&[0, 0]);
        assert_eq!(select(&eg, 0.0, &q, &mut r), Some(1));
    }

    #[test]
    fn greedy_probability_is_one_minus_epsilon_plus_share() {
        // §6.3: the greedy action has probability 1 − ε + ε/|V|.
        let eg = Exploration::EpsilonGreedy {
            start: 0.4,
            decay: 0.0,
            min: 0.0,
        };
        let q = [Some(0.1f32), Some(0.8), Some(0.3), Some(0.2)];
        let mut rng = Pcg32::seed_from_u64(7);
        let n = 200_000;
        let hits = (0..n)
            .filter(|_| select(&eg, 0.4, &q, &mut rng) == Some(1))
            .count();
        let p = hits as f64 / n as f64;
        assert!((p - (1.0 - 0.4 + 0.1)).abs() < 0.005, "p = {p}");
    }

    #[test]
    fn softmax_follows_eq_8() {
        let q = [Some(0.0f32), Some(1.0), None];
        let mut rng = Pcg32::seed_from_u64(3);
        let n = 100_000;
        let ones = (0..n)
            .filter(|_| softmax(&q, 0.5, &mut rng) == Some(1))
            .count();
        let expected = 1.0 / (1.0 + (-2.0f64).exp()); // e^(1/τ) / (e^0 + e^(1/τ)), τ = 0.5
        assert!((ones as f64 / n as f64 - expected).abs() < 0.01);
        // Large Q differences do not overflow thanks to the max shift.
        let q = [Some(0.0f32), Some(1.0)];
        assert_eq!(softmax(&q, 1e-6, &mut rng), Some(1));
        // The same with the best action first: an unshifted weight would overflow to infinity
        // and leave the choice to rounding.
        let q = [Some(1.0f32), Some(0.0)];
        assert_eq!(softmax(&q, 1e-6, &mut rng), Some(0));
        // An action whose weight underflows to 0 is never taken, even by the draw u = 0.
        let q = [Some(0.0f32), Some(1.0)];
        assert_eq!(softmax(&q, 1e-6, &mut Replay(&[0])), Some(1));
    }

    #[test]
    fn a_restored_epsilon_is_clamped_into_the_unit_interval() {
        let mut e = EpsilonSchedule::new(&Exploration::Greedy);
        e.set(0.3);
        assert_eq!(e.value(), 0.3);
        e.set(2.0);
        assert_eq!(e.value(), 1.0);
        e.set(-1.0);
        assert_eq!(e.value(), 0.0);
        e.set(0.3);
        e.set(f32::NAN);
        assert_eq!(e.value(), 0.0);
    }

    #[test]
    fn epsilon_schedule_decays_linearly_to_its_floor() {
        let mut e = EpsilonSchedule::new(&Exploration::EpsilonGreedy {
            start: 0.5,
            decay: 0.0005,
            min: 0.005,
        });
        for _ in 0..500 {
            e.decay();
        }
        assert!((e.value() - 0.25).abs() < 1e-4);
        for _ in 0..1000 {
            e.decay();
        }
        assert_eq!(e.value(), 0.005);
        assert_eq!(EpsilonSchedule::new(&Exploration::Greedy).value(), 0.0);
    }
}
