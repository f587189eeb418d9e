use rand_core::Rng;

use super::*;
use crate::env::check_env;

/// Gymnasium's numbers (gymnasium 1.4.0, `env.unwrapped.state = …; env.unwrapped.step(a)`).
#[test]
fn worked_steps_are_gymnasiums() {
    let mut env = CartPole::new(0);
    let cases: [([f64; 4], usize, [f64; 4], bool); 5] = [
        (
            [0.0; 4],
            RIGHT,
            [0.0, 0.1951219512195122, 0.0, -0.2926829268292683],
            false,
        ),
        (
            [0.0; 4],
            LEFT,
            [0.0, -0.1951219512195122, 0.0, 0.2926829268292683],
            false,
        ),
        (
            [0.01, -0.02, 0.03, 0.04],
            LEFT,
            [
                0.009600000000000001,
                -0.21553901710278936,
                0.030799999999999998,
                0.34199522377603914,
            ],
            false,
        ),
        // On the threshold is not beyond it; crossing it terminates, with reward 1.
        (
            [2.4, 0.0, 0.0, 0.0],
            RIGHT,
            [2.4, 0.1951219512195122, 0.0, -0.2926829268292683],
            false,
        ),
        (
            [2.39, 1.0, 0.0, 0.0],
            RIGHT,
            [2.41, 1.1951219512195121, 0.0, -0.2926829268292683],
            true,
        ),
    ];
    for (state, action, next, terminated) in cases {
        assert_eq!(env.reset_to(state), state);
        let step = env.step(action).unwrap();
        assert_eq!(step.observation, next, "{state:?}");
        assert_eq!(env.state(), next);
        assert_eq!(
            (step.reward, step.terminated, step.truncated),
            (1.0, terminated, false)
        );
        assert_eq!(env.is_done(), terminated);
        assert_eq!(env.falcon_reward(&step), if terminated { 0.0 } else { 0.1 });
    }
}

#[test]
fn each_threshold_terminates_in_a_failure() {
    let t = THETA_THRESHOLD;
    let mut env = CartPole::new(0);
    for state in [
        [2.399, 0.1, 0.0, 0.0],
        [-2.399, -0.1, 0.0, 0.0],
        [0.0, 0.0, t - 1e-4, 0.01],
        [0.0, 0.0, -t + 1e-4, -0.01],
    ] {
        env.reset_to(state);
        let step = env.step(LEFT).unwrap();
        assert!(step.terminated && !step.truncated, "{state:?}");
        assert!(!env.is_success());
        assert_eq!(env.step(LEFT), Err(StepError::EpisodeOver));
    }
    assert!((t - 0.20943951023931953).abs() < 1e-17);
}

/// A pole held up by a simple controller reaches the limit: the 500th step truncates, does not
/// terminate, and is the success.
#[test]
fn balancing_for_500_steps_is_truncated_and_a_success() {
    let mut env = CartPole::new(3);
    let mut obs = env.reset(Some(3));
    for n in 1..=MAX_STEPS {
        let [x, x_dot, theta, theta_dot] = obs;
        let push = theta + 0.5 * theta_dot + 0.01 * x + 0.1 * x_dot;
        let step = env.step(if push > 0.0 { RIGHT } else { LEFT }).unwrap();
        assert!(!step.terminated, "fell at step {n}");
        assert_eq!(step.truncated, n == MAX_STEPS);
        assert_eq!(env.is_success(), n == MAX_STEPS);
        assert_eq!(env.falcon_reward(&step), FALCON_STEP_REWARD);
        obs = step.observation;
    }
    assert_eq!(env.steps(), MAX_STEPS);
    assert_eq!(env.step(RIGHT), Err(StepError::EpisodeOver));
}

#[test]
fn the_start_is_the_documented_draw() {
    let mut rng = Pcg32::seed_from_u64(9);
    let expected = [(); 4].map(|()| {
        let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        -0.05 + 0.1 * u
    });
    let env = CartPole::new(9);
    assert_eq!(env.state(), expected);
    let mut again = CartPole::new(1);
    assert_eq!(again.reset(Some(9)), expected);
    assert_eq!(again, env);
    // The next reset continues the stream and stays in the start range.
    for _ in 0..1000 {
        let s = again.reset(None);
        assert!(s.iter().all(|v| (START_LOW..START_HIGH).contains(v)));
        assert_eq!((again.steps(), again.is_done()), (0, false));
    }
}

#[test]
fn refused_steps_change_nothing() {
    let mut env = CartPole::new(4);
    let before = env.clone();
    assert_eq!(env.step(2), Err(StepError::InvalidAction));
    assert_eq!(env.step(usize::MAX), Err(StepError::InvalidAction));
    assert_eq!(env, before);
    // NaN and infinities step without a panic; a NaN state never terminates, the limit ends it.
    env.reset_to([0.0, 0.0, f64::NAN, 0.0]);
    for _ in 0..MAX_STEPS {
        env.step(LEFT).unwrap();
    }
    assert!(env.is_done() && env.is_success());
    env.reset_to([0.0, f64::INFINITY, 0.0, f64::NEG_INFINITY]);
    assert!(env.step(RIGHT).is_ok());
}

#[test]
fn the_encoding_clips_scales_and_complements() {
    let env = CartPole::new(0);
    let mut state = [0.0f32; STATE_DIM];
    env.encode(&[0.0, 0.0, 0.0, 0.0], &mut state);
    assert_eq!(state, [0.5; 8]);
    env.encode(&[2.4, 6.0, -THETA_THRESHOLD, -1.75], &mut state);
    assert_eq!(state, [1.0, 1.0, 0.0, 0.25, 0.0, 0.0, 1.0, 0.75]);
}

#[test]
fn the_checker_passes() {
    for seed in [1, 2, 3] {
        let mut env = CartPole::new(seed);
        let report = check_env(&mut env, seed, 200, MAX_STEPS).unwrap();
        // A random policy lets the pole fall in about 20 steps.
        assert!(
            report.steps > 200 * 10 && report.steps < 200 * 50,
            "{report:?}"
        );
    }
}
