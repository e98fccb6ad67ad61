//! Deterministic random numbers for rendering: every sample's stream derives from
//! (pixel, sample index, seed) only, so images never depend on threads or tile order.

use prism_math::Vec2;

/// A source of uniform numbers in `[0, 1)` for one pixel sample. Integrators draw dimensions in
/// a fixed order (pixel jitter first), so a sampler may stratify by dimension.
pub trait Sampler {
    /// The next uniform number in `[0, 1)`.
    fn next_1d(&mut self) -> f32;
    /// The next point in `[0, 1)²`.
    fn next_2d(&mut self) -> Vec2 {
        let x = self.next_1d();
        Vec2::new(x, self.next_1d())
    }
}

/// Independent uniform samples from a PCG32 stream (O'Neill 2014, `pcg32` XSH-RR) whose state
/// and stream are hashed from the pixel, the sample index and the seed.
#[derive(Clone, Debug)]
pub struct IndependentSampler {
    state: u64,
    inc: u64,
}

impl IndependentSampler {
    /// The stream of sample `sample_index` of pixel `pixel_index` under `seed`.
    pub fn new(pixel_index: u64, sample_index: u64, seed: u64) -> Self {
        let a = splitmix64(pixel_index ^ splitmix64(seed));
        let b = splitmix64(sample_index.wrapping_add(a));
        let mut s = Self {
            state: 0,
            inc: (b << 1) | 1,
        };
        s.step();
        s.state = s.state.wrapping_add(a);
        s.step();
        s
    }

    #[inline]
    fn step(&mut self) {
        self.state = self
            .state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(self.inc);
    }

    /// The next 32 random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.step();
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }
}

impl Sampler for IndependentSampler {
    #[inline]
    fn next_1d(&mut self) -> f32 {
        // 24 random bits: exactly representable, strictly below 1.
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }
}

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective 64-bit hash.
#[inline]
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_inputs_same_stream_different_inputs_different_stream() {
        let draw = |p, s, seed| {
            let mut r = IndependentSampler::new(p, s, seed);
            (0..4).map(|_| r.next_1d()).collect::<Vec<_>>()
        };
        assert_eq!(draw(7, 3, 1), draw(7, 3, 1));
        assert_ne!(draw(7, 3, 1), draw(7, 4, 1));
        assert_ne!(draw(7, 3, 1), draw(8, 3, 1));
        assert_ne!(draw(7, 3, 1), draw(7, 3, 2));
    }

    #[test]
    fn uniform_mean_and_range() {
        let mut sum = 0.0f64;
        let n = 100_000;
        for i in 0..n {
            let x = IndependentSampler::new(i, 0, 0).next_1d();
            assert!((0.0..1.0).contains(&x));
            sum += x as f64;
        }
        assert!((sum / n as f64 - 0.5).abs() < 0.005);
    }
}

/// The sampler of the `cook` integrator: the sequence [`prism_core::SampleSequence`] names.
#[derive(Clone, Debug)]
pub enum SequenceSampler {
    /// Owen-scrambled Sobol points.
    Sobol(crate::sobol::SobolSampler),
    /// Independent PCG numbers.
    Independent(IndependentSampler),
}

impl SequenceSampler {
    /// Sample `sample_index` of pixel `pixel_index` under `seed`, from `sequence`.
    #[inline]
    pub fn new(
        sequence: prism_core::SampleSequence,
        pixel_index: u64,
        sample_index: u64,
        seed: u64,
    ) -> Self {
        match sequence {
            prism_core::SampleSequence::Sobol => Self::Sobol(crate::sobol::SobolSampler::new(
                pixel_index,
                sample_index,
                seed,
            )),
            prism_core::SampleSequence::Independent => {
                Self::Independent(IndependentSampler::new(pixel_index, sample_index, seed))
            }
        }
    }
}

impl Sampler for SequenceSampler {
    #[inline]
    fn next_1d(&mut self) -> f32 {
        match self {
            Self::Sobol(s) => s.next_1d(),
            Self::Independent(s) => s.next_1d(),
        }
    }

    #[inline]
    fn next_2d(&mut self) -> Vec2 {
        match self {
            Self::Sobol(s) => s.next_2d(),
            Self::Independent(s) => s.next_2d(),
        }
    }
}
