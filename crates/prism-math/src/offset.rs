//! Robust origins for spawned rays.

use glam::Vec3;

/// Moves a surface point `p` off its surface along the unit geometric normal `n` (which must
/// point to the side the new ray leaves into), by an amount that scales with `|p|`.
///
/// Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection", Ray Tracing
/// Gems (2019), ch. 6, listing 6-1: away from the origin the offset is a fixed number of ulps of
/// each coordinate (`256·n` in integer steps of the float's bit pattern), which tracks the
/// rounding error of a computed hit point at any scale; within `1/32` of the origin, where ulps
/// become tiny, it is a fixed `n/65536`.
#[inline]
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let axis = |p: f32, n: f32| -> f32 {
        if p.abs() < ORIGIN {
            return p + FLOAT_SCALE * n;
        }
        let of_i = (INT_SCALE * n) as i32;
        let of_i = if p < 0.0 { -of_i } else { of_i };
        f32::from_bits((p.to_bits() as i32).wrapping_add(of_i) as u32)
    };
    Vec3::new(axis(p.x, n.x), axis(p.y, n.y), axis(p.z, n.z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The offset point lies strictly on the normal's side of the tangent plane, at any scale.
        #[test]
        fn offset_moves_to_the_normal_side(
            px in -1e4f32..1e4, py in -1e4f32..1e4, pz in -1e4f32..1e4,
            nx in -1.0f32..1.0, ny in -1.0f32..1.0, nz in -1.0f32..1.0,
        ) {
            let n = Vec3::new(nx, ny, nz);
            prop_assume!(n.length() > 0.1);
            let n = n.normalize();
            let p = Vec3::new(px, py, pz);
            let q = offset_ray_origin(p, n);
            prop_assert!((q - p).as_dvec3().dot(n.as_dvec3()) > 0.0);
            // ... and not far: a few thousand ulps at most.
            prop_assert!((q - p).length() <= 1e-3 * p.abs().max_element().max(1.0));
        }
    }
}
