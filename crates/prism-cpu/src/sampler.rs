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
            .wrapping_mul(PCG_MULTIPLIER)
            .wrapping_add(self.inc);
    }

    /// The next 32 random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.step();
        pcg_output(old)
    }
}

impl Sampler for IndependentSampler {
    #[inline]
    fn next_1d(&mut self) -> f32 {
        unit_f32(self.next_u32())
    }
}

/// The PCG32 multiplier (O'Neill 2014; Knuth's MMIX LCG multiplier).
const PCG_MULTIPLIER: u64 = 6364136223846793005;

/// The first two numbers of [`IndependentSampler`] for runs of consecutive pixels: the
/// jitter of the camera rays of the integrators that draw nothing else for them (`whitted`, the
/// debug views). The hash of the seed is made once, not once per pixel, and a run's pixels
/// go through the same integer operations side by side in plain arrays, which the compiler
/// can keep in SIMD lanes (in the AVX2 build of the caller, four 64-bit lanes per register);
/// integer operations are exact, so every lane is bit for bit the one-pixel stream.
#[derive(Clone, Copy, Debug)]
pub struct PixelJitter {
    /// `splitmix64(seed)`.
    seed_hash: u64,
}

impl PixelJitter {
    /// The jitter under `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            seed_hash: splitmix64(seed),
        }
    }

    /// `IndependentSampler::new(first_pixel + i, sample, seed).next_2d()` for each lane `i`,
    /// as `(x, y)` arrays (pixel indices wrap around `u64::MAX`).
    ///
    /// Unrolled from [`IndependentSampler::new`] and two [`IndependentSampler::next_u32`]:
    /// the first step from state 0 leaves `inc`, so the stream starts at
    /// `s₀ = (inc + a)·M + inc`, and draws its numbers from `s₀` and `s₁ = s₀·M + inc`.
    #[inline(always)]
    pub fn lanes<const N: usize>(&self, first_pixel: u64, sample: u64) -> ([f32; N], [f32; N]) {
        let mut a = [0u64; N];
        for (i, a) in a.iter_mut().enumerate() {
            *a = splitmix64(first_pixel.wrapping_add(i as u64) ^ self.seed_hash);
        }
        let mut inc = [0u64; N];
        for (inc, a) in inc.iter_mut().zip(&a) {
            *inc = (splitmix64(sample.wrapping_add(*a)) << 1) | 1;
        }
        let mut x = [0f32; N];
        let mut y = [0f32; N];
        for i in 0..N {
            let s0 = inc[i]
                .wrapping_add(a[i])
                .wrapping_mul(PCG_MULTIPLIER)
                .wrapping_add(inc[i]);
            let s1 = s0.wrapping_mul(PCG_MULTIPLIER).wrapping_add(inc[i]);
            x[i] = unit_f32(pcg_output(s0));
            y[i] = unit_f32(pcg_output(s1));
        }
        (x, y)
    }
}

/// PCG32's XSH-RR output of state `old` (O'Neill 2014): the xorshifted high bits, rotated by
/// the top five.
#[inline(always)]
fn pcg_output(old: u64) -> u32 {
    let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
    let rot = (old >> 59) as u32;
    xorshifted.rotate_right(rot)
}

/// A uniform number in `[0, 1)` from 32 random bits: the top 24 (exactly representable,
/// strictly below 1).
#[inline(always)]
fn unit_f32(bits: u32) -> f32 {
    (bits >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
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

    /// The jitter's lanes are the one-pixel streams' first two numbers bit for bit, for runs
    /// of several widths, at small and huge pixel indices (wrapping past `u64::MAX`), sample
    /// indices and seeds.
    #[test]
    fn jitter_lanes_are_the_one_pixel_streams_bit_for_bit() {
        fn check<const N: usize>(first: u64, sample: u64, seed: u64) {
            let (x, y) = PixelJitter::new(seed).lanes::<N>(first, sample);
            for i in 0..N {
                let mut one = IndependentSampler::new(first.wrapping_add(i as u64), sample, seed);
                let want = one.next_2d();
                assert_eq!(
                    (x[i].to_bits(), y[i].to_bits()),
                    (want.x.to_bits(), want.y.to_bits()),
                    "lane {i} of {N} from pixel {first}, sample {sample}, seed {seed}"
                );
            }
        }
        for seed in [0, 1, 0xDEAD_BEEF, u64::MAX] {
            for sample in [0, 1, 17, 1 << 40, u64::MAX] {
                for first in [0, 7, 409_592, u64::MAX - 3, 0x8000_0000_0000_0000] {
                    check::<1>(first, sample, seed);
                    check::<4>(first, sample, seed);
                    check::<8>(first, sample, seed);
                    check::<13>(first, sample, seed);
                }
            }
        }
        let mut p = 0u64;
        for _ in 0..2000 {
            p = splitmix64(p);
            check::<8>(p >> 20, p & 0xFFFF, p >> 50);
        }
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
