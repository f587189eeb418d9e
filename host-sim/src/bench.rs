//! The work of the `bench` command: the core's sense-act-learn step against the reference implementation's
//! and against a roofline, on networks grown by real minefield learning.
//!
//! 1. A BQ-FALCON agent (f32, delayed reward) learns the minefield until it has `--nodes`
//!    committed nodes.
//! 2. **Core**: copies of that agent go on learning for `--steps` steps in all (a fresh copy
//!    every [`BATCH`] steps, so the network stays at about N nodes); the time per step is measured
//!    around the batches, copies excluded.
//! 3. **Reference**: the same network is copied into the `f64` reference implementation
//!    (`falcon_reference`), which goes on the same way.
//! 4. **Roofline**: one streaming pass that reads every template weight of the N nodes once and
//!    takes the fuzzy AND (minimum) with an input and sums it, per node: the least work any
//!    implementation that reads each weight once per step can do.
//!
//! Every timed step includes one step of the minefield (measured separately too, and small).
//! The ratios are measured in the same process, one after the other.

use std::hint::black_box;
use std::time::Instant;

use falcon_core::{ActionSet, Params, Scalar, TdFalcon};
use falcon_tasks::minefield::{Config as FieldConfig, Minefield, Observation, Outcome, Step};
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::error::Error;
use crate::falcon::next_of;
use crate::learner::{After, View};
use falcon_reference::lockstep::widen_nodes;
use falcon_reference::{RefNext, RefParams, RefTdAgent, RefTdRule};

/// Steps between fresh copies of the grown agent.
pub const BATCH: usize = 500;

/// The largest network the command grows.
pub const MAX_NODES: usize = 2048;

/// The benchmarked agent: BQ-FALCON of the minefield's shape with room for [`MAX_NODES`].
pub type Core<S = f32> = TdFalcon<S, 18, 5, MAX_NODES>;

/// What was measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchResult {
    /// Committed nodes when timing started.
    pub nodes: usize,
    /// Core step, ns.
    pub core_ns_per_step: f64,
    /// Reference step, ns.
    pub reference_ns_per_step: f64,
    /// Roofline pass, ns.
    pub roofline_ns_per_step: f64,
    /// Minefield step alone, ns (included in the two step times).
    pub env_ns_per_step: f64,
}

/// One minefield interaction loop: the environment, its observation and the agent's RNG.
#[derive(Debug, Clone)]
pub struct World {
    env: Minefield,
    obs: Observation,
    rng: Pcg32,
}

impl World {
    /// A world seeded by `seed`.
    pub fn new(seed: u64) -> Self {
        let env = Minefield::new(FieldConfig::default(), seed).expect("the default field is valid");
        let obs = env.observation();
        Self {
            env,
            obs,
            rng: Pcg32::seed_from_u64(seed ^ 0xBE7C),
        }
    }

    /// Steps the environment with `action`; starts a new trial after a terminal step.
    fn step(&mut self, action: usize) -> (Step, bool) {
        let step = self.env.step(action).expect("agents choose valid actions");
        let done = step.outcome.is_some();
        self.obs = if done {
            self.env.reset(None)
        } else {
            step.observation
        };
        (step, done)
    }

    /// The current observation's state.
    pub fn state(&self) -> &[f32; 18] {
        &self.obs.state
    }

    /// The actions valid now.
    pub fn valid(&self) -> ActionSet {
        ActionSet::from_mask(u32::from(self.obs.valid))
    }
}

/// One sense-act-learn step of the core agent in `world`.
pub fn core_step<S: Scalar>(agent: &mut Box<Core<S>>, world: &mut World) {
    let (step, done) = core_act(agent, world);
    core_learn(agent, world, &step, done);
}

/// The first half of [`core_step`]: the agent acts and the world moves; returns the world's
/// step and whether the trial ended.
pub fn core_act<S: Scalar>(agent: &mut Box<Core<S>>, world: &mut World) -> (Step, bool) {
    let a = agent
        .act(&world.obs.state, world.valid(), &mut world.rng)
        .expect("valid input");
    world.step(a)
}

/// The second half of [`core_step`]: the agent learns from `step`.
pub fn core_learn<S: Scalar>(agent: &mut Box<Core<S>>, world: &mut World, step: &Step, done: bool) {
    agent
        .learn(step.reward, next_of(after(step)), &mut world.rng)
        .expect("valid input");
    if done {
        agent.end_trial();
    }
}

/// What followed a minefield step.
fn after(step: &Step) -> After<'_> {
    let next = View {
        state: &step.observation.state,
        valid: u32::from(step.observation.valid),
    };
    match step.outcome {
        Some(Outcome::Target) => After::Success,
        Some(Outcome::Mine) => After::Failure,
        Some(Outcome::Timeout) => After::Truncated(next),
        None => After::Continue(next),
    }
}

fn to_f64(state: &[f32; 18]) -> [f64; 18] {
    state.map(f64::from)
}

fn reference_step(agent: &mut RefTdAgent, world: &mut World) {
    let a = agent.act(&to_f64(&world.obs.state), world.obs.valid, &mut world.rng);
    let (step, done) = world.step(a);
    let o = &step.observation;
    let s = to_f64(&o.state);
    let next = match step.outcome {
        Some(Outcome::Target) => RefNext::Success,
        Some(Outcome::Mine) => RefNext::Failure,
        Some(Outcome::Timeout) => RefNext::Truncated {
            state: &s,
            valid: o.valid,
        },
        None => RefNext::Continue {
            state: &s,
            valid: o.valid,
        },
    };
    agent.learn(f64::from(step.reward), next, &mut world.rng);
    if done {
        agent.end_trial();
    }
}

/// Grows a BQ-FALCON network to `nodes` committed nodes by learning the minefield.
pub fn grow<S: Scalar>(nodes: usize, seed: u64) -> (Box<Core<S>>, World) {
    let config = Params::delayed_reward()
        .check()
        .expect("the preset is valid");
    let mut agent = Box::new(Core::<S>::new(&config));
    let mut world = World::new(seed);
    while agent.network().len() < nodes {
        core_step(&mut agent, &mut world);
    }
    (agent, world)
}

/// The grown network as a reference agent.
fn reference_copy(agent: &Core) -> RefTdAgent {
    let mut params = RefParams::delayed().with_rule(RefTdRule::BQ);
    params.capacity = MAX_NODES;
    let mut r = RefTdAgent::new(params, 18, 5);
    r.set_epsilon(f64::from(agent.epsilon()));
    *r.network_mut().nodes_mut() = widen_nodes(agent.network().categories());
    r
}

/// Nanoseconds per step of `step` over `steps` steps, restarting from `fresh()` every batch.
fn time_steps<A>(
    steps: usize,
    mut fresh: impl FnMut() -> (A, World),
    mut step: impl FnMut(&mut A, &mut World),
) -> f64 {
    let mut elapsed = 0.0;
    let mut done = 0;
    while done < steps {
        let (mut agent, mut world) = fresh();
        let n = BATCH.min(steps - done);
        let start = Instant::now();
        for _ in 0..n {
            step(&mut agent, &mut world);
        }
        elapsed += start.elapsed().as_secs_f64();
        black_box(&agent);
        done += n;
    }
    elapsed * 1e9 / steps as f64
}

/// The roofline kernel: per node, Σ_i min(x_i, w_i) over all its template weights, with the
/// core's own fastest min-and-sum kernel (four interleaved lanes).
fn roofline(weights: &[f32], x: &[f32], out: &mut [f32]) {
    for (node, o) in weights.chunks_exact(x.len()).zip(out.iter_mut()) {
        *o = <f32 as falcon_core::Scalar>::overlap(x, node);
    }
}

fn roofline_ns(agent: &Core, world: &World) -> f64 {
    let nodes = agent.network().categories();
    let weights: Vec<f32> = nodes
        .iter()
        .flat_map(|n| {
            n.state_template()
                .iter()
                .chain(n.action_template())
                .chain(n.reward_template())
                .copied()
        })
        .collect();
    let mut x = world.obs.state.to_vec();
    x.extend([1.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5]);
    let mut out = vec![0.0; nodes.len()];
    let passes = (20_000_000 / weights.len().max(1)).max(100);
    let start = Instant::now();
    for _ in 0..passes {
        roofline(black_box(&weights), black_box(&x), &mut out);
        black_box(&out);
    }
    start.elapsed().as_secs_f64() * 1e9 / passes as f64
}

fn env_ns(seed: u64) -> f64 {
    let mut world = World::new(seed);
    let steps = 200_000;
    let start = Instant::now();
    for _ in 0..steps {
        let a = world.obs.valid.trailing_zeros() as usize;
        black_box(world.step(a));
    }
    start.elapsed().as_secs_f64() * 1e9 / steps as f64
}

/// Runs the benchmark on a network grown to `nodes` committed nodes (1 to [`MAX_NODES`]) from
/// seed `seed`: `steps` timed steps of the core (at least one batch), a tenth of them of the
/// reference.
pub fn measure(nodes: usize, steps: usize, seed: u64) -> Result<BenchResult, Error> {
    if nodes == 0 || nodes > MAX_NODES {
        return Err(Error::usage(format!("--nodes must be in 1..={MAX_NODES}")));
    }
    let (agent, world) = grow::<f32>(nodes, seed);
    let steps = steps.max(BATCH);
    let core = time_steps(steps, || (agent.clone(), world.clone()), core_step);
    let reference = time_steps(
        (steps / 10).max(BATCH),
        || (reference_copy(&agent), world.clone()),
        reference_step,
    );
    Ok(BenchResult {
        nodes: agent.network().len(),
        core_ns_per_step: core,
        reference_ns_per_step: reference,
        roofline_ns_per_step: roofline_ns(&agent, &world),
        env_ns_per_step: env_ns(seed),
    })
}
