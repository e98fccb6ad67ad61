//! Three coordinates of four vectors, transposed into SIMD lanes ([`F32x4`]): the shared
//! vector type of the wavefront's lane kernels (`point_light_lanes`, `dielectric_lanes`). Each
//! operation is the scalar glam operation per lane, in glam's order, so lanes give the scalar
//! code's bits.

use crate::world::offset_origin_axes;
use prism_bvh::{F32x4, Mask4};

/// Three coordinates of four points (or vectors): one lane per vector.
#[derive(Clone, Copy)]
pub(super) struct Vec3x4 {
    pub x: F32x4,
    pub y: F32x4,
    pub z: F32x4,
}

impl Vec3x4 {
    /// The vectors stored as lanes, per coordinate (what [`Vec3x4::to_arrays`] gives).
    #[inline(always)]
    pub fn load(a: &[[f32; 4]; 3]) -> Self {
        Self {
            x: F32x4::new(a[0]),
            y: F32x4::new(a[1]),
            z: F32x4::new(a[2]),
        }
    }

    /// `self · s` coordinate by coordinate, lane-wise (glam's `Vec3 * f32`).
    #[inline(always)]
    pub fn scale(self, s: F32x4) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }

    /// glam's `Vec3::dot`, lane-wise: `(x·x' + y·y') + z·z'`.
    #[inline(always)]
    pub fn dot(self, o: Self) -> F32x4 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// `self / s` coordinate by coordinate, lane-wise.
    #[inline(always)]
    pub fn div(self, s: F32x4) -> Self {
        Self {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }

    /// `a` where `m` is set, `b` elsewhere.
    #[inline(always)]
    pub fn select(m: Mask4, a: Self, b: Self) -> Self {
        Self {
            x: m.select(a.x, b.x),
            y: m.select(a.y, b.y),
            z: m.select(a.z, b.z),
        }
    }

    /// `−self`.
    #[inline(always)]
    pub fn neg(self) -> Self {
        Self {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }

    /// [`offset_ray_origin`](prism_math::offset_ray_origin) of the points `self` along the
    /// unit normals `n`, per axis.
    #[inline(always)]
    pub fn offset(self, n: Self) -> Self {
        Self {
            x: offset_origin_axes(self.x, n.x),
            y: offset_origin_axes(self.y, n.y),
            z: offset_origin_axes(self.z, n.z),
        }
    }

    /// The three coordinates' lanes.
    #[inline(always)]
    pub fn to_arrays(self) -> [[f32; 4]; 3] {
        [self.x.to_array(), self.y.to_array(), self.z.to_array()]
    }
}
