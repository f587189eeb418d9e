//! `I16F16` (feature `fixed`): the scalar for cores without an FPU; its precision contract is
//! in the [parent module](super#precision-contract-of-i16f16).

use fixed::types::I16F16;

use super::Scalar;
use super::sum::Kernel;

/// Converts a wide raw value to the 32-bit raw representation, saturating.
#[inline]
fn saturate(wide: i64) -> i32 {
    wide.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
}

/// The product of two raw I16F16 values, rounded to nearest (ties up) and saturated:
/// `clamp((a·b + 2^15) >> 16)`, the definition, computed in 64 bits.
#[inline]
fn mul_round_wide(a: i32, b: i32) -> i32 {
    let wide = i64::from(a) * i64::from(b);
    saturate((wide + (1i64 << 15)) >> 16)
}

/// [`mul_round_wide`] on the target's fastest route.
///
/// A Cortex-M0 (ARMv6-M) has no 32 × 32 → 64-bit multiply (`muls` keeps the low 32 bits), so a
/// 64-bit product is a library call of some 40 instructions; there [`mul_round_split`] computes
/// the same function from 32-bit products. ARMv6-M is told apart on stable Rust by its lack of
/// 32-bit atomic read-modify-write instructions, which the other 32- and 64-bit targets (with a
/// long multiply) have.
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

/// The raw I16F16 value nearest to the `f32` with the bits `bits` in `[+0, 1]`, every input
/// value's range: round(v·2^16), ties to even, in a dozen integer instructions (a core without
/// an FPU converts every input with it). Equal to `I16F16::saturating_from_num`
/// (`tests::conversion_from_f32_is_the_crate_s`), which converts every other value.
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

/// [`Scalar::from_f32`]: values in `[+0, 1]` (every input) take an integer-only route. A
/// function of its own: inlined into the input loops, it made them spill on a Cortex-M0.
fn convert(value: f32) -> I16F16 {
    let bits = value.to_bits();
    if bits <= 1.0f32.to_bits() {
        I16F16::from_bits(raw_from_unit_bits(bits))
    } else {
        from_other_f32(value)
    }
}

/// [`Scalar::from_f32`] of a value outside `[+0, 1]` (rare: parameters, never an input).
#[inline(never)]
fn from_other_f32(value: f32) -> I16F16 {
    if value.to_bits() & 0x7FFF_FFFF > 0x7F80_0000 {
        I16F16::ZERO // NaN
    } else {
        I16F16::saturating_from_num(value)
    }
}

/// The exact sum of `x_i ∧ w_i` for values in `[0, 1]` (raw: at most 2^16 each, fewer than
/// 2^15 of them, so no overflow), as raw bits.
///
/// Out of line: as a function of its own the kernel addresses the template from one base
/// register and has every register to itself (inlined into the state pass, it spilled on a
/// Cortex-M0).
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

#[cfg_attr(docsrs, doc(cfg(feature = "fixed")))]
impl Scalar for I16F16 {
    const ZERO: Self = I16F16::ZERO;
    const ONE: Self = I16F16::ONE;
    const NAME: &'static str = "I16F16";

    /// Rounds to nearest, ties to even, as `saturating_from_num`; NaN gives 0.
    #[inline]
    fn from_f32(value: f32) -> Self {
        convert(value)
    }
    #[inline]
    fn to_f32(self) -> f32 {
        self.to_num()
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
        I16F16::from_bits(mul_round(self.to_bits(), other.to_bits()))
    }
    /// Rounds to nearest; a zero divisor gives the largest value.
    #[inline]
    fn sat_div(self, other: Self) -> Self {
        let d = i64::from(other.to_bits());
        if d == 0 {
            return I16F16::MAX;
        }
        let n = i64::from(self.to_bits()) << I16F16::FRAC_NBITS;
        // Round half away from zero: add half the divisor with the quotient's sign.
        let half = d.abs() / 2;
        let rounded = if (n < 0) == (d < 0) {
            n + half * d.signum()
        } else {
            n - half * d.signum()
        };
        I16F16::from_bits(saturate(rounded / d))
    }
    #[inline]
    fn exp(self) -> Self {
        Self::from_f32(libm::expf(self.to_f32()))
    }
}

impl Kernel for I16F16 {
    type UnitSum = i32;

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
        I16F16::from_bits(sum)
    }
    const HALVE_IS_A_SHIFT: bool = true;
    /// (2^15·y + 2^15) >> 16 = ⌊(y + 1)/2⌋, which never saturates.
    #[inline]
    fn halve(self) -> Self {
        let y = self.to_bits();
        I16F16::from_bits((y >> 1) + (y & 1))
    }
}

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
        assert_eq!(I16F16::from_f32(-f32::NAN), I16F16::ZERO);
        assert_eq!(I16F16::from_f32(f32::INFINITY), I16F16::MAX);
        assert_eq!(I16F16::from_f32(f32::NEG_INFINITY), I16F16::MIN);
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
            assert_eq!(
                I16F16::from_f32(v).to_bits(),
                reference(v),
                "{v:e} ({bits:#x})"
            );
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
