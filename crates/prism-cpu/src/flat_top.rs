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
        let q = self.quadric(r);
        if !self.may_hit(&q, r.a).any() {
            return None;
        }
        Some(self.solve(&q, r, t_max))
    }

    /// The terms of the ray's quadric on each lane's sphere (the first lines of
    /// [`crate::shape::sphere::intersect`]): `f = origin − centre`, `b = f·d` (half of the
    /// quadratic's `b`), `|f|²` and `c = |f|² − r²`.
    #[inline(always)]
    fn quadric(&self, r: &LaneRay) -> Quadric {
        let fx = r.ox - self.cx;
        let fy = r.oy - self.cy;
        let fz = r.oz - self.cz;
        let b = fx * r.dx + fy * r.dy + fz * r.dz;
        let ff = fx * fx + fy * fy + fz * fz;
        let c = ff - self.r2;
        Quadric {
            fx,
            fy,
            fz,
            b,
            ff,
            c,
        }
    }

    /// The lanes the two conservative tests of [`SphereLanes::intersect`] keep (where the
    /// sphere may be hit); `a = dir·dir`.
    #[inline(always)]
    fn may_hit(&self, q: &Quadric, a: F32x4) -> Mask4 {
        let zero = F32x4::splat(0.0);
        let behind = q.c.gt(zero).and(q.b.gt(zero));
        let b2 = q.b * q.b;
        let scale = b2 + a * (q.ff + self.r2);
        let near_line = (b2 - a * q.c).ge(scale * F32x4::splat(-1.0 / 32768.0));
        near_line.and_not(behind)
    }

    /// The exact test of [`SphereLanes::intersect`] from the quadric's terms: per lane the
    /// nearest `t ∈ (0, t_max)`, `+∞` where there is none.
    #[inline(always)]
    fn solve(&self, q: &Quadric, r: &LaneRay, t_max: F32x4) -> F32x4 {
        let zero = F32x4::splat(0.0);
        let inf = F32x4::splat(f32::INFINITY);
        let (b, c) = (q.b, q.c);
        // l = f − (b/a)·d: the centre's offset from the ray line.
        let k = b / r.a;
        let lx = q.fx - k * r.dx;
        let ly = q.fy - k * r.dy;
        let lz = q.fz - k * r.dz;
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
        near.or(far).and(disc.ge(zero)).select(t, inf)
    }
}

/// The terms of a ray's quadric on a sphere, per lane ([`SphereLanes::quadric`]).
struct Quadric {
    fx: F32x4,
    fy: F32x4,
    fz: F32x4,
    b: F32x4,
    ff: F32x4,
    c: F32x4,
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
}

/// The flat top level: spheres in lane groups, the other items behind their boxes.
#[derive(Clone, Debug, Default)]
pub struct FlatTop {
    spheres: Vec<SphereLanes>,
    others: Vec<Boxed>,
    /// Every sphere alone in all four lanes, in scene order, with its shape index: the
    /// sphere test of four rays at once ([`FlatTop::closest_sphere_lanes`]).
    broadcast: Vec<(u32, SphereLanes)>,
    /// Every sphere's `[centre.x, centre.y, centre.z, radius²]`, in scene order (`radius²`
    /// the same product as [`SphereLanes::r2`]): the eight-ray candidate test
    /// ([`FlatTop::sphere_candidates8`]).
    scalars: Vec<[f32; 4]>,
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
            })
            .collect();
        let broadcast = spheres_in_order
            .iter()
            .map(|&s| (s.0, SphereLanes::new(&[s; LANES])))
            .collect();
        let scalars = spheres_in_order
            .iter()
            .map(|&(_, c, r)| [c.x, c.y, c.z, r * r])
            .collect();
        Some(Self {
            spheres,
            others,
            broadcast,
            scalars,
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

/// Eight rays' origins, directions and `dir·dir` in AVX lanes, lane `i` ray `i`
/// ([`RayLanes::octet`]).
#[cfg(target_arch = "x86_64")]
pub(crate) struct LaneRay8 {
    o: [std::arch::x86_64::__m256; 3],
    d: [std::arch::x86_64::__m256; 3],
    a: std::arch::x86_64::__m256,
    t_max: std::arch::x86_64::__m256,
}

// A `Ray` is the row `origin.x, .y, .z, dir.x, .y, .z, t_max, time` of eight `f32`
// (`RayLanes::octet` reads it so).
const _: () = assert!(
    std::mem::size_of::<Ray>() == 32
        && std::mem::offset_of!(Ray, origin) == 0
        && std::mem::offset_of!(Ray, dir) == 12
        && std::mem::offset_of!(Ray, t_max) == 24
        && std::mem::offset_of!(Ray, time) == 28
);

impl RayLanes {
    /// Lane `i` holds `rays[i]`.
    #[inline(always)]
    pub(crate) fn new(rays: &[Ray; LANES]) -> Self {
        let lane =
            |f: fn(&Ray) -> f32| F32x4::new([f(&rays[0]), f(&rays[1]), f(&rays[2]), f(&rays[3])]);
        let (dx, dy, dz) = (lane(|r| r.dir.x), lane(|r| r.dir.y), lane(|r| r.dir.z));
        let o = [
            lane(|r| r.origin.x),
            lane(|r| r.origin.y),
            lane(|r| r.origin.z),
        ];
        Self::from_lanes(
            o,
            [dx, dy, dz],
            dx * dx + dy * dy + dz * dz,
            lane(|r| r.t_max),
        )
    }

    /// The lanes of four rays from their origins, directions, `dir·dir` (summed as
    /// [`LaneRay::a`]) and `t_max`.
    #[inline(always)]
    fn from_lanes(
        [ox, oy, oz]: [F32x4; 3],
        [dx, dy, dz]: [F32x4; 3],
        a: F32x4,
        t_max: F32x4,
    ) -> Self {
        let one = F32x4::splat(1.0);
        Self {
            ray: LaneRay {
                ox,
                oy,
                oz,
                dx,
                dy,
                dz,
                a,
            },
            t_max,
            inv: [one / dx, one / dy, one / dz],
            neg: [dx.sign_mask(), dy.sign_mask(), dz.sign_mask()],
        }
    }

    /// Eight rays in AVX lanes for [`FlatTop::sphere_candidates8`], and as two [`RayLanes`]
    /// (`rays[0..4]`, `rays[4..8]`), each lane the values [`RayLanes::new`] gives it. Each
    /// ray is one 32-byte row (`origin, dir, t_max, time`, the layout asserted below), and
    /// the eight rows are transposed with unpacks and shuffles (16 operations for the eight
    /// fields of eight rays, where building each field lane by lane took four).
    ///
    /// # Safety
    ///
    /// The CPU must have AVX (the batched queries call it only from their AVX2 code, behind
    /// runtime detection).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(crate) unsafe fn octet(rays: &[Ray; 2 * LANES]) -> (LaneRay8, [RayLanes; 2]) {
        use std::arch::x86_64::*;
        // SAFETY: the CPU has AVX (this function's contract); the loads read the 32 bytes of
        // a `Ray` (see `row!`), the other intrinsics touch no memory, and `__m128` and
        // `[f32; 4]` are the same 16 bytes, every bit pattern valid in both.
        unsafe {
            // Straight-line code (macros, no closures): a closure here is not compiled
            // for AVX, so it was neither inlined nor were the intrinsics inlined into it.
            //
            // One ray per row: its 32 bytes are the eight `f32` fields in this order, no
            // padding (asserted beside `LaneRay8`), so one unaligned load reads them, within
            // the `Ray` and all initialised. (Built from the fields, the row took five
            // instructions.)
            macro_rules! row {
                ($r:expr) => {{
                    let r: &Ray = $r;
                    _mm256_loadu_ps((r as *const Ray).cast::<f32>())
                }};
            }
            // Four rows to `[ox | dy]`, `[oy | dz]`, `[oz | t_max]`, `[dx | time]`, the four
            // rays in the lanes of each 128-bit half.
            macro_rules! quad {
                ($q:expr) => {{
                    let q: &[Ray] = $q;
                    let (r0, r1, r2, r3) = (row!(&q[0]), row!(&q[1]), row!(&q[2]), row!(&q[3]));
                    let (t0, t1) = (_mm256_unpacklo_ps(r0, r1), _mm256_unpackhi_ps(r0, r1));
                    let (t2, t3) = (_mm256_unpacklo_ps(r2, r3), _mm256_unpackhi_ps(r2, r3));
                    [
                        _mm256_shuffle_ps::<0x44>(t0, t2),
                        _mm256_shuffle_ps::<0xee>(t0, t2),
                        _mm256_shuffle_ps::<0x44>(t1, t3),
                        _mm256_shuffle_ps::<0xee>(t1, t3),
                    ]
                }};
            }
            let (u, v) = (quad!(&rays[..LANES]), quad!(&rays[LANES..]));
            let ox = _mm256_permute2f128_ps::<0x20>(u[0], v[0]);
            let oy = _mm256_permute2f128_ps::<0x20>(u[1], v[1]);
            let oz = _mm256_permute2f128_ps::<0x20>(u[2], v[2]);
            let dx = _mm256_permute2f128_ps::<0x20>(u[3], v[3]);
            let dy = _mm256_permute2f128_ps::<0x31>(u[0], v[0]);
            let dz = _mm256_permute2f128_ps::<0x31>(u[1], v[1]);
            let t_max = _mm256_permute2f128_ps::<0x31>(u[2], v[2]);
            // `LaneRay::a`, the same sum per lane.
            let a = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                _mm256_mul_ps(dz, dz),
            );
            macro_rules! half {
                ($x:expr, 0) => {
                    F32x4::new(std::mem::transmute::<__m128, [f32; 4]>(
                        _mm256_castps256_ps128($x),
                    ))
                };
                ($x:expr, 1) => {
                    F32x4::new(std::mem::transmute::<__m128, [f32; 4]>(
                        _mm256_extractf128_ps::<1>($x),
                    ))
                };
            }
            macro_rules! lanes {
                ($h:tt) => {
                    Self::from_lanes(
                        [half!(ox, $h), half!(oy, $h), half!(oz, $h)],
                        [half!(dx, $h), half!(dy, $h), half!(dz, $h)],
                        half!(a, $h),
                        half!(t_max, $h),
                    )
                };
            }
            let eight = LaneRay8 {
                o: [ox, oy, oz],
                d: [dx, dy, dz],
                a,
                t_max,
            };
            (eight, [lanes!(0), lanes!(1)])
        }
    }

    /// Bit `i` set where ray `i` enters `b` before its `t_max`: [`SlabRay::hits`] for
    /// each ray. The same slab distances from the same operations; `t0` is the largest of `0`
    /// and the non-NaN near distances and `t1` the smallest of `t_max` and the non-NaN far
    /// ones, as there (which distance is folded in first cannot change the value: no NaN
    /// reaches a comparison that keeps it, and a `±0` tie gives the same `t0 ≤ t1·(1+16ε)`).
    #[inline(always)]
    fn entered(&self, b: &Aabb, t_max: F32x4) -> u32 {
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
        (t1 * F32x4::splat(ROBUST_FAR)).ge(t0).bitmask()
    }
}

/// The flat top level's queries of four rays at once: the pieces [`crate::batch_query`]
/// puts together in the one-ray queries' order.
impl FlatTop {
    /// Nibble `s` (bits `4·s..4·s + 4`) set to the lanes whose ray may hit sphere `s` (in
    /// scene order): the lanes the conservative tests of [`SphereLanes::intersect`] keep.
    /// Only where it is set can the exact test find a hit ([`FlatTop::closest_sphere_lanes`]
    /// runs it there); at most [`MAX_FLAT_ITEMS`] spheres, so the nibbles fit.
    #[inline(always)]
    pub(crate) fn sphere_candidates(&self, r: &RayLanes) -> u64 {
        self.broadcast
            .iter()
            .enumerate()
            .fold(0, |bits, (s, (_, sphere))| {
                let lanes = sphere.may_hit(&sphere.quadric(&r.ray), r.ray.a).bitmask();
                bits | u64::from(lanes) << (4 * s)
            })
    }

    /// [`FlatTop::sphere_candidates`] of eight rays at once in AVX lanes: `[rays 0..4, rays
    /// 4..8]`. Each lane computes the operations of [`SphereLanes::quadric`] and
    /// [`SphereLanes::may_hit`] on the same values in the same order (IEEE `f32`, no FMA),
    /// so the same bits as the four-lane test, for half the instructions.
    ///
    /// # Safety
    ///
    /// The CPU must have AVX (see [`RayLanes::octet`]).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(crate) unsafe fn sphere_candidates8(&self, r: &LaneRay8) -> [u64; 2] {
        use std::arch::x86_64::*;
        // SAFETY: the CPU has AVX (this function's contract); the intrinsics touch no memory.
        unsafe {
            let ([ox, oy, oz], [dx, dy, dz], dd) = (r.o, r.d, r.a);
            let zero = _mm256_setzero_ps();
            let k = _mm256_set1_ps(-1.0 / 32768.0);
            let mut bits = [0u64; 2];
            for (s, &[cx, cy, cz, r2]) in self.scalars.iter().enumerate() {
                let r2 = _mm256_set1_ps(r2);
                // `SphereLanes::quadric`.
                let fx = _mm256_sub_ps(ox, _mm256_set1_ps(cx));
                let fy = _mm256_sub_ps(oy, _mm256_set1_ps(cy));
                let fz = _mm256_sub_ps(oz, _mm256_set1_ps(cz));
                let b = _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(fx, dx), _mm256_mul_ps(fy, dy)),
                    _mm256_mul_ps(fz, dz),
                );
                let ff = _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(fx, fx), _mm256_mul_ps(fy, fy)),
                    _mm256_mul_ps(fz, fz),
                );
                let c = _mm256_sub_ps(ff, r2);
                // `SphereLanes::may_hit` (the `cmpps` predicates of `F32x4::gt` and `ge`).
                let behind = _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GT_OS>(c, zero),
                    _mm256_cmp_ps::<_CMP_GT_OS>(b, zero),
                );
                let b2 = _mm256_mul_ps(b, b);
                let scale = _mm256_add_ps(b2, _mm256_mul_ps(dd, _mm256_add_ps(ff, r2)));
                let near_line = _mm256_cmp_ps::<_CMP_GE_OS>(
                    _mm256_sub_ps(b2, _mm256_mul_ps(dd, c)),
                    _mm256_mul_ps(scale, k),
                );
                let lanes = _mm256_movemask_ps(_mm256_andnot_ps(behind, near_line)) as u64;
                bits[0] |= (lanes & 0xf) << (4 * s);
                bits[1] |= (lanes >> 4) << (4 * s);
            }
            bits
        }
    }

    /// Nibble `i` (bits `4·i..4·i + 4`) set to the lanes whose ray enters the box of item
    /// `i` (of the items other than spheres, in order) before its own `t_max`
    /// ([`RayLanes::entered`] of each).
    #[inline(always)]
    pub(crate) fn entered_bits(&self, r: &RayLanes) -> u64 {
        self.others.iter().enumerate().fold(0, |bits, (i, b)| {
            bits | u64::from(r.entered(&b.bounds, r.t_max)) << (4 * i)
        })
    }

    /// [`FlatTop::entered_bits`] of eight rays at once in AVX lanes: `[rays 0..4, rays
    /// 4..8]`. Per lane the operations of [`RayLanes::entered`] on the same values in the same
    /// order (the reciprocals by the same division, the near and far bound picked by the
    /// direction's sign bit, `maxps`/`minps` with the same operand order), so the same bits.
    ///
    /// # Safety
    ///
    /// The CPU must have AVX (see [`RayLanes::octet`]).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(crate) unsafe fn entered_bits8(&self, r: &LaneRay8) -> [u64; 2] {
        use std::arch::x86_64::*;
        // SAFETY: the CPU has AVX (this function's contract); the intrinsics touch no memory.
        unsafe {
            let one = _mm256_set1_ps(1.0);
            let inv = [
                _mm256_div_ps(one, r.d[0]),
                _mm256_div_ps(one, r.d[1]),
                _mm256_div_ps(one, r.d[2]),
            ];
            let robust = _mm256_set1_ps(ROBUST_FAR);
            let mut bits = [0u64; 2];
            for (i, b) in self.others.iter().enumerate() {
                let (min, max) = (b.bounds.min.to_array(), b.bounds.max.to_array());
                let mut t0 = _mm256_setzero_ps();
                let mut t1 = r.t_max;
                for k in 0..3 {
                    let lo = _mm256_mul_ps(_mm256_sub_ps(_mm256_set1_ps(min[k]), r.o[k]), inv[k]);
                    let hi = _mm256_mul_ps(_mm256_sub_ps(_mm256_set1_ps(max[k]), r.o[k]), inv[k]);
                    // `neg.select(hi, lo)`: `hi` where the direction's sign bit is set.
                    let near = _mm256_blendv_ps(lo, hi, r.d[k]);
                    let far = _mm256_blendv_ps(hi, lo, r.d[k]);
                    t0 = _mm256_max_ps(near, t0);
                    t1 = _mm256_min_ps(far, t1);
                }
                let inside = _mm256_cmp_ps::<_CMP_GE_OS>(_mm256_mul_ps(t1, robust), t0);
                let lanes = _mm256_movemask_ps(inside) as u64;
                bits[0] |= (lanes & 0xf) << (4 * i);
                bits[1] |= (lanes >> 4) << (4 * i);
            }
            bits
        }
    }

    /// Per lane, the nearest sphere hit of its ray in `(0, t_max)` and the sphere's
    /// primitive id `first_shape_prim + shape index` (as `f32` bits): `t_max` and `u32::MAX`
    /// where no sphere is hit. The spheres in scene order, a later one winning only with a
    /// strictly smaller `t`: in each lane what [`FlatTop::closest_hit`]'s sphere groups find
    /// (the first lane of a group on a tie, the earlier group across groups), each `t` from
    /// [`SphereLanes::intersect`]: its exact test on the spheres of `candidates` (from
    /// [`FlatTop::sphere_candidates`]; the others it would skip).
    #[inline(always)]
    pub(crate) fn closest_sphere_lanes(
        &self,
        r: &RayLanes,
        first_shape_prim: u32,
        candidates: u64,
    ) -> (F32x4, F32x4) {
        let mut t = r.t_max;
        let mut shape = F32x4::splat(f32::from_bits(u32::MAX));
        let mut m = candidates;
        while m != 0 {
            let i = m.trailing_zeros() / 4;
            m &= !(0xf << (4 * i));
            let (s, sphere) = &self.broadcast[i as usize];
            let ts = sphere.solve(&sphere.quadric(&r.ray), &r.ray, r.t_max);
            let nearer = ts.lt(t);
            t = nearer.select(ts, t);
            let prim = first_shape_prim.wrapping_add(*s);
            shape = nearer.select(F32x4::splat(f32::from_bits(prim)), shape);
        }
        (t, shape)
    }

    /// Bit `i` set where some sphere lies on ray `i` in `(0, t_max)`, as in
    /// [`FlatTop::any_hit`] (the exact test on the spheres of `candidates`, see
    /// [`FlatTop::closest_sphere_lanes`]); stops once every lane of `lanes` is (only those
    /// bits count).
    #[inline(always)]
    pub(crate) fn any_sphere_lanes(&self, r: &RayLanes, candidates: u64, lanes: u32) -> u32 {
        let inf = F32x4::splat(f32::INFINITY);
        let mut blocked = 0;
        let mut m = candidates;
        while m != 0 {
            let i = m.trailing_zeros() / 4;
            m &= !(0xf << (4 * i));
            let (_, sphere) = &self.broadcast[i as usize];
            let ts = sphere.solve(&sphere.quadric(&r.ray), &r.ray, r.t_max);
            blocked |= ts.lt(inf).bitmask();
            if blocked & lanes == lanes {
                break;
            }
        }
        blocked
    }

    /// The items other than spheres, in the order [`FlatTop::closest_hit`] tests them, each
    /// with its index among them and the bits of the lanes whose ray enters its box before
    /// the lane's `t_max` ([`SlabRay::entered`] per lane).
    #[inline(always)]
    pub(crate) fn entered_lanes(
        &self,
        r: &RayLanes,
        t_max: F32x4,
    ) -> impl Iterator<Item = (usize, FlatItem, u32)> {
        self.others
            .iter()
            .enumerate()
            .map(move |(i, b)| (i, b.item, r.entered(&b.bounds, t_max)))
    }

    /// The items other than spheres, in order.
    pub(crate) fn other_items(&self) -> impl Iterator<Item = FlatItem> + '_ {
        self.others.iter().map(|b| b.item)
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
            };
            prop_assert_eq!(
                SlabRay::new(&ray).hits(&b, t_max),
                scalar_hits(&ray, min.to_array(), max.to_array(), t_max)
            );
        }
    }
}
