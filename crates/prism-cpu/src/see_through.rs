//! Surfaces that let light through without bending it: thin-walled dielectrics (a slab of
//! glass too thin to displace a ray) and partially covering surfaces (glTF `alphaMode:
//! BLEND`). Their optics (the slab's Fresnel, a surface's coverage), and the transmittance of
//! a shadow segment that crosses them. Solid dielectrics bend rays and are not among them:
//! they block shadow rays, as in Whitted's model — unless the render asks for
//! [`GlassShadows::Transmit`], which lets shadow rays through them in a straight line.

use crate::optics::{beer_transmittance, fresnel_dielectric};
use crate::world::{SurfaceHit, World};
use prism_core::{Albedo, GlassShadows, Material};
use prism_math::{Ray, Rgb, Vec3};

/// The most surfaces a shadow segment is followed through before it counts as blocked: a
/// guard against pathological stacks of coplanar sheets (each crossing moves the origin past
/// the surface it hit, so the loop ends anyway).
const MAX_CROSSINGS: u32 = 64;

/// Reflectance of a thin slab of refractive index `ior` in vacuum seen at `cos_i` (cosine of
/// the angle of incidence, `[0, 1]`): with `R` the single-interface Fresnel reflectance
/// ([`fresnel_dielectric`]; the far face has the same one, since the ray inside meets it at
/// the refracted angle and Fresnel is reciprocal) and `T = 1 − R`, the rays bounced between
/// the two faces sum to `R_slab = R + T²R/(1 − R²)` (a geometric series, as pbrt-v4's
/// `ThinDielectricBxDF`); the slab transmits `1 − R_slab` (it absorbs nothing).
#[inline]
pub fn slab_reflectance(cos_i: f32, ior: f32) -> f32 {
    let r = fresnel_dielectric(cos_i, 1.0 / ior);
    if r >= 1.0 {
        return 1.0;
    }
    let t = 1.0 - r;
    r + t * t * r / (1.0 - r * r)
}

/// Whether any material of `materials` lets light straight through (a thin-walled
/// dielectric), or any is partially covering (`blend`): only then do shadow rays need
/// [`shadow_transmittance`] rather than a plain occlusion test.
pub fn any_see_through(materials: &[Material], blend: &[Option<f32>]) -> bool {
    blend.iter().any(Option::is_some)
        || materials
            .iter()
            .any(|m| matches!(m, Material::ThinDielectric { .. }))
}

/// How the shadow rays of one render meet the surfaces on their way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadowRule {
    /// Every surface blocks: the plain occlusion test.
    Opaque,
    /// Thin walls and coverage pass light ([`shadow_transmittance`]); so do solid dielectrics
    /// when `solid_glass`.
    SeeThrough {
        /// Whether solid dielectrics pass light too ([`GlassShadows::Transmit`]).
        solid_glass: bool,
    },
}

impl ShadowRule {
    /// The rule for `world` under `glass`: [`ShadowRule::Opaque`] unless something in the
    /// scene can pass light, so scenes without such surfaces keep the plain test.
    pub fn new(world: &World, glass: GlassShadows) -> Self {
        let solid_glass = glass == GlassShadows::Transmit
            && world
                .materials
                .iter()
                .any(|m| matches!(m, Material::Dielectric { .. }));
        if world.see_through || solid_glass {
            ShadowRule::SeeThrough { solid_glass }
        } else {
            ShadowRule::Opaque
        }
    }
}

/// The covered fraction of the surface at `surf`: `α × texel alpha` of its base colour
/// texture (α alone without one) for a material with BLEND coverage α, clamped to
/// `[0, 1]`; 1 for every other surface.
#[inline]
pub fn coverage(world: &World, surf: &SurfaceHit) -> f32 {
    let Some(Some(alpha)) = world.blend.get(surf.material as usize) else {
        return 1.0;
    };
    let texel = match world.materials.get(surf.material as usize) {
        Some(
            Material::Diffuse {
                albedo:
                    Albedo::Texture {
                        texture,
                        uv_transform,
                        ..
                    },
            }
            | Material::PartialSpecular {
                albedo:
                    Albedo::Texture {
                        texture,
                        uv_transform,
                        ..
                    },
                ..
            },
        ) => crate::texture::sample(
            &world.textures[*texture as usize],
            uv_transform.apply(surf.uv),
        )[3],
        _ => 1.0,
    };
    (alpha * texel).clamp(0.0, 1.0)
}

/// The fraction of light that passes straight through the surface at `surf` along `dir`, or
/// `None` when it blocks: a thin-walled dielectric passes `(1 − R_slab) × tint`
/// ([`slab_reflectance`] at the shading normal), a solid dielectric (only with
/// `solid_glass`) `1 − F` of its interface seen from outside ([`fresnel_dielectric`]; its
/// absorption is the caller's, over the chord), a partially covering surface `1 − c` of
/// its coverage `c` plus `c` times what its material passes.
#[inline]
pub fn pass_through(world: &World, surf: &SurfaceHit, dir: Vec3, solid_glass: bool) -> Option<Rgb> {
    let material = match world.materials[surf.material as usize] {
        Material::ThinDielectric { ior, tint, .. } => {
            let cos_i = dir.dot(surf.ns).abs().min(1.0);
            Some((1.0 - slab_reflectance(cos_i, ior)) * tint)
        }
        Material::Dielectric { ior, .. } if solid_glass => {
            let cos_i = dir.dot(surf.ns).abs().min(1.0);
            Some(Rgb::splat(1.0 - fresnel_dielectric(cos_i, 1.0 / ior)))
        }
        _ => None,
    };
    let c = coverage(world, surf);
    if c >= 1.0 {
        return material;
    }
    Some(Rgb::splat(1.0 - c) + c * material.unwrap_or(Rgb::BLACK))
}

/// The transmittance of the shadow segment `ray` (origin, unit direction, `t_max`, time):
/// black when an opaque surface (or a solid dielectric, unless `solid_glass`) lies on it,
/// else the product of what every thin-walled, partially covering or (with `solid_glass`)
/// solid dielectric surface on it passes ([`pass_through`]), and of Beer's `exp(−σa·d)`
/// over every chord `d` inside a solid dielectric (from a surface the segment enters to the
/// next one it meets). Each crossing continues from just past the surface toward the same
/// end point. Exact for thin walls and coverage, which do not bend the rays they pass. A
/// segment that meets nothing costs one occlusion test.
pub fn shadow_transmittance(world: &World, ray: &Ray, solid_glass: bool) -> Rgb {
    // Most shadow rays meet nothing: one occlusion test answers them at its usual cost.
    if !world.accel.any_hit(ray) {
        return Rgb::WHITE;
    }
    let end = ray.t_max.is_finite().then(|| ray.at(ray.t_max));
    let mut segment = *ray;
    let mut transmittance = Rgb::WHITE;
    // σa of the solid dielectric the segment is inside, if any.
    let mut inside: Option<Rgb> = None;
    let absorbed = |sigma: Option<Rgb>, d: f32| match sigma {
        Some(sigma) if d.is_finite() => beer_transmittance(sigma, d),
        Some(_) => Rgb::BLACK,
        None => Rgb::WHITE,
    };
    for _ in 0..MAX_CROSSINGS {
        let Some(hit) = world.accel.closest_hit(&segment) else {
            return transmittance * absorbed(inside, segment.t_max);
        };
        let surf = world.surface(&segment, &hit);
        let Some(passed) = pass_through(world, &surf, segment.dir, solid_glass) else {
            return Rgb::BLACK;
        };
        transmittance *= passed * absorbed(inside, hit.t);
        if let Material::Dielectric { absorption, .. } = world.materials[surf.material as usize] {
            // Entering through the front, or leaving through the back.
            inside = (segment.dir.dot(surf.ng) < 0.0).then_some(absorption);
        }
        if transmittance.is_black() {
            return Rgb::BLACK;
        }
        let side = if segment.dir.dot(surf.ng) >= 0.0 {
            surf.ng
        } else {
            -surf.ng
        };
        let origin = surf.origin(side);
        segment = match end {
            Some(end) => {
                let to = end - origin;
                let d = to.length();
                // Past the end already (the surface sat at the end point).
                if d == 0.0 || to.dot(segment.dir) <= 0.0 {
                    return transmittance;
                }
                Ray::segment(origin, to / d, d)
            }
            None => Ray::new(origin, segment.dir),
        }
        .at_time(ray.time);
    }
    Rgb::BLACK
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slab_reflectance_sums_the_bounces_between_the_faces() {
        // Normal incidence, n = 1.5: R = 0.04, R_slab = 2R/(1 + R) = 0.076923.
        let r = slab_reflectance(1.0, 1.5);
        assert!((r - 0.08 / 1.04).abs() < 1e-6, "{r}");
        // A slab of index 1 is not there; at grazing incidence everything is reflected.
        assert_eq!(slab_reflectance(0.7, 1.0), 0.0);
        assert!(slab_reflectance(0.0, 1.5) > 0.999_99);
        // Between: more than one face, less than one.
        for i in 1..10 {
            let c = i as f32 / 10.0;
            let one = fresnel_dielectric(c, 1.0 / 1.5);
            let slab = slab_reflectance(c, 1.5);
            assert!(slab > one && slab < 2.0 * one, "cos {c}: {slab} vs {one}");
        }
    }
}
