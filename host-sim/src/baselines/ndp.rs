//! Direct neural dynamic programming (Si, Yang & Liu 2004): action-dependent heuristic dynamic
//! programming (ADHDP) as TNN08 §VI-E adapted it to the minefield.
//!
//! Two networks:
//!
//! - the **action network** maps the state `x(t)` (5 sonar readings, 8 one-hot bearing) to one
//!   output per move, `u(t) ∈ (−1, 1)^5`; the vehicle takes the valid move of largest output
//!   (exact ties at random), i.e. the choice is restricted to the valid moves \[S\];
//! - the **critic network** takes `x(t)` and an action vector and estimates the reward-to-go
//!   `J(t)`. When the action network learns, the critic is fed the action network's outputs [S:
//!   "the output of the action network feeds directly into the input layer of the critic
//!   network"]; when the critic learns from the step just taken, it is fed the executed move as a
//!   ±1 one-hot vector, as the lab's code does in its `act` ([`CriticInput::ExecutedAction`],
//!   the default; Si et al.'s original feeds the outputs there too,
//!   [`CriticInput::ActionOutputs`]).
//!
//! Learning after each step, in this order:
//!
//! 1. `J(t+1)`: 1 if the move reached the target, 0 if it hit a mine \[S\], otherwise the critic's
//!    estimate at the next state for the move the action network picks there (the mean over
//!    exact ties; with [`CriticInput::ActionOutputs`], for the outputs there). A timeout
//!    bootstraps.
//! 2. **Critic**: gradient steps on `½ e_c²`, `e_c = J(t) − (r(t) + γ·J(t+1))` — the *next*
//!    reward-to-go, as the paper changed it from the original's `J(t−1)` form \[S\]. One step, then
//!    more while `½ e_c² > T_c`, at most `N_c` steps in all.
//! 3. **Action network**: with the critic fixed, gradient steps on `½ e_a²`,
//!    `e_a = J(t) − U_c`, back-propagated through the critic into its action inputs and on into
//!    the action network; `U_c` is the largest reward-to-go. One step, then more while
//!    `½ e_a² > T_a`, at most `N_a` steps.
//!
//! No exploration is added: the paper tried ε-greedy exploration and bias units and found them
//! "not necessary" \[S\], so the networks have no biases and the policy is greedy (both are
//! available as options, [`NdpParams::exploration`] and [`NdpParams::bias`]).
//!
//! | item | value | source |
//! |---|---|---|
//! | action network | 13-24-5, no biases, symmetric sigmoid | \[S\] 5 outputs; \[R\] lab DNDP: 24 hidden, no biases |
//! | critic network | (13 + 5)-24-1, no biases, symmetric sigmoid | \[R\] lab DNDP |
//! | initial weights | uniform in [−1, 1] | \[R\] lab DNDP |
//! | `N_c`, `T_c`, `N_a`, `T_a` | 10, 0.05, 20, 0.005 | \[R\] lab DNDP (Si et al.'s code: 50, 0.05, 100, 0.005) |
//! | `U_c` | 1 (the top of the critic's output range) | \[R\] lab `rs = 1`; \[Si\] `U_c` |
//! | learning rates | critic 0.1, action 0.1, constant | ours; measured against alternatives (`docs/experiments.md`) |
//! | discount γ | the config's: 0.9 delayed, 0.5 immediate | ours (the lab's DNDP used 0.95) |
//! | critic input when it learns | the executed move, ±1 one-hot | \[R\] the lab's `act`; [`CriticInput::ActionOutputs`] (Si's) measured as the alternative |
//! | value scale | `J = (1 + γ) × critic output` | ours (module `baselines`) |
//!
//! The paper reports that direct NDP converges only in some runs: the action network's outputs
//! saturate at ±1, which stops its learning. This implementation shows the same; the runs, and
//! the alternatives to the learning rates and the critic's input that were measured, are in
//! `docs/experiments.md` (section Direct NDP).
//!
//! The initial weights are drawn on the first `act`: the action network (hidden layer row by row,
//! then output layer), then the critic the same way.

use falcon_core::policy::{EpsilonSchedule, greedy, select};
use falcon_core::{Config, Exploration};
use falcon_tasks::minefield::{ACTIONS, BEARINGS, Observation, SONARS};
use rand_pcg::Pcg32;

use super::{Mlp, Successor, symmetric_sigmoid, symmetric_sigmoid_slope, valid_values};
use crate::learner::{After, Learner, LearnerStats, View};
use crate::task::Inputs;

/// State inputs of both networks: the 5 sonar readings (not complement coded) and the one-hot
/// bearing ([`Inputs::Minefield`]).
pub const STATE_INPUTS: usize = SONARS + BEARINGS;

/// The state inputs of a minefield observation.
pub fn state_inputs(observation: &Observation) -> [f64; STATE_INPUTS] {
    let mut x = [0.0; STATE_INPUTS];
    Inputs::Minefield.write(&observation.state, &mut x);
    x
}

/// The minefield observation a view of the minefield holds (direct NDP runs on the minefield
/// only: its networks have the minefield's shape).
fn observation(view: View<'_>) -> Observation {
    Observation {
        state: view
            .state
            .try_into()
            .expect("direct NDP runs on the minefield"),
        valid: view.valid as u8,
    }
}

/// Critic inputs: the state, then the five action values.
pub const CRITIC_INPUTS: usize = STATE_INPUTS + ACTIONS;

/// What the critic sees as the action of the step it learns from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CriticInput {
    /// The action network's outputs `u(t)` (Si et al.'s original). `J(t+1)` uses the outputs at
    /// the next state.
    ActionOutputs,
    /// The executed move as a ±1 one-hot vector (the lab code's `act`; the default); `J(t+1)`
    /// uses the move the action network picks at the next state (the mean over exact ties). The
    /// action network is still trained through the critic at its own outputs.
    ExecutedAction,
}

/// A learning rate that drops by `by` every `every` learning steps, down to `floor`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateDecay {
    /// Learning steps between drops.
    pub every: u32,
    /// The drop.
    pub by: f64,
    /// The lowest rate.
    pub floor: f64,
}

/// The parameters of [`DirectNdp`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NdpParams {
    /// Hidden units of the action network.
    pub action_hidden: usize,
    /// Hidden units of the critic.
    pub critic_hidden: usize,
    /// Initial weights are uniform in `[−init_range, init_range]`.
    pub init_range: f64,
    /// Bias units in both networks.
    pub bias: bool,
    /// Critic learning rate.
    pub critic_rate: f64,
    /// Action-network learning rate.
    pub action_rate: f64,
    /// Optional decay of the critic rate.
    pub critic_decay: Option<RateDecay>,
    /// Optional decay of the action rate.
    pub action_decay: Option<RateDecay>,
    /// `N_c`: most critic steps per learning step.
    pub critic_cycles: u32,
    /// `N_a`: most action-network steps per learning step.
    pub action_cycles: u32,
    /// `T_c`: extra critic steps only while `½ e_c²` exceeds this.
    pub critic_tolerance: f64,
    /// `T_a`: extra action steps only while `½ e_a²` exceeds this.
    pub action_tolerance: f64,
    /// `U_c` in critic-output units.
    pub objective: f64,
    /// Discount γ.
    pub discount: f64,
    /// `J(t+1)` after reaching the target.
    pub success_value: f64,
    /// `J(t+1)` after a mine.
    pub failure_value: f64,
    /// `J` = `value_scale` × critic output.
    pub value_scale: f64,
    /// The critic's action input.
    pub critic_input: CriticInput,
    /// How the move is chosen from the action network's outputs: greedy (the paper's), or an
    /// ε-greedy alternative (the paper tried one and dropped it).
    pub exploration: Exploration,
}

impl NdpParams {
    /// The defaults (module docs) with the discount and terminal values of `config`.
    pub fn from_config(config: &Config) -> Self {
        let td = &config.params().td;
        let discount = f64::from(td.discount);
        Self {
            action_hidden: 24,
            critic_hidden: 24,
            init_range: 1.0,
            bias: false,
            critic_rate: 0.1,
            action_rate: 0.1,
            critic_decay: None,
            action_decay: None,
            critic_cycles: 10,
            action_cycles: 20,
            critic_tolerance: 0.05,
            action_tolerance: 0.005,
            objective: 1.0,
            discount,
            success_value: f64::from(td.success_value),
            failure_value: f64::from(td.failure_value),
            value_scale: 1.0 + discount,
            critic_input: CriticInput::ExecutedAction,
            exploration: Exploration::Greedy,
        }
    }

    /// The lab code's learning-rate schedule: both rates start at 0.2 and drop by 0.01 every
    /// 500 (critic) and 1000 (action) learning steps, down to 0.01.
    pub fn with_lab_rates(mut self) -> Self {
        self.critic_rate = 0.2;
        self.action_rate = 0.2;
        self.critic_decay = Some(RateDecay {
            every: 500,
            by: 0.01,
            floor: 0.01,
        });
        self.action_decay = Some(RateDecay {
            every: 1000,
            by: 0.01,
            floor: 0.01,
        });
        self
    }

    /// The size of both networks.
    pub fn model_size(&self) -> super::ModelSize {
        let b = usize::from(self.bias);
        let action = self.action_hidden * (STATE_INPUTS + b) + ACTIONS * (self.action_hidden + b);
        let critic = self.critic_hidden * (CRITIC_INPUTS + b) + self.critic_hidden + b;
        super::ModelSize {
            units: self.action_hidden + self.critic_hidden,
            unit: "hidden units",
            parameters: action + critic,
            description: format!(
                "action {STATE_INPUTS}-{}-{ACTIONS} + critic {CRITIC_INPUTS}-{}-1, {} weights",
                self.action_hidden,
                self.critic_hidden,
                action + critic
            ),
        }
    }
}

/// Counters of a [`DirectNdp`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NdpCounters {
    /// Learning steps.
    pub learn_steps: u64,
    /// Critic gradient steps.
    pub critic_passes: u64,
    /// Action-network gradient steps.
    pub action_passes: u64,
}

/// The direct NDP learner.
#[derive(Debug, Clone)]
pub struct DirectNdp {
    params: NdpParams,
    action: Mlp,
    critic: Mlp,
    initialized: bool,
    critic_rate: f64,
    action_rate: f64,
    /// The state, action-network outputs and move of the last `act`.
    last: Option<([f64; STATE_INPUTS], [f64; ACTIONS], usize)>,
    hidden_a: Vec<f64>,
    hidden_c: Vec<f64>,
    critic_base: Vec<f64>,
    epsilon: EpsilonSchedule,
    counters: NdpCounters,
}

impl DirectNdp {
    /// A learner with all weights 0; the first `act` draws them.
    pub fn new(params: NdpParams) -> Self {
        Self {
            params,
            action: Mlp::new(STATE_INPUTS, params.action_hidden, ACTIONS, params.bias),
            critic: Mlp::new(CRITIC_INPUTS, params.critic_hidden, 1, params.bias),
            initialized: false,
            critic_rate: params.critic_rate,
            action_rate: params.action_rate,
            last: None,
            hidden_a: vec![0.0; params.action_hidden],
            hidden_c: vec![0.0; params.critic_hidden],
            critic_base: vec![0.0; params.critic_hidden],
            epsilon: EpsilonSchedule::new(&params.exploration),
            counters: NdpCounters::default(),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &NdpParams {
        &self.params
    }

    /// The counters.
    pub fn counters(&self) -> NdpCounters {
        self.counters
    }

    /// The action network.
    pub fn action_network(&self) -> &Mlp {
        &self.action
    }

    /// The critic.
    pub fn critic_network(&self) -> &Mlp {
        &self.critic
    }

    /// The action network's outputs at `observation`.
    pub fn action_outputs(&mut self, observation: &Observation) -> [f64; ACTIONS] {
        let x = state_inputs(observation);
        let mut u = [0.0; ACTIONS];
        self.action.forward(&x, &mut self.hidden_a, &mut u);
        u
    }

    /// The critic's `J` (in value units) of each move of `observation` given as the ±1 one-hot
    /// action input (what [`CriticInput::ExecutedAction`] trains it on).
    pub fn critic_values(&mut self, observation: &Observation) -> [f64; ACTIONS] {
        let x = state_inputs(observation);
        let mut q = [0.0; ACTIONS];
        for (a, qa) in q.iter_mut().enumerate() {
            *qa = self.j(&x, &executed(a));
        }
        q
    }

    /// The critic's `J` (in value units) at state inputs `x` with action inputs `c`.
    fn j(&mut self, x: &[f64; STATE_INPUTS], c: &[f64; ACTIONS]) -> f64 {
        let y = critic_input(x, c);
        let mut o = [0.0];
        self.critic.forward(&y, &mut self.hidden_c, &mut o);
        self.params.value_scale * o[0]
    }

    /// `J(t+1)` estimated at the next observation.
    fn next_j(&mut self, observation: &Observation) -> f64 {
        let x = state_inputs(observation);
        let mut u = [0.0; ACTIONS];
        self.action.forward(&x, &mut self.hidden_a, &mut u);
        match self.params.critic_input {
            CriticInput::ActionOutputs => self.j(&x, &u),
            CriticInput::ExecutedAction => {
                let best = observation
                    .valid_actions()
                    .map(|a| u[a])
                    .fold(f64::NEG_INFINITY, f64::max);
                let (mut sum, mut n) = (0.0, 0.0);
                for a in observation.valid_actions().filter(|&a| u[a] == best) {
                    sum += self.j(&x, &executed(a));
                    n += 1.0;
                }
                sum / n
            }
        }
    }

    /// The critic's hidden net inputs from the state part of its input (and the biases).
    fn critic_base(&mut self, x: &[f64; STATE_INPUTS]) {
        let b = usize::from(self.params.bias);
        let stride = CRITIC_INPUTS + b;
        let w1 = self.critic.hidden_weights();
        for (j, base) in self.critic_base.iter_mut().enumerate() {
            let row = &w1[j * stride..(j + 1) * stride];
            let mut z = if b == 1 { row[CRITIC_INPUTS] } else { 0.0 };
            for (w, xi) in row[..STATE_INPUTS].iter().zip(x) {
                z += w * xi;
            }
            *base = z;
        }
    }

    /// The critic output (in output units) at the state of the last [`Self::critic_base`] and
    /// action inputs `c`; fills the critic's hidden activations.
    fn critic_at(&mut self, c: &[f64; ACTIONS]) -> f64 {
        let b = usize::from(self.params.bias);
        let stride = CRITIC_INPUTS + b;
        let w1 = self.critic.hidden_weights();
        for (j, h) in self.hidden_c.iter_mut().enumerate() {
            let row = &w1[j * stride + STATE_INPUTS..j * stride + CRITIC_INPUTS];
            let mut z = self.critic_base[j];
            for (w, ck) in row.iter().zip(c) {
                z += w * ck;
            }
            *h = symmetric_sigmoid(z);
        }
        let w2 = self.critic.output_weights();
        let hidden = self.params.critic_hidden;
        let mut z = if b == 1 { w2[hidden] } else { 0.0 };
        for (w, h) in w2[..hidden].iter().zip(&self.hidden_c) {
            z += w * h;
        }
        symmetric_sigmoid(z)
    }

    /// ∂(½ e²)/∂c for the critic output `o` of the last [`Self::critic_at`] and error `e`.
    fn critic_action_gradient(&self, o: f64, e: f64) -> [f64; ACTIONS] {
        let b = usize::from(self.params.bias);
        let stride = CRITIC_INPUTS + b;
        let w1 = self.critic.hidden_weights();
        let w2 = self.critic.output_weights();
        let delta_out = e * symmetric_sigmoid_slope(o);
        let mut d_c = [0.0; ACTIONS];
        for (j, h) in self.hidden_c.iter().enumerate() {
            let delta = w2[j] * delta_out * symmetric_sigmoid_slope(*h);
            let row = &w1[j * stride + STATE_INPUTS..j * stride + CRITIC_INPUTS];
            for (g, w) in d_c.iter_mut().zip(row) {
                *g += w * delta;
            }
        }
        d_c
    }

    fn decay_rates(&mut self) {
        let n = self.counters.learn_steps;
        for (rate, decay) in [
            (&mut self.critic_rate, self.params.critic_decay),
            (&mut self.action_rate, self.params.action_decay),
        ] {
            if let Some(d) = decay
                && d.every > 0
                && n.is_multiple_of(u64::from(d.every))
                && *rate > d.floor
            {
                *rate = (*rate - d.by).max(d.floor);
            }
        }
    }
}

/// The critic input `(x, c)`.
fn critic_input(x: &[f64; STATE_INPUTS], c: &[f64; ACTIONS]) -> [f64; CRITIC_INPUTS] {
    let mut y = [0.0; CRITIC_INPUTS];
    y[..STATE_INPUTS].copy_from_slice(x);
    y[STATE_INPUTS..].copy_from_slice(c);
    y
}

/// Move `a` as a ±1 one-hot vector.
fn executed(a: usize) -> [f64; ACTIONS] {
    let mut c = [-1.0; ACTIONS];
    c[a] = 1.0;
    c
}

impl Learner for DirectNdp {
    fn begin_trial(&mut self, _start_reward: f32) {}

    fn act(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize {
        if !self.initialized {
            self.action.randomize(self.params.init_range, rng);
            self.critic.randomize(self.params.init_range, rng);
            self.initialized = true;
        }
        let observation = observation(view);
        let x = state_inputs(&observation);
        let mut u = [0.0; ACTIONS];
        self.action.forward(&x, &mut self.hidden_a, &mut u);
        let a = select(
            &self.params.exploration,
            self.epsilon.value(),
            &valid_values(view, &u)[..ACTIONS],
            rng,
        )
        .expect("the minefield always offers a valid action");
        self.last = Some((x, u, a));
        a
    }

    /// The move of the largest action-network output among the valid ones.
    fn act_greedy(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize {
        let u = self.action_outputs(&observation(view));
        greedy(&valid_values(view, &u)[..ACTIONS], rng)
            .expect("the minefield always offers a valid action")
    }

    fn learn(&mut self, reward: f32, after: After<'_>, _rng: &mut Pcg32) {
        let Some((x, u, a)) = self.last.take() else {
            return;
        };
        let p = self.params;
        let next = match super::successor(after, p.success_value, p.failure_value) {
            Successor::Grounded(m) => m,
            Successor::Bootstrap(view) => self.next_j(&observation(view)),
        };
        let target = ((f64::from(reward) + p.discount * next) / p.value_scale).clamp(-1.0, 1.0);

        // The critic, on the executed step.
        let c = match p.critic_input {
            CriticInput::ActionOutputs => u,
            CriticInput::ExecutedAction => executed(a),
        };
        let y = critic_input(&x, &c);
        let mut o = [0.0];
        for i in 0..p.critic_cycles {
            self.critic.forward(&y, &mut self.hidden_c, &mut o);
            let e = o[0] - target;
            if i > 0 && 0.5 * e * e <= p.critic_tolerance {
                break;
            }
            self.critic
                .train(&y, &self.hidden_c, &o, &[e], self.critic_rate, 0.0);
            self.counters.critic_passes += 1;
        }

        // The action network, through the fixed critic at its own outputs. The state part of
        // the critic's hidden net inputs does not change during these passes: computed once.
        self.critic_base(&x);
        let mut u_now = [0.0; ACTIONS];
        for i in 0..p.action_cycles {
            self.action.forward(&x, &mut self.hidden_a, &mut u_now);
            let j = self.critic_at(&u_now);
            let e = j - p.objective;
            if i > 0 && 0.5 * e * e <= p.action_tolerance {
                break;
            }
            let d_u = self.critic_action_gradient(j, e);
            self.action
                .train(&x, &self.hidden_a, &u_now, &d_u, self.action_rate, 0.0);
            self.counters.action_passes += 1;
        }

        self.counters.learn_steps += 1;
        self.decay_rates();
    }

    fn end_trial(&mut self) {
        self.epsilon.decay();
        self.last = None;
    }

    fn stats(&self) -> LearnerStats {
        LearnerStats {
            nodes: self.params.action_hidden + self.params.critic_hidden,
            ..LearnerStats::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learner::testing::{after, view};
    use falcon_core::Params;
    use falcon_tasks::minefield::{Config as FieldConfig, Minefield, Outcome, Step};
    use rand_core::SeedableRng;

    fn params() -> NdpParams {
        NdpParams::from_config(&Params::delayed_reward().check().unwrap())
    }

    /// One fixed state; move 2 reaches the target, every other move hits a mine. Direct NDP
    /// must come to prefer move 2, with either critic input.
    #[test]
    fn learns_the_winning_move_of_a_one_state_task() {
        for mode in [CriticInput::ExecutedAction, CriticInput::ActionOutputs] {
            let mut p = params();
            p.critic_input = mode;
            let mut agent = DirectNdp::new(p);
            let mut rng = Pcg32::seed_from_u64(11);
            let env = Minefield::new(FieldConfig::default(), 4).unwrap();
            let obs = Observation {
                valid: 0b11111,
                ..env.observation()
            };
            let mut wins = 0;
            for t in 0..400 {
                let a = agent.act(view(&obs), &mut rng);
                let (reward, outcome) = if a == 2 {
                    (1.0, Outcome::Target)
                } else {
                    (0.0, Outcome::Mine)
                };
                if t >= 300 && a == 2 {
                    wins += 1;
                }
                let step = Step {
                    observation: obs,
                    reward,
                    terminated: true,
                    truncated: false,
                    outcome: Some(outcome),
                };
                agent.learn(step.reward, after(&step), &mut rng);
                agent.end_trial();
            }
            assert_eq!(wins, 100, "{mode:?}");
            let u = agent.action_outputs(&obs);
            assert!(
                u.iter().enumerate().all(|(k, &v)| k == 2 || v < u[2]),
                "{mode:?}: {u:?}"
            );
        }
    }

    /// The critic moves J(t) toward r + γ·J(t+1).
    #[test]
    fn the_critic_learns_the_grounded_target() {
        let mut p = params();
        p.critic_input = CriticInput::ExecutedAction;
        p.action_cycles = 0;
        let mut agent = DirectNdp::new(p);
        let mut rng = Pcg32::seed_from_u64(12);
        let env = Minefield::new(FieldConfig::default(), 4).unwrap();
        let obs = env.observation();
        let mut a = 0;
        for _ in 0..200 {
            a = agent.act(view(&obs), &mut rng);
            let step = Step {
                observation: obs,
                reward: 1.0,
                terminated: true,
                truncated: false,
                outcome: Some(Outcome::Target),
            };
            agent.learn(step.reward, after(&step), &mut rng);
        }
        let x = state_inputs(&obs);
        let j = agent.j(&x, &executed(a));
        // target 1 + 0.9·1 = 1.9, i.e. critic output 1.0: the sigmoid approaches it from below.
        assert!(j > 1.75 && j < 1.9, "J = {j}");
    }

    /// The cached critic evaluation and its action gradient equal the generic network's.
    #[test]
    fn fast_critic_path_equals_the_network() {
        for bias in [false, true] {
            let mut p = params();
            p.bias = bias;
            let mut agent = DirectNdp::new(p);
            let mut rng = Pcg32::seed_from_u64(13);
            let env = Minefield::new(FieldConfig::default(), 5).unwrap();
            let obs = env.observation();
            agent.act(view(&obs), &mut rng);
            let x = state_inputs(&obs);
            let c = [0.3, -0.9, 0.1, 0.7, -0.2];
            agent.critic_base(&x);
            let o = agent.critic_at(&c);
            let g = agent.critic_action_gradient(o, o - 0.4);
            let y = critic_input(&x, &c);
            let mut hidden = vec![0.0; 24];
            let mut out = [0.0];
            agent.critic.forward(&y, &mut hidden, &mut out);
            assert!((out[0] - o).abs() < 1e-12);
            let mut d_y = [0.0; CRITIC_INPUTS];
            agent
                .critic
                .input_gradient(&hidden, &out, &[out[0] - 0.4], &mut d_y);
            for k in 0..ACTIONS {
                assert!((d_y[STATE_INPUTS + k] - g[k]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn lab_rates_decay_to_their_floor() {
        let mut agent = DirectNdp::new(params().with_lab_rates());
        for _ in 0..600 {
            agent.counters.learn_steps += 1;
            agent.decay_rates();
        }
        assert!((agent.critic_rate - 0.19).abs() < 1e-12);
        assert_eq!(agent.action_rate, 0.2);
        for _ in 0..100_000 {
            agent.counters.learn_steps += 1;
            agent.decay_rates();
        }
        assert_eq!((agent.critic_rate, agent.action_rate), (0.01, 0.01));
    }

    fn run(seed: u64, trials: u32) -> (Vec<usize>, Vec<f64>) {
        let mut env = Minefield::new(FieldConfig::default(), seed).unwrap();
        let mut rng = Pcg32::seed_from_u64(seed ^ 7);
        let mut agent = DirectNdp::new(params());
        let actions = crate::learner::testing::play(&mut agent, &mut env, &mut rng, trials);
        (actions, agent.critic_network().hidden_weights().to_vec())
    }

    #[test]
    fn deterministic_for_a_seed() {
        assert_eq!(run(3, 20), run(3, 20));
        assert_ne!(run(3, 20).1, run(4, 20).1);
    }

    #[test]
    fn model_size_counts_both_networks() {
        let s = params().model_size();
        assert_eq!(s.units, 48);
        assert_eq!(s.parameters, 13 * 24 + 5 * 24 + 18 * 24 + 24);
    }
}
