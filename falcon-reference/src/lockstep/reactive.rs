//! The R-FALCON pair: a core [`RFalcon`] and a reference [`RefReactiveAgent`] with the same
//! parameters (docs/algorithm.md §5).

use falcon_core::{Feedback, Params, RFalcon, ReactiveReport, Winner};
use rand_pcg::Pcg32;

use super::Error;
use super::pair::{
    Agents, Pair, Prediction, Then, adopt, classify, node_counts, one_hot, sync_shadow,
    weight_diff, widen,
};
use super::record::{Learned, Query};
use super::translate::reference_params;
use crate::reactive::RefReactiveAgent;

/// A core R-FALCON agent (`f32`) and the reference agent, for [`super::Lockstep`].
pub type ReactivePair<const S: usize, const A: usize, const C: usize> =
    Agents<RFalcon<f32, S, A, C>, RefReactiveAgent>;

impl<const S: usize, const A: usize, const C: usize> ReactivePair<S, A, C> {
    /// Both agents, fresh, with the core's `params` (the reference gets them through
    /// [`reference_params`]).
    pub fn new(params: &Params) -> Result<Self, Error> {
        let config = params.check().map_err(Error::Params)?;
        let reference = RefReactiveAgent::new(reference_params(params, C)?, S, A);
        let network = reference.network().clone();
        Ok(Self::of(RFalcon::new(&config), reference, &network))
    }
}

impl<const S: usize, const A: usize, const C: usize> Pair for ReactivePair<S, A, C> {
    type Report = ReactiveReport;

    fn begin_trial(&mut self, start_reward: f32) -> f64 {
        self.core
            .begin_trial(start_reward)
            .expect("the start reward lies in [0, 1]");
        self.reference.begin_trial(f64::from(start_reward));
        0.0
    }

    fn query(&self, state: &[f32], valid: u8, label: &str) -> Query {
        let net = self.core.network();
        let choice = self
            .core
            .winner(state)
            .expect("the state is valid on both sides");
        let core_template = match choice.winner {
            Winner::Committed(j) => *net.categories()[j].action_template(),
            Winner::Uncommitted => [1.0; A],
        };
        let wide = widen(state);
        let ones = [1.0; A];
        let x = [wide.as_slice(), &ones, &[1.0, 0.0]];
        let gamma = self.reference.params().rfalcon_gamma;
        let (winner, _) = self.reference.network().predict(x[0], x[1], x[2], gamma);
        let template = self.reference.network().weights(winner)[1];
        let is_valid = |a: usize| valid & (1 << a) != 0;
        Query {
            core_values: (0..A)
                .map(|a| is_valid(a).then(|| f64::from(core_template[a])))
                .collect(),
            reference_values: (0..A).map(|a| is_valid(a).then(|| template[a])).collect(),
            winners: vec![
                Prediction {
                    label: format!("{label}the state"),
                    actions: (0..A).filter(|&a| is_valid(a)).collect(),
                    net: self.reference.network(),
                    x,
                    gamma,
                    core: (choice.winner, f64::from(choice.value)),
                }
                .compare(),
            ],
        }
    }

    fn next_state_query(&self, _then: Then<'_>) -> Option<Query> {
        None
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
            .act(
                state,
                falcon_core::ActionSet::from_mask(u32::from(valid)),
                core,
            )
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
        _core: &mut Pcg32,
        _reference: &mut Pcg32,
    ) -> (ReactiveReport, Learned) {
        let terminated = then.terminated();
        let clock = self.reference.network().step_clock();
        let c = self
            .core
            .learn(reward, terminated)
            .expect("the reward lies in [0, 1]");
        let r = self.reference.learn(f64::from(reward), terminated);
        let feedback = match r.rewarded {
            Some(true) => Feedback::Reward,
            Some(false) => Feedback::Penalty,
            None => Feedback::Skipped,
        };
        let mismatch = if c.feedback != feedback {
            Some((
                format!("feedback: core {:?}, reference {feedback:?}", c.feedback),
                None,
            ))
        } else {
            match (&c.outcome, &r.outcome) {
                (Some(co), Some(ro)) => {
                    let (a, rv) = if feedback == Feedback::Reward {
                        (one_hot(A, c.action), [1.0, 0.0])
                    } else {
                        let a = one_hot(A, c.action).iter().map(|v| 1.0 - v).collect();
                        let reward = f64::from(reward);
                        (a, [reward, 1.0 - reward])
                    };
                    let gamma = self.reference.params().rfalcon_gamma;
                    classify(&self.shadow, [&self.state, &a, &rv], gamma, clock, co, ro)
                }
                (None, None) => None,
                (co, ro) => Some((format!("learning: core {co:?}, reference {ro:?}"), None)),
            }
        };
        let changed = r.outcome.and_then(|o| o.node());
        sync_shadow(&mut self.shadow, self.reference.network(), changed);
        let learned = Learned {
            q_new_diff: None,
            mismatch,
        };
        (c, learned)
    }

    fn end_trial(&mut self) {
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
