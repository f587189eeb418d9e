//! Criterion benchmarks of the core's step against the network size (16 to 1024 committed
//! nodes, grown by real minefield learning), for `f32` and `I16F16`, with prediction (the value
//! query of every valid action), learning alone (the TD update and the learning search after an
//! action) and a whole sense-act-learn step measured separately; beside them, a bare network's
//! `predict_actions` followed by `learn` of the same state (the network keeps the state pass
//! between the two, as the agent does).
//!
//! `cargo bench -p host-sim --features criterion --bench step`. Timings on a shared 2-core machine are noisy; the
//! CI budget uses instruction counts instead (`.ci/budget.sh`).

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use falcon_core::{Falcon, InputPolicy, Pattern, Scalar, Winner};
use falcon_tasks::minefield::{Config as FieldConfig, Minefield};
use fixed::types::I16F16;
use host_sim::bench::{MAX_NODES, World, core_act, core_learn, core_step, grow};
use std::hint::black_box;

const SIZES: [usize; 4] = [16, 64, 256, 1024];

fn bench_scalar<S: Scalar>(c: &mut Criterion, name: &str) {
    let mut group = c.benchmark_group(format!("step-{name}"));
    for nodes in SIZES {
        let field = Minefield::new(FieldConfig::default(), 1).expect("the paper's field");
        let vigilance = falcon_core::Params::delayed_reward().vigilance[0];
        let (agent, world) = grow::<S, Minefield, 18, 5>(nodes, vigilance, World::new(field, 1));
        group.bench_function(format!("predict/{nodes}"), |b| {
            b.iter(|| black_box(agent.q_values(black_box(world.state()), world.valid())))
        });
        group.bench_function(format!("learn/{nodes}"), |b| {
            b.iter_batched_ref(
                || {
                    let (mut a, mut w) = (agent.clone(), world.clone());
                    let moved = core_act(&mut a, &mut w);
                    (a, w, moved)
                },
                |(a, w, moved)| core_learn(a, w, moved),
                // One fresh copy per iteration, just written, so in cache, like the agent of a
                // running device (a batch of copies would measure cache misses).
                BatchSize::PerIteration,
            )
        });
        let net: Falcon<S, 18, 5, MAX_NODES> = agent.network().clone();
        let state: [f32; 18] = world.state().try_into().expect("the minefield's state");
        let valid = world.valid();
        group.bench_function(format!("network-predict-learn/{nodes}"), |b| {
            b.iter_batched_ref(
                || {
                    // The network keeps the pass of the last state it saw: move it to another
                    // state, so that the timed step computes its own, as a device's would.
                    let mut n = net.clone();
                    let elsewhere = [S::from_f32(0.5); 18];
                    n.predict_actions(&elsewhere, valid, &n.contribution());
                    n
                },
                |n| predict_learn(n, &state, valid),
                BatchSize::PerIteration,
            )
        });
        group.bench_function(format!("sense-act-learn/{nodes}"), |b| {
            b.iter_batched_ref(
                || (agent.clone(), world.clone()),
                |(a, w): &mut (_, World<Minefield>)| core_step(a, w),
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

/// A bare network's step: the value query of `state`, the action of the best first-component
/// Q (lowest index on ties), and the learning presentation of that action with a Q a little
/// above it.
fn predict_learn<S: Scalar>(
    net: &mut Falcon<S, 18, 5, MAX_NODES>,
    state: &[f32; 18],
    valid: falcon_core::ActionSet,
) {
    let s = state.map(S::from_f32);
    let gamma = net.contribution();
    let choices = net.predict_actions(&s, valid, &gamma);
    let mut best = (f32::MIN, 0);
    for a in valid.iter() {
        let q = match choices[a].map(|c| c.winner) {
            Some(Winner::Committed(j)) => net.categories()[j].reward_template()[0].to_f32(),
            _ => 0.5,
        };
        if q > best.0 {
            best = (q, a);
        }
    }
    let (q, a) = best;
    let mut action = [0.0; 5];
    action[a] = 1.0;
    let q = (q + 0.05).min(1.0);
    let p = Pattern::new(state, &action, &[q, 1.0 - q], InputPolicy::Reject).expect("valid input");
    black_box(net.learn(&p, &gamma));
}

fn benches(c: &mut Criterion) {
    bench_scalar::<f32>(c, "f32");
    bench_scalar::<I16F16>(c, "fixed");
}

criterion_group! {
    name = step;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benches
}
criterion_main!(step);
