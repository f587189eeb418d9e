//! Arbitrary parameter values never panic the builder (`Params::check`), its errors display,
//! and what it accepts lies in the documented domains and builds networks and agents of both
//! scalars that take a step without panicking.

#![no_main]

use falcon_core::{
    ActionSet, Config, Exploration, Falcon, Next, Params, Pattern, RFalcon, Scalar, TdFalcon,
};
use falcon_fuzz::Fixed;
use falcon_fuzz::invariants::{check_network, check_unit};
use falcon_fuzz::params::AnyParams;
use libfuzzer_sys::fuzz_target;
use rand_core::SeedableRng;

/// The documented domains, checked independently of `Params::check`.
fn in_domain(p: &Params) -> bool {
    let unit = |v: f32| (0.0..=1.0).contains(&v);
    let c = &p.confidence;
    let td = &p.td;
    p.choice.iter().all(|a| a.is_finite() && *a > 0.0)
        && p.learning_rate.iter().all(|b| *b > 0.0 && *b <= 1.0)
        && p.contribution.iter().all(|g| unit(*g))
        && p.contribution.iter().any(|g| *g > 0.0)
        && p.vigilance.iter().all(|r| unit(*r))
        && p.prediction_vigilance.iter().all(|r| unit(*r))
        && [
            p.match_tracking,
            c.initial,
            c.reinforce,
            c.penalize,
            c.decay,
            c.prune_threshold,
            td.learning_rate,
            td.discount,
            td.initial_q,
            td.success_value,
            td.failure_value,
        ]
        .into_iter()
        .all(unit)
        && p.reactive.contribution.iter().all(|g| unit(*g))
        && p.reactive.contribution.iter().any(|g| *g > 0.0)
        && match p.exploration {
            Exploration::EpsilonGreedy { start, decay, min } => {
                unit(start) && unit(decay) && unit(min)
            }
            Exploration::Greedy => true,
            Exploration::Softmax { temperature } => temperature.is_finite() && temperature > 0.0,
            // A variant this target does not know the domain of.
            _ => false,
        }
}

fn one_step<S: Scalar>(config: &Config) {
    let mut rng = rand_pcg::Pcg32::seed_from_u64(0);
    let s = [0.25, 0.75, 1.0, 0.0];
    let mut net = Falcon::<S, 4, 3, 2>::new(config);
    let gamma = net.contribution();
    let p = Pattern::new(&s, &[0.0, 1.0, 0.0], &[0.5, 0.5], Default::default()).unwrap();
    for _ in 0..3 {
        let _ = net.predict(&p, &gamma);
        let _ = net.learn(&p, &gamma);
        net.end_step();
        net.prune();
    }
    check_network(&net);

    let mut td = TdFalcon::<S, 4, 3, 2>::new(config);
    for r in [0.0, 1.0, 0.5] {
        td.act(&s, ActionSet::all(3), &mut rng).unwrap();
        let next = Next::Continue {
            state: &s,
            valid: ActionSet::all(3),
        };
        let report = td.learn(r, next, &mut rng).unwrap();
        check_unit("Q", report.q);
        check_unit("Q_new", report.q_new);
        td.end_trial();
        check_unit("epsilon", td.epsilon());
    }
    check_network(td.network());

    let mut rf = RFalcon::<S, 4, 3, 2>::new(config);
    rf.begin_trial(0.5).unwrap();
    for r in [0.0, 1.0, 0.5] {
        rf.act(&s, ActionSet::all(3), &mut rng).unwrap();
        rf.learn(r, r == 0.5).unwrap();
    }
    check_network(rf.network());
}

fuzz_target!(|input: AnyParams| {
    let p = input.0;
    match p.check() {
        Ok(config) => {
            assert!(in_domain(&p), "check accepted {p:?}");
            assert_eq!(config.params(), &p);
            one_step::<f32>(&config);
            one_step::<Fixed>(&config);
        }
        Err(e) => {
            assert!(!in_domain(&p), "check refused {p:?}: {e}");
            let _ = e.to_string();
        }
    }
});
