use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use super::*;
use crate::draw::below;
use crate::env::check_env;
use crate::optimal::{Objective, TOLERANCE, solve};

#[test]
fn the_maps_are_gymnasiums() {
    assert_eq!((MAP_4X4.side(), MAP_4X4.step_limit()), (4, 100));
    assert_eq!((MAP_8X8.side(), MAP_8X8.step_limit()), (8, 200));
    let lake = FrozenLake::new_8x8(0);
    assert_eq!(lake.map(), &MAP_8X8);
    assert_eq!((lake.state(), lake.map().tile(63)), (0, Some(b'G')));
    assert_eq!(lake.map().tile(64), None);
    let holes: std::vec::Vec<usize> = (0..16).filter(|&s| MAP_4X4.tile(s) == Some(b'H')).collect();
    assert_eq!(holes, [5, 7, 11, 12]);
    assert_eq!((FAIL_RATE, SUCCESS_RATE), (0.33333333333333337, 1.0 / 3.0));
}

/// The slips in Gymnasium's order, `(a − 1) mod 4, a, (a + 1) mod 4`, walls listed as they are.
#[test]
fn transitions_list_the_three_slips_in_order() {
    let lake = FrozenLake::new_4x4(0);
    let nexts = |s, a| -> std::vec::Vec<(f64, usize, f64, bool)> {
        lake.transitions(s, a)
            .as_slice()
            .iter()
            .map(|o| (o.probability, o.next, o.reward, o.terminated))
            .collect()
    };
    let (f, s) = (FAIL_RATE, SUCCESS_RATE);
    // Left in the corner: up (stays), left (stays), down.
    assert_eq!(
        nexts(0, LEFT),
        [(f, 0, 0.0, false), (s, 0, 0.0, false), (f, 4, 0.0, false)]
    );
    // Down from 6: left into the hole 5, down to 10, right into the hole 7.
    assert_eq!(
        nexts(6, DOWN),
        [(f, 5, 0.0, true), (s, 10, 0.0, false), (f, 7, 0.0, true)]
    );
    // Right from 14: down (stays), right onto the goal, up to 10.
    assert_eq!(
        nexts(14, RIGHT),
        [(f, 14, 0.0, false), (s, 15, 1.0, true), (f, 10, 0.0, false)]
    );
    // A hole and the goal list one outcome: stay, terminated.
    assert_eq!(nexts(5, UP), [(1.0, 5, 0.0, true)]);
    assert_eq!(nexts(15, LEFT), [(1.0, 15, 0.0, true)]);
    assert!(lake.transitions(16, 0).is_empty() && lake.transitions(0, 4).is_empty());
}

/// One draw `below(3)` per step picks among the listed outcomes.
#[test]
fn each_step_is_one_documented_draw() {
    for seed in 0..50 {
        let mut lake = FrozenLake::new_4x4(seed);
        let mut rng = Pcg32::seed_from_u64(seed);
        loop {
            let state = lake.state();
            let outcomes = lake.transitions(state, RIGHT);
            let expected = outcomes.as_slice()[below(&mut rng, 3)];
            let step = lake.step(RIGHT).unwrap();
            assert_eq!(
                (step.observation, step.reward, step.terminated),
                (expected.next, expected.reward, expected.terminated)
            );
            if step.terminated || step.truncated {
                break;
            }
        }
    }
}

#[test]
fn the_slips_are_uniform_over_the_three_outcomes() {
    let mut lake = FrozenLake::new_4x4(11);
    let mut counts = [0u32; 16];
    for _ in 0..30_000 {
        lake.reset_to(6).unwrap();
        counts[lake.step(DOWN).unwrap().observation] += 1;
    }
    // 10,000 expected each; 5 standard deviations are about 410.
    for s in [5, 10, 7] {
        assert!((9_590..=10_410).contains(&counts[s]), "{counts:?}");
    }
    assert_eq!(counts.iter().sum::<u32>(), 30_000);
}

#[test]
fn the_goal_is_the_success_and_a_hole_the_failure() {
    let mut lake = FrozenLake::new_4x4(1);
    let (mut goals, mut holes) = (0, 0);
    for _ in 0..300 {
        lake.reset_to(14).unwrap();
        let step = lake.step(RIGHT).unwrap();
        if step.terminated {
            assert_eq!((step.observation, step.reward), (15, 1.0));
            assert!(lake.is_success() && lake.falcon_reward(&step) == 1.0);
            goals += 1;
        }
        lake.reset_to(6).unwrap();
        let step = lake.step(DOWN).unwrap();
        if step.terminated {
            assert_eq!(step.reward, 0.0);
            assert!(!lake.is_success() && lake.falcon_reward(&step) == 0.0);
            assert_eq!(lake.step(DOWN), Err(StepError::EpisodeOver));
            holes += 1;
        }
    }
    assert!(goals > 50 && holes > 100, "{goals} {holes}");
}

/// Always up keeps the agent on the top row of the 4 × 4 map: the 100th step truncates.
#[test]
fn the_step_limit_truncates() {
    let mut lake = FrozenLake::new_4x4(2);
    for n in 1..=100 {
        let step = lake.step(UP).unwrap();
        assert!(step.observation < 4 && !step.terminated);
        assert_eq!(step.truncated, n == 100);
    }
    assert!(lake.is_done() && !lake.is_success() && lake.steps() == 100);
    assert_eq!(lake.step(UP), Err(StepError::EpisodeOver));
}

#[test]
fn refused_calls_change_nothing_and_terminal_tiles_draw_nothing() {
    let mut lake = FrozenLake::new_4x4(3);
    let mut reseeded = FrozenLake::new_4x4(0);
    reseeded.reset(Some(3));
    assert_eq!(reseeded, lake);
    let before = lake.clone();
    assert_eq!(lake.step(4), Err(StepError::InvalidAction));
    assert_eq!(lake.reset_to(16), Err(NotAState(16)));
    assert_eq!(lake, before);
    // From a hole: stay, terminated, a failure, and no draw (the next episode is the same as
    // without it).
    let mut other = lake.clone();
    lake.reset_to(5).unwrap();
    let step = lake.step(LEFT).unwrap();
    assert_eq!(
        (step.observation, step.terminated, step.reward),
        (5, true, 0.0)
    );
    assert!(!lake.is_success());
    lake.reset(None);
    other.reset(None);
    assert_eq!(lake.step(DOWN), other.step(DOWN));
    // The encoding is one-hot.
    let mut state = [0.5f32; 16];
    lake.encode(&9, &mut state);
    assert!(
        state
            .iter()
            .enumerate()
            .all(|(i, &v)| v == f32::from(u8::from(i == 9)))
    );
}

/// Gymnasium's registration comments: "optimum = 0.74" (4 × 4) and "0.91" (8 × 8), the success
/// rates within the step limits.
#[test]
fn the_optimum_within_the_limit_is_gymnasiums() {
    let four = FrozenLake::new_4x4(0).optimum();
    assert!(
        (four.success - 0.744_190_287_829_269).abs() < 1e-12,
        "{four:?}"
    );
    assert_eq!(four.expected_return, four.success);
    let eight = FrozenLake::new_8x8(0).optimum();
    assert!(
        (eight.success - 0.913_220_150_201_629).abs() < 1e-12,
        "{eight:?}"
    );
    // Without a limit: 14/17 and 1.
    let four = solve(&FrozenLake::new_4x4(0), Objective::Success, None, TOLERANCE);
    assert!(four.converged && (four.values[0] - 14.0 / 17.0).abs() < 1e-9);
    let eight = solve(&FrozenLake::new_8x8(0), Objective::Success, None, TOLERANCE);
    assert!(eight.converged && (eight.values[0] - 1.0).abs() < 1e-9);
    // The well-known optimal policy of the 4 × 4 lake (holes and the goal: any).
    let policy = solve(
        &FrozenLake::new_4x4(0),
        Objective::Success,
        Some(100),
        TOLERANCE,
    )
    .policy;
    assert_eq!(policy, [0, 3, 3, 3, 0, 0, 0, 0, 3, 1, 0, 0, 0, 2, 1, 0]);
}

#[test]
fn the_checker_passes() {
    for seed in [1, 2, 3] {
        let report = check_env(&mut FrozenLake::new_4x4(seed), seed, 500, 100).unwrap();
        assert!(report.successes > 0, "{report:?}");
        check_env(&mut FrozenLake::new_8x8(seed), seed, 200, 200).unwrap();
    }
}

/// An episode is not over until it ends: a step from the start into the wall and back keeps it
/// going, and its steps are counted.
#[test]
fn the_episode_runs_until_its_end() {
    let mut lake = FrozenLake::new_4x4(3);
    assert!(!lake.is_done());
    lake.reset_to(0).unwrap();
    // From the corner, up slips to the corner, left or right: never into a hole.
    lake.step(UP).unwrap();
    assert!(!lake.is_done());
    assert_eq!(lake.steps(), 1);
}

/// Both maps start on their `S` tile, 0: the environment's episodes and the model's optimum.
#[test]
fn both_maps_start_on_the_start_tile() {
    let mut four = FrozenLake::new_4x4(1);
    let mut eight = FrozenLake::new_8x8(1);
    assert_eq!((four.state(), eight.state()), (0, 0));
    assert_eq!((four.reset(Some(2)), eight.reset(None)), (0, 0));
    assert_eq!((Model::start(&four), Model::start(&eight)), (0, 0));
    assert_eq!((MAP_4X4.tile(0), MAP_8X8.tile(0)), (Some(b'S'), Some(b'S')));
}
