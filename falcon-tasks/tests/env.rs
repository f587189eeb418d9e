//! The minefield and the corridor as `Env`s: they pass the contract checker, and the trait's
//! steps are their own steps. (Outside the crate, so that `env` and its tests import no task.)

use falcon_tasks::corridor::Corridor;
use falcon_tasks::env::{Env, check_env};
use falcon_tasks::minefield::{Config, Minefield};

/// The checker passes the paper's minefield and the corridor, and counts what it played.
#[test]
fn the_tasks_pass_the_checker() {
    let mut field = Minefield::new(Config::default(), 3).unwrap();
    let report = check_env(&mut field, 11, 50, 30).unwrap();
    assert_eq!(report.episodes, 50);
    assert!(report.steps >= 50 && report.steps <= 50 * 30, "{report:?}");
    let mut corridor = Corridor::new(1);
    let report = check_env(&mut corridor, 2, 40, 20).unwrap();
    assert!(report.successes > 0 && report.successes <= 40, "{report:?}");
}

/// The minefield's and the corridor's steps as the trait gives them are their own steps.
#[test]
fn the_trait_steps_are_the_tasks_steps() {
    let mut a = Minefield::new(Config::default(), 8).unwrap();
    let mut b = a.clone();
    let action = a.observation().valid_actions().next().unwrap();
    let own = a.step(action).unwrap();
    let via = Env::step(&mut b, action).unwrap();
    assert_eq!(via.observation, own.observation);
    assert_eq!(via.reward, f64::from(own.reward));
    assert_eq!(
        (via.terminated, via.truncated),
        (own.terminated, own.truncated)
    );
    assert_eq!(via.valid, u32::from(own.observation.valid));
    let mut state = [0.0; 18];
    b.encode(&via.observation, &mut state);
    assert_eq!(state, own.observation.state);
    assert_eq!(b.falcon_reward(&via), own.reward);
    let mut c = Corridor::new(2);
    let mut d = c.clone();
    let own = c.step(1).unwrap();
    let via = Env::step(&mut d, 1).unwrap();
    assert_eq!(via.observation, own.observation);
    assert_eq!(Env::valid(&d), u32::from(own.observation.valid));
}
