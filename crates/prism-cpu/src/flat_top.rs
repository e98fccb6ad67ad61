//! A flat top level for small scenes: every item is tested in one tight loop instead of a
//! BVH2 traversal.
//!
//! With a handful of items (the default scene has three spheres and one floor mesh) a BVH2
//! over them costs more than the items themselves: the last profile of the default scene had
//! ~690 instructions per top-level query, 41 % of a frame. Here the spheres are tested four
//! at a time from structure-of-arrays lanes ([`prism_bvh::F32x4`]: SSE2 on x86-64, plain
//! arrays elsewhere; its `unsafe` and why it is sound stay in that module), and every other
//! item (mesh instances, boxes, disks) behind a slab test of its world bounds against the
//! closest hit so far.
//!
//! The answers are those of the BVH2 top level, bit for bit, except the winner of an exact
//! tie: each sphere lane repeats [`crate::shape::sphere::intersect`] operation for operation
//! (the same `t`), the other items are tested by the caller's own code, and a box is culled
//! only when its widened slab test misses (as the BVH2's, [`ROBUST_FAR`]), so no hit the
//! BVH2 would accept is lost. Where two items meet the ray at exactly the same `t`, the BVH2
//! keeps the first it visits (its near-child order); the flat loop keeps the first in its own
//! order: the spheres in scene order, then the other items in scene order.

use prism_bvh::{F32x4, Mask4};
use prism_math::{Aabb, Ray, Vec3};

/// The most top-level items (spheres and others together) for which the flat loop replaces
/// the BVH2: past that the BVH2's culling wins. At 16 the loop tests at most four sphere
/// groups and 16 boxes, about the cost of a BVH2 traversal that visits eight of its 31 nodes.
pub const MAX_FLAT_ITEMS: usize = 16;

/// Spheres per lane group.
const LANES: usize = 4;

/// The far slab distance widened by 16 ulps, as the BVH2's box test does
/// (`prism_bvh::raybox`; Ize, "Robust BVH Ray Traversal", JCGT 2013, needs `1 + 2γ₃`): no box
/// is culled that the exact ray enters before the closest hit, nor one whose content beats
/// the closest hit only through the rounding of its own `t`.
const ROBUST_FAR: f32 = 1.0 + 16.0 * f32::EPSILON;

/// Four spheres, one per lane. Unused lanes have a NaN centre: every quantity derived from
/// it is NaN, every comparison false, so such a lane never hits.
#[derive(Clone, Debug)]
struct SphereLanes {
    cx: F32x4,
    cy: F32x4,
    cz: F32x4,
    /// `radius²`, computed once (the scalar test computes the same product per call).
    r2: F32x4,
    /// The shape index of each lane (unused lanes: `u32::MAX`).
    shape: [u32; LANES],
}

impl SphereLanes {
    /// The lanes of up to four spheres `(shape index, centre, radius)`.
    fn new(spheres: &[(u32, Vec3, f32)]) -> Self {
        let lane = |f: &dyn Fn(&(u32, Vec3, f32)) -> f32| {
            F32x4::new(std::array::from_fn(|i| spheres.get(i).map_or(f32::NAN, f)))
        };
        Self {
            cx: lane(&|s| s.1.x),
            cy: lane(&|s| s.1.y),
            cz: lane(&|s| s.1.z),
            r2: lane(&|s| s.2 * s.2),
            shape: std::array::from_fn(|i| spheres.get(i).map_or(u32::MAX, |s| s.0)),
        }
    }

    /// Per lane, the nearest `t ∈ (0, t_max)` of the ray on the lane's sphere, `+∞` where it
    /// misses; `None` where the two tests below find that no lane can hit. Operation for
    /// operation [`crate::shape::sphere::intersect`] (Haines et al., Ray
    /// Tracing Gems ch. 7), its branches as selects: the same `t` bit for bit.
    ///
    /// The divisions and the square root (most of the time: their latencies chain) are skipped
    /// when no lane can hit, by two conservative tests on `b` and `c`, which the exact test
    /// computes anyway:
    /// - the sphere is behind the origin (`c > 0`: outside it; `b > 0`: moving away from the
    ///   centre): then `q = −b − √(a·disc) < 0`, so `t1 = q/a < 0` and `t0 = c/q < 0` in any
    ///   rounding (signs of products and quotients are exact);
    /// - the line misses the sphere by more than rounding: `disc·a` equals `b² − a·c`
    ///   algebraically (`|f − (b/a)·d|² = |f|² − b²/a`); the two forms, as computed, differ by
    ///   less than about `24·u·S` with `S = b² + a·(|f|² + r²)` (`u = 2⁻²⁴`; the rounding of
    ///   `b/a`, of `l`, of its square and of `b² − a·c`, each bounded by a few `u·S`), so a
    ///   lane with `b² − a·c < −2⁻¹⁵·S` (512 `u·S`) has `disc < 0` in the exact test too.
    #[inline(always)]
    fn intersect(&self, r: &LaneRay, t_max: F32x4) -> Option<F32x4> {
        let zero = F32x4::splat(0.0);
        let inf = F32x4::splat(f32::INFINITY);
        // f = origin − centre; b = f·d (half of the quadratic's b); c = |f|² − r².
        let fx = r.ox - self.cx;
        let fy = r.oy - self.cy;
        let fz = r.oz - self.cz;
        let b = fx * r.dx + fy * r.dy + fz * r.dz;
        let ff = fx * fx + fy * fy + fz * fz;
        let c = ff - self.r2;
        let behind = c.gt(zero).and(b.gt(zero));
        let b2 = b * b;
        let scale = b2 + r.a * (ff + self.r2);
        let near_line = (b2 - r.a * c).ge(scale * F32x4::splat(-1.0 / 32768.0));
        if !near_line.and_not(behind).any() {
            return None;
        }
        // l = f − (b/a)·d: the centre's offset from the ray line.
        let k = b / r.a;
        let lx = fx - k * r.dx;
        let ly = fy - k * r.dy;
        let lz = fz - k * r.dz;
        let disc = self.r2 - (lx * lx + ly * ly + lz * lz);
        // q = −b − sign(b)·√(a·disc), t0 = c/q, t1 = q/a.
        let q = -b - b.signum() * (r.a * disc).sqrt();
        let t0 = c / q;
        let t1 = q / r.a;
        // The swap `if t0 > t1`, the range tests and the early return on `disc < 0`.
        let swap = t0.gt(t1);
        let (lo, hi) = (swap.select(t1, t0), swap.select(t0, t1));
        let near = lo.gt(zero).and(lo.lt(t_max));
        let far = hi.gt(zero).and(hi.lt(t_max));
        let t = near.select(lo, hi);
        Some(near.or(far).and(disc.ge(zero)).select(t, inf))
    }
}

/// A ray's origin, direction and `a = dir·dir` in every lane, or (for the batched queries,
/// [`RayLanes`]) four rays, one per lane.
pub(crate) struct LaneRay {
    pub(crate) ox: F32x4,
    pub(crate) oy: F32x4,
    pub(crate) oz: F32x4,
    pub(crate) dx: F32x4,
    pub(crate) dy: F32x4,
    pub(crate) dz: F32x4,
    /// `dir·dir`: `(dx·dx + dy·dy) + dz·dz`, as [`Vec3::length_squared`] sums it.
    a: F32x4,
}

impl LaneRay {
    #[inline(always)]
    fn new(ray: &Ray) -> Self {
        let (o, d) = (ray.origin, ray.dir);
        Self {
            ox: F32x4::splat(o.x),
            oy: F32x4::splat(o.y),
            oz: F32x4::splat(o.z),
            dx: F32x4::splat(d.x),
            dy: F32x4::splat(d.y),
            dz: F32x4::splat(d.z),
            a: F32x4::splat(d.length_squared()),
        }
    }
}

/// A top-level item other than a sphere, as the caller numbers it (an instance, a shape).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlatItem {
    /// An instance index.
    Instance(u32),
    /// A shape index.
    Shape(u32),
}

/// The caller's side of the queries of a [`FlatTop`]: its hit records and its own tests of
/// the items other than spheres. A trait rather than closures, so that its methods can be
/// always inlined (a closure that tested the floor mesh of the default scene stayed a call,
/// taking its ray and answer through memory).
pub trait FlatItems {
    /// The caller's hit record.
    type Hit;
    /// The hit record of sphere `shape` at `t`.
    fn sphere(&self, shape: u32, t: f32) -> Self::Hit;
    /// The closest hit of `item` on `ray` below `t_max` (which replaces `ray.t_max`: a
    /// copy of the ray with the lower `t_max` written into it was read back before the store
    /// could forward, on every test of the floor of the default scene), with its `t`.
    fn closest(&self, item: FlatItem, ray: &Ray, t_max: f32) -> Option<(f32, Self::Hit)>;
    /// Whether `item` lies on `ray` in `(0, ray.t_max)`.
    fn occluded(&self, item: FlatItem, ray: &Ray) -> bool;
}

/// A non-sphere item and its world bounds, `x, y, z` in the first three lanes and NaN in the
/// last (which the slab test then ignores, see [`SlabRay::hits`]).
#[derive(Clone, Copy, Debug)]
struct Boxed {
    min: F32x4,
    max: F32x4,
    item: FlatItem,
    /// The same bounds as scalars, for the slab test of four rays at once
    /// ([`RayLanes::entered`]).
    bounds: Aabb,
    /// The axis of the box's smallest extent (the floor quad's: its normal), whose slab the
    /// occlusion test of four rays takes first ([`RayLanes::entered_thin_first`]).
    thin: usize,
}

/// The flat top level: spheres in lane groups, the other items behind their boxes.
#[derive(Clone, Debug, Default)]
pub struct FlatTop {
    spheres: Vec<SphereLanes>,
    others: Vec<Boxed>,
    /// Every sphere alone in all four lanes, in scene order, with its shape index: the
    /// sphere test of four rays at once ([`FlatTop::closest_sphere_lanes`]).
    broadcast: Vec<(u32, SphereLanes)>,
}

/// A ray prepared for the slab tests of [`FlatTop`] (octant form, as `prism_bvh::raybox`),
/// the three axes in the first three SIMD lanes: one division for the three reciprocals, and
/// no per-axis choice of which bound is near (that was most of a test's instructions, once
/// per query, for a floor box that most rays miss).
struct SlabRay {
    origin: F32x4,
    inv_dir: F32x4,
    /// The axes the ray goes down (sign bit of the direction, `−0` included).
    neg: Mask4,
}

impl SlabRay {
    #[inline(always)]
    fn new(ray: &Ray) -> Self {
        let (o, d) = (ray.origin, ray.dir);
        let dir = F32x4::new([d.x, d.y, d.z, 1.0]);
        Self {
            origin: F32x4::new([o.x, o.y, o.z, 0.0]),
            inv_dir: F32x4::splat(1.0) / dir,
            neg: dir.sign_mask(),
        }
    }

    /// Whether the ray enters `[min, max]` before `t_max` (Kay & Kajiya's slab test, the far
    /// distance widened by [`ROBUST_FAR`]). A NaN slab distance (a ray in a boundary plane,
    /// `0·∞`) is ignored: boundaries are inclusive. Per axis the scalar loop's `if tn > t0
    /// { t0 = tn }` from `t0 = 0` (and `if tf < t1 { t1 = tf }` from `t1 = t_max`); over the
    /// lanes that is the maximum of `0` and the non-NaN `tn` (the minimum of `t_max` and the
    /// non-NaN `tf`), which is what [`F32x4::greater_or`] and [`F32x4::max_element`] compute,
    /// the box's NaN fourth lane dropping out like a NaN distance.
    #[inline(always)]
    fn hits(&self, b: &Boxed, t_max: f32) -> bool {
        let lo = (b.min - self.origin) * self.inv_dir;
        let hi = (b.max - self.origin) * self.inv_dir;
        let (near, far) = (self.neg.select(hi, lo), self.neg.select(lo, hi));
        let t0 = near.greater_or(F32x4::splat(0.0)).max_element();
        let t1 = far.less_or(F32x4::splat(t_max)).min_element();
        t0 <= t1 * ROBUST_FAR
    }

    /// Bit `i` set for each box `boxes[i]` the ray enters before `t_max` ([`SlabRay::hits`];
    /// at most [`MAX_FLAT_ITEMS`] boxes). All boxes are tested before any item is: the set-up
    /// of an item's own test (the floor mesh's watertight ray) no longer sits in front of the
    /// loop, where the compiler had hoisted it, paid by every query (two thirds of the
    /// default scene's closest-hit queries miss the floor's box).
    #[inline(always)]
    fn entered(&self, boxes: &[Boxed], t_max: f32) -> u32 {
        boxes
            .iter()
            .enumerate()
            .fold(0, |bits, (i, b)| bits | (self.hits(b, t_max) as u32) << i)
    }
}

impl FlatTop {
    /// The flat top level over `spheres` (`(shape index, centre, radius)`) and `others`
    /// (items with their world bounds), each tested in the order given; `None` when they are
    /// more than [`MAX_FLAT_ITEMS`].
    pub fn new(spheres: &[(u32, Vec3, f32)], others: &[(FlatItem, Aabb)]) -> Option<Self> {
        if spheres.len() + others.len() > MAX_FLAT_ITEMS {
            return None;
        }
        let spheres_in_order = spheres;
        let spheres = spheres.chunks(LANES).map(SphereLanes::new).collect();
        let others = others
            .iter()
            .map(|&(item, b)| Boxed {
                min: F32x4::new([b.min.x, b.min.y, b.min.z, f32::NAN]),
                max: F32x4::new([b.max.x, b.max.y, b.max.z, f32::NAN]),
                item,
                bounds: b,
                thin: thinnest_axis(&b),
            })
            .collect();
        let broadcast = spheres_in_order
            .iter()
            .map(|&s| (s.0, SphereLanes::new(&[s; LANES])))
            .collect();
        Some(Self {
            spheres,
            others,
            broadcast,
        })
    }

    /// The nearest hit in `(0, ray.t_max)`: a sphere becomes `items.sphere(shape, t)`; every
    /// other item whose box the ray enters before the closest sphere hit is tested, in order,
    /// by `items.closest(item, ray, t_max)` with `t_max` lowered to the closest hit so far,
    /// which returns the item's `t` (below the given `t_max`) and its hit record. A later
    /// item wins only with a strictly smaller `t` (see the [module docs](self) on ties). (A
    /// box is culled against the spheres' hit, not against an earlier item's: the boxes are
    /// all tested first, [`SlabRay::entered`]; the item's own test against the lowered
    /// `t_max` gives the same answer.)
    #[inline(always)]
    pub fn closest_hit<I: FlatItems>(&self, ray: &Ray, items: &I) -> Option<I::Hit> {
        let mut t_max = ray.t_max;
        let mut best = None;
        if !self.spheres.is_empty() {
            let lane_ray = LaneRay::new(ray);
            let limit = F32x4::splat(ray.t_max);
            let mut winner = None;
            for group in &self.spheres {
                // The first lane of the smallest `t`: what a lane-by-lane loop keeping only
                // strictly smaller `t` picks.
                // (A group `intersect` skips has no lane below `+∞`.)
                let Some(ts) = group.intersect(&lane_ray, limit) else {
                    continue;
                };
                let (t, lane) = ts.min_lane();
                if t < t_max {
                    t_max = t;
                    winner = Some(group.shape[lane]);
                }
            }
            best = winner.map(|shape| items.sphere(shape, t_max));
        }
        if !self.others.is_empty() {
            let mut entered = SlabRay::new(ray).entered(&self.others, t_max);
            while entered != 0 {
                let b = &self.others[entered.trailing_zeros() as usize];
                entered &= entered - 1;
                if let Some((t, h)) = items.closest(b.item, ray, t_max)
                    && t < t_max
                {
                    t_max = t;
                    best = Some(h);
                }
            }
        }
        best
    }

    /// Whether anything lies on the ray in `(0, ray.t_max)`: any sphere, or any other item
    /// whose box the ray enters and for which `items.occluded(item, ray)` is true. Stops at
    /// the first.
    #[inline(always)]
    pub fn any_hit<I: FlatItems>(&self, ray: &Ray, items: &I) -> bool {
        if !self.spheres.is_empty() {
            let lane_ray = LaneRay::new(ray);
            let limit = F32x4::splat(ray.t_max);
            let inf = F32x4::splat(f32::INFINITY);
            for group in &self.spheres {
                if group
                    .intersect(&lane_ray, limit)
                    .is_some_and(|ts| ts.lt(inf).any())
                {
                    return true;
                }
            }
        }
        if !self.others.is_empty() {
            let mut entered = SlabRay::new(ray).entered(&self.others, ray.t_max);
            while entered != 0 {
                let b = &self.others[entered.trailing_zeros() as usize];
                entered &= entered - 1;
                if items.occluded(b.item, ray) {
                    return true;
                }
            }
        }
        false
    }

    /// The number of spheres and of other items (for the tally of the `bvh-cost` view).
    pub fn counts(&self) -> (usize, usize) {
        let spheres = self
            .spheres
            .iter()
            .flat_map(|g| g.shape)
            .filter(|&s| s != u32::MAX)
            .count();
        (spheres, self.others.len())
    }
}

/// The axis along which `b` is thinnest (the first of equal ones).
fn thinnest_axis(b: &Aabb) -> usize {
    let e = (b.max - b.min).to_array();
    (1..3).fold(0, |k, i| if e[i] < e[k] { i } else { k })
}

/// Four rays, one per SIMD lane: what the batched queries ([`crate::batch_query`]) test the
/// flat top level's items with. Each lane computes what the one-ray queries compute for its
/// ray, operation for operation.
pub(crate) struct RayLanes {
    /// Origins, directions and `dir·dir`.
    pub(crate) ray: LaneRay,
    /// The rays' own `t_max`.
    pub(crate) t_max: F32x4,
    /// `1/dir` per axis ([`SlabRay`]'s reciprocals, the same divisions).
    inv: [F32x4; 3],
    /// Per axis, the lanes whose direction has its sign bit set ([`SlabRay`]'s `neg`).
    neg: [Mask4; 3],
}

impl RayLanes {
    /// Lane `i` holds `rays[i]`.
    #[inline(always)]
    pub(crate) fn new(rays: &[Ray; LANES]) -> Self {
        // Each ray as two rows of four consecutive fields (one load each where `Ray`'s
        // fields lie in order), transposed into lanes: moves only, the values unchanged.
        let front = |r: &Ray| F32x4::new([r.origin.x, r.origin.y, r.origin.z, r.dir.x]);
        let back = |r: &Ray| F32x4::new([r.dir.y, r.dir.z, r.t_max, r.time]);
        let [ox, oy, oz, dx] = F32x4::transpose([
            front(&rays[0]),
            front(&rays[1]),
            front(&rays[2]),
            front(&rays[3]),
        ]);
        let [dy, dz, t_max, _] = F32x4::transpose([
            back(&rays[0]),
            back(&rays[1]),
            back(&rays[2]),
            back(&rays[3]),
        ]);
        let one = F32x4::splat(1.0);
        Self {
            ray: LaneRay {
                ox,
                oy,
                oz,
                dx,
                dy,
                dz,
                a: dx * dx + dy * dy + dz * dz,
            },
            t_max,
            inv: [one / dx, one / dy, one / dz],
            neg: [dx.sign_mask(), dy.sign_mask(), dz.sign_mask()],
        }
    }

    /// Per lane, whether its ray enters `b` before the lane's `t_max`: [`SlabRay::hits`] for
    /// each ray. The same slab distances from the same operations; `t0` is the largest of `0`
    /// and the non-NaN near distances and `t1` the smallest of `t_max` and the non-NaN far
    /// ones, as there (which distance is folded in first cannot change the value: no NaN
    /// reaches a comparison that keeps it, and a `±0` tie gives the same `t0 ≤ t1·(1+16ε)`).
    #[inline(always)]
    fn entered(&self, b: &Aabb, t_max: F32x4) -> Mask4 {
        let r = &self.ray;
        let (min, max) = (b.min.to_array(), b.max.to_array());
        let o = [r.ox, r.oy, r.oz];
        let mut t0 = F32x4::splat(0.0);
        let mut t1 = t_max;
        for k in 0..3 {
            let lo = (F32x4::splat(min[k]) - o[k]) * self.inv[k];
            let hi = (F32x4::splat(max[k]) - o[k]) * self.inv[k];
            let (near, far) = (self.neg[k].select(hi, lo), self.neg[k].select(lo, hi));
            t0 = near.greater_or(t0);
            t1 = far.less_or(t1);
        }
        (t1 * F32x4::splat(ROBUST_FAR)).ge(t0)
    }

    /// The bits of the lanes whose ray enters `b` before the lane's `t_max`, as
    /// [`RayLanes::entered`], with the slab of axis `K` first and the others only when some
    /// lane is still inside after it. The same bits: the mask does not depend on the order
    /// in which the axes are folded in (see there), and folding in more axes only raises
    /// `t0` and lowers `t1` (and `t1·(1+16ε)` rounds monotonically), so a lane outside after
    /// axis `K` alone stays outside.
    #[inline(always)]
    fn entered_from<const K: usize>(&self, b: &Aabb, t_max: F32x4) -> u32 {
        let r = &self.ray;
        let (min, max) = (b.min.to_array(), b.max.to_array());
        let o = [r.ox, r.oy, r.oz];
        let far_scale = F32x4::splat(ROBUST_FAR);
        let slab = |k: usize, t0: F32x4, t1: F32x4| {
            let lo = (F32x4::splat(min[k]) - o[k]) * self.inv[k];
            let hi = (F32x4::splat(max[k]) - o[k]) * self.inv[k];
            let (near, far) = (self.neg[k].select(hi, lo), self.neg[k].select(lo, hi));
            (near.greater_or(t0), far.less_or(t1))
        };
        let (t0, t1) = slab(K, F32x4::splat(0.0), t_max);
        if !(t1 * far_scale).ge(t0).any() {
            return 0;
        }
        let (t0, t1) = slab((K + 1) % 3, t0, t1);
        let (t0, t1) = slab((K + 2) % 3, t0, t1);
        (t1 * far_scale).ge(t0).bitmask()
    }

    /// [`RayLanes::entered_from`] with the box's thinnest axis first (the floor's normal:
    /// most shadow rays leave the floor's plane and are outside after that slab alone).
    #[inline(always)]
    fn entered_thin_first(&self, b: &Boxed, t_max: F32x4) -> u32 {
        match b.thin {
            0 => self.entered_from::<0>(&b.bounds, t_max),
            1 => self.entered_from::<1>(&b.bounds, t_max),
            _ => self.entered_from::<2>(&b.bounds, t_max),
        }
    }
}

/// The flat top level's queries of four rays at once: the pieces [`crate::batch_query`]
/// puts together in the one-ray queries' order.
impl FlatTop {
    /// Per lane, the nearest sphere hit of its ray in `(0, t_max)` and the sphere's
    /// primitive id `first_shape_prim + shape index` (as `f32` bits): `t_max` and `u32::MAX`
    /// where no sphere is hit. The spheres in
    /// scene order, a later one winning only with a strictly smaller `t`: in each lane what
    /// [`FlatTop::closest_hit`]'s sphere groups find (the first lane of a group on a tie,
    /// the earlier group across groups), each `t` from [`SphereLanes::intersect`].
    #[inline(always)]
    pub(crate) fn closest_sphere_lanes(
        &self,
        r: &RayLanes,
        first_shape_prim: u32,
    ) -> (F32x4, F32x4) {
        let mut t = r.t_max;
        let mut shape = F32x4::splat(f32::from_bits(u32::MAX));
        for (s, sphere) in &self.broadcast {
            let Some(ts) = sphere.intersect(&r.ray, r.t_max) else {
                continue;
            };
            let nearer = ts.lt(t);
            t = nearer.select(ts, t);
            let prim = first_shape_prim.wrapping_add(*s);
            shape = nearer.select(F32x4::splat(f32::from_bits(prim)), shape);
        }
        (t, shape)
    }

    /// Bit `i` set where some sphere lies on ray `i` in `(0, t_max)`, as in
    /// [`FlatTop::any_hit`]; stops once every lane of `lanes` is (only those bits count).
    #[inline(always)]
    pub(crate) fn any_sphere_lanes(&self, r: &RayLanes, lanes: u32) -> u32 {
        let inf = F32x4::splat(f32::INFINITY);
        let mut blocked = 0;
        for (_, sphere) in &self.broadcast {
            let Some(ts) = sphere.intersect(&r.ray, r.t_max) else {
                continue;
            };
            blocked |= ts.lt(inf).bitmask();
            if blocked & lanes == lanes {
                break;
            }
        }
        blocked
    }

    /// The items other than spheres, in the order [`FlatTop::closest_hit`] tests them, each
    /// with the bits of the lanes whose ray enters its box before the lane's `t_max`
    /// ([`SlabRay::entered`] per lane).
    #[inline(always)]
    pub(crate) fn entered_lanes(
        &self,
        r: &RayLanes,
        t_max: F32x4,
    ) -> impl Iterator<Item = (FlatItem, u32)> {
        self.others
            .iter()
            .map(move |b| (b.item, r.entered(&b.bounds, t_max).bitmask()))
    }

    /// [`FlatTop::entered_lanes`] against the rays' own `t_max`, each box's thinnest slab
    /// first (the same bits, [`RayLanes::entered_from`]): for the occlusion queries, whose
    /// rays mostly leave the floor's plane.
    #[inline(always)]
    pub(crate) fn entered_lanes_thin_first(
        &self,
        r: &RayLanes,
    ) -> impl Iterator<Item = (FlatItem, u32)> {
        self.others
            .iter()
            .map(move |b| (b.item, r.entered_thin_first(b, r.t_max)))
    }

    /// Whether there are items other than spheres.
    pub(crate) fn has_others(&self) -> bool {
        !self.others.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The scalar slab test the lanes replace: per axis the near and far bound picked by the
    /// direction's sign, `t0`/`t1` narrowed only by comparisons that hold (NaN ignored).
    fn scalar_hits(ray: &Ray, min: [f32; 3], max: [f32; 3], t_max: f32) -> bool {
        let (o, d) = (ray.origin.to_array(), ray.dir.to_array());
        let (mut t0, mut t1) = (0.0f32, t_max);
        for k in 0..3 {
            let inv = 1.0 / d[k];
            let (near, far) = if d[k].is_sign_negative() {
                (max[k], min[k])
            } else {
                (min[k], max[k])
            };
            let tn = (near - o[k]) * inv;
            let tf = (far - o[k]) * inv;
            if tn > t0 {
                t0 = tn;
            }
            if tf < t1 {
                t1 = tf;
            }
        }
        t0 <= t1 * ROBUST_FAR
    }

    /// A coordinate that is often exactly on a box boundary or zero (rays in a boundary
    /// plane, axis-parallel rays, `±0` directions), else anywhere.
    fn coord() -> impl Strategy<Value = f32> {
        prop_oneof![
            Just(0.0f32),
            Just(-0.0f32),
            Just(1.0f32),
            Just(-1.0f32),
            -3.0f32..3.0,
        ]
    }

    fn vec3() -> impl Strategy<Value = Vec3> {
        (coord(), coord(), coord()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    proptest! {
        /// The lane slab test answers as the scalar one, boundary cases included.
        #[test]
        fn lane_slab_test_is_the_scalar_one(
            origin in vec3(),
            dir in vec3(),
            t_max in prop_oneof![Just(f32::INFINITY), 0.0f32..10.0],
            lo in vec3(),
            size in (0.0f32..2.0, 0.0f32..2.0, 0.0f32..2.0),
        ) {
            let min = lo;
            let max = lo + Vec3::new(size.0, size.1, size.2);
            let ray = Ray::segment(origin, dir, t_max);
            let b = Boxed {
                min: F32x4::new([min.x, min.y, min.z, f32::NAN]),
                max: F32x4::new([max.x, max.y, max.z, f32::NAN]),
                item: FlatItem::Shape(0),
                bounds: Aabb::new(min, max),
                thin: 0,
            };
            prop_assert_eq!(
                SlabRay::new(&ray).hits(&b, t_max),
                scalar_hits(&ray, min.to_array(), max.to_array(), t_max)
            );
        }

        /// The four-ray slab test from any axis first answers as the one in axis order and
        /// as the one-ray test, lane by lane (flat boxes and rays in their planes included).
        #[test]
        fn slab_lanes_from_any_axis_are_the_slab_lanes(
            rays in prop::collection::vec(
                (vec3(), vec3(), prop_oneof![Just(f32::INFINITY), 0.0f32..10.0]),
                4,
            ),
            lo in vec3(),
            size in (
                prop_oneof![Just(0.0f32), 0.0f32..2.0],
                prop_oneof![Just(0.0f32), 0.0f32..2.0],
                prop_oneof![Just(0.0f32), 0.0f32..2.0],
            ),
        ) {
            let rays: [Ray; LANES] =
                std::array::from_fn(|i| Ray::segment(rays[i].0, rays[i].1, rays[i].2));
            let b = Aabb::new(lo, lo + Vec3::new(size.0, size.1, size.2));
            let boxed = Boxed {
                min: F32x4::new([b.min.x, b.min.y, b.min.z, f32::NAN]),
                max: F32x4::new([b.max.x, b.max.y, b.max.z, f32::NAN]),
                item: FlatItem::Shape(0),
                bounds: b,
                thin: thinnest_axis(&b),
            };
            let r = RayLanes::new(&rays);
            let want = r.entered(&b, r.t_max).bitmask();
            prop_assert_eq!(r.entered_from::<0>(&b, r.t_max), want);
            prop_assert_eq!(r.entered_from::<1>(&b, r.t_max), want);
            prop_assert_eq!(r.entered_from::<2>(&b, r.t_max), want);
            prop_assert_eq!(r.entered_thin_first(&boxed, r.t_max), want);
            for (i, ray) in rays.iter().enumerate() {
                let one = SlabRay::new(ray).hits(&boxed, ray.t_max);
                prop_assert_eq!(want >> i & 1 != 0, one, "lane {}", i);
                // The lanes as loaded hold the rays' own values.
                let lane = |v: F32x4| v.to_array()[i].to_bits();
                prop_assert_eq!(
                    [r.ray.ox, r.ray.oy, r.ray.oz, r.ray.dx, r.ray.dy, r.ray.dz, r.t_max].map(lane),
                    [ray.origin.x, ray.origin.y, ray.origin.z, ray.dir.x, ray.dir.y, ray.dir.z, ray.t_max]
                        .map(f32::to_bits)
                );
            }
        }
    }
}
