use rand_core::Rng;

use super::*;
use crate::env::check_env;

/// Gymnasium's numbers (gymnasium 1.4.0, `env.unwrapped.state = …; env.unwrapped.step(a)`).
#[test]
fn worked_steps_are_gymnasiums() {
    let mut env = MountainCar::new(0);
    let cases: [([f64; 2], usize, [f64; 2], bool); 5] = [
        (
            [-0.5, 0.0],
            RIGHT,
            [-0.49917684300416926, 0.0008231569958307428],
            false,
        ),
        (
            [-0.5, 0.0],
            LEFT,
            [-0.5011768430041692, -0.0011768430041692573],
            false,
        ),
        // The goal: reached at speed, and on it at rest, rolling back (not reached).
        (
            [0.49, 0.02],
            RIGHT,
            [0.5107484356665326, 0.020748435666532672],
            true,
        ),
        (
            [0.5, 0.0],
            COAST,
            [0.49982315699583074, -0.00017684300416925727],
            false,
        ),
        // The left wall stops the car.
        ([-1.19, -0.02], LEFT, [-1.2, 0.0], false),
    ];
    for (state, action, next, terminated) in cases {
        env.reset_to(state);
        let step = env.step(action).unwrap();
        assert_eq!(step.observation, next, "{state:?}");
        assert_eq!(
            (step.reward, step.terminated, step.truncated),
            (-1.0, terminated, false)
        );
        assert_eq!((env.is_done(), env.is_success()), (terminated, terminated));
        assert_eq!(env.falcon_reward(&step), 0.0);
    }
}

#[test]
fn the_speed_is_limited_both_ways() {
    let mut env = MountainCar::new(0);
    // Where the slope pulls the way the car goes (cos(3 · position) < 0 for the right push).
    env.reset_to([-0.9, 0.0699]);
    assert_eq!(
        env.step(RIGHT).unwrap().observation,
        [-0.9 + MAX_SPEED, MAX_SPEED]
    );
    env.reset_to([0.0, -0.0699]);
    assert_eq!(
        env.step(LEFT).unwrap().observation,
        [-MAX_SPEED, -MAX_SPEED]
    );
}

#[test]
fn coasting_never_reaches_the_goal_and_the_200th_step_truncates() {
    let mut env = MountainCar::new(0);
    env.reset_to([-0.5, 0.0]);
    for n in 1..=MAX_STEPS {
        let step = env.step(COAST).unwrap();
        assert!(!step.terminated);
        assert_eq!(step.truncated, n == MAX_STEPS);
    }
    assert!(env.is_done() && !env.is_success());
    assert_eq!(env.step(COAST), Err(StepError::EpisodeOver));
}

/// Swinging with the velocity (push the way the car moves) reaches the flag in about 100 steps.
#[test]
fn swinging_reaches_the_goal() {
    let mut env = MountainCar::new(2);
    let mut obs = env.reset(None);
    let steps = loop {
        let step = env.step(if obs[1] < 0.0 { LEFT } else { RIGHT }).unwrap();
        obs = step.observation;
        if step.terminated {
            break env.steps();
        }
        assert!(!step.truncated);
    };
    assert!(
        env.is_success() && obs[0] >= GOAL_POSITION && steps < 150,
        "{steps}"
    );
}

#[test]
fn the_start_is_the_documented_draw() {
    let mut rng = Pcg32::seed_from_u64(4);
    let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let env = MountainCar::new(4);
    assert_eq!(env.state(), [-0.6 + (-0.4 - -0.6) * u, 0.0]);
    let mut again = MountainCar::new(0);
    assert_eq!(again.reset(Some(4)), env.state());
    for _ in 0..1000 {
        let [p, v] = again.reset(None);
        assert!((START_LOW..START_HIGH).contains(&p) && v == 0.0);
    }
}

#[test]
fn refused_steps_change_nothing_and_the_encoding_is_the_box() {
    let mut env = MountainCar::new(4);
    let before = env.clone();
    assert_eq!(env.step(3), Err(StepError::InvalidAction));
    assert_eq!(env, before);
    let mut state = [0.0f32; STATE_DIM];
    env.encode(&[MIN_POSITION, MAX_SPEED], &mut state);
    assert_eq!(state, [0.0, 1.0, 1.0, 0.0]);
    env.encode(&[-0.3, 0.0], &mut state);
    assert_eq!(state, [0.5, 0.5, 0.5, 0.5]);
}

#[test]
fn the_checker_passes() {
    for seed in [1, 2, 3] {
        let mut env = MountainCar::new(seed);
        let report = check_env(&mut env, seed, 20, MAX_STEPS).unwrap();
        // A random policy never reaches the flag: every episode is cut at 200.
        assert_eq!((report.steps, report.successes), (20 * 200, 0));
    }
}

/// The step count and the end: three steps are three, and the episode is not over before its
/// end.
#[test]
fn steps_count_and_the_episode_runs_until_its_end() {
    let mut env = MountainCar::new(4);
    env.reset_to([-0.5, 0.0]);
    for n in 1..=3 {
        env.step(COAST).unwrap();
        assert_eq!(env.steps(), n);
        assert!(!env.is_done());
    }
}
