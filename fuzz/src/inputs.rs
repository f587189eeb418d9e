//! Input generators: `arbitrary` newtypes over the core's inputs (the core itself derives
//! nothing for fuzzing).
//!
//! Inputs are mostly valid, so that sequences get deep into learning (eviction, match tracking,
//! pruning), with a flaw now and then: one bad value (NaN, ±inf, below 0, above 1, raw bits),
//! a wrong length, an empty or unknown action set. Valid values favour exact ties (0, 1, 1/2,
//! 1/k, k/8), which is where rounding and tie-breaking bugs live.

use arbitrary::{Arbitrary, Result, Unstructured};
use falcon_core::{ActionSet, Channel, InputError, InputPolicy};

/// A valid activity in `[0, 1]`, often one that produces exact ties.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit(pub f32);

impl<'a> Arbitrary<'a> for Unit {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        let tag: u8 = u.arbitrary()?;
        Ok(Unit(match tag % 12 {
            0 => 0.0,
            1 => 1.0,
            2 => 0.5,
            3 => 1.0 / f32::from(u.int_in_range(1u8..=8)?),
            4 => f32::from(u.int_in_range(0u8..=8)?) / 8.0,
            5 => -0.0,
            6 => f32::MIN_POSITIVE * f32::from(u.int_in_range(0u8..=3)?) / 4.0,
            7 => 1.0 - f32::EPSILON / 2.0,
            _ => f32::from(u.arbitrary::<u16>()?) / 65_535.0,
        }))
    }
}

/// A value the boundary must reject (or clamp, for finite ones under `InputPolicy::Clamp`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bad(pub f32);

impl<'a> Arbitrary<'a> for Bad {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        let tag: u8 = u.arbitrary()?;
        Ok(Bad(match tag % 12 {
            0 => f32::NAN,
            1 => -f32::NAN,
            2 => f32::INFINITY,
            3 => f32::NEG_INFINITY,
            4 => -f32::MIN_POSITIVE / 2.0,
            5 => -0.5,
            6 => f32::MIN,
            7 => 1.0 + f32::EPSILON,
            8 => 1.5,
            9 => f32::MAX,
            // Raw bits: anything, valid or not.
            _ => f32::from_bits(u.arbitrary()?),
        }))
    }
}

/// What is wrong with a generated vector, if anything.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Flaw {
    /// Nothing.
    None,
    /// The value at `index` (mod the width) is replaced.
    Value { index: usize, value: f32 },
    /// The slice is cut to `len` values (mod the width).
    Short { len: usize },
    /// The slice has `extra` (1-4) values too many.
    Long { extra: usize },
}

impl<'a> Arbitrary<'a> for Flaw {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        let tag: u8 = u.arbitrary()?;
        Ok(match tag {
            0..=219 => Flaw::None,
            220..=243 => Flaw::Value {
                index: usize::from(u.arbitrary::<u8>()?),
                value: u.arbitrary::<Bad>()?.0,
            },
            244..=249 => Flaw::Short {
                len: usize::from(u.arbitrary::<u8>()?),
            },
            _ => Flaw::Long {
                extra: usize::from(u.int_in_range(1u8..=4)?),
            },
        })
    }
}

/// A channel's values as handed to the core: `N` values, maybe with a flaw.
#[derive(Debug, Clone, PartialEq)]
pub struct Vector<const N: usize> {
    /// The valid values.
    pub values: [f32; N],
    /// The flaw applied to them.
    pub flaw: Flaw,
}

impl<'a, const N: usize> Arbitrary<'a> for Vector<N> {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        let mut values = [0.0; N];
        for v in &mut values {
            *v = u.arbitrary::<Unit>()?.0;
        }
        Ok(Self {
            values,
            flaw: u.arbitrary()?,
        })
    }
}

impl<const N: usize> Vector<N> {
    /// The slice given to the core.
    pub fn slice(&self) -> Vec<f32> {
        let mut v = self.values.to_vec();
        match self.flaw {
            Flaw::None => {}
            Flaw::Value { index, value } => {
                if N > 0 {
                    v[index % N] = value;
                }
            }
            Flaw::Short { len } => v.truncate(len % N.max(1)),
            Flaw::Long { extra } => v.extend(std::iter::repeat_n(0.5, extra)),
        }
        v
    }
}

/// The error the boundary must return for `values` on `channel` with width `n`, computed
/// independently of the core: the length first, then the first bad value in index order.
pub fn expected_error(
    values: &[f32],
    n: usize,
    channel: Channel,
    policy: InputPolicy,
) -> Option<InputError> {
    if values.len() != n {
        return Some(InputError::WrongLength {
            channel,
            expected: n,
            found: values.len(),
        });
    }
    values.iter().enumerate().find_map(|(index, &v)| {
        if !v.is_finite() {
            Some(InputError::NonFinite { channel, index })
        } else if !(0.0..=1.0).contains(&v) && policy == InputPolicy::Reject {
            Some(InputError::OutOfRange { channel, index })
        } else {
            None
        }
    })
}

/// A reward value: usually valid, sometimes not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reward(pub f32);

impl<'a> Arbitrary<'a> for Reward {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        let tag: u8 = u.arbitrary()?;
        Ok(Reward(if tag < 232 {
            u.arbitrary::<Unit>()?.0
        } else {
            u.arbitrary::<Bad>()?.0
        }))
    }
}

/// A set of valid actions for a network of `ACTION` actions: usually a non-empty subset,
/// sometimes empty or naming an unknown action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mask<const ACTION: usize>(pub ActionSet);

impl<'a, const ACTION: usize> Arbitrary<'a> for Mask<ACTION> {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        let all = ActionSet::all(ACTION).mask();
        let tag: u8 = u.arbitrary()?;
        let bits: u32 = u.arbitrary()?;
        let mask = match tag {
            0..=99 => all,
            100..=229 => match bits & all {
                0 => all,
                m => m,
            },
            230..=239 => 0,
            240..=249 => (bits | 1) << ACTION.min(31),
            _ => bits,
        };
        Ok(Mask(ActionSet::from_mask(mask)))
    }
}

/// Whether `valid` is accepted for `ACTION` actions (non-empty, no unknown action).
pub fn set_ok<const ACTION: usize>(valid: ActionSet) -> bool {
    !valid.is_empty() && valid.mask() & !ActionSet::all(ACTION).mask() == 0
}

/// A value on the 2⁻¹⁶ grid in `[0, 1]`, exactly representable by both scalars.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridUnit(pub f32);

impl<'a> Arbitrary<'a> for GridUnit {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        let tag: u8 = u.arbitrary()?;
        Ok(GridUnit(match tag % 8 {
            0 => 0.0,
            1 => 1.0,
            2 => 0.5,
            3 => f32::from(u.int_in_range(0u8..=8)?) / 8.0,
            // 1/k rounded to the grid: near-ties on purpose.
            4 => grid(1.0 / f32::from(u.int_in_range(1u8..=8)?)),
            _ => f32::from(u.arbitrary::<u16>()?) / 65_536.0,
        }))
    }
}

/// `v` rounded to the nearest multiple of 2⁻¹⁶.
pub fn grid(v: f32) -> f32 {
    (f64::from(v) * 65_536.0).round() as f32 / 65_536.0
}
