//! Value estimation: the TD rules of TD-FALCON and the Q readout (§6.2 and §6.4).
//!
//! Given the cached prediction Q = Q(s, a), the reward r and the next-state value M, the rules
//! compute the new estimate Q_new that TD-FALCON then learns as the reward vector
//! (Q_new, 1 − Q_new):
//!
//! | rule | Q_new |
//! |---|---|
//! | Q-learning, SARSA (threshold) | clip_\[0,1\](Q + α·TD), Eqs. (9)-(11), (17) |
//! | bounded Q-learning, bounded SARSA | Q + α·TD·(1 − Q), Eqs. (12)-(13), (18) |
//!
//! with TD = r + γ·M − Q. Q-learning and SARSA differ only in M, which the agent computes
//! (max over the valid next actions, or the value of the next action the policy takes).
//!
//! The bounded rule keeps Q in `[0, 1]` only when α(1 + γ) ≤ 1 (§6.4 gives the
//! counterexample α = γ = 1); as a safety net its result is clamped, and [`TdUpdate::clamped`]
//! says when the clamp acted, so that the agent can count the events.
//!
//! ```
//! use falcon_core::{td, TdRule};
//! // The worked example of §6.4: Q = 0.5, r = 0.2, γ = 0.1, M = 0.6, α = 0.5.
//! let threshold = td::update(TdRule::QLearning, 0.5f32, 0.2, 0.6, 0.5, 0.1);
//! let bounded = td::update(TdRule::BoundedQLearning, 0.5f32, 0.2, 0.6, 0.5, 0.1);
//! assert!((threshold.q_new - 0.38).abs() < 1e-6);
//! assert!((bounded.q_new - 0.44).abs() < 1e-6);
//! ```

use crate::params::{QReadout, TdRule};
use crate::scalar::Scalar;

/// The result of one TD update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TdUpdate<S> {
    /// The new estimate Q_new in `[0, 1]`.
    pub q_new: S,
    /// The TD error r + γM − Q.
    pub td_error: S,
    /// Whether the bounded rule's safety clamp changed the value.
    pub clamped: bool,
}

/// One TD update of `q` with reward `r`, next-state value `next`, learning rate `alpha` and
/// discount `discount`.
///
/// The scalar must represent negative values: the TD error lies in `[-1, 2]`.
pub fn update<S: Scalar>(rule: TdRule, q: S, r: S, next: S, alpha: S, discount: S) -> TdUpdate<S> {
    let td_error = r.sat_add(discount.sat_mul(next)).sat_sub(q);
    let step = alpha.sat_mul(td_error);
    if rule.is_bounded() {
        let raw = q.sat_add(step.sat_mul(S::ONE.sat_sub(q)));
        let q_new = raw.clamp01();
        TdUpdate {
            q_new,
            td_error,
            clamped: q_new != raw,
        }
    } else {
        TdUpdate {
            q_new: q.sat_add(step).clamp01(),
            td_error,
            clamped: false,
        }
    }
}

/// The Q value read from a reward template (§6.2): `None` means the uncommitted node won,
/// which reads as `initial_q` (Q_0).
pub fn readout<S: Scalar>(rule: QReadout, template: Option<&[S; 2]>, initial_q: S) -> S {
    let Some(&[w1, w2]) = template else {
        return initial_q;
    };
    match rule {
        QReadout::FirstComponent => w1,
        QReadout::Ratio => {
            let total = w1.sat_add(w2);
            if total == S::ZERO {
                initial_q
            } else {
                w1.sat_div(total).clamp01()
            }
        }
        QReadout::Centroid => {
            let two = S::ONE.sat_add(S::ONE);
            w1.sat_add(S::ONE.sat_sub(w2)).sat_div(two).clamp01()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-6
    }

    #[test]
    fn worked_example_of_spec_6_4() {
        for rule in [TdRule::QLearning, TdRule::Sarsa] {
            let u = update(rule, 0.5f32, 0.2, 0.6, 0.5, 0.1);
            assert!(close(u.td_error, -0.24) && close(u.q_new, 0.38), "{u:?}");
        }
        for rule in [TdRule::BoundedQLearning, TdRule::BoundedSarsa] {
            let u = update(rule, 0.5f32, 0.2, 0.6, 0.5, 0.1);
            assert!(close(u.q_new, 0.44) && !u.clamped, "{u:?}");
        }
    }

    #[test]
    fn threshold_rule_clips_and_bounded_rule_counts_its_clamp() {
        // Eq. (11): Q + α·TD above 1 is set to 1 (not a clamp event).
        let u = update(TdRule::QLearning, 0.9f32, 1.0, 1.0, 1.0, 1.0);
        assert_eq!((u.q_new, u.clamped), (1.0, false));
        // The counterexample of §6.4: α = γ = 1, r = M = 1, Q = 0 gives 2 before the clamp.
        let u = update(TdRule::BoundedQLearning, 0.0f32, 1.0, 1.0, 1.0, 1.0);
        assert_eq!((u.q_new, u.clamped), (1.0, true));
        // Lower bound: r = M = 0 keeps Q(1 − α(1 − Q)) ≥ 0.
        let u = update(TdRule::BoundedSarsa, 0.3f32, 0.0, 0.0, 1.0, 0.9);
        assert!(close(u.q_new, 0.3 * (1.0 - 0.7)) && !u.clamped);
    }

    /// What the fixed-point bounded rule does near 0, where its products round to whole units
    /// Δ = 2⁻¹⁶ (`docs/fixed-point.md`). Exact arithmetic would let these values sink forever,
    /// a mine's value (r = 0, M = 0) faster than a move that bootstraps from it (M = its value);
    /// `I16F16` stops them where the step rounds to zero, and the order the minefield's
    /// fixed-point agent avoids mines by comes from where: a move onto a mine stands at 1Δ and a
    /// move that bootstraps from 1Δ at 2Δ, one unit above its source, because the chain rounds
    /// the halving α·TD = −Δ/2 up to 0. An update computed exactly and rounded once would put
    /// it at 1Δ (the exact value is 1.45Δ), tied with the mine, and BQ-FALCON's fixed-point
    /// success on the minefield fell from 96% to 49% when that was tried. A value that
    /// bootstraps from itself stops at 14Δ: the corridor's values stand still there.
    #[cfg(feature = "fixed")]
    #[test]
    fn fixed_point_values_stop_sinking_in_a_ladder_near_zero() {
        use fixed::types::I16F16;
        let (alpha, discount) = (I16F16::from_f32(0.5), I16F16::from_f32(0.9));
        let bq = |q: i32, r: i32, m: i32| {
            let (q, r, m) = (
                I16F16::from_bits(q),
                I16F16::from_bits(r),
                I16F16::from_bits(m),
            );
            update(TdRule::BoundedQLearning, q, r, m, alpha, discount)
                .q_new
                .to_bits()
        };
        // Repeats an update until it stops changing the value, from 0.5.
        let settle = |m: &dyn Fn(i32) -> i32| {
            let mut q = 1 << 15;
            for _ in 0..10_000 {
                let next = bq(q, 0, m(q));
                if next == q {
                    return q;
                }
                q = next;
            }
            panic!("no fixed point");
        };
        // A move onto a mine: halved (rounded up) down to 1Δ, and no further.
        assert_eq!(settle(&|_| 0), 1);
        // A move that bootstraps from a value kΔ stops one unit above it for k ≤ 4, level with
        // it from 5 to 14, below it from 15 on.
        for (k, stop) in [
            (1, 2),
            (2, 3),
            (3, 4),
            (4, 5),
            (5, 5),
            (14, 14),
            (15, 14),
            (20, 19),
        ] {
            assert_eq!(settle(&|_| k), stop, "M = {k}Δ");
        }
        // A value that bootstraps from itself stops at 14Δ.
        assert_eq!(settle(&|q| q), 14);
        // f32 stops the same way, at 14 units of its smallest subnormal.
        let mut q = 0.5f32;
        for _ in 0..4000 {
            q = update(TdRule::BoundedQLearning, q, 0.0, q, 0.5, 0.9).q_new;
        }
        assert_eq!(q, 14.0 * f32::from_bits(1));
    }

    #[test]
    fn readouts() {
        let w = [0.2f32, 0.3];
        assert_eq!(readout(QReadout::FirstComponent, Some(&w), 0.5), 0.2);
        assert!(close(readout(QReadout::Ratio, Some(&w), 0.5), 0.4));
        assert!(close(readout(QReadout::Centroid, Some(&w), 0.5), 0.45));
        // A node committed once with β = 1 holds (Q, 1 − Q): all readouts agree.
        let once = [0.7f32, 0.3];
        for r in [
            QReadout::FirstComponent,
            QReadout::Ratio,
            QReadout::Centroid,
        ] {
            assert!(close(readout(r, Some(&once), 0.5), 0.7));
            assert_eq!(readout::<f32>(r, None, 0.5), 0.5);
        }
    }
}
