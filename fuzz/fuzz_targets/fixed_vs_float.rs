//! The same arbitrary stream through an `f32` and an `I16F16` network (or TD-FALCON agent) stays
//! within the precision contract of `falcon_core::scalar` until the first near-tie (see
//! `falcon_fuzz::diff` for the tolerances and the near-tie rule).

#![no_main]

use arbitrary::Arbitrary;
use falcon_fuzz::MAX_OPS;
use falcon_fuzz::diff::{NetOp, TdOp, run_network, run_td};
use falcon_fuzz::params::{SaneParams, for_contract};
use libfuzzer_sys::fuzz_target;

#[derive(Debug, Arbitrary)]
enum Stream {
    Network(Vec<NetOp>),
    Td(Vec<TdOp>),
}

#[derive(Debug, Arbitrary)]
struct Input {
    params: SaneParams,
    seed: u64,
    stream: Stream,
}

fuzz_target!(|input: Input| {
    let mut p = for_contract(input.params.0);
    if let Stream::Td(_) = input.stream {
        // The value query of TD-FALCON competes on state and action only (the reward field is
        // (1, 1)): with γ₃ = 0 its choice values do not depend on the learned Q values, which
        // differ between the scalars.
        p.contribution[2] = 0.0;
        if p.contribution == [0.0; 3] {
            p.contribution[0] = 0.5;
        }
    }
    let Ok(config) = p.check() else {
        return;
    };
    match &input.stream {
        Stream::Network(ops) => run_network(&config, &ops[..ops.len().min(MAX_OPS)]),
        Stream::Td(ops) => run_td(&config, input.seed, &ops[..ops.len().min(MAX_OPS)]),
    }
});
