//! The unit tests' random numbers (xorshift64 with shifts 13, 7, 17): each test's cases are
//! fixed by its seed, the same values every run.

use prism_math::Vec3;

/// The next value of the stream `state` in `[0, 1)` (24 random bits).
pub fn uniform(state: &mut u64) -> f32 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 40) as f32 / (1u64 << 24) as f32
}

/// The stream started at `seed` (not zero) as a closure: [`uniform`] at each call.
pub fn stream(mut seed: u64) -> impl FnMut() -> f32 {
    move || uniform(&mut seed)
}

/// A unit vector from the stream (rejection in the unit ball's shell `0.1 < |d| ≤ 1`).
pub fn unit(state: &mut u64) -> Vec3 {
    loop {
        let d = Vec3::new(
            2.0 * uniform(state) - 1.0,
            2.0 * uniform(state) - 1.0,
            2.0 * uniform(state) - 1.0,
        );
        let l = d.length();
        if l > 0.1 && l <= 1.0 {
            return d / l;
        }
    }
}
