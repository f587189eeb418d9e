//! Tabular Q-learning over a discretized state: the table-lookup learner of TNN08 §VII-A, whose
//! size is exponential in the number of sensory inputs.
//!
//! **State.** Each sonar reading `s = 1/d` (d the distance in cells to the nearest mine or the
//! edge along the ray) is quantized to `min(d, L)`, i.e. `L` levels "1, 2, …, L − 1, ≥ L"; with
//! the 8 relative bearings that gives `L^5 · 8` states, times 5 actions for the table. The
//! default `L = 3` keeps exactly the distinctions that matter one and two moves ahead: `d = 1`
//! means the move in that direction lands on a mine (off-grid moves are invalid anyway), `d = 2`
//! that the cell after it does. `L = 3` gives 1944 states and 9720 entries. Index:
//! `((((q_1·L + q_2)·L + q_3)·L + q_4)·L + q_5)·8 + b_rel`, `q_k = min(d_k, L) − 1`, times 5 plus
//! the action.
//!
//! | item | value | source |
//! |---|---|---|
//! | levels `L` | 3 | ours (see above) |
//! | learning rate α | 0.1 | ours: the state is aliased (the same quantized state covers many layouts and distances), so its values are averages of noisy returns and want a small step; TD-FALCON's α 0.5 oscillates (`docs/experiments.md`) |
//! | discount γ | the config's: 0.9 delayed, 0.5 immediate | §2 |
//! | initial Q | the config's `initial_q`, 0.5 | Table II's Q of an uncommitted node |
//! | update | `Q(s,a) += α·(r + γ·max_{a' valid} Q(s',a') − Q(s,a))`; `r + γ·M` after a terminal step | Watkins; M as for TD-FALCON |
//! | policy | the config's: ε-greedy 0.5 → −0.0005 per trial → 0.005 | the FALCON agents' schedule |
//!
//! The runs of these defaults and of the variants (levels, α, ε decay) are in
//! `docs/experiments.md` (section Tabular Q-learning).
//!
//! **Other tasks** (`crate::task::Inputs`): a discrete task's state is its index (the one-hot
//! position); a complement-coded box of `n` values cuts each scaled value `x ∈ [0, 1]` into `B`
//! equal bins, `min(⌊x·B⌋, B − 1)`, with the first value the most significant digit (`B^n`
//! states: CartPole `10^4`, MountainCar `20^2`).
//!
//! The learner draws random numbers only for its decisions. `LearnerStats::nodes` reports the
//! number of table entries updated at least once.

use falcon_core::policy::{EpsilonSchedule, greedy, select};
use falcon_core::{Config, Exploration};
use falcon_tasks::minefield::{BEARINGS, SONARS};
use rand_pcg::Pcg32;

use super::{Successor, valid_values};
use crate::learner::{After, Learner, LearnerStats, View};
use crate::task::{Inputs, TaskKind};

/// The parameters of [`TabularQ`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TabularParams {
    /// Sonar levels `L` (at least 1).
    pub levels: u32,
    /// Learning rate α.
    pub learning_rate: f64,
    /// Discount γ.
    pub discount: f64,
    /// Initial Q of every entry.
    pub initial_q: f64,
    /// Next-state value after reaching the target.
    pub success_value: f64,
    /// Next-state value after a mine.
    pub failure_value: f64,
    /// The exploration policy and its ε schedule.
    pub exploration: Exploration,
    /// How the table reads the task's state.
    pub inputs: Inputs,
    /// The task's number of actions.
    pub actions: usize,
}

impl TabularParams {
    /// The defaults (module docs) with the discount, initial Q, terminal values and exploration
    /// of `config`, for `task`.
    pub fn from_config(config: &Config, task: TaskKind) -> Self {
        let p = config.params();
        Self {
            levels: 3,
            learning_rate: 0.1,
            discount: f64::from(p.td.discount),
            initial_q: f64::from(p.td.initial_q),
            success_value: f64::from(p.td.success_value),
            failure_value: f64::from(p.td.failure_value),
            exploration: p.exploration,
            inputs: task.inputs(),
            actions: task.shape().1,
        }
    }

    /// Number of discretized states: `L^5 · 8` on the minefield.
    pub fn states(&self) -> usize {
        match self.inputs {
            Inputs::Minefield => (self.levels.max(1) as usize).pow(SONARS as u32) * BEARINGS,
            Inputs::Box { values, bins } => bins.pow(values as u32),
            Inputs::Discrete { states } => states,
        }
    }

    /// Number of table entries.
    pub fn entries(&self) -> usize {
        self.states() * self.actions
    }

    /// The discretized state of the encoded `state`.
    pub fn state_index(&self, state: &[f32]) -> usize {
        match self.inputs {
            Inputs::Minefield => minefield_index(state, self.levels),
            Inputs::Box { values, bins } => state[..values]
                .iter()
                .fold(0, |index, &x| index * bins + bin(x, bins)),
            Inputs::Discrete { states } => state[..states]
                .iter()
                .position(|&v| v == 1.0)
                .expect("a discrete state is one-hot"),
        }
    }

    /// The size of the table.
    pub fn model_size(&self) -> super::ModelSize {
        let entries = self.entries();
        super::ModelSize {
            units: entries,
            unit: "table entries",
            parameters: entries,
            description: match self.inputs {
                Inputs::Minefield => format!(
                    "{} states x {} actions ({} sonar levels), {entries} entries",
                    self.states(),
                    self.actions,
                    self.levels
                ),
                Inputs::Box { values, bins } => format!(
                    "{} states x {} actions ({bins} bins on each of {values} values), {entries} \
                     entries",
                    self.states(),
                    self.actions,
                ),
                Inputs::Discrete { .. } => format!(
                    "{} states x {} actions, {entries} entries",
                    self.states(),
                    self.actions,
                ),
            },
        }
    }
}

/// The bin of a scaled value `x ∈ [0, 1]` among `bins` equal bins: `min(⌊x·bins⌋, bins − 1)`.
pub fn bin(x: f32, bins: usize) -> usize {
    ((f64::from(x) * bins as f64) as usize).min(bins - 1)
}

/// The sonar level of a reading `s = 1/d`: `min(d, levels) − 1` (a reading of 0, "nothing in
/// range", counts as far).
pub fn sonar_level(s: f32, levels: u32) -> usize {
    let levels = levels.max(1);
    if s <= 0.0 {
        return levels as usize - 1;
    }
    let d = (1.0 / f64::from(s)).round().max(1.0);
    (d.min(f64::from(levels)) as usize) - 1
}

/// The discretized minefield state of the encoded `state` with `levels` sonar levels.
pub fn minefield_index(state: &[f32], levels: u32) -> usize {
    let l = levels.max(1) as usize;
    let mut index = 0;
    for &s in &state[..SONARS] {
        index = index * l + sonar_level(s, levels);
    }
    let bearing = state[2 * SONARS..2 * SONARS + BEARINGS]
        .iter()
        .position(|&v| v == 1.0)
        .expect("the state carries a one-hot bearing");
    index * BEARINGS + bearing
}

/// The tabular Q-learner.
#[derive(Debug, Clone)]
pub struct TabularQ {
    params: TabularParams,
    q: Vec<f64>,
    visited: Vec<bool>,
    visited_count: usize,
    epsilon: EpsilonSchedule,
    /// Table row of the last executed (state, action).
    last: Option<usize>,
}

impl TabularQ {
    /// A table with every entry at the initial Q.
    pub fn new(params: TabularParams) -> Self {
        let entries = params.entries();
        Self {
            params,
            q: vec![params.initial_q; entries],
            visited: vec![false; entries],
            visited_count: 0,
            epsilon: EpsilonSchedule::new(&params.exploration),
            last: None,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &TabularParams {
        &self.params
    }

    /// Q(s, ·) of `view`: one value per action.
    pub fn q_values(&self, view: View<'_>) -> &[f64] {
        let row = self.params.state_index(view.state) * self.params.actions;
        &self.q[row..row + self.params.actions]
    }

    /// Entries updated at least once.
    pub fn visited(&self) -> usize {
        self.visited_count
    }

    /// The current ε.
    pub fn epsilon(&self) -> f32 {
        self.epsilon.value()
    }
}

impl Learner for TabularQ {
    fn begin_trial(&mut self, _start_reward: f32) {}

    fn act(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize {
        let actions = self.params.actions;
        let values = valid_values(view, self.q_values(view));
        let a = select(
            &self.params.exploration,
            self.epsilon.value(),
            &values[..actions],
            rng,
        )
        .expect("the tasks always offer a valid action");
        self.last = Some(self.params.state_index(view.state) * actions + a);
        a
    }

    fn act_greedy(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize {
        let values = valid_values(view, self.q_values(view));
        greedy(&values[..self.params.actions], rng).expect("the tasks always offer a valid action")
    }

    fn learn(&mut self, reward: f32, after: After<'_>, _rng: &mut Pcg32) {
        let Some(entry) = self.last.take() else {
            return;
        };
        let p = self.params;
        let next = match super::successor(after, p.success_value, p.failure_value) {
            Successor::Grounded(m) => m,
            Successor::Bootstrap(view) => self
                .q_values(view)
                .iter()
                .enumerate()
                .filter(|&(a, _)| view.is_valid(a))
                .map(|(_, &q)| q)
                .fold(f64::NEG_INFINITY, f64::max),
        };
        let target = f64::from(reward) + p.discount * next;
        self.q[entry] += p.learning_rate * (target - self.q[entry]);
        if !self.visited[entry] {
            self.visited[entry] = true;
            self.visited_count += 1;
        }
    }

    fn end_trial(&mut self) {
        self.epsilon.decay();
        self.last = None;
    }

    fn stats(&self) -> LearnerStats {
        LearnerStats {
            nodes: self.visited_count,
            ..LearnerStats::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use falcon_core::Params;
    use falcon_tasks::minefield::{Config as FieldConfig, Minefield, Observation, Outcome, Step};

    use crate::learner::testing::{after, view};

    fn state_index(obs: &Observation, levels: u32) -> usize {
        minefield_index(&obs.state, levels)
    }

    fn minefield_params() -> TabularParams {
        TabularParams::from_config(
            &Params::delayed_reward().check().unwrap(),
            TaskKind::Minefield,
        )
    }
    use rand_core::SeedableRng;

    fn obs_with(sonar: [f32; 5], bearing: usize) -> Observation {
        let mut state = [0.0; 18];
        for k in 0..5 {
            state[k] = sonar[k];
            state[5 + k] = 1.0 - sonar[k];
        }
        state[10 + bearing] = 1.0;
        Observation {
            state,
            valid: 0b11111,
        }
    }

    #[test]
    fn sonar_levels_quantize_the_distance() {
        let l = |d: f32| sonar_level(1.0 / d, 3);
        assert_eq!([l(1.0), l(2.0), l(3.0), l(4.0), l(16.0)], [0, 1, 2, 2, 2]);
        assert_eq!(sonar_level(0.0, 3), 2);
        assert_eq!(sonar_level(1.0 / 3.0, 4), 2);
        assert_eq!(sonar_level(0.25, 4), 3);
        assert_eq!(sonar_level(0.5, 1), 0);
    }

    /// The index is a bijection onto 0..L^5·8, with the documented digit order.
    #[test]
    fn state_index_is_a_bijection_in_the_documented_order() {
        let d = [1.0, 2.0, 3.0];
        let mut seen = vec![false; 3usize.pow(5) * 8];
        for code in 0..3usize.pow(5) {
            let mut digits = [0usize; 5];
            let mut c = code;
            for k in (0..5).rev() {
                digits[k] = c % 3;
                c /= 3;
            }
            let sonar = digits.map(|q| 1.0 / d[q]);
            for b in 0..8 {
                let i = state_index(&obs_with(sonar, b), 3);
                assert_eq!(i, code * 8 + b);
                assert!(!seen[i]);
                seen[i] = true;
            }
        }
        assert!(seen.iter().all(|&s| s));
        // Left sonar is the most significant digit.
        assert_eq!(
            state_index(&obs_with([0.5, 1.0, 1.0, 1.0, 1.0], 0), 3),
            81 * 8
        );
    }

    #[test]
    fn sizes() {
        let p = minefield_params();
        assert_eq!((p.levels, p.states(), p.entries()), (3, 1944, 9720));
        assert_eq!(p.model_size().units, 9720);
        assert_eq!(
            p.exploration,
            Exploration::EpsilonGreedy {
                start: 0.5,
                decay: 0.0005,
                min: 0.005
            }
        );
    }

    /// One Q-learning update with the documented target.
    #[test]
    fn one_update_follows_the_rule() {
        let mut p = minefield_params();
        p.exploration = Exploration::Greedy;
        let mut agent = TabularQ::new(p);
        let mut rng = Pcg32::seed_from_u64(1);
        let s = obs_with([1.0, 0.5, 0.25, 0.5, 1.0], 2);
        let s2 = obs_with([0.5, 0.5, 0.5, 0.5, 0.5], 3);
        let a = agent.act(view(&s), &mut rng);
        let step = Step {
            observation: s2,
            reward: 0.0,
            terminated: false,
            truncated: false,
            outcome: None,
        };
        agent.learn(step.reward, after(&step), &mut rng);
        // 0.5 + 0.1·(0 + 0.9·0.5 − 0.5)
        assert!((agent.q_values(view(&s))[a] - 0.495).abs() < 1e-6);
        let a = agent.act(view(&s2), &mut rng);
        let step = Step {
            observation: s2,
            reward: 1.0,
            terminated: true,
            truncated: false,
            outcome: Some(Outcome::Target),
        };
        agent.learn(step.reward, after(&step), &mut rng);
        // 0.5 + 0.1·(1 + 0.9·1 − 0.5)
        assert!((agent.q_values(view(&s2))[a] - 0.64).abs() < 1e-6);
        assert_eq!(agent.visited(), 2);
    }

    /// The bins of a box and the index of a one-hot state, and the table sizes of the tasks.
    #[test]
    fn other_tasks_discretize_their_inputs() {
        assert_eq!(
            [0.0, 0.099, 0.1, 0.55, 0.999, 1.0].map(|x| bin(x, 10)),
            [0, 0, 1, 5, 9, 9]
        );
        let config = Params::delayed_reward().check().unwrap();
        let cart = TabularParams::from_config(&config, TaskKind::Cartpole);
        assert_eq!((cart.states(), cart.entries()), (10_000, 20_000));
        // x, ẋ, θ, θ̇ = 0.05, 0.15, 0.95, 1.0: bins 0, 1, 9, 9, the first the most significant.
        let state = [0.05, 0.15, 0.95, 1.0, 0.95, 0.85, 0.05, 0.0];
        assert_eq!(cart.state_index(&state), 199);
        let car = TabularParams::from_config(&config, TaskKind::MountainCar);
        assert_eq!((car.states(), car.entries()), (400, 1200));
        assert_eq!(car.state_index(&[0.5, 0.26, 0.5, 0.74]), 10 * 20 + 5);
        let lake = TabularParams::from_config(&config, TaskKind::FrozenLake8);
        assert_eq!((lake.states(), lake.entries()), (64, 256));
        let mut one_hot = [0.0; 64];
        one_hot[37] = 1.0;
        assert_eq!(lake.state_index(&one_hot), 37);
        let cliff = TabularParams::from_config(&config, TaskKind::CliffWalking);
        assert_eq!(
            cliff.model_size().description,
            "48 states x 4 actions, 192 entries"
        );
        assert_eq!(
            cart.model_size().description,
            "10000 states x 2 actions (10 bins on each of 4 values), 20000 entries"
        );
    }

    #[test]
    fn deterministic_for_a_seed() {
        let run = |seed: u64| {
            let p = minefield_params();
            let mut agent = TabularQ::new(p);
            let mut env = Minefield::new(FieldConfig::default(), seed).unwrap();
            let mut rng = Pcg32::seed_from_u64(seed + 1);
            let actions = crate::learner::testing::play(&mut agent, &mut env, &mut rng, 50);
            (actions, agent.q.clone())
        };
        assert_eq!(run(2), run(2));
        assert_ne!(run(2).0, run(3).0);
    }
}
