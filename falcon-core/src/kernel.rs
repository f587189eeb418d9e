//! The binary-tail kernels of the state pass (`docs/algorithm.md` §3, "work per step"), private
//! to the crate.
//!
//! An input's *binary tail* is its longest suffix of zeros with at most one 1 in it, as a
//! one-hot field makes (the minefield's 8 bearing values). For an input `x` with values in
//! `[0, 1]` and any template `w` with values in `[0, 1]`, the overlap `|x ∧ w|` equals the sum
//! over the leading values up to the next even length from the tail's start (at least 4), plus
//! the one template value at the tail's 1 if it lies past them:
//!
//! - a zero input contributes `0 ∧ w = 0` to its lane, and adding a zero leaves a lane
//!   unchanged (for `f32` too: a lane starts at +0 and adding ±0 to it is exact);
//! - an input of 1 contributes `1 ∧ w = w`;
//! - the one's template value is added to its lane (index mod 4) after that lane's other
//!   terms, which all have lower indices, as `scalar::sum::lane_sum` adds them.
//!
//! So [`tail_overlap`] and every kernel [`with_tail_kernel`] hands out are bit for bit
//! [`crate::Scalar::overlap`]. The prefix has an even length so that its kernel has a length
//! known at compile time (unrolled, its inputs in registers); the seven kernels of 4, 6, .., 16
//! values cover every tail that begins within 16 values. A tail that begins later saves
//! nothing and takes the whole-vector kernel.

use crate::scalar::Scalar;

/// Where an input's binary tail begins: the values from index `dense` on are 0, except a 1 at
/// `one` (if any).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct BinaryTail {
    /// The number of leading values that are summed term by term.
    pub(crate) dense: usize,
    /// The index (at least `dense`) of the one 1 of the tail.
    pub(crate) one: Option<usize>,
}

impl BinaryTail {
    /// The longest binary tail of `x`: the suffix of zeros with at most one 1 in it.
    pub(crate) fn of<S: Scalar>(x: &[S]) -> Self {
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

/// A computation over many templates that takes its overlap kernel as an argument: see
/// [`with_tail_kernel`].
pub(crate) trait OverlapPass<S: Scalar, const N: usize> {
    /// What the pass returns.
    type Output;
    /// Runs the pass with `overlap(x, w)`, which is [`Scalar::overlap`] of the pass's input
    /// `x` and any template `w`.
    fn run(self, overlap: impl Fn(&[S; N], &[S; N]) -> S) -> Self::Output;
}

/// Runs `pass` with the overlap kernel for the input `x`, whose binary tail is `tail` (`None`:
/// the dense [`Scalar::overlap`], for an input not known to lie in `[0, 1]`).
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

/// Whether every value of `x` lies in `[0, 1]`, as the templates' do, so that the tail kernels
/// apply (inputs that came through [`crate::field`] always do).
#[inline]
pub(crate) fn in_unit_range<S: Scalar>(x: &[S]) -> bool {
    x.len() < 32768 && x.iter().all(|&v| v >= S::ZERO && v <= S::ONE)
}

/// The overlap of `x` and `w` from the `unit_lanes` kernel of their first
/// `K` values (of all `N` if `K > N`) and the template value at `one` if it lies past them.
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

#[cfg(test)]
mod tests {
    use super::BinaryTail;
    use crate::policy::uniform01;
    use crate::scalar::Scalar;
    use rand_core::{Rng, SeedableRng};

    /// [`Scalar::overlap`] of an input `x` with values in `[0, 1]` whose binary tail is `tail` and
    /// a template `w` with values in `[0, 1]` (see the module docs): one overlap through
    /// [`with_tail_kernel`].
    fn tail_overlap<S: Scalar, const N: usize>(x: &[S; N], w: &[S; N], tail: BinaryTail) -> S {
        /// One overlap as an [`super::OverlapPass`].
        struct One<'a, S, const N: usize>(&'a [S; N], &'a [S; N]);
        impl<S: Scalar, const N: usize> super::OverlapPass<S, N> for One<'_, S, N> {
            type Output = S;
            #[inline(always)]
            fn run(self, overlap: impl Fn(&[S; N], &[S; N]) -> S) -> S {
                overlap(self.0, self.1)
            }
        }
        super::with_tail_kernel(Some(tail), x, One(x, w))
    }

    #[test]
    fn binary_tails() {
        let x = [0.3_f32, 0.7, 0.0, 1.0, 0.0];
        assert_eq!(
            BinaryTail::of(&x),
            BinaryTail {
                dense: 2,
                one: Some(3)
            }
        );
        assert_eq!(
            BinaryTail::of(&[1.0_f32, 1.0]),
            BinaryTail {
                dense: 1,
                one: Some(1)
            }
        );
        assert_eq!(
            BinaryTail::of(&[0.5_f32, 0.0, 0.0]),
            BinaryTail {
                dense: 1,
                one: None
            }
        );
    }

    /// Checks [`tail_overlap`] against [`Scalar::overlap`] on random inputs of length `N` in
    /// `[0, 1]` with binary tails of every shape (zeros of both signs, ones, and fractions
    /// before them) and random templates; returns the cases with a one in the tail.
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
            assert_eq!(tail_overlap(&x, &w, tail).to_bits(), dense.to_bits());
            #[cfg(feature = "fixed")]
            {
                use fixed::types::I16F16;
                let (fx, fw) = (x.map(I16F16::from_f32), w.map(I16F16::from_f32));
                let tail = BinaryTail::of(&fx);
                let dense = I16F16::overlap(&fx, &fw);
                assert_eq!(tail_overlap(&fx, &fw, tail), dense);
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
}
