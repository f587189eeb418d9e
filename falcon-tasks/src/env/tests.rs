use std::string::ToString;

use super::*;

/// A toy task to break one rule at a time: a counter that ends at `end`, action 0 or 1.
#[derive(Debug, Clone)]
struct Toy {
    n: u32,
    end: u32,
    done: bool,
    flaw: Flaw,
    resets: u32,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Flaw {
    None,
    StateTooBig,
    NanState,
    NoValid,
    WideValid,
    StepValidDiffers,
    BothFlags,
    RewardTooBig,
    AcceptsOutOfRange,
    RefusesValid,
    StepsAfterEnd,
    Endless,
    Random,
    /// A replay ends its episodes truncated where the first play terminated them.
    FlagFlip,
    /// Every episode is truncated at its end and counts as a success.
    TruncatedSuccess,
    /// Every episode terminates in a failure.
    Fails,
}

impl Toy {
    fn new(flaw: Flaw) -> Self {
        Self {
            n: 0,
            end: 5,
            done: false,
            flaw,
            resets: 0,
        }
    }
}

impl Env for Toy {
    type Observation = u32;
    const STATE_DIM: usize = 2;
    const ACTIONS: usize = 2;

    fn reset(&mut self, seed: Option<u64>) -> u32 {
        // `resets` counts every reset, seeded or not: the random flaw's episode length depends
        // on it, so replaying the same seed does not replay the episodes (the flag flip's end).
        self.resets += 1;
        self.n = 0;
        self.done = false;
        self.end = match (self.flaw, seed) {
            (Flaw::Random, None) => 3 + self.resets % 2,
            _ => 5,
        };
        0
    }

    fn step(&mut self, action: usize) -> Result<Step<u32>, StepError> {
        if self.done && self.flaw != Flaw::StepsAfterEnd {
            return Err(StepError::EpisodeOver);
        }
        if action >= 2 && self.flaw != Flaw::AcceptsOutOfRange {
            return Err(StepError::InvalidAction);
        }
        if self.flaw == Flaw::RefusesValid && self.n == 2 {
            return Err(StepError::InvalidAction);
        }
        self.n += 1;
        let end = self.n >= self.end && self.flaw != Flaw::Endless;
        self.done = end;
        // The flag flip truncates from the second play on (three resets per play).
        let truncates = match self.flaw {
            Flaw::FlagFlip => self.resets > 3,
            Flaw::TruncatedSuccess => true,
            _ => false,
        };
        Ok(Step {
            observation: self.n,
            reward: 1.0,
            terminated: end && (!truncates || self.flaw == Flaw::BothFlags),
            truncated: end && (truncates || self.flaw == Flaw::BothFlags),
            valid: if self.flaw == Flaw::StepValidDiffers {
                1
            } else {
                self.valid()
            },
        })
    }

    fn valid(&self) -> u32 {
        match self.flaw {
            Flaw::NoValid if self.n == 3 => 0,
            Flaw::WideValid => 0b111,
            _ => 0b11,
        }
    }

    fn encode(&self, observation: &u32, state: &mut [f32]) {
        let x = *observation as f32 / 10.0;
        state[0] = match self.flaw {
            Flaw::StateTooBig if *observation == 4 => 1.5,
            Flaw::NanState => f32::NAN,
            _ => x,
        };
        state[1] = 1.0 - x;
    }

    fn is_success(&self) -> bool {
        self.done && self.flaw != Flaw::Fails
    }

    fn falcon_reward(&self, step: &Step<u32>) -> f32 {
        if self.flaw == Flaw::RewardTooBig && step.observation == 2 {
            2.0
        } else {
            0.5
        }
    }
}

/// The checker passes a sound toy and counts what it played (the tasks' own checks are in
/// each task's tests and in `tests/env.rs`).
#[test]
fn a_sound_toy_passes_the_checker() {
    // Successes are the task's, however the episode ended.
    let report = check_env(&mut Toy::new(Flaw::TruncatedSuccess), 5, 3, 5).unwrap();
    assert_eq!(report.successes, 3);
    let report = check_env(&mut Toy::new(Flaw::Fails), 5, 3, 5).unwrap();
    assert_eq!(report.successes, 0);
    let report = check_env(&mut Toy::new(Flaw::None), 5, 3, 5).unwrap();
    // Three episodes of five steps, each terminated in a success.
    assert_eq!(
        report,
        CheckReport {
            episodes: 3,
            steps: 15,
            successes: 3
        }
    );
}

/// Each broken rule is found, at the step where it breaks.
#[test]
fn the_checker_finds_each_flaw() {
    let check = |flaw| check_env(&mut Toy::new(flaw), 5, 3, 5).err();
    assert_eq!(
        check(Flaw::StateTooBig),
        Some(CheckError::StateOutOfRange {
            episode: 0,
            step: 4,
            index: 0
        })
    );
    assert_eq!(
        check(Flaw::NanState),
        Some(CheckError::StateOutOfRange {
            episode: 0,
            step: 0,
            index: 0
        })
    );
    assert_eq!(
        check(Flaw::NoValid),
        Some(CheckError::BadValidSet {
            episode: 0,
            step: 3
        })
    );
    assert_eq!(
        check(Flaw::WideValid),
        Some(CheckError::BadValidSet {
            episode: 0,
            step: 0
        })
    );
    assert_eq!(
        check(Flaw::StepValidDiffers),
        Some(CheckError::BadValidSet {
            episode: 0,
            step: 1
        })
    );
    assert_eq!(
        check(Flaw::BothFlags),
        Some(CheckError::TerminatedAndTruncated {
            episode: 0,
            step: 5
        })
    );
    assert_eq!(
        check(Flaw::RewardTooBig),
        Some(CheckError::RewardOutOfRange {
            episode: 0,
            step: 2
        })
    );
    assert_eq!(
        check(Flaw::AcceptsOutOfRange),
        Some(CheckError::Refusal {
            episode: 0,
            step: 0
        })
    );
    assert_eq!(
        check(Flaw::RefusesValid),
        Some(CheckError::Refusal {
            episode: 0,
            step: 2
        })
    );
    assert_eq!(
        check(Flaw::StepsAfterEnd),
        Some(CheckError::Refusal {
            episode: 0,
            step: 5
        })
    );
    assert_eq!(
        check(Flaw::Endless),
        Some(CheckError::Endless { episode: 0 })
    );
    assert_eq!(
        check(Flaw::Random),
        Some(CheckError::NotDeterministic { episode: 1 })
    );
    // The same observations and rewards, but truncated instead of terminated: not the same
    // episode.
    assert_eq!(
        check(Flaw::FlagFlip),
        Some(CheckError::NotDeterministic { episode: 0 })
    );
    // An episode of exactly the limit passes; one step less does not.
    assert!(check_env(&mut Toy::new(Flaw::None), 5, 1, 5).is_ok());
    assert_eq!(
        check_env(&mut Toy::new(Flaw::None), 5, 1, 4).err(),
        Some(CheckError::Endless { episode: 0 })
    );
}

/// A toy with no actions, or too many, fails on its shape.
#[test]
fn the_checker_refuses_a_bad_shape() {
    #[derive(Debug)]
    struct Wide<const A: usize, const D: usize>;
    impl<const A: usize, const D: usize> Env for Wide<A, D> {
        type Observation = ();
        const STATE_DIM: usize = D;
        const ACTIONS: usize = A;
        fn reset(&mut self, _: Option<u64>) {}
        fn step(&mut self, _: usize) -> Result<Step<()>, StepError> {
            Err(StepError::EpisodeOver)
        }
        fn valid(&self) -> u32 {
            1
        }
        fn encode(&self, _: &(), _: &mut [f32]) {}
        fn is_success(&self) -> bool {
            false
        }
        fn falcon_reward(&self, _: &Step<()>) -> f32 {
            0.0
        }
    }
    assert_eq!(
        check_env(&mut Wide::<0, 1>, 1, 1, 1),
        Err(CheckError::Shape)
    );
    assert_eq!(
        check_env(&mut Wide::<33, 1>, 1, 1, 1),
        Err(CheckError::Shape)
    );
    assert_eq!(
        check_env(&mut Wide::<2, 0>, 1, 1, 1),
        Err(CheckError::Shape)
    );
    assert_eq!(
        check_env(&mut Wide::<2, 1025>, 1, 1, 1),
        Err(CheckError::StateTooLong)
    );
    // 32 actions and 1024 values are allowed: the step error comes from the play.
    assert_eq!(
        check_env(&mut Wide::<32, 1024>, 1, 1, 1),
        Err(CheckError::Refusal {
            episode: 0,
            step: 0
        })
    );
}

/// The fingerprint is FNV-1a over the eight little-endian bytes of a word: the reference values
/// of the hash (computed independently: Python's `h ^= b; h *= 0x100000001b3 mod 2^64`).
#[test]
fn fingerprints_are_fnv_1a() {
    assert_eq!(fnv(FNV_OFFSET, 0), 0xa8c7_f832_281a_39c5);
    assert_eq!(
        fnv(FNV_OFFSET, 0x0102_0304_0506_0708),
        0x0c6d_4496_e178_59d5
    );
}

/// `pick` draws each valid action, never an invalid one, and uniformly (a chi-square bound).
#[test]
fn pick_is_uniform_over_the_valid_set() {
    let mut rng = Pcg32::seed_from_u64(4);
    let valid = 0b1010_0110u32;
    let mut counts = [0u32; 8];
    for _ in 0..8000 {
        counts[pick(valid, &mut rng)] += 1;
    }
    for (a, &c) in counts.iter().enumerate() {
        if valid & (1 << a) == 0 {
            assert_eq!(c, 0, "{a}");
        } else {
            assert!((1850..=2150).contains(&c), "{a}: {c}");
        }
    }
    assert_eq!(pick(1 << 31, &mut rng), 31);
}

#[test]
fn encoders_clip_scale_and_code() {
    let enc = BoxEncoding {
        low: [-2.0, 0.0, 0.0],
        high: [2.0, 1.0, 4.0],
    };
    let mut state = [7.0f32; 7];
    enc.encode(&[-3.0, f64::NAN, 1.0], &mut state);
    assert_eq!(state, [0.0, 0.0, 0.25, 1.0, 1.0, 0.75, 7.0]);
    enc.encode(&[1.0, 0.1, f64::INFINITY], &mut state);
    assert_eq!(state[..6], [0.75, 0.1, 1.0, 0.25, 0.9, 0.0]);
    assert_eq!(BoxEncoding::<3>::DIM, 6);
    let mut hot = [5.0f32; 3];
    one_hot(7, 2, &mut hot);
    assert_eq!(hot, [0.0, 0.0, 5.0]);
    one_hot(0, 3, &mut hot);
    assert_eq!(hot, [1.0, 0.0, 0.0]);
}

#[test]
fn errors_say_what_is_wrong() {
    assert_eq!(
        StepError::InvalidAction.to_string(),
        "the action is out of range or not valid here"
    );
    assert_eq!(
        StepError::EpisodeOver.to_string(),
        "the episode is over; reset the environment"
    );
    let all = [
        (
            CheckError::Shape,
            "STATE_DIM must be at least 1 and ACTIONS in 1..=32",
        ),
        (
            CheckError::StateTooLong,
            "STATE_DIM is above the checker's 1024",
        ),
        (
            CheckError::StateOutOfRange {
                episode: 1,
                step: 2,
                index: 3,
            },
            "episode 1, step 2: encoded value 3 is not in [0, 1]",
        ),
        (
            CheckError::BadValidSet {
                episode: 1,
                step: 2,
            },
            "episode 1, step 2: the valid set is empty, too wide, or not what valid() says",
        ),
        (
            CheckError::TerminatedAndTruncated {
                episode: 1,
                step: 2,
            },
            "episode 1, step 2: both terminated and truncated",
        ),
        (
            CheckError::RewardOutOfRange {
                episode: 1,
                step: 2,
            },
            "episode 1, step 2: the FALCON reward is not in [0, 1]",
        ),
        (
            CheckError::Refusal {
                episode: 1,
                step: 2,
            },
            "episode 1, step 2: a step was refused or accepted against the contract",
        ),
        (
            CheckError::Endless { episode: 4 },
            "episode 4 did not end within the step limit",
        ),
        (
            CheckError::NotDeterministic { episode: 4 },
            "episode 4: the same seed and actions gave a different episode",
        ),
    ];
    for (e, text) in all {
        assert_eq!(e.to_string(), text);
    }
}
