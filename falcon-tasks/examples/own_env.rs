//! A task of your own: a room thermostat as an [`Env`], checked with [`check_env`] and learned
//! by a TD-FALCON agent. `cargo run -p falcon-tasks --example own_env --release`
//!
//! The room loses heat to a 10 °C outside, `T ← T + heat − 0.1 · (T − 10)`, with the heater off,
//! low (+1.2 °C per step) or high (+3). An episode starts between 10 and 23 °C and succeeds in
//! the comfort band 20.5-21 °C; 23 °C trips the over-temperature cutout (a failure); 12 steps
//! without either are a timeout. High heat overshoots the band, and so does cooling from above
//! it: the agent must learn when to heat fast, when slowly and when not at all.

use falcon_core::{ActionSet, Exploration, Next, Params, TdFalcon};
use falcon_tasks::env::{BoxEncoding, Env, Step, StepError, check_env};
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg32;

const HEAT: [f64; 3] = [0.0, 1.2, 3.0]; // off, low, high (°C per step)
const BAND: (f64, f64) = (20.5, 21.0);
const CUTOUT: f64 = 23.0;
const MAX_STEPS: u32 = 12;
/// The temperature complement coded over 10-23 °C: two values.
const ENCODING: BoxEncoding<1> = BoxEncoding {
    low: [10.0],
    high: [CUTOUT],
};

#[derive(Debug)]
struct Thermostat {
    rng: Pcg32,
    temperature: f64,
    steps: u32,
    end: Option<bool>, // Some(success) once the episode has ended
}

impl Env for Thermostat {
    type Observation = f64;
    const STATE_DIM: usize = 2;
    const ACTIONS: usize = 3;

    fn reset(&mut self, seed: Option<u64>) -> f64 {
        if let Some(seed) = seed {
            self.rng = Pcg32::seed_from_u64(seed);
        }
        let u = f64::from(self.rng.next_u32()) / 4_294_967_296.0;
        (self.temperature, self.steps, self.end) = (10.0 + 13.0 * u, 0, None);
        self.temperature
    }

    fn step(&mut self, action: usize) -> Result<Step<f64>, StepError> {
        if self.end.is_some() {
            return Err(StepError::EpisodeOver);
        }
        let heat = *HEAT.get(action).ok_or(StepError::InvalidAction)?;
        let t = self.temperature + heat - 0.1 * (self.temperature - 10.0);
        (self.temperature, self.steps) = (t, self.steps + 1);
        let (comfortable, cutout) = ((BAND.0..=BAND.1).contains(&t), t >= CUTOUT);
        let (terminated, truncated) = (comfortable || cutout, self.steps >= MAX_STEPS);
        let truncated = truncated && !terminated;
        if terminated || truncated {
            self.end = Some(comfortable);
        }
        // 1 in the band, −1 at the cutout, 0 otherwise.
        let reward = f64::from(u8::from(comfortable)) - f64::from(u8::from(cutout));
        let valid = self.valid();
        Ok(Step {
            observation: t,
            reward,
            terminated,
            truncated,
            valid,
        })
    }

    fn valid(&self) -> u32 {
        0b111
    }

    fn encode(&self, observation: &f64, state: &mut [f32]) {
        ENCODING.encode(&[*observation], state);
    }

    fn is_success(&self) -> bool {
        self.end == Some(true)
    }

    /// 1 in the band, else 0 (the cutout's −1 too: `Next::Failure`'s terminal value 0 says it).
    fn falcon_reward(&self, step: &Step<f64>) -> f32 {
        if step.reward > 0.0 { 1.0 } else { 0.0 }
    }
}

const BLOCK: u32 = 300; // trials per line of the report: success rate, steps per trial

fn main() -> Result<(), falcon_core::Error> {
    let mut env = Thermostat {
        rng: Pcg32::seed_from_u64(0),
        temperature: 0.0,
        steps: 0,
        end: None,
    };
    let report = check_env(&mut env, 7, 200, MAX_STEPS).expect("the thermostat keeps the contract");
    let (won, of) = (report.successes, report.episodes);
    println!("check_env passed; a random policy succeeded in {won} of {of} episodes");

    let mut params = Params::delayed_reward();
    // A node spans at most 1 − 0.97 of the 13 °C range: 0.39 °C, finer than the band.
    params.vigilance[0] = 0.97;
    params.exploration = Exploration::EpsilonGreedy {
        start: 0.5,
        decay: 0.5 / 1500.0,
        min: 0.0,
    };
    let mut agent = TdFalcon::<f32, 2, 3, 256>::new(&params.check()?);
    let mut rng = Pcg32::seed_from_u64(1);
    let (mut state, mut after) = ([0.0f32; 2], [0.0f32; 2]);
    let (mut successes, mut steps) = (0, 0);
    for trial in 1..=10 * BLOCK {
        let first = env.reset(None);
        env.encode(&first, &mut state);
        loop {
            let action = agent.act(&state, ActionSet::from_mask(env.valid()), &mut rng)?;
            let step = env.step(action).expect("a valid action, a running episode");
            env.encode(&step.observation, &mut after);
            let next = {
                let (state, valid) = (&after[..], ActionSet::from_mask(step.valid));
                match (step.terminated, step.truncated) {
                    (true, _) if env.is_success() => Next::Success,
                    (true, _) => Next::Failure,
                    (false, true) => Next::Truncated { state, valid },
                    (false, false) => Next::Continue { state, valid },
                }
            };
            agent.learn(env.falcon_reward(&step), next, &mut rng)?;
            steps += 1;
            if step.is_done() {
                successes += u32::from(env.is_success());
                break;
            }
            state = after;
        }
        agent.end_trial();
        if trial % BLOCK == 0 {
            let rate = 100.0 * f64::from(successes) / f64::from(BLOCK);
            let length = f64::from(steps) / f64::from(BLOCK);
            let nodes = agent.network().len();
            println!("{trial:>4} trials: success {rate:>5.1}%, {length:.1} steps, {nodes} nodes");
            (successes, steps) = (0, 0);
        }
    }
    Ok(())
}
