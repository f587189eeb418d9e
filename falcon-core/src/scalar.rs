//! The number type of the network.
//!
//! Every kernel of the crate (choice function, template matching, template learning, TD rules,
//! confidence updates) computes through the [`Scalar`] trait instead of raw operators. The trait
//! is deliberately narrow and sealed: it holds exactly the operations FALCON needs on values that
//! live in `[0, 1]` (weights, activities, Q values, confidences) and on small sums of them (the L1
//! norms `|x|` of spec §1, at most the field width).
//!
//! Why not plain operators: a fixed-point type panics on overflow in debug builds and on division
//! by zero. The trait's arithmetic is *total*: additions and multiplications saturate, a division
//! by zero returns the largest value instead of panicking. For `f32` the operations are the IEEE
//! ones (values are validated at the boundary, so no NaN can enter; see [`crate::field`]), and
//! transcendental functions go through `libm` so host and firmware compute the same numbers.
//!
//! Implementations: `f32`. A fixed-point implementation plugs in here without touching the
//! kernels.

use core::fmt::Debug;

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
}

/// The number type FALCON computes with.
///
/// Values handled by the network are finite and lie in `[0, 1]`, except the L1 norms of a field
/// (at most the field width) and intermediate TD errors (in `[-1, 2]`). The trait is sealed: the
/// crate implements it for the types whose precision it documents.
///
/// ```
/// use falcon_core::Scalar;
/// let w = <f32 as Scalar>::from_f32(0.25);
/// assert_eq!(w.fuzzy_and(0.5), 0.25);
/// assert_eq!(Scalar::to_f32(w.sat_add(1.0)), 1.25);
/// ```
pub trait Scalar: Copy + PartialOrd + PartialEq + Debug + sealed::Sealed {
    /// The value 0.
    const ZERO: Self;
    /// The value 1, exact.
    const ONE: Self;
    /// A short name of the type, for snapshots and reports (`"f32"`).
    const NAME: &'static str;

    /// Converts from `f32`, saturating at the type's range; NaN maps to zero.
    fn from_f32(value: f32) -> Self;
    /// Converts to `f32` (exact for `f32`, the nearest value otherwise).
    fn to_f32(self) -> f32;

    /// The fuzzy AND of spec §1: the smaller of two values.
    fn fuzzy_and(self, other: Self) -> Self;
    /// The larger of two values.
    fn max_of(self, other: Self) -> Self;
    /// Saturating addition.
    fn sat_add(self, other: Self) -> Self;
    /// Saturating subtraction.
    fn sat_sub(self, other: Self) -> Self;
    /// Saturating multiplication.
    fn sat_mul(self, other: Self) -> Self;
    /// Division; a zero divisor gives the largest value of the type, never a panic.
    fn sat_div(self, other: Self) -> Self;
    /// `e^(self)`, for softmax (spec §6.3); saturates instead of overflowing.
    fn exp(self) -> Self;

    /// Clamps into `[0, 1]`.
    #[inline]
    fn clamp01(self) -> Self {
        Self::ZERO.max_of(self.fuzzy_and(Self::ONE))
    }

    /// Whether `numerator / denominator >= threshold`, i.e. the vigilance test of spec §4 step 2
    /// `|x ∧ w| / |x| >= ρ`, with `|x| = 0` counting as a perfect match.
    #[inline]
    fn ratio_at_least(numerator: Self, denominator: Self, threshold: Self) -> bool {
        if denominator == Self::ZERO {
            return true;
        }
        numerator.sat_div(denominator) >= threshold
    }

    /// `numerator / denominator`, with `0 / 0` defined as 1 (the match value of an empty field,
    /// spec §4 step 2).
    #[inline]
    fn match_ratio(numerator: Self, denominator: Self) -> Self {
        if denominator == Self::ZERO {
            Self::ONE
        } else {
            numerator.sat_div(denominator)
        }
    }

    /// The L1 norm `|x|` of a vector of non-negative values.
    #[inline]
    fn norm(values: &[Self]) -> Self {
        values.iter().fold(Self::ZERO, |acc, &v| acc.sat_add(v))
    }

    /// `|x ∧ w|` and `|w|` in one pass over both vectors.
    #[inline]
    fn overlap_and_norm(x: &[Self], w: &[Self]) -> (Self, Self) {
        debug_assert_eq!(x.len(), w.len());
        x.iter()
            .zip(w)
            .fold((Self::ZERO, Self::ZERO), |(ov, nw), (&xi, &wi)| {
                (ov.sat_add(xi.fuzzy_and(wi)), nw.sat_add(wi))
            })
    }
}

impl Scalar for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const NAME: &'static str = "f32";

    #[inline]
    fn from_f32(value: f32) -> Self {
        if value.is_nan() { 0.0 } else { value }
    }
    #[inline]
    fn to_f32(self) -> f32 {
        self
    }
    #[inline]
    fn fuzzy_and(self, other: Self) -> Self {
        if other < self { other } else { self }
    }
    #[inline]
    fn max_of(self, other: Self) -> Self {
        if other > self { other } else { self }
    }
    #[inline]
    fn sat_add(self, other: Self) -> Self {
        self + other
    }
    #[inline]
    fn sat_sub(self, other: Self) -> Self {
        self - other
    }
    #[inline]
    fn sat_mul(self, other: Self) -> Self {
        self * other
    }
    #[inline]
    fn sat_div(self, other: Self) -> Self {
        if other == 0.0 { f32::MAX } else { self / other }
    }
    #[inline]
    fn exp(self) -> Self {
        libm::expf(self)
    }
}

#[cfg(test)]
mod tests {
    use super::Scalar;

    #[test]
    fn overlap_and_norm_of_complement_coded_vectors() {
        let x = [0.25f32, 0.75, 1.0, 0.0];
        let w = [0.5f32, 0.5, 0.5, 0.5];
        // min = (0.25, 0.5, 0.5, 0.0) -> 1.25; |w| = 2
        assert_eq!(f32::overlap_and_norm(&x, &w), (1.25, 2.0));
        assert_eq!(f32::norm(&x), 2.0);
    }

    #[test]
    fn empty_field_matches_perfectly() {
        assert!(f32::ratio_at_least(0.0, 0.0, 1.0));
        assert_eq!(f32::match_ratio(0.0, 0.0), 1.0);
        assert!(!f32::ratio_at_least(0.4, 1.0, 0.5));
        assert!(f32::ratio_at_least(0.5, 1.0, 0.5));
    }

    #[test]
    fn division_by_zero_does_not_panic() {
        assert_eq!(1.0f32.sat_div(0.0), f32::MAX);
        assert_eq!(f32::from_f32(f32::NAN), 0.0);
        assert_eq!(1.5f32.clamp01(), 1.0);
        assert_eq!((-0.5f32).clamp01(), 0.0);
    }
}
