//! Owen-scrambled Sobol samples, padded to any dimension count: Burley, "Practical Hash-based
//! Owen Scrambling", JCGT 9(4), 2020.
//!
//! Each pair of dimensions is the first two dimensions of the Sobol sequence — a (0, 2)
//! sequence in base 2, so every power-of-two prefix is stratified in every elementary
//! interval — with its own hash-based nested uniform (Owen) scramble and its own shuffle of
//! the sample index. Pairs are therefore decorrelated from each other (the "padding" of
//! Kollig & Keller 2002), and every number depends on (pixel, sample index, dimension, seed)
//! alone.

use crate::sampler::{Sampler, splitmix64};
use prism_math::Vec2;

/// The second Sobol dimension's generator (the Pascal matrix mod 2): column `i` is the
/// direction number `v_i` for bit `i` of the index, most significant bit first.
const SOBOL_DIM1: [u32; 32] = {
    let mut v = [0u32; 32];
    // v_0 = 1 << 31; v_i = v_{i-1} ^ (v_{i-1} >> 1) (primitive polynomial x + 1).
    v[0] = 1 << 31;
    let mut i = 1;
    while i < 32 {
        v[i] = v[i - 1] ^ (v[i - 1] >> 1);
        i += 1;
    }
    v
};

/// [`SOBOL_DIM1`] folded per index byte: `SOBOL_DIM1_BYTES[k][b]` is the XOR of the direction
/// numbers of the set bits of byte value `b` in byte `k` of the index, so the matrix–vector
/// product takes four lookups instead of a loop over 32 (unpredictable) bits.
const SOBOL_DIM1_BYTES: [[u32; 256]; 4] = {
    let mut t = [[0u32; 256]; 4];
    let mut k = 0;
    while k < 4 {
        let mut b = 0;
        while b < 256 {
            let mut v = 0u32;
            let mut bit = 0;
            while bit < 8 {
                if b & (1 << bit) != 0 {
                    v ^= SOBOL_DIM1[8 * k + bit];
                }
                bit += 1;
            }
            t[k][b] = v;
            b += 1;
        }
        k += 1;
    }
    t
};

/// The first two Sobol dimensions of `index`, as 32-bit fractions.
#[inline]
pub fn sobol_pair(index: u32) -> (u32, u32) {
    let d0 = index.reverse_bits();
    let [b0, b1, b2, b3] = index.to_le_bytes();
    let d1 = SOBOL_DIM1_BYTES[0][b0 as usize]
        ^ SOBOL_DIM1_BYTES[1][b1 as usize]
        ^ SOBOL_DIM1_BYTES[2][b2 as usize]
        ^ SOBOL_DIM1_BYTES[3][b3 as usize];
    (d0, d1)
}

/// Laine & Karras' hash-based permutation, improved constants of Burley 2020 (listing 3):
/// permutes each bit by a hash of the bits *below* it, which on bit-reversed input is a
/// nested uniform scramble.
#[inline]
fn laine_karras(mut x: u32, seed: u32) -> u32 {
    x ^= x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x
}

/// Owen scrambling of a 32-bit fraction (Burley 2020, listing 4).
#[inline]
pub fn nested_uniform_scramble(x: u32, seed: u32) -> u32 {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

/// `[0, 1)` from a 32-bit fraction: its top 24 bits, exactly representable.
#[inline]
fn to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// The samples of one pixel sample: dimension pairs drawn in order, each an independently
/// scrambled and shuffled Sobol (0, 2) point set.
#[derive(Clone, Debug)]
pub struct SobolSampler {
    pixel_seed: u64,
    sample_index: u32,
    dimension: u32,
    /// A 1-D request keeps the second coordinate of its pair for the next one.
    spare: Option<f32>,
}

impl SobolSampler {
    /// Sample `sample_index` of pixel `pixel_index` under `seed`.
    pub fn new(pixel_index: u64, sample_index: u64, seed: u64) -> Self {
        Self {
            pixel_seed: splitmix64(pixel_index ^ splitmix64(seed ^ 0x736f_626f_6c00_0000)),
            sample_index: sample_index as u32,
            dimension: 0,
            spare: None,
        }
    }

    /// The point of the next dimension pair.
    fn next_pair(&mut self) -> (f32, f32) {
        let h = splitmix64(self.pixel_seed ^ (self.dimension as u64).wrapping_mul(0x9E37_79B9));
        self.dimension += 1;
        let (shuffle, s0, s1) = (h as u32, (h >> 32) as u32, splitmix64(h) as u32);
        let index = nested_uniform_scramble(self.sample_index, shuffle);
        let (x, y) = sobol_pair(index);
        (
            to_unit(nested_uniform_scramble(x, s0)),
            to_unit(nested_uniform_scramble(y, s1)),
        )
    }
}

impl Sampler for SobolSampler {
    fn next_1d(&mut self) -> f32 {
        if let Some(x) = self.spare.take() {
            return x;
        }
        let (x, y) = self.next_pair();
        self.spare = Some(y);
        x
    }

    fn next_2d(&mut self) -> Vec2 {
        self.spare = None;
        let (x, y) = self.next_pair();
        Vec2::new(x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sobol_pair_is_a_0_2_sequence() {
        // Every 2^m-point prefix puts exactly one point in every elementary interval of
        // area 2^-m (here m = 6, all shapes 2^a × 2^(m−a)).
        let m = 6;
        let n = 1u32 << m;
        for a in 0..=m {
            let (nx, ny) = (1u32 << a, 1u32 << (m - a));
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let (x, y) = sobol_pair(i);
                let cell =
                    ((x as u64 * nx as u64) >> 32) * ny as u64 + ((y as u64 * ny as u64) >> 32);
                assert!(!seen[cell as usize], "two points in one {nx}×{ny} cell");
                seen[cell as usize] = true;
            }
        }
    }

    #[test]
    fn the_byte_tables_equal_the_bit_loop() {
        let by_bits = |index: u32| {
            (0..32)
                .filter(|i| index & (1 << i) != 0)
                .fold(0u32, |d, i| d ^ SOBOL_DIM1[i])
        };
        let mut x = 0x1234_5678u64;
        for _ in 0..10_000 {
            x = splitmix64(x);
            let index = x as u32;
            assert_eq!(sobol_pair(index).1, by_bits(index));
        }
        assert_eq!(sobol_pair(u32::MAX).1, by_bits(u32::MAX));
    }

    #[test]
    fn owen_scrambling_keeps_the_stratification() {
        let n = 256u32;
        for seed in [1u32, 0xdead_beef, 77] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let (x, y) = sobol_pair(i);
                let (x, y) = (
                    nested_uniform_scramble(x, seed),
                    nested_uniform_scramble(y, seed ^ 5),
                );
                let cell = (x >> 28) * 16 + (y >> 28);
                assert!(!seen[cell as usize]);
                seen[cell as usize] = true;
            }
        }
    }

    #[test]
    fn pixel_samples_are_stratified_and_deterministic() {
        let points: Vec<Vec2> = (0..64)
            .map(|i| SobolSampler::new(12, i, 3).next_2d())
            .collect();
        let mut seen = [false; 64];
        for p in &points {
            let cell = (p.x * 8.0) as usize * 8 + (p.y * 8.0) as usize;
            assert!(!seen[cell], "8×8 strata hold one of 64 samples each");
            seen[cell] = true;
        }
        assert_eq!(points[5], SobolSampler::new(12, 5, 3).next_2d());
        assert_ne!(points[5], SobolSampler::new(13, 5, 3).next_2d());
    }

    #[test]
    fn beats_independent_sampling_on_a_smooth_integral() {
        // ∫∫ x·y dx dy = 1/4 over the unit square, 64 samples per estimate, 200 pixels.
        let err = |sobol: bool| {
            let mut sq = 0.0f64;
            for p in 0..200u64 {
                let mut s = 0.0f64;
                for i in 0..64u64 {
                    let u = if sobol {
                        SobolSampler::new(p, i, 9).next_2d()
                    } else {
                        crate::sampler::IndependentSampler::new(p, i, 9).next_2d()
                    };
                    s += (u.x * u.y) as f64;
                }
                sq += (s / 64.0 - 0.25).powi(2);
            }
            (sq / 200.0).sqrt()
        };
        let (e_sobol, e_random) = (err(true), err(false));
        assert!(
            e_sobol < 0.25 * e_random,
            "Sobol RMSE {e_sobol:e} vs random {e_random:e}"
        );
    }
}
