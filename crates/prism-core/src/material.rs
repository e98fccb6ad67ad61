//! Materials of the Whitted model, and what rays that escape the scene see.

use crate::{AlphaMask, MetallicRoughnessMap, UvTransform};
use prism_math::{Rgb, Vec3};

/// A reflectance that may vary over a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Albedo {
    /// The same everywhere.
    Constant(Rgb),
    /// A planar checkerboard in world space: the hit point `p` is projected onto the axes,
    /// `i = ⌊(p − origin)·u_axis / cell_size⌋`, `k = ⌊(p − origin)·v_axis / cell_size⌋`;
    /// the cell is `even` when `i + k` is even, else `odd`.
    Checker {
        /// Colour of cells with even `i + k`.
        even: Rgb,
        /// Colour of cells with odd `i + k`.
        odd: Rgb,
        /// Edge length of a cell, > 0.
        cell_size: f32,
        /// Where cell (0, 0) starts.
        origin: Vec3,
        /// First axis of the board (unit).
        u_axis: Vec3,
        /// Second axis of the board (unit).
        v_axis: Vec3,
    },
    /// An image texture times a factor, looked up at the hit's texture coordinates after
    /// `uv_transform`, sampled bilinearly (glTF's base colour texture × base colour factor).
    /// Texels are linear and in `[0, 1]`; a core samples it with the hit's uv, which
    /// [`Albedo::at`] does not know (it returns `factor`).
    Texture {
        /// Index into the textures given to [`crate::RenderCore::set_textures`].
        texture: u32,
        /// Multiplies the texel's RGB; each channel in `[0, 1]`.
        factor: Rgb,
        /// Applied to the hit's uv before the lookup (KHR_texture_transform).
        uv_transform: UvTransform,
        /// glTF `alphaMode: MASK` on this texture's alpha channel, if any. The surface is
        /// absent where `alpha.factor × texel alpha < alpha.cutoff`.
        alpha: Option<AlphaMask>,
    },
}

impl Albedo {
    /// The reflectance at world point `p` (for [`Albedo::Texture`], only its factor: a
    /// core samples the texture itself with the hit's uv).
    #[inline(always)]
    pub fn at(&self, p: Vec3) -> Rgb {
        match *self {
            Albedo::Constant(c) => c,
            Albedo::Checker {
                even,
                odd,
                cell_size,
                origin,
                u_axis,
                v_axis,
            } => {
                let d = p - origin;
                let i = floor_to_i64(d.dot(u_axis) / cell_size);
                let k = floor_to_i64(d.dot(v_axis) / cell_size);
                if (i + k).rem_euclid(2) == 0 {
                    even
                } else {
                    odd
                }
            }
            Albedo::Texture { factor, .. } => factor,
        }
    }
}

/// `x.floor() as i64`, without the call to `floorf` that the baseline x86-64 target makes of
/// `floor` (it has no rounding instruction before SSE4.1): below 2²³ in magnitude a float's
/// truncation toward zero is exact in `i32`, and one less than it when that is above `x`
/// (negative non-integers) is the floor; from 2²³ on (and for NaN) every float is an integer
/// already and the plain conversion takes over.
#[inline]
fn floor_to_i64(x: f32) -> i64 {
    if x.abs() < 8_388_608.0 {
        let t = x as i32;
        (if t as f32 > x { t - 1 } else { t }) as i64
    } else {
        x.floor() as i64
    }
}

/// A surface's response to light, after the lecture's Whitted model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Material {
    /// Lambertian: BRDF `ρ/π`, lit directly by every visible light.
    Diffuse {
        /// Reflectance ρ, each channel in `[0, 1]`.
        albedo: Albedo,
    },
    /// A mirror: the reflected ray's radiance times `tint`; no direct light. With roughness 0 a
    /// perfect mirror; otherwise (in the `cook` integrator) a glossy conductor whose microfacets
    /// follow GGX with `α = roughness²` (glTF's convention). The `whitted` integrator treats
    /// every mirror as perfect.
    Mirror {
        /// Reflectance per channel, `[0, 1]`.
        tint: Rgb,
        /// Perceptual roughness in `[0, 1]`; 0 is the perfect mirror.
        roughness: f32,
    },
    /// The lecture's partially reflective material of specularity `s`:
    /// `L = s · ρ · L_reflected + (1 − s) · L_diffuse(ρ)`, ρ the albedo.
    ///
    /// The mirrored part is glossy when `roughness > 0` (GGX, as for [`Material::Mirror`]).
    ///
    /// With `metallic_roughness`, `s` and the roughness vary over the surface: a core reads
    /// them per hit from the map ([`MetallicRoughnessMap::specular`]), and `specularity` and
    /// `roughness` only describe the material as a whole (its mean texel, for reports). With
    /// `s = 1` the material is exactly a [`Material::Mirror`] of tint ρ, with `s = 0` exactly
    /// a [`Material::Diffuse`] of albedo ρ, so the kinds join continuously.
    PartialSpecular {
        /// Reflectance ρ of both parts.
        albedo: Albedo,
        /// Specularity `s ∈ [0, 1]`: the mirrored fraction.
        specularity: f32,
        /// Perceptual roughness of the mirrored part in `[0, 1]`; 0 is a perfect mirror.
        roughness: f32,
        /// Per-texel metallic and roughness (glTF `metallicRoughnessTexture`), if any.
        metallic_roughness: Option<MetallicRoughnessMap>,
    },
    /// A smooth dielectric interface (glass, water) of refractive index `ior` against vacuum,
    /// with exact Fresnel and Beer absorption `exp(−σa·d)` over the distance `d` inside.
    /// With roughness > 0 (in the `cook` integrator) a rough interface whose microfacets follow
    /// GGX with `α = roughness²` (Walter et al. 2007): frosted glass, translucency.
    Dielectric {
        /// Index of refraction, ≥ 1.
        ior: f32,
        /// Absorption coefficient σa per channel, per scene unit; ≥ 0.
        absorption: Rgb,
        /// Perceptual roughness in `[0, 1]`; 0 is smooth glass.
        roughness: f32,
    },
    /// A thin-walled dielectric: a slab of glass of refractive index `ior` so thin that a ray
    /// leaves it where it entered (glTF KHR_materials_transmission without
    /// KHR_materials_volume; a soap bubble, a lamp shade, a window pane modelled as one sheet).
    /// From the single-interface Fresnel reflectance `R` (both interfaces have the same one),
    /// summing the rays bounced between the two faces, the slab reflects
    /// `R_slab = R + T²R/(1 − R²)` with `T = 1 − R` and transmits `1 − R_slab`, times `tint`,
    /// straight through (no bending). Shadow rays through it are attenuated, not blocked.
    /// With roughness > 0 (in the `cook` integrator) both lobes are blurred by GGX with
    /// `α = roughness²` (an approximation, `docs/materials.md`).
    ThinDielectric {
        /// Index of refraction of the slab, ≥ 1.
        ior: f32,
        /// Colour of the transmitted light per channel, `[0, 1]` (glTF's base colour).
        tint: Rgb,
        /// Perceptual roughness in `[0, 1]`; 0 is smooth.
        roughness: f32,
    },
}

impl Material {
    /// The perceptual roughness of the material's specular lobe (0 for diffuse surfaces).
    pub fn roughness(&self) -> f32 {
        match *self {
            Material::Diffuse { .. } => 0.0,
            Material::Mirror { roughness, .. }
            | Material::PartialSpecular { roughness, .. }
            | Material::Dielectric { roughness, .. }
            | Material::ThinDielectric { roughness, .. } => roughness,
        }
    }
}

/// What a ray that leaves the scene sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Environment {
    /// Constant radiance from every direction, W/(m²·sr).
    Constant(Rgb),
    /// An equirectangular (latitude–longitude) image of the sky, the reflection map of Blinn &
    /// Newell 1976: the texel seen in unit world direction `d` (+Y up) is at
    /// `u = ½ + atan2(d.x, −d.z) / 2π`, `v = acos(d.y) / π` (v = 0 at the zenith, row 0 of
    /// the image; u = ½ looks down −Z), radiance = texel RGB × `scale`, W/(m²·sr). The texture
    /// may hold any finite values ≥ 0 (HDR).
    Map {
        /// Index into the textures given to [`crate::RenderCore::set_textures`].
        texture: u32,
        /// Multiplies every texel, per channel, ≥ 0.
        scale: Rgb,
    },
}

impl Default for Environment {
    fn default() -> Self {
        Environment::Constant(Rgb::BLACK)
    }
}

#[cfg(test)]
mod tests {
    use super::floor_to_i64;

    /// `floor_to_i64` is `floor() as i64` on every float class: a million bit patterns
    /// spread over the whole range (both signs, subnormals, the 2²³ boundary, infinities,
    /// NaNs), and the integers and half-integers around 0 and 2²³.
    #[test]
    fn floor_to_i64_is_floor_then_convert() {
        let mut bits = 0u32;
        for _ in 0..1_000_000 {
            let x = f32::from_bits(bits);
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x:e} ({bits:#x})");
            bits = bits.wrapping_add(4_294_967_291 / 1_000_000);
        }
        for base in [0.0f32, 8_388_608.0, -8_388_608.0] {
            for k in -8..=8 {
                let x = base + 0.5 * k as f32;
                assert_eq!(floor_to_i64(x), x.floor() as i64, "{x}");
                let below = f32::from_bits(x.to_bits().wrapping_sub(1));
                assert_eq!(floor_to_i64(below), below.floor() as i64, "{below}");
            }
        }
        for x in [
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -0.0,
            f32::MIN,
            f32::MAX,
        ] {
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x}");
        }
    }
}
