use std::string::ToString;

use super::*;
use crate::env::check_env;
use crate::optimal::{Objective, TOLERANCE, solve};

/// Steps `actions` from the start and returns (states, return, FALCON rewards' sum).
fn walk(env: &mut CliffWalking, actions: &[usize]) -> (std::vec::Vec<usize>, f64, f32) {
    env.reset(None);
    let (mut states, mut ret, mut falcon) = (std::vec::Vec::new(), 0.0, 0.0);
    for &a in actions {
        let step = env.step(a).unwrap();
        states.push(step.observation);
        ret += step.reward;
        falcon += env.falcon_reward(&step);
    }
    (states, ret, falcon)
}

#[test]
fn the_cliff_sends_the_agent_back_to_the_start() {
    let mut env = CliffWalking::new();
    let step = env.step(RIGHT).unwrap();
    assert_eq!((step.observation, step.reward), (START, CLIFF_REWARD));
    assert!(!step.terminated && !step.truncated && !env.is_done());
    assert_eq!(env.falcon_reward(&step), 0.0);
    env.reset_to(30).unwrap();
    let step = env.step(DOWN).unwrap(); // 42, in the cliff
    assert_eq!(
        (step.observation, step.reward, step.terminated),
        (START, -100.0, false)
    );
    assert!((37..=46).all(is_cliff) && !is_cliff(START) && !is_cliff(GOAL));
}

#[test]
fn moves_off_the_grid_stay_and_cost_one() {
    for (state, action) in [
        (START, LEFT),
        (START, DOWN),
        (0, UP),
        (0, LEFT),
        (11, RIGHT),
    ] {
        let o = transitions(state, action).as_slice()[0];
        assert_eq!(
            (o.probability, o.next, o.reward, o.terminated),
            (1.0, state, -1.0, false)
        );
    }
    assert!(transitions(48, UP).is_empty() && transitions(0, 4).is_empty());
}

/// Along the edge of the cliff: up, eleven times right, down: return −13, the success.
#[test]
fn the_shortest_path_returns_minus_13() {
    let mut env = CliffWalking::new();
    let mut path = std::vec![UP];
    path.extend([RIGHT; 11]);
    path.push(DOWN);
    let (states, ret, falcon) = walk(&mut env, &path);
    assert_eq!(states[0], 24);
    assert_eq!(states[11], 35);
    assert_eq!(*states.last().unwrap(), GOAL);
    assert_eq!(ret, -13.0);
    assert!((falcon - 13.0 * FALCON_STEP_REWARD).abs() < 1e-6);
    assert!(env.is_done() && env.is_success() && env.steps() == 13);
    assert_eq!(env.step(UP), Err(StepError::EpisodeOver));
}

#[test]
fn the_optimum_is_minus_13_within_any_limit_of_13_or_more() {
    let o = CliffWalking::new().optimum();
    assert_eq!((o.success, o.expected_return), (1.0, -13.0));
    let o = CliffWalking::with_step_limit(13).optimum();
    assert_eq!((o.success, o.expected_return), (1.0, -13.0));
    let o = CliffWalking::with_step_limit(12).optimum();
    assert_eq!((o.success, o.expected_return), (0.0, -12.0));
}

/// The FALCON rewards (γ = 0.9, the goal's terminal value 1 after it) keep Gymnasium's optimal
/// policy: value iteration on them walks the −13 path.
#[test]
fn the_falcon_rewards_keep_the_optimal_policy() {
    struct Falcon;
    impl Model<STATES, ACTIONS> for Falcon {
        fn start(&self) -> usize {
            START
        }
        fn transitions(&self, state: usize, action: usize) -> Outcomes {
            let mut o = transitions(state, action).as_slice()[0];
            let env = CliffWalking::new();
            let step = Step {
                observation: o.next,
                reward: o.reward,
                terminated: o.terminated,
                truncated: false,
                valid: FOUR_ACTIONS,
            };
            o.reward = f64::from(env.falcon_reward(&step)) + if o.terminated { 0.9 } else { 0.0 };
            Outcomes::new([o])
        }
        fn is_goal(&self, state: usize) -> bool {
            state == GOAL
        }
    }
    let solution = solve(&Falcon, Objective::Return { gamma: 0.9 }, None, TOLERANCE);
    assert!(solution.converged);
    let mut env = CliffWalking::new();
    let mut ret = 0.0;
    while !env.is_done() && env.steps() < 100 {
        ret += env.step(solution.policy[env.state()]).unwrap().reward;
    }
    assert!(env.is_success() && ret == -13.0, "{ret}");
}

#[test]
fn a_step_limit_truncates_and_refusals_change_nothing() {
    let mut env = CliffWalking::with_step_limit(5);
    assert_eq!(env.step_limit(), Some(5));
    assert_eq!(CliffWalking::default().step_limit(), None);
    for n in 1..=5 {
        let step = env.step(UP).unwrap();
        assert_eq!((step.terminated, step.truncated), (false, n == 5));
    }
    assert!(env.is_done() && !env.is_success());
    assert_eq!(env.step(UP), Err(StepError::EpisodeOver));
    env.reset(Some(9));
    let before = env.clone();
    assert_eq!(env.step(4), Err(StepError::InvalidAction));
    assert_eq!(env.reset_to(48), Err(NotAState(48)));
    assert_eq!(
        NotAState(48).to_string(),
        "state 48 is outside the task's states"
    );
    assert_eq!(env, before);
    assert_eq!(env.reset_to(47), Ok(47));
    let mut state = [0.5f32; STATE_DIM];
    env.encode(&START, &mut state);
    assert_eq!(state.iter().sum::<f32>(), 1.0);
    assert_eq!(state[START], 1.0);
}

#[test]
fn the_checker_passes() {
    for seed in [1, 2, 3] {
        // Gymnasium's task: a random walk ends at the goal, in some thousands of steps.
        let report = check_env(&mut CliffWalking::new(), seed, 5, 1_000_000).unwrap();
        assert_eq!(report.successes, 5);
        check_env(&mut CliffWalking::with_step_limit(200), seed, 50, 200).unwrap();
    }
}

/// The model's start and goal: value iteration starts on tile 36, and only tile 47 is a goal
/// (from tile 1 the goal is 13 steps away too, so the optimum alone would not tell the two
/// starts apart).
#[test]
fn the_model_starts_on_the_start_and_ends_on_the_goal() {
    let env = CliffWalking::new();
    assert_eq!(Model::start(&env), START);
    assert!(Model::is_goal(&env, GOAL));
    for s in (0..STATES).filter(|&s| s != GOAL) {
        assert!(!Model::is_goal(&env, s), "{s}");
    }
}
