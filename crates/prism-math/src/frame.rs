//! Orthonormal frames around a direction.

use glam::Vec3;

/// An orthonormal basis `(s, t, n)`: `n` is the given unit vector, `s × t = n`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// First tangent.
    pub s: Vec3,
    /// Second tangent.
    pub t: Vec3,
    /// The normal the frame was built around.
    pub n: Vec3,
}

impl Frame {
    /// The frame around unit vector `n`, branchless and continuous except at one point:
    /// Duff et al., "Building an Orthonormal Basis, Revisited", JCGT 6(1), 2017, listing 3.
    pub fn from_normal(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Self { s, t, n }
    }

    /// Local coordinates `(x, y, z)` → world direction `x·s + y·t + z·n`.
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        v.x * self.s + v.y * self.t + v.z * self.n
    }

    /// World direction → local coordinates in this frame.
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn frame_is_orthonormal_and_right_handed(x in -1.0f32..1.0, y in -1.0f32..1.0, z in -1.0f32..1.0) {
            let v = Vec3::new(x, y, z);
            prop_assume!(v.length() > 1e-3);
            let n = v.normalize();
            let f = Frame::from_normal(n);
            prop_assert!((f.s.length() - 1.0).abs() < 1e-5);
            prop_assert!((f.t.length() - 1.0).abs() < 1e-5);
            prop_assert!(f.s.dot(f.t).abs() < 1e-5);
            prop_assert!(f.s.dot(n).abs() < 1e-5);
            prop_assert!((f.s.cross(f.t) - n).length() < 1e-4);
            let w = Vec3::new(0.3, -0.2, 0.9);
            prop_assert!((f.to_local(f.to_world(w)) - w).length() < 1e-5);
        }
    }
}
