//! The unit tests' random numbers: a xorshift64 stream, so each test's cases are fixed by its
//! seed and cost nothing to draw.

/// Marsaglia's xorshift64 (13, 7, 17) started at `seed`, which must not be zero: the next
/// state at each call.
pub(crate) fn xorshift64(mut seed: u64) -> impl FnMut() -> u64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    }
}

/// Uniform `f32`s in `[0, 1)` (24 random bits each) from [`xorshift64`] started at `seed`.
pub(crate) fn unit_floats(seed: u64) -> impl FnMut() -> f32 {
    let mut next = xorshift64(seed);
    move || (next() >> 40) as f32 / (1u64 << 24) as f32
}

/// Random 32-bit patterns (the low half of each [`xorshift64`] state) started at `seed`.
pub(crate) fn bits32(seed: u64) -> impl FnMut() -> u32 {
    let mut next = xorshift64(seed);
    move || next() as u32
}

/// The ray preparation tests' directions: every one whose components are drawn from `±0`,
/// `±0.75`, `±1`, `±3`, `±∞` and NaN (ties, zero and negative-zero components, the invalid
/// ones too; 1 331 in all), then `random` uniform ones in `[−1, 1)³` from `seed`.
pub(crate) fn special_directions(seed: u64, random: usize) -> Vec<prism_math::Vec3> {
    let values = [
        0.0,
        -0.0,
        0.75,
        -0.75,
        1.0,
        -1.0,
        3.0,
        -3.0,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
    ];
    let mut dirs = Vec::new();
    for &x in &values {
        for &y in &values {
            for &z in &values {
                dirs.push(prism_math::Vec3::new(x, y, z));
            }
        }
    }
    let mut unit = unit_floats(seed);
    let mut f = move || unit() * 2.0 - 1.0;
    dirs.extend((0..random).map(|_| prism_math::Vec3::new(f(), f(), f())));
    dirs
}
