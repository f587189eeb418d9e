//! R-FALCON: the reactive FALCON that learns action policies directly (§5).
//!
//! Prediction presents the state with the motor field at N = (1, …, 1) and the feedback field at
//! (1, 0), with choice on the state channel only by default (γ = (1, 0, 0), §5 and §9
//! item 5). The winner's action template is read out, and the valid action with the largest
//! value is taken (Eq. 5; ties at random by default, by lowest index as in the authors' lab code
//! on request). If the uncommitted node wins, a uniformly random valid action is taken.
//!
//! Learning judges each move against the previous reward r_{t−1} (set by
//! [`RFalcon::begin_trial`], then the last reward):
//!
//! - **reward** (r_t > r_{t−1}): learn (S, one-hot(a), (1, 0)) and reinforce the learning node;
//! - **penalty** (otherwise): learn (S, 1 − one-hot(a), (r, 1 − r)), the *action reset*, and
//!   penalize the learning node.
//!
//! Every step ends with the confidence decay (§8). With `learn_on_terminal_only` only terminal
//! steps learn (the paper's reading of the delayed setting, §9).

use rand_core::Rng;

use crate::error::{Channel, Error, InputError};
use crate::field::{self, ActionSet, FieldValues, InputPolicy, Pattern};
use crate::network::{Choice, Falcon, LearnOutcome, Winner};
use crate::params::{Config, ReactiveParams};
use crate::policy;
use crate::scalar::Scalar;

/// Whether a learning step of R-FALCON was a reward or a penalty.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Feedback {
    /// r_t > r_{t−1}: the action was learned as the one to take.
    Reward,
    /// r_t ≤ r_{t−1}: the action was reset (learned as the one to avoid).
    Penalty,
    /// No learning on this step (`learn_on_terminal_only` and a non-terminal step).
    Skipped,
}

/// What one R-FALCON step learned.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ReactiveReport {
    /// The action of the step.
    pub action: usize,
    /// Reward or penalty.
    pub feedback: Feedback,
    /// What the learning presentation did (`None` when skipped).
    pub outcome: Option<LearnOutcome>,
}

/// The cached (S, a) of the step in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending<S, const STATE: usize> {
    state: [S; STATE],
    action: usize,
}

/// An R-FALCON agent.
///
/// ```
/// use falcon_core::{ActionSet, Feedback, Params, RFalcon};
/// use rand_core::SeedableRng;
///
/// let config = Params::immediate_reward().check().unwrap();
/// let mut agent = RFalcon::<f32, 2, 3, 16>::new(&config);
/// let mut rng = rand_pcg::Pcg32::seed_from_u64(1);
/// agent.begin_trial(0.2).unwrap();
/// let a = agent.act(&[0.3, 0.7], ActionSet::all(3), &mut rng).unwrap();
/// let report = agent.learn(0.5, false).unwrap(); // 0.5 > 0.2: a reward
/// assert_eq!(report.feedback, Feedback::Reward);
/// // The state is now coded with action `a`, which R-FALCON takes again.
/// assert_eq!(agent.act(&[0.3, 0.7], ActionSet::all(3), &mut rng).unwrap(), a);
/// ```
#[derive(Debug, Clone)]
pub struct RFalcon<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> {
    net: Falcon<S, STATE, ACTION, CAP>,
    gamma: [S; 3],
    options: ReactiveParams,
    input_policy: InputPolicy,
    previous_reward: S,
    pending: Option<Pending<S, STATE>>,
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    RFalcon<S, STATE, ACTION, CAP>
{
    /// An agent with an empty network.
    pub fn new(config: &Config) -> Self {
        let p = config.params();
        Self {
            net: Falcon::new(config),
            gamma: p.reactive.contribution.map(S::from_f32),
            options: p.reactive,
            input_policy: p.input_policy,
            previous_reward: S::ZERO,
            pending: None,
        }
    }

    /// The network.
    pub fn network(&self) -> &Falcon<S, STATE, ACTION, CAP> {
        &self.net
    }

    /// The previous reward r_{t−1} that the next learning step judges against.
    pub fn previous_reward(&self) -> f32 {
        self.previous_reward.to_f32()
    }

    /// Rebuilds an agent from its parts (for snapshots): the network and r_{t−1}, already
    /// validated. No step is in progress.
    #[cfg(feature = "snapshot")]
    pub(crate) fn from_parts(
        config: &Config,
        net: Falcon<S, STATE, ACTION, CAP>,
        previous_reward: S,
    ) -> Self {
        let mut agent = Self::new(config);
        agent.net = net;
        agent.previous_reward = previous_reward;
        agent
    }

    /// Writes the parameters the agent runs with into `p` (for snapshots): the network's,
    /// R-FALCON's options and the input policy.
    #[cfg(feature = "snapshot")]
    pub(crate) fn export_params(&self, p: &mut crate::params::Params) {
        self.net.export_params(p);
        p.reactive = self.options;
        p.input_policy = self.input_policy;
    }

    /// Starts a trial: `reward` is the reward value of the start position (the utility with
    /// immediate reward, 0 with delayed reward), the first r_{t−1}.
    pub fn begin_trial(&mut self, reward: f32) -> Result<(), Error> {
        let [r, _] = field::load_reward::<S>(reward, self.input_policy)?;
        self.previous_reward = r;
        self.pending = None;
        Ok(())
    }

    /// The winner of the state's competition (§5: the state with the motor field at all ones
    /// and the feedback field at (1, 0)) and its choice value, whose action template
    /// [`RFalcon::act`] reads; no side effect.
    pub fn winner(&self, state: &(impl FieldValues<STATE> + ?Sized)) -> Result<Choice<S>, Error> {
        let state = field::load::<S, STATE>(state.values(), Channel::State, self.input_policy)?;
        Ok(self.net.net.predict(&Self::query(state), &self.gamma, None))
    }

    /// The pattern R-FALCON predicts with for `state`.
    fn query(state: [S; STATE]) -> Pattern<S, STATE, ACTION> {
        Pattern {
            state,
            action: [S::ONE; ACTION],
            reward: [S::ONE, S::ZERO],
        }
    }

    /// Senses `state` and chooses an action among `valid` (§5, Eq. 5 and the fallback).
    pub fn act<R: Rng + ?Sized>(
        &mut self,
        state: &(impl FieldValues<STATE> + ?Sized),
        valid: ActionSet,
        rng: &mut R,
    ) -> Result<usize, Error> {
        let state = field::load::<S, STATE>(state.values(), Channel::State, self.input_policy)?;
        let valid = valid.check(ACTION)?;
        let choice = self.net.predict(&Self::query(state), &self.gamma);
        let template = match choice.winner {
            Winner::Committed(j) => self.net.categories().get(j).map(|n| n.action),
            Winner::Uncommitted => None,
        };
        let action = match template {
            Some(t) => self.best_action(&t, valid, rng),
            None => valid.nth(policy::below(rng, valid.len())),
        }
        .ok_or(Error::Input(InputError::InvalidActionSet))?;
        self.pending = Some(Pending { state, action });
        Ok(action)
    }

    /// Learns the move chosen by the last [`RFalcon::act`], which earned `reward` in `[0, 1]`;
    /// `terminal` says whether the trial ended with it (target or mine).
    pub fn learn(&mut self, reward: f32, terminal: bool) -> Result<ReactiveReport, Error> {
        let pending = self.pending.ok_or(Error::NoPendingAction)?;
        let [r, _] = field::load_reward::<S>(reward, self.input_policy)?;
        let feedback = if self.options.learn_on_terminal_only && !terminal {
            Feedback::Skipped
        } else if r > self.previous_reward {
            Feedback::Reward
        } else {
            Feedback::Penalty
        };
        let one_hot = field::one_hot::<S, ACTION>(pending.action);
        let pattern = match feedback {
            Feedback::Reward => Some(Pattern {
                state: pending.state,
                action: one_hot,
                reward: [S::ONE, S::ZERO],
            }),
            Feedback::Penalty => Some(Pattern {
                state: pending.state,
                action: one_hot.map(|v| S::ONE.sat_sub(v)),
                reward: field::reward_vector(r),
            }),
            Feedback::Skipped => None,
        };
        let outcome = pattern.map(|p| self.net.learn(&p, &self.gamma));
        if let Some(index) = outcome.and_then(|o| o.index()) {
            match feedback {
                Feedback::Reward => self.net.reinforce(index),
                Feedback::Penalty => self.net.penalize(index),
                Feedback::Skipped => {}
            }
        }
        self.net.end_step();
        self.previous_reward = r;
        self.pending = None;
        Ok(ReactiveReport {
            action: pending.action,
            feedback,
            outcome,
        })
    }

    /// The valid action with the largest template value; ties at random or by lowest index.
    fn best_action<R: Rng + ?Sized>(
        &self,
        template: &[S; ACTION],
        valid: ActionSet,
        rng: &mut R,
    ) -> Option<usize> {
        let mut values = [None; ACTION];
        for a in valid.iter() {
            if let (Some(slot), Some(&v)) = (values.get_mut(a), template.get(a)) {
                *slot = Some(v);
            }
        }
        if self.options.random_ties {
            policy::greedy(&values, rng)
        } else {
            let best = values.iter().flatten().copied().reduce(S::max_of)?;
            values.iter().position(|v| *v == Some(best))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use rand_core::SeedableRng;
    use rand_pcg::Pcg32;

    type Agent = RFalcon<f32, 2, 3, 4>;

    #[test]
    fn penalty_resets_the_action() {
        let mut a = Agent::new(&Params::immediate_reward().check().unwrap());
        let mut rng = Pcg32::seed_from_u64(2);
        a.begin_trial(0.5).unwrap();
        let first = a.act(&[0.4, 0.6], ActionSet::all(3), &mut rng).unwrap();
        let report = a.learn(0.0, true).unwrap();
        assert_eq!(report.feedback, Feedback::Penalty);
        let node = &a.network().categories()[0];
        // The action template is the complement of the one-hot action: (1,1,1) with a 0 at `first`.
        for (i, &w) in node.action_template().iter().enumerate() {
            assert_eq!(w, if i == first { 0.0 } else { 1.0 });
        }
        assert_eq!(node.reward_template(), &[0.0, 1.0]);
        // Penalized once, then decayed once: 0.5 · 0.8 · 0.9995.
        assert!((node.confidence() - 0.5 * 0.8 * 0.9995).abs() < 1e-6);
        // The penalized action is never chosen again in that state.
        for _ in 0..50 {
            assert_ne!(
                a.act(&[0.4, 0.6], ActionSet::all(3), &mut rng).unwrap(),
                first
            );
        }
    }

    #[test]
    fn terminal_only_learning_skips_other_steps() {
        let mut p = Params::delayed_reward();
        p.reactive.learn_on_terminal_only = true;
        let mut a = Agent::new(&p.check().unwrap());
        let mut rng = Pcg32::seed_from_u64(2);
        a.begin_trial(0.0).unwrap();
        a.act(&[0.4, 0.6], ActionSet::all(3), &mut rng).unwrap();
        assert_eq!(a.learn(0.0, false).unwrap().feedback, Feedback::Skipped);
        assert!(a.network().is_empty());
        a.act(&[0.4, 0.6], ActionSet::all(3), &mut rng).unwrap();
        assert_eq!(a.learn(1.0, true).unwrap().feedback, Feedback::Reward);
        assert_eq!(a.network().len(), 1);
    }

    #[test]
    fn bad_inputs_change_nothing() {
        let mut a = Agent::new(&Params::delayed_reward().check().unwrap());
        let mut rng = Pcg32::seed_from_u64(2);
        assert_eq!(a.learn(0.5, false), Err(Error::NoPendingAction));
        assert!(a.begin_trial(f32::NAN).is_err());
        assert!(a.act(&[0.4, -0.1], ActionSet::all(3), &mut rng).is_err());
        a.act(&[0.4, 0.6], ActionSet::all(3), &mut rng).unwrap();
        assert!(a.learn(2.0, false).is_err());
        assert!(a.pending.is_some() && a.network().is_empty());
    }
}
