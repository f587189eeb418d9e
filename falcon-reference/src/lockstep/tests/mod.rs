//! Tests of the lockstep engine: the replay on worked examples (`replay`), and the engine's
//! bookkeeping, the translation and whole runs of both pairs (`engine`).

mod engine;
mod replay;

use crate::network::{RefNetwork, RefNode};
use crate::params::RefParams;

use super::Tolerances;
use super::replay::{Search, SearchEnd, reach};

/// A network of 2-wide states, one action and the two reward values, with nodes `nodes` (state
/// template, confidence) that hold action 1 and reward (0.5, 0.5), last used at step 0.
pub(super) fn network(params: RefParams, nodes: &[([f64; 2], f64)]) -> RefNetwork {
    let mut net = RefNetwork::new([2, 1, 2], params);
    *net.nodes_mut() = nodes
        .iter()
        .map(|&(state, confidence)| RefNode {
            state: state.to_vec(),
            action: vec![1.0],
            reward: vec![0.5, 0.5],
            confidence,
            last_used: 0,
        })
        .collect();
    net
}

/// Choice on the state only.
pub(super) const STATE_ONLY: [f64; 3] = [1.0, 0.0, 0.0];

pub(super) const TOL: Tolerances = Tolerances::F32_AGAINST_F64;

pub(super) fn params(vigilance: [f64; 3]) -> RefParams {
    RefParams {
        vigilance,
        ..RefParams::delayed()
    }
}

pub(super) fn learning(
    net: &RefNetwork,
    x1: [f64; 2],
    x2: [f64; 1],
    x3: [f64; 2],
    target: SearchEnd,
) -> Option<Vec<String>> {
    let search = Search::Learning { clock: 1 };
    reach(net, [&x1, &x2, &x3], STATE_ONLY, search, target, &TOL)
}
