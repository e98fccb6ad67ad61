//! Debug views: instead of radiance, each sample carries a quantity of the first hit or of the
//! Whitted ray tree behind it, raw (in its own unit), so that EXR output keeps the data; the
//! viewer and PNG output map it to colours.
//!
//! | view | value of a sample |
//! |---|---|
//! | normals | the shading normal at the first hit, turned toward the camera, components in `[−1, 1]` |
//! | albedo | the reflectance at the first hit (albedo, mirror tint, white for dielectrics) |
//! | depth | the distance to the first hit (scene units) |
//! | rays, rays-KIND | rays of the Whitted tree (all, or one kind) |
//! | recursion-depth | the deepest recursion level of the Whitted tree (0 = primary only) |
//! | bvh-cost | nodes visited plus primitives tested by the primary ray, both BVH levels ([`prism_bvh::tally`]) |
//!
//! A miss is black (0) in every view but bvh-cost, where a ray that misses everything still
//! tested the top-level root (cost ≥ 1 whenever the scene has a bounded primitive). The frame buffer averages samples as usual.

use super::TraceStats;
use super::whitted::Whitted;
use crate::world::World;
use prism_bvh::TraversalCounts;
use prism_core::{IntegratorKind, Material, RenderSettings};
use prism_math::{Ray, Rgb};

/// A debug view over a world.
pub struct DebugView<'a> {
    world: &'a World,
    whitted: Whitted<'a>,
    kind: IntegratorKind,
}

impl<'a> DebugView<'a> {
    /// The view `kind` of `world`; the ray-tree views trace with the limits of `settings`.
    pub fn new(world: &'a World, settings: &RenderSettings, kind: IntegratorKind) -> Self {
        Self {
            world,
            whitted: Whitted::new(world, settings),
            kind,
        }
    }

    /// The value of one sample along camera ray `ray` (counted in `stats`).
    pub fn value(&self, ray: &Ray, stats: &mut TraceStats) -> Rgb {
        match self.kind {
            IntegratorKind::Rays(kind) => {
                let tree = self.tree(ray, stats);
                let n = kind.map_or(tree.rays.total(), |k| tree.rays.of(k));
                Rgb::splat(n as f32)
            }
            IntegratorKind::RecursionDepth => {
                Rgb::splat(self.tree(ray, stats).max_depth_reached as f32)
            }
            IntegratorKind::BvhCost => {
                stats.rays.primary += 1;
                let mut counts = TraversalCounts::default();
                self.world.accel.closest_hit_tallied(ray, &mut counts);
                Rgb::splat(counts.total() as f32)
            }
            kind => self.first_hit(ray, kind, stats),
        }
    }

    /// Traces the Whitted tree of `ray`; returns its own tally, also added to `stats`.
    fn tree(&self, ray: &Ray, stats: &mut TraceStats) -> TraceStats {
        let mut own = TraceStats::default();
        self.whitted.radiance(ray, &mut own);
        *stats = stats.merge(&own);
        own
    }

    /// Normals, albedo or depth at the first hit.
    fn first_hit(&self, ray: &Ray, kind: IntegratorKind, stats: &mut TraceStats) -> Rgb {
        stats.rays.primary += 1;
        let Some(hit) = self.world.accel.closest_hit(ray) else {
            return Rgb::BLACK;
        };
        if kind == IntegratorKind::Depth {
            // Camera rays have unit directions: t is the distance.
            return Rgb::splat(hit.t);
        }
        let surf = self.world.surface(ray, &hit);
        if kind == IntegratorKind::Normals {
            let n = if ray.dir.dot(surf.ng) > 0.0 {
                -surf.ns
            } else {
                surf.ns
            };
            return Rgb::new(n.x, n.y, n.z);
        }
        match self.world.materials[surf.material as usize] {
            Material::Diffuse { albedo } | Material::PartialSpecular { albedo, .. } => {
                self.world.albedo(&albedo, &surf)
            }
            Material::Mirror { tint, .. } => tint,
            Material::Dielectric { .. } => Rgb::WHITE,
            Material::ThinDielectric { tint, .. } => tint,
        }
    }
}
