//! Arbitrary parameters: a preset with a few fields changed.

use arbitrary::{Arbitrary, Result, Unstructured};
use falcon_core::{CapacityPolicy, Exploration, InputPolicy, Params, QReadout, SarsaMode, TdRule};

use crate::inputs::{Bad, grid};

/// Any parameter values, in or out of their domains: for the builder's own target.
#[derive(Debug, Clone, Copy)]
pub struct AnyParams(pub Params);

/// Parameters that are mostly in their domains (values 0, 1, units, small and large positives,
/// sometimes a bad one): for targets that want to get past [`Params::check`] and learn.
#[derive(Debug, Clone, Copy)]
pub struct SaneParams(pub Params);

impl<'a> Arbitrary<'a> for AnyParams {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        params(u, true).map(AnyParams)
    }
}

impl<'a> Arbitrary<'a> for SaneParams {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        params(u, false).map(SaneParams)
    }
}

/// A parameter value. `wild` draws out-of-domain values often.
fn value(u: &mut Unstructured<'_>, wild: bool) -> Result<f32> {
    let tag: u8 = u.arbitrary()?;
    let kinds = if wild { 10 } else { 7 };
    Ok(match tag % kinds {
        0 => 0.0,
        1 => 1.0,
        2 => 1.0 / f32::from(u.int_in_range(1u8..=10)?),
        3 => 10f32.powi(-i32::from(u.int_in_range(1u8..=9)?)),
        4 => f32::from(u.int_in_range(1u16..=1000)?),
        5 | 6 => f32::from(u.arbitrary::<u16>()?) / 65_535.0,
        7 => -f32::from(u.arbitrary::<u8>()?) / 16.0,
        8 => u.arbitrary::<Bad>()?.0,
        _ => f32::from_bits(u.arbitrary()?),
    })
}

fn params(u: &mut Unstructured<'_>, wild: bool) -> Result<Params> {
    let mut p = match u.arbitrary::<u8>()? % 3 {
        0 => Params::delayed_reward(),
        1 => Params::immediate_reward(),
        _ => Params::paper_immediate_reward(),
    };
    let tweaks = u.int_in_range(0u8..=14)?;
    for _ in 0..tweaks {
        let field: u8 = u.arbitrary()?;
        let v = value(u, wild)?;
        let k = usize::from(field % 3);
        let c = &mut p.confidence;
        let td = &mut p.td;
        match field % 40 {
            0 => p.choice[k] = v,
            1 => p.learning_rate[k] = v,
            2 => p.contribution[k] = v,
            3 | 4 => p.vigilance[k] = v,
            5 => p.prediction_vigilance[k] = v,
            6 => p.match_tracking = v,
            7 => c.initial = v,
            8 => c.reinforce = v,
            9 => c.penalize = v,
            10 => c.decay = v,
            11 => c.prune_threshold = v,
            12 => td.learning_rate = v,
            13 => td.discount = v,
            14 => td.initial_q = v,
            15 => td.success_value = v,
            16 => td.failure_value = v,
            17 => p.reactive.contribution[k] = v,
            18 | 19 => {
                td.rule = [
                    TdRule::QLearning,
                    TdRule::BoundedQLearning,
                    TdRule::Sarsa,
                    TdRule::BoundedSarsa,
                ][usize::from(field / 40) % 4]
            }
            20 => {
                td.readout = [
                    QReadout::FirstComponent,
                    QReadout::Ratio,
                    QReadout::Centroid,
                ][usize::from(field / 40) % 3]
            }
            21 => {
                td.sarsa = if field & 0x40 == 0 {
                    SarsaMode::OnPolicy
                } else {
                    SarsaMode::Independent
                }
            }
            22 => td.immediate_reward_as_q = field & 0x40 != 0,
            23 | 24 => {
                p.on_capacity = [
                    CapacityPolicy::EvictRedundant,
                    CapacityPolicy::EvictLowestConfidence,
                    CapacityPolicy::RefuseToLearn,
                ][usize::from(field / 40) % 3]
            }
            25 | 26 => {
                p.input_policy = if field & 0x40 == 0 {
                    InputPolicy::Reject
                } else {
                    InputPolicy::Clamp
                }
            }
            27 => {
                p.overwrite_on_perfect_state_match = field & 0x40 != 0;
                p.overwrite_on_perfect_state_action_match = field & 0x20 != 0;
            }
            28 => p.reactive.learn_on_terminal_only = field & 0x40 != 0,
            29 => p.reactive.random_ties = field & 0x40 != 0,
            30 | 31 => {
                p.exploration = Exploration::EpsilonGreedy {
                    start: v,
                    decay: value(u, wild)?,
                    min: value(u, wild)?,
                }
            }
            32 => p.exploration = Exploration::Greedy,
            33 => p.exploration = Exploration::Softmax { temperature: v },
            // More weight on the parameters that shape learning most.
            34 | 35 => p.vigilance[0] = v,
            36 => p.vigilance[2] = v,
            37 => c.decay = v / 4.0,
            _ => c.prune_threshold = v,
        }
    }
    Ok(p)
}

/// `p` adapted to the precision contract of the fixed-point scalar: every value on the 2⁻¹⁶
/// grid (so both scalars start from the same numbers), fast learning (β = 1: templates stay
/// exact), a Q readout and an exploration policy whose decisions compare values the contract
/// bounds (no ratio readout, no softmax).
pub fn for_contract(mut p: Params) -> Params {
    let g = |v: &mut f32| *v = grid(*v);
    p.choice.iter_mut().for_each(g);
    p.learning_rate = [1.0; 3];
    p.contribution.iter_mut().for_each(g);
    p.vigilance.iter_mut().for_each(g);
    p.prediction_vigilance.iter_mut().for_each(g);
    g(&mut p.match_tracking);
    let c = &mut p.confidence;
    for v in [
        &mut c.initial,
        &mut c.reinforce,
        &mut c.penalize,
        &mut c.decay,
        &mut c.prune_threshold,
    ] {
        g(v);
    }
    let td = &mut p.td;
    for v in [
        &mut td.learning_rate,
        &mut td.discount,
        &mut td.initial_q,
        &mut td.success_value,
        &mut td.failure_value,
    ] {
        g(v);
    }
    if td.readout == QReadout::Ratio {
        td.readout = QReadout::FirstComponent;
    }
    if matches!(p.exploration, Exploration::Softmax { .. }) {
        p.exploration = Exploration::Greedy;
    }
    p.reactive.contribution.iter_mut().for_each(g);
    p
}
