//! Criterion benchmarks of the core's step against the network size (16 to 1024 committed
//! nodes, grown by real minefield learning), for `f32` and `I16F16`, with prediction (the value
//! query of every valid action), learning alone (the TD update and the learning search after an
//! action) and a whole sense-act-learn step measured separately.
//!
//! `cargo bench -p host-sim --bench step`. Timings on a shared 2-core machine are noisy; the
//! CI budget uses instruction counts instead (`.ci/budget.sh`).

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use falcon_core::Scalar;
use fixed::types::I16F16;
use host_sim::bench::{World, core_act, core_learn, core_step, grow};
use std::hint::black_box;

const SIZES: [usize; 4] = [16, 64, 256, 1024];

fn bench_scalar<S: Scalar>(c: &mut Criterion, name: &str) {
    let mut group = c.benchmark_group(format!("step-{name}"));
    for nodes in SIZES {
        let (agent, world) = grow::<S>(nodes, 1);
        group.bench_function(format!("predict/{nodes}"), |b| {
            b.iter(|| black_box(agent.q_values(black_box(world.state()), world.valid())))
        });
        group.bench_function(format!("learn/{nodes}"), |b| {
            b.iter_batched_ref(
                || {
                    let (mut a, mut w) = (agent.clone(), world.clone());
                    let (step, done) = core_act(&mut a, &mut w);
                    (a, w, step, done)
                },
                |(a, w, step, done)| core_learn(a, w, step, *done),
                // One fresh copy per iteration, just written, so in cache, like the agent of a
                // running device (a batch of copies would measure cache misses).
                BatchSize::PerIteration,
            )
        });
        group.bench_function(format!("sense-act-learn/{nodes}"), |b| {
            b.iter_batched_ref(
                || (agent.clone(), world.clone()),
                |(a, w): &mut (_, World)| core_step(a, w),
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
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
