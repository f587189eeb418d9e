//! The `I16F16` core against the `f64` reference, within the precision contract of
//! `falcon_core::scalar` (issue: fixed-point arithmetic).
//!
//! The streams are minefield-shaped (five complement-coded sonar readings, a one-hot bearing of
//! eight, five one-hot actions, a complement-coded Q) with every input on a grid of 2⁻⁸, so both
//! implementations start from the same numbers exactly. Learning is fast (β = 1), so templates
//! are minima of inputs and stay exact in both. What the fixed-point core rounds is the choice
//! function (the cached inverse denominators and the products), the vigilance products ρ·|x|
//! and the confidences. The compared quantities and their tolerances (Δ = 2⁻¹⁶):
//!
//! | quantity | tolerance | why |
//! |---|---|---|
//! | choice value T of the winner | [`CHOICE_TOL`] = 2·10⁻⁴ | the contract's bound for the minefield is ≈ 5·10⁻⁵ |
//! | winner of a prediction | equal unless the reference's two best choice values are within [`CHOICE_TOL`] | a near-tie may rank differently |
//! | state, action and reward templates | exact, after every presentation whose outcome agrees | minima of grid values |
//! | confidence | (steps + 1)·Δ | at most Δ/2 per update (decay every step, reinforce on resonance) |
//! | learning outcome | equal, or a near-tie: rare (below 3% of presentations), after which the reference adopts the core's nodes | the search's order and its vigilance tests are knife-edge decisions too |

use crate::common::{
    Script, minefield_state, one_hot, ref_params, widen, widen_nodes, widen_scalars as wide, winner,
};
use falcon_core::{Falcon, InputPolicy, Params, Pattern, Scalar};
use falcon_reference::RefNetwork;
use falcon_reference::lockstep::replay::SearchEnd;
use fixed::types::I16F16;

/// Choice values of the fixed-point core against the reference, and the near-tie margin.
const CHOICE_TOL: f64 = 2e-4;
/// The resolution of `I16F16`.
const DELTA: f64 = 1.0 / 65_536.0;

type Core = Falcon<I16F16, 18, 5, 16>;

/// A value on the grid of 2⁻⁸.
fn grid(script: &mut Script) -> f32 {
    script.below(257) as f32 / 256.0
}

#[derive(Debug, Default)]
struct Tally {
    predictions: u64,
    prediction_near_ties: u64,
    presentations: u64,
    learn_near_ties: u64,
    /// Evictions and merges: the network filled up.
    evictions: u64,
    max_choice_diff: f64,
}

/// Predictions and learning of one scripted stream, checked presentation by presentation.
fn stream(seed: u64, presentations: u64) -> Tally {
    let params = Params::delayed_reward();
    let config = params.check().expect("valid parameters");
    let mut core = Core::new(&config);
    let mut reference = RefNetwork::new([18, 5, 2], ref_params(&params, 16));
    let gamma = [0.5f32, 0.5, 0.0];
    let wide_gamma = gamma.map(f64::from);
    let mut script = Script::new(seed);
    let mut tally = Tally::default();
    for step in 0..presentations {
        let sonar: Vec<f32> = (0..5).map(|_| grid(&mut script)).collect();
        let s = minefield_state(&sonar, 8, script.below(8));
        for a in 0..5 {
            let x = Pattern::<I16F16, 18, 5>::new(
                s.as_slice(),
                one_hot(5, a).as_slice(),
                &[1.0, 1.0],
                InputPolicy::Reject,
            )
            .expect("valid inputs");
            let c = core.predict(&x, &gamma.map(I16F16::from_f32));
            let (w, t) =
                reference.predict(&widen(&s), &widen(&one_hot(5, a)), &[1.0, 1.0], wide_gamma);
            tally.predictions += 1;
            if winner(c.winner) == w {
                let rt = w.map_or(t[t.len() - 1], |j| t[j]);
                let diff = (f64::from(c.value.to_f32()) - rt).abs();
                assert!(
                    diff <= CHOICE_TOL,
                    "seed {seed} step {step}: choice {diff:e}"
                );
                tally.max_choice_diff = tally.max_choice_diff.max(diff);
            } else {
                let mut v = t.clone();
                v.sort_by(|a, b| b.total_cmp(a));
                assert!(
                    v[0] - v[1] < CHOICE_TOL,
                    "seed {seed} step {step}: winners {:?} / {w:?} differ without a near-tie: {t:?}",
                    c.winner
                );
                tally.prediction_near_ties += 1;
            }
        }
        let q = grid(&mut script);
        let a = script.below(5);
        let x = Pattern::<I16F16, 18, 5>::new(
            s.as_slice(),
            one_hot(5, a).as_slice(),
            &[q, 1.0 - q],
            InputPolicy::Reject,
        )
        .expect("valid inputs");
        let out = core.learn(&x, &gamma.map(I16F16::from_f32));
        let r = reference.learn(
            &widen(&s),
            &widen(&one_hot(5, a)),
            &[f64::from(q), f64::from(1.0 - q)],
            wide_gamma,
        );
        tally.presentations += 1;
        if matches!(
            SearchEnd::of_core(&out),
            SearchEnd::Evicted(_) | SearchEnd::Merged(_)
        ) {
            tally.evictions += 1;
        }
        if SearchEnd::of_core(&out) != SearchEnd::of_reference(&r) {
            tally.learn_near_ties += 1;
            *reference.nodes_mut() = widen_nodes(core.categories());
        }
        if let falcon_core::LearnOutcome::Resonated { index } = out {
            core.reinforce(index);
            reference.reinforce(index);
        }
        core.end_step();
        reference.end_step();
        assert_eq!(
            core.len(),
            reference.len(),
            "seed {seed} step {step}: node counts"
        );
        let confidence_tol = (step as f64 + 2.0) * DELTA;
        for (j, (n, m)) in core.categories().iter().zip(reference.nodes()).enumerate() {
            assert_eq!(
                wide(n.state_template()),
                m.state,
                "seed {seed} step {step} node {j}"
            );
            assert_eq!(
                wide(n.action_template()),
                m.action,
                "seed {seed} step {step} node {j}"
            );
            assert_eq!(
                wide(n.reward_template()),
                m.reward,
                "seed {seed} step {step} node {j}"
            );
            let dc = (f64::from(n.confidence().to_f32()) - m.confidence).abs();
            assert!(
                dc <= confidence_tol,
                "seed {seed} step {step} node {j}: confidence {dc:e}"
            );
        }
    }
    tally
}

#[test]
fn fixed_point_core_follows_the_reference_within_the_contract() {
    let mut total = Tally::default();
    for seed in 1..=4 {
        let t = stream(seed, 300);
        total.predictions += t.predictions;
        total.prediction_near_ties += t.prediction_near_ties;
        total.presentations += t.presentations;
        total.learn_near_ties += t.learn_near_ties;
        total.evictions += t.evictions;
        total.max_choice_diff = total.max_choice_diff.max(t.max_choice_diff);
    }
    eprintln!("{total:?}");
    assert!(
        total.learn_near_ties * 33 <= total.presentations,
        "{total:?}"
    );
    assert!(
        total.prediction_near_ties * 100 <= total.predictions,
        "{total:?}"
    );
    // The comparison compares something: rounded choice values, and a network that filled up.
    assert!(total.max_choice_diff > 0.0, "{total:?}");
    assert!(total.evictions > 0, "{total:?}");
}
