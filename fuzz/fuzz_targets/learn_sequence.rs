//! Arbitrary parameters (through `Params::check`) and an arbitrary sequence of calls on a
//! TD-FALCON agent, an R-FALCON agent or a bare network, for `f32` and `I16F16` and capacities
//! 1, 3 and 8, invalid inputs included; the invariants are checked after every call (see
//! `falcon_fuzz::sequence`).

#![no_main]

use arbitrary::Arbitrary;
use falcon_fuzz::params::SaneParams;
use falcon_fuzz::sequence::{NetOp, ReactiveOp, TdOp, run_network, run_reactive, run_td};
use falcon_fuzz::{Fixed, MAX_OPS};
use libfuzzer_sys::fuzz_target;

#[derive(Debug, Arbitrary)]
enum Ops {
    Td(Vec<TdOp>),
    Reactive(Vec<ReactiveOp>),
    Network(Vec<NetOp>),
}

#[derive(Debug, Arbitrary)]
struct Input {
    params: SaneParams,
    fixed: bool,
    capacity: u8,
    seed: u64,
    ops: Ops,
}

macro_rules! run {
    ($s:ty, $cap:expr, $input:expr, $config:expr) => {
        match &$input.ops {
            Ops::Td(ops) => {
                run_td::<$s, $cap>($config, $input.seed, &ops[..ops.len().min(MAX_OPS)])
            }
            Ops::Reactive(ops) => {
                run_reactive::<$s, $cap>($config, $input.seed, &ops[..ops.len().min(MAX_OPS)])
            }
            Ops::Network(ops) => run_network::<$s, $cap>($config, &ops[..ops.len().min(MAX_OPS)]),
        }
    };
}

fuzz_target!(|input: Input| {
    let Ok(config) = input.params.0.check() else {
        return;
    };
    match (input.fixed, input.capacity % 3) {
        (false, 0) => run!(f32, 1, input, &config),
        (false, 1) => run!(f32, 3, input, &config),
        (false, _) => run!(f32, 8, input, &config),
        (true, 0) => run!(Fixed, 1, input, &config),
        (true, 1) => run!(Fixed, 3, input, &config),
        (true, _) => run!(Fixed, 8, input, &config),
    }
});
