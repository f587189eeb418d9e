//! BQ-FALCON learning the minefield online on a Cortex-M core, as `host-sim run` does on a host.
//!
//! The firmware links falcon-core and the no_std minefield as a user would, and replicates one
//! run of the host's experiment protocol (`host-sim/src/experiment.rs`, `run_one`, run 0):
//! `Params::delayed_reward()` (bounded Q-learning, delayed reward), `TdFalcon<S, 18, 5, CAP>`,
//! the paper's 16 × 16 field with 10 mines and 30 moves, seeds from `run_seeds(SEED, 0)`, and
//! the same call sequence per trial. For the same seed, scalar and capacity the per-block results
//! equal `host-sim run --runs 1` exactly (`check.sh` compares them).
//!
//! It prints one line per 200-trial block and a `result` line of raw integers (check.sh turns
//! them into ratios), then exits through semihosting: 0 on success, 1 on any error, panic or
//! HardFault.
//!
//! Board, scalar, capacity, seed and trials are chosen at build time (see `build.rs`).

#![no_std]
#![no_main]

mod meter;
mod roofline;

use core::mem::MaybeUninit;

use cortex_m_rt::{ExceptionFrame, entry, exception};
use cortex_m_semihosting::debug;
use falcon_core::{ActionSet, Next, Params, TdFalcon};
use falcon_tasks::minefield::{ACTIONS, Config as FieldConfig, Minefield, Observation, Outcome, STATE_DIM};
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

#[cfg(feature = "defmt")]
use defmt_semihosting as _;

mod config {
    include!(concat!(env!("OUT_DIR"), "/config.rs"));
}
use config::{BOARD, CAPACITY, S, SCALAR_NAME, SEED, TARGET, TRIALS};

/// The agent: BQ-FALCON over the minefield's 18 state values and 5 actions.
type Agent = TdFalcon<S, STATE_DIM, ACTIONS, CAPACITY>;

/// Trials per block, as `host-sim run --block` (default 200).
const BLOCK: u32 = 200;

/// One line of output: semihosting text, or a defmt frame with the `defmt` feature. Format
/// strings use only `{}` on integers and `&str`, which both accept.
macro_rules! say {
    ($($t:tt)*) => {{
        #[cfg(not(feature = "defmt"))]
        cortex_m_semihosting::hprintln!($($t)*);
        #[cfg(feature = "defmt")]
        defmt::println!($($t)*);
    }};
}

/// The seeds of run `run`: (minefield seed, agent RNG seed).
///
/// A copy of `host_sim::experiment::run_seeds` (host-sim/src/experiment.rs); the firmware does
/// not depend on host-sim (a std crate). Keep the two equal: check.sh compares the device's
/// blocks with the host's, which fails if they drift apart.
fn run_seeds(seed: u64, run: u32) -> (u64, u64) {
    let base = seed.wrapping_add(u64::from(run).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    (base, base ^ 0xA5A5_A5A5_5A5A_5A5A)
}

/// The outcome counts of one block of trials.
#[derive(Default)]
struct Block {
    success: u32,
    mine: u32,
    timeout: u32,
    steps: u32,
    /// Agent ticks (act + learn) in the block.
    agent_ticks: u64,
    /// Σ over the block's steps of the committed nodes at the step.
    node_steps: u64,
}

fn valid(observation: &Observation) -> ActionSet {
    ActionSet::from_mask(u32::from(observation.valid))
}

/// Reports a failure and ends the run with exit code 1.
fn fail(what: &str) -> ! {
    say!("error: {}", what);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}

/// Bytes of stack used so far: `paint-stack` filled `_stack_end.._stack_start` with
/// 0xCCCC_CCCC before `main`; the lowest word that differs is the deepest the stack reached.
fn stack_peak() -> usize {
    unsafe extern "C" {
        static _stack_end: u32;
        static _stack_start: u32;
    }
    let end = (&raw const _stack_end) as usize;
    let start = (&raw const _stack_start) as usize;
    let mut p = end;
    // SAFETY: every word between the two linker symbols is RAM reserved for the stack.
    while p < start && unsafe { core::ptr::read_volatile(p as *const u32) } == 0xCCCC_CCCC {
        p += 4;
    }
    start - p
}

#[entry]
fn main() -> ! {
    // cortex-m-rt turns this into a `&'static mut`: the agent lives in .bss, and is built in
    // place (its node storage is never copied through the stack).
    static mut AGENT: MaybeUninit<Agent> = MaybeUninit::uninit();

    let Some(peripherals) = cortex_m::Peripherals::take() else {
        fail("peripherals taken twice")
    };
    let mut meter = meter::Meter::new(peripherals.SYST);

    let Ok(config) = Params::delayed_reward().check() else {
        fail("the delayed-reward preset is invalid")
    };
    let agent: &mut Agent = AGENT.write(Agent::new(&config));
    let (field_seed, agent_seed) = run_seeds(SEED, 0);
    let Ok(mut env) = Minefield::new(FieldConfig::PAPER, field_seed) else {
        fail("the paper's field is invalid")
    };
    let mut rng = Pcg32::seed_from_u64(agent_seed);
    #[cfg(feature = "defmt")]
    defmt::println!("{}", config);

    say!(
        "falcon-firmware target={} board={} scalar={} capacity={} seed={} trials={} agent_bytes={} node_bytes={}",
        TARGET,
        BOARD,
        SCALAR_NAME,
        CAPACITY,
        SEED,
        TRIALS,
        core::mem::size_of::<Agent>(),
        core::mem::size_of::<falcon_core::Category<S, STATE_DIM, ACTIONS>>()
    );
    say!(
        "meter calibration: {} ticks per {} instructions, overhead {} ticks",
        meter.cal_ticks(),
        meter::CAL_INSNS,
        meter.overhead()
    );

    let mut block = Block::default();
    let mut last = Block::default();
    let mut agent_ticks: u64 = 0;
    let mut env_ticks: u64 = 0;
    let mut steps: u64 = 0;
    let mut node_steps: u64 = 0;
    for trial in 1..=TRIALS {
        // As run_one: trial 1 plays the layout of Minefield::new, later trials reset.
        let mut observation = if trial == 1 {
            env.observation()
        } else {
            env.reset(None)
        };
        let outcome = loop {
            let nodes = agent.network().len() as u64;
            node_steps += nodes;
            block.node_steps += nodes;
            let (action, t_act) =
                meter.time(|| agent.act(&observation.state, valid(&observation), &mut rng));
            let Ok(action) = action else {
                fail("act rejected the observation")
            };
            let (step, t_env) = meter.time(|| env.step(action));
            let Ok(step) = step else {
                fail("the agent chose an invalid action")
            };
            let obs = &step.observation;
            let next = match step.outcome {
                Some(Outcome::Target) => Next::Success,
                Some(Outcome::Mine) => Next::Failure,
                Some(Outcome::Timeout) => Next::Truncated {
                    state: &obs.state,
                    valid: valid(obs),
                },
                None => Next::Continue {
                    state: &obs.state,
                    valid: valid(obs),
                },
            };
            let (learned, t_learn) = meter.time(|| agent.learn(step.reward, next, &mut rng));
            if learned.is_err() {
                fail("learn rejected the step");
            }
            let t_agent = t_act + t_learn;
            agent_ticks += t_agent;
            env_ticks += t_env;
            block.agent_ticks += t_agent;
            steps += 1;
            observation = step.observation;
            if let Some(outcome) = step.outcome {
                break outcome;
            }
        };
        agent.end_trial();
        block.steps += u32::from(env.steps());
        match outcome {
            Outcome::Target => block.success += 1,
            Outcome::Mine => block.mine += 1,
            Outcome::Timeout => block.timeout += 1,
        }
        if trial % BLOCK == 0 || trial == TRIALS {
            let first = (trial - 1) / BLOCK * BLOCK + 1;
            let net = agent.network();
            let stats = net.stats();
            say!(
                "block {}-{} success={} mine={} timeout={} steps={} nodes={} evictions={} drops={} clamps={} agent_insns_per_step={}",
                first,
                trial,
                block.success,
                block.mine,
                block.timeout,
                block.steps,
                net.len(),
                stats.evictions,
                stats.drops,
                agent.stats().clamps,
                meter.insns(block.agent_ticks) / u64::from(block.steps.max(1))
            );
            // falcon-core's `defmt` feature: its types format themselves.
            #[cfg(feature = "defmt")]
            defmt::println!("  {}", *agent);
            last = core::mem::take(&mut block);
        }
    }

    // The roofline of the trained network (module `roofline`) with the last trial's final state,
    // outside the agent's counts.
    let max_region = meter.max_insns();
    let mut overlaps = [<S as falcon_core::Scalar>::ZERO; CAPACITY];
    let roof = roofline::measure(
        &mut meter,
        agent.network().categories(),
        &env.observation().state,
        &mut overlaps,
    );

    let last_trials = if TRIALS.is_multiple_of(BLOCK) {
        BLOCK
    } else {
        TRIALS % BLOCK
    };
    say!(
        "result target={} scalar={} capacity={} trials={} last_block_success={} last_block_trials={} steps={} node_steps={} agent_insns={} env_insns={} last_block_steps={} last_block_node_steps={} last_block_agent_insns={} max_region_insns={} roofline_insns={} roofline_node_passes={} stack_peak_bytes={}",
        TARGET,
        SCALAR_NAME,
        CAPACITY,
        TRIALS,
        last.success,
        last_trials,
        steps,
        node_steps,
        meter.insns(agent_ticks),
        meter.insns(env_ticks),
        last.steps,
        last.node_steps,
        meter.insns(last.agent_ticks),
        max_region,
        roof.insns,
        roof.node_passes,
        stack_peak()
    );
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    say!("error: HardFault at pc={}", frame.pc());
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    match info.location() {
        Some(at) => say!("error: panic at {}:{}", at.file(), at.line()),
        None => say!("error: panic"),
    }
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}
