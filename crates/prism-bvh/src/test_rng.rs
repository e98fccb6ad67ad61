//! The unit tests' random numbers: a xorshift64 stream, so each test's cases are fixed by its
//! seed and cost nothing to draw.

/// Uniform `f32`s in `[0, 1)` (24 random bits each) from Marsaglia's xorshift64 (13, 7, 17)
/// started at `seed`, which must not be zero.
pub(crate) fn unit_floats(mut seed: u64) -> impl FnMut() -> f32 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 40) as f32 / (1u64 << 24) as f32
    }
}
