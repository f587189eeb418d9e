//! Input fields and channels (§1).
//!
//! FALCON has three input fields, each feeding one channel of every category node: F1^c1, the
//! sensory field (the *state* S), F1^c2, the motor field (the *action* A) and F1^c3, the feedback
//! field (the *reward* R = (r, 1 − r)). Every activity lies in `[0, 1]`.
//!
//! This module is the boundary where outside numbers become network activities. Values are
//! checked once, here: NaN and infinities are always rejected; values outside `[0, 1]` are
//! rejected by default ([`InputPolicy::Reject`]) or clamped when the caller opts into
//! [`InputPolicy::Clamp`]; a slice of the wrong length is rejected. Inside the network values are
//! trusted (and guarded by `debug_assert!`).
//!
//! Helpers for the caller's side of the boundary: [`normalize`] (min-max normalisation of a raw
//! reading, §1) and [`complement_code`] (x ↦ (x, 1 − x), plain values first). The set of
//! actions that are valid in a state is an [`ActionSet`].

use crate::error::{Channel, InputError};
use crate::scalar::Scalar;

/// What to do with a finite input value outside `[0, 1]` (§1, Rust API decision).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum InputPolicy {
    /// Return [`InputError::OutOfRange`] (the default).
    #[default]
    Reject,
    /// Clamp into `[0, 1]`. Non-finite values are rejected all the same.
    Clamp,
}

/// Min-max normalisation `(x − lo) / (hi − lo)` of §1, clamped into `[0, 1]`; a degenerate
/// range (`hi <= lo`) gives 0, as in artlib. NaN gives NaN, which the network then rejects.
///
/// ```
/// assert_eq!(falcon_core::normalize(5.0, 0.0, 20.0), 0.25);
/// assert_eq!(falcon_core::normalize(3.0, 1.0, 1.0), 0.0);
/// ```
pub fn normalize(value: f32, lo: f32, hi: f32) -> f32 {
    if hi > lo {
        let x = (value - lo) / (hi - lo);
        if x.is_nan() { x } else { x.clamp(0.0, 1.0) }
    } else {
        0.0
    }
}

/// Complement coding of §1: writes `(x_1..x_n, 1 − x_1..1 − x_n)` into `out`.
///
/// `out` must be exactly twice as long as `values`, and every value must be finite and in
/// `[0, 1]`; otherwise nothing is written and an error says why.
///
/// ```
/// let mut out = [0.0; 4];
/// falcon_core::complement_code(&[0.25, 1.0], &mut out).unwrap();
/// assert_eq!(out, [0.25, 1.0, 0.75, 0.0]);
/// ```
pub fn complement_code(values: &[f32], out: &mut [f32]) -> Result<(), InputError> {
    if out.len() != 2 * values.len() {
        return Err(InputError::WrongLength {
            channel: Channel::State,
            expected: 2 * values.len(),
            found: out.len(),
        });
    }
    for (index, &v) in values.iter().enumerate() {
        check_value(v, Channel::State, index, InputPolicy::Reject)?;
    }
    let (plain, complement) = out.split_at_mut(values.len());
    for ((p, c), &v) in plain.iter_mut().zip(complement.iter_mut()).zip(values) {
        *p = v;
        *c = 1.0 - v;
    }
    Ok(())
}

/// Checks one value and returns it as it will be used (clamped if the policy says so).
fn check_value(
    value: f32,
    channel: Channel,
    index: usize,
    policy: InputPolicy,
) -> Result<f32, InputError> {
    // On the bits, so that a core without an FPU needs no floating-point comparison: the
    // exponent is all ones for NaN and the infinities, and a non-negative float lies in
    // [0, 1] exactly when its bits are at most those of 1.0 (-0.0 is in range too).
    let bits = value.to_bits();
    if bits & 0x7FFF_FFFF >= 0x7F80_0000 {
        return Err(InputError::NonFinite { channel, index });
    }
    if bits <= 1.0f32.to_bits() || bits == (-0.0f32).to_bits() {
        return Ok(value);
    }
    match policy {
        InputPolicy::Reject => Err(InputError::OutOfRange { channel, index }),
        InputPolicy::Clamp => Ok(value.clamp(0.0, 1.0)),
    }
}

/// The values of one input field as the agents and [`Pattern::new`] take them: an array
/// `[f32; N]`, whose length the compiler checks against the field's width `N`, or a slice
/// `[f32]` (a sensor buffer, say), whose length is checked when it is used
/// ([`InputError::WrongLength`]).
///
/// ```compile_fail
/// use falcon_core::{ActionSet, Params, TdFalcon};
/// let agent = TdFalcon::<f32, 4, 2, 8>::new(&Params::delayed_reward().check().unwrap());
/// let mut rng = rand_pcg::Pcg32::new(1, 1);
/// // Three values for a four-value state: does not compile.
/// agent.act_greedy(&[0.5, 0.5, 0.5], ActionSet::all(2), &mut rng);
/// ```
///
/// ```
/// use falcon_core::{ActionSet, Error, InputError, Params, TdFalcon};
/// let agent = TdFalcon::<f32, 4, 2, 8>::new(&Params::delayed_reward().check().unwrap());
/// let mut rng = rand_pcg::Pcg32::new(1, 1);
/// let buffer = [0.5f32; 3];
/// let slice: &[f32] = &buffer; // a slice is checked at run time
/// let err = agent.act_greedy(slice, ActionSet::all(2), &mut rng).unwrap_err();
/// assert!(matches!(err, Error::Input(InputError::WrongLength { expected: 4, found: 3, .. })));
/// ```
pub trait FieldValues<const N: usize> {
    /// The values.
    fn values(&self) -> &[f32];
}

impl<const N: usize> FieldValues<N> for [f32; N] {
    #[inline]
    fn values(&self) -> &[f32] {
        self
    }
}

impl<const N: usize> FieldValues<N> for [f32] {
    #[inline]
    fn values(&self) -> &[f32] {
        self
    }
}

/// Validates a channel's values and converts them to the network's scalar.
#[inline(always)]
pub(crate) fn load<S: Scalar, const N: usize>(
    values: &[f32],
    channel: Channel,
    policy: InputPolicy,
) -> Result<[S; N], InputError> {
    if values.len() != N {
        return Err(InputError::WrongLength {
            channel,
            expected: N,
            found: values.len(),
        });
    }
    let mut out = [S::ZERO; N];
    // The common case first: every value in [+0, 1] (one integer comparison each).
    if values.iter().all(|v| v.to_bits() <= 1.0f32.to_bits()) {
        for (slot, &v) in out.iter_mut().zip(values) {
            *slot = S::from_f32(v);
        }
        return Ok(out);
    }
    for (index, (slot, &v)) in out.iter_mut().zip(values).enumerate() {
        *slot = S::from_f32(check_value(v, channel, index, policy)?);
    }
    Ok(out)
}

/// Validates a reward value `r` and returns the complement-coded reward vector `(r, 1 − r)`.
pub(crate) fn load_reward<S: Scalar>(r: f32, policy: InputPolicy) -> Result<[S; 2], InputError> {
    let r = check_value(r, Channel::Reward, 0, policy)?;
    Ok(reward_vector(S::from_f32(r)))
}

/// The complement-coded reward vector `(r, 1 − r)`.
pub(crate) fn reward_vector<S: Scalar>(r: S) -> [S; 2] {
    [r, S::ONE.sat_sub(r)]
}

/// The index of the only nonzero value of `v`, if there is exactly one (the action of a
/// one-hot or a learned one-hot action template: one weight `> 0`, the others 0).
pub(crate) fn sole_nonzero<S: Scalar>(v: &[S]) -> Option<usize> {
    let mut nonzero = v.iter().enumerate().filter(|(_, x)| **x != S::ZERO);
    match (nonzero.next(), nonzero.next()) {
        (Some((c, _)), None) => Some(c),
        _ => None,
    }
}

/// The action a if `action` is exactly the one-hot vector of a (1 at a, 0 elsewhere).
pub(crate) fn one_hot_index<S: Scalar>(action: &[S]) -> Option<usize> {
    sole_nonzero(action).filter(|&a| action[a] == S::ONE)
}

/// The one-hot action vector of action `a` (§1: actions are not complement coded).
pub(crate) fn one_hot<S: Scalar, const N: usize>(a: usize) -> [S; N] {
    let mut v = [S::ZERO; N];
    if let Some(slot) = v.get_mut(a) {
        *slot = S::ONE;
    }
    v
}

/// A set of action indices, such as the actions valid in a state (§7.4: V(s)).
///
/// Stored as a bit mask: bit `a` is set when action `a` belongs to the set. At most 32 actions.
///
/// ```
/// use falcon_core::ActionSet;
/// let valid = ActionSet::from_mask(0b10110);
/// assert_eq!(valid.len(), 3);
/// assert!(valid.contains(1) && !valid.contains(0));
/// assert_eq!(valid.iter().collect::<heapless::Vec<usize, 5>>().as_slice(), &[1, 2, 4]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ActionSet(u32);

impl ActionSet {
    /// The set with the bits of `mask`.
    pub const fn from_mask(mask: u32) -> Self {
        Self(mask)
    }

    /// All of the first `n` actions (`n` is capped at 32).
    pub const fn all(n: usize) -> Self {
        if n >= 32 {
            Self(u32::MAX)
        } else {
            Self((1u32 << n) - 1)
        }
    }

    /// The set of the actions whose flag is true.
    pub fn from_flags(flags: &[bool]) -> Self {
        Self::from_flags_iter(flags.iter().copied())
    }

    /// The set of the positions where `flags` yields true (at most 32).
    pub(crate) fn from_flags_iter(flags: impl Iterator<Item = bool>) -> Self {
        Self(
            flags
                .take(32)
                .enumerate()
                .filter(|(_, f)| *f)
                .fold(0, |m, (i, _)| m | (1 << i)),
        )
    }

    /// The bit mask.
    pub const fn mask(self) -> u32 {
        self.0
    }

    /// Whether action `a` is in the set.
    pub const fn contains(self, a: usize) -> bool {
        a < 32 && self.0 & (1 << a) != 0
    }

    /// The number of actions in the set.
    pub const fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// Whether the set is empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The actions in increasing order.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..32usize).filter(move |&a| self.contains(a))
    }

    /// The `k`-th action of the set in increasing order.
    pub fn nth(self, k: usize) -> Option<usize> {
        self.iter().nth(k)
    }

    /// Checks the set for a network with `n` actions: non-empty and no unknown action.
    pub(crate) fn check(self, n: usize) -> Result<Self, InputError> {
        if self.is_empty() || self.0 & !Self::all(n).0 != 0 {
            Err(InputError::InvalidActionSet)
        } else {
            Ok(self)
        }
    }
}

/// A complete input pattern: one activity vector per field, validated.
///
/// `STATE` and `ACTION` are the widths of the sensory and motor fields; the feedback field always
/// has the two values `(r, 1 − r)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pattern<S: Scalar, const STATE: usize, const ACTION: usize> {
    pub(crate) state: [S; STATE],
    pub(crate) action: [S; ACTION],
    pub(crate) reward: [S; 2],
}

impl<S: Scalar, const STATE: usize, const ACTION: usize> Pattern<S, STATE, ACTION> {
    /// Validates and converts the three channels. `reward` is the full feedback vector (two
    /// values, normally `(r, 1 − r)`).
    ///
    /// ```
    /// use falcon_core::{InputPolicy, Pattern};
    /// let p = Pattern::<f32, 2, 2>::new(&[0.5, 0.5], &[1.0, 0.0], &[0.7, 0.3], InputPolicy::Reject);
    /// assert!(p.is_ok());
    /// let bad = Pattern::<f32, 2, 2>::new(&[0.5, f32::NAN], &[1.0, 0.0], &[0.7, 0.3], InputPolicy::Reject);
    /// assert!(bad.is_err());
    /// ```
    pub fn new(
        state: &(impl FieldValues<STATE> + ?Sized),
        action: &(impl FieldValues<ACTION> + ?Sized),
        reward: &(impl FieldValues<2> + ?Sized),
        policy: InputPolicy,
    ) -> Result<Self, InputError> {
        Ok(Self {
            state: load(state.values(), Channel::State, policy)?,
            action: load(action.values(), Channel::Action, policy)?,
            reward: load(reward.values(), Channel::Reward, policy)?,
        })
    }

    /// Builds a pattern from values already in the network's scalar, clamped into `[0, 1]`.
    pub fn from_scalars(state: [S; STATE], action: [S; ACTION], reward: [S; 2]) -> Self {
        Self {
            state: state.map(S::clamp01),
            action: action.map(S::clamp01),
            reward: reward.map(S::clamp01),
        }
    }

    /// The state (sensory) activities.
    pub fn state(&self) -> &[S; STATE] {
        &self.state
    }

    /// The action (motor) activities.
    pub fn action(&self) -> &[S; ACTION] {
        &self.action
    }

    /// The reward (feedback) activities.
    pub fn reward(&self) -> &[S; 2] {
        &self.reward
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn load_rejects_bad_values_and_lengths() {
        let r = load::<f32, 2>(&[0.5, 2.0], Channel::State, InputPolicy::Reject);
        assert_eq!(
            r,
            Err(InputError::OutOfRange {
                channel: Channel::State,
                index: 1
            })
        );
        let r = load::<f32, 2>(&[f32::INFINITY, 0.0], Channel::Action, InputPolicy::Clamp);
        assert_eq!(
            r,
            Err(InputError::NonFinite {
                channel: Channel::Action,
                index: 0
            })
        );
        let r = load::<f32, 2>(&[0.5], Channel::State, InputPolicy::Reject);
        assert!(matches!(
            r,
            Err(InputError::WrongLength {
                expected: 2,
                found: 1,
                ..
            })
        ));
        let r = load::<f32, 3>(&[-0.5, 1.5, 0.25], Channel::State, InputPolicy::Clamp);
        assert_eq!(r, Ok([0.0, 1.0, 0.25]));
    }

    #[test]
    fn complement_coding_layout_and_errors() {
        let mut out = [9.0; 6];
        complement_code(&[0.0, 0.5, 1.0], &mut out).unwrap();
        assert_eq!(out, [0.0, 0.5, 1.0, 1.0, 0.5, 0.0]);
        let mut short = [9.0; 5];
        assert!(complement_code(&[0.0, 0.5, 1.0], &mut short).is_err());
        assert_eq!(short, [9.0; 5]);
        assert!(complement_code(&[1.5], &mut [0.0; 2]).is_err());
        assert_eq!(
            complement_code(&[0.0, 0.5, 1.0], &mut short),
            Err(InputError::WrongLength {
                channel: Channel::State,
                expected: 6,
                found: 5
            })
        );
    }

    #[test]
    fn normalize_maps_the_range_onto_the_unit_interval() {
        // (x − lo) / (hi − lo) on a range that is neither [0, 1] nor starts at 0.
        assert_eq!(normalize(5.0, 2.0, 10.0), 0.375);
        assert_eq!(normalize(2.0, 2.0, 10.0), 0.0);
        assert_eq!(normalize(10.0, 2.0, 10.0), 1.0);
        assert_eq!(normalize(1.0, 2.0, 10.0), 0.0, "below the range: clamped");
        assert_eq!(normalize(11.0, 2.0, 10.0), 1.0, "above the range: clamped");
        for value in [3.0, 4.0, 5.0] {
            assert_eq!(normalize(value, 4.0, 4.0), 0.0, "an empty range gives 0");
        }
        assert_eq!(normalize(3.0, 5.0, 4.0), 0.0, "a reversed range gives 0");
        assert!(normalize(f32::NAN, 0.0, 1.0).is_nan());
    }

    #[test]
    fn negative_zero_is_in_range() {
        let r = load::<f32, 2>(&[-0.0, 0.5], Channel::State, InputPolicy::Reject);
        assert_eq!(r.map(|v| v[0].to_bits()), Ok((-0.0f32).to_bits()));
        let r = load::<f32, 1>(&[-1e-30], Channel::State, InputPolicy::Reject);
        assert!(matches!(r, Err(InputError::OutOfRange { index: 0, .. })));
    }

    #[test]
    fn action_sets() {
        assert_eq!(ActionSet::all(5).mask(), 0b11111);
        assert_eq!(ActionSet::from_flags(&[true, false, true]).mask(), 0b101);
        assert_eq!(ActionSet::from_mask(0b101).nth(1), Some(2));
        assert!(ActionSet::from_mask(0).check(5).is_err());
        assert!(ActionSet::from_mask(0b100000).check(5).is_err());
        assert!(ActionSet::from_mask(0b10000).check(5).is_ok());
        let every = ActionSet::from_mask(u32::MAX);
        assert!(every.contains(31) && !every.contains(32) && !every.contains(usize::MAX));
    }
}
