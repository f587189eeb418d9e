//! Configuration of the task, hand-made layouts and their errors.

use core::fmt;

use super::MAX_SIZE;

/// How rewards are given (§7.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum RewardScheme {
    /// Immediate evaluative feedback: 1 on the target, 0 on a mine, otherwise the utility
    /// `1/(1 + rd)` of the new position, Eq. (19), including on the timeout step.
    Immediate,
    /// Delayed evaluative feedback: 1 on the target and 0 on every other step (mine, timeout and
    /// ordinary moves). This is the default, the harder setting of the paper.
    #[default]
    Delayed,
}

/// Task parameters. Check them with [`Config::validate`]; [`super::Minefield::new`] and
/// [`super::Minefield::with_layout`] do so.
///
/// [`Config::default`] is the paper's setting ([`Config::PAPER`]): a 16 × 16 field, 10 mines,
/// 30 moves, delayed reward (§7.1, §7.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Config {
    /// Side of the square grid, in cells: `2..=`[`MAX_SIZE`].
    pub size: u8,
    /// Number of mines: at most `size² − 2` (the vehicle and the target need a cell each).
    pub mines: u16,
    /// Number of moves after which a trial times out: at least 1.
    pub max_steps: u16,
    /// Reward scheme.
    pub reward: RewardScheme,
}

impl Config {
    /// The paper's setting: 16 × 16, 10 mines, 30 moves, delayed reward.
    pub const PAPER: Config = Config {
        size: 16,
        mines: 10,
        max_steps: 30,
        reward: RewardScheme::Delayed,
    };

    /// Checks the parameters: `size ∈ 2..=MAX_SIZE`, `mines ≤ size² − 2`, `max_steps ≥ 1`.
    ///
    /// ```
    /// use falcon_tasks::minefield::{Config, ConfigError};
    /// assert_eq!(Config::default().validate(), Ok(()));
    /// let crowded = Config { size: 4, mines: 15, ..Config::default() };
    /// assert_eq!(crowded.validate(), Err(ConfigError::TooManyMines { mines: 15, size: 4 }));
    /// ```
    pub const fn validate(&self) -> Result<(), ConfigError> {
        if self.size < 2 || self.size > MAX_SIZE {
            return Err(ConfigError::SizeOutOfRange);
        }
        if self.mines as u32 > self.cells() - 2 {
            return Err(ConfigError::TooManyMines {
                mines: self.mines,
                size: self.size,
            });
        }
        if self.max_steps == 0 {
            return Err(ConfigError::ZeroMaxSteps);
        }
        Ok(())
    }

    /// Number of cells, `size²`.
    pub const fn cells(&self) -> u32 {
        self.size as u32 * self.size as u32
    }
}

impl Default for Config {
    fn default() -> Self {
        Self::PAPER
    }
}

/// A hand-made placement for [`super::Minefield::with_layout`]: scripted episodes and tests.
///
/// Cells are `(x, y)` with `y` growing downward; `heading` is `0..8`, clockwise from north.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Layout<'a> {
    /// The vehicle's cell.
    pub vehicle: (u8, u8),
    /// The vehicle's heading, `0..8`. It is used as given (not snapped), except that a heading
    /// with no valid action is turned by 180° as after any move.
    pub heading: u8,
    /// The target's cell; not the vehicle's.
    pub target: (u8, u8),
    /// The mines: exactly `config.mines` distinct cells, none on the vehicle or the target.
    pub mines: &'a [(u8, u8)],
}

/// A [`Config`] or [`Layout`] that cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ConfigError {
    /// `size` is not in `2..=`[`MAX_SIZE`].
    SizeOutOfRange,
    /// `mines` is larger than `size² − 2`.
    TooManyMines {
        /// The mines asked for.
        mines: u16,
        /// The side of the field.
        size: u8,
    },
    /// `max_steps` is 0.
    ZeroMaxSteps,
    /// The layout's heading is not in `0..8`.
    HeadingOutOfRange,
    /// The layout's vehicle is off the grid.
    VehicleOutOfGrid,
    /// The layout's target is off the grid.
    TargetOutOfGrid,
    /// The layout puts the target on the vehicle.
    TargetOnVehicle,
    /// The layout's number of mines differs from `config.mines`.
    MineCountMismatch,
    /// A mine of the layout is off the grid.
    MineOutOfGrid {
        /// Index of the mine in [`Layout::mines`].
        index: usize,
    },
    /// A mine of the layout is on the vehicle or the target.
    MineOnVehicleOrTarget {
        /// Index of the mine in [`Layout::mines`].
        index: usize,
    },
    /// A mine of the layout repeats an earlier one.
    DuplicateMine {
        /// Index of the repeated mine in [`Layout::mines`].
        index: usize,
    },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::SizeOutOfRange => write!(f, "grid size must be in 2..={MAX_SIZE}"),
            Self::TooManyMines { mines, size } => write!(
                f,
                "too many mines: {mines} do not fit on a {size} x {size} field, at most {} do \
                 (every cell but the vehicle's and the target's)",
                u32::from(*size) * u32::from(*size) - 2
            ),
            Self::ZeroMaxSteps => write!(f, "max_steps must be at least 1"),
            Self::HeadingOutOfRange => write!(f, "layout heading must be in 0..8"),
            Self::VehicleOutOfGrid => write!(f, "layout vehicle is off the grid"),
            Self::TargetOutOfGrid => write!(f, "layout target is off the grid"),
            Self::TargetOnVehicle => write!(f, "layout target is on the vehicle"),
            Self::MineCountMismatch => {
                write!(f, "layout mine count differs from config.mines")
            }
            Self::MineOutOfGrid { index } => write!(f, "layout mine {index} is off the grid"),
            Self::MineOnVehicleOrTarget { index } => {
                write!(f, "layout mine {index} is on the vehicle or the target")
            }
            Self::DuplicateMine { index } => {
                write!(f, "layout mine {index} repeats an earlier mine")
            }
        }
    }
}

impl core::error::Error for ConfigError {}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    #[test]
    fn default_is_the_paper_setting() {
        let c = Config::default();
        assert_eq!(
            (c.size, c.mines, c.max_steps, c.reward),
            (16, 10, 30, RewardScheme::Delayed)
        );
        assert_eq!(c, Config::PAPER);
        assert_eq!(c.validate(), Ok(()));
        assert_eq!(c.cells(), 256);
    }

    #[test]
    fn validate_checks_the_bounds() {
        let with = |size, mines, max_steps| Config {
            size,
            mines,
            max_steps,
            reward: RewardScheme::Immediate,
        };
        assert_eq!(with(0, 0, 1).validate(), Err(ConfigError::SizeOutOfRange));
        assert_eq!(with(1, 0, 1).validate(), Err(ConfigError::SizeOutOfRange));
        assert_eq!(with(2, 0, 1).validate(), Ok(()));
        assert_eq!(with(32, 0, 1).validate(), Ok(()));
        assert_eq!(with(33, 0, 1).validate(), Err(ConfigError::SizeOutOfRange));
        assert_eq!(with(255, 0, 1).validate(), Err(ConfigError::SizeOutOfRange));
        // size² − 2 mines fit, one more does not.
        assert_eq!(with(2, 2, 1).validate(), Ok(()));
        assert_eq!(
            with(2, 3, 1).validate(),
            Err(ConfigError::TooManyMines { mines: 3, size: 2 })
        );
        assert_eq!(with(32, 1022, 1).validate(), Ok(()));
        assert_eq!(
            with(32, 1023, 1).validate(),
            Err(ConfigError::TooManyMines {
                mines: 1023,
                size: 32
            })
        );
        assert_eq!(
            with(32, u16::MAX, 1).validate(),
            Err(ConfigError::TooManyMines {
                mines: u16::MAX,
                size: 32
            })
        );
        assert_eq!(with(16, 10, 0).validate(), Err(ConfigError::ZeroMaxSteps));
        // The message says how many fit.
        let text = with(16, 1000, 1).validate().unwrap_err().to_string();
        assert!(
            text.contains("1000 do not fit on a 16 x 16 field, at most 254"),
            "{text}"
        );
    }

    #[test]
    fn errors_display_something() {
        let all = [
            ConfigError::SizeOutOfRange,
            ConfigError::TooManyMines { mines: 3, size: 2 },
            ConfigError::ZeroMaxSteps,
            ConfigError::HeadingOutOfRange,
            ConfigError::VehicleOutOfGrid,
            ConfigError::TargetOutOfGrid,
            ConfigError::TargetOnVehicle,
            ConfigError::MineCountMismatch,
            ConfigError::MineOutOfGrid { index: 3 },
            ConfigError::MineOnVehicleOrTarget { index: 3 },
            ConfigError::DuplicateMine { index: 3 },
        ];
        for e in all {
            let s = e.to_string();
            assert!(!s.is_empty());
            let _: &dyn core::error::Error = &e;
        }
        assert!(
            ConfigError::DuplicateMine { index: 3 }
                .to_string()
                .contains('3')
        );
    }
}
