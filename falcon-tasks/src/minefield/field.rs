//! The environment: placement, sensing, moves, outcomes and rewards.

use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg32;

use super::config::{Config, ConfigError, Layout, RewardScheme};
use super::geometry::{
    DIRECTIONS, absolute_bearing, chebyshev, relative_bearing, snap_heading, sonar_direction, turn,
    utility,
};
use super::{ACTIONS, MAX_SIZE, SONARS, STATE_DIM};
pub use crate::env::StepError;
use crate::env::{Env, Step as EnvStep};

/// The seed of the random stream of an environment built by [`Minefield::with_layout`]: its
/// first `reset(None)` draws from `Pcg32::seed_from_u64(LAYOUT_SEED)`.
pub const LAYOUT_SEED: u64 = 0;

/// What the vehicle senses (§7.3), plus the set of valid actions (§7.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// The state vector `(s_1..s_5, 1 − s_1..1 − s_5, e_{b_rel})`: five sonar readings in
    /// `(0, 1]` (left, front-left, front, front-right, right), their complements, and the one-hot
    /// relative bearing of the target. Every value is in `[0, 1]` and the vector sums to 6.
    pub state: [f32; STATE_DIM],
    /// Valid actions as a bit set: bit `a` is set when action `a` keeps the vehicle on the grid.
    /// Never 0 (see the crate docs on the 180° turn).
    pub valid: u8,
}

impl Observation {
    /// Whether action `a` is valid; `false` for `a ≥ ACTIONS`.
    pub const fn is_valid(&self, action: usize) -> bool {
        action < ACTIONS && self.valid & (1 << action) != 0
    }

    /// The valid actions, in increasing order.
    pub fn valid_actions(&self) -> impl Iterator<Item = usize> + use<> {
        let valid = self.valid;
        (0..ACTIONS).filter(move |&a| valid & (1 << a) != 0)
    }

    /// The five sonar readings `s_1..s_5`.
    pub fn sonar(&self) -> [f32; SONARS] {
        let mut s = [0.0; SONARS];
        s.copy_from_slice(&self.state[..SONARS]);
        s
    }

    /// The relative bearing `b_rel` encoded in the one-hot part of the state.
    pub fn relative_bearing(&self) -> Option<u8> {
        self.state[2 * SONARS..]
            .iter()
            .position(|&v| v == 1.0)
            .map(|b| b as u8)
    }
}

/// How a trial ended (§7.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// The vehicle reached the target: success.
    Target,
    /// The vehicle moved onto a mine: failure.
    Mine,
    /// `max_steps` moves were made without either.
    Timeout,
}

/// The result of one [`Minefield::step`], shaped like a Gymnasium step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// What the vehicle senses after the move (after a 180° turn if it had no valid action).
    pub observation: Observation,
    /// The reward of the move under the configured [`RewardScheme`].
    pub reward: f32,
    /// The trial ended on the target or on a mine.
    pub terminated: bool,
    /// The trial ended by timeout (`max_steps` moves); never together with `terminated`.
    pub truncated: bool,
    /// How the trial ended, if it did with this move.
    pub outcome: Option<Outcome>,
}

/// The minefield as an [`Env`]: the observation is the [`Observation`] itself (its state is
/// already FALCON's, §7.3, so [`Env::encode`] copies it), the reward is the scheme's (already in
/// `[0, 1]`, so [`Env::falcon_reward`] is the reward), and reaching the target is the success.
impl Env for Minefield {
    type Observation = Observation;
    const STATE_DIM: usize = STATE_DIM;
    const ACTIONS: usize = ACTIONS;

    fn reset(&mut self, seed: Option<u64>) -> Observation {
        Minefield::reset(self, seed)
    }

    fn step(&mut self, action: usize) -> Result<EnvStep<Observation>, StepError> {
        let step = Minefield::step(self, action)?;
        Ok(EnvStep {
            observation: step.observation,
            reward: f64::from(step.reward),
            terminated: step.terminated,
            truncated: step.truncated,
            valid: u32::from(step.observation.valid),
        })
    }

    fn valid(&self) -> u32 {
        u32::from(self.valid_mask())
    }

    fn encode(&self, observation: &Observation, state: &mut [f32]) {
        state[..STATE_DIM].copy_from_slice(&observation.state);
    }

    fn is_success(&self) -> bool {
        self.outcome == Some(Outcome::Target)
    }

    fn falcon_reward(&self, step: &EnvStep<Observation>) -> f32 {
        step.reward as f32
    }
}

/// The minefield navigation environment (§7). See the crate docs for the rules.
///
/// All state is inline, 160 bytes (128 of them the 32 × 32 mine bitset), so it fits in a
/// `static` or on a small stack.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Minefield {
    config: Config,
    rng: Pcg32,
    vehicle: (u8, u8),
    heading: u8,
    target: (u8, u8),
    /// Row `y` has bit `x` set when `(x, y)` holds a mine.
    mines: [u32; MAX_SIZE as usize],
    steps: u16,
    shortest: u16,
    /// `Some` once the trial has ended.
    outcome: Option<Outcome>,
}

impl Minefield {
    /// Validates `config`, seeds the environment's `Pcg32` with `seed_from_u64(seed)` and starts
    /// the first trial as [`Minefield::reset`]`(None)` does.
    ///
    /// ```
    /// use falcon_tasks::minefield::{Config, Minefield};
    /// let a = Minefield::new(Config::default(), 3).unwrap();
    /// let mut b = Minefield::new(Config::default(), 99).unwrap();
    /// b.reset(Some(3));
    /// assert_eq!(a, b);
    /// ```
    pub fn new(config: Config, seed: u64) -> Result<Self, ConfigError> {
        config.validate()?;
        let mut env = Self::empty(config, Pcg32::seed_from_u64(seed));
        env.reset(None);
        Ok(env)
    }

    /// Builds an environment with a hand-made placement (for tests and scripted episodes).
    ///
    /// The layout must put the vehicle and the target on distinct cells of the grid, give a
    /// heading in `0..8` and list exactly `config.mines` distinct in-grid mines, none on the
    /// vehicle or the target. The heading is used as given, except that it is turned by 180° if
    /// it leaves no valid action. The trial starts at step 0 with
    /// `sd = Chebyshev(vehicle, target)`. Later random resets draw from
    /// `Pcg32::seed_from_u64(`[`LAYOUT_SEED`]`)`.
    ///
    /// ```
    /// use falcon_tasks::minefield::{Config, Layout, Minefield};
    /// let config = Config { mines: 1, ..Config::default() };
    /// let layout = Layout { vehicle: (3, 0), heading: 0, target: (3, 9), mines: &[(7, 7)] };
    /// let env = Minefield::with_layout(config, &layout).unwrap();
    /// assert!(env.is_mine(7, 7));
    /// assert_eq!(env.shortest_distance(), 9);
    /// ```
    pub fn with_layout(config: Config, layout: &Layout<'_>) -> Result<Self, ConfigError> {
        config.validate()?;
        let inside = |(x, y): (u8, u8)| x < config.size && y < config.size;
        if layout.heading >= 8 {
            return Err(ConfigError::HeadingOutOfRange);
        }
        if !inside(layout.vehicle) {
            return Err(ConfigError::VehicleOutOfGrid);
        }
        if !inside(layout.target) {
            return Err(ConfigError::TargetOutOfGrid);
        }
        if layout.target == layout.vehicle {
            return Err(ConfigError::TargetOnVehicle);
        }
        if layout.mines.len() != usize::from(config.mines) {
            return Err(ConfigError::MineCountMismatch);
        }
        let mut env = Self::empty(config, Pcg32::seed_from_u64(LAYOUT_SEED));
        for (index, &mine) in layout.mines.iter().enumerate() {
            if !inside(mine) {
                return Err(ConfigError::MineOutOfGrid { index });
            }
            if mine == layout.vehicle || mine == layout.target {
                return Err(ConfigError::MineOnVehicleOrTarget { index });
            }
            if env.is_mine(mine.0, mine.1) {
                return Err(ConfigError::DuplicateMine { index });
            }
            env.set_mine(mine);
        }
        env.vehicle = layout.vehicle;
        env.target = layout.target;
        env.heading = layout.heading;
        env.shortest = chebyshev(layout.vehicle, layout.target);
        env.settle();
        Ok(env)
    }

    /// Starts a new trial and returns its first observation (§7.1, §7.2).
    ///
    /// `Some(seed)` first reseeds the environment's `Pcg32` with `seed_from_u64(seed)`; `None`
    /// continues its stream. Then the vehicle, the target and the mines are placed at random as
    /// described in the crate docs, the heading is set to the snapped absolute bearing of the
    /// target, and the step count and outcome are cleared.
    pub fn reset(&mut self, seed: Option<u64>) -> Observation {
        if let Some(seed) = seed {
            self.rng = Pcg32::seed_from_u64(seed);
        }
        let vehicle = self.draw_cell();
        let target = loop {
            let cell = self.draw_cell();
            if cell != vehicle {
                break cell;
            }
        };
        self.mines = [0; MAX_SIZE as usize];
        for _ in 0..self.config.mines {
            // Terminates: `validate` leaves at least one free cell for every mine.
            loop {
                let cell = self.draw_cell();
                if cell != vehicle && cell != target && !self.is_mine(cell.0, cell.1) {
                    self.set_mine(cell);
                    break;
                }
            }
        }
        self.vehicle = vehicle;
        self.target = target;
        // Vehicle and target differ, so the bearing exists; 0 is never used.
        self.heading = snap_heading(absolute_bearing(vehicle, target).unwrap_or(0));
        self.steps = 0;
        self.shortest = chebyshev(vehicle, target);
        self.outcome = None;
        self.settle();
        self.observation()
    }

    /// Takes action `a` (§7.4): turns the heading to `(h + a − 2) mod 8`, moves one cell,
    /// counts the move and classifies the outcome and reward (§7.5).
    ///
    /// # Errors
    ///
    /// [`StepError::EpisodeOver`] once the trial has ended (checked first), and
    /// [`StepError::InvalidAction`] for `a ≥ ACTIONS` or an action that would leave the grid. The
    /// environment is unchanged in both cases.
    pub fn step(&mut self, action: usize) -> Result<Step, StepError> {
        if self.outcome.is_some() {
            return Err(StepError::EpisodeOver);
        }
        let Some(a) = u8::try_from(action)
            .ok()
            .filter(|&a| usize::from(a) < ACTIONS)
        else {
            return Err(StepError::InvalidAction);
        };
        let heading = turn(self.heading, a);
        let Some(next) = self.neighbour(self.vehicle, heading) else {
            return Err(StepError::InvalidAction);
        };
        self.heading = heading;
        self.vehicle = next;
        self.steps = self.steps.saturating_add(1);
        let outcome = if next == self.target {
            Some(Outcome::Target)
        } else if self.is_mine(next.0, next.1) {
            Some(Outcome::Mine)
        } else if self.steps >= self.config.max_steps {
            Some(Outcome::Timeout)
        } else {
            None
        };
        self.outcome = outcome;
        let reward = self.current_reward();
        self.settle();
        Ok(Step {
            observation: self.observation(),
            reward,
            terminated: matches!(outcome, Some(Outcome::Target | Outcome::Mine)),
            truncated: outcome == Some(Outcome::Timeout),
            outcome,
        })
    }

    /// The observation of the current position and heading (§7.3).
    pub fn observation(&self) -> Observation {
        let mut state = [0.0; STATE_DIM];
        let sonar = self.sonar();
        for (i, &s) in sonar.iter().enumerate() {
            state[i] = s;
            state[SONARS + i] = 1.0 - s;
        }
        state[2 * SONARS + usize::from(self.relative_bearing())] = 1.0;
        Observation {
            state,
            valid: self.valid_mask(),
        }
    }

    /// The five sonar readings `s = 1/k` for directions `h − 2 .. h + 2` (§7.3), where `k`
    /// is the number of steps to the first off-grid or mined cell along the ray.
    pub fn sonar(&self) -> [f32; SONARS] {
        let mut out = [0.0; SONARS];
        let (x, y) = (i16::from(self.vehicle.0), i16::from(self.vehicle.1));
        for (i, s) in (0u8..).zip(out.iter_mut()) {
            let (dx, dy) = DIRECTIONS[usize::from(sonar_direction(self.heading, i))];
            let (dx, dy) = (i16::from(dx), i16::from(dy));
            // The ray leaves the grid after at most `size` steps, so this ends with k ≤ 33.
            let mut k: i16 = 1;
            while self.is_clear(x + k * dx, y + k * dy) {
                k += 1;
            }
            *s = 1.0 / f32::from(k);
        }
        out
    }

    /// The valid actions as a bit set (bit `a` set when action `a` stays on the grid).
    pub fn valid_mask(&self) -> u8 {
        (0u8..)
            .take(ACTIONS)
            .filter(|&a| {
                self.neighbour(self.vehicle, turn(self.heading, a))
                    .is_some()
            })
            .fold(0, |mask, a| mask | (1 << a))
    }

    /// The relative bearing `b_rel = (b_abs − h + 8) mod 8` of the target (§7.3); 0 when the
    /// vehicle is on the target.
    pub fn relative_bearing(&self) -> u8 {
        match absolute_bearing(self.vehicle, self.target) {
            Some(b) => relative_bearing(b, self.heading),
            None => 0,
        }
    }

    /// The reward the current position earns under the scheme (§7.5): 1 on the target, 0 on
    /// a mine, otherwise the utility `1/(1 + rd)` (immediate) or 0 (delayed).
    ///
    /// Right after a step it equals that step's reward. Right after a reset it is the value
    /// R-FALCON uses as `r_{t−1}` at the first step.
    pub fn current_reward(&self) -> f32 {
        if self.vehicle == self.target {
            1.0
        } else if self.is_mine(self.vehicle.0, self.vehicle.1) {
            0.0
        } else {
            match self.config.reward {
                RewardScheme::Immediate => utility(chebyshev(self.vehicle, self.target)),
                RewardScheme::Delayed => 0.0,
            }
        }
    }

    /// The shortest distance `sd = Chebyshev(start, target)` of this trial, fixed at reset and
    /// ignoring mines (§7.5). Always ≥ 1.
    pub fn shortest_distance(&self) -> u16 {
        self.shortest
    }

    /// Moves made in this trial.
    pub fn steps(&self) -> u16 {
        self.steps
    }

    /// How the trial ended, or `None` while it runs.
    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }

    /// Whether the trial has ended (further steps return [`StepError::EpisodeOver`]).
    pub fn is_done(&self) -> bool {
        self.outcome.is_some()
    }

    /// The vehicle's cell `(x, y)`.
    pub fn vehicle(&self) -> (u8, u8) {
        self.vehicle
    }

    /// The vehicle's heading `h ∈ 0..8`, clockwise from north.
    pub fn heading(&self) -> u8 {
        self.heading
    }

    /// The target's cell `(x, y)`.
    pub fn target(&self) -> (u8, u8) {
        self.target
    }

    /// Whether `(x, y)` holds a mine; `false` off the grid.
    pub fn is_mine(&self, x: u8, y: u8) -> bool {
        x < self.config.size
            && y < self.config.size
            && self.mines[usize::from(y)] & (1u32 << x) != 0
    }

    /// The mined cells, row by row (increasing `y`, then `x`).
    pub fn mines(&self) -> impl Iterator<Item = (u8, u8)> + '_ {
        let size = self.config.size;
        (0..size)
            .flat_map(move |y| (0..size).map(move |x| (x, y)))
            .filter(|&(x, y)| self.is_mine(x, y))
    }

    /// The (validated) configuration.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// An environment with nothing placed yet; callers place and `settle`.
    fn empty(config: Config, rng: Pcg32) -> Self {
        Self {
            config,
            rng,
            vehicle: (0, 0),
            heading: 0,
            target: (0, 0),
            mines: [0; MAX_SIZE as usize],
            steps: 0,
            shortest: 0,
            outcome: None,
        }
    }

    /// Draws a uniformly random cell: index `below(size²)`, `x = i mod size`, `y = i / size`.
    fn draw_cell(&mut self) -> (u8, u8) {
        let size = u32::from(self.config.size);
        let index = ((u64::from(self.rng.next_u32()) * u64::from(size * size)) >> 32) as u32;
        ((index % size) as u8, (index / size) as u8)
    }

    fn set_mine(&mut self, (x, y): (u8, u8)) {
        if x < self.config.size && y < self.config.size {
            self.mines[usize::from(y)] |= 1u32 << x;
        }
    }

    /// The cell one step from `from` along heading `h`, if it is on the grid.
    fn neighbour(&self, from: (u8, u8), heading: u8) -> Option<(u8, u8)> {
        let (dx, dy) = DIRECTIONS[usize::from(heading % 8)];
        let x = from.0.checked_add_signed(dx)?;
        let y = from.1.checked_add_signed(dy)?;
        (x < self.config.size && y < self.config.size).then_some((x, y))
    }

    /// On the grid and free of mines.
    fn is_clear(&self, x: i16, y: i16) -> bool {
        let size = i16::from(self.config.size);
        (0..size).contains(&x) && (0..size).contains(&y) && !self.is_mine(x as u8, y as u8)
    }

    /// §6.6 step 1: with no valid action, turn by 4 (180°). One turn always suffices on a
    /// grid of side ≥ 2.
    fn settle(&mut self) {
        if self.valid_mask() == 0 {
            self.heading = (self.heading + 4) % 8;
        }
        debug_assert!(self.valid_mask() != 0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::minefield::BEARINGS;
    use std::string::ToString;
    use std::vec::Vec;

    /// Vehicle, target, heading and mines (row by row).
    type Placement = ((u8, u8), (u8, u8), u8, Vec<(u8, u8)>);

    const NO_MINES: Config = Config {
        size: 16,
        mines: 0,
        max_steps: 30,
        reward: RewardScheme::Delayed,
    };

    fn env(config: Config, vehicle: (u8, u8), heading: u8, target: (u8, u8)) -> Minefield {
        Minefield::with_layout(
            config,
            &Layout {
                vehicle,
                heading,
                target,
                mines: &[],
            },
        )
        .unwrap()
    }

    fn with_mines(
        vehicle: (u8, u8),
        heading: u8,
        target: (u8, u8),
        mines: &[(u8, u8)],
        reward: RewardScheme,
    ) -> Minefield {
        let config = Config {
            mines: mines.len() as u16,
            reward,
            ..NO_MINES
        };
        Minefield::with_layout(
            config,
            &Layout {
                vehicle,
                heading,
                target,
                mines,
            },
        )
        .unwrap()
    }

    fn layout_of(env: &Minefield) -> Placement {
        (
            env.vehicle(),
            env.target(),
            env.heading(),
            env.mines().collect(),
        )
    }

    // ---- sensing (§7.3) ----

    #[test]
    fn spec_worked_sonar_example() {
        // At (3, 0) facing north on an empty 16 × 16 field:
        // left = W: (2,0), (1,0), (0,0) free, (-1,0) off at k = 4 → 1/4;
        // front-left = NW, front = N, front-right = NE: (x, -1) off at k = 1 → 1;
        // right = E: (4..=15, 0) free, (16, 0) off at k = 13 → 1/13.
        let e = env(NO_MINES, (3, 0), 0, (3, 9));
        let want = [1.0 / 4.0, 1.0, 1.0, 1.0, 1.0 / 13.0];
        assert_eq!(e.sonar(), want);
        let obs = e.observation();
        assert_eq!(obs.sonar(), want);
        for (i, &s) in want.iter().enumerate() {
            assert_eq!(obs.state[i], s);
            assert_eq!(obs.state[SONARS + i], 1.0 - s);
        }
        // Target due south while facing north: relative bearing 4 (behind).
        assert_eq!(obs.relative_bearing(), Some(4));
        assert_eq!(obs.state[10 + 4], 1.0);
    }

    #[test]
    fn sonar_sees_mines_and_counts_diagonal_steps() {
        // At (5, 5) facing north (rays W, NW, N, NE, E).
        let mines = [(4, 5), (3, 3), (5, 1), (12, 5)];
        let e = with_mines((5, 5), 0, (15, 15), &mines, RewardScheme::Delayed);
        // W: adjacent mine → 1. NW: mine two diagonal steps away → 1/2.
        // N: mine at (5,1), k = 4 → 1/4. NE: (6,4) .. (10,0) free, (11,-1) off at k = 6 → 1/6.
        // E: mine at (12, 5), k = 7 → 1/7.
        assert_eq!(e.sonar(), [1.0, 0.5, 0.25, 1.0 / 6.0, 1.0 / 7.0]);
    }

    #[test]
    fn sonar_ignores_the_target_and_turns_with_the_heading() {
        // Facing east at (2, 5): rays N, NE, E, SE, S; the target right ahead is no obstacle.
        let e = env(NO_MINES, (2, 5), 2, (3, 5));
        // N: (2,4)..(2,0), off at k = 6. NE: (3,4)..(7,0), off at k = 6.
        // E: (3..=15, 5), off at k = 14. SE: (3,6)..(12,15), off at k = 11. S: off at k = 11.
        assert_eq!(
            e.sonar(),
            [1.0 / 6.0, 1.0 / 6.0, 1.0 / 14.0, 1.0 / 11.0, 1.0 / 11.0]
        );
        // Diagonal to the edge from a non-diagonal cell: at (2, 5) facing north the NW ray
        // passes (1,4), (0,3) and leaves at k = 3.
        let e = env(NO_MINES, (2, 5), 0, (3, 5));
        assert_eq!(e.sonar()[1], 1.0 / 3.0);
    }

    #[test]
    fn state_layout_and_relative_bearing() {
        // Facing east (2), target due north (absolute 0): b_rel = (0 − 2 + 8) mod 8 = 6.
        let e = env(NO_MINES, (5, 5), 2, (5, 0));
        let obs = e.observation();
        assert_eq!(e.relative_bearing(), 6);
        let bearing = &obs.state[10..];
        assert_eq!(bearing.len(), BEARINGS);
        for (i, &v) in bearing.iter().enumerate() {
            assert_eq!(v, if i == 6 { 1.0 } else { 0.0 });
        }
        // Facing NW (7), target NE (absolute 1): b_rel = 2 (on the right).
        let e = env(NO_MINES, (5, 5), 7, (9, 1));
        assert_eq!(e.observation().relative_bearing(), Some(2));
        // Every relative bearing for a fixed target, over all headings.
        for h in 0..8u8 {
            let e = env(NO_MINES, (5, 5), h, (9, 1)); // absolute bearing 1
            assert_eq!(e.relative_bearing(), (1 + 8 - h) % 8);
        }
    }

    #[test]
    fn observations_sum_to_six_and_stay_in_unit_range() {
        // |S| = 5 (sonar + complements) + 1 (one-hot bearing), §1.
        let mut e = Minefield::new(Config::default(), 11).unwrap();
        let mut rng = Pcg32::seed_from_u64(5);
        for _ in 0..300 {
            let mut obs = e.reset(None);
            loop {
                let sum: f32 = obs.state.iter().sum();
                assert!((sum - 6.0).abs() < 1e-5, "sum {sum}");
                assert!(obs.state.iter().all(|v| (0.0..=1.0).contains(v)));
                assert!(obs.sonar().iter().all(|&s| s > 0.0));
                assert_ne!(obs.valid, 0);
                assert!(obs.relative_bearing().is_some());
                let valid: Vec<usize> = obs.valid_actions().collect();
                let pick = valid[(rng.next_u32() as usize) % valid.len()];
                let step = e.step(pick).unwrap();
                obs = step.observation;
                if step.terminated || step.truncated {
                    let sum: f32 = obs.state.iter().sum();
                    assert!((sum - 6.0).abs() < 1e-5);
                    assert!(e.steps() <= 30);
                    break;
                }
            }
        }
    }

    // ---- actions (§7.4) ----

    #[test]
    fn actions_turn_then_move() {
        // From (5, 5) facing north: h ← (0 + a − 2) mod 8, then one cell along D[h].
        let expected = [
            (6, (4, 5)),
            (7, (4, 4)),
            (0, (5, 4)),
            (1, (6, 4)),
            (2, (6, 5)),
        ];
        for (a, (h, pos)) in expected.into_iter().enumerate() {
            let mut e = env(NO_MINES, (5, 5), 0, (15, 15));
            let step = e.step(a).unwrap();
            assert_eq!((e.heading(), e.vehicle()), (h, pos), "action {a}");
            assert_eq!(e.steps(), 1);
            assert_eq!(step.outcome, None);
            assert!(!step.terminated && !step.truncated);
        }
        // Wrapping: facing NE (1), "left" turns to NW (7).
        let mut e = env(NO_MINES, (5, 5), 1, (15, 15));
        e.step(0).unwrap();
        assert_eq!((e.heading(), e.vehicle()), (7, (4, 4)));
        // Facing NW (7), "right" turns to NE (1).
        let mut e = env(NO_MINES, (5, 5), 7, (15, 15));
        e.step(4).unwrap();
        assert_eq!((e.heading(), e.vehicle()), (1, (6, 4)));
    }

    #[test]
    fn validity_at_edges_and_corners() {
        // Interior: all five.
        assert_eq!(env(NO_MINES, (5, 5), 3, (0, 0)).valid_mask(), 0b11111);
        // Top edge facing north: only left (W) and right (E).
        assert_eq!(env(NO_MINES, (3, 0), 0, (3, 9)).valid_mask(), 0b10001);
        // Top edge facing east: N and NE leave the grid, E, SE, S stay.
        assert_eq!(env(NO_MINES, (3, 0), 2, (3, 9)).valid_mask(), 0b11100);
        // Corner (0, 0) facing north: only right (E).
        assert_eq!(env(NO_MINES, (0, 0), 0, (3, 9)).valid_mask(), 0b10000);
        // Corner (0, 0) facing SE: NE and SW leave, E, SE, S stay.
        assert_eq!(env(NO_MINES, (0, 0), 3, (3, 9)).valid_mask(), 0b01110);
        // Corner (15, 15) facing south: only right (W).
        assert_eq!(env(NO_MINES, (15, 15), 4, (3, 9)).valid_mask(), 0b10000);
        // Corner (15, 0) facing east: only right (S).
        assert_eq!(env(NO_MINES, (15, 0), 2, (3, 9)).valid_mask(), 0b10000);
        // Corner (0, 15) facing west: only right (N).
        assert_eq!(env(NO_MINES, (0, 15), 6, (3, 9)).valid_mask(), 0b10000);
        // The observation carries the same mask and a mine does not make a move invalid.
        let e = with_mines((5, 5), 0, (9, 9), &[(5, 4)], RewardScheme::Delayed);
        let obs = e.observation();
        assert_eq!(obs.valid, 0b11111);
        assert!(obs.is_valid(2) && !obs.is_valid(5) && !obs.is_valid(usize::MAX));
        assert_eq!(obs.valid_actions().count(), 5);
    }

    #[test]
    fn invalid_actions_are_refused_and_change_nothing() {
        let mut e = env(NO_MINES, (3, 0), 0, (3, 9));
        let before = e.clone();
        for a in [1, 2, 3, 5, 6, 255, 256, usize::MAX] {
            assert_eq!(e.step(a), Err(StepError::InvalidAction), "action {a}");
            assert_eq!(e, before);
        }
        // A valid one still works afterwards.
        e.step(0).unwrap();
        assert_eq!(e.vehicle(), (2, 0));
    }

    #[test]
    fn empty_valid_set_turns_by_180_degrees_without_a_step() {
        // Each corner, facing diagonally out: no action stays on the grid, so h ← h + 4.
        for (corner, out) in [((0, 0), 7), ((15, 0), 1), ((15, 15), 3), ((0, 15), 5)] {
            let e = env(NO_MINES, corner, out, (7, 7));
            assert_eq!(e.heading(), (out + 4) % 8, "corner {corner:?}");
            assert_eq!(e.steps(), 0);
            // Facing diagonally in: diagonal-left, straight and diagonal-right reach the three
            // inside neighbours.
            assert_eq!(e.valid_mask(), 0b01110);
        }
        // Arriving in a corner facing out: (1, 1) facing NW, straight to (0, 0).
        let mut e = env(NO_MINES, (1, 1), 7, (9, 9));
        let step = e.step(2).unwrap();
        assert_eq!(e.vehicle(), (0, 0));
        assert_eq!(e.heading(), 3);
        assert_eq!(e.steps(), 1);
        assert_eq!(step.observation.valid, 0b01110);
        // The observation is sensed with the turned heading (rays NE, E, SE, S, SW).
        assert_eq!(
            step.observation.sonar(),
            [1.0, 1.0 / 16.0, 1.0 / 16.0, 1.0 / 16.0, 1.0]
        );
        // Target (9, 9) is SE (3) of (0, 0), dead ahead after the turn.
        assert_eq!(step.observation.relative_bearing(), Some(0));
        // A corner facing along an edge is not turned.
        let e = env(NO_MINES, (0, 0), 0, (9, 9));
        assert_eq!(e.heading(), 0);
    }

    // ---- end of trial and rewards (§7.5) ----

    #[test]
    fn immediate_rewards_are_utilities() {
        let config = Config {
            reward: RewardScheme::Immediate,
            ..NO_MINES
        };
        // From (5, 5) facing north to the target (5, 0): rd = 5, 4, 3, 2, 1, 0.
        let mut e = env(config, (5, 5), 0, (5, 0));
        assert_eq!(e.current_reward(), 1.0 / 6.0);
        for rd in (1..=4u16).rev() {
            let step = e.step(2).unwrap();
            assert_eq!(step.reward, 1.0 / (1.0 + rd as f32));
            assert_eq!(e.current_reward(), step.reward);
            assert_eq!(step.outcome, None);
        }
        let step = e.step(2).unwrap();
        assert_eq!(step.outcome, Some(Outcome::Target));
        assert_eq!(step.reward, 1.0);
        assert!(step.terminated && !step.truncated);
        assert_eq!(e.current_reward(), 1.0);
        // Moving away lowers the utility: Chebyshev, so a diagonal move counts as one.
        let mut e = env(config, (5, 5), 0, (9, 5)); // rd = 4
        let step = e.step(1).unwrap(); // NW to (4, 4): rd = 5
        assert_eq!(step.reward, 1.0 / 6.0);
        let step = e.step(4).unwrap(); // h = 1 (NE) to (5, 3): rd = 4
        assert_eq!(step.reward, 0.2);
    }

    #[test]
    fn delayed_rewards_are_zero_until_the_target() {
        let mut e = env(NO_MINES, (5, 5), 0, (5, 2));
        assert_eq!(e.current_reward(), 0.0);
        assert_eq!(e.step(2).unwrap().reward, 0.0);
        assert_eq!(e.step(2).unwrap().reward, 0.0);
        let step = e.step(2).unwrap();
        assert_eq!((step.reward, step.outcome), (1.0, Some(Outcome::Target)));
        assert_eq!(e.current_reward(), 1.0);
    }

    #[test]
    fn mine_hit_ends_the_trial_with_zero_reward() {
        for scheme in [RewardScheme::Immediate, RewardScheme::Delayed] {
            let mut e = with_mines((5, 5), 0, (5, 0), &[(5, 4)], scheme);
            assert!(e.observation().is_valid(2));
            let step = e.step(2).unwrap();
            assert_eq!(step.outcome, Some(Outcome::Mine));
            assert_eq!(step.reward, 0.0);
            assert!(step.terminated && !step.truncated);
            assert_eq!(e.vehicle(), (5, 4));
            assert!(e.is_mine(5, 4));
            assert_eq!(e.current_reward(), 0.0);
            assert_eq!(e.outcome(), Some(Outcome::Mine));
            let before = e.clone();
            assert_eq!(e.step(0), Err(StepError::EpisodeOver));
            assert_eq!(e.step(9), Err(StepError::EpisodeOver));
            assert_eq!(e, before);
        }
    }

    #[test]
    fn timeout_versus_success_on_the_last_step() {
        for scheme in [RewardScheme::Immediate, RewardScheme::Delayed] {
            let config = Config {
                max_steps: 3,
                reward: scheme,
                ..NO_MINES
            };
            // Target exactly 3 moves away: the 3rd move is a success, not a timeout.
            let mut e = env(config, (5, 5), 0, (5, 2));
            e.step(2).unwrap();
            e.step(2).unwrap();
            let step = e.step(2).unwrap();
            assert_eq!(step.outcome, Some(Outcome::Target));
            assert_eq!(step.reward, 1.0);
            assert!(step.terminated && !step.truncated);
            assert_eq!(e.steps(), 3);

            // Target 4 moves away: the 3rd move times out at (5, 2), rd = 1.
            let mut e = env(config, (5, 5), 0, (5, 1));
            for _ in 0..2 {
                let step = e.step(2).unwrap();
                assert!(!step.terminated && !step.truncated);
            }
            let step = e.step(2).unwrap();
            assert_eq!(step.outcome, Some(Outcome::Timeout));
            assert!(step.truncated && !step.terminated);
            let want = match scheme {
                RewardScheme::Immediate => 0.5, // 1 / (1 + 1)
                RewardScheme::Delayed => 0.0,
            };
            assert_eq!(step.reward, want);
            assert_eq!(e.current_reward(), want);
            let before = e.clone();
            assert_eq!(e.step(2), Err(StepError::EpisodeOver));
            assert_eq!(e, before);
        }
    }

    #[test]
    fn paper_setting_times_out_after_thirty_moves() {
        // Circle a 2 × 2 square with "right" forever: (8,8) → (9,8) → (9,9) → (8,9) → (8,8).
        let mut e = env(NO_MINES, (8, 8), 0, (0, 0));
        for n in 1..=29u16 {
            let step = e.step(4).unwrap();
            assert_eq!(step.outcome, None, "move {n}");
            assert_eq!(e.steps(), n);
        }
        let step = e.step(4).unwrap();
        assert_eq!(step.outcome, Some(Outcome::Timeout));
        assert_eq!(e.steps(), 30);
        // 30 = 7 × 4 + 2 moves around the square: at (9, 9).
        assert_eq!(e.vehicle(), (9, 9));
        assert_eq!(e.step(4), Err(StepError::EpisodeOver));
        // Reset starts over.
        let obs = e.reset(Some(1));
        assert_eq!((e.steps(), e.outcome()), (0, None));
        assert_eq!(obs, e.observation());
        assert!(e.step(obs.valid_actions().next().unwrap()).is_ok());
    }

    #[test]
    fn shortest_distance_is_fixed_at_reset() {
        let mut e = env(NO_MINES, (5, 5), 0, (8, 1)); // max(3, 4) = 4
        assert_eq!(e.shortest_distance(), 4);
        e.step(4).unwrap();
        e.step(4).unwrap();
        assert_eq!(e.shortest_distance(), 4);
        let mut e = Minefield::new(Config::default(), 77).unwrap();
        for _ in 0..200 {
            e.reset(None);
            let sd = chebyshev(e.vehicle(), e.target());
            assert!(sd >= 1);
            assert_eq!(e.shortest_distance(), sd);
        }
    }

    // ---- placement (§7.1, §7.2) ----

    /// An independent re-statement of the documented placement algorithm, with the initial
    /// heading snapped by the §7.2 table.
    fn reference_placement(config: Config, rng: &mut Pcg32) -> Placement {
        let size = config.size as u64;
        let mut draw = || {
            let i = (rng.next_u32() as u64 * size * size) >> 32;
            ((i % size) as u8, (i / size) as u8)
        };
        let vehicle = draw();
        let mut target = draw();
        while target == vehicle {
            target = draw();
        }
        let mut mines: Vec<(u8, u8)> = Vec::new();
        while mines.len() < config.mines as usize {
            let c = draw();
            if c != vehicle && c != target && !mines.contains(&c) {
                mines.push(c);
            }
        }
        mines.sort_by_key(|&(x, y)| (y, x));
        let snapped = [0, 0, 2, 4, 4, 4, 6, 0];
        let heading = snapped[usize::from(absolute_bearing(vehicle, target).unwrap())];
        (vehicle, target, heading, mines)
    }

    #[test]
    fn placement_follows_the_documented_algorithm() {
        for config in [
            Config::default(),
            Config {
                size: 5,
                mines: 23,
                ..Config::default()
            },
            Config {
                size: 32,
                mines: 100,
                ..Config::default()
            },
        ] {
            let mut e = Minefield::new(config, 2024).unwrap();
            let mut rng = Pcg32::seed_from_u64(2024);
            for trial in 0..50 {
                if trial > 0 {
                    e.reset(None);
                }
                assert_eq!(layout_of(&e), reference_placement(config, &mut rng));
            }
        }
    }

    #[test]
    fn placement_invariants_over_many_seeds() {
        let configs = [
            Config::default(),
            Config {
                size: 2,
                mines: 2,
                ..Config::default()
            },
            Config {
                size: 3,
                mines: 0,
                ..Config::default()
            },
            Config {
                size: 32,
                mines: 1022,
                ..Config::default()
            },
        ];
        for config in configs {
            let seeds = if config.size == 32 { 5 } else { 300 };
            for seed in 0..seeds {
                let e = Minefield::new(config, seed).unwrap();
                let (v, t) = (e.vehicle(), e.target());
                let n = config.size;
                assert!(v.0 < n && v.1 < n && t.0 < n && t.1 < n);
                assert_ne!(v, t);
                let mines: Vec<_> = e.mines().collect();
                assert_eq!(mines.len(), config.mines as usize);
                assert!(!mines.contains(&v) && !mines.contains(&t));
                assert!(mines.iter().all(|&(x, y)| x < n && y < n));
                // The initial heading is a snapped compass axis and never needs the turn.
                assert!([0, 2, 4, 6].contains(&e.heading()));
                assert_eq!(e.heading(), snap_heading(absolute_bearing(v, t).unwrap()));
                assert_eq!(e.steps(), 0);
                assert!(!e.is_done());
            }
        }
    }

    #[test]
    fn reset_seeding_is_deterministic() {
        let config = Config::default();
        // Same seed, same stream of layouts over many resets.
        let mut a = Minefield::new(config, 42).unwrap();
        let mut b = Minefield::new(config, 42).unwrap();
        for _ in 0..200 {
            assert_eq!(layout_of(&a), layout_of(&b));
            assert_eq!(a.reset(None), b.reset(None));
        }
        // reset(Some(seed)) restarts the stream: same as a fresh `new(config, seed)`.
        let fresh = Minefield::new(config, 42).unwrap();
        a.reset(Some(42));
        assert_eq!(a, fresh);
        // Different seeds give different layouts.
        let mut c = Minefield::new(config, 43).unwrap();
        let mut d = Minefield::new(config, 42).unwrap();
        let mut differ = 0;
        for _ in 0..20 {
            if layout_of(&c) != layout_of(&d) {
                differ += 1;
            }
            c.reset(None);
            d.reset(None);
        }
        assert!(differ >= 19, "only {differ} of 20 differ");
        // Resets with None produce different trials within one stream.
        let mut e = Minefield::new(config, 1).unwrap();
        let first = layout_of(&e);
        e.reset(None);
        assert_ne!(layout_of(&e), first);
    }

    // ---- construction ----

    #[test]
    fn new_rejects_bad_configs() {
        let bad = Config {
            size: 1,
            ..Config::default()
        };
        assert_eq!(Minefield::new(bad, 0), Err(ConfigError::SizeOutOfRange));
        let bad = Config {
            max_steps: 0,
            ..Config::default()
        };
        assert_eq!(Minefield::new(bad, 0), Err(ConfigError::ZeroMaxSteps));
        assert_eq!(
            Minefield::with_layout(
                bad,
                &Layout {
                    vehicle: (0, 0),
                    heading: 0,
                    target: (1, 1),
                    mines: &[]
                }
            ),
            Err(ConfigError::ZeroMaxSteps)
        );
    }

    #[test]
    fn with_layout_rejects_bad_layouts() {
        let config = Config {
            mines: 2,
            ..Config::default()
        };
        let good = Layout {
            vehicle: (1, 1),
            heading: 2,
            target: (9, 9),
            mines: &[(3, 3), (4, 4)],
        };
        let e = Minefield::with_layout(config, &good).unwrap();
        assert_eq!(
            layout_of(&e),
            ((1, 1), (9, 9), 2, std::vec![(3, 3), (4, 4)])
        );
        assert_eq!(
            (e.steps(), e.outcome(), e.shortest_distance()),
            (0, None, 8)
        );
        let cases = [
            (
                Layout { heading: 8, ..good },
                ConfigError::HeadingOutOfRange,
            ),
            (
                Layout {
                    vehicle: (16, 0),
                    ..good
                },
                ConfigError::VehicleOutOfGrid,
            ),
            (
                Layout {
                    target: (0, 16),
                    ..good
                },
                ConfigError::TargetOutOfGrid,
            ),
            (
                Layout {
                    target: (1, 1),
                    ..good
                },
                ConfigError::TargetOnVehicle,
            ),
            (
                Layout {
                    mines: &[(3, 3)],
                    ..good
                },
                ConfigError::MineCountMismatch,
            ),
            (
                Layout {
                    mines: &[(3, 3), (4, 4), (5, 5)],
                    ..good
                },
                ConfigError::MineCountMismatch,
            ),
            (
                Layout {
                    mines: &[(3, 3), (16, 4)],
                    ..good
                },
                ConfigError::MineOutOfGrid { index: 1 },
            ),
            (
                Layout {
                    mines: &[(1, 1), (4, 4)],
                    ..good
                },
                ConfigError::MineOnVehicleOrTarget { index: 0 },
            ),
            (
                Layout {
                    mines: &[(3, 3), (9, 9)],
                    ..good
                },
                ConfigError::MineOnVehicleOrTarget { index: 1 },
            ),
            (
                Layout {
                    mines: &[(3, 3), (3, 3)],
                    ..good
                },
                ConfigError::DuplicateMine { index: 1 },
            ),
        ];
        for (layout, err) in cases {
            assert_eq!(
                Minefield::with_layout(config, &layout),
                Err(err),
                "{layout:?}"
            );
        }
        // A layout environment continues with the documented stream.
        let mut e = Minefield::with_layout(config, &good).unwrap();
        e.reset(None);
        let mut want = Minefield::new(config, LAYOUT_SEED).unwrap();
        assert_eq!(layout_of(&e), layout_of(&want));
        assert_eq!(e.reset(None), want.reset(None));
    }

    #[test]
    fn state_is_small() {
        // Documented RAM budget: the bitset, the Pcg32 and a few bytes of counters.
        assert!(core::mem::size_of::<Minefield>() <= 160);
        assert!(core::mem::size_of::<Step>() <= 84);
    }

    #[test]
    fn step_errors_display_something() {
        for e in [StepError::InvalidAction, StepError::EpisodeOver] {
            assert!(!e.to_string().is_empty());
            let _: &dyn core::error::Error = &e;
        }
    }

    #[test]
    fn random_play_never_fails_on_tiny_and_crowded_fields() {
        let configs = [
            Config {
                size: 2,
                mines: 0,
                max_steps: 50,
                reward: RewardScheme::Immediate,
            },
            Config {
                size: 3,
                mines: 7,
                max_steps: 5,
                reward: RewardScheme::Delayed,
            },
            Config {
                size: 32,
                mines: 300,
                max_steps: 1000,
                reward: RewardScheme::Immediate,
            },
        ];
        let mut rng = Pcg32::seed_from_u64(9);
        for config in configs {
            let mut e = Minefield::new(config, 3).unwrap();
            for _ in 0..200 {
                let mut obs = e.reset(None);
                loop {
                    assert_ne!(obs.valid, 0);
                    let valid: Vec<usize> = obs.valid_actions().collect();
                    let step = e
                        .step(valid[rng.next_u32() as usize % valid.len()])
                        .unwrap();
                    assert!(step.reward >= 0.0 && step.reward <= 1.0);
                    assert!(!(step.terminated && step.truncated));
                    assert_eq!(step.outcome.is_some(), step.terminated || step.truncated);
                    assert_eq!(e.is_done(), step.outcome.is_some());
                    if step.outcome.is_some() {
                        assert!(e.steps() <= config.max_steps);
                        break;
                    }
                    obs = step.observation;
                }
            }
        }
    }
}
