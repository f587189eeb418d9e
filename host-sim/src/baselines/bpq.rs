//! BP-Q: Q-learning with a backpropagation network as the function approximator (TNN08 §VI-D,
//! §7.6).
//!
//! | item | value | source |
//! |---|---|---|
//! | inputs | 18: 5 sonar readings (not complement coded), 8 one-hot relative bearing, 5 one-hot action | \[S\] |
//! | hidden units | 36 | \[S\] (best of 24, 36, 48) |
//! | output | 1 unit, Q(s, a) / (1 + γ) | \[S\] one output; the scale is ours (module `baselines`) |
//! | units | symmetric sigmoid `2/(1 + e^(−z)) − 1` on hidden and output units | \[S\]; the form is the lab's |
//! | biases | on hidden and output units | \[R\] the lab's BP layers carry a bias unit |
//! | learning rate η | **0.1** | \[S\] gives 0.3, the best of 0.1–0.3 *in the paper's implementation*; here 0.3 fails in most runs (`docs/experiments.md`) |
//! | momentum | 0.5 | \[S\] |
//! | initial weights | uniform in [−0.5, 0.5] | \[S\] |
//! | training | one online gradient step per sense-act-learn step on ½(target − output)² | \[S\]\[R\] |
//! | target | the Q-learning rule `Q + α·(r + γ·max_{a' valid} Q(s', a') − Q)`, α = 0.5; `r + γ·M` in place of the bracketed value after a terminal step (M = 1 target, 0 mine) | \[S\] "standard Q-learning rule"; α is TD-FALCON's TD rate (Table II); \[R\] grounding |
//! | discount γ | the config's: 0.9 delayed, 0.5 immediate | \[R\] the lab's BP-Q port uses the same pair |
//! | policy | ε-greedy over the valid actions, ε 0.5 → −0.00001 per trial → floor 0.005 | \[S\]\[R\] |
//!
//! Why η is 0.1 and not the paper's 0.3, with the runs of both and of logistic units, is
//! measured in `docs/experiments.md` (section BP-Q). [`Activation::Logistic`] and
//! [`BpqParams::learning_rate`] give the paper's variants.
//!
//! Per step the network evaluates every valid action of the current state (to act) and of the
//! next state (for the max), then trains on the executed pair. The state part of the hidden
//! units' net input is computed once per state and the action adds one weight column, so a
//! state's five Q values cost one 13 × 36 product plus 5 × 36 sigmoids.
//!
//! The initial weights are drawn on the first `act`: the hidden layer row by row (18 input
//! weights, then the bias, per hidden unit), then the output layer (36 weights, then the bias).

use falcon_core::policy::{EpsilonSchedule, greedy, select};
use falcon_core::{Config, Exploration};
use rand_pcg::Pcg32;

use super::{Activation, MAX_ACTIONS, Mlp, Successor, valid_values};
use crate::learner::{After, Learner, LearnerStats, View};
use crate::task::{Inputs, TaskKind};

/// The most state inputs a task gives the network.
const MAX_STATE_INPUTS: usize = 128;

/// The parameters of [`BpQ`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BpqParams {
    /// Hidden units.
    pub hidden: usize,
    /// Learning rate η.
    pub learning_rate: f64,
    /// Momentum factor.
    pub momentum: f64,
    /// Initial weights are uniform in `[−init_range, init_range]`.
    pub init_range: f64,
    /// TD learning rate α of the Q-learning rule: the network is trained toward
    /// `Q + α·(y − Q)`, `y` the one-step return.
    pub td_rate: f64,
    /// Discount γ.
    pub discount: f64,
    /// Next-state value after reaching the target.
    pub success_value: f64,
    /// Next-state value after a mine.
    pub failure_value: f64,
    /// Q = `value_scale` × network output.
    pub value_scale: f64,
    /// The unit function of the hidden and output units.
    pub activation: Activation,
    /// The exploration policy and its ε schedule.
    pub exploration: Exploration,
    /// How the network reads the task's state.
    pub inputs: Inputs,
    /// The task's number of actions.
    pub actions: usize,
}

impl BpqParams {
    /// The ε schedule of BP-Q (§7.6): start 0.5, decay 0.00001 per trial, floor 0.005.
    pub const EXPLORATION: Exploration = Exploration::EpsilonGreedy {
        start: 0.5,
        decay: 0.00001,
        min: 0.005,
    };

    /// The paper's BP-Q with the discount and terminal values of `config`, for `task`.
    pub fn from_config(config: &Config, task: TaskKind) -> Self {
        let td = &config.params().td;
        let discount = f64::from(td.discount);
        Self {
            hidden: 36,
            learning_rate: 0.1,
            momentum: 0.5,
            init_range: 0.5,
            td_rate: f64::from(td.learning_rate),
            discount,
            success_value: f64::from(td.success_value),
            failure_value: f64::from(td.failure_value),
            value_scale: 1.0 + discount,
            activation: Activation::Symmetric,
            exploration: Self::EXPLORATION,
            inputs: task.inputs(),
            actions: task.shape().1,
        }
    }

    /// Network inputs: the state inputs, then the one-hot action.
    pub fn network_inputs(&self) -> usize {
        self.inputs.count() + self.actions
    }

    /// The size of the network.
    pub fn model_size(&self) -> super::ModelSize {
        let inputs = self.network_inputs();
        let parameters = self.hidden * (inputs + 1) + self.hidden + 1;
        super::ModelSize {
            units: self.hidden,
            unit: "hidden units",
            parameters,
            description: format!("{inputs}-{}-1 MLP, {parameters} weights", self.hidden),
        }
    }
}

/// The BP-Q learner.
#[derive(Debug, Clone)]
pub struct BpQ {
    params: BpqParams,
    net: Mlp,
    initialized: bool,
    epsilon: EpsilonSchedule,
    /// Input of the last executed (state, action) pair, if `has_last`.
    last: Vec<f64>,
    has_last: bool,
    hidden: Vec<f64>,
    base: Vec<f64>,
    out: [f64; 1],
    updates: u64,
}

impl BpQ {
    /// A learner with all weights 0; the first `act` draws them.
    pub fn new(params: BpqParams) -> Self {
        Self {
            params,
            net: Mlp::new(params.network_inputs(), params.hidden, 1, true)
                .with_activation(params.activation),
            initialized: false,
            epsilon: EpsilonSchedule::new(&params.exploration),
            last: vec![0.0; params.network_inputs()],
            has_last: false,
            hidden: vec![0.0; params.hidden],
            base: vec![0.0; params.hidden],
            out: [0.0],
            updates: 0,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &BpqParams {
        &self.params
    }

    /// The network.
    pub fn network(&self) -> &Mlp {
        &self.net
    }

    /// The current ε.
    pub fn epsilon(&self) -> f32 {
        self.epsilon.value()
    }

    /// Gradient steps taken so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The network input of `state` with action `action`, written into `x` (of
    /// [`BpqParams::network_inputs`] values).
    pub fn input(state: &[f64], action: usize, x: &mut [f64]) {
        x.fill(0.0);
        x[..state.len()].copy_from_slice(state);
        x[state.len() + action] = 1.0;
    }

    /// The state inputs of `view`, in the first `params.inputs.count()` values.
    fn state_inputs(&self, view: View<'_>) -> [f64; MAX_STATE_INPUTS] {
        let mut s = [0.0; MAX_STATE_INPUTS];
        self.params.inputs.write(view.state, &mut s);
        s
    }

    /// Q(s, a) for every action (valid or not) of `view` (all 0 before the first `act`), in
    /// the first `actions` values.
    pub fn q_values(&mut self, view: View<'_>) -> [f64; MAX_ACTIONS] {
        let s = self.state_inputs(view);
        self.q_of_state(&s[..self.params.inputs.count()])
    }

    /// Q(s, ·): the state part of the hidden net inputs once, then one column per action.
    fn q_of_state(&mut self, s: &[f64]) -> [f64; MAX_ACTIONS] {
        let state_inputs = s.len();
        let inputs = self.params.network_inputs();
        let stride = inputs + 1;
        let w1 = self.net.hidden_weights();
        for (j, base) in self.base.iter_mut().enumerate() {
            let row = &w1[j * stride..(j + 1) * stride];
            let mut z = row[inputs];
            for (w, x) in row[..state_inputs].iter().zip(s) {
                z += w * x;
            }
            *base = z;
        }
        let w2 = self.net.output_weights();
        let h = self.params.hidden;
        let f = self.params.activation;
        let mut q = [0.0; MAX_ACTIONS];
        for (a, qa) in q[..self.params.actions].iter_mut().enumerate() {
            let mut z = w2[h];
            for (j, base) in self.base.iter().enumerate() {
                let hj = f.apply(base + w1[j * stride + state_inputs + a]);
                z += w2[j] * hj;
            }
            *qa = self.params.value_scale * f.apply(z);
        }
        q
    }

    /// max over the valid actions of Q(s', a').
    fn max_q(&mut self, view: View<'_>) -> f64 {
        let q = self.q_values(view);
        (0..self.params.actions)
            .filter(|&a| view.is_valid(a))
            .map(|a| q[a])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The choice in `view`: by the exploration policy, or the greedy one (exact ties drawn
    /// from `rng`); remembers the input for `learn`.
    fn choose(&mut self, view: View<'_>, explore: bool, rng: &mut Pcg32) -> usize {
        if !self.initialized {
            self.net.randomize(self.params.init_range, rng);
            self.initialized = true;
        }
        let s = self.state_inputs(view);
        let s = &s[..self.params.inputs.count()];
        let q = self.q_of_state(s);
        let actions = self.params.actions;
        let values = valid_values(view, &q[..actions]);
        let action = if explore {
            select(
                &self.params.exploration,
                self.epsilon.value(),
                &values[..actions],
                rng,
            )
        } else {
            greedy(&values[..actions], rng)
        }
        .expect("the tasks always offer a valid action");
        Self::input(s, action, &mut self.last);
        self.has_last = true;
        action
    }
}

impl Learner for BpQ {
    fn begin_trial(&mut self, _start_reward: f32) {}

    fn act(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize {
        self.choose(view, true, rng)
    }

    fn act_greedy(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize {
        let action = self.choose(view, false, rng);
        self.has_last = false;
        action
    }

    fn learn(&mut self, reward: f32, after: After<'_>, _rng: &mut Pcg32) {
        if !std::mem::take(&mut self.has_last) {
            return;
        }
        let p = self.params;
        let next = match super::successor(after, p.success_value, p.failure_value) {
            Successor::Grounded(m) => m,
            Successor::Bootstrap(view) => self.max_q(view),
        };
        let (lo, hi) = p.activation.range();
        let ret = ((f64::from(reward) + p.discount * next) / p.value_scale).clamp(lo, hi);
        let x = std::mem::take(&mut self.last);
        self.net.forward(&x, &mut self.hidden, &mut self.out);
        // Toward Q + α·(y − Q): the error is α·(Q − y) (in output units).
        let d_out = [p.td_rate * (self.out[0] - ret)];
        self.net.train(
            &x,
            &self.hidden,
            &self.out,
            &d_out,
            p.learning_rate,
            p.momentum,
        );
        self.last = x;
        self.updates += 1;
    }

    fn end_trial(&mut self) {
        self.epsilon.decay();
        self.has_last = false;
    }

    fn stats(&self) -> LearnerStats {
        LearnerStats {
            nodes: self.params.hidden,
            ..LearnerStats::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::ndp::state_inputs;
    use crate::learner::testing::{after, view};
    use falcon_core::Params;
    use falcon_tasks::minefield::{Config as FieldConfig, Minefield, RewardScheme, Step};
    use rand_core::SeedableRng;

    fn input(s: &[f64], a: usize) -> Vec<f64> {
        let mut x = vec![0.0; s.len() + 5];
        BpQ::input(s, a, &mut x);
        x
    }

    fn params() -> BpqParams {
        BpqParams::from_config(
            &Params::delayed_reward().check().unwrap(),
            TaskKind::Minefield,
        )
    }

    #[test]
    fn defaults_are_the_papers() {
        let p = params();
        assert_eq!(
            (p.hidden, p.learning_rate, p.momentum, p.init_range),
            (36, 0.1, 0.5, 0.5)
        );
        assert_eq!(p.activation, Activation::Symmetric);
        assert_eq!(p.discount, 0.9f32 as f64);
        assert_eq!(p.exploration, BpqParams::EXPLORATION);
        let size = p.model_size();
        assert_eq!((size.units, size.parameters), (36, 36 * 19 + 37));
        let imm = BpqParams::from_config(
            &Params::immediate_reward().check().unwrap(),
            TaskKind::Minefield,
        );
        assert_eq!(imm.discount, 0.5);
        assert_eq!(imm.value_scale, 1.5);
    }

    /// The shared-state evaluation equals a plain forward pass of each (state, action) input.
    #[test]
    fn fast_q_values_equal_the_forward_pass() {
        for activation in [Activation::Symmetric, Activation::Logistic] {
            let mut rng = Pcg32::seed_from_u64(1);
            let mut agent = BpQ::new(BpqParams {
                activation,
                ..params()
            });
            let env = Minefield::new(FieldConfig::default(), 2).unwrap();
            let obs = env.observation();
            agent.act(view(&obs), &mut rng);
            let q = agent.q_values(view(&obs));
            let s = state_inputs(&obs);
            for (a, qa) in q[..5].iter().enumerate() {
                let mut hidden = vec![0.0; 36];
                let mut out = [0.0];
                agent
                    .network()
                    .forward(&input(&s, a), &mut hidden, &mut out);
                assert!((qa - agent.params().value_scale * out[0]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn initial_weights_lie_in_range() {
        let mut rng = Pcg32::seed_from_u64(1);
        let mut agent = BpQ::new(params());
        let env = Minefield::new(FieldConfig::default(), 2).unwrap();
        agent.act(view(&env.observation()), &mut rng);
        let net = agent.network();
        let all: Vec<f64> = net
            .hidden_weights()
            .iter()
            .chain(net.output_weights())
            .copied()
            .collect();
        assert_eq!(all.len(), 36 * 19 + 37);
        assert!(all.iter().all(|w| (-0.5..0.5).contains(w)));
        assert!(all.iter().any(|w| *w < -0.4) && all.iter().any(|w| *w > 0.4));
    }

    /// Repeated terminal updates drive Q(s, a) to the grounded target, r + γ·M.
    #[test]
    fn learns_a_terminal_target() {
        let mut rng = Pcg32::seed_from_u64(7);
        let mut p = params();
        p.exploration = Exploration::Greedy;
        let mut agent = BpQ::new(p);
        let env = Minefield::new(FieldConfig::default(), 3).unwrap();
        let obs = env.observation();
        let mut action = 0;
        for _ in 0..300 {
            action = agent.act(view(&obs), &mut rng);
            let step = Step {
                observation: obs,
                reward: 0.0,
                terminated: true,
                truncated: false,
                outcome: Some(falcon_tasks::minefield::Outcome::Mine),
            };
            agent.learn(step.reward, after(&step), &mut rng);
        }
        let q = agent.q_values(view(&obs));
        assert!(q[action].abs() < 0.05, "Q after mines: {q:?}");
    }

    fn run(seed: u64, trials: u32) -> (Vec<usize>, Vec<f64>) {
        let field = FieldConfig {
            reward: RewardScheme::Delayed,
            ..FieldConfig::default()
        };
        let mut env = Minefield::new(field, seed).unwrap();
        let mut rng = Pcg32::seed_from_u64(seed ^ 99);
        let mut agent = BpQ::new(params());
        let actions = crate::learner::testing::play(&mut agent, &mut env, &mut rng, trials);
        let w = agent.network().hidden_weights().to_vec();
        (actions, w)
    }

    #[test]
    fn deterministic_for_a_seed() {
        let a = run(5, 30);
        let b = run(5, 30);
        assert_eq!(a, b);
        let c = run(6, 30);
        assert_ne!(a.1, c.1);
    }

    #[test]
    fn epsilon_decays_per_trial_to_the_floor() {
        let mut agent = BpQ::new(params());
        assert_eq!(agent.epsilon(), 0.5);
        agent.end_trial();
        assert!((agent.epsilon() - 0.49999).abs() < 1e-6);
        for _ in 0..60_000 {
            agent.end_trial();
        }
        assert_eq!(agent.epsilon(), 0.005);
    }
}
