//! How far apart two numbers may be before a difference is a discrepancy, and how close a
//! decision may sit to its boundary before either side of it is a legitimate outcome.
//!
//! The constants are sized for the `f32` core against the `f64` reference (u = 2⁻²⁴ ≈ 6e-8 is
//! the unit roundoff of `f32`); [`Tolerances`] carries the ones the near-tie replay needs, so
//! that another pair of implementations (the fixed-point core against the `f32` core, in the
//! fuzz target) can give its own.

/// Two choice values closer than this are a near-tie: `f32` and `f64` may order them differently.
///
/// A choice value is a sum of at most 25 products and quotients of values in `[0, 1]` divided by
/// α + |w| (Eq. 1, docs/algorithm.md §3); its `f32` relative rounding error is bounded by about
/// 25 · 2⁻²⁴ ≈ 1.5e-6, and T ≤ 1. The tolerance leaves a factor of about 7 over that bound.
pub const CHOICE_TOLERANCE: f64 = 1e-5;

/// A match value closer than this to the vigilance it is tested against is a near-tie.
///
/// m = |x ∧ w| / |x| (Eq. 3, §4) is a quotient of two sums of at most 18 values; its `f32` error
/// is bounded by about 37 · 2⁻²⁴ ≈ 2.2e-6 (m ≤ 1), and the vigilance itself is the same `f32`
/// value on both sides. Factor of about 4 over the bound.
pub const MATCH_TOLERANCE: f64 = 1e-5;

/// Two confidences closer than this are a near-tie of the eviction order.
///
/// A confidence is decayed at every step (c ← c − δc) and reinforced or penalized on some (§8):
/// each update rounds once or twice in `f32`, so after N steps the error grows like √N · 2⁻²⁴ (a
/// few 1e-6 after 10⁴ steps; worst case N · 6e-8). 1e-4 covers 1,600 steps of worst-case growth
/// and any realistic run.
pub const CONFIDENCE_TOLERANCE: f64 = 1e-4;

/// Tolerance on a state overlap |a ∧ b| of two templates (the closeness of the redundancy
/// capacity policy, §8).
///
/// An overlap is a sum of at most 18 minima of values in `[0, 1]` that are exact on both sides
/// (fuzzy AND only selects values), so only the summation rounds in `f32`: at most 18 · 2⁻²⁴ ·
/// 18 ≈ 2e-5 for sums up to 18, and the values are mostly exact. 1e-4 leaves a factor of 5.
pub const OVERLAP_TOLERANCE: f64 = 1e-4;

/// Two Q values closer than this are a near-tie of the greedy choice; also the tolerance on Q,
/// Q_new and every template value.
///
/// Q is read from a reward template that holds a TD estimate Q_new (§6.4): about four roundings
/// per update (≈ 2.4e-7 relative), and each update starts from earlier estimates (the cached Q
/// and the next-state value M), so the errors propagate along the bootstrapping chains, damped by
/// α(1 − Q) and αγ. Factor 20 over the largest difference measured on the minefield (5e-7).
pub const Q_TOLERANCE: f64 = 1e-5;

/// The tolerances of the near-tie replay ([`crate::lockstep::replay`]): how close to its
/// boundary each decision of a search may lie for both of its outcomes to be legitimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Two choice values closer than this may come in either order.
    pub choice: f64,
    /// A match value this close to its vigilance may pass or fail, per channel.
    pub matching: [f64; 3],
    /// Two confidences this close may come in either order.
    pub confidence: f64,
    /// Two state overlaps this close may come in either order (the redundancy policy).
    pub overlap: f64,
    /// Per channel, whether both sides present the same input bit for bit (a given input);
    /// `false` for an input each side computes itself, as TD-FALCON's reward field
    /// (Q_new, 1 − Q_new). A perfect match against a vigilance of 1 is a near-tie only on a
    /// channel whose input is not exact or whose templates round (β < 1).
    pub exact_inputs: [bool; 3],
}

impl Tolerances {
    /// The `f32` core against the `f64` reference: the constants of this module.
    pub const F32_AGAINST_F64: Self = Self {
        choice: CHOICE_TOLERANCE,
        matching: [MATCH_TOLERANCE; 3],
        confidence: CONFIDENCE_TOLERANCE,
        overlap: OVERLAP_TOLERANCE,
        exact_inputs: [true; 3],
    };
}
