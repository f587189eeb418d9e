//! The engine's bookkeeping with a scripted pair, the translation, and whole minefield runs of
//! both pairs.

use falcon_core::{Category, Exploration, InputPolicy, Params, TdRule};

use super::super::minefield::{self, Agent, Spec};
use super::super::*;
use super::{network, params};
use crate::network::RefNetwork;

#[test]
fn the_reference_mirrors_the_core_or_says_what_it_cannot() {
    let mut p = Params::delayed_reward();
    let r = reference_params(&p, 64).unwrap();
    assert_eq!(r.capacity, 64);
    assert_eq!(r.vigilance, p.vigilance.map(f64::from));
    p.td.readout = falcon_core::QReadout::Ratio;
    assert_eq!(
        reference_params(&p, 64).unwrap().readout,
        crate::params::RefQReadout::Ratio
    );
    p.exploration = Exploration::Greedy;
    assert_eq!(
        reference_params(&p, 64),
        Err(Unsupported("greedy exploration"))
    );
    p = Params::delayed_reward();
    p.input_policy = InputPolicy::Clamp;
    let e = reference_params(&p, 64).unwrap_err();
    assert_eq!(e.to_string(), "the reference cannot mirror clamped inputs");
}

#[test]
fn nodes_widen_exactly_and_their_differences_are_measured() {
    let config = Params::delayed_reward().check().unwrap();
    let mut net = falcon_core::Falcon::<f32, 2, 1, 4>::new(&config);
    let x = falcon_core::Pattern::<f32, 2, 1>::new(
        &[0.3, 0.7],
        &[1.0],
        &[0.1, 0.9],
        InputPolicy::Reject,
    )
    .unwrap();
    net.learn(&x, &[1.0, 0.0, 0.0]);
    let wide = widen_nodes(net.categories());
    assert_eq!(wide.len(), 1);
    assert_eq!(wide[0].state, vec![f64::from(0.3f32), f64::from(0.7f32)]);
    assert_eq!(wide[0].reward, vec![f64::from(0.1f32), f64::from(0.9f32)]);
    let cats: &[Category<f32, 2, 1>] = net.categories();
    assert_eq!(NodeDiffs::of(cats, &wide), NodeDiffs::default());
    let mut off = wide.clone();
    off[0].state[1] += 0.25;
    off[0].reward[0] -= 0.125;
    off[0].confidence -= 0.5;
    let d = NodeDiffs::of(cats, &off);
    assert_eq!(d.templates, 0.25);
    assert_eq!(d.rewards, 0.125);
    assert_eq!(d.confidences, 0.5);
    assert_eq!(d.weights(), 0.25);
}

#[test]
fn then_tells_the_end_of_a_trial() {
    let s = [0.5f32];
    assert!(Then::Success.terminated());
    assert!(Then::Failure.terminated());
    assert!(!Then::Truncated(&s, 1).terminated());
    assert!(!Then::Continue(&s, 1).terminated());
}

fn spec(agent: Agent, rule: TdRule, trials: u32) -> Spec {
    let mut params = Params::immediate_reward();
    params.td.rule = rule;
    Spec {
        agent,
        params,
        field: falcon_tasks::minefield::Config {
            reward: falcon_tasks::minefield::RewardScheme::Immediate,
            ..falcon_tasks::minefield::Config::PAPER
        },
        trials,
        field_seed: 3,
        agent_seed: 4,
        strict: false,
    }
}

#[test]
fn minefield_runs_compare_every_move() {
    for (agent, rule) in [
        (Agent::Td, TdRule::BoundedQLearning),
        (Agent::Td, TdRule::Sarsa),
        (Agent::Reactive, TdRule::QLearning),
    ] {
        let c = minefield::run::<32>(&spec(agent, rule, 40)).unwrap();
        let r = &c.record;
        assert_eq!(r.unexplained, 0, "{agent:?}: {:#?}", r.first_unexplained);
        assert!(r.steps > 100, "{agent:?}: {}", r.steps);
        assert_eq!(r.presentations, r.steps);
        assert!(r.winner_queries >= r.steps);
        assert_eq!(c.core_nodes, c.reference_nodes);
        assert!(c.core_nodes > 5 && c.core_nodes <= 32);
        assert_eq!(c.action_agreement, r.action_agreement());
        assert!(r.max_q_diff <= Q_TOLERANCE && r.max_weight_diff <= Q_TOLERANCE);
        assert!(r.max_choice_diff > 0.0, "{agent:?}: something is compared");
        // The f32 rounding of the reward templates and of the confidences shows: the pairs
        // measure them (about 3e-8 to 8e-8 and 7e-7 to 9e-7 here).
        assert!(
            r.max_weight_diff > 0.0 && r.max_confidence_diff > 0.0,
            "{agent:?}"
        );
        if agent == Agent::Td {
            // ε is compared at the start of every trial, Q_new at every step.
            assert!(r.max_q_new_diff > 0.0 && r.max_q_new_diff <= Q_TOLERANCE);
            assert!(r.max_epsilon_diff <= 1e-6);
        } else {
            // R-FALCON has no ε, and no Q_new.
            assert_eq!((r.max_epsilon_diff, r.max_q_new_diff), (0.0, 0.0));
        }
    }
}

#[test]
fn a_run_refuses_what_it_cannot_compare() {
    let mut s = spec(Agent::Td, TdRule::QLearning, 1);
    s.params.exploration = Exploration::Greedy;
    assert!(matches!(
        minefield::run::<16>(&s),
        Err(Error::Unsupported(_))
    ));
    let mut s = spec(Agent::Td, TdRule::QLearning, 1);
    s.params.vigilance[0] = 2.0;
    assert!(matches!(minefield::run::<16>(&s), Err(Error::Params(_))));
    let mut s = spec(Agent::Reactive, TdRule::QLearning, 1);
    s.field.size = 0;
    let e = minefield::run::<16>(&s).unwrap_err();
    assert!(matches!(e, Error::Field(_)));
    assert!(e.to_string().starts_with("minefield: "), "{e}");
    let e = Error::from(Unsupported("clamped inputs"));
    assert_eq!(e.to_string(), "the reference cannot mirror clamped inputs");
}

#[test]
fn the_record_keeps_the_first_divergence_and_the_first_unexplained() {
    let query = record::Query {
        core_values: vec![Some(0.5)],
        reference_values: vec![Some(0.25), Some(0.75)],
        winners: Vec::new(),
    };
    let mut r = Record::default();
    let explained = Some("a near-tie".to_string());
    r.diverge(
        DivergenceKind::Action,
        (1, 2),
        &query,
        (Some(0), Some(1)),
        "first".into(),
        explained.clone(),
    );
    assert_eq!(r.unexplained, 0);
    r.diverge(
        DivergenceKind::Learn,
        (1, 3),
        &query,
        (None, None),
        "second".into(),
        explained,
    );
    r.diverge(
        DivergenceKind::Weights,
        (2, 1),
        &query,
        (None, None),
        "third".into(),
        None,
    );
    r.diverge(
        DivergenceKind::NodeCount,
        (2, 2),
        &query,
        (None, None),
        "fourth".into(),
        None,
    );
    assert_eq!(r.unexplained, 2);
    let first = r.first_divergence.as_ref().unwrap();
    assert_eq!(
        (first.trial, first.step, &first.detail[..]),
        (1, 2, "first")
    );
    assert_eq!(first.value_margin, Some(0.5));
    assert_eq!(first.choice_margin, f64::INFINITY);
    let unexplained = r.first_unexplained.as_ref().unwrap();
    assert_eq!(unexplained.kind, DivergenceKind::Weights);
    assert_eq!(r.action_agreement(), 1.0);
    r.steps = 4;
    r.action_disagreements = 1;
    assert_eq!(r.action_agreement(), 0.75);
}

/// The winners of a scripted query: (core, reference, their choice values, the near-tie).
type ScriptedWinner = (Option<usize>, Option<usize>, (f64, f64), Option<String>);

/// What the scripted pair does on one move.
#[derive(Debug, Clone, Default)]
struct Move {
    actions: (usize, usize),
    core_values: Vec<Option<f64>>,
    reference_values: Vec<Option<f64>>,
    /// (core winner, reference winner, choice values, near-tie) of the state's query.
    winner: Option<ScriptedWinner>,
    /// The core draws one more number than the reference in `act`.
    extra_draw: bool,
    q_new_diff: Option<f64>,
    mismatch: Option<(String, Option<String>)>,
    nodes: (usize, usize),
    weights: (f64, f64),
}

/// A pair that plays a script, to drive the engine's bookkeeping.
#[derive(Debug, Default)]
struct Scripted {
    moves: Vec<Move>,
    now: usize,
    followed: Vec<usize>,
    adopted: usize,
    trials: usize,
    ended: usize,
    epsilon_diff: f64,
}

impl Scripted {
    fn current(&self) -> &Move {
        &self.moves[self.now]
    }
}

impl Pair for Scripted {
    type Report = usize;

    fn begin_trial(&mut self, _start_reward: f32) -> f64 {
        self.trials += 1;
        self.epsilon_diff
    }

    fn query(&self, _state: &[f32], _valid: u8, label: &str) -> record::Query {
        let m = self.current();
        record::Query {
            core_values: m.core_values.clone(),
            reference_values: m.reference_values.clone(),
            winners: m
                .winner
                .iter()
                .map(|(core, reference, (tc, tr), near_tie)| record::WinnerPair {
                    label: format!("{label}the state"),
                    actions: vec![0, 1],
                    core: *core,
                    reference: *reference,
                    core_choice: *tc,
                    reference_choice: *tr,
                    margin: 0.5,
                    near_tie: near_tie.clone(),
                })
                .collect(),
        }
    }

    fn next_state_query(&self, _then: Then<'_>) -> Option<record::Query> {
        None
    }

    fn act(
        &mut self,
        _state: &[f32],
        _valid: u8,
        core: &mut rand_pcg::Pcg32,
        _reference: &mut rand_pcg::Pcg32,
    ) -> (usize, usize) {
        if self.current().extra_draw {
            let _ = rand_core::Rng::next_u32(core);
        }
        self.current().actions
    }

    fn follow(&mut self, action: usize) {
        self.followed.push(action);
    }

    fn learn(
        &mut self,
        _reward: f32,
        _then: Then<'_>,
        _core: &mut rand_pcg::Pcg32,
        _reference: &mut rand_pcg::Pcg32,
    ) -> (usize, record::Learned) {
        let m = self.current().clone();
        self.now += 1;
        (
            self.now,
            record::Learned {
                q_new_diff: m.q_new_diff,
                mismatch: m.mismatch,
            },
        )
    }

    fn end_trial(&mut self) {
        self.ended += 1;
    }

    fn nodes(&self) -> (usize, usize) {
        self.moves[self.now - 1].nodes
    }

    fn weight_diff(&self) -> (f64, f64) {
        self.moves[self.now - 1].weights
    }

    fn adopt_core_nodes(&mut self) {
        self.adopted += 1;
    }
}

/// Plays `moves` as one trial; returns the engine.
fn play(moves: Vec<Move>, strict: bool) -> Lockstep<Scripted> {
    let n = moves.len();
    let pair = Scripted {
        moves,
        epsilon_diff: 0.25,
        ..Scripted::default()
    };
    let mut lock = Lockstep::new(pair, 5, strict);
    lock.begin_trial(0.0);
    for i in 0..n {
        let a = lock.act(&[0.5], 0b11);
        assert_eq!(a, lock.pair().moves[i].actions.0, "the core's action");
        assert_eq!(lock.learn(0.0, Then::Success), i + 1, "the core's report");
    }
    lock.end_trial();
    lock
}

fn agreeing() -> Move {
    Move {
        actions: (1, 1),
        core_values: vec![Some(0.25), Some(0.5)],
        reference_values: vec![Some(0.25), Some(0.5 + 1e-7)],
        winner: Some((Some(0), Some(0), (0.75, 0.75 + 2e-7), None)),
        q_new_diff: Some(3e-7),
        nodes: (2, 2),
        weights: (1e-7, 2e-6),
        ..Move::default()
    }
}

#[test]
fn agreeing_moves_record_the_largest_differences_only() {
    let lock = play(vec![agreeing(), agreeing()], false);
    let r = lock.record();
    let p = lock.pair();
    assert_eq!((p.trials, p.ended, p.adopted), (1, 1, 0));
    assert!(p.followed.is_empty());
    assert_eq!((r.steps, r.presentations, r.winner_queries), (2, 2, 2));
    assert_eq!(r.max_epsilon_diff, 0.25);
    assert!((r.max_q_diff - 1e-7).abs() < 1e-12 && (r.max_choice_diff - 2e-7).abs() < 1e-12);
    assert_eq!(
        (r.max_q_new_diff, r.max_weight_diff, r.max_confidence_diff),
        (3e-7, 1e-7, 2e-6)
    );
    assert_eq!(
        r.unexplained + r.rng_resyncs + r.node_resyncs + r.weight_mismatches,
        0
    );
    assert_eq!(r.first_divergence, None);
    assert_eq!(r.action_agreement(), 1.0);
}

#[test]
fn an_action_near_tie_is_explained_followed_and_resynchronized() {
    let tie = Move {
        actions: (0, 1),
        reference_values: vec![Some(0.5), Some(0.5 + 1e-6)],
        q_new_diff: Some(0.125),
        ..agreeing()
    };
    let lock = play(vec![tie.clone()], false);
    let r = lock.record();
    assert_eq!(
        (r.action_disagreements, r.action_near_ties, r.unexplained),
        (1, 1, 0)
    );
    assert_eq!(lock.pair().followed, vec![0]);
    assert_eq!((r.node_resyncs, lock.pair().adopted), (1, 1));
    // Q_new after a near-tie is not a rounding difference.
    assert_eq!(r.max_q_new_diff, 0.0);
    let d = r.first_divergence.as_ref().unwrap();
    assert_eq!(d.kind, DivergenceKind::Action);
    assert_eq!((d.core_action, d.reference_action), (Some(0), Some(1)));
    assert!(d.near_tie.as_ref().unwrap().contains("differ by"));
    assert_eq!(r.action_agreement(), 0.0);
    // Strict: the same, but the reference keeps its nodes.
    let strict = play(vec![tie], true);
    assert_eq!(
        (strict.record().node_resyncs, strict.pair().adopted),
        (0, 0)
    );
    assert_eq!(strict.record().action_near_ties, 1);
}

#[test]
fn an_action_disagreement_without_a_near_tie_is_unexplained() {
    let m = Move {
        actions: (0, 1),
        reference_values: vec![Some(0.25), Some(0.5)],
        ..agreeing()
    };
    let lock = play(vec![agreeing(), m], false);
    let r = lock.record();
    assert_eq!(
        (r.action_near_ties, r.unexplained, r.node_resyncs),
        (0, 1, 0)
    );
    let d = r.first_unexplained.as_ref().unwrap();
    assert_eq!((d.kind, d.trial, d.step), (DivergenceKind::Action, 1, 2));
    assert_eq!(r.first_divergence, r.first_unexplained);
}

#[test]
fn a_winner_near_tie_explains_the_rest_of_its_step() {
    // The winners differ at a near-tie; the actions then differ, and so does the learning.
    let m = Move {
        actions: (0, 1),
        reference_values: vec![Some(0.25), Some(0.5)],
        winner: Some((Some(1), Some(0), (0.5, 0.5), Some("close".into()))),
        mismatch: Some(("learning differs".into(), None)),
        ..agreeing()
    };
    let lock = play(vec![m], false);
    let r = lock.record();
    assert_eq!((r.winner_mismatches, r.near_ties), (1, 1));
    assert_eq!(
        (r.action_near_ties, r.learn_mismatches, r.learn_near_ties),
        (1, 1, 1)
    );
    assert_eq!(r.unexplained, 0);
    assert_eq!(r.node_resyncs, 1);
    let d = r.first_divergence.as_ref().unwrap();
    assert_eq!(d.kind, DivergenceKind::Winner);
    // A winner mismatch compares no values.
    assert_eq!(r.max_q_diff, 0.0);
    assert_eq!(r.max_choice_diff, 0.0);
}

#[test]
fn learning_mismatches_are_explained_by_the_replay_or_unexplained() {
    let explained = Move {
        mismatch: Some(("outcomes".into(), Some("a match on the vigilance".into()))),
        ..agreeing()
    };
    let unexplained = Move {
        mismatch: Some(("outcomes".into(), None)),
        ..agreeing()
    };
    let lock = play(vec![explained, agreeing(), unexplained], false);
    let r = lock.record();
    assert_eq!(
        (r.learn_mismatches, r.learn_near_ties, r.unexplained),
        (2, 1, 1)
    );
    assert_eq!(r.node_resyncs, 1);
    let d = r.first_unexplained.as_ref().unwrap();
    assert_eq!((d.kind, d.step), (DivergenceKind::Learn, 3));
    assert!(
        d.detail.contains("nodes core 2, reference 2"),
        "{}",
        d.detail
    );
}

#[test]
fn node_counts_and_weights_beyond_tolerance_are_divergences() {
    let counts = Move {
        nodes: (3, 2),
        weights: (1.0, 1.0),
        ..agreeing()
    };
    let weights = Move {
        weights: (2.0 * Q_TOLERANCE, 0.0),
        ..agreeing()
    };
    let confidences = Move {
        weights: (0.0, 2.0 * CONFIDENCE_TOLERANCE),
        ..agreeing()
    };
    let lock = play(vec![counts, agreeing(), weights, confidences], false);
    let r = lock.record();
    assert_eq!(r.node_count_diff_max, 1);
    assert_eq!(r.weight_mismatches, 2);
    assert_eq!(r.unexplained, 3);
    // Differences are measured only while the node counts agree.
    assert_eq!(r.max_weight_diff, 2.0 * Q_TOLERANCE);
    assert_eq!(r.max_confidence_diff, 2.0 * CONFIDENCE_TOLERANCE);
    assert_eq!(
        r.first_divergence.as_ref().unwrap().kind,
        DivergenceKind::NodeCount
    );
}

#[test]
fn a_generator_that_drew_differently_is_resynchronized() {
    let m = Move {
        extra_draw: true,
        ..agreeing()
    };
    let lock = play(vec![m, agreeing()], false);
    assert_eq!(lock.record().rng_resyncs, 1);
    assert_eq!(lock.record().unexplained, 0);
}

#[test]
fn the_top_two_margin_is_the_gap_of_the_two_largest() {
    assert_eq!(record::top_two_margin([0.5].into_iter()), None);
    assert_eq!(record::top_two_margin([0.25, 0.75].into_iter()), Some(0.5));
    assert_eq!(record::top_two_margin([0.75, 0.25].into_iter()), Some(0.5));
    assert_eq!(
        record::top_two_margin([0.5, 0.75, 0.625].into_iter()),
        Some(0.125)
    );
    assert_eq!(
        record::top_two_margin([0.75, 0.5, 0.75].into_iter()),
        Some(0.0)
    );
    assert_eq!(
        record::top_two_margin([0.125, 0.25, 0.375, 0.875].into_iter()),
        Some(0.5)
    );
}

#[test]
fn margins_and_differences_at_their_tolerance_are_not_near_ties() {
    // A Q margin of exactly the tolerance is not a near-tie of the greedy choice.
    let at = Move {
        actions: (0, 1),
        reference_values: vec![Some(0.0), Some(Q_TOLERANCE)],
        ..agreeing()
    };
    assert_eq!(play(vec![at], false).record().unexplained, 1);
    // Differences of exactly the tolerance are still rounding.
    let weights = Move {
        weights: (Q_TOLERANCE, CONFIDENCE_TOLERANCE),
        ..agreeing()
    };
    let lock = play(vec![weights], false);
    assert_eq!(lock.record().weight_mismatches, 0);
    assert_eq!(lock.record().max_weight_diff, Q_TOLERANCE);
}

#[test]
fn the_pairs_measure_and_adopt_the_core_network() {
    let config = Params::delayed_reward().check().unwrap();
    let mut core = falcon_core::Falcon::<f32, 2, 1, 4>::new(&config);
    let x = falcon_core::Pattern::<f32, 2, 1>::new(
        &[0.5, 0.25],
        &[1.0],
        &[0.75, 0.25],
        InputPolicy::Reject,
    )
    .unwrap();
    core.learn(&x, &[1.0, 0.0, 0.0]);
    let mut reference = RefNetwork::new([2, 1, 2], reference_params(config.params(), 4).unwrap());
    *reference.nodes_mut() = widen_nodes(core.categories());
    reference.nodes_mut()[0].reward[1] += 0.5;
    reference.nodes_mut()[0].confidence -= 0.25;
    assert_eq!(pair::node_counts(&core, &reference), (1, 1));
    assert_eq!(pair::weight_diff(&core, &reference), (0.5, 0.25));
    let shadow = pair::adopt(&core, &mut reference);
    assert_eq!(pair::weight_diff(&core, &reference), (0.0, 0.0));
    assert_eq!(shadow.nodes(), reference.nodes());
}

#[test]
fn the_shadow_copies_the_node_that_learned_and_the_bookkeeping_of_the_others() {
    let p = params([0.2, 0.2, 0.5]);
    let mut shadow = network(p, &[([0.5, 0.0], 0.5), ([0.25, 0.0], 0.5)]);
    let mut net = shadow.clone();
    net.nodes_mut()[1].state = vec![0.125, 0.0];
    net.nodes_mut()[1].confidence = 0.75;
    net.nodes_mut()[0].confidence = 0.25;
    net.nodes_mut()[0].last_used = 9;
    let extra = net.nodes()[0].clone();
    net.nodes_mut().push(extra);
    pair::sync_shadow(&mut shadow, &net, Some(1));
    assert_eq!(shadow.nodes(), net.nodes());
    // Fewer nodes (a prune): the shadow drops the rest.
    net.nodes_mut().truncate(1);
    pair::sync_shadow(&mut shadow, &net, None);
    assert_eq!(shadow.nodes(), net.nodes());
}

#[test]
fn the_reactive_query_reads_the_valid_actions_only() {
    let mut params = Params::immediate_reward();
    params.reactive.random_ties = false;
    let mut pair = ReactivePair::<2, 3, 8>::new(&params).unwrap();
    let mut lock_rng = (
        <rand_pcg::Pcg32 as rand_core::SeedableRng>::seed_from_u64(1),
        <rand_pcg::Pcg32 as rand_core::SeedableRng>::seed_from_u64(1),
    );
    pair.begin_trial(0.5);
    let q = pair.query(&[0.5, 0.5], 0b101, "");
    assert_eq!(q.core_values, vec![Some(1.0), None, Some(1.0)]);
    assert_eq!(q.reference_values, q.core_values);
    assert_eq!(q.winners.len(), 1);
    assert_eq!(q.winners[0].actions, vec![0, 2]);
    // The reference follows the core's action when told to: it learns that action.
    let (a, b) = pair.act(&[0.5, 0.5], 0b101, &mut lock_rng.0, &mut lock_rng.1);
    assert_eq!(a, b);
    let other = if a == 0 { 2 } else { 0 };
    pair.follow(other);
    let (report, learned) = pair.learn(1.0, Then::Success, &mut lock_rng.0, &mut lock_rng.1);
    assert_eq!(report.action, a);
    // The core learned `a`, the reference `other`: their nodes' action templates differ.
    assert!(learned.mismatch.is_none(), "both committed a node");
    let reference_action = &pair.reference().network().nodes()[0].action;
    assert_eq!(reference_action[other], 1.0);
    assert_eq!(reference_action[a], 0.0);
}

#[test]
fn the_td_reference_follows_the_cores_action() {
    let mut p = Params::delayed_reward();
    p.exploration = Exploration::EpsilonGreedy {
        start: 0.0,
        decay: 0.0,
        min: 0.0,
    };
    let mut pair = TdPair::<2, 3, 8>::new(&p).unwrap();
    let mut rngs = (
        <rand_pcg::Pcg32 as rand_core::SeedableRng>::seed_from_u64(2),
        <rand_pcg::Pcg32 as rand_core::SeedableRng>::seed_from_u64(2),
    );
    pair.begin_trial(0.0);
    let (a, b) = pair.act(&[0.5, 0.5], 0b111, &mut rngs.0, &mut rngs.1);
    assert_eq!(a, b);
    let other = (a + 1) % 3;
    pair.follow(other);
    let (report, _) = pair.learn(1.0, Then::Success, &mut rngs.0, &mut rngs.1);
    assert_eq!(report.action, a);
    let reference_action = &pair.reference().network().nodes()[0].action;
    assert_eq!((reference_action[other], reference_action[a]), (1.0, 0.0));
}
