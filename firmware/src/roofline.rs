//! The device roofline: the cost of reading every template weight of the network once.
//!
//! Issue 9 measures the host's step against a *roofline*: one streaming pass that reads each
//! template weight of the N nodes once, takes its fuzzy AND (minimum) with an input value and
//! sums the results per node (`host-sim bench`, `host-sim/src/bench.rs`). It is the least work
//! of any implementation that reads every weight once per step. This module measures the same
//! pass on the device, in instructions, so that the agent's instructions per node and step can
//! be set against what one pass over a node's weights costs on this core and with this scalar.
//!
//! The pass runs over the trained network in place: per node, the state, action and reward
//! templates (18 + 5 + 2 = 25 weights), each against an input of the same channel, with the
//! fastest min-and-sum for values in `[0, 1]` ([`MinSum`]: four interleaved `f32` lanes, or one
//! exact integer sum for `I16F16`, the sums falcon-core's own kernels make). The inputs are the
//! last observed state, the action one-hot at 0 and the reward (0.5, 0.5), as on the host.
//! [`core::hint::black_box`] keeps the compiler from hoisting work out of the repeated passes.
//!
//! The agent does *not* read all 25 weights of every node: an input's binary tail (the bearing's
//! one-hot) lets it read 10 + 1 state weights and one action weight. So the roofline is the
//! issue's yardstick, not a lower bound on the agent's cost; the agent's ratio to it says how
//! much beyond one pass a step costs.

use core::hint::black_box;

use falcon_core::{Category, Scalar};
use fixed::types::I16F16;

use crate::meter::Meter;

/// Σ min(x_i, w_i) of two vectors of values in `[0, 1]`, by the fastest exact route of the
/// scalar (the core's kernels are private to it).
pub trait MinSum: Scalar {
    /// The sum.
    fn min_sum<const K: usize>(x: &[Self; K], w: &[Self; K]) -> Self;
}

impl MinSum for f32 {
    /// Four interleaved lanes, added as (l0 + l1) + (l2 + l3).
    #[inline(always)]
    fn min_sum<const K: usize>(x: &[f32; K], w: &[f32; K]) -> f32 {
        let mut l = [0.0f32; 4];
        for (i, (a, b)) in x.iter().zip(w).enumerate() {
            l[i % 4] += if a < b { *a } else { *b };
        }
        (l[0] + l[1]) + (l[2] + l[3])
    }
}

impl MinSum for I16F16 {
    /// One exact integer sum (at most 2^16 per term, so no overflow), out of line.
    #[inline(never)]
    fn min_sum<const K: usize>(x: &[I16F16; K], w: &[I16F16; K]) -> I16F16 {
        let sum = x
            .iter()
            .zip(w)
            .fold(0i32, |s, (a, b)| s.wrapping_add(a.to_bits().min(b.to_bits())));
        I16F16::from_bits(sum)
    }
}

/// Passes over the network per measurement (their mean is reported).
pub const PASSES: u32 = 16;

/// What a roofline measurement found.
pub struct Roofline {
    /// Instructions of all [`PASSES`] passes.
    pub insns: u64,
    /// Nodes visited in all passes (`PASSES` × the committed nodes).
    pub node_passes: u64,
}

/// Σ min(x_i, w_i) of one channel.
#[inline(always)]
fn channel<S: MinSum, const K: usize>(x: &[S; K], w: &[S; K]) -> S {
    S::min_sum(x, w)
}

/// One pass: the sum of every node's three channel overlaps into its slot of `out`, as the
/// host's roofline writes one value per node.
#[inline(never)]
fn pass<S: MinSum, const STATE: usize, const ACTION: usize>(
    nodes: &[Category<S, STATE, ACTION>],
    state: &[S; STATE],
    action: &[S; ACTION],
    reward: &[S; 2],
    out: &mut [S],
) {
    for (node, o) in nodes.iter().zip(out.iter_mut()) {
        let s = channel(state, node.state_template());
        let a = channel(action, node.action_template());
        let r = channel(reward, node.reward_template());
        *o = s.sat_add(a).sat_add(r);
    }
}

/// Measures [`PASSES`] passes over `nodes` with the input `state` (values in `[0, 1]`); `out`
/// (one slot per node, at least as many as `nodes`) receives the overlaps.
pub fn measure<S: MinSum, const STATE: usize, const ACTION: usize>(
    meter: &mut Meter,
    nodes: &[Category<S, STATE, ACTION>],
    state: &[f32; STATE],
    out: &mut [S],
) -> Roofline {
    let state = state.map(S::from_f32);
    let mut action = [S::ZERO; ACTION];
    if let Some(first) = action.first_mut() {
        *first = S::ONE;
    }
    let reward = [S::from_f32(0.5); 2];
    let ((), ticks) = meter.time(|| {
        for _ in 0..PASSES {
            pass(
                black_box(nodes),
                black_box(&state),
                black_box(&action),
                black_box(&reward),
                black_box(&mut *out),
            );
            black_box(&*out);
        }
    });
    Roofline {
        insns: meter.insns(ticks),
        node_passes: u64::from(PASSES) * nodes.len().min(out.len()) as u64,
    }
}
