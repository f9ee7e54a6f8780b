//! Random streams keyed by what they are for, so that results do not depend on
//! thread count or on the order particles are processed in.

use crate::lanes::{ln, sin_cos_turns, small_integers};
use rand_pcg::Pcg64Mcg;
use wide::{f64x4, u64x4};

/// What a stream is used for; each purpose gets independent streams.
#[derive(Debug, Clone, Copy)]
#[repr(u64)]
pub enum Purpose {
    Placement = 1,
    InitialVelocity = 2,
    FluidVelocity = 3,
    PaperProbability = 4,
    StochasticCollision = 5,
    /// The `correlated` field's amplitudes and frequencies, drawn once per run.
    CorrelatedField = 6,
    /// The uniform box acceleration of the `correlated` model.
    BoxAcceleration = 7,
    /// Initial diameters drawn from a size distribution.
    InitialSize = 8,
    /// Thermal (Brownian) forcing of each particle, per step.
    Brownian = 9,
    /// Thermal forcing of a merged particle for the rest of its step.
    BrownianAfterMerge = 10,
    /// The random start of a `dns` spin-up.
    DnsInitialField = 11,
    /// The stochastic forcing of a `dns` field, per fluid step.
    DnsForcing = 12,
}

/// SplitMix64 finaliser: a bijective mix with good avalanche.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A generator for (seed, purpose, a, b): e.g. (particle id, step).
pub fn stream(seed: u64, purpose: Purpose, a: u64, b: u64) -> Pcg64Mcg {
    Streams::new(seed, purpose, b).get(a)
}

/// The streams (seed, purpose, a, b) for one b and any a, with the part of
/// the key that does not depend on a mixed once: a step draws one stream per
/// particle, and the mixing is a fifth of the cost of its fluid velocity.
#[derive(Debug, Clone, Copy)]
pub struct Streams {
    h1: u64,
    hb: u64,
    /// A second mix of b, for the second word of `normals3`.
    hb2: u64,
}

impl Streams {
    pub fn new(seed: u64, purpose: Purpose, b: u64) -> Streams {
        Streams {
            h1: mix(seed ^ mix(purpose as u64)),
            hb: mix(b ^ 0x5851_F42D_4C95_7F2D),
            hb2: mix(b ^ 0x2545_F491_4F6C_DD1D),
        }
    }

    /// The generator of (seed, purpose, a, b), the same as `stream` gives.
    pub fn get(&self, a: u64) -> Pcg64Mcg {
        let h2 = mix(self.h1 ^ a);
        let h3 = mix(h2 ^ self.hb);
        // The MCG state must be odd; the high half adds independent bits.
        let state = ((h3 as u128) << 64 | (mix(h3 ^ h2) as u128)) | 1;
        Pcg64Mcg::new(state)
    }

    /// Three standard normals for each of four keys a (e.g. particle ids),
    /// a lane per key: no lane depends on another, so a particle's draws do
    /// not depend on its batch. Two 64-bit words per key, mix(h ^ hb) and
    /// mix(h ^ hb2) with h = mix(h1 ^ a), as SplitMix64 outputs; their four
    /// 32-bit halves are the uniforms of two Box-Muller pairs, of which
    /// three normals are used: 196 instructions a particle in 128-bit
    /// registers against about 240 for `get` and three ziggurat draws
    /// (callgrind, docs/performance.md). The radius uses u = (k + 1/2) 2^-32, so |z| stays
    /// below 6.77 (a normal exceeds that with probability 1.3e-11); ln and
    /// sin/cos are the four-lane ones of `lanes`, within a few ulp of libm.
    #[inline]
    pub fn normals3(&self, a: [u64; 4]) -> [f64x4; 3] {
        let h = a.map(|a| mix(self.h1 ^ a));
        let w1 = u64x4::from(h.map(|h| mix(h ^ self.hb)));
        let w2 = u64x4::from(h.map(|h| mix(h ^ self.hb2)));
        let (r1, t1) = radius_and_turns(w1);
        let (r2, t2) = radius_and_turns(w2);
        let (s1, c1) = sin_cos_turns(t1);
        let (_, c2) = sin_cos_turns(t2);
        [r1 * c1, r1 * s1, r2 * c2]
    }
}

/// 2^-32.
const TWO_M32: f64 = 1.0 / 4_294_967_296.0;

/// The Box-Muller radius (-2 ln u)^1/2 of the low 32 bits of each word,
/// u = (k + 1/2) 2^-32 in (0, 1), and the angle in turns of the high 32
/// bits, k 2^-32 in [0, 1).
#[inline(always)]
fn radius_and_turns(w: u64x4) -> (f64x4, f64x4) {
    let low = small_integers(w & u64x4::splat(0xFFFF_FFFF));
    let high = small_integers(w >> 32);
    let u = (low + f64x4::splat(0.5)) * f64x4::splat(TWO_M32);
    (
        (f64x4::splat(-2.0) * ln(u)).sqrt(),
        high * f64x4::splat(TWO_M32),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_distinct_and_repeatable() {
        let a: f64 = stream(1, Purpose::FluidVelocity, 7, 3).gen();
        let b: f64 = stream(1, Purpose::FluidVelocity, 7, 3).gen();
        let c: f64 = stream(1, Purpose::FluidVelocity, 3, 7).gen();
        let d: f64 = stream(2, Purpose::FluidVelocity, 7, 3).gen();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
    }

    /// Moments and tail fractions of 3e6 draws against the normal law, and
    /// no correlation between the three components, between neighbouring
    /// keys or between steps; a key's draws are the same in any lane.
    #[test]
    fn normals3_are_standard_normal_and_independent() {
        let (s0, s1) = (
            Streams::new(4, Purpose::FluidVelocity, 10),
            Streams::new(4, Purpose::FluidVelocity, 11),
        );
        let n = 1_000_000u64;
        let (mut m1, mut m2, mut m4) = (0.0, 0.0, 0.0);
        let mut beyond = [0u64; 4];
        let (mut cxy, mut cxz, mut cstep, mut ckey) = (0.0, 0.0, 0.0, 0.0);
        let mut largest = 0.0f64;
        for first in (0..n).step_by(4) {
            let ids = [first, first + 1, first + 2, first + 3];
            let z = s0.normals3(ids).map(|l| l.to_array());
            let later = s1.normals3(ids).map(|l| l.to_array());
            for j in 0..4 {
                for c in z.iter().map(|l| l[j]) {
                    m1 += c;
                    m2 += c * c;
                    m4 += c * c * c * c;
                    largest = largest.max(c.abs());
                    for (k, b) in beyond.iter_mut().enumerate() {
                        *b += (c.abs() > (k + 1) as f64) as u64;
                    }
                }
                cxy += z[0][j] * z[1][j];
                cxz += z[0][j] * z[2][j];
                cstep += z[2][j] * later[2][j];
                ckey += z[1][j] * z[1][(j + 1) % 4];
            }
            // The same key in another lane and batch draws the same.
            let moved = s0.normals3([ids[2], 7, 7, 7]).map(|l| l.to_array()[0]);
            assert_eq!(moved, [z[0][2], z[1][2], z[2][2]]);
        }
        let draws = 3.0 * n as f64;
        let (mean, var, kurt) = (m1 / draws, m2 / draws, m4 / draws);
        assert!(mean.abs() < 5.0 / draws.sqrt(), "mean {mean}");
        assert!(
            (var - 1.0).abs() < 5.0 * (2.0 / draws).sqrt(),
            "variance {var}"
        );
        assert!(
            (kurt - 3.0).abs() < 5.0 * (96.0 / draws).sqrt(),
            "fourth moment {kurt}"
        );
        // P(|z| > k), k = 1..4.
        for (k, p) in [
            0.317_310_507_862_914,
            0.045_500_263_896_358,
            0.002_699_796_063_260,
            6.334_248_366_6e-5,
        ]
        .iter()
        .enumerate()
        {
            let got = beyond[k] as f64 / draws;
            let se = (p * (1.0 - p) / draws).sqrt();
            assert!(
                (got - p).abs() < 5.0 * se,
                "P(|z| > {}) {got} against {p}",
                k + 1
            );
        }
        for (name, c) in [("x y", cxy), ("x z", cxz), ("steps", cstep), ("keys", ckey)] {
            assert!(
                (c / n as f64).abs() < 5.0 / (n as f64).sqrt(),
                "{name} correlation {}",
                c / n as f64
            );
        }
        assert!(largest < 6.77, "{largest}");
    }
}
