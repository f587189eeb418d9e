//! The optimum of a discrete task, from its transition model: value iteration and backward
//! induction in `f64` over fixed-size arrays, `no_std` and allocation-free. It tells a learner's
//! result apart from the task's ceiling: what the best possible policy achieves.
//!
//! # The model
//!
//! A [`Model<S, A>`](Model) is Gymnasium's `P` table of a task with `S` discrete states and `A`
//! actions: for every state `s < S` and action `a < A` the listed [`Outcome`]s
//! `(probability, next, reward, terminated)`, in Gymnasium's order, at most [`MAX_OUTCOMES`];
//! plus the start state and which states are goals. A terminated outcome ends the episode (no
//! value follows it); an episode is a **success** when it ends with a terminated outcome into a
//! goal state. [`crate::cliff_walking::CliffWalking`] and [`crate::frozen_lake::FrozenLake`]
//! implement it; so can a task of one's own.
//!
//! # What is computed
//!
//! [`solve`]`(model, objective, horizon, tolerance)` returns the optimal value of every state and
//! a greedy policy ([`Solution`]):
//!
//! - [`Objective::Return`]` { gamma }`: the expected return of the task's own rewards,
//!   `V(s) = max_a Σ p · (r + γ · V(next))`, with `V(next)` taken as 0 after a terminated
//!   outcome. `gamma = 1` is Gymnasium's (undiscounted) return.
//! - [`Objective::Success`]: the largest probability of a success: the same update with `γ = 1`
//!   and the reward replaced by 1 for a terminated outcome into a goal, 0 otherwise.
//!
//! The `horizon` is the episode's step limit:
//!
//! - `Some(h)`: **backward induction**. `V₀ = 0` and `V_k` is the update applied to `V_{k−1}`,
//!   for `k = 1..=h`; `V_h(s)` is the optimum over all policies (which may depend on the steps
//!   left) of an episode from `s` cut after `h` steps, as Gymnasium's `TimeLimit` cuts it. The
//!   policy is the greedy one with `h` steps to go.
//! - `None`: **value iteration** from `V = 0`, the same update until the largest change of a
//!   sweep is below `tolerance`, at most [`MAX_SWEEPS`] sweeps ([`Solution::converged`] says
//!   whether it got there). Every sweep updates all states from the previous sweep's values
//!   (Jacobi order), so sweep `k` of value iteration is `V_k` of backward induction.
//!
//! Ties between actions go to the lowest index. [`optimum`] gives the two numbers a runner
//! reports beside a learner's: the optimal success probability and expected return from the
//! start state.
//!
//! ```
//! use falcon_tasks::frozen_lake::FrozenLake;
//! use falcon_tasks::optimal::{self, Objective};
//!
//! let lake = FrozenLake::new_4x4(0);
//! let within_limit = optimal::solve(&lake, Objective::Success, Some(100), optimal::TOLERANCE);
//! let unlimited = optimal::solve(&lake, Objective::Success, None, optimal::TOLERANCE);
//! assert!(unlimited.converged);
//! assert!((within_limit.values[0] - 0.7442).abs() < 1e-4); // Gymnasium's "optimum = 0.74"
//! assert!((unlimited.values[0] - 14.0 / 17.0).abs() < 1e-9); // 0.8235 with no step limit
//! ```

/// The most outcomes a state and action may list (FrozenLake's three slips).
pub const MAX_OUTCOMES: usize = 3;

/// The most sweeps of value iteration ([`solve`] with no horizon).
pub const MAX_SWEEPS: u32 = 1_000_000;

/// The tolerance [`optimum`] uses: value iteration stops when no value changes by `1e-12` or
/// more in a sweep.
pub const TOLERANCE: f64 = 1e-12;

/// One listed outcome of a state and action: an entry of Gymnasium's `P[s][a]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outcome {
    /// Its probability.
    pub probability: f64,
    /// The next state.
    pub next: usize,
    /// The task's reward (Gymnasium's).
    pub reward: f64,
    /// Whether it ends the episode.
    pub terminated: bool,
}

/// The outcomes of a state and action, in Gymnasium's order: at most [`MAX_OUTCOMES`], stored
/// inline. An outcome may be listed twice (FrozenLake's slips into a wall), as Gymnasium lists
/// it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outcomes {
    list: [Outcome; MAX_OUTCOMES],
    /// `≤ MAX_OUTCOMES`, by every constructor.
    len: usize,
}

impl Outcomes {
    /// No outcome: what a model gives for a state or action outside it.
    pub const NONE: Self = Self {
        list: [Outcome {
            probability: 0.0,
            next: 0,
            reward: 0.0,
            terminated: false,
        }; MAX_OUTCOMES],
        len: 0,
    };

    /// The outcomes `list`, `N ≤ MAX_OUTCOMES` (checked when it compiles).
    ///
    /// ```
    /// use falcon_tasks::optimal::{Outcome, Outcomes};
    ///
    /// let stay = Outcome { probability: 1.0, next: 3, reward: -1.0, terminated: false };
    /// assert_eq!(Outcomes::new([stay]).as_slice(), &[stay]);
    /// ```
    pub fn new<const N: usize>(list: [Outcome; N]) -> Self {
        const { assert!(N <= MAX_OUTCOMES, "at most MAX_OUTCOMES outcomes") };
        let mut outcomes = Self::NONE;
        for (slot, outcome) in outcomes.list.iter_mut().zip(list) {
            *slot = outcome;
        }
        outcomes.len = N;
        outcomes
    }

    /// The outcomes, in order.
    pub fn as_slice(&self) -> &[Outcome] {
        &self.list[..self.len.min(MAX_OUTCOMES)]
    }

    /// The number of outcomes.
    pub fn len(&self) -> usize {
        self.as_slice().len()
    }

    /// Whether there is none (a state or action outside the model).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A discrete task's transition model, Gymnasium's `P` with `S` states and `A` actions (module
/// docs).
pub trait Model<const S: usize, const A: usize> {
    /// The start state of every episode.
    fn start(&self) -> usize;

    /// The outcomes of `action` in `state` (Gymnasium's `P[state][action]`); [`Outcomes::NONE`]
    /// for `state ≥ S` or `action ≥ A`.
    fn transitions(&self, state: usize, action: usize) -> Outcomes;

    /// Whether `state` is a goal: a terminated outcome into it is a success.
    fn is_goal(&self, state: usize) -> bool;
}

/// What [`solve`] maximizes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Objective {
    /// The expected return of the task's rewards, discounted by `gamma` (1: Gymnasium's return).
    Return {
        /// The discount, in `[0, 1]`.
        gamma: f64,
    },
    /// The probability that the episode ends in a goal.
    Success,
}

/// The optimal values and a greedy policy, from [`solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution<const S: usize> {
    /// The optimal value of each state.
    pub values: [f64; S],
    /// A greedy action of each state (with a horizon: with all of it to go); the lowest of tied
    /// actions.
    pub policy: [usize; S],
    /// The sweeps made.
    pub sweeps: u32,
    /// With a horizon, always; without one, whether the last sweep changed no value by
    /// `tolerance` or more.
    pub converged: bool,
}

/// The optimal values of `model` for `objective` in episodes cut after `horizon` steps (`None`:
/// never cut). See the module docs.
pub fn solve<M, const S: usize, const A: usize>(
    model: &M,
    objective: Objective,
    horizon: Option<u32>,
    tolerance: f64,
) -> Solution<S>
where
    M: Model<S, A> + ?Sized,
{
    let (gamma, success) = match objective {
        Objective::Return { gamma } => (gamma, false),
        Objective::Success => (1.0, true),
    };
    let mut solution = Solution {
        values: [0.0; S],
        policy: [0; S],
        sweeps: 0,
        converged: horizon.is_some(),
    };
    while solution.sweeps < horizon.unwrap_or(MAX_SWEEPS) {
        let before = solution.values;
        let mut change = 0.0f64;
        for (s, (value, action)) in solution
            .values
            .iter_mut()
            .zip(&mut solution.policy)
            .enumerate()
        {
            let mut best = None;
            for a in 0..A {
                let q: f64 = model
                    .transitions(s, a)
                    .as_slice()
                    .iter()
                    .map(|o| {
                        let reward = match success {
                            false => o.reward,
                            true if o.terminated && model.is_goal(o.next) => 1.0,
                            true => 0.0,
                        };
                        let after = match o.terminated {
                            true => 0.0,
                            false => before.get(o.next).copied().unwrap_or(0.0),
                        };
                        o.probability * (reward + gamma * after)
                    })
                    .sum();
                if best.is_none_or(|(b, _)| q > b) {
                    best = Some((q, a));
                }
            }
            let (q, a) = best.unwrap_or((0.0, 0));
            change = change.max((q - *value).abs());
            (*value, *action) = (q, a);
        }
        solution.sweeps += 1;
        if horizon.is_none() && change < tolerance {
            solution.converged = true;
            break;
        }
    }
    solution
}

/// The probability that the stationary `policy` (an action per state) ends an episode of
/// `model` in a goal within `horizon` steps from the start state: backward induction,
/// `V_{k+1}(s) = Σ p · (1 if the outcome is a terminal goal, 0 if terminal, else V_k(next))`.
/// It rates a policy found for another objective (a discounted return, say) by the task's
/// success within its step limit. An action outside the model (`≥ A`) has no outcomes, so a
/// state whose action is one never leads to the goal.
///
/// ```
/// use falcon_tasks::frozen_lake::FrozenLake4;
/// use falcon_tasks::optimal::{Objective, policy_success, solve};
///
/// let lake = FrozenLake4::new_4x4(0);
/// // The policy that maximizes the return discounted by 0.9 succeeds less often within 100
/// // steps than the best policy does (0.744).
/// let greedy = solve(&lake, Objective::Return { gamma: 0.9 }, None, 1e-12).policy;
/// let p = policy_success(&lake, &greedy, 100);
/// assert!((p - 0.730).abs() < 1e-3, "{p}");
/// ```
pub fn policy_success<M, const S: usize, const A: usize>(
    model: &M,
    policy: &[usize; S],
    horizon: u32,
) -> f64
where
    M: Model<S, A> + ?Sized,
{
    let mut values = [0.0f64; S];
    for _ in 0..horizon {
        let before = values;
        for (s, value) in values.iter_mut().enumerate() {
            *value = model
                .transitions(s, policy[s])
                .as_slice()
                .iter()
                .map(|o| {
                    let after = match (o.terminated, model.is_goal(o.next)) {
                        (true, true) => 1.0,
                        (true, false) => 0.0,
                        (false, _) => before.get(o.next).copied().unwrap_or(0.0),
                    };
                    o.probability * after
                })
                .sum();
        }
    }
    values.get(model.start()).copied().unwrap_or(0.0)
}

/// The optimum from the start state of episodes cut after `horizon` steps: each of the two is
/// the best a policy can do for it (the two policies may differ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Optimum {
    /// The largest probability of a success.
    pub success: f64,
    /// The largest expected (undiscounted) return of the task's rewards.
    pub expected_return: f64,
}

/// The optimal success probability and expected return of `model` from its start state, in
/// episodes cut after `horizon` steps (`None`: never), with [`TOLERANCE`].
pub fn optimum<M, const S: usize, const A: usize>(model: &M, horizon: Option<u32>) -> Optimum
where
    M: Model<S, A> + ?Sized,
{
    let at_start = |objective| {
        let solution = solve(model, objective, horizon, TOLERANCE);
        solution
            .values
            .get(model.start())
            .copied()
            .unwrap_or(f64::NAN)
    };
    Optimum {
        success: at_start(Objective::Success),
        expected_return: at_start(Objective::Return { gamma: 1.0 }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of three states: from 0 and 1, action 1 moves right (reward −1), action 0 stays
    /// (reward 0); 1 → 2 terminates in the goal 2 with probability 1/2 and falls back to 0 with
    /// 1/2.
    struct Chain;

    impl Model<3, 2> for Chain {
        fn start(&self) -> usize {
            0
        }

        fn transitions(&self, state: usize, action: usize) -> Outcomes {
            let o = |probability, next, reward, terminated| Outcome {
                probability,
                next,
                reward,
                terminated,
            };
            match (state, action) {
                (0 | 1, 0) => Outcomes::new([o(1.0, state, 0.0, false)]),
                (0, 1) => Outcomes::new([o(1.0, 1, -1.0, false)]),
                (1, 1) => Outcomes::new([o(0.5, 2, -1.0, true), o(0.5, 0, -1.0, false)]),
                (2, _) => Outcomes::new([o(1.0, 2, 0.0, true)]),
                _ => Outcomes::NONE,
            }
        }

        fn is_goal(&self, state: usize) -> bool {
            state == 2
        }
    }

    /// A policy's success within a horizon, by hand on the chain: always right reaches the
    /// goal at step 2 with 1/2, then every 2 steps with half of what is left; staying never does.
    #[test]
    fn policy_success_counts_the_goal_within_the_horizon() {
        let right = [1, 1, 0];
        assert_eq!(policy_success(&Chain, &right, 1), 0.0);
        assert_eq!(policy_success(&Chain, &right, 2), 0.5);
        assert_eq!(policy_success(&Chain, &right, 3), 0.5);
        assert_eq!(policy_success(&Chain, &right, 4), 0.75);
        assert_eq!(policy_success(&Chain, &[0, 0, 0], 50), 0.0);
        // An action out of range has no outcomes: from state 1 it ends nothing and reaches
        // nothing.
        assert_eq!(policy_success(&Chain, &[1, 2, 0], 50), 0.0);
        assert_eq!(policy_success(&Chain, &[7, 7, 7], 50), 0.0);
    }

    /// FrozenLake's discount: the policies that maximize the return discounted by the preset's
    /// 0.9 succeed less often within the step limits than the best (0.7442, 0.9132); 0.99 on
    /// 4 x 4 and 0.995 on 8 x 8 come within 0.05 of it (the `tasks` protocols use them).
    #[test]
    fn the_discount_decides_how_close_a_frozen_lake_policy_comes() {
        use crate::frozen_lake::{FrozenLake4, FrozenLake8};
        let four = FrozenLake4::new_4x4(0);
        let eight = FrozenLake8::new_8x8(0);
        let of4 = |gamma| {
            let policy = solve(&four, Objective::Return { gamma }, None, 1e-12).policy;
            policy_success(&four, &policy, 100)
        };
        let of8 = |gamma| {
            let policy = solve(&eight, Objective::Return { gamma }, None, 1e-12).policy;
            policy_success(&eight, &policy, 200)
        };
        let (g9, g99) = (of4(0.9), of4(0.99));
        assert!(
            (g9 - 0.730).abs() < 1e-3 && (g99 - 0.740).abs() < 1e-3,
            "{g9} {g99}"
        );
        let (g9, g995) = (of8(0.9), of8(0.995));
        assert!(
            (g9 - 0.739).abs() < 1e-3 && (g995 - 0.894).abs() < 1e-3,
            "{g9} {g995}"
        );
        // The success-maximizing policy of the horizon is the optimum itself.
        let best = solve(&four, Objective::Success, Some(100), 0.0);
        assert!((best.values[0] - four.optimum().success).abs() < 1e-12);
    }

    #[test]
    fn backward_induction_counts_the_steps_left() {
        // Two steps from 0 reach the goal with 1/2; each further pair of steps adds a chance.
        // (State 2 is the goal itself: Gymnasium-style, a step from it is a terminated step into
        // it, so its value is 1.)
        let s = solve(&Chain, Objective::Success, Some(2), TOLERANCE);
        assert_eq!(
            (s.values, s.sweeps, s.converged),
            ([0.5, 0.5, 1.0], 2, true)
        );
        // With two steps left, staying in 1 and moving then is as good as moving now: the tie
        // goes to the lower action.
        assert_eq!(s.policy, [1, 0, 0]);
        let s = solve(&Chain, Objective::Success, Some(1), TOLERANCE);
        assert_eq!((s.values, s.policy), ([0.0, 0.5, 1.0], [0, 1, 0]));
        let s = solve(&Chain, Objective::Success, Some(4), TOLERANCE);
        assert_eq!(s.values[0], 0.75);
        let s = solve(&Chain, Objective::Success, Some(0), TOLERANCE);
        assert_eq!((s.values, s.sweeps), ([0.0; 3], 0));
        // Unlimited, the goal is certain; staying put costs nothing but never succeeds.
        let s = solve(&Chain, Objective::Success, None, TOLERANCE);
        assert!(s.converged && (s.values[0] - 1.0).abs() < 1e-11, "{s:?}");
    }

    #[test]
    fn the_return_objective_uses_the_rewards_and_the_discount() {
        // Moving costs; staying is free: the best return is 0 (stay), whatever the horizon.
        let s = solve(&Chain, Objective::Return { gamma: 1.0 }, None, TOLERANCE);
        assert_eq!((s.values, s.policy), ([0.0; 3], [0, 0, 0]));
        // The values never change, so the first sweep converges; with tolerance 0 no sweep
        // changes "no value by 0 or more", and the iteration runs to its limit.
        assert_eq!((s.sweeps, s.converged), (1, true));
        let never = solve(&Chain, Objective::Return { gamma: 1.0 }, None, 0.0);
        assert_eq!((never.sweeps, never.converged), (MAX_SWEEPS, false));
        let o = optimum(&Chain, Some(10));
        assert_eq!(o.expected_return, 0.0);
        assert!((o.success - (1.0 - 0.5f64.powi(5))).abs() < 1e-15, "{o:?}");
    }

    #[test]
    fn outcomes_hold_what_they_were_given() {
        assert!(Outcomes::NONE.is_empty() && Outcomes::default().is_empty());
        let a = Outcome {
            probability: 0.25,
            next: 4,
            reward: 1.0,
            terminated: true,
        };
        let three = Outcomes::new([a, Outcome::default(), a]);
        assert_eq!(three.len(), 3);
        assert!(!three.is_empty());
        assert_eq!(three.as_slice(), &[a, Outcome::default(), a]);
        assert_eq!(Outcomes::new([]), Outcomes::NONE);
    }
}
