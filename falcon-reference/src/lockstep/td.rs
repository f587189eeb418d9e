//! The TD-FALCON pair: a core [`TdFalcon`] and a reference [`RefTdAgent`] with the same
//! parameters (docs/algorithm.md §6).

use falcon_core::{ActionSet, Next, Params, StepReport, TdFalcon};
use rand_pcg::Pcg32;

use super::Error;
use super::pair::{
    Agents, Pair, Prediction, Then, adopt, classify, node_counts, one_hot, sync_shadow,
    weight_diff, widen,
};
use super::record::{Learned, Query};
use super::translate::reference_params;
use crate::td::{RefNext, RefTdAgent};

/// A core TD-FALCON agent (`f32`) and the reference agent, for [`super::Lockstep`].
pub type TdPair<const S: usize, const A: usize, const C: usize> =
    Agents<TdFalcon<f32, S, A, C>, RefTdAgent>;

impl<const S: usize, const A: usize, const C: usize> TdPair<S, A, C> {
    /// Both agents, fresh, with the core's `params` (the reference gets them through
    /// [`reference_params`]).
    pub fn new(params: &Params) -> Result<Self, Error> {
        let config = params.check().map_err(Error::Params)?;
        let reference = RefTdAgent::new(reference_params(params, C)?, S, A);
        let network = reference.network().clone();
        Ok(Self::of(TdFalcon::new(&config), reference, &network))
    }
}

fn set(valid: u8) -> ActionSet {
    ActionSet::from_mask(u32::from(valid))
}

impl<const S: usize, const A: usize, const C: usize> Pair for TdPair<S, A, C> {
    type Report = StepReport;

    fn begin_trial(&mut self, _start_reward: f32) -> f64 {
        let core = f64::from(self.core.epsilon());
        let diff = (core - self.reference.epsilon()).abs();
        self.reference.set_epsilon(core);
        diff
    }

    fn query(&self, state: &[f32], valid: u8, label: &str) -> Query {
        let choices = self
            .core
            .winners(state, set(valid))
            .expect("the state is valid on both sides");
        let core_q = self
            .core
            .q_values(state, set(valid))
            .expect("the state is valid on both sides");
        let wide = widen(state);
        let gamma = self.reference.params().gamma;
        let mut q = Query {
            core_values: core_q.iter().map(|v| v.map(f64::from)).collect(),
            reference_values: vec![None; A],
            winners: Vec::new(),
        };
        for (a, value, _) in self.reference.q_values(&wide, valid) {
            q.reference_values[a] = Some(value);
            let core = choices[a].expect("valid on both sides");
            let action = one_hot(A, a);
            q.winners.push(
                Prediction {
                    label: format!("{label}action {a}"),
                    actions: vec![a],
                    net: self.reference.network(),
                    x: [&wide, &action, &[1.0, 1.0]],
                    gamma,
                    core: (core.winner, f64::from(core.value)),
                }
                .compare(),
            );
        }
        q
    }

    fn next_state_query(&self, then: Then<'_>) -> Option<Query> {
        match then {
            Then::Continue(state, valid) | Then::Truncated(state, valid) => {
                Some(self.query(state, valid, "next state, "))
            }
            Then::Success | Then::Failure => None,
        }
    }

    fn act(
        &mut self,
        state: &[f32],
        valid: u8,
        core: &mut Pcg32,
        reference: &mut Pcg32,
    ) -> (usize, usize) {
        let wide = widen(state);
        let a = self
            .core
            .act(state, set(valid), core)
            .expect("the state is valid on both sides");
        let b = self.reference.act(&wide, valid, reference);
        self.state = wide;
        (a, b)
    }

    fn follow(&mut self, action: usize) {
        self.reference.override_action(action);
    }

    fn learn(
        &mut self,
        reward: f32,
        then: Then<'_>,
        core: &mut Pcg32,
        reference: &mut Pcg32,
    ) -> (StepReport, Learned) {
        let wide = match then {
            Then::Continue(s, _) | Then::Truncated(s, _) => widen(s),
            Then::Success | Then::Failure => Vec::new(),
        };
        let (next, ref_next) = match then {
            Then::Success => (Next::Success, RefNext::Success),
            Then::Failure => (Next::Failure, RefNext::Failure),
            Then::Truncated(state, valid) => (
                Next::Truncated {
                    state,
                    valid: set(valid),
                },
                RefNext::Truncated {
                    state: &wide,
                    valid,
                },
            ),
            Then::Continue(state, valid) => (
                Next::Continue {
                    state,
                    valid: set(valid),
                },
                RefNext::Continue {
                    state: &wide,
                    valid,
                },
            ),
        };
        let clock = self.reference.network().step_clock();
        let c = self
            .core
            .learn(reward, next, core)
            .expect("the reward and the state are valid on both sides");
        let r = self.reference.learn(f64::from(reward), ref_next, reference);
        let a = one_hot(A, c.action);
        let x3 = [r.q_new, 1.0 - r.q_new];
        let gamma = self.reference.params().gamma;
        let x = [self.state.as_slice(), &a, &x3];
        let mismatch = classify(&self.shadow, x, gamma, clock, &c.outcome, &r.outcome).map(
            |(detail, near)| {
                let detail = format!(
                    "{detail} (Q_new core {:.9}, reference {:.9})",
                    c.q_new, r.q_new
                );
                (detail, near)
            },
        );
        sync_shadow(&mut self.shadow, self.reference.network(), r.outcome.node());
        let learned = Learned {
            q_new_diff: Some((f64::from(c.q_new) - r.q_new).abs()),
            mismatch,
        };
        (c, learned)
    }

    fn end_trial(&mut self) {
        self.core.end_trial();
        self.reference.end_trial();
    }

    fn nodes(&self) -> (usize, usize) {
        node_counts(self.core.network(), self.reference.network())
    }

    fn weight_diff(&self) -> (f64, f64) {
        weight_diff(self.core.network(), self.reference.network())
    }

    fn adopt_core_nodes(&mut self) {
        self.shadow = adopt(self.core.network(), self.reference.network_mut());
    }
}
