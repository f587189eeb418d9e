//! The FALCON agents on any task: one wrapper per kind, a TD-FALCON and an R-FALCON one, at any
//! shape, number type and capacity. `run` trains them (through [`Learner`]), `eval` plays them
//! greedily and `inspect` reads their nodes (through [`FalconAgent`]).
//!
//! [`new`] builds a fresh agent of an [`AgentSpec`] for a task, [`load`] the agent a snapshot
//! holds; both reach the generic types through the capacity menu
//! ([`crate::agents::instantiate`]). [`valid`] and [`next_of`] translate the runner's views into
//! the core's inputs.

use falcon_core::Snapshot;
use falcon_core::snapshot::SnapshotKind;
use falcon_core::{
    ActionSet, Falcon, LearnOutcome, Next, Params, RFalcon, Scalar, SnapshotError, TdFalcon,
};
use rand_pcg::Pcg32;

use crate::agents::{
    AgentKind, AgentSpec, Instantiate, ScalarKind, instantiate, instantiate_minefield,
};
use crate::learner::{After, Learner, LearnerStats, View};
use crate::task::TaskKind;

/// The actions valid in `view`, as the core's action set.
pub fn valid(view: View<'_>) -> ActionSet {
    ActionSet::from_mask(view.valid)
}

/// What followed an action, as TD-FALCON's [`Next`]: a success or a failure is terminal, a
/// truncation bootstraps from its state, as a continuation does.
pub fn next_of(after: After<'_>) -> Next<'_> {
    match after {
        After::Success => Next::Success,
        After::Failure => Next::Failure,
        After::Truncated(v) => Next::Truncated {
            state: v.state,
            valid: valid(v),
        },
        After::Continue(v) => Next::Continue {
            state: v.state,
            valid: valid(v),
        },
    }
}

/// A FALCON agent of any shape, number type and capacity: a [`Learner`] for training and greedy
/// play, with the fallible start of a trial that `eval` needs.
pub trait FalconAgent: Learner {
    /// Starts a trial (R-FALCON's r_{t−1}); fails on a reward outside [0, 1].
    fn start_trial(&mut self, start_reward: f32) -> Result<(), falcon_core::Error>;
}

/// A fresh agent of `spec` for `task`; `None` if its kind is a baseline, its capacity is not on
/// the task's menu, or it is R-FALCON off the minefield (R-FALCON is compiled for the
/// minefield's shape only).
pub fn new(spec: &AgentSpec, task: TaskKind) -> Option<Box<dyn FalconAgent>> {
    match spec.kind.td_rule() {
        Some(_) => instantiate(task, spec.scalar, spec.capacity, Fresh(spec)),
        None if spec.kind == AgentKind::R && task == TaskKind::Minefield => {
            instantiate_minefield(spec.scalar, spec.capacity, FreshReactive(spec))
        }
        None => None,
    }
}

/// The minefield agent of kind `kind` that the snapshot `bytes` holds, at number type `scalar`
/// and capacity `capacity`; `None` if the capacity is not on the menu. A bare network
/// (`SnapshotKind::Network`) is loaded as R-FALCON, which refuses it.
pub fn load(
    scalar: ScalarKind,
    capacity: usize,
    kind: SnapshotKind,
    bytes: &[u8],
) -> Option<Result<Box<dyn FalconAgent>, SnapshotError>> {
    instantiate_minefield(scalar, capacity, Loaded { kind, bytes })
}

/// [`new`] of a TD-FALCON at the menu's types.
struct Fresh<'a>(&'a AgentSpec);

impl Instantiate for Fresh<'_> {
    type Output = Box<dyn FalconAgent>;

    fn run<S: Scalar + Send + 'static, const D: usize, const A: usize, const CAP: usize>(
        self,
    ) -> Self::Output {
        let spec = self.0;
        let mut params: Params = *spec.config.params();
        if let Some(rule) = spec.kind.td_rule() {
            params.td.rule = rule;
        }
        let config = params.check().expect("the rule does not affect validity");
        Box::new(Td::<S, D, A, CAP> {
            agent: Box::new(TdFalcon::new(&config)),
            merges: 0,
        })
    }
}

/// [`new`] of an R-FALCON at the minefield menu's types.
struct FreshReactive<'a>(&'a AgentSpec);

impl Instantiate for FreshReactive<'_> {
    type Output = Box<dyn FalconAgent>;

    fn run<S: Scalar + Send + 'static, const D: usize, const A: usize, const CAP: usize>(
        self,
    ) -> Self::Output {
        Box::new(Reactive::<S, D, A, CAP> {
            agent: Box::new(RFalcon::new(&self.0.config)),
            merges: 0,
        })
    }
}

/// [`load`] at the menu's types.
struct Loaded<'a> {
    kind: SnapshotKind,
    bytes: &'a [u8],
}

impl Instantiate for Loaded<'_> {
    type Output = Result<Box<dyn FalconAgent>, SnapshotError>;

    fn run<S: Scalar + Send + 'static, const D: usize, const A: usize, const CAP: usize>(
        self,
    ) -> Self::Output {
        Ok(match self.kind {
            SnapshotKind::TdFalcon => Box::new(Td::<S, D, A, CAP> {
                agent: Box::new(TdFalcon::load(self.bytes)?),
                merges: 0,
            }),
            SnapshotKind::RFalcon | SnapshotKind::Network => Box::new(Reactive::<S, D, A, CAP> {
                agent: Box::new(RFalcon::load(self.bytes)?),
                merges: 0,
            }),
        })
    }
}

/// A TD-FALCON agent and the number of patterns its capacity policy merged.
struct Td<S: Scalar, const D: usize, const A: usize, const CAP: usize> {
    agent: Box<TdFalcon<S, D, A, CAP>>,
    merges: u32,
}

impl<S: Scalar + Send, const D: usize, const A: usize, const CAP: usize> Learner
    for Td<S, D, A, CAP>
{
    fn begin_trial(&mut self, _start_reward: f32) {}

    fn act(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize {
        self.agent
            .act(view.state, valid(view), rng)
            .expect("the tasks give valid input")
    }

    fn act_greedy(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize {
        self.agent
            .act_greedy(view.state, valid(view), rng)
            .expect("the tasks give valid input")
    }

    fn learn(&mut self, reward: f32, after: After<'_>, rng: &mut Pcg32) {
        let report = self
            .agent
            .learn(reward, next_of(after), rng)
            .expect("the tasks give valid input");
        if let LearnOutcome::Merged { .. } = report.outcome {
            self.merges = self.merges.saturating_add(1);
        }
    }

    fn end_trial(&mut self) {
        self.agent.end_trial();
    }

    fn stats(&self) -> LearnerStats {
        network_stats(self.agent.network(), self.agent.stats().clamps, self.merges)
    }

    fn snapshot(&self) -> Result<Option<Vec<u8>>, SnapshotError> {
        snapshot_bytes(self.agent.snapshot_len(), |buf| {
            Ok(self.agent.save(buf)?.len())
        })
    }
}

impl<S: Scalar + Send, const D: usize, const A: usize, const CAP: usize> FalconAgent
    for Td<S, D, A, CAP>
{
    fn start_trial(&mut self, _start_reward: f32) -> Result<(), falcon_core::Error> {
        Ok(())
    }
}

/// An R-FALCON agent and the number of patterns its capacity policy merged.
struct Reactive<S: Scalar, const D: usize, const A: usize, const CAP: usize> {
    agent: Box<RFalcon<S, D, A, CAP>>,
    merges: u32,
}

impl<S: Scalar + Send, const D: usize, const A: usize, const CAP: usize> Learner
    for Reactive<S, D, A, CAP>
{
    fn begin_trial(&mut self, start_reward: f32) {
        self.agent
            .begin_trial(start_reward)
            .expect("rewards lie in [0, 1]");
    }

    fn act(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize {
        self.agent
            .act(view.state, valid(view), rng)
            .expect("the tasks give valid input")
    }

    /// R-FALCON's choice is its policy (the best action of the winning node, §5): its greedy
    /// move is its move.
    fn act_greedy(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize {
        self.act(view, rng)
    }

    fn learn(&mut self, reward: f32, after: After<'_>, _rng: &mut Pcg32) {
        let report = self
            .agent
            .learn(reward, after.is_terminal())
            .expect("rewards lie in [0, 1]");
        if let Some(LearnOutcome::Merged { .. }) = report.outcome {
            self.merges = self.merges.saturating_add(1);
        }
    }

    fn end_trial(&mut self) {}

    fn stats(&self) -> LearnerStats {
        network_stats(self.agent.network(), 0, self.merges)
    }

    fn snapshot(&self) -> Result<Option<Vec<u8>>, SnapshotError> {
        snapshot_bytes(self.agent.snapshot_len(), |buf| {
            Ok(self.agent.save(buf)?.len())
        })
    }
}

impl<S: Scalar + Send, const D: usize, const A: usize, const CAP: usize> FalconAgent
    for Reactive<S, D, A, CAP>
{
    fn start_trial(&mut self, start_reward: f32) -> Result<(), falcon_core::Error> {
        self.agent.begin_trial(start_reward)
    }
}

/// The counters of a FALCON agent's network, with its clamp events and merges.
fn network_stats<S: Scalar, const D: usize, const A: usize, const CAP: usize>(
    net: &Falcon<S, D, A, CAP>,
    clamps: u32,
    merges: u32,
) -> LearnerStats {
    LearnerStats {
        nodes: net.len(),
        evictions: net.stats().evictions,
        drops: net.stats().drops,
        clamps,
        merges,
    }
}

/// A snapshot of at most `len` bytes, written by `save` (which returns the bytes written).
fn snapshot_bytes(
    len: usize,
    save: impl FnOnce(&mut [u8]) -> Result<usize, SnapshotError>,
) -> Result<Option<Vec<u8>>, SnapshotError> {
    let mut buf = vec![0; len];
    let n = save(&mut buf)?;
    buf.truncate(n);
    Ok(Some(buf))
}

#[cfg(test)]
mod tests {
    use falcon_core::Config;
    use falcon_tasks::minefield::{
        ACTIONS, Config as FieldConfig, Minefield, Observation, Outcome, STATE_DIM,
    };
    use fixed::types::I16F16;
    use rand_core::SeedableRng;

    use super::*;
    use crate::agents::AgentKind;
    use crate::learner::testing::{Call, after, play_calls, view};

    const CAP: usize = 16;
    const TRIALS: u32 = 60;

    fn env(seed: u64) -> Minefield {
        Minefield::new(FieldConfig::default(), seed).expect("the paper's field")
    }

    /// The spec of `kind` at capacity [`CAP`] (small, so that the capacity policy acts).
    fn spec(kind: AgentKind, params: Params, scalar: ScalarKind) -> AgentSpec {
        AgentSpec {
            kind,
            config: params.check().unwrap(),
            capacity: CAP,
            scalar,
        }
    }

    /// [`TRIALS`] learning trials from seed `seed`, `agent` answering every call; the moves.
    fn play(seed: u64, agent: impl FnMut(Call<'_>, &mut Pcg32) -> usize) -> Vec<usize> {
        let (mut env, mut rng) = (env(seed), Pcg32::seed_from_u64(seed ^ 1));
        play_calls(&mut env, &mut rng, TRIALS, agent)
    }

    /// The trials through the wrapper.
    fn train(learner: &mut dyn Learner, seed: u64) -> Vec<usize> {
        play(seed, |call, rng| {
            match call {
                Call::Begin(r) => learner.begin_trial(r),
                Call::Act(obs) => return learner.act(view(obs), rng),
                Call::Learn(step) => learner.learn(step.reward, after(step), rng),
                Call::End => learner.end_trial(),
            }
            0
        })
    }

    fn mask(obs: &Observation) -> ActionSet {
        ActionSet::from_mask(u32::from(obs.valid))
    }

    /// The same trials through the bare core agent, with the outcomes written out as the
    /// module documents them; the moves and the merges.
    fn train_td<S: Scalar>(
        agent: &mut TdFalcon<S, STATE_DIM, ACTIONS, CAP>,
        seed: u64,
    ) -> (Vec<usize>, u32) {
        let mut merges = 0;
        let moves = play(seed, |call, rng| {
            match call {
                Call::Begin(_) => {}
                Call::Act(obs) => return agent.act(&obs.state, mask(obs), rng).unwrap(),
                Call::Learn(step) => {
                    let o = &step.observation;
                    let next = match step.outcome {
                        Some(Outcome::Target) => Next::Success,
                        Some(Outcome::Mine) => Next::Failure,
                        Some(Outcome::Timeout) => Next::Truncated {
                            state: &o.state,
                            valid: mask(o),
                        },
                        None => Next::Continue {
                            state: &o.state,
                            valid: mask(o),
                        },
                    };
                    let report = agent.learn(step.reward, next, rng).unwrap();
                    merges += u32::from(matches!(report.outcome, LearnOutcome::Merged { .. }));
                }
                Call::End => agent.end_trial(),
            }
            0
        });
        (moves, merges)
    }

    fn train_reactive<S: Scalar>(
        agent: &mut RFalcon<S, STATE_DIM, ACTIONS, CAP>,
        seed: u64,
    ) -> (Vec<usize>, u32) {
        let mut merges = 0;
        let moves = play(seed, |call, rng| {
            match call {
                Call::Begin(r) => agent.begin_trial(r).unwrap(),
                Call::Act(obs) => return agent.act(&obs.state, mask(obs), rng).unwrap(),
                Call::Learn(step) => {
                    let report = agent.learn(step.reward, step.terminated).unwrap();
                    merges +=
                        u32::from(matches!(report.outcome, Some(LearnOutcome::Merged { .. })));
                }
                Call::End => {}
            }
            0
        });
        (moves, merges)
    }

    fn expected_stats<S: Scalar>(
        net: &Falcon<S, STATE_DIM, ACTIONS, CAP>,
        clamps: u32,
        merges: u32,
    ) -> LearnerStats {
        let s = net.stats();
        LearnerStats {
            nodes: net.len(),
            evictions: s.evictions,
            drops: s.drops,
            clamps,
            merges,
        }
    }

    /// Greedy moves on fresh trials of another seed, ties broken by the same stream.
    fn greedy(mut act: impl FnMut(&Observation, &mut Pcg32) -> usize) -> Vec<usize> {
        let (mut env, mut rng) = (env(77), Pcg32::seed_from_u64(78));
        let mut moves = Vec::new();
        for _ in 0..5 {
            let mut obs = env.reset(None);
            loop {
                let a = act(&obs, &mut rng);
                moves.push(a);
                let step = env.step(a).unwrap();
                if step.outcome.is_some() {
                    break;
                }
                obs = step.observation;
            }
        }
        moves
    }

    /// A fresh agent on the minefield.
    fn new_agent(spec: &AgentSpec) -> Option<Box<dyn FalconAgent>> {
        new(spec, TaskKind::Minefield)
    }

    fn config_with(rule: falcon_core::TdRule) -> Config {
        let mut p = Params::delayed_reward();
        p.td.rule = rule;
        p.check().unwrap()
    }

    /// The TD-FALCON wrapper is the core agent with the kind's rule: the same moves and the
    /// same counters while it trains, the same bytes when saved; loaded back, the same nodes,
    /// counters and greedy moves.
    #[test]
    fn the_td_wrapper_is_the_core_agent() {
        let kind = AgentKind::S;
        let mut learner =
            new_agent(&spec(kind, Params::delayed_reward(), ScalarKind::Fixed)).unwrap();
        let moves = train(learner.as_mut(), 5);
        let config = config_with(kind.td_rule().unwrap());
        let mut core = Box::new(TdFalcon::<I16F16, STATE_DIM, ACTIONS, CAP>::new(&config));
        let (core_moves, merges) = train_td(&mut core, 5);
        assert_eq!(moves, core_moves);
        assert_eq!(core.network().len(), CAP, "the network filled up");
        assert!(
            core.network().stats().evictions > 0 && merges > 0,
            "the policy acted"
        );
        let stats = expected_stats(core.network(), core.stats().clamps, merges);
        assert_eq!(learner.stats(), stats);
        assert!(
            learner.start_trial(2.0).is_ok(),
            "TD-FALCON has no start reward"
        );

        let bytes = learner.snapshot().unwrap().unwrap();
        let mut buf = vec![0; core.snapshot_len()];
        assert_eq!(bytes, core.save(&mut buf).unwrap());
        let mut loaded = load(ScalarKind::Fixed, CAP, SnapshotKind::TdFalcon, &bytes)
            .unwrap()
            .unwrap();
        // The loaded agent holds what was saved: nodes, counters, ε and the TD counters.
        assert_eq!(loaded.snapshot().unwrap().unwrap(), bytes);
        assert_eq!(
            loaded.stats().merges,
            0,
            "a loaded agent has merged nothing yet"
        );
        let played = greedy(|o, rng| loaded.act_greedy(view(o), rng));
        assert_eq!(
            played,
            greedy(|o, rng| core.act_greedy(&o.state, mask(o), rng).unwrap())
        );
        assert!(load(ScalarKind::Fixed, CAP + 1, SnapshotKind::TdFalcon, &bytes).is_none());
        assert!(
            load(ScalarKind::F32, CAP, SnapshotKind::TdFalcon, &bytes)
                .unwrap()
                .is_err()
        );
        assert!(
            load(ScalarKind::Fixed, CAP, SnapshotKind::RFalcon, &bytes)
                .unwrap()
                .is_err()
        );
    }

    /// The same for R-FALCON: its start reward, its learning from the reward alone, no TD
    /// state, and its greedy move is its move.
    #[test]
    fn the_reactive_wrapper_is_the_core_agent() {
        let params = Params::immediate_reward();
        let mut learner = new_agent(&spec(AgentKind::R, params, ScalarKind::F32)).unwrap();
        let moves = train(learner.as_mut(), 9);
        let mut core = Box::new(RFalcon::<f32, STATE_DIM, ACTIONS, CAP>::new(
            &params.check().unwrap(),
        ));
        let (core_moves, merges) = train_reactive(&mut core, 9);
        assert_eq!(moves, core_moves);
        assert_eq!(core.network().len(), CAP, "the network filled up");
        assert!(
            core.network().stats().evictions > 0 && merges > 0,
            "the policy acted"
        );
        assert_eq!(learner.stats(), expected_stats(core.network(), 0, merges));

        let bytes = learner.snapshot().unwrap().unwrap();
        let mut buf = vec![0; core.snapshot_len()];
        assert_eq!(bytes, core.save(&mut buf).unwrap());
        let mut loaded = load(ScalarKind::F32, CAP, SnapshotKind::RFalcon, &bytes)
            .unwrap()
            .unwrap();
        assert_eq!(loaded.snapshot().unwrap().unwrap(), bytes);
        let played = greedy(|o, rng| loaded.act_greedy(view(o), rng));
        assert_eq!(
            played,
            greedy(|o, rng| core.act(&o.state, mask(o), rng).unwrap())
        );
        let mut buf = vec![0; core.network().snapshot_len()];
        let network = core.network().save(&mut buf).unwrap();
        assert!(
            load(ScalarKind::F32, CAP, SnapshotKind::Network, network)
                .unwrap()
                .is_err(),
            "a bare network is no agent"
        );
        learner.begin_trial(0.25);
        core.begin_trial(0.25).unwrap();
        let mut buf = vec![0; core.snapshot_len()];
        assert_eq!(
            learner.snapshot().unwrap().unwrap(),
            core.save(&mut buf).unwrap(),
            "the start reward is the next r_{{t-1}}"
        );
        assert!(learner.start_trial(2.0).is_err());
        assert!(learner.start_trial(0.5).is_ok());
        assert!(new_agent(&spec(AgentKind::Tabular, params, ScalarKind::F32)).is_none());
    }
}
