//! Random streams keyed by what they are for, so that results do not depend on
//! thread count or on the order particles are processed in.

use rand_pcg::Pcg64Mcg;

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
}

impl Streams {
    pub fn new(seed: u64, purpose: Purpose, b: u64) -> Streams {
        Streams {
            h1: mix(seed ^ mix(purpose as u64)),
            hb: mix(b ^ 0x5851_F42D_4C95_7F2D),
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
}
