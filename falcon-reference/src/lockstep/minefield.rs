//! Whole minefield trials in lockstep (docs/algorithm.md §7): what `host-sim compare` runs.
//!
//! A single [`Minefield`] is built with the field seed; trial 1 is the layout of
//! `Minefield::new`, later trials come from `reset(None)`. Both agents see every observation and
//! the field executes the core's action.

use falcon_core::Params;
use falcon_tasks::minefield::{ACTIONS, Config, Minefield, Outcome, STATE_DIM, Step};

use super::{Error, Lockstep, Pair, ReactivePair, Record, TdPair, Then};

/// What to run in lockstep.
#[derive(Debug, Clone, Copy)]
pub struct Spec {
    /// TD-FALCON (with the TD rule of `params.td.rule`) or R-FALCON.
    pub agent: Agent,
    /// The core's parameters; the reference gets the same values through
    /// [`super::reference_params`].
    pub params: Params,
    /// The minefield.
    pub field: Config,
    /// Trials.
    pub trials: u32,
    /// The field's seed.
    pub field_seed: u64,
    /// The seed of both agents' generators.
    pub agent_seed: u64,
    /// Never re-synchronize after a near-tie (the networks then part for good).
    pub strict: bool,
}

/// Which kind of agent a lockstep run compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Agent {
    /// TD-FALCON.
    Td,
    /// R-FALCON.
    Reactive,
}

/// The result of a minefield lockstep run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// Fraction of moves where both chose the same action.
    pub action_agreement: f64,
    /// Committed nodes at the end: core.
    pub core_nodes: usize,
    /// Committed nodes at the end: reference.
    pub reference_nodes: usize,
    /// The counters and the first divergences.
    #[serde(flatten)]
    pub record: Record,
}

/// Runs `spec` at capacity `C` (see the module docs).
pub fn run<const C: usize>(spec: &Spec) -> Result<Comparison, Error> {
    match spec.agent {
        Agent::Td => play(spec, TdPair::<STATE_DIM, ACTIONS, C>::new(&spec.params)?),
        Agent::Reactive => play(
            spec,
            ReactivePair::<STATE_DIM, ACTIONS, C>::new(&spec.params)?,
        ),
    }
}

fn play<P: Pair>(spec: &Spec, pair: P) -> Result<Comparison, Error> {
    let mut env = Minefield::new(spec.field, spec.field_seed).map_err(Error::Field)?;
    let mut lock = Lockstep::new(pair, spec.agent_seed, spec.strict);
    for trial in 1..=spec.trials {
        let mut observation = if trial == 1 {
            env.observation()
        } else {
            env.reset(None)
        };
        lock.begin_trial(env.current_reward());
        loop {
            let action = lock.act(&observation.state, observation.valid);
            let step = env.step(action).map_err(Error::Step)?;
            lock.learn(step.reward, then_of(&step));
            observation = step.observation;
            if step.outcome.is_some() {
                break;
            }
        }
        lock.end_trial();
    }
    let (core_nodes, reference_nodes) = lock.pair().nodes();
    Ok(Comparison {
        action_agreement: lock.record().action_agreement(),
        core_nodes,
        reference_nodes,
        record: lock.record().clone(),
    })
}

/// What followed a minefield step.
fn then_of(step: &Step) -> Then<'_> {
    let obs = &step.observation;
    match step.outcome {
        Some(Outcome::Target) => Then::Success,
        Some(Outcome::Mine) => Then::Failure,
        Some(Outcome::Timeout) => Then::Truncated(&obs.state, obs.valid),
        None => Then::Continue(&obs.state, obs.valid),
    }
}
