//! Watertight ray/triangle intersection.
//!
//! Woop, Benthin & Wald, "Watertight Ray/Triangle Intersection", JCGT 2(1), 2013. The ray is
//! sheared so that it becomes the +z axis; the three 2-D edge functions of the projected
//! triangle are then evaluated exactly the same way for every triangle sharing an edge, so a
//! ray through a shared edge or vertex hits at least one of its triangles (the edge function
//! is recomputed in `f64` when it rounds to exactly zero, as the paper recommends).

use glam::Vec4Swizzles;
use prism_math::{Ray, Vec3, Vec4};

/// A coordinate axis, by its index (`x` 0, `y` 1, `z` 2): an enum, so that indexing a
/// three-element array by it needs no bounds check.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub(crate) enum Axis {
    /// The x axis.
    X = 0,
    /// The y axis.
    Y = 1,
    /// The z axis.
    Z = 2,
}

impl Axis {
    /// The axis of index `i` (`i < 3`).
    const fn of(i: usize) -> Self {
        match i {
            0 => Self::X,
            1 => Self::Y,
            _ => Self::Z,
        }
    }
}

/// The axes `[kx, ky, kz]` of the watertight test for each case of a direction `d`: bit 0 of
/// the case is `|dx| > |dy|`, bit 1 `|dx| > |dz|`, bit 2 `|dy| > |dz|`, bits 3–5 `dx < 0`,
/// `dy < 0`, `dz < 0`. Each entry is what the paper's rule (section 3) gives for its
/// comparisons: `kz` the axis of largest `|d|` (the first of the nested comparisons below that
/// holds, `z` when none does, as for a NaN), `kx`, `ky` the next two cyclically, swapped when
/// `d[kz] < 0` to keep the winding. A table, so that preparing a ray costs six comparisons
/// and a load instead of a chain of dependent selects.
pub(crate) const AXES: [[Axis; 3]; 64] = {
    let mut table = [[Axis::X; 3]; 64];
    let mut case = 0;
    while case < 64 {
        let (xy, xz, yz) = (case & 1 != 0, case & 2 != 0, case & 4 != 0);
        let kz = if xy {
            if xz { 0 } else { 2 }
        } else if yz {
            1
        } else {
            2
        };
        let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
        if case >> (3 + kz) & 1 != 0 {
            (kx, ky) = (ky, kx);
        }
        table[case] = [Axis::of(kx), Axis::of(ky), Axis::of(kz)];
        case += 1;
    }
    table
};

/// A ray prepared for [`intersect_triangle`]: the permutation and shear of the paper's
/// section 3, computed once per ray.
#[derive(Clone, Copy, Debug)]
pub struct WatertightRay {
    pub(crate) origin: Vec3,
    pub(crate) kx: Axis,
    pub(crate) ky: Axis,
    pub(crate) kz: Axis,
    pub(crate) sx: f32,
    pub(crate) sy: f32,
    pub(crate) sz: f32,
}

impl WatertightRay {
    /// Prepares `ray` (its direction must be non-zero).
    #[inline]
    pub fn new(ray: &Ray) -> Self {
        let d = ray.dir;
        // The six comparisons as two 4-lane compares and their sign masks (`movmskps` on
        // x86-64); the fourth lanes compare 0 with 0, false both times (the `& 63` only
        // spares the table's bounds check).
        let d4 = d.extend(0.0);
        let a4 = d4.abs();
        let greater = a4.xxyw().cmpgt(a4.yzzw());
        let negative = d4.cmplt(Vec4::ZERO);
        let case = (greater.bitmask() | negative.bitmask() << 3) as usize & 63;
        let [kx, ky, kz] = AXES[case];
        // Arrays, not `Vec3`: indexing an array by a runtime axis is one load, `Vec3`'s
        // `Index` a branch per access.
        let d = d.to_array();
        // `d[kx] / d[kz]`, `d[ky] / d[kz]` and `1 / d[kz]` as the lanes of one division: each
        // lane is the IEEE quotient of its own operands, the same bits as three scalar
        // divisions.
        let s = Vec4::new(d[kx as usize], d[ky as usize], 1.0, 1.0) / d[kz as usize];
        Self {
            origin: ray.origin,
            kx,
            ky,
            kz,
            sx: s.x,
            sy: s.y,
            sz: s.z,
        }
    }
}

/// Where a ray hits a triangle: distance along the ray and the barycentric weights of
/// vertices 1 and 2 (vertex 0 has weight `1 − b1 − b2`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// Ray parameter of the hit, in `(0, t_max)`.
    pub t: f32,
    /// Barycentric weight of `v1`.
    pub b1: f32,
    /// Barycentric weight of `v2`.
    pub b2: f32,
}

/// The watertight test's sheared vertices and edge functions for one triangle: everything
/// [`intersect_triangle`] and [`barycentrics`] compute before they part ways, in one place so
/// that both compute the same numbers bit for bit.
struct Edges {
    /// Scaled barycentrics `u, v, w` (the 2-D edge functions, eq. 5 of the paper; recomputed
    /// in `f64` when one rounds to exactly zero).
    u: f32,
    v: f32,
    w: f32,
    /// The unscaled `z` of the vertices relative to the origin (`a[kz]`, `b[kz]`, `c[kz]`).
    z: [f32; 3],
}

/// The shear and the edge functions of triangle `(v0, v1, v2)` (paper, eqs. 4–5, with the
/// `f64` fallback of its section 5).
#[inline(always)]
fn edges(ray: &WatertightRay, v0: Vec3, v1: Vec3, v2: Vec3) -> Edges {
    let (kx, ky, kz) = (ray.kx as usize, ray.ky as usize, ray.kz as usize);
    let a = (v0 - ray.origin).to_array();
    let b = (v1 - ray.origin).to_array();
    let c = (v2 - ray.origin).to_array();
    // Shear and scale the vertices (paper, eq. 4).
    let ax = a[kx] - ray.sx * a[kz];
    let ay = a[ky] - ray.sy * a[kz];
    let bx = b[kx] - ray.sx * b[kz];
    let by = b[ky] - ray.sy * b[kz];
    let cx = c[kx] - ray.sx * c[kz];
    let cy = c[ky] - ray.sy * c[kz];
    // Scaled barycentrics: the 2-D edge functions.
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    if u == 0.0 || v == 0.0 || w == 0.0 {
        let (ax, ay, bx, by, cx, cy) = (
            ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
        );
        u = (cx * by - cy * bx) as f32;
        v = (ax * cy - ay * cx) as f32;
        w = (bx * ay - by * ax) as f32;
    }
    Edges {
        u,
        v,
        w,
        z: [a[kz], b[kz], c[kz]],
    }
}

/// Intersects the prepared ray with triangle `(v0, v1, v2)`, both sides, accepting hits with
/// `0 < t < t_max`.
#[inline]
pub fn intersect_triangle(
    ray: &WatertightRay,
    t_max: f32,
    v0: Vec3,
    v1: Vec3,
    v2: Vec3,
) -> Option<TriangleHit> {
    let Edges { u, v, w, z } = edges(ray, v0, v1, v2);
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    // Scaled distance. Hits behind the origin are rejected before dividing (the sign of
    // `t_scaled · sign(det)` is exactly the sign of t). The paper also rejects
    // `t_scaled ≥ t_max·|det|` before dividing; that test and `t < t_max` on the divided t can
    // disagree by a rounding, which would make the answer depend on the order triangles are
    // tested in. So only the divided t is compared with t_max: a triangle is hit exactly when
    // its t, a function of the ray and the triangle alone, lies in (0, t_max), and every
    // accelerator finds the same closest hit as a brute-force loop.
    let az = ray.sz * z[0];
    let bz = ray.sz * z[1];
    let cz = ray.sz * z[2];
    let t_scaled = u * az + v * bz + w * cz;
    let sign = det.signum();
    let t_signed = t_scaled * sign;
    if t_signed <= 0.0 {
        return None;
    }
    let inv_det = 1.0 / det;
    let t = t_scaled * inv_det;
    // Division can round t to zero; keep the strict interval.
    if !(t > 0.0 && t < t_max) {
        return None;
    }
    Some(TriangleHit {
        t,
        b1: v * inv_det,
        b2: w * inv_det,
    })
}

/// The barycentric weights `(b1, b2)` that [`intersect_triangle`] returns for a triangle the
/// ray is known to hit (the SIMD kernels' winner, found without its barycentrics).
///
/// Bit for bit the same numbers: the edge functions come from the same [`edges`] (same
/// operations in the same order, IEEE `f32` with no FMA, the same `f64` fallback), `det` is
/// the same sum `u + v + w`, and `b1 = v · (1/det)`, `b2 = w · (1/det)` are the same products.
/// What is left out is what only decides *whether* the triangle is hit — the sign tests, the
/// scaled distance and `t` — about a third of the kernel's instructions. The callers
/// debug-assert the identity against [`intersect_triangle`].
#[inline(always)]
pub(crate) fn barycentrics(ray: &WatertightRay, v0: Vec3, v1: Vec3, v2: Vec3) -> (f32, f32) {
    let Edges { u, v, w, .. } = edges(ray, v0, v1, v2);
    let inv_det = 1.0 / (u + v + w);
    (v * inv_det, w * inv_det)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn hit(o: Vec3, d: Vec3, tri: [Vec3; 3]) -> Option<TriangleHit> {
        let ray = Ray::new(o, d);
        intersect_triangle(
            &WatertightRay::new(&ray),
            f32::INFINITY,
            tri[0],
            tri[1],
            tri[2],
        )
    }

    #[test]
    fn barycentrics_reconstruct_the_hit_point() {
        let tri = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let h = hit(Vec3::new(0.25, 0.5, 2.0), Vec3::new(0.0, 0.0, -1.0), tri).unwrap();
        assert!((h.t - 2.0).abs() < 1e-6);
        assert!((h.b1 - 0.25).abs() < 1e-6 && (h.b2 - 0.5).abs() < 1e-6);
        // Both sides, and not behind the origin.
        assert!(hit(Vec3::new(0.25, 0.5, -2.0), Vec3::Z, tri).is_some());
        assert!(hit(Vec3::new(0.25, 0.5, -2.0), -Vec3::Z, tri).is_none());
        assert!(hit(Vec3::new(1.25, 0.5, 2.0), -Vec3::Z, tri).is_none());
    }

    /// `barycentrics` returns `intersect_triangle`'s `b1`, `b2` bit for bit on every hit:
    /// random rays and triangles, and rays through a vertex or an edge midpoint (edge
    /// functions exactly zero, the `f64` path).
    #[test]
    fn barycentrics_are_the_kernels_bit_for_bit() {
        let mut unit = crate::test_rng::unit_floats(0x9e37_79b9u64);
        let mut f = move || unit() * 2.0 - 1.0;
        let (mut hits, mut zero_edges) = (0, 0);
        for i in 0..20_000 {
            let mut v = || Vec3::new(f(), f(), f());
            let tri = [v(), v(), v()];
            let o = 3.0 * v();
            let target = match i % 3 {
                0 => tri[i / 3 % 3],
                1 => 0.5 * (tri[0] + tri[1]),
                _ => tri[0] + 0.3 * (tri[1] - tri[0]) + 0.3 * (tri[2] - tri[0]) + 0.2 * v(),
            };
            let ray = WatertightRay::new(&Ray::new(o, target - o));
            let Some(h) = intersect_triangle(&ray, f32::INFINITY, tri[0], tri[1], tri[2]) else {
                continue;
            };
            hits += 1;
            zero_edges += usize::from(h.b1 == 0.0 || h.b2 == 0.0 || h.b1 + h.b2 == 1.0);
            let (b1, b2) = barycentrics(&ray, tri[0], tri[1], tri[2]);
            assert_eq!(
                (b1.to_bits(), b2.to_bits()),
                (h.b1.to_bits(), h.b2.to_bits())
            );
        }
        // The cases the test is for did occur.
        assert!(
            hits > 10_000 && zero_edges > 100,
            "{hits} hits, {zero_edges} on an edge"
        );
    }

    /// The paper's preparation as it was written before the table (nested comparisons, the
    /// cyclic axes, the swap, three divisions): the reference for the table and the one
    /// division.
    fn reference(ray: &Ray) -> ([usize; 3], [f32; 3]) {
        let d = ray.dir.to_array();
        let a = ray.dir.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        ([kx, ky, kz], [d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]])
    }

    /// `WatertightRay::new` (table and one 4-lane division) prepares every direction as the
    /// nested comparisons and three divisions did, bit for bit: every direction made of
    /// `±0`, `±0.75`, `±1`, `±3`, `±∞` and NaN (ties, zero and negative-zero components, the
    /// invalid ones too), and 20 000 random ones.
    #[test]
    fn ray_preparation_is_the_papers_rule_bit_for_bit() {
        let dirs = crate::test_rng::special_directions(0x5eed_0001u64, 20_000);
        // A NaN quotient's payload is the hardware's either way; compare NaN as NaN.
        let bits = |s: f32| if s.is_nan() { u32::MAX } else { s.to_bits() };
        for d in dirs {
            // `Ray::new` would normalise; the preparation takes the direction as it is.
            let ray = Ray {
                dir: d,
                ..Ray::new(Vec3::new(0.5, -2.0, 1.0), Vec3::Z)
            };
            let w = WatertightRay::new(&ray);
            let (axes, s) = reference(&ray);
            assert_eq!(
                [w.kx as usize, w.ky as usize, w.kz as usize],
                axes,
                "axes of {d:?}"
            );
            assert_eq!(
                [bits(w.sx), bits(w.sy), bits(w.sz)],
                s.map(bits),
                "shear of {d:?}"
            );
            assert_eq!(w.origin, ray.origin);
        }
    }

    /// An octahedron (a closed mesh) with vertices perturbed off the axes.
    fn octahedron(jitter: f32) -> (Vec<Vec3>, Vec<[usize; 3]>) {
        let v = vec![
            Vec3::new(1.0 + jitter, 0.1, -0.05),
            Vec3::new(-1.0, 0.05 * jitter, 0.1),
            Vec3::new(0.07, 1.0, 0.03),
            Vec3::new(-0.02, -1.0 - jitter, 0.05),
            Vec3::new(0.1, 0.02, 1.0),
            Vec3::new(-0.03, 0.1 * jitter, -1.0),
        ];
        let f = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        (v, f)
    }

    proptest! {
        /// From inside a closed mesh, a ray aimed at any point of any edge or vertex hits the
        /// mesh: shared edges and vertices do not leak.
        #[test]
        fn closed_mesh_does_not_leak(jitter in -0.3f32..0.3, s in 0.0f32..=1.0,
                                     ox in -0.2f32..0.2, oy in -0.2f32..0.2, oz in -0.2f32..0.2,
                                     edge in 0usize..24) {
            let (v, f) = octahedron(jitter);
            let face = f[edge / 3];
            let (a, b) = (v[face[edge % 3]], v[face[(edge + 1) % 3]]);
            let o = Vec3::new(ox, oy, oz);
            for target in [a + s * (b - a), a] {
                let d = (target - o).normalize();
                let hits = f.iter().filter(|t| hit(o, d, [v[t[0]], v[t[1]], v[t[2]]]).is_some()).count();
                prop_assert!(hits >= 1, "ray toward {target:?} slipped through");
            }
        }
    }
}
