//! Conformance with Gymnasium: the fixtures `fixtures/*.json`, written by
//! `fixtures/gymnasium_fixtures.py` with the real `gymnasium` package (1.4.0), replayed on this
//! crate's tasks.
//!
//! - CartPole and MountainCar: from each of 500 given states one step of the given action; the
//!   next state within 10⁻⁹ (absolute) of Gymnasium's `float64` state, the reward and
//!   `terminated` exactly; the constants and the step limit exactly.
//! - CliffWalking: every state and action, stepped and as the transition table, exactly.
//! - FrozenLake 4 × 4 and 8 × 8: the whole `P` table (probabilities within 10⁻¹²; everything
//!   else exactly), the map and the step limit.
//!
//! Each floating test prints the largest deviation it found (`--nocapture`).

use falcon_tasks::cartpole::{self, CartPole};
use falcon_tasks::cliff_walking::{self, CliffWalking};
use falcon_tasks::env::Env;
use falcon_tasks::frozen_lake::{FrozenLake, MAP_4X4, MAP_8X8};
use falcon_tasks::mountain_car::{self, MountainCar};
use falcon_tasks::optimal::Outcomes;
use serde_json::Value;

/// The tolerance of a floating state value.
const TOLERANCE: f64 = 1e-9;

fn load(name: &str) -> Value {
    let path = format!("{}/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn f64s<const N: usize>(value: &Value) -> [f64; N] {
    let list = value.as_array().expect("a list");
    assert_eq!(list.len(), N);
    core::array::from_fn(|i| list[i].as_f64().expect("a number"))
}

fn int(value: &Value) -> usize {
    usize::try_from(value.as_u64().expect("an integer")).expect("a usize")
}

fn boolean(value: &Value) -> bool {
    value.as_bool().expect("a bool")
}

fn number(value: &Value) -> f64 {
    value.as_f64().expect("a number")
}

/// Replays the cases of a floating task with `step(state, action) -> (next, reward,
/// terminated)` and returns the largest deviation of a next-state value and the number of values
/// that are not bit for bit Gymnasium's.
fn replay<const N: usize>(
    fixture: &Value,
    mut step: impl FnMut([f64; N], usize) -> ([f64; N], f64, bool),
) -> (f64, usize) {
    let cases = fixture["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 500);
    let mut worst = 0.0f64;
    let mut differ = 0;
    let mut terminated = 0;
    for (i, case) in cases.iter().enumerate() {
        let state = f64s::<N>(&case["state"]);
        let (next, reward, done) = step(state, int(&case["action"]));
        let expected = f64s::<N>(&case["next"]);
        for (a, b) in next.iter().zip(&expected) {
            let deviation = (a - b).abs();
            assert!(
                deviation <= TOLERANCE,
                "case {i}: {state:?} → {next:?}, Gymnasium {expected:?}"
            );
            worst = worst.max(deviation);
            differ += usize::from(a.to_bits() != b.to_bits());
        }
        assert_eq!(reward, number(&case["reward"]), "case {i}");
        assert_eq!(done, boolean(&case["terminated"]), "case {i}: {state:?}");
        terminated += usize::from(done);
    }
    assert!(terminated > 0 && terminated < cases.len());
    (worst, differ)
}

#[test]
fn cartpole_matches_gymnasium() {
    let fixture = load("cartpole.json");
    assert_eq!(fixture["id"], "CartPole-v1");
    assert_eq!(
        fixture["max_episode_steps"].as_u64(),
        Some(u64::from(cartpole::MAX_STEPS))
    );
    let c = &fixture["constants"];
    for (name, ours) in [
        ("gravity", cartpole::GRAVITY),
        ("masscart", cartpole::MASS_CART),
        ("masspole", cartpole::MASS_POLE),
        ("total_mass", cartpole::TOTAL_MASS),
        ("length", cartpole::LENGTH),
        ("polemass_length", cartpole::POLE_MASS_LENGTH),
        ("force_mag", cartpole::FORCE_MAG),
        ("tau", cartpole::TAU),
        ("theta_threshold_radians", cartpole::THETA_THRESHOLD),
        ("x_threshold", cartpole::X_THRESHOLD),
    ] {
        assert_eq!(number(&c[name]).to_bits(), ours.to_bits(), "{name}");
    }
    let mut env = CartPole::new(0);
    let (worst, differ) = replay(&fixture, |state, action| {
        env.reset_to(state);
        let step = env.step(action).expect("a valid step");
        assert_eq!(env.state(), step.observation);
        (step.observation, step.reward, step.terminated)
    });
    println!(
        "CartPole-v1: {differ} of 2000 values not bit-identical, the largest deviation {worst:e}"
    );
}

#[test]
fn mountain_car_matches_gymnasium() {
    let fixture = load("mountain_car.json");
    assert_eq!(fixture["id"], "MountainCar-v0");
    assert_eq!(
        fixture["max_episode_steps"].as_u64(),
        Some(u64::from(mountain_car::MAX_STEPS))
    );
    let c = &fixture["constants"];
    for (name, ours) in [
        ("min_position", mountain_car::MIN_POSITION),
        ("max_position", mountain_car::MAX_POSITION),
        ("max_speed", mountain_car::MAX_SPEED),
        ("goal_position", mountain_car::GOAL_POSITION),
        ("goal_velocity", mountain_car::GOAL_VELOCITY),
        ("force", mountain_car::FORCE),
        ("gravity", mountain_car::GRAVITY),
    ] {
        assert_eq!(number(&c[name]).to_bits(), ours.to_bits(), "{name}");
    }
    let mut env = MountainCar::new(0);
    let (worst, differ) = replay(&fixture, |state, action| {
        env.reset_to(state);
        let step = env.step(action).expect("a valid step");
        (step.observation, step.reward, step.terminated)
    });
    println!(
        "MountainCar-v0: {differ} of 1000 values not bit-identical, the largest deviation {worst:e}"
    );
}

/// Checks `ours` against a fixture's list of `[probability, next, reward, terminated]`.
fn same_outcomes(ours: &Outcomes, gymnasium: &Value, context: &str) {
    let list = gymnasium.as_array().expect("outcomes");
    assert_eq!(ours.len(), list.len(), "{context}");
    for (o, g) in ours.as_slice().iter().zip(list) {
        let probability = number(&g[0]);
        assert!((o.probability - probability).abs() <= 1e-12, "{context}");
        assert_eq!(o.next, int(&g[1]), "{context}");
        assert_eq!(o.reward, number(&g[2]), "{context}");
        assert_eq!(o.terminated, boolean(&g[3]), "{context}");
    }
}

#[test]
fn cliff_walking_matches_gymnasium() {
    let fixture = load("cliff_walking.json");
    assert_eq!(fixture["id"], "CliffWalking-v1");
    assert!(fixture["max_episode_steps"].is_null(), "no TimeLimit");
    assert_eq!(int(&fixture["start"]), cliff_walking::START);
    let cases = fixture["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), cliff_walking::STATES * cliff_walking::ACTIONS);
    let mut env = CliffWalking::new();
    for case in cases {
        let (state, action) = (int(&case["state"]), int(&case["action"]));
        let context = format!("state {state}, action {action}");
        env.reset_to(state).expect("a state");
        let step = env.step(action).expect("a valid step");
        assert_eq!(step.observation, int(&case["next"]), "{context}");
        assert_eq!(step.reward, number(&case["reward"]), "{context}");
        assert_eq!(step.terminated, boolean(&case["terminated"]), "{context}");
        assert!(!step.truncated);
        same_outcomes(
            &cliff_walking::transitions(state, action),
            &case["P"],
            &context,
        );
    }
}

fn lake_matches<const S: usize>(lake: &FrozenLake<S>, fixture: &Value) {
    let rows: String = fixture["map"]
        .as_array()
        .expect("map")
        .iter()
        .map(|row| row.as_str().expect("a row"))
        .collect();
    let ours: String = (0..S)
        .map(|s| char::from(lake.map().tile(s).expect("a tile")))
        .collect();
    assert_eq!(ours, rows);
    assert_eq!(
        fixture["max_episode_steps"].as_u64(),
        Some(u64::from(lake.map().step_limit()))
    );
    assert_eq!(fixture["is_slippery"], true);
    let table = fixture["P"].as_array().expect("P");
    assert_eq!(table.len(), S);
    for (state, actions) in table.iter().enumerate() {
        let actions = actions.as_array().expect("actions");
        assert_eq!(actions.len(), 4);
        for (action, outcomes) in actions.iter().enumerate() {
            same_outcomes(
                &lake.transitions(state, action),
                outcomes,
                &format!("{}: state {state}, action {action}", fixture["id"]),
            );
        }
    }
}

#[test]
fn frozen_lake_matches_gymnasium() {
    let fixture = load("frozen_lake.json");
    let lakes = fixture["lakes"].as_array().expect("lakes");
    assert_eq!(lakes.len(), 2);
    assert_eq!(lakes[0]["id"], "FrozenLake-v1");
    lake_matches(&FrozenLake::new(MAP_4X4, 0), &lakes[0]);
    assert_eq!(lakes[1]["id"], "FrozenLake8x8-v1");
    lake_matches(&FrozenLake::new(MAP_8X8, 0), &lakes[1]);
}

/// A step from the table's outcomes: stepping a lake from every state and action lands on one
/// of the listed next states, with its reward and flag.
#[test]
fn frozen_lake_steps_take_a_listed_outcome() {
    let mut lake = FrozenLake::new_8x8(5);
    for state in 0..64 {
        for action in 0..4 {
            for _ in 0..8 {
                lake.reset_to(state).expect("a state");
                let step = lake.step(action).expect("a valid step");
                let listed = lake.transitions(state, action);
                assert!(listed.as_slice().iter().any(|o| o.next == step.observation
                    && o.reward == step.reward
                    && o.terminated == step.terminated));
            }
        }
    }
}
