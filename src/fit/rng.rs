//! Reproducible random streams for the fitters.
//!
//! Every random decision of a fit draws from a stream derived from the tuple
//! (seed, model, channel, generation, purpose, index) — never from a shared generator inside a
//! parallel loop — so the output is bit-identical whatever the thread count.
//!
//! Owns: stream derivation and the uniform draws. Must not touch: anything else.

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// What a stream is used for, so two uses in one generation never share a stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub(crate) enum Purpose {
    /// The initial population.
    Init = 1,
    /// Selection (one stream per generation).
    Select = 2,
    /// Crossover (one stream per child).
    Cross = 3,
    /// Mutation (one stream per individual).
    Mutate = 4,
    /// Start points of the fast preset's local searches.
    Starts = 5,
}

/// SplitMix64's finaliser: a bijective 64-bit mixer.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The identity of one stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct StreamKey {
    /// The user's seed.
    pub seed: u64,
    /// Model tag (0..4 in `ModelKind::ALL` order).
    pub model: u64,
    /// Channel 0..3.
    pub channel: u64,
}

impl StreamKey {
    /// The generator for (generation, purpose, index) under this key.
    pub(crate) fn stream(&self, generation: u64, purpose: Purpose, index: u64) -> Stream {
        let mut h = mix(self.seed);
        for v in [self.model, self.channel, generation, purpose as u64, index] {
            h = mix(h ^ v);
        }
        Stream(Xoshiro256PlusPlus::seed_from_u64(h))
    }
}

/// A Xoshiro256++ generator with the few draws the fitters need.
pub(crate) struct Stream(Xoshiro256PlusPlus);

impl Stream {
    /// Uniform in [0, 1) with 53 random bits.
    pub(crate) fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform integer in 0..n (n > 0), by Lemire's multiply-shift (bias < 2^-64·n).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        ((self.0.next_u64() as u128 * n as u128) >> 64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_by_every_component_and_repeat_exactly() {
        let k = StreamKey {
            seed: 7,
            model: 0,
            channel: 0,
        };
        let draw = |k: StreamKey, g, p, i| k.stream(g, p, i).uniform();
        let base = draw(k, 3, Purpose::Cross, 5);
        assert_eq!(base, draw(k, 3, Purpose::Cross, 5));
        assert_ne!(base, draw(k, 3, Purpose::Cross, 6));
        assert_ne!(base, draw(k, 4, Purpose::Cross, 5));
        assert_ne!(base, draw(k, 3, Purpose::Mutate, 5));
        assert_ne!(base, draw(StreamKey { seed: 8, ..k }, 3, Purpose::Cross, 5));
        assert_ne!(
            base,
            draw(StreamKey { model: 1, ..k }, 3, Purpose::Cross, 5)
        );
        assert_ne!(
            base,
            draw(StreamKey { channel: 1, ..k }, 3, Purpose::Cross, 5)
        );
    }

    #[test]
    fn uniform_is_in_range_with_the_right_mean() {
        let mut s = StreamKey {
            seed: 1,
            model: 0,
            channel: 0,
        }
        .stream(0, Purpose::Init, 0);
        let n = 100_000;
        let mut sum = 0.0;
        let mut counts = [0usize; 10];
        for _ in 0..n {
            let u = s.uniform();
            assert!((0.0..1.0).contains(&u));
            sum += u;
            counts[s.below(10)] += 1;
        }
        // mean of U(0,1) is 1/2 with standard error 1/sqrt(12 n) ≈ 9e-4
        assert!((sum / n as f64 - 0.5).abs() < 5e-3);
        for c in counts {
            assert!((c as f64 - 10_000.0).abs() < 500.0, "{c}");
        }
    }
}
