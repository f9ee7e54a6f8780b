//! Four-lane elementary functions without libm, for the passes that work on
//! four particles at a time with `wide`'s f64x4 (docs/performance.md): e^x - 1
//! and the pieces x^0.687 (`physics::drag`) shares with it. Only additions,
//! multiplications, divisions and bit operations, no fused multiply-add, so
//! the bits are the same on every x86-64 and for every lane; each function
//! states its error against libm, measured by its test. A foundation every
//! folder may use.

use bytemuck::cast;
use wide::{f64x4, i64x4, CmpGt};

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

/// ln 2 in two parts: 0.693145751953125 (exact in 24 bits) and the rest.
const LN2_HI: f64 = 0.693_145_751_953_125;
const LN2_LO: f64 = 1.428_606_820_309_417_3e-6;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_m1_is_within_its_bound() {
        let mut worst = 0.0f64;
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
        for c in xs.chunks(4) {
            let mut lanes = [c[0]; 4];
            lanes[..c.len()].copy_from_slice(c);
            let got = exp_m1(f64x4::from(lanes)).to_array();
            for (x, g) in lanes.iter().zip(got) {
                let exact = x.exp_m1();
                let err = if exact == 0.0 {
                    g.abs()
                } else {
                    (g / exact - 1.0).abs()
                };
                worst = worst.max(err);
            }
        }
        assert!(worst < 5e-16, "largest relative error {worst:e}");
    }
}
