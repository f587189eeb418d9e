//! The soak test: a device's lifetime of steps on a full network (`docs/testing.md`, "The soak
//! test"). Ignored by default; run it with the debug assertions on, so that the core's own
//! oracles run on every step (the twins index against a search over all pairs at every capacity
//! event, the cached choice values and value queries against a recomputation):
//!
//! ```text
//! cargo test --profile soak -p falcon-tests --test suite soak -- --ignored --nocapture
//! ```
//!
//! BQ-FALCON (`Params::delayed_reward()`, ε kept at 0.05 or more so that it never stops
//! exploring) on the minefield, a new random field every trial, for [`STEPS`] steps at capacity
//! 16 and 64 and both scalars. After every step: every Q value it read and learned, every
//! weight and every confidence in `[0, 1]`, at most `CAP` committed nodes, each well formed.
//! Every [`ROUND_TRIP`] steps the agent is saved, loaded, saved again (the same bytes) and
//! asked for its Q values (the same), and the run goes on with the loaded agent. It prints the
//! steps, trials, evictions, merges, and the time per step of the network of the first round
//! trip after it filled against the last network's, timed side by side on the same workload
//! (a ratio within one run; no timing is asserted).

use std::time::Instant;

use falcon_core::{
    ActionSet, Exploration, LearnOutcome, Next, Params, Scalar, Snapshot, StepReport, TdFalcon,
};
use falcon_tasks::env::Env;
use falcon_tasks::minefield::{ACTIONS, Config, Minefield, Observation, Outcome, STATE_DIM};
use fixed::types::I16F16;
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

/// Steps per configuration.
const STEPS: u64 = 10_000_000;
/// Steps between snapshot round trips.
const ROUND_TRIP: u64 = 100_000;
/// Alternating timing rounds of the first and the last network, and steps per round.
const COST_ROUNDS: u32 = 10;
const COST_STEPS: u32 = 20_000;

/// What one soak run saw.
#[derive(Debug, Default)]
struct Figures {
    steps: u64,
    trials: u64,
    evictions: u32,
    merges: u64,
    round_trips: u64,
    /// Nanoseconds per step of the network of the first round trip after it filled, and of the
    /// last network, measured side by side ([`step_costs`]).
    first_ns: f64,
    last_ns: f64,
}

#[track_caller]
fn unit(what: &str, v: f32, step: u64) {
    assert!(
        (0.0..=1.0).contains(&v),
        "step {step}: {what} = {v} outside [0, 1]"
    );
}

/// At most `CAP` nodes, each well formed: every template value and the confidence in `[0, 1]`.
fn check_network<S: Scalar, const CAP: usize>(
    agent: &TdFalcon<S, STATE_DIM, ACTIONS, CAP>,
    step: u64,
) {
    let net = agent.network();
    assert!(
        net.len() <= CAP,
        "step {step}: {} nodes, capacity {CAP}",
        net.len()
    );
    for (j, node) in net.categories().iter().enumerate() {
        assert!(node.is_well_formed(), "step {step}: node {j}: {node:?}");
    }
}

/// A snapshot round trip: the loaded agent saves to the same bytes and predicts the same Q
/// values at `state`.
fn round_trip<S: Scalar, const CAP: usize>(
    agent: &TdFalcon<S, STATE_DIM, ACTIONS, CAP>,
    state: &[f32; STATE_DIM],
    valid: ActionSet,
    buf: &mut [u8],
    again: &mut [u8],
) -> TdFalcon<S, STATE_DIM, ACTIONS, CAP> {
    let bytes = agent.save(buf).expect("save");
    let loaded = TdFalcon::<S, STATE_DIM, ACTIONS, CAP>::load(bytes).expect("load");
    assert_eq!(
        loaded.save(again).expect("save the loaded agent"),
        &bytes[..]
    );
    assert_eq!(
        loaded.q_values(state, valid).unwrap(),
        agent.q_values(state, valid).unwrap()
    );
    assert_eq!(loaded.stats(), agent.stats());
    loaded
}

/// The soak's world: the minefield, a new field every trial, and the agent's generator.
struct World {
    env: Minefield,
    rng: Pcg32,
    obs: Observation,
}

impl World {
    fn new(seed: u64) -> Self {
        let mut env = Minefield::new(Config::default(), seed).unwrap();
        let obs = env.reset(None);
        Self {
            env,
            rng: Pcg32::seed_from_u64(seed + 1),
            obs,
        }
    }

    /// One sense-act-learn step of `agent`; whether it ended a trial.
    fn step<S: Scalar, const CAP: usize>(
        &mut self,
        agent: &mut TdFalcon<S, STATE_DIM, ACTIONS, CAP>,
    ) -> (StepReport, bool) {
        let valid = ActionSet::from_mask(self.env.valid());
        let action = agent.act(&self.obs.state, valid, &mut self.rng).unwrap();
        let step = Env::step(&mut self.env, action).unwrap();
        let reward = self.env.falcon_reward(&step);
        let next_valid = ActionSet::from_mask(step.valid);
        let next = match self.env.outcome() {
            Some(Outcome::Target) => Next::Success,
            Some(Outcome::Mine) => Next::Failure,
            Some(Outcome::Timeout) => Next::Truncated {
                state: &step.observation.state,
                valid: next_valid,
            },
            None => Next::Continue {
                state: &step.observation.state,
                valid: next_valid,
            },
        };
        let report = agent.learn(reward, next, &mut self.rng).unwrap();
        self.obs = step.observation;
        if step.is_done() {
            agent.end_trial();
            self.obs = self.env.reset(None);
        }
        (report, step.is_done())
    }
}

/// Nanoseconds per step of the network saved at the start (`start`) and of the one at the end
/// (`end`) on the same workload: the same fresh world, [`COST_ROUNDS`] alternating rounds of
/// [`COST_STEPS`] steps each, so that both see the machine in the same state.
fn step_costs<S: Scalar, const CAP: usize>(
    start: &TdFalcon<S, STATE_DIM, ACTIONS, CAP>,
    end: &TdFalcon<S, STATE_DIM, ACTIONS, CAP>,
) -> [f64; 2] {
    let mut agents = [start.clone(), end.clone()];
    let mut worlds = [World::new(99), World::new(99)];
    let mut nanos = [0u128; 2];
    for _ in 0..COST_ROUNDS {
        for k in 0..2 {
            let t = Instant::now();
            for _ in 0..COST_STEPS {
                worlds[k].step(&mut agents[k]);
            }
            nanos[k] += t.elapsed().as_nanos();
        }
    }
    nanos.map(|n| n as f64 / f64::from(COST_ROUNDS * COST_STEPS))
}

fn soak<S: Scalar, const CAP: usize>(scalar: &str, steps: u64) -> Figures {
    if !cfg!(debug_assertions) {
        panic!(
            "the soak test relies on the core's debug-build oracles: run it with --profile soak"
        );
    }
    let mut p = Params::delayed_reward();
    p.exploration = Exploration::EpsilonGreedy {
        start: 0.5,
        decay: 0.0005,
        min: 0.05,
    };
    let mut agent = TdFalcon::<S, STATE_DIM, ACTIONS, CAP>::new(&p.check().unwrap());
    let mut world = World::new(1);
    let mut buf = vec![0u8; TdFalcon::<S, STATE_DIM, ACTIONS, CAP>::MAX_SNAPSHOT_LEN];
    let mut again = buf.clone();
    let mut f = Figures::default();
    let mut full_at = None;
    let mut start = None;
    while f.steps < steps {
        let (report, ended) = world.step(&mut agent);
        f.steps += 1;
        unit("Q", report.q, f.steps);
        unit("Q_new", report.q_new, f.steps);
        if matches!(report.outcome, LearnOutcome::Merged { .. }) {
            f.merges += 1;
        }
        check_network(&agent, f.steps);
        if ended {
            f.trials += 1;
        }
        if full_at.is_none() && agent.network().len() == CAP {
            full_at = Some(f.steps);
        }
        if f.steps.is_multiple_of(ROUND_TRIP) {
            if start.is_none() && full_at.is_some() {
                start = Some(agent.clone());
            }
            let stats = agent.network().stats();
            agent = round_trip(
                &agent,
                &world.obs.state,
                ActionSet::from_mask(world.env.valid()),
                &mut buf,
                &mut again,
            );
            assert_eq!(
                agent.network().stats(),
                stats,
                "the counters survive a round trip"
            );
            f.round_trips += 1;
        }
    }
    f.evictions = agent.network().stats().evictions;
    let full_at = full_at.unwrap_or_else(|| panic!("the network never filled: {f:?}"));
    let start = start.expect("a full network at a round trip");
    [f.first_ns, f.last_ns] = step_costs(&start, &agent);
    println!(
        "soak {scalar} CAP {CAP}: {} steps, {} trials, {} evictions, {} merges, {} round trips, \
         full at step {full_at}; a step of the first full network {:.0} ns, of the last {:.0} \
         ({:.3}x)",
        f.steps,
        f.trials,
        f.evictions,
        f.merges,
        f.round_trips,
        f.first_ns,
        f.last_ns,
        f.last_ns / f.first_ns
    );
    f
}

/// The steps of a soak run: [`STEPS`], or `FALCON_SOAK_STEPS` for a shorter look.
fn steps() -> u64 {
    std::env::var("FALCON_SOAK_STEPS").map_or(STEPS, |s| s.parse().expect("FALCON_SOAK_STEPS"))
}

#[test]
#[ignore = "10 million steps per configuration: run with --profile soak (docs/testing.md)"]
fn soak_f32_capacity_16() {
    soak::<f32, 16>("f32", steps());
}

#[test]
#[ignore = "10 million steps per configuration: run with --profile soak (docs/testing.md)"]
fn soak_f32_capacity_64() {
    soak::<f32, 64>("f32", steps());
}

#[test]
#[ignore = "10 million steps per configuration: run with --profile soak (docs/testing.md)"]
fn soak_fixed_capacity_16() {
    soak::<I16F16, 16>("I16F16", steps());
}

#[test]
#[ignore = "10 million steps per configuration: run with --profile soak (docs/testing.md)"]
fn soak_fixed_capacity_64() {
    soak::<I16F16, 64>("I16F16", steps());
}
