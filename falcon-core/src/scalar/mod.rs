//! The number type of the network (`docs/algorithm.md` §1).
//!
//! Every computation of the crate (choice function, template matching, template learning, TD
//! rules, confidence updates) goes through the [`Scalar`] trait instead of raw operators. The
//! trait is narrow and sealed: it holds exactly the operations FALCON needs on values that live
//! in `[0, 1]` (weights, activities, Q values, confidences) and on small sums of them (the L1
//! norms `|x|`, at most a field's width).
//!
//! The arithmetic is *total*: additions and multiplications saturate, a division by zero
//! returns the largest value instead of panicking (a fixed-point type panics on overflow in
//! debug builds and on division by zero). For `f32` the operations are the IEEE ones (values
//! are validated at the boundary, so no NaN enters; see [`crate::field`]), and transcendental
//! functions go through `libm`, so host and firmware compute the same numbers.
//!
//! Implementations: `f32`, and with the `fixed` feature `fixed::types::I16F16` (see
//! [the precision contract](#precision-contract-of-i16f16)).
//!
//! # Division-free choice and match
//!
//! The choice function T_j = Σ_k γ_k |x_k ∧ w_jk| / (α_k + |w_jk|) divides by a quantity that
//! changes only when node j learns, so every node keeps its *inverse denominators*
//! 1 / (α_k + |w_jk|), recomputed when it learns, and T is a sum of products. The vigilance test
//! |x ∧ w| / |x| ≥ ρ is evaluated as |x ∧ w| ≥ ρ·|x|. A division remains only in match tracking
//! (once per reset) and when a node learns; a Cortex-M0 has no divider.
//!
//! # Precision contract of `I16F16`
//!
//! `I16F16` is a signed 32-bit fixed-point number with 16 fractional bits: resolution
//! Δ = 2⁻¹⁶ ≈ 1.5·10⁻⁵, range [−32768, 32768). It serves both for storage and for arithmetic:
//! 1.0 is exact, sums of a field's values (at most its width) fit, and TD errors (in [−1, 2]) are
//! representable. Every operation saturates; none can panic or wrap. Products and quotients
//! round to nearest: template learning with β = 1 keeps the minimum of what a node has learned
//! (w ← x ∧ w), so a rounding error that lowers a learned Q value is kept while one that raises
//! it is absorbed, and a truncating product would make learned values sink
//! (`docs/performance.md` has the measurement).
//!
//! | quantity | error against exact arithmetic | why |
//! |---|---|---|
//! | inputs, weights | ≤ Δ/2 (conversion from `f32`, rounded) | then exact: template learning takes minima |
//! | overlaps and norms | exact (sums of exact values) | fixed-point addition does not round |
//! | inverse denominator | ≤ Δ/2 | one rounded division |
//! | choice value T | ≤ (Σ_k γ_k·|x_k| + Σ_{k: γ_k > 0} (1 + γ_k))·Δ/2 ≈ 5·10⁻⁵ for the minefield (so 2·10⁻⁴ leaves room) | per channel γ·(o·(1/d)): the overlap multiplies the inverse's error, and both products round |
//! | match test | exact comparison of |x ∧ w| with ρ·|x| (product rounded by ≤ Δ/2) | |
//! | Q_new of one TD update | ≤ 2Δ ≈ 3·10⁻⁵ (measured 1.24Δ); +0.13Δ on average, +0.22Δ for Q, M < 0.1 | three rounded products; α·TD with α = 0.5 is a tie for every odd TD, rounded up (see below) |
//! | confidences | ≤ Δ/2 per update; a decay step c·δ below Δ/2 rounds to 0 | |
//!
//! What it means for decisions: two choice values closer than about 2·10⁻⁴ may be ranked
//! differently than in `f32`; an exact tie (identical templates) stays an exact tie. Learning
//! trajectories therefore diverge from `f32` after the first such near-tie, but the statistics
//! of learning are the same where the values that decide lie well above Δ (the minefield: the
//! host simulator's `--scalar fixed` measures it).
//!
//! ## Values near zero
//!
//! The resolution is absolute, and learned values can sink: with β = 1 a node keeps the lowest
//! value it has learned, and a node that bootstraps from itself loses the factor
//! 1 − α(1 − γ)(1 − Q) per update. In `I16F16` they stop where the TD step rounds to zero: a
//! node that bootstraps from itself at 14Δ ≈ 2.1·10⁻⁴, a move onto a failure (M = 0) at 1Δ, a
//! move that bootstraps from a value kΔ at (k + 1)Δ for k ≤ 4 (`f32` stops the same way, at 14
//! units of 2⁻¹⁴⁹). The bootstrapped errors add up along chains to about 5Δ before the first
//! near-tie, so `I16F16` decides as `f32` does only between Q values more than a few Δ apart
//! (10Δ ≈ 1.5·10⁻⁴ to be safe); values below that may be an exact tie in `I16F16`, broken at
//! random, and ordered in `f32` down to 10⁻⁴⁴. A task whose greedy policy rests on such values
//! plays it at random in fixed point: the ten-cell corridor (`falcon_tasks::corridor`) at the
//! preset state vigilance 0.2, where `f32` plays it well only until its own values reach its
//! floor, some 1,300 trials later. `docs/fixed-point.md` has the numbers.
//!
//! The upward bias of the TD chain is part of the contract: it keeps a value bootstrapped from
//! the failure floor one unit above it, which is how the minefield agent tells a hopeless move
//! from a mine. An unbiased update (exact, rounded once) dropped BQ-FALCON's fixed-point success
//! on the minefield from 96.2% to 49.3%.

use core::fmt::Debug;

use sum::Kernel;

#[cfg(feature = "fixed")]
mod fixed;
pub(crate) mod sum;

/// The number type FALCON computes with.
///
/// Values handled by the network are finite and lie in `[0, 1]`, except the L1 norms of a field
/// (at most the field width) and intermediate TD errors (in `[-1, 2]`). The trait is sealed
/// (its supertrait, the crate's summation kernels, is private to the crate): the crate
/// implements it for the types whose precision it documents.
///
/// ```
/// use falcon_core::Scalar;
/// let w = <f32 as Scalar>::from_f32(0.25);
/// assert_eq!(w.fuzzy_and(0.5), 0.25);
/// assert_eq!(Scalar::to_f32(w.sat_add(1.0)), 1.25);
/// ```
// The kernel hooks stay private to the crate (the lint warns of exactly that): a user can
// neither implement `Scalar` nor call a kernel.
#[allow(private_bounds)]
#[diagnostic::on_unimplemented(
    message = "`{Self}` is not a number type of falcon-core",
    label = "not a falcon-core scalar",
    note = "falcon-core computes with `f32`, or with `falcon_core::I16F16` (fixed point) when its \
            feature `fixed` is on: `falcon-core = {{ version = \"0.1\", features = [\"fixed\"] }}`"
)]
pub trait Scalar: Copy + PartialOrd + PartialEq + Debug + Kernel {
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

    /// The fuzzy AND: the smaller of two values (`self` when they compare equal).
    #[inline]
    fn fuzzy_and(self, other: Self) -> Self {
        if other < self { other } else { self }
    }
    /// The larger of two values (`self` when they compare equal).
    #[inline]
    fn max_of(self, other: Self) -> Self {
        if other > self { other } else { self }
    }
    /// Saturating addition.
    fn sat_add(self, other: Self) -> Self;
    /// Saturating subtraction.
    fn sat_sub(self, other: Self) -> Self;
    /// Saturating multiplication.
    fn sat_mul(self, other: Self) -> Self;
    /// Division; a zero divisor gives the largest value of the type, never a panic.
    fn sat_div(self, other: Self) -> Self;
    /// `e^(self)`, for softmax selection; saturates instead of overflowing.
    fn exp(self) -> Self;

    /// Clamps into `[0, 1]`.
    #[inline]
    fn clamp01(self) -> Self {
        Self::ZERO.max_of(self.fuzzy_and(Self::ONE))
    }

    /// Whether `numerator / denominator >= threshold`, evaluated without a division as
    /// `numerator >= threshold · denominator`: the vigilance test `|x ∧ w| / |x| >= ρ`. With
    /// `|x| = 0` (so `|x ∧ w| = 0`) it passes: a perfect match.
    #[inline]
    fn ratio_at_least(numerator: Self, denominator: Self, threshold: Self) -> bool {
        numerator >= threshold.sat_mul(denominator)
    }

    /// `numerator / denominator`, with `0 / 0` defined as 1 (the match value of an empty field).
    #[inline]
    fn match_ratio(numerator: Self, denominator: Self) -> Self {
        if denominator == Self::ZERO {
            Self::ONE
        } else {
            numerator.sat_div(denominator)
        }
    }

    /// The L1 norm `|x|` of a vector of non-negative values.
    ///
    /// The sum runs in four interleaved lanes (element i goes to lane i mod 4), added as
    /// (l0 + l1) + (l2 + l3); [`Scalar::overlap`] uses the same order, so for a template that
    /// contains the input the two sums are equal and the match is exactly 1. The order is part
    /// of the result for `f32`, and the same on every target.
    #[inline]
    fn norm(values: &[Self]) -> Self {
        sum::lane_sum(values.len(), |i| values[i])
    }

    /// The overlap `|x ∧ w|` of two vectors, in the order of [`Scalar::norm`].
    #[inline(always)]
    fn overlap(x: &[Self], w: &[Self]) -> Self {
        debug_assert_eq!(x.len(), w.len());
        let n = x.len().min(w.len());
        let (x, w) = (&x[..n], &w[..n]);
        sum::lane_sum(n, |i| x[i].fuzzy_and(w[i]))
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
        // A quotient that overflows (1 / (α + |w|) with a subnormal α and an empty template)
        // saturates too: an infinite inverse denominator times an overlap of 0 would be NaN.
        if other == 0.0 {
            f32::MAX
        } else {
            (self / other).min(f32::MAX)
        }
    }
    #[inline]
    fn exp(self) -> Self {
        libm::expf(self)
    }
}

impl Kernel for f32 {
    type UnitSum = [f32; 4];

    /// The lanes of [`Scalar::overlap`], with each minimum taken as `x < w ? x : w` instead of
    /// `w < x ? w : x`. The two differ only in the sign of a zero (x = −0, w = +0), and a lane,
    /// which starts at +0, is the same either way. The form lets the compiler overwrite the
    /// freshly loaded weight instead of copying the input first (a Cortex-M4F has no `vmin`).
    #[inline(always)]
    fn unit_lanes<const K: usize>(x: &[Self; K], w: &[Self; K]) -> [Self; 4] {
        sum::lanes(K, |i| if x[i] < w[i] { x[i] } else { w[i] })
    }
    /// A `match` on the lane rather than an index: with constant indices the lanes stay in
    /// registers (an indexed lane made the compiler store all four to the stack).
    #[inline(always)]
    fn unit_add(sum: &mut [Self; 4], i: usize, v: Self) {
        match i % 4 {
            0 => sum[0] += v,
            1 => sum[1] += v,
            2 => sum[2] += v,
            _ => sum[3] += v,
        }
    }
    #[inline(always)]
    fn unit_total(sum: [Self; 4]) -> Self {
        sum::lane_total(sum)
    }
    const HALVE_IS_A_SHIFT: bool = false;
    #[inline]
    fn halve(self) -> Self {
        self * 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::Scalar;
    use super::sum::Kernel;

    #[test]
    fn overlap_and_norm_of_complement_coded_vectors() {
        let x = [0.25f32, 0.75, 1.0, 0.0];
        let w = [0.5f32, 0.5, 0.5, 0.5];
        // min = (0.25, 0.5, 0.5, 0.0) -> 1.25; |w| = 2
        assert_eq!(f32::overlap(&x, &w), 1.25);
        assert_eq!(f32::norm(&w), 2.0);
        assert_eq!(f32::norm(&x), 2.0);
    }

    /// The four-lane order of the sums: (l0 + l1) + (l2 + l3), lane i mod 4 in increasing i,
    /// which a plain left-to-right sum does not reproduce for these values.
    #[test]
    fn sums_run_in_four_lanes() {
        let x = [1.0f32, 4e-8, 4e-8, 4e-8];
        let lanes = (1.0f32 + 4e-8) + (4e-8f32 + 4e-8);
        let left_to_right = x.iter().fold(0.0f32, |a, &b| a + b);
        assert_ne!(lanes, left_to_right);
        assert_eq!(f32::norm(&x), lanes);
        assert_eq!(f32::overlap(&x, &[1.0; 4]), lanes);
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
        assert_eq!(1.0f32.sat_div(1e-40), f32::MAX);
        assert_eq!(0.0f32.sat_mul(1.0f32.sat_div(1e-40)), 0.0);
        assert_eq!(f32::from_f32(f32::NAN), 0.0);
        assert_eq!(1.5f32.clamp01(), 1.0);
        assert_eq!((-0.5f32).clamp01(), 0.0);
    }

    #[test]
    fn halving_is_the_product_by_one_half() {
        for v in [0.0f32, 1e-30, 0.3, 1.0, 6.25, 1e30] {
            assert_eq!(v.halve().to_bits(), 0.5f32.sat_mul(v).to_bits());
        }
    }
}
