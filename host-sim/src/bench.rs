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

use falcon_core::{ActionSet, Next, Params, Scalar, TdFalcon};
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::error::Error;
use crate::task::{Task, TaskSpec, WithTask, with_task};
use falcon_reference::lockstep::widen_nodes;
use falcon_reference::{RefNext, RefParams, RefTdAgent, RefTdRule};

/// Steps between fresh copies of the grown agent.
pub const BATCH: usize = 500;

/// The largest network the command grows.
pub const MAX_NODES: usize = 2048;

/// Steps the growing run may take before it settles for the nodes it has: a task with few
/// states (FrozenLake's 16) never commits thousands of nodes.
pub const GROW_STEPS: usize = 2_000_000;

/// The benchmarked agent: BQ-FALCON of a task's shape with room for [`MAX_NODES`].
pub type Core<S, const D: usize, const A: usize> = TdFalcon<S, D, A, MAX_NODES>;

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
    /// Task step alone, ns (included in the two step times).
    pub env_ns_per_step: f64,
}

/// One interaction loop: the environment, its encoded state and the agent's RNG.
#[derive(Debug, Clone)]
pub struct World<E> {
    env: E,
    state: Vec<f32>,
    next: Vec<f32>,
    valid: u32,
    rng: Pcg32,
}

/// What followed the last action of [`core_act`], for [`core_learn`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moved {
    reward: f32,
    terminated: bool,
    truncated: bool,
    success: bool,
    valid: u32,
}

impl Moved {
    /// Whether the episode ended.
    pub fn is_done(&self) -> bool {
        self.terminated || self.truncated
    }
}

impl<E: Task> World<E> {
    /// `env` from `reset(Some(seed))`, the agent's RNG seeded from `seed`.
    pub fn new(mut env: E, seed: u64) -> Self {
        let observation = env.reset(Some(seed));
        let mut state = vec![0.0; E::STATE_DIM];
        env.encode(&observation, &mut state);
        Self {
            valid: env.valid(),
            env,
            next: state.clone(),
            state,
            rng: Pcg32::seed_from_u64(seed ^ 0xBE7C),
        }
    }

    /// Steps the environment with `action`: the next state goes to `next`.
    fn step(&mut self, action: usize) -> Moved {
        let step = self.env.step(action).expect("agents choose valid actions");
        self.env.encode(&step.observation, &mut self.next);
        Moved {
            reward: self.env.falcon_reward(&step),
            terminated: step.terminated,
            truncated: step.truncated,
            success: step.is_done() && self.env.is_success(),
            valid: step.valid,
        }
    }

    /// Moves on to the next state, or to a new episode after the last step of one.
    fn advance(&mut self, moved: &Moved) {
        if moved.is_done() {
            let observation = self.env.reset(None);
            self.env.encode(&observation, &mut self.state);
            self.valid = self.env.valid();
        } else {
            std::mem::swap(&mut self.state, &mut self.next);
            self.valid = moved.valid;
        }
    }

    /// The current state.
    pub fn state(&self) -> &[f32] {
        &self.state
    }

    /// The actions valid now.
    pub fn valid(&self) -> ActionSet {
        ActionSet::from_mask(self.valid)
    }
}

/// One sense-act-learn step of the core agent in `world`.
pub fn core_step<S: Scalar, E: Task, const D: usize, const A: usize>(
    agent: &mut Box<Core<S, D, A>>,
    world: &mut World<E>,
) {
    let moved = core_act(agent, world);
    core_learn(agent, world, &moved);
}

/// The first half of [`core_step`]: the agent acts and the world moves; returns what followed.
pub fn core_act<S: Scalar, E: Task, const D: usize, const A: usize>(
    agent: &mut Box<Core<S, D, A>>,
    world: &mut World<E>,
) -> Moved {
    let a = agent
        .act(world.state.as_slice(), world.valid(), &mut world.rng)
        .expect("valid input");
    world.step(a)
}

/// The second half of [`core_step`]: the agent learns from `moved`, and the world moves on.
pub fn core_learn<S: Scalar, E: Task, const D: usize, const A: usize>(
    agent: &mut Box<Core<S, D, A>>,
    world: &mut World<E>,
    moved: &Moved,
) {
    let valid = ActionSet::from_mask(moved.valid);
    let next = match (moved.terminated, moved.truncated) {
        (true, _) if moved.success => Next::Success,
        (true, _) => Next::Failure,
        (false, true) => Next::Truncated {
            state: &world.next,
            valid,
        },
        (false, false) => Next::Continue {
            state: &world.next,
            valid,
        },
    };
    agent
        .learn(moved.reward, next, &mut world.rng)
        .expect("valid input");
    if moved.is_done() {
        agent.end_trial();
    }
    world.advance(moved);
}

fn to_f64(state: &[f32]) -> Vec<f64> {
    state.iter().map(|&v| f64::from(v)).collect()
}

fn reference_step<E: Task>(agent: &mut RefTdAgent, world: &mut World<E>) {
    let a = agent.act(&to_f64(&world.state), world.valid as u8, &mut world.rng);
    let moved = world.step(a);
    let s = to_f64(&world.next);
    let valid = moved.valid as u8;
    let next = match (moved.terminated, moved.truncated) {
        (true, _) if moved.success => RefNext::Success,
        (true, _) => RefNext::Failure,
        (false, true) => RefNext::Truncated { state: &s, valid },
        (false, false) => RefNext::Continue { state: &s, valid },
    };
    agent.learn(f64::from(moved.reward), next, &mut world.rng);
    if moved.is_done() {
        agent.end_trial();
    }
    world.advance(&moved);
}

/// Grows a BQ-FALCON network (the delayed-reward preset with state vigilance `vigilance`) to
/// `nodes` committed nodes by learning the task of `world`, or as far as [`GROW_STEPS`] steps
/// take it.
pub fn grow<S: Scalar, E: Task, const D: usize, const A: usize>(
    nodes: usize,
    vigilance: f32,
    mut world: World<E>,
) -> (Box<Core<S, D, A>>, World<E>) {
    let config = params(vigilance)
        .check()
        .expect("the caller checked the vigilance");
    let mut agent = Box::new(Core::<S, D, A>::new(&config));
    let mut steps = 0;
    while agent.network().len() < nodes && steps < GROW_STEPS {
        core_step(&mut agent, &mut world);
        steps += 1;
    }
    (agent, world)
}

/// The parameters of the benchmarked agent: the delayed-reward preset (BQ) with state vigilance
/// `vigilance`.
fn params(vigilance: f32) -> Params {
    let mut p = Params::delayed_reward();
    p.vigilance[0] = vigilance;
    p
}

/// The grown network as a reference agent.
fn reference_copy<const D: usize, const A: usize>(
    agent: &Core<f32, D, A>,
    vigilance: f32,
) -> RefTdAgent {
    let mut params = RefParams::delayed().with_rule(RefTdRule::BQ);
    params.capacity = MAX_NODES;
    params.vigilance[0] = f64::from(vigilance);
    let mut r = RefTdAgent::new(params, D, A);
    r.set_epsilon(f64::from(agent.epsilon()));
    *r.network_mut().nodes_mut() = widen_nodes(agent.network().categories());
    r
}

/// Nanoseconds per step of `step` over `steps` steps, restarting from `fresh()` every batch.
fn time_steps<T, E>(
    steps: usize,
    mut fresh: impl FnMut() -> (T, World<E>),
    mut step: impl FnMut(&mut T, &mut World<E>),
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

fn roofline_ns<E, const D: usize, const A: usize>(
    agent: &Core<f32, D, A>,
    world: &World<E>,
) -> f64 {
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
    let mut x = world.state.clone();
    x.extend((0..A).map(|a| if a == 0 { 1.0 } else { 0.0 }));
    x.extend([0.5, 0.5]);
    let mut out = vec![0.0; nodes.len()];
    let passes = (20_000_000 / weights.len().max(1)).max(100);
    let start = Instant::now();
    for _ in 0..passes {
        roofline(black_box(&weights), black_box(&x), &mut out);
        black_box(&out);
    }
    start.elapsed().as_secs_f64() * 1e9 / passes as f64
}

fn env_ns<E: Task>(world: &World<E>) -> f64 {
    let mut world = world.clone();
    let steps = 200_000;
    let start = Instant::now();
    for _ in 0..steps {
        let a = world.valid.trailing_zeros() as usize;
        let moved = world.step(a);
        world.advance(black_box(&moved));
    }
    start.elapsed().as_secs_f64() * 1e9 / steps as f64
}

/// Runs the benchmark on a network grown on `task` with state vigilance `vigilance` to `nodes`
/// committed nodes (1 to [`MAX_NODES`]; fewer if the task does not make that many in
/// [`GROW_STEPS`] steps) from seed `seed`: `steps` timed steps of the core (at least one batch),
/// a tenth of them of the reference.
pub fn measure(
    task: &TaskSpec,
    nodes: usize,
    vigilance: f32,
    steps: usize,
    seed: u64,
) -> Result<BenchResult, Error> {
    if nodes == 0 || nodes > MAX_NODES {
        return Err(Error::usage(format!("--nodes must be in 1..={MAX_NODES}")));
    }
    params(vigilance)
        .check()
        .map_err(|e| Error::usage(format!("--vigilance: {e}")))?;
    Ok(with_task(
        task,
        seed,
        Measure {
            nodes,
            vigilance,
            steps,
            seed,
        },
    ))
}

/// [`measure`] on the task's type.
struct Measure {
    nodes: usize,
    vigilance: f32,
    steps: usize,
    seed: u64,
}

impl WithTask for Measure {
    type Output = BenchResult;

    fn run<T: Task, const D: usize, const A: usize>(self, env: T) -> BenchResult {
        let world = World::new(env, self.seed);
        let (agent, world) = grow::<f32, T, D, A>(self.nodes, self.vigilance, world);
        let steps = self.steps.max(BATCH);
        let core = time_steps(steps, || (agent.clone(), world.clone()), core_step);
        let reference = time_steps(
            (steps / 10).max(BATCH),
            || (reference_copy(&agent, self.vigilance), world.clone()),
            reference_step,
        );
        BenchResult {
            nodes: agent.network().len(),
            core_ns_per_step: core,
            reference_ns_per_step: reference,
            roofline_ns_per_step: roofline_ns(&agent, &world),
            env_ns_per_step: env_ns(&world),
        }
    }
}
