//! The corridor (`falcon_tasks::corridor`) learned by the `f32` and the `I16F16` core from the
//! same seeds (issue 23; `docs/fixed-point.md` has the investigation and its numbers).
//!
//! Setup, as the issue's: BQ-FALCON with `Params::delayed_reward()` and a shorter ε schedule
//! (from 0.5 down by 0.002 per trial, at its floor 0.005 from trial 249), capacity 32, five
//! blocks of 100 trials; world `Corridor::new(seed)`, agent generator
//! `Pcg32::seed_from_u64(1000 + seed)`, seeds 1 to 3; then greedy play from each of the nine
//! start cells (at most 20 moves, exact ties at random from `Pcg32::seed_from_u64(2000 +
//! seed)`).
//!
//! - **A node per cell** (state vigilance 0.9, above 8/9): every cell and action gets a node of
//!   its own (17), the values form the discounted chain to the goal, and the two scalars learn
//!   alike: 100% in the last three blocks, greedy to the goal from all nine cells.
//! - **The preset vigilance 0.2**: a node spans several cells and keeps the lowest value it has
//!   learned (β = 1), so all values but the one next to the goal sink geometrically toward 0.
//!   The scalars compute alike (Q within a few Δ = 2⁻¹⁶) until the first decision between two
//!   values closer than Δ, which `I16F16` sees as an exact tie; from then on `f32`'s greedy
//!   policy rests on differences of values far below 2⁻¹⁶, and `I16F16`'s values stand still at
//!   14Δ, where the TD step rounds to zero, and tie. `f32` freezes the same way at 14·2⁻¹⁴⁹,
//!   some 1,300 trials later. These tests pin that bound rather than a likeness the arithmetic
//!   cannot give.

use falcon_core::{ActionSet, Exploration, LearnOutcome, Next, Params, Scalar, TdFalcon};
use falcon_tasks::corridor::{ACTIONS, Corridor, GOAL, LEFT, MAX_STEPS, Outcome, RIGHT, STATE_DIM};
use falcon_tasks::corridor::{state_of, valid_of};
use fixed::types::I16F16;
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

/// The resolution of `I16F16`.
const DELTA: f64 = 1.0 / 65_536.0;
const SEEDS: [u64; 3] = [1, 2, 3];
const BLOCK: u32 = 100;

type Agent<S> = TdFalcon<S, STATE_DIM, ACTIONS, 32>;

fn params(state_vigilance: f32) -> Params {
    let mut p = Params::delayed_reward();
    p.vigilance[0] = state_vigilance;
    p.exploration = Exploration::EpsilonGreedy {
        start: 0.5,
        decay: 0.002,
        min: 0.005,
    };
    p
}

fn set(valid: u8) -> ActionSet {
    ActionSet::from_mask(u32::from(valid))
}

/// One move of a [`Learner`]: what it saw, chose and learned.
#[derive(Debug, Clone, PartialEq)]
struct Move {
    trial: u32,
    cell: u8,
    /// Q(s, left), Q(s, right) as `f64` (`None`: not valid).
    q: [Option<f64>; 2],
    action: usize,
    q_new: f64,
    outcome: LearnOutcome,
    nodes: usize,
}

/// An agent training on its own corridor.
struct Learner<S: Scalar> {
    agent: Agent<S>,
    env: Corridor,
    rng: Pcg32,
    trial: u32,
    successes: u32,
}

impl<S: Scalar> Learner<S> {
    fn new(state_vigilance: f32, seed: u64) -> Self {
        let config = params(state_vigilance).check().expect("valid parameters");
        Self {
            agent: Agent::new(&config),
            env: Corridor::new(seed),
            rng: Pcg32::seed_from_u64(1000 + seed),
            trial: 1,
            successes: 0,
        }
    }

    fn q(&self, cell: u8) -> [Option<f64>; 2] {
        let q = self
            .agent
            .q_values(&state_of(cell), set(valid_of(cell)))
            .expect("valid state");
        q.map(|v| v.map(f64::from))
    }

    /// One sense-act-learn step (a new trial after the last one ended).
    fn step(&mut self) -> Move {
        let (cell, obs) = (self.env.cell(), self.env.observation());
        let q = self.q(cell);
        let action = self
            .agent
            .act(&obs.state, set(obs.valid), &mut self.rng)
            .expect("valid state");
        let s = self.env.step(action).expect("a valid action");
        let next = match s.outcome {
            Some(Outcome::Goal) => Next::Success,
            Some(Outcome::Timeout) => Next::Truncated {
                state: &s.observation.state,
                valid: set(s.observation.valid),
            },
            None => Next::Continue {
                state: &s.observation.state,
                valid: set(s.observation.valid),
            },
        };
        let report = self
            .agent
            .learn(s.reward, next, &mut self.rng)
            .expect("valid reward");
        let m = Move {
            trial: self.trial,
            cell,
            q,
            action,
            q_new: f64::from(report.q_new),
            outcome: report.outcome,
            nodes: self.agent.network().len(),
        };
        if let Some(outcome) = s.outcome {
            self.successes += u32::from(outcome == Outcome::Goal);
            self.agent.end_trial();
            self.env.reset(None);
            self.trial += 1;
        }
        m
    }

    /// Trains until trial `last` has ended; returns the successes of each block of 100 trials
    /// and every move.
    fn train(&mut self, last: u32) -> (Vec<u32>, Vec<Move>) {
        let (mut blocks, mut moves) = (Vec::new(), Vec::new());
        while self.trial <= last {
            let trial = self.trial;
            moves.push(self.step());
            if self.trial > trial && trial.is_multiple_of(BLOCK) {
                blocks.push(self.successes);
                self.successes = 0;
            }
        }
        (blocks, moves)
    }

    /// From how many of the nine start cells greedy play reaches the goal.
    fn greedy_cells(&self, seed: u64) -> usize {
        let mut rng = Pcg32::seed_from_u64(2000 + seed);
        (0..GOAL)
            .filter(|&cell| {
                let mut env = Corridor::new(0);
                let mut obs = env.reset_to(cell).expect("a start cell");
                for _ in 0..MAX_STEPS {
                    let a = self
                        .agent
                        .act_greedy(&obs.state, set(obs.valid), &mut rng)
                        .expect("valid state");
                    let s = env.step(a).expect("a valid action");
                    if s.terminated {
                        return true;
                    }
                    obs = s.observation;
                }
                false
            })
            .count()
    }
}

#[test]
fn with_a_node_per_cell_both_scalars_learn_the_corridor_alike() {
    for seed in SEEDS {
        let mut f = Learner::<f32>::new(0.9, seed);
        let mut x = Learner::<I16F16>::new(0.9, seed);
        let (bf, _) = f.train(5 * BLOCK);
        let (bx, _) = x.train(5 * BLOCK);
        let (gf, gx) = (f.greedy_cells(seed), x.greedy_cells(seed));
        let nodes = (f.agent.network().len(), x.agent.network().len());
        eprintln!(
            "seed {seed}: f32 {bf:?} greedy {gf}/9, I16F16 {bx:?} greedy {gx}/9, nodes {nodes:?}"
        );
        assert_eq!(
            nodes,
            (17, 17),
            "seed {seed}: one node per cell and valid action"
        );
        for (name, blocks, greedy) in [("f32", &bf, gf), ("I16F16", &bx, gx)] {
            assert_eq!(
                blocks[2..],
                [100; 3],
                "seed {seed}, {name}: blocks {blocks:?}"
            );
            assert_eq!(greedy, 9, "seed {seed}, {name}");
        }
        // The same greedy policy: right is worth more than left in every cell. (The values
        // themselves are the lowest each node has learned on its own trajectory, and the
        // trajectories part at the first exact tie: they are not compared.)
        for cell in 1..GOAL {
            let (qf, qx) = (f.q(cell), x.q(cell));
            assert!(qf[RIGHT] > qf[LEFT], "seed {seed} cell {cell}: f32 {qf:?}");
            assert!(
                qx[RIGHT] > qx[LEFT],
                "seed {seed} cell {cell}: I16F16 {qx:?}"
            );
        }
    }
}

/// How far the two scalars' Q values may drift apart while they decide alike: 10Δ. One TD
/// update rounds by at most 2Δ (the precision contract) and by +0.22Δ on average at these
/// values; a node that bootstraps from itself carries an error on with the factor
/// 1 − α(1 − γ)(1 − Q) ≈ 0.95, so the bias settles near 4.5Δ. 6.1Δ is the most measured before
/// a first difference (5 seeds, `docs/fixed-point.md`); a truncating product exceeds 10Δ within
/// 30 steps.
const DRIFT: f64 = 10.0 * DELTA;

#[test]
fn at_the_preset_vigilance_the_scalars_part_only_at_a_near_tie() {
    for seed in SEEDS {
        let mut f = Learner::<f32>::new(0.2, seed);
        let mut x = Learner::<I16F16>::new(0.2, seed);
        let mut drift = 0.0f64;
        let mut parted = None;
        for step in 1..=5000u32 {
            let (mf, mx) = (f.step(), x.step());
            let same_draws = f.rng == x.rng;
            let key = |m: &Move| (m.trial, m.cell, m.action, m.outcome, m.nodes);
            if key(&mf) != key(&mx) || !same_draws {
                parted = Some((step, mf, mx));
                break;
            }
            for (a, b) in mf.q.iter().zip(&mx.q) {
                if let (Some(a), Some(b)) = (a, b) {
                    drift = drift.max((a - b).abs());
                }
            }
            drift = drift.max((mf.q_new - mx.q_new).abs());
            assert!(
                drift <= DRIFT,
                "seed {seed} step {step}: {drift:e} apart ({mf:?} / {mx:?})"
            );
        }
        let Some((step, mf, mx)) = parted else {
            panic!("seed {seed}: the scalars never parted (docs/fixed-point.md says they do)");
        };
        eprintln!(
            "seed {seed}: first difference at step {step} (trial {}, cell {}): Q f32 {:?}, I16F16 \
             {:?}; actions {} / {}; Q drift before it {:.2}Δ",
            mf.trial,
            mf.cell,
            mf.q,
            mx.q,
            mf.action,
            mx.action,
            drift / DELTA
        );
        // The decision both faced: two valid actions whose values f32 tells apart by less than
        // Δ and I16F16 not at all; the exact tie is broken at random, with a draw f32 does not
        // make.
        let ([Some(l), Some(r)], [Some(xl), Some(xr)]) = (mf.q, mx.q) else {
            panic!("seed {seed}: the first difference is not a two-action decision: {mf:?} {mx:?}");
        };
        assert_eq!(mf.cell, mx.cell);
        assert!(l != r && (l - r).abs() < DELTA, "seed {seed}: f32 {l} {r}");
        assert_eq!(xl, xr, "seed {seed}: I16F16 ties");
    }
}

/// Which share of a learner's decisions between two valid actions in trials 101-500 compare
/// values closer than `gap` (0: exact ties).
fn close_decisions(moves: &[Move], gap: f64) -> f64 {
    let pairs: Vec<(f64, f64)> = moves
        .iter()
        .filter(|m| m.trial > BLOCK)
        .filter_map(|m| match m.q {
            [Some(l), Some(r)] => Some((l, r)),
            _ => None,
        })
        .collect();
    let close = pairs
        .iter()
        .filter(|(l, r)| {
            if gap == 0.0 {
                l == r
            } else {
                (l - r).abs() < gap
            }
        })
        .count();
    close as f64 / pairs.len() as f64
}

#[test]
fn at_the_preset_vigilance_the_values_sink_below_what_i16f16_resolves() {
    for seed in SEEDS {
        let mut f = Learner::<f32>::new(0.2, seed);
        let mut x = Learner::<I16F16>::new(0.2, seed);
        let (bf, mf) = f.train(5 * BLOCK);
        let (bx, mx) = x.train(5 * BLOCK);
        let (gf, gx) = (f.greedy_cells(seed), x.greedy_cells(seed));
        let (sub_delta, sub_tiny) = (close_decisions(&mf, DELTA), close_decisions(&mf, 1e-10));
        let ties = close_decisions(&mx, 0.0);
        eprintln!(
            "seed {seed}: f32 {bf:?} greedy {gf}/9, I16F16 {bx:?} greedy {gx}/9; trials 101-500: \
             f32 decides {:.0}% of its two-action steps by a gap below Δ ({:.0}% below 1e-10), \
             I16F16 {:.0}% at an exact tie",
            100.0 * sub_delta,
            100.0 * sub_tiny,
            100.0 * ties
        );
        assert!(sub_delta > 0.5, "seed {seed}: {sub_delta}");
        assert!(ties > 0.9, "seed {seed}: {ties}");
        // I16F16's values away from the goal stand at 14Δ for both actions: there the bounded
        // step α·(γ·Q − Q)·(1 − Q) rounds to zero (docs/fixed-point.md).
        for cell in 1..GOAL - 1 {
            let q = x.q(cell);
            assert_eq!(q, [Some(14.0 * DELTA); 2], "seed {seed} cell {cell}");
        }
        // f32 freezes the same way, 14 units of its smallest subnormal 2^-149 up, 1,000 trials
        // later: from then on it too plays a random walk between cells 1 and 7.
        f.train(15 * BLOCK);
        let floor = 14.0 * f64::from(f32::from_bits(1));
        for cell in 1..GOAL - 1 {
            assert_eq!(f.q(cell), [Some(floor); 2], "seed {seed} cell {cell}");
        }
    }
}
