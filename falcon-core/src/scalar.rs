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
//! Implementations: `f32`, and with the `fixed` feature `fixed::types::I16F16` (see
//! [the precision contract](#precision-contract-of-i16f16)).
//!
//! # Division-free kernels
//!
//! The choice function T_j = Σ_k γ_k |x_k ∧ w_jk| / (α_k + |w_jk|) divides by a quantity that
//! only changes when node j learns. The network therefore keeps, per node and channel, the
//! *inverse denominator* 1 / (α_k + |w_jk|), recomputed when the node learns (one division per
//! channel per learning presentation), and evaluates T as a sum of products. The vigilance test
//! |x ∧ w| / |x| ≥ ρ is evaluated as |x ∧ w| ≥ ρ·|x|. A division remains only in match tracking
//! (once per reset) and when a node learns. This matters on a Cortex-M0, which has no divider
//! (a software division costs hundreds of instructions), and is faster for `f32` as well.
//!
//! # Precision contract of `I16F16`
//!
//! `I16F16` is a signed 32-bit fixed-point number with 16 fractional bits: resolution
//! Δ = 2⁻¹⁶ ≈ 1.5·10⁻⁵, range [−32768, 32768). It serves both for storage and for arithmetic:
//! 1.0 is exact, sums of a field's values (at most its width) fit, and TD errors (in [−1, 2]) are
//! representable. Every operation saturates; none can panic or wrap. Products and quotients
//! round to nearest.
//!
//! Rounding to nearest is not a detail. Template learning with β = 1 keeps the minimum of what a
//! node has learned (w ← x ∧ w), so a rounding error that lowers a learned Q value is kept while
//! one that raises it is absorbed. With truncating products (the `fixed` crate's own
//! multiplication) every TD update lowers a node's value by about 1.5Δ on average, and over
//! thousands of updates the values of a delayed-reward task sink: BQ-FALCON reached 31% success
//! in trials 801-1000 with truncation against 93% with rounding (f32: 90%; 4 runs each).
//!
//! | quantity | error against exact arithmetic | why |
//! |---|---|---|
//! | inputs, weights | ≤ Δ/2 (conversion from `f32`, rounded) | then exact: template learning takes minima |
//! | overlaps and norms | exact (sums of exact values) | fixed-point addition does not round |
//! | inverse denominator | ≤ Δ/2 | one rounded division |
//! | choice value T | ≤ (Σ_k γ_k·|x_k| + Σ_{k: γ_k > 0} (1 + γ_k))·Δ/2 ≈ 5·10⁻⁵ for the minefield (so 2·10⁻⁴ leaves room) | per channel γ·(o·(1/d)): the overlap multiplies the inverse's error, and both products round |
//! | match test | exact comparison of |x ∧ w| with ρ·|x| (product rounded by ≤ Δ/2) | |
//! | Q_new of one TD update | ≤ 2Δ ≈ 3·10⁻⁵ | three rounded products |
//! | confidences | ≤ Δ/2 per update; a decay step c·δ below Δ/2 rounds to 0 | |
//!
//! What it means for decisions: two choice values closer than about 2·10⁻⁴ may be ranked
//! differently than in `f32`; an exact tie (identical templates) stays an exact tie. Learning
//! trajectories therefore diverge from `f32` after the first such near-tie, but the statistics
//! of learning are the same (the host simulator's `--scalar fixed` measures it).

use core::fmt::Debug;

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    #[cfg(feature = "fixed")]
    impl Sealed for fixed::types::I16F16 {}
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
    /// One half of `self`: exactly `self.sat_mul(one half)`.
    fn halve(self) -> Self;
    /// Whether [`Scalar::halve`] is cheaper than a product: a shift for fixed point (a product
    /// takes some 12 instructions on a Cortex-M0), a product itself for `f32`.
    const HALVE_IS_A_SHIFT: bool;
    /// Division; a zero divisor gives the largest value of the type, never a panic.
    fn sat_div(self, other: Self) -> Self;
    /// `e^(self)`, for softmax (spec §6.3); saturates instead of overflowing.
    fn exp(self) -> Self;

    /// Clamps into `[0, 1]`.
    #[inline]
    fn clamp01(self) -> Self {
        Self::ZERO.max_of(self.fuzzy_and(Self::ONE))
    }

    /// Whether `numerator / denominator >= threshold`, evaluated without a division as
    /// `numerator >= threshold · denominator`: the vigilance test of spec §4 step 2,
    /// `|x ∧ w| / |x| >= ρ`. With `|x| = 0` (so `|x ∧ w| = 0`) it passes: a perfect match.
    #[inline]
    fn ratio_at_least(numerator: Self, denominator: Self, threshold: Self) -> bool {
        numerator >= threshold.sat_mul(denominator)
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
        Self::lane_sum(values.len(), |i| values[i])
    }

    /// The overlap `|x ∧ w|` of two vectors.
    ///
    /// The sum runs in four interleaved lanes (element i goes to lane i mod 4), added as
    /// (l0 + l1) + (l2 + l3) at the end. The order is written out, so every target computes the
    /// same `f32` result, and the compiler can map the lanes onto SIMD registers: this is the
    /// one pass over the state templates that dominates a step.
    #[inline(always)]
    fn overlap(x: &[Self], w: &[Self]) -> Self {
        debug_assert_eq!(x.len(), w.len());
        let n = x.len().min(w.len());
        let (x, w) = (&x[..n], &w[..n]);
        Self::lane_sum(n, |i| x[i].fuzzy_and(w[i]))
    }

    /// The running sum of a [`Scalar::unit_lanes`] overlap: the four lanes of
    /// [`Scalar::lanes`] for `f32`, one exact integer for `I16F16`.
    type UnitSum: Copy;

    /// The partial [`Scalar::overlap`] (see [`Scalar::lanes`]) of two vectors whose values all
    /// lie in `[0, 1]`, of a length known at compile time (below 32768).
    ///
    /// Such terms sum to less than the range of either type, so a saturating sum of them never
    /// saturates: for `I16F16` the sum is exact integer addition, which does not depend on the
    /// order of the terms, and runs in one accumulator with plain adds (on a Cortex-M0 a
    /// saturating add needs an overflow test and a branch per term). `f32` keeps the four-lane
    /// order, on which its rounding depends.
    fn unit_lanes<const K: usize>(x: &[Self; K], w: &[Self; K]) -> Self::UnitSum;

    /// Adds the term `v` of index `i` (after every term of a lower index of its lane).
    fn unit_add(sum: &mut Self::UnitSum, i: usize, v: Self);

    /// The value of a [`Scalar::UnitSum`] (for `f32`, the lanes added as in
    /// [`Scalar::lane_sum`]).
    fn unit_total(sum: Self::UnitSum) -> Self;

    /// [`Scalar::overlap`] of an input `x` with values in `[0, 1]` and a template `w` when `x`
    /// has the *binary tail* `tail` ([`BinaryTail::of`]): the same value, from the leading
    /// values up to the next even length from `tail.dense` (at least 4) and one template value.
    ///
    /// Why it is the same: a zero input contributes `0 ∧ w = 0` to its lane, and adding a zero
    /// leaves a lane unchanged (for `f32` too: a lane starts at +0 and adding ±0 to it is
    /// exact); an input of 1 contributes `1 ∧ w = w` (templates lie in `[0, 1]`). The one's
    /// template value, if it lies past the summed prefix, is added to its lane (index mod 4)
    /// after that lane's other terms, which all have lower indices, as [`Scalar::lane_sum`]
    /// adds them. The prefix has an even length so that its kernel has a length known at
    /// compile time (unrolled, its inputs kept in registers): seven kernels, of 4, 6, .., 16
    /// values, cover every prefix up to 16, and past 4 each sums at most one value more than
    /// the tail requires (a kernel per length would double the code to save half a value per
    /// node). One-hot fields (the minefield's bearing: 8 of its 18 state values) then cost one
    /// read instead of a minimum and an addition per value: the minefield's state pass reads
    /// 10 + 1 of its 18 values. A tail that begins past 16 saves nothing (every value is
    /// summed).
    #[inline(always)]
    fn unit_overlap_tail<const N: usize>(x: &[Self; N], w: &[Self; N], tail: BinaryTail) -> Self {
        /// One overlap as an [`OverlapPass`].
        struct One<'a, S, const N: usize>(&'a [S; N], &'a [S; N]);
        impl<S: Scalar, const N: usize> OverlapPass<S, N> for One<'_, S, N> {
            type Output = S;
            #[inline(always)]
            fn run(self, overlap: impl Fn(&[S; N], &[S; N]) -> S) -> S {
                overlap(self.0, self.1)
            }
        }
        with_tail_kernel(Some(tail), x, One(x, w))
    }

    /// The sum of `term(0) .. term(n - 1)` in the four-lane order of [`Scalar::overlap`].
    ///
    /// [`Scalar::norm`] and [`Scalar::overlap`] share this order on purpose: for a template
    /// that contains the input (`w ≥ x`, so `x ∧ w = x` term by term) the two sums then add
    /// the same terms in the same order and are equal, so the match `|x ∧ w| / |x|` is exactly
    /// 1 and a stored pattern resonates with its own node even at vigilance 1.
    #[inline(always)]
    fn lane_sum(n: usize, term: impl Fn(usize) -> Self) -> Self {
        Self::lane_total(Self::lanes(n, term))
    }

    /// The four lanes of [`Scalar::lane_sum`] before they are added: lane k holds the terms
    /// of the indices i ≡ k (mod 4), added in increasing order.
    #[inline(always)]
    fn lanes(n: usize, term: impl Fn(usize) -> Self) -> [Self; 4] {
        let mut l = [Self::ZERO; 4];
        let mut i = 0;
        while i + 4 <= n {
            l[0] = l[0].sat_add(term(i));
            l[1] = l[1].sat_add(term(i + 1));
            l[2] = l[2].sat_add(term(i + 2));
            l[3] = l[3].sat_add(term(i + 3));
            i += 4;
        }
        let mut k = 0;
        while i < n {
            l[k] = l[k].sat_add(term(i));
            i += 1;
            k += 1;
        }
        l
    }

    /// The total of four lanes, added as (l0 + l1) + (l2 + l3).
    #[inline(always)]
    fn lane_total(l: [Self; 4]) -> Self {
        l[0].sat_add(l[1]).sat_add(l[2].sat_add(l[3]))
    }
}

/// A computation over many templates that takes its overlap kernel as an argument: see
/// [`with_tail_kernel`].
pub(crate) trait OverlapPass<S: Scalar, const N: usize> {
    /// What the pass returns.
    type Output;
    /// Runs the pass with `overlap(x, w)`, which is [`Scalar::overlap`] of the pass's input
    /// `x` and any template `w`.
    fn run(self, overlap: impl Fn(&[S; N], &[S; N]) -> S) -> Self::Output;
}

/// Runs `pass` with the overlap kernel for the input `x`, whose binary tail is `tail`
/// ([`Scalar::unit_overlap_tail`]; `None`: the dense [`Scalar::overlap`]).
///
/// The kernel is chosen once, so a pass over many templates branches on the tail's shape
/// once, not once per template, and each kernel's loop is compiled on its own.
#[inline(always)]
pub(crate) fn with_tail_kernel<S: Scalar, const N: usize, P: OverlapPass<S, N>>(
    tail: Option<BinaryTail>,
    x: &[S; N],
    pass: P,
) -> P::Output {
    let Some(tail) = tail else {
        return pass.run(|x, w| S::overlap(x, w));
    };
    debug_assert!(tail.dense <= N && x.iter().all(|&v| v >= S::ZERO && v <= S::ONE));
    debug_assert!(
        x[tail.dense.min(N)..]
            .iter()
            .all(|&v| v == S::ZERO || v == S::ONE)
    );
    let one = tail.one;
    match tail.dense.div_ceil(2) {
        0..=2 => pass.run(|x, w| prefix_overlap::<S, N, 4>(x, w, one)),
        3 => pass.run(|x, w| prefix_overlap::<S, N, 6>(x, w, one)),
        4 => pass.run(|x, w| prefix_overlap::<S, N, 8>(x, w, one)),
        5 => pass.run(|x, w| prefix_overlap::<S, N, 10>(x, w, one)),
        6 => pass.run(|x, w| prefix_overlap::<S, N, 12>(x, w, one)),
        7 => pass.run(|x, w| prefix_overlap::<S, N, 14>(x, w, one)),
        8 => pass.run(|x, w| prefix_overlap::<S, N, 16>(x, w, one)),
        _ => pass.run(|x, w| S::unit_total(S::unit_lanes(x, w))),
    }
}

/// The overlap of `x` and `w` from the [`Scalar::unit_lanes`] of their first `K` values (of
/// all `N` if `K > N`) and the template value at `one` if it lies past them.
#[inline(always)]
fn prefix_overlap<S: Scalar, const N: usize, const K: usize>(
    x: &[S; N],
    w: &[S; N],
    one: Option<usize>,
) -> S {
    let (mut sum, summed) = match (x.first_chunk::<K>(), w.first_chunk::<K>()) {
        (Some(x), Some(w)) => (S::unit_lanes(x, w), K),
        _ => (S::unit_lanes(x, w), N),
    };
    if let Some(i) = one.filter(|&i| i >= summed)
        && let Some(&v) = w.get(i)
    {
        S::unit_add(&mut sum, i, v);
    }
    S::unit_total(sum)
}

/// Where an input's *binary tail* begins: the values of the input from index `dense` on are 0,
/// except a 1 at `one` (if any). See [`Scalar::unit_overlap_tail`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BinaryTail {
    /// The number of leading values that are summed term by term.
    pub dense: usize,
    /// The index (at least `dense`) of the one 1 of the tail.
    pub one: Option<usize>,
}

impl BinaryTail {
    /// The longest binary tail of `x`: the suffix of zeros with at most one 1 in it.
    ///
    /// ```
    /// use falcon_core::scalar::BinaryTail;
    /// let x = [0.3_f32, 0.7, 0.0, 1.0, 0.0];
    /// assert_eq!(BinaryTail::of(&x), BinaryTail { dense: 2, one: Some(3) });
    /// assert_eq!(BinaryTail::of(&[1.0_f32, 1.0]), BinaryTail { dense: 1, one: Some(1) });
    /// ```
    pub fn of<S: Scalar>(x: &[S]) -> Self {
        let mut tail = Self {
            dense: x.len(),
            one: None,
        };
        while let Some(i) = tail.dense.checked_sub(1) {
            if x[i] == S::ZERO {
                tail.dense = i;
            } else if x[i] == S::ONE && tail.one.is_none() {
                tail = Self {
                    dense: i,
                    one: Some(i),
                };
            } else {
                break;
            }
        }
        tail
    }
}

impl Scalar for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const NAME: &'static str = "f32";
    type UnitSum = [f32; 4];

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
    fn halve(self) -> Self {
        self * 0.5
    }
    const HALVE_IS_A_SHIFT: bool = false;
    #[inline]
    fn sat_div(self, other: Self) -> Self {
        // A quotient that overflows (1 / (α + |w|) with a subnormal α and an empty template,
        // found by the `snapshot_decode` fuzz target) saturates too: an infinite inverse
        // denominator times an overlap of 0 would be NaN.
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
    /// The lanes of [`Scalar::overlap`], with each minimum taken as `x < w ? x : w` instead of
    /// `w < x ? w : x`. The two differ only in the sign of a zero (x = −0, w = +0), and a lane,
    /// which starts at +0, is the same either way. The form lets the compiler overwrite the
    /// freshly loaded weight instead of copying the input first (one instruction less per
    /// weight on a Cortex-M4F, which has no `vmin`).
    #[inline(always)]
    fn unit_lanes<const K: usize>(x: &[Self; K], w: &[Self; K]) -> [Self; 4] {
        Self::lanes(K, |i| if x[i] < w[i] { x[i] } else { w[i] })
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
        Self::lane_total(sum)
    }
}

#[cfg(feature = "fixed")]
mod fixed_point {
    use super::Scalar;
    use fixed::types::I16F16;

    /// Converts a wide raw value to the 32-bit raw representation, saturating.
    #[inline]
    fn saturate<T>(from_bits: fn(i32) -> T, wide: i64) -> T {
        from_bits(wide.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32)
    }

    /// The product of two raw I16F16 values, rounded to nearest (ties up) and saturated:
    /// `clamp((a·b + 2^15) >> 16)`, the definition, computed in 64 bits.
    #[inline]
    fn mul_round_wide(a: i32, b: i32) -> i32 {
        let wide = i64::from(a) * i64::from(b);
        saturate(|bits| bits, (wide + (1i64 << 15)) >> 16)
    }

    /// [`mul_round_wide`] on the target's fastest route.
    ///
    /// A Cortex-M0 (ARMv6-M) has no 32 × 32 → 64-bit multiply (`muls` keeps the low 32 bits),
    /// so a 64-bit product is a library call of some 40 instructions; there [`mul_round_split`]
    /// computes the same function from 32-bit products. ARMv6-M is told apart on stable Rust by
    /// its lack of 32-bit atomic read-modify-write instructions, which the other 32- and 64-bit
    /// targets (with a long multiply) have.
    #[inline]
    fn mul_round(a: i32, b: i32) -> i32 {
        if cfg!(target_has_atomic = "32") {
            mul_round_wide(a, b)
        } else {
            mul_round_split(a, b)
        }
    }

    /// [`mul_round_wide`] from 32-bit products for two non-negative operands (every weight,
    /// activity, choice value and confidence); negative ones take the 64-bit route. With
    /// a = a_h·2^16 + a_l and b = b_h·2^16 + b_l,
    ///
    /// (a·b + 2^15) >> 16 = a_h·b_h·2^16 + a_h·b_l + a_l·b_h + ((a_l·b_l + 2^15) >> 16)
    ///
    /// exactly (the part shifted out lies below 2^16), and every partial product is below 2^32.
    /// `tests::split_multiply_is_exact` compares it with the definition.
    #[inline]
    fn mul_round_split(a: i32, b: i32) -> i32 {
        if (a | b) < 0 {
            return mul_round_wide(a, b);
        }
        let (a, b) = (a as u32, b as u32);
        let (ah, al, bh, bl) = (a >> 16, a & 0xFFFF, b >> 16, b & 0xFFFF);
        // ≤ (2^16 − 1)² + 2^15 < 2^32.
        let low = (al * bl + 0x8000) >> 16;
        // One operand below 1: a_h·b_l + low ≤ (2^15 − 1)(2^16 − 1) + 2^16 − 1 < 2^31.
        if bh == 0 {
            return (ah * bl + low) as i32;
        }
        if ah == 0 {
            return (al * bh + low) as i32;
        }
        let high = ah * bh;
        if high >= 0x8000 {
            return i32::MAX;
        }
        // a_h, b_h < 2^15: each product is below 2^31, their sum below 2^32.
        let mid = ah * bl + al * bh;
        match (high << 16)
            .checked_add(mid)
            .and_then(|r| r.checked_add(low))
        {
            Some(r) if r <= i32::MAX as u32 => r as i32,
            _ => i32::MAX,
        }
    }

    /// The raw I16F16 value nearest to `value` (ties to even), saturated; NaN gives 0. This is
    /// `I16F16::saturating_from_num` (`tests::conversion_from_f32_is_the_crate_s`), computed on
    /// the bits with integer operations only: a core without an FPU converts every input with
    /// it.
    fn raw_from_f32(value: f32) -> i32 {
        let bits = value.to_bits();
        if bits <= 1.0f32.to_bits() {
            return raw_from_unit_bits(bits);
        }
        let negative = bits >> 31 != 0;
        let exponent = ((bits >> 23) & 0xFF) as i32;
        let fraction = bits & 0x7F_FFFF;
        if exponent == 0xFF && fraction != 0 {
            return 0; // NaN
        }
        // value = ±m·2^e, normal or subnormal; the raw value is m·2^(e + 16).
        let (m, e) = if exponent == 0 {
            (fraction, -149)
        } else {
            (fraction | 0x80_0000, exponent - 150)
        };
        let shift = e + 16;
        let magnitude: u32 = if shift >= 8 {
            // m ≥ 2^23 (normal), so m·2^shift ≥ 2^31: saturated (exactly 2^31 for −32768).
            if m == 0x80_0000 && shift == 8 {
                1 << 31
            } else {
                u32::MAX
            }
        } else if shift >= 0 {
            m << shift
        } else if shift < -25 {
            0 // below a quarter of the resolution
        } else {
            let s = (-shift) as u32;
            let (q, rem, half) = (m >> s, m & ((1 << s) - 1), 1 << (s - 1));
            q + u32::from(rem > half || (rem == half && q & 1 == 1))
        };
        if negative {
            if magnitude >= 1 << 31 {
                i32::MIN
            } else {
                -(magnitude as i32)
            }
        } else {
            i32::try_from(magnitude).unwrap_or(i32::MAX)
        }
    }

    /// The exact sum of `x_i ∧ w_i` for values in `[0, 1]` (raw: at most 2^16 each, fewer
    /// than 2^15 of them, so no overflow), as raw bits.
    ///
    /// Out of line: as a function of its own the kernel addresses the template from one base
    /// register and has every register to itself (inlined into the state pass, it spilled on
    /// a Cortex-M0: 433 against 408 instructions per node and step).
    #[inline(never)]
    fn unit_sum<const K: usize>(x: &[I16F16; K], w: &[I16F16; K]) -> i32 {
        debug_assert!(K < 32768);
        let mut sum = 0i32;
        for (a, b) in x.iter().zip(w) {
            debug_assert!(*a >= I16F16::ZERO && *a <= I16F16::ONE);
            debug_assert!(*b >= I16F16::ZERO && *b <= I16F16::ONE);
            sum = sum.wrapping_add(a.to_bits().min(b.to_bits()));
        }
        sum
    }

    /// [`raw_from_f32`] of the `f32` with the bits `bits` in `[+0, 1]`, every input value's
    /// range: round(v·2^16), ties to even, in a dozen integer instructions.
    #[inline]
    fn raw_from_unit_bits(bits: u32) -> i32 {
        debug_assert!(bits <= 1.0f32.to_bits());
        let exponent = bits >> 23;
        if exponent == 127 {
            return 1 << 16;
        }
        // v = m·2^(exponent − 150), so v·2^16 = m / 2^s. Below 2^-17 (s > 25) it rounds to 0;
        // subnormals are far below that.
        let s = 134 - exponent;
        if s > 25 {
            return 0;
        }
        let m = (bits & 0x7F_FFFF) | 0x80_0000;
        // Ties to even: add half a unit, less one unless the quotient is odd (m < 2^24, so no
        // overflow).
        let odd = (m >> s) & 1;
        ((m + (1 << (s - 1)) - 1 + odd) >> s) as i32
    }

    macro_rules! fixed_scalar {
        ($t:ty, $name:literal) => {
            impl Scalar for $t {
                const ZERO: Self = <$t>::ZERO;
                const ONE: Self = <$t>::ONE;
                const NAME: &'static str = $name;
                type UnitSum = i32;

                /// Rounds to nearest, ties to even, as `saturating_from_num`, computed on the
                /// bits with integer operations (no soft-float call on a core without an FPU).
                #[inline]
                fn from_f32(value: f32) -> Self {
                    <$t>::from_bits(raw_from_f32(value))
                }
                #[inline]
                fn to_f32(self) -> f32 {
                    self.to_num()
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
                    self.saturating_add(other)
                }
                #[inline]
                fn sat_sub(self, other: Self) -> Self {
                    self.saturating_sub(other)
                }
                /// Rounds to nearest (ties up). Truncation would bias every product down by Δ/2 on
                /// average, and template learning keeps minima, so such a bias accumulates.
                #[inline]
                fn sat_mul(self, other: Self) -> Self {
                    <$t>::from_bits(mul_round(self.to_bits(), other.to_bits()))
                }
                /// (2^15·y + 2^15) >> 16 = ⌊(y + 1)/2⌋, which never saturates.
                #[inline]
                fn halve(self) -> Self {
                    let y = self.to_bits();
                    <$t>::from_bits((y >> 1) + (y & 1))
                }
                const HALVE_IS_A_SHIFT: bool = true;
                /// Rounds to nearest; a zero divisor gives the largest value.
                #[inline]
                fn sat_div(self, other: Self) -> Self {
                    let d = i64::from(other.to_bits());
                    if d == 0 {
                        return <$t>::MAX;
                    }
                    let n = i64::from(self.to_bits()) << <$t>::FRAC_NBITS;
                    // Round half away from zero: add half the divisor with the quotient's sign.
                    let half = d.abs() / 2;
                    let rounded = if (n < 0) == (d < 0) {
                        n + half * d.signum()
                    } else {
                        n - half * d.signum()
                    };
                    saturate(<$t>::from_bits, rounded / d)
                }
                #[inline]
                fn exp(self) -> Self {
                    Self::from_f32(libm::expf(self.to_f32()))
                }
                /// The exact raw sum, in one accumulator (an out-of-line kernel per length).
                #[inline]
                fn unit_lanes<const K: usize>(x: &[Self; K], w: &[Self; K]) -> i32 {
                    unit_sum(x, w)
                }
                #[inline]
                fn unit_add(sum: &mut i32, _: usize, v: Self) {
                    *sum = sum.wrapping_add(v.to_bits());
                }
                #[inline]
                fn unit_total(sum: i32) -> Self {
                    <$t>::from_bits(sum)
                }
            }
        };
    }
    fixed_scalar!(I16F16, "I16F16");

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn saturates_instead_of_panicking() {
            let big = I16F16::MAX;
            assert_eq!(big.sat_add(I16F16::ONE), I16F16::MAX);
            assert_eq!(I16F16::MIN.sat_sub(I16F16::ONE), I16F16::MIN);
            assert_eq!(big.sat_mul(big), I16F16::MAX);
            assert_eq!(I16F16::ONE.sat_div(I16F16::ZERO), I16F16::MAX);
            assert_eq!(big.sat_div(I16F16::DELTA), I16F16::MAX);
            assert_eq!(I16F16::from_f32(f32::NAN), I16F16::ZERO);
            assert_eq!(I16F16::from_f32(f32::INFINITY), I16F16::MAX);
            assert_eq!(I16F16::from_f32(1.0), I16F16::ONE);
            assert_eq!(I16F16::from_f32(1e9).exp(), I16F16::MAX);
        }

        #[test]
        fn conversion_from_f32_is_the_crate_s() {
            let reference = |v: f32| {
                if v.is_nan() {
                    0
                } else {
                    I16F16::saturating_from_num(v).to_bits()
                }
            };
            let check = |bits: u32| {
                let v = f32::from_bits(bits);
                assert_eq!(raw_from_f32(v), reference(v), "{v:e} ({bits:#x})");
            };
            // Every exponent, with fractions around the rounding points (ties, ±1 unit).
            for sign in [0, 1u32 << 31] {
                for exponent in 0..=255u32 {
                    for low in 0..64u32 {
                        for high in [0, 1, 0x3F_0000, 0x40_0000, 0x7F_0000] {
                            let fraction = (high | low | (low << 7) | (low << 13)) & 0x7F_FFFF;
                            check(sign | exponent << 23 | fraction);
                            check(sign | exponent << 23 | (0x7F_FFFF - fraction));
                        }
                    }
                }
            }
            // A stride through every bit pattern.
            for bits in (0..=u32::MAX).step_by(9973) {
                check(bits);
            }
            // Every value of [0, 1] near the resolution's ties.
            for raw in 0..=65536u32 {
                let v = raw as f32 / 65536.0;
                for d in -3i32..=3 {
                    check(v.to_bits().wrapping_add_signed(d));
                    check((v + 0.5 / 65536.0).to_bits().wrapping_add_signed(d));
                }
            }
        }

        #[test]
        fn halving_is_the_product_by_one_half() {
            let half = I16F16::from_f32(0.5);
            let edges = [
                i32::MIN,
                i32::MIN + 1,
                -65537,
                -3,
                -2,
                -1,
                0,
                1,
                2,
                3,
                65535,
                65536,
            ];
            let more = [65537, 1 << 20, i32::MAX - 1, i32::MAX];
            let stride = (i32::MIN..=i32::MAX).step_by(65_521);
            for y in edges.into_iter().chain(more).chain(stride) {
                let y = I16F16::from_bits(y);
                assert_eq!(y.halve(), half.sat_mul(y), "{y:?}");
                assert_eq!(y.halve(), y.sat_mul(half), "{y:?}");
            }
            for v in [0.0f32, 1e-30, 0.3, 1.0, 6.25, 1e30] {
                assert_eq!(v.halve().to_bits(), 0.5f32.sat_mul(v).to_bits());
            }
        }

        #[test]
        fn split_multiply_is_exact() {
            let mut edges = std::vec::Vec::new();
            for base in [
                0i32,
                1 << 15,
                1 << 16,
                1 << 17,
                1 << 20,
                1 << 24,
                1 << 30,
                i32::MAX,
            ] {
                for d in -3..=3 {
                    edges.push(base.saturating_add(d));
                    edges.push(base.saturating_sub(d).wrapping_neg());
                }
            }
            edges.push(i32::MIN);
            for &a in &edges {
                for &b in &edges {
                    assert_eq!(mul_round_split(a, b), mul_round_wide(a, b), "{a} * {b}");
                }
            }
            let mut seed = 12345u64;
            for _ in 0..2_000_000 {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let (a, b) = ((seed >> 32) as i32, seed as i32);
                // Every magnitude, from 1 bit to 31.
                let (a, b) = (a >> (seed >> 59), b >> ((seed >> 54) & 31));
                assert_eq!(mul_round_split(a, b), mul_round_wide(a, b), "{a} * {b}");
            }
            // The operation itself, on whichever route the target takes.
            let half = I16F16::from_f32(0.5);
            assert_eq!(I16F16::from_bits(3).sat_mul(half), I16F16::from_bits(2));
            assert_eq!(I16F16::MAX.sat_mul(I16F16::MAX), I16F16::MAX);
        }

        #[test]
        fn resolution_and_exact_sums() {
            let w = [
                I16F16::from_f32(0.25),
                I16F16::from_f32(1.0 / 3.0),
                I16F16::ONE,
            ];
            // 1/3 rounds to the nearest multiple of 2^-16.
            assert!((w[1].to_f32() - 1.0 / 3.0).abs() <= 0.5 / 65536.0);
            let norm = I16F16::norm(&w);
            assert_eq!(norm, w[0] + w[1] + w[2]);
            assert!(I16F16::ratio_at_least(
                I16F16::from_f32(0.5),
                I16F16::ONE,
                I16F16::from_f32(0.5)
            ));
            assert!(!I16F16::ratio_at_least(
                I16F16::from_f32(0.49),
                I16F16::ONE,
                I16F16::from_f32(0.5)
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{BinaryTail, Scalar};
    use crate::policy::uniform01;
    use rand_core::{Rng, SeedableRng};

    /// Checks [`Scalar::unit_overlap_tail`] against [`Scalar::overlap`] on random inputs of
    /// length `N` in `[0, 1]` with binary tails of every shape (zeros of both signs, ones, and
    /// fractions before them) and random templates; returns the cases with a one in the tail.
    fn check_tails<const N: usize>(rng: &mut rand_pcg::Pcg32) -> usize {
        let mut with_one = 0;
        for _ in 0..500 {
            let dense = (rng.next_u32() as usize) % (N + 1);
            let (mut x, mut w) = ([0.0f32; N], [0.0f32; N]);
            for (i, (xi, wi)) in x.iter_mut().zip(w.iter_mut()).enumerate() {
                *xi = match (i < dense, rng.next_u32() % 4) {
                    (_, 0) => 1.0,
                    (true, _) => uniform01(rng),
                    (false, 1) => -0.0,
                    (false, _) => 0.0,
                };
                *wi = match rng.next_u32() % 6 {
                    0 => 0.0,
                    1 => 1.0,
                    _ => uniform01(rng),
                };
            }
            let tail = BinaryTail::of(&x);
            assert!(x[tail.dense..].iter().all(|&v| v == 0.0 || v == 1.0));
            assert!(x[tail.dense..].iter().filter(|&&v| v == 1.0).count() <= 1);
            with_one += usize::from(tail.one.is_some());
            let dense = f32::overlap(&x, &w);
            assert_eq!(
                f32::unit_overlap_tail(&x, &w, tail).to_bits(),
                dense.to_bits()
            );
            #[cfg(feature = "fixed")]
            {
                use fixed::types::I16F16;
                let (fx, fw) = (x.map(I16F16::from_f32), w.map(I16F16::from_f32));
                let tail = BinaryTail::of(&fx);
                let dense = I16F16::overlap(&fx, &fw);
                assert_eq!(I16F16::unit_overlap_tail(&fx, &fw, tail), dense);
            }
        }
        with_one
    }

    #[test]
    fn binary_tail_overlap_is_the_dense_overlap_bit_for_bit() {
        let mut rng = rand_pcg::Pcg32::seed_from_u64(7);
        let r = &mut rng;
        let with_one = check_tails::<0>(r)
            + check_tails::<1>(r)
            + check_tails::<3>(r)
            + check_tails::<4>(r)
            + check_tails::<5>(r)
            + check_tails::<8>(r)
            + check_tails::<11>(r)
            + check_tails::<16>(r)
            + check_tails::<17>(r)
            + check_tails::<18>(r)
            + check_tails::<25>(r)
            + check_tails::<40>(r);
        assert!(with_one > 3000, "{with_one} cases with a one in the tail");
    }

    #[test]
    fn overlap_and_norm_of_complement_coded_vectors() {
        let x = [0.25f32, 0.75, 1.0, 0.0];
        let w = [0.5f32, 0.5, 0.5, 0.5];
        // min = (0.25, 0.5, 0.5, 0.0) -> 1.25; |w| = 2
        assert_eq!(f32::overlap(&x, &w), 1.25);
        assert_eq!(f32::norm(&w), 2.0);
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
        assert_eq!(1.0f32.sat_div(1e-40), f32::MAX);
        assert_eq!(0.0f32.sat_mul(1.0f32.sat_div(1e-40)), 0.0);
        assert_eq!(f32::from_f32(f32::NAN), 0.0);
        assert_eq!(1.5f32.clamp01(), 1.0);
        assert_eq!((-0.5f32).clamp01(), 0.0);
    }
}
