//! The paper's gradient-descent baselines and a table-lookup learner, on the same minefield and
//! behind the same [`Learner`] trait as the FALCON agents (§7.6, TNN08 §VI-D/E, §VII-A).
//!
//! - [`bpq::BpQ`] (`--agent bpq`): Q-learning with an 18-36-1 backpropagation network;
//! - [`ndp::DirectNdp`] (`--agent ndp`): direct neural dynamic programming (Si, Yang & Liu 2004),
//!   action-dependent heuristic dynamic programming with the paper's adaptations;
//! - [`tabular::TabularQ`] (`--agent tabular`): Q-learning over a table indexed by quantized sonar
//!   readings and the relative bearing.
//!
//! Each module documents its parameters, which of them come from the paper or the lab code and
//! which are ours, and why. What they share:
//!
//! - **Discount.** The discount of the validated [`Config`] the runner passes in: the FALCON
//!   presets' 0.9 with delayed reward and 0.5 with immediate reward (§2, §9;
//!   the lab's BP-Q port uses the same two values), and whatever `--discount` sets.
//! - **Terminal values.** The value after a terminal step is grounded as for TD-FALCON (§9
//!   item 3): `M = 1` after reaching the target, `0` after a mine (the config's `success_value`
//!   and `failure_value`, so `--success-value` applies too). The paper says so for direct NDP
//!   ("we assign 1 to J(t+1)... 0 when hitting a mine") and the lab's BP-Q port does the same in
//!   its max-Q routine. A timeout is not terminal: the value bootstraps from the next state, as
//!   TD-FALCON's `Next::Truncated` does.
//! - **Value scale.** With those terminal values and rewards in `[0, 1]` no return exceeds
//!   `1 + γ` (one reward of at most 1, then at most `γ·M`; with immediate reward the other steps
//!   earn at most 1/2 and `1/2 + γ(1 + γ) ≤ 1 + γ` for `γ² ≤ 1/2`). The networks' symmetric
//!   sigmoid outputs lie in `(−1, 1)`, so they represent `value / (1 + γ)`: an exact linear
//!   rescaling, the greedy policy is unchanged. Targets are clamped to `[−1, 1]` for safety.
//! - **Randomness.** Only from the `Pcg32` the runner passes into `act` and `learn`: the
//!   networks draw their initial weights on their first `act` (before its decision), each weight
//!   `lo + (hi − lo)·u` with `u = falcon_core::policy::uniform01` (24 bits), in the order the
//!   modules document; decisions use `falcon_core::policy::select` and so follow the
//!   core's documented protocol (ε-greedy: one draw, plus one index draw when exploring or tied;
//!   Q values are passed as `f32`).
//!   A run is therefore a function of its seed.
//! - **No allocation per step.** Weights, momentum terms and scratch buffers are allocated once.
//!
//! For the `paper` report, [`model_size`] gives each baseline's size (hidden units, parameters or
//! table entries), and [`params_json`] its parameters for a JSON document.
//! The baselines compute in `f64` whatever `--scalar` says, and have no snapshot format.

pub mod bpq;
pub mod ndp;
pub mod tabular;

use falcon_core::Config;
use falcon_core::policy::uniform01;
use rand_pcg::Pcg32;

use crate::agents::{AgentKind, AgentSpec};
use crate::learner::{After, Learner, View};
use crate::task::TaskKind;

pub use bpq::{BpQ, BpqParams};
pub use ndp::{CriticInput, DirectNdp, NdpParams};
pub use tabular::{TabularParams, TabularQ};

/// Builds the baseline learner of `spec` for `task`, or `None` if `spec.kind` is a FALCON agent
/// or direct NDP off the minefield (its networks have the minefield's shape). The capacity of
/// `spec` is ignored: the baselines have a fixed size.
pub fn build(spec: &AgentSpec, task: TaskKind) -> Option<Box<dyn Learner>> {
    let config = &spec.config;
    match spec.kind {
        AgentKind::Bpq => Some(Box::new(BpQ::new(BpqParams::from_config(config, task)))),
        AgentKind::Ndp if task == TaskKind::Minefield => {
            Some(Box::new(DirectNdp::new(NdpParams::from_config(config))))
        }
        AgentKind::Ndp => None,
        AgentKind::Tabular => Some(Box::new(TabularQ::new(TabularParams::from_config(
            config, task,
        )))),
        AgentKind::R | AgentKind::Q | AgentKind::Bq | AgentKind::S | AgentKind::Bs => None,
    }
}

/// The size of a baseline model, for the comparison table.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ModelSize {
    /// Hidden units (BP-Q, direct NDP: both networks) or table entries (tabular).
    pub units: usize,
    /// What `units` counts: `"hidden units"` or `"table entries"`.
    pub unit: &'static str,
    /// Trainable values: weights and biases, or table entries.
    pub parameters: usize,
    /// A one-line description, e.g. `"18-36-1 MLP, 721 weights"`.
    pub description: String,
}

/// The size of the baseline `kind` built from `config` (as [`build`] builds it); `None` for the
/// FALCON agents, whose size is their committed-node count (`LearnerStats::nodes`).
///
/// For the tabular learner `LearnerStats::nodes` reports the entries visited so far; this reports
/// the size of the whole table.
pub fn model_size(kind: AgentKind, config: &Config, task: TaskKind) -> Option<ModelSize> {
    match kind {
        AgentKind::Bpq => Some(BpqParams::from_config(config, task).model_size()),
        AgentKind::Ndp => Some(NdpParams::from_config(config).model_size()),
        AgentKind::Tabular => Some(TabularParams::from_config(config, task).model_size()),
        AgentKind::R | AgentKind::Q | AgentKind::Bq | AgentKind::S | AgentKind::Bs => None,
    }
}

/// The parameters of the baseline `kind` built from `config`, as a JSON object for the `config`
/// part of the `run` document (the FALCON fields there do not apply to the baselines); `None`
/// for the FALCON agents.
pub fn params_json(kind: AgentKind, config: &Config, task: TaskKind) -> Option<serde_json::Value> {
    use serde_json::json;
    let size = model_size(kind, config, task)?;
    let value = match kind {
        AgentKind::Bpq => {
            let p = BpqParams::from_config(config, task);
            json!({
                "model": size.description,
                "hidden": p.hidden,
                "learning_rate": p.learning_rate,
                "momentum": p.momentum,
                "init_range": p.init_range,
                "td_rate": p.td_rate,
                "discount": p.discount,
                "value_scale": p.value_scale,
                "success_value": p.success_value,
                "failure_value": p.failure_value,
                "exploration": format!("{:?}", p.exploration),
            })
        }
        AgentKind::Ndp => {
            let p = NdpParams::from_config(config);
            json!({
                "model": size.description,
                "action_hidden": p.action_hidden,
                "critic_hidden": p.critic_hidden,
                "init_range": p.init_range,
                "bias": p.bias,
                "critic_rate": p.critic_rate,
                "action_rate": p.action_rate,
                "critic_cycles": p.critic_cycles,
                "action_cycles": p.action_cycles,
                "critic_tolerance": p.critic_tolerance,
                "action_tolerance": p.action_tolerance,
                "objective": p.objective,
                "discount": p.discount,
                "value_scale": p.value_scale,
                "critic_input": format!("{:?}", p.critic_input),
            })
        }
        AgentKind::Tabular => {
            let p = TabularParams::from_config(config, task);
            json!({
                "model": size.description,
                "levels": p.levels,
                "learning_rate": p.learning_rate,
                "discount": p.discount,
                "initial_q": p.initial_q,
                "success_value": p.success_value,
                "failure_value": p.failure_value,
                "exploration": format!("{:?}", p.exploration),
            })
        }
        AgentKind::R | AgentKind::Q | AgentKind::Bq | AgentKind::S | AgentKind::Bs => return None,
    };
    Some(value)
}

/// The symmetric sigmoid `f(z) = 2/(1 + e^(−z)) − 1 = tanh(z/2)`, with values in `(−1, 1)`
/// (computed in the lab's form, which is faster than `tanh`; `±1` beyond `|z| ≈ 37`).
#[inline]
pub fn symmetric_sigmoid(z: f64) -> f64 {
    2.0 / (1.0 + (-z).exp()) - 1.0
}

/// The slope of [`symmetric_sigmoid`] at the point where it outputs `y`: `(1 − y²)/2`.
#[inline]
pub fn symmetric_sigmoid_slope(y: f64) -> f64 {
    0.5 * (1.0 - y * y)
}

/// The unit function of a network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Activation {
    /// [`symmetric_sigmoid`], values in `(−1, 1)` (TNN08: "symmetrical sigmoid").
    #[default]
    Symmetric,
    /// The logistic `1/(1 + e^(−z))`, values in `(0, 1)`, slope `y(1 − y)` (the unit of the
    /// classic BPN code whose layer layout and parameter names, η 0.25 and momentum α 0.5, the
    /// lab's BP-Q carries).
    Logistic,
}

impl Activation {
    /// The unit's output for net input `z`.
    #[inline]
    pub fn apply(self, z: f64) -> f64 {
        match self {
            Self::Symmetric => symmetric_sigmoid(z),
            Self::Logistic => 1.0 / (1.0 + (-z).exp()),
        }
    }

    /// The slope at the point where the unit outputs `y`.
    #[inline]
    pub fn slope(self, y: f64) -> f64 {
        match self {
            Self::Symmetric => symmetric_sigmoid_slope(y),
            Self::Logistic => y * (1.0 - y),
        }
    }

    /// The range of the outputs, `(lo, hi)`.
    pub fn range(self) -> (f64, f64) {
        match self {
            Self::Symmetric => (-1.0, 1.0),
            Self::Logistic => (0.0, 1.0),
        }
    }
}

/// A fully connected network with one hidden layer of sigmoid hidden and output units
/// ([`Activation`], symmetric by default), trained by online gradient descent with an optional
/// momentum term.
///
/// Weights are stored row by row: hidden unit `j` has `n_in` input weights followed by its bias
/// (if biased); output unit `k` has `n_hidden` weights followed by its bias. All buffers are
/// allocated by [`Mlp::new`]; no other method allocates.
#[derive(Debug, Clone)]
pub struct Mlp {
    n_in: usize,
    n_hidden: usize,
    n_out: usize,
    bias: bool,
    activation: Activation,
    w1: Vec<f64>,
    w2: Vec<f64>,
    dw1: Vec<f64>,
    dw2: Vec<f64>,
    delta_hidden: Vec<f64>,
    delta_out: Vec<f64>,
}

impl Mlp {
    /// A network of the given shape with every weight 0 (see [`Mlp::randomize`]).
    pub fn new(n_in: usize, n_hidden: usize, n_out: usize, bias: bool) -> Self {
        let b = usize::from(bias);
        Self {
            n_in,
            n_hidden,
            n_out,
            bias,
            activation: Activation::Symmetric,
            w1: vec![0.0; n_hidden * (n_in + b)],
            w2: vec![0.0; n_out * (n_hidden + b)],
            dw1: vec![0.0; n_hidden * (n_in + b)],
            dw2: vec![0.0; n_out * (n_hidden + b)],
            delta_hidden: vec![0.0; n_hidden],
            delta_out: vec![0.0; n_out],
        }
    }

    /// The same network with unit function `activation`.
    pub fn with_activation(mut self, activation: Activation) -> Self {
        self.activation = activation;
        self
    }

    /// The unit function.
    pub fn activation(&self) -> Activation {
        self.activation
    }

    /// Inputs, hidden units and outputs.
    pub fn shape(&self) -> (usize, usize, usize) {
        (self.n_in, self.n_hidden, self.n_out)
    }

    /// Number of trainable values (weights and biases).
    pub fn parameters(&self) -> usize {
        self.w1.len() + self.w2.len()
    }

    /// Draws every weight uniformly from `[−range, range)`: first the hidden layer row by row,
    /// then the output layer, one `uniform01` each. Clears the momentum terms.
    pub fn randomize(&mut self, range: f64, rng: &mut Pcg32) {
        for w in self.w1.iter_mut().chain(self.w2.iter_mut()) {
            *w = -range + 2.0 * range * f64::from(uniform01(rng));
        }
        self.dw1.fill(0.0);
        self.dw2.fill(0.0);
    }

    /// The hidden-layer weights (row `j`: `n_in` input weights, then the bias if biased).
    pub fn hidden_weights(&self) -> &[f64] {
        &self.w1
    }

    /// The output-layer weights (row `k`: `n_hidden` weights, then the bias if biased).
    pub fn output_weights(&self) -> &[f64] {
        &self.w2
    }

    /// Both weight layers, mutable (for tests).
    pub fn weights_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.w1, &mut self.w2)
    }

    /// Whether the units have biases.
    pub fn has_bias(&self) -> bool {
        self.bias
    }

    /// The forward pass: fills `hidden` (`n_hidden` values) and `out` (`n_out` values).
    pub fn forward(&self, x: &[f64], hidden: &mut [f64], out: &mut [f64]) {
        let b = usize::from(self.bias);
        let s1 = self.n_in + b;
        for (j, h) in hidden.iter_mut().enumerate().take(self.n_hidden) {
            let row = &self.w1[j * s1..(j + 1) * s1];
            let mut z = if self.bias { row[self.n_in] } else { 0.0 };
            for (w, xi) in row[..self.n_in].iter().zip(x) {
                z += w * xi;
            }
            *h = self.activation.apply(z);
        }
        let s2 = self.n_hidden + b;
        for (k, o) in out.iter_mut().enumerate().take(self.n_out) {
            let row = &self.w2[k * s2..(k + 1) * s2];
            let mut z = if self.bias { row[self.n_hidden] } else { 0.0 };
            for (w, h) in row[..self.n_hidden].iter().zip(hidden.iter()) {
                z += w * h;
            }
            *o = self.activation.apply(z);
        }
    }

    /// Back-propagates `d_out` = ∂E/∂out (at the point of the last forward pass: `x`, `hidden`,
    /// `out`) to the net inputs of the units; fills the internal deltas.
    fn deltas(&mut self, hidden: &[f64], out: &[f64], d_out: &[f64]) {
        let s2 = self.n_hidden + usize::from(self.bias);
        for ((delta, d), o) in self.delta_out.iter_mut().zip(d_out).zip(out) {
            *delta = d * self.activation.slope(*o);
        }
        for (j, (delta, h)) in self.delta_hidden.iter_mut().zip(hidden).enumerate() {
            let s: f64 = self
                .delta_out
                .iter()
                .enumerate()
                .map(|(k, dk)| self.w2[k * s2 + j] * dk)
                .sum();
            *delta = s * self.activation.slope(*h);
        }
    }

    /// ∂E/∂x for the error gradient `d_out` = ∂E/∂out at the point (`x`, `hidden`, `out`) of a
    /// forward pass; writes `n_in` values into `d_x`. Changes no weight.
    pub fn input_gradient(&mut self, hidden: &[f64], out: &[f64], d_out: &[f64], d_x: &mut [f64]) {
        self.deltas(hidden, out, d_out);
        let s1 = self.n_in + usize::from(self.bias);
        for (i, g) in d_x.iter_mut().enumerate().take(self.n_in) {
            let mut s = 0.0;
            for j in 0..self.n_hidden {
                s += self.w1[j * s1 + i] * self.delta_hidden[j];
            }
            *g = s;
        }
    }

    /// One gradient-descent step on the error whose gradient with respect to the outputs is
    /// `d_out` (for E = ½ Σ (out − target)², `d_out = out − target`), at the point (`x`,
    /// `hidden`, `out`) of a forward pass: every weight moves by
    /// `Δw = −rate·∂E/∂w + momentum·Δw_previous`.
    pub fn train(
        &mut self,
        x: &[f64],
        hidden: &[f64],
        out: &[f64],
        d_out: &[f64],
        rate: f64,
        momentum: f64,
    ) {
        self.deltas(hidden, out, d_out);
        let b = usize::from(self.bias);
        let s2 = self.n_hidden + b;
        let layer2 = self
            .w2
            .chunks_exact_mut(s2)
            .zip(self.dw2.chunks_exact_mut(s2));
        for ((row, prev), dk) in layer2.zip(&self.delta_out) {
            let inputs = hidden
                .iter()
                .take(self.n_hidden)
                .chain(core::iter::repeat_n(&1.0, b));
            for ((w, dw), input) in row.iter_mut().zip(prev.iter_mut()).zip(inputs) {
                let step = -rate * dk * input + momentum * *dw;
                *w += step;
                *dw = step;
            }
        }
        let s1 = self.n_in + b;
        let layer1 = self
            .w1
            .chunks_exact_mut(s1)
            .zip(self.dw1.chunks_exact_mut(s1));
        for ((row, prev), dj) in layer1.zip(&self.delta_hidden) {
            let inputs = x
                .iter()
                .take(self.n_in)
                .chain(core::iter::repeat_n(&1.0, b));
            for ((w, dw), input) in row.iter_mut().zip(prev.iter_mut()).zip(inputs) {
                let step = -rate * dj * input + momentum * *dw;
                *w += step;
                *dw = step;
            }
        }
    }
}

/// The value that follows a step: grounded after a terminal step, otherwise to be estimated
/// from the next state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Successor<'a> {
    /// The episode ended in a state of the task: the next-state value is this constant.
    Grounded(f64),
    /// The episode goes on, or was truncated: bootstrap from this state.
    Bootstrap(View<'a>),
}

/// The successor of a step, with `M` = `success` after a success and `failure` after a
/// failure.
pub(crate) fn successor(after: After<'_>, success: f64, failure: f64) -> Successor<'_> {
    match after {
        After::Success => Successor::Grounded(success),
        After::Failure => Successor::Grounded(failure),
        After::Truncated(v) | After::Continue(v) => Successor::Bootstrap(v),
    }
}

/// The values of the valid actions of `view` as the core's selection routines take them
/// (`values[a]` for each valid `a`, `None` for the others): the first `values.len()` entries.
pub(crate) fn valid_values(view: View<'_>, values: &[f64]) -> [Option<f32>; MAX_ACTIONS] {
    let mut q = [None; MAX_ACTIONS];
    for (a, v) in values.iter().enumerate() {
        if view.is_valid(a) {
            q[a] = Some(*v as f32);
        }
    }
    q
}

/// The largest number of actions of a task.
pub(crate) const MAX_ACTIONS: usize = falcon_tasks::env::MAX_ACTIONS;

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::SeedableRng;

    fn loss(net: &Mlp, x: &[f64], target: &[f64]) -> f64 {
        let (_, h, o) = net.shape();
        let mut hidden = vec![0.0; h];
        let mut out = vec![0.0; o];
        net.forward(x, &mut hidden, &mut out);
        out.iter()
            .zip(target)
            .map(|(o, t)| 0.5 * (o - t) * (o - t))
            .sum()
    }

    /// The weight change of one plain gradient step equals −rate × the finite-difference
    /// gradient of ½ Σ (out − target)², for every weight and bias of both layers.
    #[test]
    fn backprop_matches_finite_differences() {
        for (bias, activation) in [
            (true, Activation::Symmetric),
            (false, Activation::Symmetric),
            (true, Activation::Logistic),
        ] {
            let mut rng = Pcg32::seed_from_u64(3);
            let mut net = Mlp::new(7, 6, 3, bias).with_activation(activation);
            net.randomize(1.0, &mut rng);
            let x = [0.3, -0.7, 1.0, 0.0, 0.25, 0.5, -1.0];
            let target = [0.4, -0.2, 0.9];
            let h = 1e-6;
            let mut numeric = Vec::new();
            for layer in 0..2 {
                let len = if layer == 0 {
                    net.hidden_weights().len()
                } else {
                    net.output_weights().len()
                };
                for i in 0..len {
                    let mut plus = net.clone();
                    let mut minus = net.clone();
                    let (p1, p2) = plus.weights_mut();
                    if layer == 0 {
                        p1[i] += h
                    } else {
                        p2[i] += h
                    }
                    let (m1, m2) = minus.weights_mut();
                    if layer == 0 {
                        m1[i] -= h
                    } else {
                        m2[i] -= h
                    }
                    numeric
                        .push((loss(&plus, &x, &target) - loss(&minus, &x, &target)) / (2.0 * h));
                }
            }
            let before: Vec<f64> = net
                .hidden_weights()
                .iter()
                .chain(net.output_weights())
                .copied()
                .collect();
            let mut hidden = [0.0; 6];
            let mut out = [0.0; 3];
            net.forward(&x, &mut hidden, &mut out);
            let d_out: Vec<f64> = out.iter().zip(&target).map(|(o, t)| o - t).collect();
            let rate = 1e-3;
            net.train(&x, &hidden, &out, &d_out, rate, 0.0);
            let after = net.hidden_weights().iter().chain(net.output_weights());
            for ((b, a), g) in before.iter().zip(after).zip(&numeric) {
                let analytic = (b - a) / rate;
                assert!(
                    (analytic - g).abs() < 1e-6 * (1.0 + g.abs()),
                    "bias {bias}, {activation:?}: analytic {analytic} vs numeric {g}"
                );
            }
        }
    }

    /// ∂E/∂x against finite differences in the inputs.
    #[test]
    fn input_gradient_matches_finite_differences() {
        let mut rng = Pcg32::seed_from_u64(4);
        let mut net = Mlp::new(5, 4, 1, false);
        net.randomize(1.0, &mut rng);
        let x = [0.2, -0.4, 0.9, 1.0, -1.0];
        let target = [0.7];
        let mut hidden = [0.0; 4];
        let mut out = [0.0; 1];
        net.forward(&x, &mut hidden, &mut out);
        let mut d_x = [0.0; 5];
        net.input_gradient(&hidden, &out, &[out[0] - target[0]], &mut d_x);
        for i in 0..5 {
            let (mut p, mut m) = (x, x);
            p[i] += 1e-6;
            m[i] -= 1e-6;
            let g = (loss(&net, &p, &target) - loss(&net, &m, &target)) / 2e-6;
            assert!((d_x[i] - g).abs() < 1e-7, "{i}: {} vs {g}", d_x[i]);
        }
    }

    /// Momentum adds the previous step times the momentum factor (checked on the output bias,
    /// whose input is 1).
    #[test]
    fn momentum_repeats_the_previous_step() {
        let mut rng = Pcg32::seed_from_u64(5);
        let mut net = Mlp::new(2, 2, 1, true);
        net.randomize(0.5, &mut rng);
        let x = [1.0, 0.5];
        let (mut hidden, mut out) = ([0.0; 2], [0.0; 1]);
        net.forward(&x, &mut hidden, &mut out);
        let bias = |n: &Mlp| n.output_weights()[2];
        let w0 = bias(&net);
        net.train(&x, &hidden, &out, &[0.0], 0.3, 0.5);
        assert_eq!(bias(&net), w0, "zero error, no previous step");
        net.train(&x, &hidden, &out, &[1.0], 0.3, 0.5);
        let step1 = bias(&net) - w0;
        assert!((step1 + 0.3 * symmetric_sigmoid_slope(out[0])).abs() < 1e-15);
        let w1 = bias(&net);
        net.train(&x, &hidden, &out, &[0.0], 0.3, 0.5);
        assert!((bias(&net) - w1 - 0.5 * step1).abs() < 1e-15);
    }

    #[test]
    fn symmetric_sigmoid_is_the_papers_form() {
        for z in [-800.0, -5.0, -1.0, 0.0, 0.3, 2.0, 40.0, 800.0] {
            assert!(
                (symmetric_sigmoid(z) - (0.5 * z).tanh()).abs() < 1e-15,
                "{z}"
            );
        }
        assert_eq!(symmetric_sigmoid_slope(0.0), 0.5);
    }

    /// `host-sim run --agent bpq|ndp|tabular` reaches the baselines through the runner; the five
    /// FALCON agents stay the `ALL` menu.
    #[test]
    fn the_runner_builds_the_baselines() {
        use clap::Parser;
        assert_eq!(AgentKind::ALL.len(), 5);
        assert!(AgentKind::ALL.iter().all(|k| k.is_falcon()));
        for (name, kind, nodes) in [
            ("bpq", AgentKind::Bpq, Some(36)),
            ("ndp", AgentKind::Ndp, Some(48)),
            ("tabular", AgentKind::Tabular, None),
        ] {
            assert!(!kind.is_falcon() && kind.td_rule().is_none());
            let cli = crate::cli::Cli::try_parse_from([
                "host-sim", "run", "--agent", name, "--trials", "4", "--runs", "1", "--block", "2",
            ])
            .unwrap();
            let Some(crate::cli::Command::Run(args)) = cli.command else {
                panic!("not a run command");
            };
            assert_eq!(args.agent, kind);
            let exp =
                crate::cli::experiment(args.agent, args.reward, &args.protocol, &args.options)
                    .unwrap();
            assert!(build(&exp.agent, TaskKind::Minefield).is_some());
            let run = crate::experiment::run_one(&exp, 0);
            assert_eq!(run.blocks.len(), 2);
            let n = run.blocks[1].learner.nodes;
            match nodes {
                Some(expected) => assert_eq!(n, expected, "{name}"),
                None => assert!(n > 0 && n as u64 <= run.steps, "{name}: {n}"),
            }
            let size = model_size(kind, &exp.agent.config, TaskKind::Minefield).unwrap();
            let doc = params_json(kind, &exp.agent.config, TaskKind::Minefield).unwrap();
            assert_eq!(doc["model"], size.description.as_str());
            assert!(size.units > 0 && size.parameters >= size.units, "{size:?}");
        }
        let config = falcon_core::Params::delayed_reward().check().unwrap();
        assert!(
            AgentKind::ALL
                .iter()
                .all(|&k| model_size(k, &config, TaskKind::Minefield).is_none())
        );
        assert!(
            AgentKind::ALL
                .iter()
                .all(|&k| params_json(k, &config, TaskKind::Minefield).is_none())
        );
    }
}
