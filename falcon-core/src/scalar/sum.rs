//! The order of the sums over a field, and the kernel hooks of each scalar type.
//!
//! Contract: every kernel returns exactly the value of the definition it stands for, bit for bit:
//!
//! - [`lane_sum`] is *the* order of a sum over a field: four interleaved lanes (element i goes
//!   to lane i mod 4, in increasing i), added as (l0 + l1) + (l2 + l3). [`Scalar::norm`] and
//!   [`Scalar::overlap`] are defined by it, so a template that contains the input gives
//!   |x ∧ w| = |x| exactly and a stored pattern resonates with its own node even at vigilance 1.
//! - [`Kernel`] holds the per-type hooks: the overlap of two vectors of values in `[0, 1]`
//!   ([`Kernel::unit_lanes`], which for `I16F16` is one exact integer sum instead of saturating
//!   lanes) and halving (a shift for fixed point). `crate::kernel` builds the binary-tail
//!   kernels of the state pass on them.
//!
//! `Kernel` is the sealed supertrait of [`Scalar`]: users can neither name nor implement it.
//! What each kernel costs on the devices is in `docs/performance.md`.

use super::Scalar;

/// The kernel hooks of a scalar type (see the module docs): the sealed supertrait of
/// [`Scalar`], private to the crate.
pub(crate) trait Kernel: Copy {
    /// The running sum of a [`Kernel::unit_lanes`] overlap: the four lanes of [`lanes`] for
    /// `f32`, one exact integer for `I16F16`.
    type UnitSum: Copy;

    /// The partial overlap (see [`lanes`]) of two vectors whose values all lie in `[0, 1]`, of
    /// a length known at compile time (below 32768).
    ///
    /// Such terms sum to less than the range of either type, so a saturating sum of them never
    /// saturates: for `I16F16` the sum is exact integer addition, which does not depend on the
    /// order of the terms. `f32` keeps the four-lane order, on which its rounding depends.
    fn unit_lanes<const K: usize>(x: &[Self; K], w: &[Self; K]) -> Self::UnitSum;

    /// Adds the term `v` of index `i` (after every term of a lower index of its lane).
    fn unit_add(sum: &mut Self::UnitSum, i: usize, v: Self);

    /// The value of a [`Kernel::UnitSum`] (for `f32`, the lanes added as in [`lane_total`]).
    fn unit_total(sum: Self::UnitSum) -> Self;

    /// Whether [`Kernel::halve`] is cheaper than a product: a shift for fixed point, a product
    /// itself for `f32`.
    const HALVE_IS_A_SHIFT: bool;

    /// One half of `self`: exactly `self.sat_mul(one half)`.
    fn halve(self) -> Self;
}

/// The sum of `term(0) .. term(n - 1)` in the four-lane order (see the module docs).
#[inline(always)]
pub(crate) fn lane_sum<S: Scalar>(n: usize, term: impl Fn(usize) -> S) -> S {
    lane_total(lanes(n, term))
}

/// The four lanes of [`lane_sum`] before they are added: lane k holds the terms of the
/// indices i ≡ k (mod 4), added in increasing order.
#[inline(always)]
pub(crate) fn lanes<S: Scalar>(n: usize, term: impl Fn(usize) -> S) -> [S; 4] {
    let mut l = [S::ZERO; 4];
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
pub(crate) fn lane_total<S: Scalar>(l: [S; 4]) -> S {
    l[0].sat_add(l[1]).sat_add(l[2].sat_add(l[3]))
}
