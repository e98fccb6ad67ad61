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
        for (rays, hits) in rays.chunks(LANES).zip(hits.chunks_mut(LANES)) {
            let (quad, active) = padded(rays);
            let found = self.closest4(flat, &quad, active);
            hits.copy_from_slice(&found[..rays.len()]);
        }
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
        for (rays, blocked) in rays.chunks(LANES).zip(blocked.chunks_mut(LANES)) {
            let (quad, active) = padded(rays);
            let bits = self.any4(flat, &quad, active);
            for (i, b) in blocked.iter_mut().enumerate() {
                *b = bits >> i & 1 != 0;
            }
        }
    }

    /// The closest hits of four rays through the flat top level (lanes outside `active` are
    /// padding: computed, never read).
    #[inline(always)]
    fn closest4(&self, flat: &FlatTop, rays: &[Ray; LANES], active: u32) -> [Option<Hit>; LANES] {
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
                    && let Some((group, prims, first)) = self.direct_instance(i)
                {
                    let w = watertight.get_or_insert_with(|| WatertightLanes::new(&r));
                    let before = best;
                    let redo = w.closest(group, prims, first, lanes, &mut best);
                    if redo != 0 {
                        best = self.closest_per_ray(item, rays, redo, before, best);
                    }
                } else {
                    best = self.closest_per_ray(item, rays, lanes, best, best);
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
        let found = best.t.lt(r.t_max).bitmask();
        let (t, prim, b1, b2) = (
            best.t.to_array(),
            best.prim.to_array(),
            best.b1.to_array(),
            best.b2.to_array(),
        );
        std::array::from_fn(|i| {
            (found >> i & 1 != 0).then(|| Hit {
                t: t[i],
                prim: prim[i].to_bits(),
                b1: b1[i],
                b2: b2[i],
            })
        })
    }

    /// `best` with the lanes of `lanes` replaced by the one-ray test of `item` on their rays
    /// against `from`'s closest hit (the answer kept where the item is not nearer): the
    /// per-lane path of the items the lanes do not test, and the lanes a triangle's zero edge
    /// function sends back.
    #[inline(never)]
    fn closest_per_ray(
        &self,
        item: FlatItem,
        rays: &[Ray; LANES],
        lanes: u32,
        from: Best4,
        best: Best4,
    ) -> Best4 {
        let mut out = best.lanes();
        let from = from.lanes();
        let mut m = lanes;
        while m != 0 {
            let lane = m.trailing_zeros() as usize;
            m &= m - 1;
            let t_max = from[0][lane];
            let hit = match self.closest(item, &rays[lane], t_max) {
                Some((t, h)) if t < t_max => [h.t, f32::from_bits(h.prim), h.b1, h.b2],
                _ => from.map(|row| row[lane]),
            };
            for (row, v) in out.iter_mut().zip(hit) {
                row[lane] = v;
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
            for (item, entered) in flat.entered_lanes(&r, r.t_max) {
                let lanes = entered & active & !blocked;
                if lanes == 0 {
                    continue;
                }
                let redo = if let FlatItem::Instance(i) = item
                    && let Some((group, prims, _)) = self.direct_instance(i)
                {
                    let w = watertight.get_or_insert_with(|| WatertightLanes::new(&r));
                    let (hit, redo) = w.any(group, prims, r.t_max, lanes);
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
    /// All four rays share `[kx, ky, kz]`: a vertex coordinate is picked once for the four.
    Shared([usize; 3]),
    /// The rays differ: per lane, `kz = 0` or `1` (else `2`), and whether `kx`, `ky` swap.
    Mixed { kz0: Mask4, kz1: Mask4, swap: Mask4 },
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
        // The `(kz + 1) % 3`, `(kz + 2) % 3` and `kz` coordinates of a vector.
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
        let axes = match (kz0.bitmask(), kz1.bitmask(), swap.bitmask()) {
            (a, b, s)
                if matches!(a, 0 | 0b1111)
                    && matches!(b, 0 | 0b1111)
                    && matches!(s, 0 | 0b1111) =>
            {
                let kz = if a != 0 {
                    0
                } else if b != 0 {
                    1
                } else {
                    2
                };
                let (kx, ky) = ((kz + 1) % 3, (kz + 2) % 3);
                Axes::Shared(if s != 0 { [ky, kx, kz] } else { [kx, ky, kz] })
            }
            _ => Axes::Mixed { kz0, kz1, swap },
        };
        Self {
            o: [swap.select(o2, o1), swap.select(o1, o2), oz],
            sx: dx / dz,
            sy: dy / dz,
            sz: F32x4::splat(1.0) / dz,
            axes,
        }
    }

    /// Vertex `vertex` of the triangle in lane `tri` of `g`, in each ray's permuted axes
    /// (`[v[kx], v[ky], v[kz]]` per lane).
    #[inline(always)]
    fn vertex(&self, g: &Tri4, tri: usize, vertex: usize) -> [F32x4; 3] {
        let coord = |axis: usize| F32x4::splat(g.v[3 * vertex + axis][tri]);
        match &self.axes {
            Axes::Shared(k) => k.map(coord),
            Axes::Mixed { kz0, kz1, swap } => {
                let (x, y, z) = (coord(0), coord(1), coord(2));
                let c1 = kz0.select(y, kz1.select(z, x));
                let c2 = kz0.select(z, kz1.select(x, y));
                let cz = kz0.select(x, kz1.select(y, z));
                [swap.select(c2, c1), swap.select(c1, c2), cz]
            }
        }
    }

    /// Triangle `tri` of `g` against the four rays, `t` accepted in `(0, t_max)` per lane:
    /// `prism_bvh::intersect_triangle` per lane, operation for operation (IEEE `f32`, no FMA),
    /// so the same `t`, `v`, `w`, `1/det` where no edge function is zero. `None` when no lane
    /// of `lanes` is inside all three edges or has a zero edge function (the rest is then
    /// skipped).
    #[inline(always)]
    fn triangle(&self, g: &Tri4, tri: usize, t_max: F32x4, lanes: u32) -> Option<TriLanes> {
        let zero = F32x4::splat(0.0);
        // Shear and scale the vertices (paper, eq. 4).
        let sheared = |vertex: usize| {
            let [x, y, z] = self.vertex(g, tri, vertex);
            let (x, y, z) = (x - self.o[0], y - self.o[1], z - self.o[2]);
            (x - self.sx * z, y - self.sy * z, z)
        };
        let (ax, ay, az) = sheared(0);
        let (bx, by, bz) = sheared(1);
        let (cx, cy, cz) = sheared(2);
        // Scaled barycentrics: the 2-D edge functions (eq. 5).
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        let zero_edge = u.eq(zero).or(v.eq(zero)).or(w.eq(zero));
        let outside = (u.lt(zero).or(v.lt(zero)).or(w.lt(zero)))
            .and(u.gt(zero).or(v.gt(zero)).or(w.gt(zero)));
        let zero_bits = zero_edge.bitmask() & lanes;
        if (!outside.bitmask() & lanes) | zero_bits == 0 {
            return None;
        }
        let det = u + v + w;
        let t_scaled = u * (self.sz * az) + v * (self.sz * bz) + w * (self.sz * cz);
        // `t_scaled · sign(det) > 0`; a NaN `det` (whose scalar sign is NaN, not ±1) leaves
        // `t` NaN below, which fails `t > 0` either way.
        let t_signed = t_scaled * det.signum();
        let inv_det = F32x4::splat(1.0) / det;
        let t = t_scaled * inv_det;
        let hit = t_signed
            .gt(zero)
            .and(t.gt(zero))
            .and(t.lt(t_max))
            .and_not(outside)
            .and_not(det.eq(zero));
        Some(TriLanes {
            hit,
            zero: zero_bits,
            t,
            v,
            w,
            inv_det,
        })
    }

    /// The triangles of a one-group mesh (`prims`: the mesh's triangle index of each lane of
    /// `g`, `first`: the instance's first primitive id) against the lanes `lanes` of `best`,
    /// in lane order, a later triangle winning only with a strictly smaller `t`: per lane
    /// what `tri4::closest_scalar` returns. Gives back the lanes whose answer is not to be
    /// trusted (a zero edge function), for the one-ray test.
    #[inline(always)]
    fn closest(&self, g: &Tri4, prims: &[u32; 4], first: u32, lanes: u32, best: &mut Best4) -> u32 {
        let within = Mask4::from_bitmask(lanes);
        let mut redo = 0;
        for tri in 0..real_lanes(prims) {
            let Some(h) = self.triangle(g, tri, best.t, lanes) else {
                continue;
            };
            redo |= h.zero;
            let prim = F32x4::splat(f32::from_bits(first.wrapping_add(prims[tri])));
            best.take(
                h.hit.and(within),
                h.t,
                prim,
                h.v * h.inv_det,
                h.w * h.inv_det,
            );
        }
        redo
    }

    /// The lanes of `lanes` whose ray hits a triangle of `g` in `(0, t_max)` (with no zero
    /// edge function), and the lanes where a zero edge function leaves the answer to the
    /// one-ray test.
    #[inline(always)]
    fn any(&self, g: &Tri4, prims: &[u32; 4], t_max: F32x4, lanes: u32) -> (u32, u32) {
        let (mut hit, mut redo) = (0, 0);
        for tri in 0..real_lanes(prims) {
            let Some(h) = self.triangle(g, tri, t_max, lanes) else {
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

/// Lanes of a group that hold distinct triangles (the rest repeat the last one, which hits
/// at the same `t` as the original and so never wins nor blocks anything more).
#[inline(always)]
fn real_lanes(prims: &[u32; 4]) -> usize {
    (1..4).find(|&l| prims[l] == prims[l - 1]).unwrap_or(4)
}
