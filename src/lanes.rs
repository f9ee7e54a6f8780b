//! Four-lane elementary functions without libm, for the passes that work on
//! four particles at a time with `wide`'s f64x4 (docs/performance.md): e^x - 1
//! and the pieces x^0.687 (`physics::drag`) shares with it, ln, and sin and
//! cos of whole turns. Only additions,
//! multiplications, divisions and bit operations, no fused multiply-add, so
//! the bits are the same on every x86-64 and for every lane; each function
//! states its error against libm, measured by its test. A foundation every
//! folder may use.

use bytemuck::cast;
use wide::{f64x4, i64x4, u64x4, CmpGt};

/// 1.5 * 2^52: adding it to |y| < 2^51 rounds y to the nearest integer,
/// held in the low bits of the sum (x86-64's baseline has no rounding
/// instruction).
pub const ROUND: f64 = 6_755_399_441_055_744.0;

/// e^r - 1 for |r| <= ln2/2 = 0.347: r (1 + r/2 + ... + r^12/13!), whose
/// truncation leaves less than 1e-17.
#[inline(always)]
pub fn exp_m1_reduced(r: f64x4) -> f64x4 {
    let mut p = f64x4::splat(1.0 / 6_227_020_800.0);
    for k in [
        479_001_600.0,
        39_916_800.0,
        3_628_800.0,
        362_880.0,
        40_320.0,
        5040.0,
        720.0,
        120.0,
        24.0,
        6.0,
        2.0,
        1.0,
    ] {
        p = p * r + f64x4::splat(1.0 / k);
    }
    r * p
}

/// v 2^n, n the integers held by `rounded` = n + ROUND (see `ROUND`): n is
/// added to v's exponent field (v and the result normal). `rounded` and
/// ROUND share their exponent, so their bits differ by n.
#[inline(always)]
pub fn times_power_of_two(v: f64x4, rounded: f64x4) -> f64x4 {
    let n = cast::<_, i64x4>(rounded) - cast::<_, i64x4>(f64x4::splat(ROUND));
    cast(cast::<_, i64x4>(v) + (n << 52))
}

/// e^x - 1 for x <= 0, four lanes at a time, within 5e-16 (2 ulp) of
/// libm's expm1 (test `exp_m1_is_within_its_bound`); libm's expm1 was a
/// twentieth of a step. |x| <= ln2/2: the series of `exp_m1_reduced`; else
/// 2^n e^r - 1 (|r| <= ln2/2), where e^x <= 0.71 leaves at most two bits to
/// the subtraction. x below -700 gives -1, which e^x - 1 rounds to there.
#[inline(always)]
pub fn exp_m1(x: f64x4) -> f64x4 {
    let x = x.max(f64x4::splat(-700.0));
    let small = x.cmp_gt(f64x4::splat(-0.5 * std::f64::consts::LN_2));
    let shifted = x * f64x4::splat(std::f64::consts::LOG2_E) + f64x4::splat(ROUND);
    let n = small.blend(f64x4::ZERO, shifted - f64x4::splat(ROUND));
    // r = x - n ln2 with ln2 in two parts (the high one exact times n < 2^11).
    let r = (x - n * f64x4::splat(LN2_HI)) - n * f64x4::splat(LN2_LO);
    let em1_r = exp_m1_reduced(r);
    let scaled = times_power_of_two(
        em1_r + f64x4::ONE,
        small.blend(f64x4::splat(ROUND), shifted),
    );
    small.blend(em1_r, scaled - f64x4::ONE)
}

/// x = 2^e m with m in [1/sqrt 2, sqrt 2), as (e, ln m), for normal x > 0,
/// four lanes at a time: e from the exponent bits, ln m = 2 atanh s with s =
/// (m - 1)/(m + 1), |s| <= 0.1716, whose series to s^19 leaves less than
/// 1e-17. The pieces of [`ln`] and of the drag's x^0.687, which keeps them
/// apart to carry e exactly.
#[inline(always)]
pub fn log_parts(x: f64x4) -> (f64x4, f64x4) {
    let bits: u64x4 = cast(x);
    // Exponent: the biased exponent, then unbiased.
    let e = small_integers(bits >> 52) - f64x4::splat(1023.0);
    let m: f64x4 =
        cast((bits & u64x4::splat(0x000F_FFFF_FFFF_FFFF)) | u64x4::splat(0x3FF0_0000_0000_0000));
    let big = m.cmp_gt(f64x4::splat(std::f64::consts::SQRT_2));
    let m = big.blend(m * f64x4::splat(0.5), m);
    let e = big.blend(e + f64x4::ONE, e);
    let s = (m - f64x4::ONE) / (m + f64x4::ONE);
    let s2 = s * s;
    let mut series = f64x4::splat(1.0 / 19.0);
    for k in [17.0, 15.0, 13.0, 11.0, 9.0, 7.0, 5.0, 3.0, 1.0] {
        series = series * s2 + f64x4::splat(1.0 / k);
    }
    (e, f64x4::splat(2.0) * s * series)
}

/// Integers k < 2^52 as floats, exactly: under the bits of 2^52 they are
/// 2^52 + k, from which 2^52 is subtracted (x86-64's baseline has no
/// conversion of packed 64-bit integers).
#[inline(always)]
pub fn small_integers(k: u64x4) -> f64x4 {
    let two52 = 4_503_599_627_370_496.0;
    cast::<_, f64x4>(k | cast::<_, u64x4>(f64x4::splat(two52))) - f64x4::splat(two52)
}

/// ln x for normal x > 0, four lanes at a time, within 4.5e-16 (2 ulp) of libm's ln
/// for x in [2^-33, 1] (test `ln_is_within_its_bound`): e ln2 (ln2 in two
/// parts, the high one exact times e) plus ln m of [`log_parts`].
#[inline(always)]
pub fn ln(x: f64x4) -> f64x4 {
    let (e, ln_m) = log_parts(x);
    e * f64x4::splat(LN2_HI) + (e * f64x4::splat(LN2_LO) + ln_m)
}

/// sin and cos of 2 pi t, to within 6e-16 (a few ulp) for t in [0, 1), the
/// box fractions of wrapped positions, four lanes at a time: reduced to the
/// nearest quarter turn, where |2 pi r| <= pi/4, and Taylor polynomials to
/// z^15 and z^16, whose truncation is below 1e-16 there. Cheaper than libm's
/// sincos, which was a tenth of a correlated step; the last bits differ
/// from libm's. Lanes are independent: a lane's result does not depend on
/// the others.
#[inline(always)]
pub fn sin_cos_turns(t: f64x4) -> (f64x4, f64x4) {
    // The nearest quarter turn q, held in the low bits of `shifted`.
    let shifted = f64x4::splat(4.0) * t + f64x4::splat(ROUND);
    let q = shifted - f64x4::splat(ROUND);
    let z = (t - f64x4::splat(0.25) * q) * f64x4::splat(std::f64::consts::TAU);
    let z2 = z * z;
    let mut s = f64x4::splat(-1.0 / 1_307_674_368_000.0);
    for k in [
        6_227_020_800.0,
        -39_916_800.0,
        362_880.0,
        -5040.0,
        120.0,
        -6.0,
        1.0,
    ] {
        s = s * z2 + f64x4::splat(1.0 / k);
    }
    let s = z * s;
    let mut c = f64x4::splat(1.0 / 20_922_789_888_000.0);
    for k in [
        -87_178_291_200.0,
        479_001_600.0,
        -3_628_800.0,
        40_320.0,
        -720.0,
        24.0,
        -2.0,
        1.0,
    ] {
        c = c * z2 + f64x4::splat(1.0 / k);
    }
    // Quadrant q mod 4 from the low bits: 0 (s, c), 1 (c, -s), 2 (-s, -c), 3 (-c, s).
    let qbits: u64x4 = cast(shifted);
    let odd: f64x4 = cast((qbits & u64x4::splat(1)).cmp_eq(u64x4::splat(1)));
    let (sin, cos) = (odd.blend(c, s), odd.blend(s, c));
    let sin_sign = (qbits & u64x4::splat(2)) << 62;
    let cos_sign = ((qbits ^ (qbits >> 1)) & u64x4::splat(1)) << 63;
    (
        cast(cast::<_, u64x4>(sin) ^ sin_sign),
        cast(cast::<_, u64x4>(cos) ^ cos_sign),
    )
}

/// ln 2 in two parts: 0.693145751953125 (exact in 24 bits) and the rest.
const LN2_HI: f64 = 0.693_145_751_953_125;
const LN2_LO: f64 = 1.428_606_820_309_417_3e-6;

/// The largest error of the four-lane `lanes` against `exact` over `xs`,
/// relative (absolute where `exact` is 0), four points at a time.
#[cfg(test)]
pub(crate) fn largest_relative_error(
    xs: &[f64],
    lanes: impl Fn(f64x4) -> f64x4,
    exact: impl Fn(f64) -> f64,
) -> f64 {
    let mut worst = 0.0f64;
    for c in xs.chunks(4) {
        let mut four = [c[0]; 4];
        four[..c.len()].copy_from_slice(c);
        for (&x, g) in four.iter().zip(lanes(f64x4::from(four)).to_array()) {
            let e = exact(x);
            worst = worst.max(if e == 0.0 {
                g.abs()
            } else {
                (g / e - 1.0).abs()
            });
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_m1_is_within_its_bound() {
        let xs: Vec<f64> = (0..100_000)
            .map(|i| -(10f64.powf(-12.0 + 15.0 * i as f64 / 99_999.0)))
            .chain([
                0.0,
                -0.5 * std::f64::consts::LN_2,
                -1.0,
                -700.0,
                -745.0,
                -1e300,
            ])
            .collect();
        let worst = largest_relative_error(&xs, exp_m1, f64::exp_m1);
        assert!(worst < 5e-16, "largest relative error {worst:e}");
    }

    #[test]
    fn sin_cos_turns_is_libm_to_a_few_ulp() {
        use rand::Rng;
        let mut rng = crate::rng::stream(5, crate::rng::Purpose::Placement, 0, 0);
        let mut worst: f64 = 0.0;
        for k in 0..200_000 {
            // Eighth-turn points exactly, then box fractions (positions are
            // wrapped into the box). libm sees the argument rounded to
            // within half an ulp of pi, 2.2e-16, after the exact reduction
            // to the nearest whole turn.
            let t = if k < 16 {
                k as f64 / 16.0
            } else {
                rng.gen_range(0.0..1.0)
            };
            let (s, c) = sin_cos_turns(f64x4::splat(t));
            let (s, c) = (s.as_array_ref()[0], c.as_array_ref()[0]);
            let (ls, lc) = (std::f64::consts::TAU * (t - t.round())).sin_cos();
            worst = worst.max((s - ls).abs()).max((c - lc).abs());
        }
        assert!(worst < 6e-16, "{worst}");
    }

    #[test]
    fn ln_is_within_its_bound() {
        // The range the normal draws take it over (uniforms of 32 bits),
        // and beyond.
        let xs: Vec<f64> = (0..100_000)
            .map(|i| 2f64.powf(-40.0 * i as f64 / 99_999.0))
            .chain([
                1.0,
                0.5,
                std::f64::consts::SQRT_2,
                std::f64::consts::FRAC_1_SQRT_2,
                3.0,
            ])
            .collect();
        let worst = largest_relative_error(&xs, ln, f64::ln);
        assert!(worst < 4.5e-16, "largest relative error {worst:e}");
    }
}
