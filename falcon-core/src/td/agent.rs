//! The TD-FALCON agent (`docs/algorithm.md` §6): one sense-act-learn step at a time.
//!
//! 1. [`TdFalcon::act`] senses the state S, predicts Q(S, a) for every valid action by the
//!    value query (S with the one-hot action and the reward field at (1, 1), §6.2), chooses an
//!    action by the exploration policy (§6.3) and keeps S, a and Q(S, a);
//! 2. the caller performs the action and observes the reward and what came next;
//! 3. [`TdFalcon::learn`] computes the next-state value M, the new estimate Q_new by the TD rule
//!    (§6.4), and presents (S, a, (Q_new, 1 − Q_new)) for learning (§6.5); a resonating node is
//!    reinforced (§8); the step ends (confidence decay);
//! 4. [`TdFalcon::end_trial`] decays ε after each trial.
//!
//! What came next is a [`Next`]: the task went on (`Continue`), it was cut off by a step limit
//! (`Truncated`: not an MDP terminal state, so the target bootstraps from s' as usual), or it
//! ended in a terminal outcome: `Success` (the target; M = the success value, 1 by default) or
//! `Failure` (M = the failure value, 0).
//!
//! Q-learning takes M = max Q(s', a') over the valid next actions. SARSA takes M = Q(s', a') for
//! the a' the policy picks at s'; in the default on-policy mode that a' is kept and returned by
//! the next `act`.
//!
//! Every call validates its inputs before touching anything: an `Err` leaves the agent exactly as
//! it was.

use rand_core::Rng;

use super::rule::{self as td, TdUpdate};
use super::step_cache::StepCache;
use crate::error::{Channel, Error, InputError};
use crate::field::{self, ActionSet, FieldValues, InputPolicy, Pattern};
use crate::network::{Choice, Falcon, LearnOutcome, Winner};
use crate::params::{Config, Exploration, QReadout, SarsaMode, TdRule};
use crate::policy::{self, EpsilonSchedule};
use crate::scalar::Scalar;

/// What followed the action whose outcome [`TdFalcon::learn`] learns.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Next<'a> {
    /// The trial goes on in state `state`, where the actions `valid` are possible.
    Continue {
        /// The next state s'.
        state: &'a [f32],
        /// The actions valid in s'.
        valid: ActionSet,
    },
    /// The trial was cut off (step limit) in state `state`; the TD target still bootstraps.
    Truncated {
        /// The last state s'.
        state: &'a [f32],
        /// The actions valid in s'.
        valid: ActionSet,
    },
    /// A terminal success (the target): M = the success value.
    Success,
    /// A terminal failure (a mine): M = the failure value.
    Failure,
}

/// What one learning step did.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StepReport {
    /// The action that was learned.
    pub action: usize,
    /// Q(s, a) as predicted by `act`.
    pub q: f32,
    /// The new estimate presented for learning.
    pub q_new: f32,
    /// The TD error r + γM − Q.
    pub td_error: f32,
    /// Whether the bounded rule's safety clamp acted.
    pub clamped: bool,
    /// What the learning presentation did.
    pub outcome: LearnOutcome,
}

/// Counters of a TD-FALCON agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TdStats {
    /// Learning steps.
    pub steps: u32,
    /// Completed trials.
    pub trials: u32,
    /// Times the bounded rule's safety clamp acted (§6.4).
    pub clamps: u32,
}

/// The kept (S, a, Q(S, a)) of the step in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending<S: Scalar, const STATE: usize, const ACTION: usize> {
    /// S and the one-hot a; `learn` writes the reward field (Q_new, 1 − Q_new) in place.
    pattern: Pattern<S, STATE, ACTION>,
    action: usize,
    q: S,
    /// The winner of the value query for (state, action): the learning search's first candidate.
    winner: Option<Choice<S>>,
}

/// TD parameters converted to the scalar.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TdConsts<S> {
    rule: TdRule,
    readout: QReadout,
    sarsa: SarsaMode,
    immediate_reward_as_q: bool,
    learning_rate: S,
    discount: S,
    initial_q: S,
    success_value: S,
    failure_value: S,
}

/// A TD-FALCON agent (Q, BQ, S or BS by [`crate::TdParams::rule`]).
///
/// ```
/// use falcon_core::{ActionSet, Next, Params, TdFalcon};
/// use rand_core::SeedableRng;
///
/// let config = Params::delayed_reward().check().unwrap();
/// let mut agent = TdFalcon::<f32, 4, 3, 16>::new(&config);
/// let mut rng = rand_pcg::Pcg32::seed_from_u64(1);
/// let s = [0.2, 0.8, 1.0, 0.0];
/// let a = agent.act(&s, ActionSet::all(3), &mut rng).unwrap();
/// let report = agent.learn(1.0, Next::Success, &mut rng).unwrap();
/// // Q(s, a) was Q_0 = 0.5; the target step learns 0.5 + 0.5·(1 + 0.9·1 − 0.5)·(1 − 0.5) = 0.85.
/// assert_eq!(report.action, a);
/// assert!((report.q_new - 0.85).abs() < 1e-6);
/// agent.end_trial();
/// assert_eq!(agent.network().len(), 1);
/// ```
#[derive(Debug, Clone)]
pub struct TdFalcon<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> {
    falcon: Falcon<S, STATE, ACTION, CAP>,
    td: TdConsts<S>,
    exploration: Exploration,
    epsilon: EpsilonSchedule,
    input_policy: InputPolicy,
    pending: Option<Pending<S, STATE, ACTION>>,
    next_action: Option<usize>,
    stats: TdStats,
    cache: StepCache<S, STATE, ACTION, CAP>,
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    TdFalcon<S, STATE, ACTION, CAP>
{
    /// An agent with an empty network.
    #[inline(always)]
    pub fn new(config: &Config) -> Self {
        let p = config.params();
        let t = &p.td;
        Self {
            falcon: Falcon::new(config),
            td: TdConsts {
                rule: t.rule,
                readout: t.readout,
                sarsa: t.sarsa,
                immediate_reward_as_q: t.immediate_reward_as_q,
                learning_rate: S::from_f32(t.learning_rate),
                discount: S::from_f32(t.discount),
                initial_q: S::from_f32(t.initial_q),
                success_value: S::from_f32(t.success_value),
                failure_value: S::from_f32(t.failure_value),
            },
            exploration: p.exploration,
            epsilon: EpsilonSchedule::new(&p.exploration),
            input_policy: p.input_policy,
            pending: None,
            next_action: None,
            stats: TdStats::default(),
            cache: StepCache::new(),
        }
    }

    /// The network.
    pub fn network(&self) -> &Falcon<S, STATE, ACTION, CAP> {
        &self.falcon
    }

    /// The current exploration rate ε (0 unless the policy is ε-greedy).
    pub fn epsilon(&self) -> f32 {
        self.epsilon.value()
    }

    /// Counters: steps, trials, clamp events.
    pub fn stats(&self) -> TdStats {
        self.stats
    }

    /// The SARSA action chosen for the next step, if any.
    pub fn next_action(&self) -> Option<usize> {
        self.next_action
    }

    /// Rebuilds an agent from its parts (for snapshots): the network, ε, the counters and the
    /// kept SARSA action. No step is in progress.
    #[cfg(feature = "snapshot")]
    pub(crate) fn from_parts(
        config: &Config,
        falcon: Falcon<S, STATE, ACTION, CAP>,
        epsilon: f32,
        stats: TdStats,
        next_action: Option<usize>,
    ) -> Self {
        let mut agent = Self::new(config);
        agent.falcon = falcon;
        agent.epsilon.set(epsilon);
        agent.stats = stats;
        debug_assert!(
            next_action.is_none_or(|a| a < ACTION),
            "validated by the reader"
        );
        agent.next_action = next_action;
        agent
    }

    /// Writes the parameters the agent runs with into `p` (for snapshots): the network's, the
    /// TD rule's, the exploration policy and the input policy. Scalars are converted back to
    /// `f32` (exact for `f32`; the rounded values for fixed point).
    #[cfg(feature = "snapshot")]
    pub(crate) fn export_params(&self, p: &mut crate::params::Params) {
        self.falcon.export_params(p);
        let t = &self.td;
        p.td = crate::params::TdParams {
            rule: t.rule,
            learning_rate: t.learning_rate.to_f32(),
            discount: t.discount.to_f32(),
            initial_q: t.initial_q.to_f32(),
            readout: t.readout,
            success_value: t.success_value.to_f32(),
            failure_value: t.failure_value.to_f32(),
            sarsa: t.sarsa,
            immediate_reward_as_q: t.immediate_reward_as_q,
        };
        p.exploration = self.exploration;
        p.input_policy = self.input_policy;
    }

    /// Q(state, a) for every action in `valid` (`None` for the others), as §6.2 predicts them.
    pub fn q_values(
        &self,
        state: &(impl FieldValues<STATE> + ?Sized),
        valid: ActionSet,
    ) -> Result<[Option<f32>; ACTION], Error> {
        let state = self.load_state(state.values())?;
        let valid = valid.check(ACTION)?;
        Ok(self
            .q_of(&self.choices(&state, valid))
            .map(|q| q.map(S::to_f32)))
    }

    /// The value query's winner and its choice value for every action in `valid` (`None` for
    /// the others), from which [`TdFalcon::q_values`] reads Q; no side effect.
    pub fn winners(
        &self,
        state: &(impl FieldValues<STATE> + ?Sized),
        valid: ActionSet,
    ) -> Result<[Option<Choice<S>>; ACTION], Error> {
        let state = self.load_state(state.values())?;
        Ok(self.choices(&state, valid.check(ACTION)?))
    }

    /// Senses `state`, chooses an action among `valid` by the exploration policy (or takes the
    /// SARSA action chosen at the previous step) and keeps (S, a, Q(S, a)) for
    /// [`TdFalcon::learn`].
    pub fn act<R: Rng + ?Sized>(
        &mut self,
        state: &(impl FieldValues<STATE> + ?Sized),
        valid: ActionSet,
        rng: &mut R,
    ) -> Result<usize, Error> {
        let state = self.load_state(state.values())?;
        let valid = valid.check(ACTION)?;
        let choices = self.query(&state, valid, false);
        let q = self.q_of(&choices);
        let action = match self.next_action.take().filter(|&a| valid.contains(a)) {
            Some(a) => a,
            None => self.choose(&q, rng)?,
        };
        let q_sa = q
            .get(action)
            .copied()
            .flatten()
            .unwrap_or(self.td.initial_q);
        self.pending = Some(Pending {
            pattern: Pattern {
                state,
                action: field::one_hot(action),
                reward: [S::ZERO; 2],
            },
            action,
            q: q_sa,
            winner: choices.get(action).copied().flatten(),
        });
        Ok(action)
    }

    /// The greedy action in `state` (exact ties at random), with no exploration and no side
    /// effect: for evaluating a trained network.
    pub fn act_greedy<R: Rng + ?Sized>(
        &self,
        state: &(impl FieldValues<STATE> + ?Sized),
        valid: ActionSet,
        rng: &mut R,
    ) -> Result<usize, Error> {
        let state = self.load_state(state.values())?;
        let q = self.q_of(&self.choices(&state, valid.check(ACTION)?));
        policy::greedy(&q, rng).ok_or(Error::Input(InputError::InvalidActionSet))
    }

    /// Learns the outcome of the action chosen by the last [`TdFalcon::act`]: reward `reward` in
    /// `[0, 1]` and what came next (§6.6).
    pub fn learn<R: Rng + ?Sized>(
        &mut self,
        reward: f32,
        next: Next<'_>,
        rng: &mut R,
    ) -> Result<StepReport, Error> {
        let (action, q) = match &self.pending {
            Some(p) => (p.action, p.q),
            None => return Err(Error::NoPendingAction),
        };
        let [r, _] = field::load_reward::<S>(reward, self.input_policy)?;
        let (m, next_state) = match next {
            Next::Success => (self.td.success_value, None),
            Next::Failure => (self.td.failure_value, None),
            Next::Continue { state, valid } | Next::Truncated { state, valid } => {
                let state = self.load_state(state)?;
                let valid = valid.check(ACTION)?;
                let continues = matches!(next, Next::Continue { .. });
                (self.next_value(&state, valid, continues, rng), Some(state))
            }
        };
        let update = if self.td.immediate_reward_as_q {
            TdUpdate {
                q_new: r,
                td_error: r.sat_sub(q),
                clamped: false,
            }
        } else {
            td::update(
                self.td.rule,
                q,
                r,
                m,
                self.td.learning_rate,
                self.td.discount,
            )
        };
        let outcome = self.learn_pending(update.q_new, next_state.is_some())?;
        if let LearnOutcome::Resonated { index } = outcome {
            self.falcon.reinforce(index);
        }
        self.falcon.end_step();
        self.pending = None;
        self.stats.steps = self.stats.steps.saturating_add(1);
        if update.clamped {
            self.stats.clamps = self.stats.clamps.saturating_add(1);
        }
        Ok(StepReport {
            action,
            q: q.to_f32(),
            q_new: update.q_new.to_f32(),
            td_error: update.td_error.to_f32(),
            clamped: update.clamped,
            outcome,
        })
    }

    /// Ends a trial: decays ε (§6.3) and forgets any pending SARSA action.
    pub fn end_trial(&mut self) {
        self.epsilon.decay();
        self.pending = None;
        self.next_action = None;
        self.stats.trials = self.stats.trials.saturating_add(1);
    }

    #[inline(always)]
    fn load_state(&self, state: &[f32]) -> Result<[S; STATE], InputError> {
        field::load(state, Channel::State, self.input_policy)
    }

    /// The value query's winner for every valid action at `state`, from the current state
    /// pass (or, with `next`, the other one), which is computed unless it holds `state`.
    fn query(
        &mut self,
        state: &[S; STATE],
        valid: ActionSet,
        next: bool,
    ) -> [Option<Choice<S>>; ACTION] {
        let net = &self.falcon.net;
        let (current, other) = self.cache.split(&mut self.falcon.pass);
        let pass = if next { other } else { current };
        if next || !pass.is_for(state) {
            pass.fill(net, state);
        }
        if let Some(query) = pass.query(net) {
            return query.finish(valid);
        }
        let gamma = net.params.contribution;
        net.predict_actions(state, valid, &gamma, pass.values_for(state))
    }

    /// Learns the pending pattern with the reward field (Q_new, 1 − Q_new) by the current pass,
    /// and moves on to the next state's pass if the trial `continues`.
    fn learn_pending(&mut self, q_new: S, continues: bool) -> Result<LearnOutcome, Error> {
        let pending = self.pending.as_mut().ok_or(Error::NoPendingAction)?;
        pending.pattern.reward = field::reward_vector(q_new);
        let gamma = self.falcon.net.params.contribution;
        let (current, other) = self.cache.split(&mut self.falcon.pass);
        let known = current.values_for(&pending.pattern.state);
        let outcome = self
            .falcon
            .net
            .learn(&pending.pattern, &gamma, known, pending.winner);
        current.invalidate();
        if continues {
            other.refresh(&self.falcon.net, outcome.changed_nodes(), true);
            self.cache.advance();
        }
        Ok(outcome)
    }

    /// The value query's winner for every valid action at `state`, without side effects.
    fn choices(&self, state: &[S; STATE], valid: ActionSet) -> [Option<Choice<S>>; ACTION] {
        let gamma = self.falcon.contribution();
        self.falcon.net.predict_actions(state, valid, &gamma, None)
    }

    /// The Q values read from the winners (§6.2, Eq. 7).
    fn q_of(&self, choices: &[Option<Choice<S>>; ACTION]) -> [Option<S>; ACTION] {
        choices.map(|choice| {
            choice.map(|c| {
                let template = match c.winner {
                    Winner::Committed(j) => self.falcon.categories().get(j).map(|n| &n.reward),
                    Winner::Uncommitted => None,
                };
                td::readout(self.td.readout, template, self.td.initial_q)
            })
        })
    }

    fn choose<R: Rng + ?Sized>(&self, q: &[Option<S>], rng: &mut R) -> Result<usize, Error> {
        policy::select(&self.exploration, self.epsilon.value(), q, rng)
            .ok_or(Error::Input(InputError::InvalidActionSet))
    }

    /// M at a non-terminal s': max Q (Q-learning) or Q(s', a') with a' from the policy (SARSA).
    /// In on-policy SARSA a' is kept for the next step unless the trial was cut off.
    fn next_value<R: Rng + ?Sized>(
        &mut self,
        state: &[S; STATE],
        valid: ActionSet,
        continues: bool,
        rng: &mut R,
    ) -> S {
        let choices = self.query(state, valid, true);
        let q = self.q_of(&choices);
        if !self.td.rule.is_sarsa() {
            return q
                .iter()
                .flatten()
                .copied()
                .reduce(S::max_of)
                .unwrap_or(S::ZERO);
        }
        let Some(a) = policy::select(&self.exploration, self.epsilon.value(), &q, rng) else {
            return S::ZERO;
        };
        if continues && self.td.sarsa == SarsaMode::OnPolicy {
            self.next_action = Some(a);
        }
        q.get(a).copied().flatten().unwrap_or(S::ZERO)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use rand_core::SeedableRng;
    use rand_pcg::Pcg32;

    type Agent = TdFalcon<f32, 4, 3, 8>;
    const S1: [f32; 4] = [0.2, 0.8, 1.0, 0.0];
    const S2: [f32; 4] = [0.9, 0.1, 0.0, 1.0];

    fn agent(rule: TdRule) -> Agent {
        let mut p = Params::delayed_reward();
        p.td.rule = rule;
        p.exploration = Exploration::Greedy;
        Agent::new(&p.check().unwrap())
    }

    #[test]
    fn uncommitted_network_predicts_q0() {
        let a = agent(TdRule::QLearning);
        assert_eq!(a.q_values(&S1, ActionSet::all(3)).unwrap(), [Some(0.5); 3]);
        let only_two = a.q_values(&S1, ActionSet::from_mask(0b100)).unwrap();
        assert_eq!(only_two, [None, None, Some(0.5)]);
    }

    #[test]
    fn learned_value_is_read_back() {
        let mut a = agent(TdRule::QLearning);
        let mut rng = Pcg32::seed_from_u64(5);
        let act = a.act(&S1, ActionSet::from_mask(0b010), &mut rng).unwrap();
        assert_eq!(act, 1);
        // Q-learning to a mine: Q_new = clip(0.5 + 0.5(0 + 0.9·0 − 0.5)) = 0.25.
        let r = a.learn(0.0, Next::Failure, &mut rng).unwrap();
        assert_eq!(r.outcome, LearnOutcome::Committed { index: 0 });
        assert!((r.q_new - 0.25).abs() < 1e-6);
        let q = a.q_values(&S1, ActionSet::all(3)).unwrap();
        assert!((q[1].unwrap() - 0.25).abs() < 1e-6);
        // The value query's winner for action 1 is the node just committed; the others are
        // not asked for.
        let w = a.winners(&S1, ActionSet::from_mask(0b010)).unwrap();
        assert!(w[0].is_none() && w[2].is_none());
        let w1 = w[1].expect("action 1 is valid");
        assert_eq!(w1.winner, Winner::Committed(0));
        assert!(w1.value > 0.0);
    }

    #[test]
    fn act_greedy_takes_the_best_valid_action_and_changes_nothing() {
        let mut a = agent(TdRule::QLearning);
        let mut rng = Pcg32::seed_from_u64(5);
        // Q(S1, 0) = 0.25 (a failure: 0.5 + 0.5(0 − 0.5)); Q(S1, 2) = 1 (a success:
        // 0.5 + 0.5(1 + 0.9 − 0.5), clipped).
        for (action, next) in [(0, Next::Failure), (2, Next::Success)] {
            a.act(&S1, ActionSet::from_mask(1 << action), &mut rng)
                .unwrap();
            a.learn(if action == 2 { 1.0 } else { 0.0 }, next, &mut rng)
                .unwrap();
        }
        let q = a.q_values(&S1, ActionSet::all(3)).unwrap();
        assert!(q[2] > q[0] && q[2] > q[1], "{q:?}");
        let before = a.clone();
        assert_eq!(a.act_greedy(&S1, ActionSet::all(3), &mut rng), Ok(2));
        assert_eq!(
            a.act_greedy(&S1, ActionSet::from_mask(0b010), &mut rng),
            Ok(1)
        );
        assert_eq!(
            a.act_greedy(&S1, ActionSet::from_mask(0b001), &mut rng),
            Ok(0)
        );
        assert!(
            a.act_greedy(&S1, ActionSet::from_mask(0), &mut rng)
                .is_err()
        );
        assert_eq!(a.network().categories(), before.network().categories());
        assert_eq!(a.pending, before.pending);
    }

    #[test]
    fn q_learning_bootstraps_from_the_best_valid_next_action() {
        let mut a = agent(TdRule::QLearning);
        let mut rng = Pcg32::seed_from_u64(5);
        a.act(&S1, ActionSet::all(3), &mut rng).unwrap();
        // M = max Q(S2, ·) = Q_0 = 0.5: Q_new = 0.5 + 0.5(0 + 0.9·0.5 − 0.5) = 0.475.
        let next = Next::Continue {
            state: &S2,
            valid: ActionSet::all(3),
        };
        let r = a.learn(0.0, next, &mut rng).unwrap();
        assert!((r.q_new - 0.475).abs() < 1e-6, "{r:?}");
        // A truncated step bootstraps the same way.
        a.act(&S2, ActionSet::all(3), &mut rng).unwrap();
        let trunc = Next::Truncated {
            state: &S1,
            valid: ActionSet::all(3),
        };
        let r = a.learn(0.0, trunc, &mut rng).unwrap();
        assert!(r.q_new > 0.0 && r.q_new < 0.5);
    }

    #[test]
    fn on_policy_sarsa_executes_the_action_it_bootstrapped_from() {
        let mut p = Params::delayed_reward();
        p.td.rule = TdRule::Sarsa;
        let mut a = Agent::new(&p.check().unwrap());
        let mut rng = Pcg32::seed_from_u64(11);
        for _ in 0..50 {
            a.act(&S1, ActionSet::all(3), &mut rng).unwrap();
            let next = Next::Continue {
                state: &S2,
                valid: ActionSet::all(3),
            };
            a.learn(0.3, next, &mut rng).unwrap();
            let kept = a.next_action.expect("SARSA keeps a'");
            assert_eq!(a.next_action(), Some(kept));
            assert_eq!(a.act(&S2, ActionSet::all(3), &mut rng).unwrap(), kept);
            a.learn(0.0, Next::Failure, &mut rng).unwrap();
            a.end_trial();
        }
    }

    /// Bounded SARSA at the end of a trial (§6.4): a truncated step bootstraps from Q(s', a')
    /// for the a' it draws but keeps no a' (the trial is over); a success uses M = 1 and keeps
    /// none either; the bounded term is (1 − Q(s, a)).
    #[test]
    fn bounded_sarsa_at_the_end_of_a_trial() {
        let mut a = agent(TdRule::BoundedSarsa);
        let mut rng = Pcg32::seed_from_u64(7);
        a.act(&S1, ActionSet::all(3), &mut rng).unwrap();
        let trunc = Next::Truncated {
            state: &S2,
            valid: ActionSet::all(3),
        };
        let r = a.learn(0.2, trunc, &mut rng).unwrap();
        // Q = M = Q_0 = 0.5: 0.5 + 0.5·(0.2 + 0.9·0.5 − 0.5)·(1 − 0.5) = 0.5375.
        assert!((r.q_new - 0.5375).abs() < 1e-6, "{r:?}");
        assert_eq!(a.next_action(), None);
        a.end_trial();
        a.act(&S2, ActionSet::all(3), &mut rng).unwrap();
        let r = a.learn(1.0, Next::Success, &mut rng).unwrap();
        let want = r.q + 0.5 * (1.0 + 0.9 - r.q) * (1.0 - r.q);
        assert!((r.q_new - want).abs() < 1e-6, "{r:?}");
        assert_eq!(a.next_action(), None);
    }

    /// The value query the agent keeps across steps (updated for the changed node only) is
    /// the one a fresh query computes, on a full network whose capacity policy rewrites nodes,
    /// for the default contribution vector (the value-query pass's common case) and for
    /// vectors with γ_3 > 0 or γ_2 = 0 (its general case).
    #[test]
    fn kept_value_query_equals_a_fresh_one() {
        for contribution in [[0.5, 0.5, 0.0], [0.4, 0.3, 0.3], [1.0, 0.0, 0.0]] {
            kept_value_query_equals_a_fresh_one_with(contribution);
        }
    }

    fn kept_value_query_equals_a_fresh_one_with(contribution: [f32; 3]) {
        let mut p = Params::delayed_reward();
        p.vigilance = [0.9, 0.2, 0.5];
        p.contribution = contribution;
        let mut a = TdFalcon::<f32, 4, 3, 6>::new(&p.check().unwrap());
        let mut rng = Pcg32::seed_from_u64(3);
        let mut seed = 17u32;
        let mut next = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / 16_777_216.0
        };
        let (mut kept, mut rewritten) = (0, 0);
        let mut s = [0.5, 0.5, 1.0, 0.0];
        for step in 0..3000 {
            a.act(&s, ActionSet::all(3), &mut rng).unwrap();
            let x = next();
            let s2 = [x, 1.0 - x, (step % 2) as f32, ((step + 1) % 2) as f32];
            let r = a.learn(
                next(),
                Next::Continue {
                    state: &s2,
                    valid: ActionSet::all(3),
                },
                &mut rng,
            );
            if matches!(
                r.unwrap().outcome,
                LearnOutcome::Evicted { .. } | LearnOutcome::Merged { .. }
            ) {
                rewritten += 1;
            }
            let gamma = a.network().contribution();
            let fresh = a
                .network()
                .net
                .predict_actions(&s2, ActionSet::all(3), &gamma, None);
            let (current, _) = a.cache.split(&mut a.falcon.pass);
            if let Some(q) = current.kept_query().filter(|_| current.is_for(&s2)) {
                kept += 1;
                assert_eq!(
                    q.finish(ActionSet::all(3)),
                    fresh,
                    "step {step}, γ {contribution:?}"
                );
            }
            s = s2;
        }
        assert!(
            kept > 2900 && rewritten > 100,
            "{kept} kept, {rewritten} rewritten, γ {contribution:?}"
        );
    }

    #[test]
    fn bad_inputs_change_nothing() {
        let mut a = agent(TdRule::BoundedQLearning);
        let mut rng = Pcg32::seed_from_u64(1);
        assert_eq!(
            a.learn(0.5, Next::Success, &mut rng),
            Err(Error::NoPendingAction)
        );
        let bad = [0.2, f32::NAN, 1.0, 0.0];
        assert!(a.act(&bad, ActionSet::all(3), &mut rng).is_err());
        assert!(a.act(&S1, ActionSet::from_mask(0), &mut rng).is_err());
        assert!(a.act(&S1, ActionSet::from_mask(0b1000), &mut rng).is_err());
        assert!(a.act(&S1[..3], ActionSet::all(3), &mut rng).is_err());
        assert!(a.pending.is_none());
        a.act(&S1, ActionSet::all(3), &mut rng).unwrap();
        let before = a.clone();
        assert!(a.learn(1.5, Next::Success, &mut rng).is_err());
        assert!(a.learn(f32::INFINITY, Next::Success, &mut rng).is_err());
        let next = Next::Continue {
            state: &bad,
            valid: ActionSet::all(3),
        };
        assert!(a.learn(0.5, next, &mut rng).is_err());
        assert_eq!(a.pending, before.pending);
        assert_eq!(a.network().categories(), before.network().categories());
        assert_eq!(a.stats(), before.stats());
    }
}
