//! The minefield navigation task of Tan, Lu & Xiao (IEEE TNN 19(2), 2008), as `docs/algorithm.md`
//! §7 describes it: `no_std`, allocation-free and panic-free.
//!
//! # The task
//!
//! An autonomous **vehicle** (AV) moves on a square grid of `size × size` cells (16 × 16 in the
//! paper) that holds a number of **mines** (10 in the paper) and one **target**. In each *trial*
//! (an episode) the vehicle must reach the target within a fixed number of moves (30 in the paper)
//! without stepping on a mine. It does not see the grid; it senses only
//!
//! - five **sonar** readings over a 180° forward view, and
//! - the **bearing** of the target relative to its own **heading**.
//!
//! On every step it chooses one of five moves, which turn the heading and then advance one cell.
//! The trial ends when the vehicle reaches the target (success), hits a mine (failure) or uses up
//! its moves (timeout). This crate is the environment only; the learner (R-FALCON / TD-FALCON)
//! lives in `falcon-core`.
//!
//! The API is shaped like a Gymnasium environment: [`Minefield::reset`] starts a trial and
//! returns the first [`Observation`]; [`Minefield::step`] takes an action index and returns a
//! [`Step`] with the next observation, the reward and the `terminated` / `truncated` flags.
//!
//! ```
//! use falcon_tasks::minefield::{Config, Minefield};
//!
//! let mut env = Minefield::new(Config::default(), 7).unwrap();
//! let mut obs = env.observation();
//! loop {
//!     // A trivial policy: the first valid action.
//!     let action = obs.valid_actions().next().unwrap();
//!     let step = env.step(action).unwrap();
//!     if step.terminated || step.truncated {
//!         break;
//!     }
//!     obs = step.observation;
//! }
//! assert!(env.is_done());
//! let _first = env.reset(None); // the next trial continues the same random stream
//! ```
//!
//! # Field (§7.1)
//!
//! Cells are `(x, y)` with `0 ≤ x, y < size`; `y` grows downward, so "north" is `y − 1`. The side
//! is limited to [`MAX_SIZE`] so that the mine map is a fixed 32 × 32 bitset.
//!
//! At the start of each trial [`Minefield::reset`] places, in this order and using the
//! environment's own [`rand_pcg::Pcg32`]:
//!
//! 1. the vehicle on a uniformly random cell;
//! 2. the target on a uniformly random cell other than the vehicle's;
//! 3. `mines` mines, each on a uniformly random cell that is neither the vehicle, the target nor an
//!    earlier mine.
//!
//! Each draw is a cell index `i = y·size + x` taken as `below(size²)`, where
//! `below(n) = (next_u32() as u64 · n) >> 32` (the multiply-shift map, one `next_u32` per
//! draw), and a draw that hits an excluded cell is simply repeated (rejection sampling). The
//! sequence is therefore fully determined by the seed. There is no reachability check \[R\]: a
//! target walled in by mines is possible, as in the paper's simulator. Target and mines do not move
//! during a trial.
//!
//! # Geometry (§7.2)
//!
//! The heading `h ∈ 0..8` counts clockwise from north in 45° steps; its direction vectors are
//! [`DIRECTIONS`] = N, NE, E, SE, S, SW, W, NW. The **absolute bearing** of the target is chosen by
//! the signs of `(dx, dy) = target − vehicle` only (not by the angle), see [`absolute_bearing`].
//! At the start of a trial the heading is the absolute bearing snapped to a compass axis: bearings
//! 1 and 7 give 0 (north), 3 and 5 give 4 (south), and 0, 2, 4, 6 are kept ([`snap_heading`]).
//!
//! # State (§7.3)
//!
//! The 18-value state vector of an [`Observation`] is laid out as \[R\] does it:
//!
//! | index | value |
//! |---|---|
//! | `0..5` | sonar `s_1..s_5` for directions `h−2, h−1, h, h+1, h+2` (left, front-left, front, front-right, right) |
//! | `5..10` | their complements `1 − s_1 .. 1 − s_5` |
//! | `10..18` | one-hot relative bearing `e_{b_rel}`, `b_rel = (b_abs − h + 8) mod 8` (not complement coded) |
//!
//! A sonar reading is `s = 1/k` for the smallest `k ≥ 1` such that the cell `k` steps away along
//! the ray is off the grid or holds a mine; diagonal rays count diagonal steps. An adjacent mine, or
//! standing on the edge facing out, gives `s = 1`; the target is not an obstacle. The worked
//! example (at `(3, 0)` facing north on an empty 16 × 16 field, `s = (1/4, 1, 1, 1, 1/13)`) follows
//! from these rules and is a unit test.
//!
//! # Actions (§7.4)
//!
//! Action `a ∈ 0..5` ([`ACTIONS`]) is move left, diagonally left, straight, diagonally right,
//! right: first `h ← (h + a − 2) mod 8`, then the vehicle advances one cell along `D[h]`. Sonar
//! index `k` and action index `k` look the same way. An action is *valid* when the cell it leads
//! to is inside the grid ([`Observation::valid`], bit `a`); moving onto a mine is valid and ends
//! the trial.
//!
//! **Empty valid set (§6.6 step 1, \[R\]).** Arriving in a corner while facing diagonally out
//! (or being placed there by [`Minefield::with_layout`]) leaves no valid action. The environment
//! then turns the vehicle by 4 (180°) before it produces the observation; this consumes no step.
//! After one such turn the set is never empty (on a grid of side ≥ 2 a corner has three inside
//! neighbours, which the reversed forward fan always covers), so every observation this crate
//! hands out has at least one valid action. A random reset never needs it, because the initial
//! heading is a compass axis.
//!
//! # End of a trial and rewards (§7.5)
//!
//! After each move the outcome is checked in this order:
//!
//! 1. on the target → [`Outcome::Target`], `terminated = true`;
//! 2. on a mine → [`Outcome::Mine`], `terminated = true`;
//! 3. the move was move number `max_steps` → [`Outcome::Timeout`], `truncated = true`,
//!    `terminated = false`.
//!
//! Reaching the target on the last allowed move is therefore a success, not a timeout. After any
//! of the three, [`Minefield::step`] returns [`StepError::EpisodeOver`] until the next
//! [`Minefield::reset`].
//!
//! Distances are Chebyshev distances `rd = max(|dx|, |dy|)` ([`chebyshev`]), which match
//! 8-direction moves. The reward of a step depends on the [`RewardScheme`]:
//!
//! | step ends | [`RewardScheme::Immediate`] | [`RewardScheme::Delayed`] |
//! |---|---|---|
//! | on the target | 1 | 1 |
//! | on a mine | 0 | 0 |
//! | anywhere else, including the timeout step | utility `1/(1 + rd)`, Eq. (19) ([`utility`]) | 0 |
//!
//! \[R\]'s bug of forcing `r = 0` on move 30 even when it reaches the target is not reproduced.
//! [`Minefield::shortest_distance`] is `sd = Chebyshev(start, target)`, fixed at reset and
//! ignoring mines; a successful trial's normalized step is `steps / sd`.
//!
//! # Decisions where the paper is silent
//!
//! - **Bearing on the target.** The sign table of §7.2 has no row for `(dx, dy) = (0, 0)`. The
//!   vehicle only stands on the target after the final move, but the observation returned then
//!   still needs a bearing: it is relative bearing 0 ("straight ahead"), so the bearing part stays
//!   one-hot and `|S| = 6` (§1) holds for every observation. [`absolute_bearing`] itself
//!   returns `None` there.
//! - **The 180° turn applies to every observation**, including the one after a terminal or
//!   truncated step (the truncated one is bootstrapped from by TD learners, so it must have valid
//!   actions).
//! - **Invalid actions.** An index ≥ [`ACTIONS`] and an action that would leave the grid are both
//!   [`StepError::InvalidAction`]. [`StepError::EpisodeOver`] is checked first. A failed step
//!   changes nothing.
//! - **[`Minefield::current_reward`]** is the reward the current position would earn under the
//!   scheme (1 on the target, 0 on a mine, utility or 0 elsewhere): right after a step it equals
//!   that step's reward; at reset it is the `r_{t−1}` R-FALCON needs at the first step.
//! - **Layouts.** [`Minefield::with_layout`] places everything by hand and requires exactly
//!   `config.mines` distinct mines; a later `reset(None)` draws from
//!   `Pcg32::seed_from_u64(`[`LAYOUT_SEED`]`)`.
//! - **Seeding.** [`Minefield::new`]`(config, seed)` is `Pcg32::seed_from_u64(seed)` followed by
//!   `reset(None)`, so it gives the same first trial as `reset(Some(seed))`.
//!
//! # Source tags
//!
//! \[S\] the TNN08 paper text, \[R\] the authors' lab simulator (the paper's experiments ran on
//! it).

mod config;
mod field;
mod geometry;

pub use config::{Config, ConfigError, Layout, RewardScheme};
pub use field::{LAYOUT_SEED, Minefield, Observation, Outcome, Step, StepError};
pub use geometry::{
    DIRECTIONS, absolute_bearing, chebyshev, relative_bearing, snap_heading, utility,
};

/// Number of sonar readings (left, front-left, front, front-right, right), §7.3.
pub const SONARS: usize = 5;

/// Number of relative-bearing values, one-hot coded in the state (§7.3).
pub const BEARINGS: usize = 8;

/// Length of the state vector: 5 sonar readings, their 5 complements and the 8-value one-hot
/// relative bearing (§1, §7.3).
pub const STATE_DIM: usize = 2 * SONARS + BEARINGS;

/// Number of actions: left, diagonally left, straight, diagonally right, right (§7.4).
pub const ACTIONS: usize = 5;

/// Largest supported grid side. It bounds the mine map to a fixed 32 × 32 bitset.
pub const MAX_SIZE: u8 = 32;
