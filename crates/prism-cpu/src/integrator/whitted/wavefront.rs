//! The Whitted integrator driven breadth first: a batch of camera rays is traced level by
//! level (all rays of depth `d` in one [`SceneAccel::closest_hits`] call, all their shadow
//! rays in one [`SceneAccel::any_hits`] call), so that the queries can run across rays.
//!
//! Each traced ray leaves a [`Node`]: the recipe of its radiance (the material's case, its
//! factors, the direct light summed over the lights in light order, the indices of its
//! children). Once the last level is traced the nodes are combined bottom-up with the very
//! expressions, in the very order, of the recursive [`Whitted::trace`] — floating-point
//! addition is not associative, so a path-throughput accumulation would not give its bits.
//! The pixels, and the [`TraceStats`], are those of the recursion bit for bit.
//!
//! What it shades itself: diffuse (textured or not), mirror, partially specular and smooth
//! dielectric surfaces (Beer absorption inside), misses, emission, the lights and the point
//! emitters. A ray that meets anything else (a thin-walled dielectric) is handed to the
//! recursive trace, whose answer becomes its node's value. Worlds whose shadow rays are not a
//! plain occlusion test, or that have BLEND coverage, are traced by the recursion throughout
//! ([`Whitted::breadth_first`]).
//!
//! Some of the shading runs four hits at a time in SIMD lanes, bit for bit the scalar code per
//! lane: the shadow rays of point lights ([`point_light4`]) and the split at smooth
//! dielectrics ([`split4`], for the level's dielectric hits once all are known: `shade` writes
//! them into lanes, four hits to a block, and the split's `admit` tests and children run on
//! the lanes too, the children written in place into the next level).
//!
//! Layout: a level's rays are stored as the query takes them (`&[Ray]`), what shading needs
//! besides in a parallel array; the nodes of a level follow those of the level before, in
//! the level's ray order; the next level holds the reflected rays first, then the
//! transmitted ones (each kind together for the queries), and a node names its children by
//! their places among those (the camera rays are traced where the caller holds them). A
//! level's shadow rays are written by place, per source (light by light, then the point
//! emitters) in point order, and their `E · cosθ` kept four points to a group in lanes
//! ([`ShadowGroup`]), summed per group in light order once the query has answered. Every
//! buffer lives in [`Wavefront`] and is reused.
//!
//! [`SceneAccel::closest_hits`]: crate::accel::SceneAccel::closest_hits
//! [`SceneAccel::any_hits`]: crate::accel::SceneAccel::any_hits

#[cfg(target_arch = "x86_64")]
use super::dielectric_lanes::split4_avx2;
use super::dielectric_lanes::{DielectricHit, DielectricHits4, Splits4, below_min_weight, split4};
use super::point_light_lanes::{LitPoint, LitPoints4, point_light4, shadow_ray};
use super::vec3x4::Vec3x4;
use super::{Medium, Whitted, spawn};
use crate::accel::Hit;
use crate::integrator::TraceStats;
use crate::integrator::recorder::NoRecorder;
use crate::light::sample_light;
use crate::optics::{beer_transmittance, fresnel_dielectric, reflect, refract};
use crate::see_through::ShadowRule;
use crate::world::{SurfaceHit, World};
use prism_bvh::{F32x4, Mask4};
use prism_core::{Environment, Light, Material, RayKind};
use prism_math::{Ray, Rgb, Vec3};
use std::f32::consts::FRAC_1_PI;
use std::mem::MaybeUninit;

/// No child: its radiance reads as black.
const NONE: u32 = u32::MAX;

/// How a node's radiance is made from its factors and its children's radiance (`L(r)` of
/// the reflected child, `L(t)` of the transmitted one), each as the recursive trace does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Recipe {
    /// `a` as it is: the recursive trace's answer.
    Value,
    /// Already in [`Wavefront`]'s `radiance`: a miss's environment radiance, written there
    /// when the level is traced (no copy through the node).
    Written,
    /// Diffuse: `direct`.
    Diffuse,
    /// Mirror: `a · L(r)` (`a` the tint).
    Mirror,
    /// Partially specular: from black, `+= a · L(r)` (`a = s·ρ`) when `reflect`, then
    /// `+= b · direct` (`b = 1 − s`) when `direct`.
    Partial { reflect: bool, direct: bool },
    /// Smooth dielectric: `a · L(r)` (`a = Fr`) when `reflect`, else black; then
    /// `+= b · L(t)` (`b = Ft`) when `refract`.
    Dielectric { reflect: bool, refract: bool },
}

/// One traced ray's part of the radiance. Every recipe but [`Recipe::Value`] and
/// [`Recipe::Written`] ends with `e + l` when the world emits (`e` the surface's emission,
/// kept in [`Wavefront`]'s `emitted`) and then `transmittance · l` ([`Whitted::trace`]).
///
/// Nodes are reused from batch to batch without a refill: before a ray is shaded its node
/// is reset to [`Recipe::Value`] without children, and whoever then sets the recipe (or
/// `a`, for `Value`) writes every factor the recipe reads (`transmittance` for all but
/// `Value`; `a`, `b` and `direct` where the recipe and its flags use them).
#[derive(Clone, Copy, Debug)]
struct Node {
    recipe: Recipe,
    /// Beer transmittance of the medium over the ray's length (white in vacuum).
    transmittance: Rgb,
    a: Rgb,
    b: f32,
    /// The diffuse term `ρ/π · E` ([`Whitted::direct_diffuse`]); `ρ` until the level's
    /// shadow rays are done.
    direct: Rgb,
    /// The reflected child's place among the next level's reflected rays, and the
    /// transmitted child's among its transmitted rays; [`NONE`] for none.
    children: [u32; 2],
}

impl Node {
    /// A node with no radiance yet and no children.
    const EMPTY: Node = Node {
        recipe: Recipe::Value,
        transmittance: Rgb::WHITE,
        a: Rgb::BLACK,
        b: 0.0,
        direct: Rgb::BLACK,
        children: [NONE, NONE],
    };
}

/// What a ray of a level carries besides the ray: its path weight (before its own medium's
/// transmittance), its medium and its kind.
#[derive(Clone, Copy, Debug)]
struct Traced {
    weight: Rgb,
    medium: Medium,
    kind: RayKind,
}

/// A diffuse shading point waiting for its shadow rays: its node (holding `ρ`), the point with
/// its offset shadow-ray origin and its normals turned to the side lit, and the ray's instant
/// (its irradiance sums are kept apart, in [`Wavefront`]'s `irradiance`, so that the record
/// copied into lanes stays small).
#[derive(Clone, Copy, Debug)]
struct DiffusePoint {
    node: u32,
    lit: LitPoint,
    time: f32,
}

/// A dielectric hit whose split waits for the level's others, to be computed four at a time
/// ([`split4`]), apart from what goes into lanes ([`SplitBlock`]): its node, the ray's
/// instant, its medium, and the material's absorption.
#[derive(Clone, Copy, Debug)]
struct PendingSplit {
    node: u32,
    time: f32,
    medium: Medium,
    absorption: Rgb,
}

/// Four pending splits' lanes: the split's input and the rays' path weights (after the Beer
/// transmittance; channels r, g, b per lane, as [`Vec3x4::load`] takes them).
#[derive(Clone, Copy, Debug, Default)]
struct SplitBlock {
    hits: DielectricHits4,
    weight: [[f32; 4]; 3],
}

/// A level's pending dielectric splits: block `i / 4`'s lane `i % 4` and `pending[i]` are
/// hit `i`'s, in hit order. The blocks are kept from level to level (not cleared, so not
/// refilled): lanes past the count hold earlier hits, whose splits are computed and ignored.
#[derive(Default)]
struct PendingSplits {
    blocks: Vec<SplitBlock>,
    pending: Vec<PendingSplit>,
}

impl PendingSplits {
    fn clear(&mut self) {
        self.pending.clear();
    }

    /// Room for `additional` more hits.
    fn reserve(&mut self, additional: usize) {
        self.pending.reserve(additional);
    }

    /// The blocks of the hits pushed, with the hits.
    fn groups(&self) -> impl Iterator<Item = (&SplitBlock, &[PendingSplit])> {
        self.blocks.iter().zip(self.pending.chunks(4))
    }

    /// Appends a hit: the split's input, its ray's path weight, the rest.
    #[inline(always)]
    fn push(&mut self, hit: &DielectricHit, weight: Rgb, pending: PendingSplit) {
        let (i, k) = (self.pending.len(), self.pending.len() % 4);
        if i / 4 == self.blocks.len() {
            self.blocks.push(SplitBlock::default());
        }
        let block = &mut self.blocks[i / 4];
        block.hits.set(k, hit);
        block.weight[0][k] = weight.r;
        block.weight[1][k] = weight.g;
        block.weight[2][k] = weight.b;
        self.pending.push(pending);
    }
}

/// Where a level's dielectric splits put their children, the next level's reflected and
/// transmitted rays, written in place ([`Level::append_in_place`]), and `admit`'s limits for
/// the level: whether its depth cuts every child, the least path weight.
struct Children<'a, 'r, 't> {
    reflected: &'a mut Tail<'r>,
    transmitted: &'a mut Tail<'t>,
    by_depth: bool,
    min_weight: f32,
}

impl Children<'_, '_, '_> {
    /// Admits the children of the hits `pending` of `block` (at most four; `lanes` their
    /// splits) and writes them and the hits' nodes, in hit order, as the scalar case does.
    /// `admit`
    /// runs on the lanes: the depth is the level's (one test), `weight·Fr` and `weight·Ft`
    /// are made and tested four at a time ([`below_min_weight`]), the cuts and rays counted
    /// by popcount, as many as the scalar case counts.
    #[inline(always)]
    fn split4(
        &mut self,
        lanes: &Splits4,
        block: &SplitBlock,
        pending: &[PendingSplit],
        nodes: &mut [Node],
        stats: &mut TraceStats,
    ) {
        let (zero, one) = (F32x4::splat(0.0), F32x4::splat(1.0));
        let count = |bits: u32| u64::from(bits.count_ones());
        let used = u32::MAX >> (32 - pending.len());
        let fr = lanes.fr;
        let ft = one - fr;
        // `admit` is asked for a reflected child where `Fr > 0`, for a transmitted one where
        // `Ft > 0` (before the total internal reflection is known).
        let (ask_r, ask_t) = (fr.gt(zero).bitmask() & used, ft.gt(zero).bitmask() & used);
        let weight = Vec3x4::load(&block.weight);
        let (weight_r, weight_t) = (weight.scale(fr), weight.scale(ft));
        let (reflect, refract) = if self.by_depth {
            stats.cut_by_depth += count(ask_r) + count(ask_t);
            (0, 0)
        } else {
            let cut_r = ask_r & below_min_weight(weight_r, self.min_weight);
            let cut_t = ask_t & below_min_weight(weight_t, self.min_weight);
            stats.cut_by_weight += count(cut_r) + count(cut_t);
            (ask_r & !cut_r, ask_t & !cut_t & !lanes.tir)
        };
        stats.rays.reflection += count(reflect);
        stats.rays.refraction += count(refract);
        let (fr, ft) = (fr.to_array(), ft.to_array());
        let [weight_r, weight_t] = [weight_r.to_arrays(), weight_t.to_arrays()];
        let [r_origin, r_dir, t_origin, t_dir] = &lanes.vectors;
        let v = |c: &[[f32; 4]; 3], k: usize| Vec3::new(c[0][k], c[1][k], c[2][k]);
        let rgb = |c: &[[f32; 4]; 3], k: usize| Rgb::new(c[0][k], c[1][k], c[2][k]);
        // `k < 4` known to the compiler: no bounds check on the lanes per child.
        for (k, pending) in (0..4).zip(pending) {
            let node = &mut nodes[pending.node as usize];
            let bit = 1 << k;
            if reflect & bit != 0 {
                node.children[0] = self.reflected.push(
                    Ray::new(v(r_origin, k), v(r_dir, k)).at_time(pending.time),
                    Traced {
                        weight: rgb(&weight_r, k),
                        medium: pending.medium,
                        kind: RayKind::Reflection,
                    },
                );
            }
            if refract & bit != 0 {
                let inside = (lanes.entering & bit != 0).then_some(pending.absorption);
                node.children[1] = self.transmitted.push(
                    Ray::new(v(t_origin, k), v(t_dir, k)).at_time(pending.time),
                    Traced {
                        weight: rgb(&weight_t, k),
                        medium: inside,
                        kind: RayKind::Refraction,
                    },
                );
            }
            node.recipe = Recipe::Dielectric {
                reflect: reflect & bit != 0,
                refract: refract & bit != 0,
            };
            node.a = Rgb::splat(fr[k]);
            node.b = ft[k];
        }
    }
}

/// The shadow rays of one light (or point emitter) toward four consecutive diffuse points
/// (a group of [`Wavefront`]'s `points`): which lanes cast one (bit `k` for the group's point
/// `k`), where the first of them is among the level's shadow rays (the others follow in lane
/// order), and per lane the `E · cosθ` it adds when unblocked (0 in the lanes that cast none).
#[derive(Clone, Copy, Debug)]
struct ShadowGroup {
    irradiance_cos: [F32x4; 3],
    first: u32,
    lit: u32,
}

impl ShadowGroup {
    /// A group that casts no ray (what the buffer is first filled with).
    fn unlit() -> Self {
        ShadowGroup {
            irradiance_cos: [F32x4::splat(0.0); 3],
            first: 0,
            lit: 0,
        }
    }

    /// The group's `E · cosθ` where its shadow rays are unblocked (`blocked` the level's
    /// answers, readable for four places from `first`), 0 elsewhere.
    #[inline(always)]
    fn unblocked(&self, blocked: &[bool]) -> [F32x4; 3] {
        let mut at = self.first as usize;
        let zero = F32x4::splat(0.0);
        if self.lit == 0xF {
            // The common case, four rays in a row: their answers at once, as a lane mask.
            let b = <&[bool; 4]>::try_from(&blocked[at..at + 4]).expect("four answers");
            let blocked = Mask4::from_bools(b);
            return self.irradiance_cos.map(|c| blocked.select(zero, c));
        }
        let mut open = 0;
        for k in 0..4 {
            // Branch-free: a lane that casts no ray reads its neighbour's answer and drops
            // it.
            let casts = (self.lit >> k) & 1;
            open |= (casts & u32::from(!blocked[at])) << k;
            at += casts as usize;
        }
        let open = Mask4::from_bitmask(open);
        self.irradiance_cos.map(|c| open.select(c, zero))
    }
}

/// Rays of one level (structure of arrays: the rays for the query, the rest for shading).
#[derive(Default)]
struct Level {
    rays: Vec<Ray>,
    traced: Vec<Traced>,
}

impl Level {
    fn clear(&mut self) {
        self.rays.clear();
        self.traced.clear();
    }

    /// Room for `additional` more rays.
    fn reserve(&mut self, additional: usize) {
        self.rays.reserve(additional);
        self.traced.reserve(additional);
    }

    /// Appends a ray; its place.
    #[inline]
    fn push(&mut self, ray: Ray, traced: Traced) -> u32 {
        self.rays.push(ray);
        self.traced.push(traced);
        (self.rays.len() - 1) as u32
    }

    /// Runs `write` with the room reserved past the level's end ([`Tail`]), then makes the
    /// rays it wrote there part of the level. Unlike [`Level::push`] nothing in the loop can
    /// reallocate, so no call forces the caller's SIMD values out of registers around each
    /// ray (the split's children: ~40 instructions per dielectric hit, callgrind).
    #[inline(always)]
    fn append_in_place<R>(&mut self, write: impl FnOnce(&mut Tail<'_>) -> R) -> R {
        let start = self.rays.len();
        debug_assert_eq!(start, self.traced.len());
        let (rays, traced) = (
            self.rays.spare_capacity_mut(),
            self.traced.spare_capacity_mut(),
        );
        // Both spare slices cut to the same length, so that one bounds check per ray covers
        // both writes.
        let room = rays.len().min(traced.len());
        let mut tail = Tail {
            start,
            written: 0,
            rays: &mut rays[..room],
            traced: &mut traced[..room],
        };
        let result = write(&mut tail);
        let end = start + tail.written;
        // SAFETY: `Tail::push` counts a slot only after writing it in both spare slices, and
        // writes them in order from the first, so the elements `start..end` of both vectors
        // are initialized, within their capacity (the slices are of their spare room).
        unsafe {
            self.rays.set_len(end);
            self.traced.set_len(end);
        }
        result
    }
}

/// The room past a [`Level`]'s end, written in order ([`Level::append_in_place`]).
struct Tail<'a> {
    /// The level's length before.
    start: usize,
    /// How many rays were written.
    written: usize,
    rays: &'a mut [MaybeUninit<Ray>],
    traced: &'a mut [MaybeUninit<Traced>],
}

impl Tail<'_> {
    /// Appends a ray; its place in the level. Panics past the reserved room (the level then
    /// keeps what it held before [`Level::append_in_place`]).
    #[inline(always)]
    fn push(&mut self, ray: Ray, traced: Traced) -> u32 {
        let i = self.written;
        self.rays[i].write(ray);
        self.traced[i].write(traced);
        self.written = i + 1;
        (self.start + i) as u32
    }
}

/// The buffers of the breadth-first trace, kept from batch to batch (one per worker), so
/// that a batch allocates nothing once they have grown to its size.
#[derive(Default)]
pub struct Wavefront {
    level: Level,
    /// The next level's reflected rays, and its transmitted ones (appended after them
    /// before it is traced).
    reflected: Level,
    transmitted: Level,
    /// Per level traced: its first node and how many of its rays were reflected ones.
    levels: Vec<(u32, u32)>,
    hits: Vec<Option<Hit>>,
    points: Vec<DiffusePoint>,
    splits: PendingSplits,
    /// The level's shadow rays, written by place (the query reads the first ones; the rest
    /// is room for the lanes' writes), and the groups of points they serve, light by light
    /// (each light's groups in point order), then point emitter by point emitter.
    shadow_rays: Vec<Ray>,
    shadow_groups: Vec<ShadowGroup>,
    /// The level's diffuse points in lanes, four to a group, for the point lights.
    lit_lanes: Vec<LitPoints4>,
    /// The shadow rays' answers (four spare places for [`ShadowGroup::unblocked`]'s reads).
    blocked: Vec<bool>,
    /// What the camera rays carry ([`Traced`]), the same for all; grown, never refilled.
    primary: Vec<Traced>,
    /// The nodes of the batch's rays, the first `node_count` (the rest stale, from earlier
    /// batches).
    nodes: Vec<Node>,
    node_count: usize,
    /// Per node, the emission of the surface it hit (only in worlds that emit).
    emitted: Vec<Rgb>,
    radiance: Vec<Rgb>,
    /// Tests only: the dielectric splits on the SSE2 kernels even where the CPU has AVX2, so
    /// that both paths are compared with the recursion.
    #[cfg(test)]
    sse2_only: bool,
}

impl Wavefront {
    /// Empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// `out[i] = whitted.radiance(&rays[i], stats)` for every `i`, bit for bit, the stats
    /// counted alike; traced breadth first. `whitted` must be [`Whitted::breadth_first`].
    pub fn radiance(
        &mut self,
        whitted: &Whitted,
        rays: &[Ray],
        out: &mut [Rgb],
        stats: &mut TraceStats,
    ) {
        assert_eq!(rays.len(), out.len());
        debug_assert!(whitted.breadth_first());
        if rays.is_empty() {
            return;
        }
        self.node_count = 0;
        self.emitted.clear();
        self.levels.clear();
        stats.rays.primary += rays.len() as u64;
        // The camera rays are traced where they lie (not copied into a level), with what they
        // all carry from a buffer filled once.
        if self.primary.len() < rays.len() {
            let camera = Traced {
                weight: Rgb::WHITE,
                medium: None,
                kind: RayKind::Primary,
            };
            self.primary.resize(rays.len(), camera);
        }
        let primary = std::mem::take(&mut self.primary);
        self.levels.push((0, rays.len() as u32));
        self.trace_level(whitted, rays, &primary[..rays.len()], 0, stats);
        self.primary = primary;
        let mut depth = 1;
        loop {
            let reflected = self.reflected.rays.len() as u32;
            self.level.clear();
            std::mem::swap(&mut self.level, &mut self.reflected);
            self.level.rays.extend_from_slice(&self.transmitted.rays);
            self.level
                .traced
                .extend_from_slice(&self.transmitted.traced);
            self.transmitted.clear();
            if self.level.rays.is_empty() {
                break;
            }
            self.levels.push((self.node_count as u32, reflected));
            let level = std::mem::take(&mut self.level);
            self.trace_level(whitted, &level.rays, &level.traced, depth, stats);
            self.level = level;
            depth += 1;
        }
        self.combine(!whitted.world.emission.is_empty());
        out.copy_from_slice(&self.radiance[..rays.len()]);
    }

    /// Traces the rays `rays` of a level (all at `depth`, carrying `traced`): their closest
    /// hits in one query, each shaded into its node (children into `self.reflected`,
    /// `self.transmitted`, diffuse points into `self.points`), then the shadow rays of the
    /// diffuse points.
    fn trace_level(
        &mut self,
        whitted: &Whitted,
        rays: &[Ray],
        traced: &[Traced],
        depth: u32,
        stats: &mut TraceStats,
    ) {
        let world = whitted.world;
        let mut hits = std::mem::take(&mut self.hits);
        let n = rays.len();
        stats.max_depth_reached = stats.max_depth_reached.max(depth);
        if hits.len() < n {
            hits.resize(n, None);
        }
        let hits_n = &mut hits[..n];
        world.accel.closest_hits(rays, hits_n);
        self.points.clear();
        self.splits.clear();
        let emits = !world.emission.is_empty();
        // Sized once per level, so that no push below grows a buffer: a ray has at most one
        // child of each kind, one diffuse point and one pending split.
        self.reflected.reserve(n);
        self.transmitted.reserve(n);
        self.points.reserve(n);
        self.splits.reserve(n);
        // The level's nodes, written in place (not refilled: see [`Node`]).
        let start = self.node_count;
        self.node_count += n;
        let mut nodes = std::mem::take(&mut self.nodes);
        if nodes.len() < start + n {
            nodes.resize(start + n, Node::EMPTY);
        }
        if emits {
            // Black for the misses; each hit writes its own.
            self.emitted.resize(start + n, Rgb::BLACK);
        }
        // A constant environment's radiance read once, not per miss.
        let sky = match world.environment {
            Environment::Constant(l) => Some(l),
            Environment::Map { .. } => None,
        };
        let rays = rays.iter().zip(traced).zip(hits_n.iter());
        // Misses write their radiance where the combine leaves it.
        if self.radiance.len() < start + n {
            self.radiance.resize(start + n, Rgb::BLACK);
        }
        for (i, (((ray, traced), hit), node)) in rays.zip(&mut nodes[start..]).enumerate() {
            match hit {
                None => {
                    node.recipe = Recipe::Written;
                    self.radiance[start + i] = sky.unwrap_or_else(|| world.escaped(ray.dir));
                }
                Some(hit) => {
                    node.recipe = Recipe::Value;
                    node.children = [NONE, NONE];
                    let index = (start + i) as u32;
                    self.shade(whitted, ray, hit, traced, depth, index, node, stats);
                }
            }
        }
        self.split_dielectrics(whitted, depth, &mut nodes, stats);
        self.nodes = nodes;
        self.hits = hits;
        self.shadow_rays(world, stats);
    }

    /// Shades the hit `hit` of `ray` (of `traced`, at `depth`) as [`Whitted::trace`] does into
    /// `node` (an empty one, number `index`): the children it admits are queued for the next
    /// level, a diffuse term's point for the shadow rays, a dielectric hit (of an exact point)
    /// for [`Wavefront::split_dielectrics`]. Not inlined: inlined into the level loop it cost
    /// ~4 M instructions more per default-scene frame (callgrind).
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn shade(
        &mut self,
        whitted: &Whitted,
        ray: &Ray,
        hit: &Hit,
        traced: &Traced,
        depth: u32,
        index: u32,
        node: &mut Node,
        stats: &mut TraceStats,
    ) {
        let world = whitted.world;
        let transmittance = traced
            .medium
            .map_or(Rgb::WHITE, |sigma| beer_transmittance(sigma, hit.t));
        node.transmittance = transmittance;
        let weight = traced.weight * transmittance;
        // The material's shading compiled twice: for the points known exact (plain triangles
        // and shapes), where the tests of `p_error` fold away, and for the other triangles'.
        match world.exact_surface(ray, hit) {
            Some(surf) => self.shade_surface(
                whitted, ray, &surf, traced, weight, depth, index, node, stats,
            ),
            None => {
                let surf = world.triangle_surface(ray, hit);
                self.shade_surface(
                    whitted, ray, &surf, traced, weight, depth, index, node, stats,
                )
            }
        }
    }

    /// The rest of [`Wavefront::shade`] at the surface `surf` of the hit, `weight` the ray's
    /// path weight after its medium's transmittance (already in `node`).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn shade_surface(
        &mut self,
        whitted: &Whitted,
        ray: &Ray,
        surf: &SurfaceHit,
        traced: &Traced,
        weight: Rgb,
        depth: u32,
        index: u32,
        node: &mut Node,
        stats: &mut TraceStats,
    ) {
        let world = whitted.world;
        let medium = traced.medium;
        let surf = *surf;
        if !world.emission.is_empty() {
            self.emitted[index as usize] = world.emitted(&surf);
        }
        match world.materials[surf.material as usize] {
            Material::Diffuse { albedo } => {
                let rho = world.albedo(&albedo, &surf);
                node.recipe = Recipe::Diffuse;
                node.direct = self.diffuse_point(index, ray, &surf, rho);
            }
            Material::Mirror { tint, .. } => {
                node.recipe = Recipe::Mirror;
                node.a = tint;
                let w = weight * tint;
                if whitted.admit(RayKind::Reflection, depth, w, stats, &mut NoRecorder) {
                    stats.rays.reflection += 1;
                    node.children[0] = self.mirror_child(ray, &surf, w, medium);
                }
            }
            Material::PartialSpecular {
                albedo,
                specularity,
                roughness,
                metallic_roughness,
            } => {
                let rho = world.albedo(&albedo, &surf);
                let (s, _) = world.specular(specularity, roughness, &metallic_roughness, &surf);
                let mirror = s * rho;
                node.recipe = Recipe::Partial {
                    reflect: s > 0.0,
                    direct: s < 1.0,
                };
                node.a = mirror;
                node.b = 1.0 - s;
                if s > 0.0 {
                    let w = weight * mirror;
                    if whitted.admit(RayKind::Reflection, depth, w, stats, &mut NoRecorder) {
                        stats.rays.reflection += 1;
                        node.children[0] = self.mirror_child(ray, &surf, w, medium);
                    }
                }
                if s < 1.0 {
                    node.direct = self.diffuse_point(index, ray, &surf, rho);
                }
            }
            Material::Dielectric {
                ior, absorption, ..
            } if surf.p_exact() => {
                // Split later with the level's other dielectric hits, four at a time.
                let hit = DielectricHit {
                    dir: ray.dir,
                    p: surf.p,
                    ng: surf.ng,
                    ns: surf.ns,
                    ior,
                };
                let pending = PendingSplit {
                    node: index,
                    time: ray.time,
                    medium,
                    absorption,
                };
                self.splits.push(&hit, weight, pending);
            }
            Material::Dielectric {
                ior, absorption, ..
            } => {
                let entering = ray.dir.dot(surf.ng) < 0.0;
                let n = if entering { surf.ns } else { -surf.ns };
                let eta = if entering { 1.0 / ior } else { ior };
                let cos_i = (-ray.dir.dot(n)).clamp(0.0, 1.0);
                let fr = fresnel_dielectric(cos_i, eta);
                let ft = 1.0 - fr;
                let (mut reflect_term, mut refract_term) = (false, false);
                if fr > 0.0
                    && whitted.admit(
                        RayKind::Reflection,
                        depth,
                        weight * fr,
                        stats,
                        &mut NoRecorder,
                    )
                {
                    let r = spawn(&surf, reflect(ray.dir, n), ray.time);
                    stats.rays.reflection += 1;
                    node.children[0] = self.reflected.push(
                        r,
                        Traced {
                            weight: weight * fr,
                            medium,
                            kind: RayKind::Reflection,
                        },
                    );
                    reflect_term = true;
                }
                if ft > 0.0
                    && whitted.admit(
                        RayKind::Refraction,
                        depth,
                        weight * ft,
                        stats,
                        &mut NoRecorder,
                    )
                    && let Some(dir) = refract(ray.dir, n, eta)
                {
                    let t = spawn(&surf, dir, ray.time);
                    let inside = if entering { Some(absorption) } else { None };
                    stats.rays.refraction += 1;
                    node.children[1] = self.transmitted.push(
                        t,
                        Traced {
                            weight: weight * ft,
                            medium: inside,
                            kind: RayKind::Refraction,
                        },
                    );
                    refract_term = true;
                }
                node.recipe = Recipe::Dielectric {
                    reflect: reflect_term,
                    refract: refract_term,
                };
                node.a = Rgb::splat(fr);
                node.b = ft;
            }
            Material::ThinDielectric { .. } => {
                // Not shaded here: the recursion traces this ray (its hit again) and below.
                *node = Node {
                    a: whitted.trace(
                        ray,
                        traced.kind,
                        depth,
                        traced.weight,
                        medium,
                        stats,
                        &mut NoRecorder,
                    ),
                    ..Node::EMPTY
                };
            }
        }
    }

    /// The splits of the level's pending dielectric hits, four at a time
    /// ([`Children::split4`]), each then admitted, queued and written into its node in hit
    /// order as the scalar case does. The children go to the next level after those the
    /// level's other hits queued (their places, not their order, link them to their nodes).
    /// Not inlined, like [`Wavefront::shade`].
    #[inline(never)]
    fn split_dielectrics(
        &mut self,
        whitted: &Whitted,
        depth: u32,
        nodes: &mut [Node],
        stats: &mut TraceStats,
    ) {
        // Elsewhere than on x86-64 there is only the SSE2-form (plain) kernel.
        #[cfg(test)]
        #[cfg_attr(not(target_arch = "x86_64"), allow(unused_variables))]
        let avx2 = !self.sse2_only;
        #[cfg(not(test))]
        #[cfg_attr(not(target_arch = "x86_64"), allow(unused_variables))]
        let avx2 = true;
        #[cfg(target_arch = "x86_64")]
        if avx2
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("popcnt")
        {
            // SAFETY: the CPU has AVX2 and POPCNT (just detected), all
            // `split_dielectrics_avx2` requires.
            return unsafe { self.split_dielectrics_avx2(whitted, depth, nodes, stats) };
        }
        self.split_groups(whitted, depth, nodes, stats, split4);
    }

    /// [`Wavefront::split_dielectrics`] compiled for AVX2 and POPCNT, [`split4_avx2`] for the
    /// lanes: the same operations in VEX form, the counts one instruction each.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    fn split_dielectrics_avx2(
        &mut self,
        whitted: &Whitted,
        depth: u32,
        nodes: &mut [Node],
        stats: &mut TraceStats,
    ) {
        self.split_groups(whitted, depth, nodes, stats, |hits| split4_avx2(hits));
    }

    /// The body of [`Wavefront::split_dielectrics`], `split` the lane kernel.
    #[inline(always)]
    fn split_groups(
        &mut self,
        whitted: &Whitted,
        depth: u32,
        nodes: &mut [Node],
        stats: &mut TraceStats,
        split: impl Fn(&DielectricHits4) -> Splits4,
    ) {
        let splits = &self.splits;
        // The children written in place, into the room reserved for the level.
        self.reflected.append_in_place(|reflected| {
            self.transmitted.append_in_place(|transmitted| {
                let mut children = Children {
                    reflected,
                    transmitted,
                    by_depth: depth >= whitted.max_depth,
                    min_weight: whitted.min_weight,
                };
                // Counted apart and merged once, so that the counts stay in registers
                // rather than being stored through `stats` after every group.
                let mut counts = TraceStats::default();
                for (block, pending) in splits.groups() {
                    let lanes = split(&block.hits);
                    children.split4(&lanes, block, pending, nodes, &mut counts);
                }
                *stats = stats.merge(&counts);
            })
        });
    }

    /// Queues the mirror reflection of `ray` at `surf` ([`Whitted::reflected`]), of path
    /// weight `weight` in `medium`; its place among the reflected rays.
    #[inline(always)]
    fn mirror_child(&mut self, ray: &Ray, surf: &SurfaceHit, weight: Rgb, medium: Medium) -> u32 {
        let facing = surf.facing(ray.dir);
        let r = spawn(surf, reflect(ray.dir, facing * surf.ns), ray.time);
        self.reflected.push(
            r,
            Traced {
                weight,
                medium,
                kind: RayKind::Reflection,
            },
        )
    }

    /// The diffuse term of node `node`, being shaded ([`Whitted::direct_diffuse`]): black at
    /// once when `rho` is, else a point whose shadow rays the level traces (and `rho`, the
    /// node's `direct` until they are done). The surface is lit on the side `ray` came from.
    #[inline(always)]
    fn diffuse_point(&mut self, node: u32, ray: &Ray, surf: &SurfaceHit, rho: Rgb) -> Rgb {
        if rho.is_black() {
            return Rgb::BLACK;
        }
        let facing = surf.facing(ray.dir);
        let (ng, ns) = (facing * surf.ng, facing * surf.ns);
        self.points.push(DiffusePoint {
            node,
            lit: LitPoint {
                p: surf.p,
                origin: surf.origin(ng),
                ng,
                ns,
            },
            time: ray.time,
        });
        rho
    }

    /// The shadow rays of the level's diffuse points, light by light (each light's rays
    /// together), then the point emitters', in one occlusion query; each point's sums in
    /// light order (four points at a time in lanes, as [`ShadowGroup`]s), and its node's
    /// `ρ/π · E`.
    fn shadow_rays(&mut self, world: &World, stats: &mut TraceStats) {
        let count = self.points.len();
        if count == 0 {
            return;
        }
        // At most one shadow ray per point and light or point emitter, and room for a group's
        // four lane writes past the last.
        let sources = world.lights.len() + world.point_emitters.len();
        let groups = count.div_ceil(4);
        let room = count * sources + 4;
        if self.shadow_rays.len() < room {
            self.shadow_rays.resize(room, Ray::new(Vec3::ZERO, Vec3::Z));
        }
        // Source `s`'s groups at `s · groups ..`, each written below before it is read (not
        // refilled).
        if self.shadow_groups.len() < groups * sources {
            self.shadow_groups
                .resize_with(groups * sources, ShadowGroup::unlit);
        }
        if world
            .lights
            .iter()
            .any(|l| matches!(l, Light::Point { .. }))
        {
            self.load_lit_lanes();
        }
        let mut n = 0;
        for (source, light) in world.lights.iter().enumerate() {
            if let Light::Point {
                position,
                intensity,
            } = *light
            {
                n = self.point_light_groups(position, intensity, source * groups, n, stats);
                continue;
            }
            n = self.scalar_groups(source * groups, n, stats, |pt| {
                let ls = sample_light(light, pt.lit.p)?;
                let (shadow, irradiance_cos) = shadow_ray(&pt.lit, &ls)?;
                Some((Some(shadow), irradiance_cos))
            });
        }
        for (e, emitter) in world.point_emitters.iter().enumerate() {
            let source = world.lights.len() + e;
            n = self.scalar_groups(source * groups, n, stats, |pt| {
                let pt_lit = &pt.lit;
                let ls = emitter.sample(pt_lit.p)?;
                let cos = pt_lit.ns.dot(ls.wi);
                if cos <= 0.0 || pt_lit.ng.dot(ls.wi) <= 0.0 {
                    return None;
                }
                // Counted as cast even where the segment is empty (as the recursion does).
                let to = emitter.shadow_target(pt_lit.p) - pt_lit.origin;
                let d = to.length();
                if d == 0.0 || to.dot(ls.wi) <= 0.0 {
                    return Some((None, Rgb::BLACK));
                }
                Some((
                    Some(Ray::segment(pt_lit.origin, to / d, d)),
                    ls.irradiance * cos,
                ))
            });
        }
        if self.blocked.len() < n + 4 {
            self.blocked.resize(n + 4, false);
        }
        world
            .accel
            .any_hits(&self.shadow_rays[..n], &mut self.blocked[..n]);
        let lights = world.lights.len();
        let zero = F32x4::splat(0.0);
        // Slices held apart from `self`, so that no write through one reloads the others.
        let shadow_groups = &self.shadow_groups[..groups * sources];
        let (blocked, nodes) = (&self.blocked[..], &mut self.nodes[..]);
        for (g, points) in self.points.chunks(4).enumerate() {
            // `E = Σ_lights E·cosθ` in light order, from black, then `+ Σ_emitters` (its own
            // sum from black), as the recursion adds them; an unblocked lane adds 0, which
            // leaves a sum that starts at +0 unchanged.
            let at = |source: usize| &shadow_groups[source * groups + g];
            let mut e = [zero; 3];
            for source in 0..lights {
                let add = at(source).unblocked(blocked);
                e = std::array::from_fn(|c| e[c] + add[c]);
            }
            if sources > lights {
                let mut emitted = [zero; 3];
                for source in lights..sources {
                    let add = at(source).unblocked(blocked);
                    emitted = std::array::from_fn(|c| emitted[c] + add[c]);
                }
                e = std::array::from_fn(|c| e[c] + emitted[c]);
            }
            let [r, gr, b] = e.map(F32x4::to_array);
            for (k, pt) in points.iter().enumerate() {
                let direct = &mut nodes[pt.node as usize].direct;
                // `ρ/π · E`, as `direct_diffuse` computes it.
                let rho = *direct;
                *direct = rho * FRAC_1_PI * Rgb::new(r[k], gr[k], b[k]);
            }
        }
    }

    /// The level's points in lanes for [`point_light4`], four to a group (the last padded
    /// with its last point), into `self.lit_lanes`.
    fn load_lit_lanes(&mut self) {
        let count = self.points.len();
        let tail = count % 4;
        let padded: Option<[DiffusePoint; 4]> = (tail > 0)
            .then(|| std::array::from_fn(|k| self.points[count - tail + k.min(tail - 1)]));
        let groups = self
            .points
            .chunks_exact(4)
            .map(|g| <&[DiffusePoint; 4]>::try_from(g).unwrap());
        self.lit_lanes.clear();
        // Extended from an iterator of known length: one reservation, no check per group.
        self.lit_lanes.extend(
            groups
                .chain(padded.as_ref())
                .map(|group| LitPoints4::load(group, |pt: &DiffusePoint| &pt.lit)),
        );
    }

    /// The shadow groups of a point light at `position` of intensity `intensity`
    /// ([`point_light4`] on the lanes of `self.lit_lanes`, four points at a time), written
    /// from group place `base` on, their rays from place `n` on; the place after the last.
    #[inline(always)]
    fn point_light_groups(
        &mut self,
        position: Vec3,
        intensity: Rgb,
        base: usize,
        mut n: usize,
        stats: &mut TraceStats,
    ) -> usize {
        let count = self.points.len();
        let tail = count % 4;
        let mut cast = 0;
        for (g, points) in self.points.chunks(4).enumerate() {
            let lanes = point_light4(position, intensity, &self.lit_lanes[g]);
            let mut lit = lanes.lit;
            if 4 * g + 4 > count {
                lit &= !(u32::MAX << tail);
            }
            cast += u64::from(lit.count_ones());
            self.shadow_groups[base + g] = ShadowGroup {
                irradiance_cos: lanes.irradiance_cos,
                first: n as u32,
                lit,
            };
            // Every lane of the group written, each lit one after the last (a dark lane's
            // ray is overwritten by the next or lies past the level's rays).
            let out = &mut self.shadow_rays[n..n + 4];
            let mut at = 0;
            for (k, pt) in points.iter().enumerate() {
                out[at] = lanes.ray(k, pt.lit.origin, pt.time);
                at += ((lit >> k) & 1) as usize;
            }
            n += at;
        }
        stats.rays.shadow += cast;
        n
    }

    /// The shadow groups of a light or point emitter computed point by point, written from
    /// group place `base` on: `cast(point)` is `None` where the source casts no shadow ray,
    /// else the ray (`None` for one counted but not traced, which adds nothing) and its
    /// `E · cosθ` when unblocked. Its rays are written from place `n` on; the place after
    /// the last.
    fn scalar_groups(
        &mut self,
        base: usize,
        mut n: usize,
        stats: &mut TraceStats,
        cast: impl Fn(&DiffusePoint) -> Option<(Option<Ray>, Rgb)>,
    ) -> usize {
        for (g, points) in self.points.chunks(4).enumerate() {
            let (first, mut lit) = (n, 0);
            let mut irradiance_cos = [[0.0; 4]; 3];
            for (k, pt) in points.iter().enumerate() {
                let Some((shadow, e)) = cast(pt) else {
                    continue;
                };
                stats.rays.shadow += 1;
                let Some(shadow) = shadow else {
                    continue;
                };
                self.shadow_rays[n] = shadow.at_time(pt.time);
                n += 1;
                lit |= 1 << k;
                [
                    irradiance_cos[0][k],
                    irradiance_cos[1][k],
                    irradiance_cos[2][k],
                ] = [e.r, e.g, e.b];
            }
            self.shadow_groups[base + g] = ShadowGroup {
                irradiance_cos: irradiance_cos.map(F32x4::new),
                first: first as u32,
                lit,
            };
        }
        n
    }

    /// Every node's radiance from its children's, last level first, with the expressions of
    /// [`Whitted::trace`]; `emits` whether the world has emission.
    fn combine(&mut self, emits: bool) {
        // Compiled for each case, so that the loop of a world without emission neither
        // tests for it nor counts the nodes' places.
        if emits {
            self.combine_levels::<true>();
        } else {
            self.combine_levels::<false>();
        }
    }

    /// [`Wavefront::combine`], `EMITS` whether the world has emission.
    fn combine_levels<const EMITS: bool>(&mut self) {
        // Not refilled: each entry is written before it is read (a node's children belong to
        // the level after it, combined first; a miss's is written when it is traced).
        if self.radiance.len() < self.node_count {
            self.radiance.resize(self.node_count, Rgb::BLACK);
        }
        for (level, &(start, _)) in self.levels.iter().enumerate().rev() {
            let (start, end) = (start as usize, self.node_count);
            let (end, reflected) = match self.levels.get(level + 1) {
                Some(&(next, reflected)) => (next as usize, reflected as usize),
                None => (end, 0),
            };
            // The next level's radiance: its reflected rays', then its transmitted ones'.
            let (here, below) = self.radiance.split_at_mut(end);
            let (below_r, below_t) = below.split_at(reflected.min(below.len()));
            // [`NONE`] is past the end of any list: one comparison tells it and checks bounds.
            let at = |list: &[Rgb], c: u32| list.get(c as usize).copied().unwrap_or(Rgb::BLACK);
            for (i, (node, out)) in self.nodes[start..end]
                .iter()
                .zip(&mut here[start..])
                .enumerate()
            {
                let l = match node.recipe {
                    Recipe::Written => continue,
                    Recipe::Value => {
                        *out = node.a;
                        continue;
                    }
                    Recipe::Diffuse => node.direct,
                    Recipe::Mirror => node.a * at(below_r, node.children[0]),
                    Recipe::Partial { reflect, direct } => {
                        let mut l = Rgb::BLACK;
                        if reflect {
                            l += node.a * at(below_r, node.children[0]);
                        }
                        if direct {
                            l += node.b * node.direct;
                        }
                        l
                    }
                    Recipe::Dielectric { reflect, refract } => {
                        let mut l = if reflect {
                            node.a * at(below_r, node.children[0])
                        } else {
                            Rgb::BLACK
                        };
                        if refract {
                            l += node.b * at(below_t, node.children[1]);
                        }
                        l
                    }
                };
                let l = if EMITS {
                    self.emitted[start + i] + l
                } else {
                    l
                };
                *out = node.transmittance * l;
            }
        }
    }
}

impl Whitted<'_> {
    /// Whether [`Wavefront::radiance`] can trace for this integrator: its shadow rays are the
    /// plain occlusion test and nothing is partially covering (decided once per world).
    pub fn breadth_first(&self) -> bool {
        self.shadows == ShadowRule::Opaque && self.world.blend.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CpuCore;
    use prism_core::{
        Albedo, Environment, Light, RenderCore, RenderSettings, Shape, ShapeGeometry,
    };
    use prism_math::Vec3;

    fn sphere(x: f32, y: f32, z: f32, radius: f32, material: u32) -> Shape {
        Shape {
            geometry: ShapeGeometry::Sphere {
                center: Vec3::new(x, y, z),
                radius,
            },
            material,
        }
    }

    fn plane(point: Vec3, normal: Vec3, material: u32) -> Shape {
        Shape {
            geometry: ShapeGeometry::Plane { point, normal },
            material,
        }
    }

    fn checker(even: Rgb, odd: Rgb) -> Albedo {
        Albedo::Checker {
            even,
            odd,
            cell_size: 0.7,
            origin: Vec3::new(0.1, 0.0, 0.2),
            u_axis: Vec3::X,
            v_axis: Vec3::Z,
        }
    }

    /// A core holding one of each case the wavefront shades: checker and plain diffuse
    /// (one black), a tinted mirror, partially specular checker (s = 0.4 and s = 1), absorbing
    /// glass with a sphere of another glass inside it, an emissive sphere (a point emitter),
    /// point, spot, directional and sphere lights, a coloured environment; `extra` appended to
    /// the materials with a sphere of each.
    fn core(extra: &[Material]) -> CpuCore {
        let grey = Albedo::Constant(Rgb::new(0.6, 0.5, 0.4));
        let mut materials = vec![
            Material::Diffuse {
                albedo: checker(Rgb::new(0.8, 0.2, 0.1), Rgb::new(0.7, 0.7, 0.2)),
            },
            Material::Mirror {
                tint: Rgb::new(0.9, 0.8, 0.7),
                roughness: 0.0,
            },
            Material::PartialSpecular {
                albedo: checker(Rgb::splat(0.8), Rgb::splat(0.1)),
                specularity: 0.4,
                roughness: 0.0,
                metallic_roughness: None,
            },
            Material::Dielectric {
                ior: 1.5,
                absorption: Rgb::new(0.3, 0.5, 0.9),
                roughness: 0.0,
            },
            Material::Dielectric {
                ior: 1.33,
                absorption: Rgb::BLACK,
                roughness: 0.0,
            },
            Material::Diffuse { albedo: grey },
            Material::Diffuse { albedo: grey },
            Material::Diffuse {
                albedo: Albedo::Constant(Rgb::BLACK),
            },
            Material::PartialSpecular {
                albedo: grey,
                specularity: 1.0,
                roughness: 0.0,
                metallic_roughness: None,
            },
        ];
        let mut shapes = vec![
            plane(Vec3::ZERO, Vec3::Y, 0),
            plane(Vec3::new(0.0, 0.0, -5.0), Vec3::Z, 2),
            sphere(-2.0, 1.0, -1.0, 1.0, 1),
            sphere(0.0, 1.0, 0.0, 1.0, 3),
            sphere(0.0, 1.0, 0.0, 0.5, 4),
            sphere(2.0, 0.8, -0.5, 0.8, 5),
            sphere(1.0, 3.0, 1.0, 0.2, 6),
            sphere(-1.0, 0.4, 1.5, 0.4, 7),
            sphere(1.5, 0.5, 1.5, 0.5, 8),
        ];
        for (i, m) in extra.iter().enumerate() {
            shapes.push(sphere(
                -1.0 + i as f32,
                2.5,
                2.0,
                0.45,
                materials.len() as u32,
            ));
            materials.push(*m);
        }
        let mut emission = vec![Rgb::BLACK; materials.len()];
        emission[6] = Rgb::new(20.0, 15.0, 10.0);
        let mut core = CpuCore::new();
        core.set_materials(&materials).unwrap();
        core.set_emission(&emission).unwrap();
        core.set_shapes(&shapes).unwrap();
        core.set_lights(&[
            Light::Point {
                position: Vec3::new(3.0, 5.0, 3.0),
                intensity: Rgb::new(60.0, 50.0, 40.0),
            },
            Light::Spot {
                position: Vec3::new(-3.0, 4.0, 2.0),
                direction: Vec3::new(0.5, -1.0, -0.3).normalize(),
                intensity: Rgb::splat(80.0),
                inner_cone: 0.3,
                outer_cone: 0.6,
            },
            Light::Directional {
                direction: Vec3::new(0.2, -1.0, -0.4).normalize(),
                irradiance: Rgb::new(0.5, 0.6, 0.7),
            },
            Light::Sphere {
                center: Vec3::new(0.0, 4.0, -2.0),
                radius: 0.3,
                radiance: Rgb::splat(5.0),
            },
        ])
        .unwrap();
        core.set_environment(&Environment::Constant(Rgb::new(0.1, 0.2, 0.3)))
            .unwrap();
        core
    }

    /// `n` rays from random points around the scene (some inside the glass) in random
    /// directions, and at random instants (xorshift: the same rays every run).
    fn random_rays(n: usize) -> Vec<Ray> {
        let mut next = crate::test_rng::stream(0x9E37_79B9_7F4A_7C15u64);
        (0..n)
            .map(|_| {
                let origin = Vec3::new(8.0 * next() - 4.0, 4.0 * next() + 0.05, 8.0 * next() - 4.0);
                let dir = loop {
                    let d = Vec3::new(2.0 * next() - 1.0, 2.0 * next() - 1.0, 2.0 * next() - 1.0);
                    let l = d.length();
                    if l > 0.1 && l <= 1.0 {
                        break d / l;
                    }
                };
                Ray::new(origin, dir).at_time(next())
            })
            .collect()
    }

    /// The recursion's values and stats for `rays`, then the wavefront's (in batches of
    /// `batch`, through one set of buffers; with the dielectric splits on the kernels the CPU
    /// has, then on the SSE2 ones), compared bit for bit.
    fn assert_same(whitted: &Whitted, rays: &[Ray], batch: usize) -> TraceStats {
        let mut recursive_stats = TraceStats::default();
        let recursive: Vec<Rgb> = rays
            .iter()
            .map(|r| whitted.radiance(r, &mut recursive_stats))
            .collect();
        let mut stats = TraceStats::default();
        for sse2_only in [false, true] {
            stats = TraceStats::default();
            let mut wave = Wavefront {
                sse2_only,
                ..Wavefront::new()
            };
            let mut values = vec![Rgb::BLACK; rays.len()];
            for (rays, values) in rays.chunks(batch).zip(values.chunks_mut(batch)) {
                wave.radiance(whitted, rays, values, &mut stats);
            }
            for (i, (a, b)) in recursive.iter().zip(&values).enumerate() {
                let bits = |c: &Rgb| c.to_array().map(f32::to_bits);
                assert_eq!(bits(a), bits(b), "ray {i} {:?}: {a:?} vs {b:?}", rays[i]);
            }
            assert_eq!(recursive_stats, stats, "SSE2 only: {sse2_only}");
        }
        stats
    }

    #[test]
    fn random_rays_get_the_recursions_values_and_stats_bit_for_bit() {
        let mut core = core(&[]);
        let world = core.world().unwrap();
        assert!(
            !world.point_emitters.is_empty(),
            "the emissive sphere lights"
        );
        let rays = random_rays(3000);
        for (max_depth, min_weight) in [(8, 0.0), (8, 0.05), (3, 0.01), (0, 0.0)] {
            let settings = RenderSettings {
                max_depth,
                min_weight,
                ..RenderSettings::default()
            };
            let whitted = Whitted::new(world, &settings);
            assert!(whitted.breadth_first());
            for batch in [1, 7, 256] {
                let stats = assert_same(&whitted, &rays, batch);
                // Every path the comparison is meant to cover was taken.
                assert!(stats.rays.shadow > 0);
                if max_depth > 0 {
                    assert!(stats.rays.reflection > 0 && stats.rays.refraction > 0);
                    assert!(stats.cut_by_depth > 0);
                }
                if min_weight > 0.0 {
                    assert!(stats.cut_by_weight > 0, "{max_depth} {min_weight}");
                }
            }
        }
    }

    #[test]
    fn point_lights_alone_and_between_others_sum_in_light_order() {
        let point = |x: f32, intensity: Rgb| Light::Point {
            position: Vec3::new(x, 5.0, 2.0),
            intensity,
        };
        let spot = Light::Spot {
            position: Vec3::new(-3.0, 4.0, 2.0),
            direction: Vec3::new(0.5, -1.0, -0.3).normalize(),
            intensity: Rgb::splat(80.0),
            inner_cone: 0.3,
            outer_cone: 0.6,
        };
        let directional = Light::Directional {
            direction: Vec3::new(0.2, -1.0, -0.4).normalize(),
            irradiance: Rgb::new(0.5, 0.6, 0.7),
        };
        let (a, b) = (
            point(3.0, Rgb::new(60.0, 50.0, 40.0)),
            point(-2.0, Rgb::splat(33.0)),
        );
        let rays = random_rays(1500);
        for lights in [vec![a, b], vec![spot, a, directional, b], vec![b]] {
            let mut core = core(&[]);
            core.set_lights(&lights).unwrap();
            let world = core.world().unwrap();
            let whitted = Whitted::new(world, &RenderSettings::default());
            // Batches of 1, 5 and 6 rays leave groups of one to three points.
            for batch in [1, 5, 6, 256] {
                let stats = assert_same(&whitted, &rays, batch);
                assert!(stats.rays.shadow > 0);
            }
        }
    }

    /// A shadow group's unblocked lanes, for every lit mask and every pattern of answers
    /// around its place: the four-at-once reading of a full group and the lane by lane one
    /// of the others against the plain walk over its rays.
    #[test]
    fn shadow_groups_read_their_own_answers() {
        let lanes: [F32x4; 3] =
            std::array::from_fn(|c| F32x4::new(std::array::from_fn(|k| (1 + 4 * c + k) as f32)));
        for lit in 0..16u32 {
            for answers in 0..256u32 {
                let blocked: Vec<bool> = (0..8).map(|i| answers >> i & 1 != 0).collect();
                for first in [0u32, 1, 3] {
                    let group = ShadowGroup {
                        irradiance_cos: lanes,
                        first,
                        lit,
                    };
                    let got = group.unblocked(&blocked).map(|c| c.to_array());
                    let mut at = first as usize;
                    for k in 0..4 {
                        let open = if lit >> k & 1 != 0 {
                            at += 1;
                            !blocked[at - 1]
                        } else {
                            false
                        };
                        for (got, lane) in got.iter().zip(&lanes) {
                            let want = if open { lane.to_array()[k] } else { 0.0 };
                            assert_eq!(got[k].to_bits(), want.to_bits(), "{lit:04b} {answers:08b}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn rays_appended_in_place_join_the_level_in_order() {
        let traced = |w: f32| Traced {
            weight: Rgb::splat(w),
            medium: None,
            kind: RayKind::Reflection,
        };
        let ray = |w: f32| Ray::new(Vec3::splat(w), Vec3::Y).at_time(w);
        let mut level = Level::default();
        level.push(ray(0.0), traced(0.0));
        level.reserve(2);
        let places = level.append_in_place(|tail| [1.0, 2.0].map(|w| tail.push(ray(w), traced(w))));
        assert_eq!(places, [1, 2]);
        assert_eq!((level.rays.len(), level.traced.len()), (3, 3));
        for (i, (r, t)) in level.rays.iter().zip(&level.traced).enumerate() {
            assert_eq!((*r, t.weight), (ray(i as f32), Rgb::splat(i as f32)));
        }
        // Past the reserved room: a panic, and the level as it was before the call.
        let room = level.rays.capacity().min(level.traced.capacity()) - 3;
        let overflow = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            level.append_in_place(|tail| {
                for _ in 0..=room {
                    tail.push(ray(9.0), traced(9.0));
                }
            })
        }));
        assert!(overflow.is_err());
        assert_eq!((level.rays.len(), level.traced.len()), (3, 3));
        assert_eq!(level.rays[2], ray(2.0));
    }

    #[test]
    fn a_ray_meeting_what_the_wavefront_does_not_shade_takes_the_recursion() {
        let thin = Material::ThinDielectric {
            ior: 1.5,
            tint: Rgb::new(0.9, 0.6, 0.3),
            roughness: 0.0,
        };
        let mut core = core(&[thin, thin]);
        let world = core.world().unwrap();
        let settings = RenderSettings::default();
        let mut whitted = Whitted::new(world, &settings);
        // Thin walls make the shadow rule see-through, which keeps the whole world on the
        // recursion; with the opaque rule for both, the wavefront meets them ray by ray.
        assert!(!whitted.breadth_first());
        whitted.shadows = ShadowRule::Opaque;
        assert!(whitted.breadth_first());
        // Rays from above toward the thin spheres, so that many meet them.
        let rays: Vec<Ray> = random_rays(2000)
            .into_iter()
            .map(|r| {
                let target = Vec3::new(-0.5 + r.dir.x * 0.6, 2.5 + r.dir.y * 0.3, 2.0);
                let origin = Vec3::new(r.origin.x, 4.0, r.origin.z + 4.0);
                Ray::new(origin, (target - origin).normalize())
            })
            .collect();
        let stats = assert_same(&whitted, &rays, 128);
        assert!(stats.rays.refraction > 0);
    }
}
