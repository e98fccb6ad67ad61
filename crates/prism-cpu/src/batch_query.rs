//! Batched ray queries: [`SceneAccel::closest_hits`] and [`SceneAccel::any_hits`] answer a
//! slice of rays in one call, each ray exactly as the one-ray query would (the same `t`,
//! primitive and barycentrics bit for bit, the same winner of an exact tie).
//!
//! For a scene on the flat top level ([`crate::flat_top`]) the rays go four at a time, one
//! per SIMD lane ([`prism_bvh::F32x4`]), through the items in the one-ray queries' order:
//! - each sphere, broadcast, against the four rays ([`FlatTop::closest_sphere_lanes`]: the
//!   operations of `shape::sphere::intersect` per lane);
//! - each other item behind its box, culled per lane by the same slab test against the
//!   closest sphere hit; a one-group mesh given in world space (the floor quad) by the
//!   watertight test of Woop, Benthin & Wald ("Watertight Ray/Triangle Intersection", JCGT
//!   2013) across the four rays ([`WatertightLanes`]: the operations of
//!   `prism_bvh::intersect_triangle` per lane, each ray's axis permutation and shear as
//!   lane selects, or one choice for the four when they share it), every other item (BVH
//!   meshes, placed or cut-out instances, boxes, disks) by its own one-ray test, lane by
//!   lane, with the lane's closest hit so far;
//! - then the infinite planes, per lane.
//!
//! A lane where a triangle's edge function is exactly zero (where the one-ray test redoes it
//! in `f64`) takes that mesh's one-ray test instead. Scenes on the BVH2 top level take the
//! one-ray queries ray by ray.

use crate::accel::{Hit, SceneAccel};
use crate::flat_top::{FlatItem, FlatItems, FlatTop, RayLanes};
use prism_bvh::{F32x4, Mask4, Tri4};
use prism_math::Ray;

/// Rays per lane group.
const LANES: usize = 4;

impl SceneAccel {
    /// `hits[i] = self.closest_hit(&rays[i])` for every `i`, bit for bit.
    ///
    /// Panics when `rays` and `hits` differ in length.
    pub fn closest_hits(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), hits.len(), "closest_hits: one answer per ray");
        let Some(flat) = self.flat_top() else {
            for (ray, hit) in rays.iter().zip(hits) {
                *hit = self.closest_hit(ray);
            }
            return;
        };
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (just detected), all `closest_hits_avx2` requires.
            return unsafe { self.closest_hits_avx2(flat, rays, hits) };
        }
        self.closest_hits_lanes(flat, rays, hits);
    }

    /// `blocked[i] = self.any_hit(&rays[i])` for every `i`.
    ///
    /// Panics when `rays` and `blocked` differ in length.
    pub fn any_hits(&self, rays: &[Ray], blocked: &mut [bool]) {
        assert_eq!(rays.len(), blocked.len(), "any_hits: one answer per ray");
        let Some(flat) = self.flat_top() else {
            for (ray, b) in rays.iter().zip(blocked) {
                *b = self.any_hit(ray);
            }
            return;
        };
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: as in `closest_hits`.
            return unsafe { self.any_hits_avx2(flat, rays, blocked) };
        }
        self.any_hits_lanes(flat, rays, blocked);
    }

    /// [`SceneAccel::closest_hits_lanes`] compiled for AVX2: the same SSE operations in VEX
    /// form (three operands, no register copies) and the lane selects as `blendvps`; the
    /// same IEEE results.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn closest_hits_avx2(&self, flat: &FlatTop, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.closest_hits_lanes(flat, rays, hits);
    }

    /// [`SceneAccel::any_hits_lanes`] compiled for AVX2 (see `closest_hits_avx2`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn any_hits_avx2(&self, flat: &FlatTop, rays: &[Ray], blocked: &mut [bool]) {
        self.any_hits_lanes(flat, rays, blocked);
    }

    /// The closest hits through the flat top level, four rays at a time (a last group of
    /// fewer padded with copies of its last ray).
    #[inline(always)]
    fn closest_hits_lanes(&self, flat: &FlatTop, rays: &[Ray], hits: &mut [Option<Hit>]) {
        let mut ray_quads = rays.chunks_exact(LANES);
        let mut hit_quads = hits.chunks_exact_mut(LANES);
        for (quad, out) in (&mut ray_quads).zip(&mut hit_quads) {
            let quad: &[Ray; LANES] = quad.try_into().expect("chunks of four");
            self.closest4(flat, quad, 0b1111, out);
        }
        let (rest, out) = (ray_quads.remainder(), hit_quads.into_remainder());
        if !rest.is_empty() {
            let (quad, active) = padded(rest);
            self.closest4(flat, &quad, active, out);
        }
    }

    /// The occlusion of each ray through the flat top level, four rays at a time.
    #[inline(always)]
    fn any_hits_lanes(&self, flat: &FlatTop, rays: &[Ray], blocked: &mut [bool]) {
        let mut ray_quads = rays.chunks_exact(LANES);
        let mut out_quads = blocked.chunks_exact_mut(LANES);
        // Bit `i` of `bits` to byte `i` (shifts by 0, 7, 14, 21 put bit `i` at bit `8·i`).
        let write = |out: &mut [bool], bits: u32| {
            let bytes = (bits.wrapping_mul(0x0020_4081) & 0x0101_0101).to_le_bytes();
            for (b, &byte) in out.iter_mut().zip(&bytes) {
                *b = byte != 0;
            }
        };
        for (quad, out) in (&mut ray_quads).zip(&mut out_quads) {
            let quad: &[Ray; LANES] = quad.try_into().expect("chunks of four");
            write(out, self.any4(flat, quad, 0b1111));
        }
        let (rest, out) = (ray_quads.remainder(), out_quads.into_remainder());
        if !rest.is_empty() {
            let (quad, active) = padded(rest);
            write(out, self.any4(flat, &quad, active));
        }
    }

    /// The closest hits of four rays through the flat top level, written to `out` (one per
    /// ray; lanes outside `active` are padding: computed, never written).
    #[inline(always)]
    fn closest4(&self, flat: &FlatTop, rays: &[Ray; LANES], active: u32, out: &mut [Option<Hit>]) {
        let r = RayLanes::new(rays);
        let zero = F32x4::splat(0.0);
        let first_shape = self.triangle_count();
        let (t, prim) = flat.closest_sphere_lanes(&r, first_shape);
        let mut best = Best4 {
            t,
            prim,
            b1: zero,
            b2: zero,
        };
        if flat.has_others() {
            // Every box is culled against the spheres' hit, as in `FlatTop::closest_hit`.
            let mut watertight = None;
            for (item, entered) in flat.entered_lanes(&r, best.t) {
                let lanes = entered & active;
                if lanes == 0 {
                    continue;
                }
                if let FlatItem::Instance(i) = item
                    && let Some((group, first)) = self.direct_instance(i)
                {
                    let w = watertight.get_or_insert_with(|| WatertightLanes::new(&r));
                    let redo = w.closest(group, first, lanes, &mut best);
                    if redo != 0 {
                        best = self.closest_per_ray(item, rays, redo, best);
                    }
                } else {
                    best = self.closest_per_ray(item, rays, lanes, best);
                }
            }
        }
        for (s, point, normal) in self.planes() {
            // `plane::intersect` per lane. Its `denom == 0` miss needs no test of its own:
            // then `t` is `±∞` or NaN, which no `(0, t_max)` holds.
            let denom = r.ray.dx * F32x4::splat(normal.x)
                + r.ray.dy * F32x4::splat(normal.y)
                + r.ray.dz * F32x4::splat(normal.z);
            let num = (F32x4::splat(point.x) - r.ray.ox) * F32x4::splat(normal.x)
                + (F32x4::splat(point.y) - r.ray.oy) * F32x4::splat(normal.y)
                + (F32x4::splat(point.z) - r.ray.oz) * F32x4::splat(normal.z);
            let t = num / denom;
            let prim = F32x4::splat(f32::from_bits(first_shape.wrapping_add(s)));
            best.take(t.gt(zero).and(t.lt(best.t)), t, prim, zero, zero);
        }
        best.write(best.t.lt(r.t_max).bitmask(), out);
    }

    /// `best` with the lanes of `lanes` given the one-ray test of `item` on their rays
    /// below their closest hit so far (which stays where the item is not nearer): the
    /// per-lane path of the items the lanes do not test, and the lanes a triangle's zero edge
    /// function sends back.
    #[inline(never)]
    fn closest_per_ray(
        &self,
        item: FlatItem,
        rays: &[Ray; LANES],
        lanes: u32,
        best: Best4,
    ) -> Best4 {
        let mut out = best.lanes();
        let mut m = lanes;
        while m != 0 {
            let lane = m.trailing_zeros() as usize;
            m &= m - 1;
            let t_max = out[0][lane];
            if let Some((t, h)) = self.closest(item, &rays[lane], t_max)
                && t < t_max
            {
                let hit = [h.t, f32::from_bits(h.prim), h.b1, h.b2];
                for (row, v) in out.iter_mut().zip(hit) {
                    row[lane] = v;
                }
            }
        }
        Best4::from_lanes(out)
    }

    /// The lanes of `active` whose ray is blocked, through the flat top level.
    #[inline(always)]
    fn any4(&self, flat: &FlatTop, rays: &[Ray; LANES], active: u32) -> u32 {
        let r = RayLanes::new(rays);
        let mut blocked = flat.any_sphere_lanes(&r, active) & active;
        if blocked == active {
            return blocked;
        }
        if flat.has_others() {
            let mut watertight = None;
            for (item, entered) in flat.entered_lanes_thin_first(&r) {
                let lanes = entered & active & !blocked;
                if lanes == 0 {
                    continue;
                }
                let redo = if let FlatItem::Instance(i) = item
                    && let Some((group, _)) = self.direct_instance(i)
                {
                    let w = watertight.get_or_insert_with(|| WatertightLanes::new(&r));
                    let (hit, redo) = w.any(group, r.t_max, lanes);
                    blocked |= hit;
                    redo & !blocked
                } else {
                    lanes
                };
                let mut m = redo;
                while m != 0 {
                    let lane = m.trailing_zeros() as usize;
                    m &= m - 1;
                    if self.occluded(item, &rays[lane]) {
                        blocked |= 1 << lane;
                    }
                }
                if blocked == active {
                    return blocked;
                }
            }
        }
        let zero = F32x4::splat(0.0);
        for (_, point, normal) in self.planes() {
            // As in `closest4`.
            let denom = r.ray.dx * F32x4::splat(normal.x)
                + r.ray.dy * F32x4::splat(normal.y)
                + r.ray.dz * F32x4::splat(normal.z);
            let num = (F32x4::splat(point.x) - r.ray.ox) * F32x4::splat(normal.x)
                + (F32x4::splat(point.y) - r.ray.oy) * F32x4::splat(normal.y)
                + (F32x4::splat(point.z) - r.ray.oz) * F32x4::splat(normal.z);
            let t = num / denom;
            blocked |= t.gt(zero).and(t.lt(r.t_max)).bitmask() & active;
            if blocked == active {
                break;
            }
        }
        blocked
    }
}

/// Up to four rays as four lanes, the last repeated in the spare ones, and the bits of the
/// lanes that hold the given rays.
#[inline(always)]
fn padded(rays: &[Ray]) -> ([Ray; LANES], u32) {
    let last = rays[rays.len() - 1];
    (
        std::array::from_fn(|i| rays.get(i).copied().unwrap_or(last)),
        (1 << rays.len()) - 1,
    )
}

/// The closest hit so far of four rays, one per lane: `t` (the ray's `t_max` while none),
/// primitive id (as `f32` bits) and barycentrics.
#[derive(Clone, Copy)]
struct Best4 {
    t: F32x4,
    prim: F32x4,
    b1: F32x4,
    b2: F32x4,
}

impl Best4 {
    /// The lanes of `m` take the given hit.
    #[inline(always)]
    fn take(&mut self, m: Mask4, t: F32x4, prim: F32x4, b1: F32x4, b2: F32x4) {
        self.t = m.select(t, self.t);
        self.prim = m.select(prim, self.prim);
        self.b1 = m.select(b1, self.b1);
        self.b2 = m.select(b2, self.b2);
    }

    /// `[t, prim, b1, b2]`, each lane by lane.
    #[inline(always)]
    fn lanes(self) -> [[f32; LANES]; 4] {
        [self.t, self.prim, self.b1, self.b2].map(F32x4::to_array)
    }

    /// Writes lane `i` to `out[i]` for every `i < out.len()` (at most four): `Some` of the
    /// hit where bit `i` of `found` is set, else `None`. Four misses (rays into the sky) are
    /// four tags; otherwise the lanes transposed into one row per hit, `[t, prim, b1, b2]`
    /// (moves only), each written whole, then the misses.
    #[inline(always)]
    fn write(self, found: u32, out: &mut [Option<Hit>]) {
        if found == 0 {
            out.fill(None);
            return;
        }
        let rows = F32x4::transpose([self.t, self.prim, self.b1, self.b2]);
        for (o, row) in out.iter_mut().zip(rows) {
            let [t, prim, b1, b2] = row.to_array();
            *o = Some(Hit {
                t,
                prim: prim.to_bits(),
                b1,
                b2,
            });
        }
        let mut missed = !found & ((1 << out.len()) - 1);
        while missed != 0 {
            out[missed.trailing_zeros() as usize] = None;
            missed &= missed - 1;
        }
    }

    /// The inverse of [`Best4::lanes`].
    #[inline(always)]
    fn from_lanes(l: [[f32; LANES]; 4]) -> Self {
        let [t, prim, b1, b2] = l.map(F32x4::new);
        Self { t, prim, b1, b2 }
    }
}

/// Which axis of each ray is which in the watertight test: `kz` the one of the largest
/// `|dir|`, `kx`, `ky` the next two cyclically, swapped when `dir[kz] < 0`.
enum Axes {
    /// All four rays share the axes: the index of [`DirectGroup::axes`] whose rows hold
    /// them (`2·kz + swap`).
    Shared(usize),
    /// The rays differ: per lane, `kz = 0` or `1` (else `2`), and whether `kx`, `ky` swap.
    Mixed { kz0: Mask4, kz1: Mask4, swap: Mask4 },
}

/// `[kx, ky, kz]` for the dominant axis `kz`, swapped or not (`WatertightRay::new`).
const fn axes(kz: usize, swap: bool) -> [usize; 3] {
    let (kx, ky) = ((kz + 1) % 3, (kz + 2) % 3);
    if swap { [ky, kx, kz] } else { [kx, ky, kz] }
}

/// The index of [`Axes::Shared`] that holds the axes as given (`kz = 2`, no swap).
const AS_GIVEN: usize = 4;

/// A mesh of one group of at most four triangles (the floor quad) as the lanes test it:
/// the group with its rows permuted for each of the six axis orders (so that the rows of a
/// ray's `kx, ky, kz` are fixed offsets), the triangle index of each lane, and how many
/// lanes hold distinct triangles.
#[derive(Clone, Debug)]
pub(crate) struct DirectGroup {
    /// `axes[2·kz + swap]`: row `3·vertex + i` holds axis `axes(kz, swap)[i]` of the vertex.
    axes: [Tri4; 6],
    prims: [u32; 4],
    /// Lanes that hold distinct triangles (the rest repeat the last one, which hits at the
    /// same `t` as the original and so never wins nor blocks anything more).
    real: usize,
    /// Whether the group is two triangles, a quad split along its diagonal, `(a, b, c)` and
    /// `(a, c, d)` (bit for bit the same `a` and `c`): then the closest-hit test shares two
    /// sheared vertices and an edge function between them ([`WatertightLanes::quad`]). (Not
    /// the occlusion test: few shadow rays enter the floor's box, and there the shared path
    /// made the compiler spill the rays' lanes of every group: +2.3 M instructions on the
    /// default frame's shadow rays.)
    quad: bool,
}

impl DirectGroup {
    /// The group `g`, whose lane `i` holds the mesh's triangle `prims[i]`.
    pub(crate) fn new(g: &Tri4, prims: &[u32; 4]) -> Self {
        let permuted = |i: usize| {
            let k = axes(i / 2, i % 2 == 1);
            Tri4 {
                v: std::array::from_fn(|row| g.v[3 * (row / 3) + k[row % 3]]),
            }
        };
        let real = (1..4).find(|&l| prims[l] == prims[l - 1]).unwrap_or(4);
        let row = |vertex: usize, i: usize, tri: usize| g.v[3 * vertex + i][tri].to_bits();
        Self {
            axes: std::array::from_fn(permuted),
            prims: *prims,
            real,
            quad: real == 2
                && (0..3).all(|i| row(0, i, 1) == row(0, i, 0) && row(1, i, 1) == row(2, i, 0)),
        }
    }
}

/// The watertight ray of [`prism_bvh::WatertightRay::new`] for four rays, one per lane:
/// the origin in each ray's permuted axes and the shear `sx, sy, sz`, from the same
/// comparisons and divisions.
struct WatertightLanes {
    /// `origin[kx]`, `origin[ky]`, `origin[kz]`.
    o: [F32x4; 3],
    sx: F32x4,
    sy: F32x4,
    sz: F32x4,
    axes: Axes,
}

/// The 2-D edge functions of a sheared triangle `(a, b, c)` (paper, eq. 5), the scaled
/// barycentrics: `u` of edge `b → c`, `v` of `c → a`, `w` of `a → b`.
#[derive(Clone, Copy)]
struct Edges {
    u: F32x4,
    v: F32x4,
    w: F32x4,
}

impl Edges {
    #[inline(always)]
    fn new(a: &[F32x4; 3], b: &[F32x4; 3], c: &[F32x4; 3]) -> Self {
        Self {
            u: c[0] * b[1] - c[1] * b[0],
            v: a[0] * c[1] - a[1] * c[0],
            w: b[0] * a[1] - b[1] * a[0],
        }
    }
}

/// One triangle against four rays: the lanes it is hit in (below each lane's `t_max`), the
/// lanes with an exactly zero edge function (whose answer the one-ray test gives instead),
/// and per lane `t`, the scaled barycentrics `v`, `w` and `1/det`.
struct TriLanes {
    hit: Mask4,
    zero: u32,
    t: F32x4,
    v: F32x4,
    w: F32x4,
    inv_det: F32x4,
}

impl WatertightLanes {
    /// The watertight rays of `r`'s four rays.
    #[inline(always)]
    fn new(r: &RayLanes) -> Self {
        let r = &r.ray;
        let zero = F32x4::splat(0.0);
        // `kz`: `if a.x > a.y { if a.x > a.z {0} else {2} } else if a.y > a.z {1} else {2}`.
        let (ax, ay, az) = (r.dx.abs(), r.dy.abs(), r.dz.abs());
        let x_over_y = ax.gt(ay);
        let kz0 = x_over_y.and(ax.gt(az));
        let kz1 = ay.gt(az).and_not(x_over_y);
        let uniform = |m: u32| m == 0 || m == 0b1111;
        let (b0, b1) = (kz0.bitmask(), kz1.bitmask());
        if uniform(b0) && uniform(b1) {
            // One `kz` for the four rays (the usual case: neighbouring rays): the axes are
            // picked by index, with no lane selects.
            let kz = if b0 != 0 {
                0
            } else if b1 != 0 {
                1
            } else {
                2
            };
            let (d, o) = ([r.dx, r.dy, r.dz], [r.ox, r.oy, r.oz]);
            let dz = d[kz];
            let swap = dz.lt(zero).bitmask();
            if uniform(swap) {
                let [kx, ky, kz] = axes(kz, swap != 0);
                return Self {
                    o: [o[kx], o[ky], o[kz]],
                    sx: d[kx] / dz,
                    sy: d[ky] / dz,
                    sz: F32x4::splat(1.0) / dz,
                    axes: Axes::Shared(2 * kz + usize::from(swap != 0)),
                };
            }
        }
        // The `(kz + 1) % 3`, `(kz + 2) % 3` and `kz` coordinates of a vector, per lane.
        let cyclic = |x: F32x4, y: F32x4, z: F32x4| {
            (
                kz0.select(y, kz1.select(z, x)),
                kz0.select(z, kz1.select(x, y)),
                kz0.select(x, kz1.select(y, z)),
            )
        };
        let (d1, d2, dz) = cyclic(r.dx, r.dy, r.dz);
        let swap = dz.lt(zero);
        let (dx, dy) = (swap.select(d2, d1), swap.select(d1, d2));
        let (o1, o2, oz) = cyclic(r.ox, r.oy, r.oz);
        Self {
            o: [swap.select(o2, o1), swap.select(o1, o2), oz],
            sx: dx / dz,
            sy: dy / dz,
            sz: F32x4::splat(1.0) / dz,
            axes: Axes::Mixed { kz0, kz1, swap },
        }
    }

    /// Vertex `vertex` of the triangle in lane `tri`, in each ray's permuted axes
    /// (`[v[kx], v[ky], v[kz]]` per lane): from `g`, the rows already in the rays' shared
    /// order, or (`MIXED`) the rows as given, picked per lane.
    #[inline(always)]
    fn vertex<const MIXED: bool>(&self, g: &Tri4, tri: usize, vertex: usize) -> [F32x4; 3] {
        let coord = |i: usize| F32x4::splat(g.v[3 * vertex + i][tri]);
        let (x, y, z) = (coord(0), coord(1), coord(2));
        match &self.axes {
            Axes::Mixed { kz0, kz1, swap } if MIXED => {
                let c1 = kz0.select(y, kz1.select(z, x));
                let c2 = kz0.select(z, kz1.select(x, y));
                let cz = kz0.select(x, kz1.select(y, z));
                [swap.select(c2, c1), swap.select(c1, c2), cz]
            }
            _ => [x, y, z],
        }
    }

    /// Triangle `tri` of `g` (see [`WatertightLanes::vertex`]) against the four rays, `t` accepted in `(0, t_max)` per lane:
    /// `prism_bvh::intersect_triangle` per lane, operation for operation (IEEE `f32`, no FMA),
    /// so the same `t`, `v`, `w`, `1/det` where no edge function is zero. `None` when no lane
    /// of `lanes` is inside all three edges or has a zero edge function (the rest is then
    /// skipped).
    ///
    /// Where no edge function is zero the scalar test's rejections come down to fewer
    /// tests: "outside" (mixed signs) is "some sign bit set, not all" (as `tri4`'s kernel
    /// tests it; a NaN edge function, which may land either way, gives a NaN `t`); inside,
    /// `u, v, w` share a sign, so `det = u + v + w ≠ 0`, and `t = t_scaled · (1/det) > 0`
    /// implies `t_scaled · sign(det) > 0`: so `det == 0` and `t_scaled · sign(det) ≤ 0`
    /// reject nothing that `t > 0` keeps.
    #[inline(always)]
    fn triangle<const MIXED: bool>(
        &self,
        g: &Tri4,
        tri: usize,
        t_max: F32x4,
        lanes: u32,
    ) -> Option<TriLanes> {
        let a = self.sheared::<MIXED>(g, tri, 0);
        let b = self.sheared::<MIXED>(g, tri, 1);
        let c = self.sheared::<MIXED>(g, tri, 2);
        let e = Edges::new(&a, &b, &c);
        let szz = [self.sz * a[2], self.sz * b[2], self.sz * c[2]];
        self.finish(&e, szz, t_max, lanes)
    }

    /// Vertex `vertex` of triangle `tri` of `g` sheared and scaled into the ray's space
    /// (paper, eq. 4): `(x − sx·z, y − sy·z, z)` of the vertex minus the origin, in the
    /// permuted axes.
    #[inline(always)]
    fn sheared<const MIXED: bool>(&self, g: &Tri4, tri: usize, vertex: usize) -> [F32x4; 3] {
        let [x, y, z] = self.vertex::<MIXED>(g, tri, vertex);
        let (x, y, z) = (x - self.o[0], y - self.o[1], z - self.o[2]);
        [x - self.sx * z, y - self.sy * z, z]
    }

    /// The rest of [`WatertightLanes::triangle`] from the triangle's edge functions `e` and
    /// its sheared vertices' `sz·z` (`szz`).
    #[inline(always)]
    fn finish(&self, e: &Edges, szz: [F32x4; 3], t_max: F32x4, lanes: u32) -> Option<TriLanes> {
        let zero = F32x4::splat(0.0);
        let Edges { u, v, w } = *e;
        let zero_bits = u.eq(zero).or(v.eq(zero)).or(w.eq(zero)).bitmask() & lanes;
        let (su, sv, sw) = (u.sign_mask(), v.sign_mask(), w.sign_mask());
        let outside = su.or(sv).or(sw).and_not(su.and(sv).and(sw));
        if (!outside.bitmask() & lanes) | zero_bits == 0 {
            return None;
        }
        let det = u + v + w;
        let t_scaled = u * szz[0] + v * szz[1] + w * szz[2];
        let inv_det = F32x4::splat(1.0) / det;
        let t = t_scaled * inv_det;
        let hit = t.gt(zero).and(t.lt(t_max)).and_not(outside);
        Some(TriLanes {
            hit,
            zero: zero_bits,
            t,
            v,
            w,
            inv_det,
        })
    }

    /// Triangles 0 and 1 of `g`, a quad `(a, b, c)`, `(a, c, d)` ([`DirectGroup::quad`]),
    /// against the four rays: what [`WatertightLanes::triangle`] computes for each before
    /// [`WatertightLanes::finish`] (its edge functions and `sz·z`), from four sheared
    /// vertices instead of six and five edge functions instead of six. The second
    /// triangle's `w` is edge `c → a`, the negation of the first's `v` (edge `a → c`):
    /// `bx·ay − by·ax` there is `fl(q − p)` for the first's `fl(p − q)`, with the same
    /// products `p = ax·cy`, `q = ay·cx`, and round-to-nearest is symmetric, so `fl(q − p)
    /// = −fl(p − q)` whenever `p ≠ q`; where `p = q` both are `+0`, a zero edge function in
    /// both triangles, whose lanes the one-ray test answers and whose other values nothing
    /// reads; where they are NaN (the NaN's sign may differ) `det` and `t` are NaN, no hit
    /// either way. The shared vertices' `sz·z` are shared too.
    #[inline(always)]
    fn quad<const MIXED: bool>(&self, g: &Tri4) -> [(Edges, [F32x4; 3]); 2] {
        let a = self.sheared::<MIXED>(g, 0, 0);
        let b = self.sheared::<MIXED>(g, 0, 1);
        let c = self.sheared::<MIXED>(g, 0, 2);
        let d = self.sheared::<MIXED>(g, 1, 2);
        let first = Edges::new(&a, &b, &c);
        let second = Edges {
            u: d[0] * c[1] - d[1] * c[0],
            v: a[0] * d[1] - a[1] * d[0],
            w: -first.v,
        };
        let (sa, sb) = (self.sz * a[2], self.sz * b[2]);
        let (sc, sd) = (self.sz * c[2], self.sz * d[2]);
        [(first, [sa, sb, sc]), (second, [sa, sc, sd])]
    }

    /// The triangles of a one-group mesh (`first`: the instance's first primitive id)
    /// against the lanes `lanes` of `best`, in lane order, a later triangle winning only with
    /// a strictly smaller `t`: per lane what `tri4::closest_scalar` returns. Gives back the
    /// lanes where a triangle has a zero edge function: from that triangle on such a lane is
    /// left as it was, for the one-ray test of the whole mesh below its closest hit so far,
    /// which then finds what that test would have found from the start (the earlier
    /// triangles, exact, are not below their own best `t`, and a later one wins a tie
    /// against them in neither).
    #[inline(always)]
    fn closest(&self, d: &DirectGroup, first: u32, lanes: u32, best: &mut Best4) -> u32 {
        match self.axes {
            Axes::Shared(k) => self.closest_in::<false>(&d.axes[k], d, first, lanes, best),
            Axes::Mixed { .. } => self.closest_in::<true>(&d.axes[AS_GIVEN], d, first, lanes, best),
        }
    }

    /// [`WatertightLanes::closest`] with the vertices from `g` (see
    /// [`WatertightLanes::vertex`]).
    #[inline(always)]
    fn closest_in<const MIXED: bool>(
        &self,
        g: &Tri4,
        d: &DirectGroup,
        first: u32,
        lanes: u32,
        best: &mut Best4,
    ) -> u32 {
        let mut redo = 0;
        let mut within = Mask4::from_bitmask(lanes);
        let mut take = |h: TriLanes, tri: usize, redo: &mut u32, best: &mut Best4| {
            if h.zero != 0 {
                *redo |= h.zero;
                within = Mask4::from_bitmask(lanes & !*redo);
            }
            let take = h.hit.and(within);
            if take.any() {
                let prim = F32x4::splat(f32::from_bits(first.wrapping_add(d.prims[tri])));
                best.take(take, h.t, prim, h.v * h.inv_det, h.w * h.inv_det);
            }
        };
        if d.quad {
            // The two triangles in order, as the loop below takes them.
            let [(e0, s0), (e1, s1)] = self.quad::<MIXED>(g);
            if let Some(h) = self.finish(&e0, s0, best.t, lanes) {
                take(h, 0, &mut redo, best);
            }
            if let Some(h) = self.finish(&e1, s1, best.t, lanes & !redo) {
                take(h, 1, &mut redo, best);
            }
            return redo;
        }
        for tri in 0..4 {
            if tri == d.real {
                break;
            }
            let Some(h) = self.triangle::<MIXED>(g, tri, best.t, lanes & !redo) else {
                continue;
            };
            take(h, tri, &mut redo, best);
        }
        redo
    }

    /// The lanes of `lanes` whose ray hits a triangle of `d` in `(0, t_max)` (with no zero
    /// edge function), and the lanes where a zero edge function leaves the answer to the
    /// one-ray test.
    #[inline(always)]
    fn any(&self, d: &DirectGroup, t_max: F32x4, lanes: u32) -> (u32, u32) {
        match self.axes {
            Axes::Shared(k) => self.any_in::<false>(&d.axes[k], d, t_max, lanes),
            Axes::Mixed { .. } => self.any_in::<true>(&d.axes[AS_GIVEN], d, t_max, lanes),
        }
    }

    /// [`WatertightLanes::any`] with the vertices from `g` (see [`WatertightLanes::vertex`]).
    #[inline(always)]
    fn any_in<const MIXED: bool>(
        &self,
        g: &Tri4,
        d: &DirectGroup,
        t_max: F32x4,
        lanes: u32,
    ) -> (u32, u32) {
        let (mut hit, mut redo) = (0, 0);
        for tri in 0..4 {
            if tri == d.real {
                break;
            }
            let Some(h) = self.triangle::<MIXED>(g, tri, t_max, lanes) else {
                continue;
            };
            hit |= h.hit.bitmask() & lanes & !h.zero;
            redo |= h.zero;
            if hit == lanes {
                break;
            }
        }
        (hit, redo)
    }
}

#[cfg(test)]
mod tests {
    use crate::accel::{Hit, MeshAccel, SceneAccel};
    use prism_core::ShapeGeometry;
    use prism_math::{Mat4, Quat, Ray, Vec3};
    use proptest::prelude::*;
    use std::sync::Arc;

    fn bits(h: Option<Hit>) -> Option<(u32, u32, u32, u32)> {
        h.map(|h| (h.t.to_bits(), h.prim, h.b1.to_bits(), h.b2.to_bits()))
    }

    /// Checks the batched queries against the one-ray ones on `rays` cut into batches of
    /// every length 0..=17 (from each of the first eight offsets, so that every ray sits in
    /// every lane of a group of four and of eight, with every remainder after the groups of
    /// eight) and on the whole slice.
    fn check(accel: &SceneAccel, rays: &[Ray]) -> Result<(), TestCaseError> {
        let want: Vec<_> = rays.iter().map(|r| bits(accel.closest_hit(r))).collect();
        let want_any: Vec<_> = rays.iter().map(|r| accel.any_hit(r)).collect();
        let mut slices = vec![(0, rays.len())];
        for start in 0..8.min(rays.len() + 1) {
            for len in 0..=17.min(rays.len() - start) {
                slices.push((start, start + len));
            }
        }
        for (a, b) in slices {
            let mut hits = vec![None; b - a];
            accel.closest_hits(&rays[a..b], &mut hits);
            let got: Vec<_> = hits.into_iter().map(bits).collect();
            prop_assert_eq!(&got[..], &want[a..b], "closest, rays {}..{}", a, b);
            let mut blocked = vec![false; b - a];
            accel.any_hits(&rays[a..b], &mut blocked);
            prop_assert_eq!(&blocked[..], &want_any[a..b], "any, rays {}..{}", a, b);
            // The lanes compiled for the baseline target too (what `closest_hits` runs
            // without AVX2).
            if let Some(flat) = accel.flat_top() {
                let mut hits = vec![None; b - a];
                accel.closest_hits_lanes(flat, &rays[a..b], &mut hits);
                let got: Vec<_> = hits.into_iter().map(bits).collect();
                prop_assert_eq!(&got[..], &want[a..b], "baseline closest, rays {}..{}", a, b);
                let mut blocked = vec![false; b - a];
                accel.any_hits_lanes(flat, &rays[a..b], &mut blocked);
                prop_assert_eq!(
                    &blocked[..],
                    &want_any[a..b],
                    "baseline any, rays {}..{}",
                    a,
                    b
                );
            }
        }
        Ok(())
    }

    fn quad(s: f32, y: f32) -> Vec<[Vec3; 3]> {
        let c = [(-s, -s), (s, -s), (s, s), (-s, s)].map(|(x, z)| Vec3::new(x, y, z));
        vec![[c[0], c[1], c[2]], [c[0], c[2], c[3]]]
    }

    /// A world of `spheres`, the floor quad (twice when `twin_floor`: exact ties between
    /// items), small `meshes` and, when `plane`, a plane; all in world space, so that the
    /// flat top level's lane kernels test all of it.
    fn world(
        spheres: &[(Vec3, f32)],
        twin_floor: bool,
        meshes: &[Vec<[Vec3; 3]>],
        plane: Option<Vec3>,
    ) -> SceneAccel {
        let floor = Arc::new(MeshAccel::build(quad(6.0, 0.0)).unwrap());
        let mut instances = vec![(Arc::clone(&floor), Mat4::IDENTITY)];
        if twin_floor {
            instances.push((floor, Mat4::IDENTITY));
        }
        for m in meshes {
            instances.push((
                Arc::new(MeshAccel::build(m.clone()).unwrap()),
                Mat4::IDENTITY,
            ));
        }
        let mut shapes: Vec<ShapeGeometry> = spheres
            .iter()
            .map(|&(center, radius)| ShapeGeometry::Sphere { center, radius })
            .collect();
        if let Some(normal) = plane {
            shapes.push(ShapeGeometry::Plane {
                point: Vec3::new(0.0, -0.5, 0.0),
                normal,
            });
        }
        SceneAccel::build(&instances, shapes).unwrap()
    }

    fn vec3(r: f32) -> impl Strategy<Value = Vec3> {
        (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    /// Spheres overlapping, tiny, huge, and sometimes one repeated (an exact tie).
    fn spheres() -> impl Strategy<Value = Vec<(Vec3, f32)>> {
        let radius = prop_oneof![1e-3f32..1e-2, 0.1f32..2.0, 50.0f32..200.0];
        (
            prop::collection::vec((vec3(4.0), radius), 0..6),
            any::<bool>(),
        )
            .prop_map(|(mut s, twin)| {
                if twin && !s.is_empty() {
                    s.push(s[0]);
                }
                s
            })
    }

    /// One to four loose triangles, or a quad (triangles sharing an edge).
    fn mesh() -> impl Strategy<Value = Vec<[Vec3; 3]>> {
        let loose = prop::collection::vec((vec3(3.0), vec3(3.0), vec3(3.0)), 1..=4)
            .prop_map(|t| t.into_iter().map(|(a, b, c)| [a, b, c]).collect());
        let tilted = (0.2f32..3.0, -2.0f32..2.0).prop_map(|(s, y)| quad(s, y));
        prop_oneof![loose, tilted]
    }

    /// A direction: random, along an axis, with zero components, or in the floor's plane.
    fn dir() -> impl Strategy<Value = Vec3> {
        let axis = (0usize..3, any::<bool>()).prop_map(|(k, neg)| {
            let mut d = [0.0f32; 3];
            d[k] = if neg { -1.0 } else { 1.0 };
            Vec3::from_array(d)
        });
        let zeros = (vec3(1.0), 0usize..3, any::<bool>()).prop_map(|(v, k, neg)| {
            let mut d = v.to_array();
            d[k] = if neg { -0.0 } else { 0.0 };
            Vec3::from_array(d)
        });
        prop_oneof![vec3(1.0), axis, zeros]
    }

    /// How a ray of the test is made from the world's spheres.
    #[derive(Clone, Debug)]
    enum Aim {
        /// From `origin` along `dir`.
        Free(Vec3, Vec3),
        /// From a point of sphere `i`'s surface (or, with no sphere, the floor).
        OffSurface(usize, Vec3, Vec3),
        /// At sphere `i`'s centre from `origin` (inside it, for a large sphere).
        AtCentre(usize, Vec3),
        /// Along the floor's plane, at height 0, in direction `(x, 0, z)`.
        Grazing(Vec3, f32, f32),
    }

    fn aim() -> impl Strategy<Value = Aim> {
        prop_oneof![
            (vec3(8.0), dir()).prop_map(|(o, d)| Aim::Free(o, d)),
            (0usize..8, vec3(1.0), dir()).prop_map(|(i, n, d)| Aim::OffSurface(i, n, d)),
            (0usize..8, vec3(8.0)).prop_map(|(i, o)| Aim::AtCentre(i, o)),
            (vec3(8.0), -1.0f32..1.0, -1.0f32..1.0).prop_map(|(o, x, z)| Aim::Grazing(o, x, z)),
        ]
    }

    fn ray(aim: &Aim, spheres: &[(Vec3, f32)], t_max: f32) -> Option<Ray> {
        let (origin, dir) = match *aim {
            Aim::Free(o, d) => (o, d),
            Aim::OffSurface(i, n, d) => {
                let n = n.try_normalize()?;
                match spheres.get(i % spheres.len().max(1)) {
                    Some(&(c, r)) => (c + r * n, d),
                    None => (Vec3::new(n.x * 4.0, 0.0, n.z * 4.0), d),
                }
            }
            Aim::AtCentre(i, o) => {
                let &(c, _) = spheres.get(i % spheres.len().max(1))?;
                (o, c - o)
            }
            Aim::Grazing(o, x, z) => (Vec3::new(o.x, 0.0, o.z), Vec3::new(x, 0.0, z)),
        };
        (dir.length_squared() > 0.0).then(|| Ray::segment(origin, dir, t_max))
    }

    /// `n` rays near `base`: origins and directions nudged by a few parts in 10⁴ (neighbouring
    /// camera rays, shadow rays toward one light), which mostly share their axis order.
    fn bundle(base: Ray, n: usize, step: Vec3) -> Vec<Ray> {
        (0..n)
            .map(|i| {
                let k = i as f32;
                Ray {
                    origin: base.origin + k * 1e-3 * step,
                    dir: base.dir + k * 1e-4 * Vec3::new(step.z, step.x, step.y),
                    ..base
                }
            })
            .collect()
    }

    fn t_max() -> impl Strategy<Value = f32> {
        prop_oneof![Just(f32::INFINITY), 1e-3f32..1.0, 1.0f32..20.0]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(192))]

        /// Random worlds on the flat top level and rays of every kind: the batched queries
        /// answer as the one-ray ones, bit for bit, in every batch length and lane.
        #[test]
        fn batched_queries_match_the_one_ray_queries(
            spheres in spheres(),
            twin_floor in any::<bool>(),
            meshes in prop::collection::vec(mesh(), 0..3),
            plane in prop::option::of(prop_oneof![Just(Vec3::Y), vec3(1.0)]),
            aims in prop::collection::vec((aim(), t_max()), 0..24),
            coherent in prop::option::of((aim(), vec3(1.0), 1usize..24)),
        ) {
            let accel = world(&spheres, twin_floor, &meshes, plane);
            prop_assert!(accel.flat_top().is_some());
            let mut rays: Vec<Ray> =
                aims.iter().filter_map(|(a, t)| ray(a, &spheres, *t)).collect();
            if let Some((a, step, n)) = coherent
                && let Some(base) = ray(&a, &spheres, f32::INFINITY)
            {
                rays.extend(bundle(base, n, step));
            }
            check(&accel, &rays)?;
        }

        /// Items the lanes do not test (a BVH8 mesh, a placed instance, a box, a disk) are
        /// tested ray by ray among the lane-tested ones, in their order; and a scene too
        /// large for the flat top level takes the one-ray queries.
        #[test]
        fn items_tested_ray_by_ray_keep_their_place(
            spheres in spheres(),
            aims in prop::collection::vec((aim(), t_max()), 0..24),
            many in any::<bool>(),
        ) {
            let grid: Vec<[Vec3; 3]> = (0..9)
                .flat_map(|i| {
                    let (x, z) = ((i % 3) as f32 - 1.5, (i / 3) as f32 - 1.5);
                    let p = |dx: f32, dz: f32| Vec3::new(x + dx, 0.5 + 0.1 * x, z + dz);
                    [[p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)], [p(0.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)]]
                })
                .collect();
            let grid = Arc::new(MeshAccel::build(grid).unwrap());
            let floor = Arc::new(MeshAccel::build(quad(6.0, 0.0)).unwrap());
            let placed = Mat4::from_scale_rotation_translation(
                Vec3::splat(0.5),
                Quat::from_rotation_x(1.1),
                Vec3::new(1.0, 2.0, -1.0),
            );
            // The floor twice around the BVH mesh (ties on both sides of it), and placed.
            let instances = [
                (Arc::clone(&floor), Mat4::IDENTITY),
                (grid, Mat4::IDENTITY),
                (Arc::clone(&floor), Mat4::IDENTITY),
                (floor, placed),
            ];
            let mut shapes: Vec<ShapeGeometry> = spheres
                .iter()
                .map(|&(center, radius)| ShapeGeometry::Sphere { center, radius })
                .collect();
            shapes.push(ShapeGeometry::Box {
                min: Vec3::new(-3.0, 0.0, 1.0),
                max: Vec3::new(-2.0, 1.5, 2.0),
            });
            shapes.push(ShapeGeometry::Disk {
                center: Vec3::new(0.0, 3.0, -2.0),
                normal: Vec3::new(0.0, 0.6, 0.8),
                radius: 0.7,
            });
            if many {
                shapes.extend((0..12).map(|i| ShapeGeometry::Sphere {
                    center: Vec3::new(i as f32 - 6.0, 4.0, 0.0),
                    radius: 0.4,
                }));
            }
            let accel = SceneAccel::build(&instances, shapes).unwrap();
            prop_assert_eq!(accel.flat_top().is_some(), !many);
            let rays: Vec<Ray> = aims.iter().filter_map(|(a, t)| ray(a, &spheres, *t)).collect();
            check(&accel, &rays)?;
        }
    }

    /// The floor quad's two triangles are taken as one quad (its shared vertices and edge
    /// computed once), and loose triangles are not: the property tests above then cover
    /// both paths.
    #[test]
    fn the_floor_quad_shares_its_diagonal() {
        let floor = MeshAccel::build(quad(6.0, 0.0)).unwrap();
        assert!(floor.direct_group().unwrap().quad);
        let loose = MeshAccel::build(vec![
            [Vec3::ZERO, Vec3::X, Vec3::Y],
            [Vec3::Z, Vec3::X, Vec3::ONE],
        ])
        .unwrap();
        assert!(!loose.direct_group().unwrap().quad);
    }

    /// Rays on the lanes' boundary cases: down onto the floor's shared diagonal (a zero edge
    /// function, answered by the one-ray test), along the floor's plane, through a vertex,
    /// and four rays whose axis orders all differ.
    #[test]
    fn edge_cases_match() {
        let accel = world(&[(Vec3::new(0.0, 1.0, 0.0), 1.0)], true, &[], None);
        let mut rays = Vec::new();
        for s in [-0.75f32, -0.3, 0.0, 0.2, 0.6] {
            rays.push(Ray::new(Vec3::new(s, 3.0, s), Vec3::NEG_Y));
            rays.push(Ray::new(Vec3::new(s + 2.0, 3.0, s + 2.0), Vec3::NEG_Y));
        }
        rays.push(Ray::new(Vec3::new(-9.0, 0.0, 0.5), Vec3::X));
        rays.push(Ray::new(Vec3::new(6.0, 5.0, 6.0), Vec3::NEG_Y));
        rays.push(Ray::new(Vec3::new(0.0, 5.0, 0.0), Vec3::NEG_Y));
        for d in [
            Vec3::new(1.0, -0.5, 0.2),
            Vec3::new(0.2, -1.0, 0.5),
            Vec3::new(0.1, -0.5, -1.0),
            Vec3::new(-1.0, -0.9, 0.3),
        ] {
            rays.push(Ray::new(Vec3::new(0.5, 4.0, 2.0), d));
        }
        check(&accel, &rays).unwrap();
        let hits: Vec<_> = rays.iter().map(|r| accel.closest_hit(r)).collect();
        assert!(hits.iter().filter(|h| h.is_some()).count() > rays.len() / 2);
    }
}
