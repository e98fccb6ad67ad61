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
                // `i + k` is even exactly when the two floors have the same parity.
                let i = floor_parity(d.dot(u_axis) / cell_size);
                let k = floor_parity(d.dot(v_axis) / cell_size);
                if i == k { even } else { odd }
            }
            Albedo::Texture { factor, .. } => factor,
        }
    }
}

/// The parity (1 odd, 0 even) of `x.floor() as i64`, the checkerboard's cell index, for every
/// float (saturating, NaN as 0), without the call to `floorf` that the baseline x86-64 target
/// makes of `floor` (it has no rounding instruction before SSE4.1; the call made the shading
/// code around it save its vector registers), and in the common case without the saturating
/// float-to-integer conversion either. Below 2²² in magnitude, `y = x + 1.5·2²³` is correctly
/// rounded to an integer (the floats there are 1 apart): `r = y − 1.5·2²³` (exact) is `x`
/// rounded to the nearest integer, its parity the last bit of `y` (1.5·2²³ is even), and the
/// floor is `r − 1` when `r > x`, else `r`. Further out, [`floor_parity_far`]. Tested against
/// `floor() as i64` on a million spread bit patterns and the edges.
#[inline(always)]
fn floor_parity(x: f32) -> i32 {
    /// 1.5·2²³: adding it rounds any `|x| < 2²²` to an integer.
    const ROUND: f32 = 12_582_912.0;
    if x.abs() < 4_194_304.0 {
        let y = x + ROUND;
        let r = y - ROUND;
        (y.to_bits() as i32 ^ i32::from(r > x)) & 1
    } else {
        floor_parity_far(x)
    }
}

/// [`floor_parity`] for `|x| ≥ 2²²` and NaN. Below 2²⁴ in magnitude a float's truncation
/// toward zero is exact in `i32`, and one less than it when that is above `x` (negative
/// non-integers) is the floor. From 2²⁴ on every float is an even integer, except where the
/// conversion saturates: at 2⁶³ and above (`+∞` included) to `i64::MAX`, which is odd;
/// below, to `i64::MIN`, and NaN to 0, both even.
#[inline(always)]
fn floor_parity_far(x: f32) -> i32 {
    /// 2²⁴: from here on every float is an even integer.
    const EXACT: f32 = 16_777_216.0;
    /// 2⁶³, where `as i64` starts to saturate.
    const SATURATED: f32 = 9_223_372_036_854_775_808.0;
    if x.abs() < EXACT {
        let t = x as i32;
        (t - i32::from(t as f32 > x)) & 1
    } else {
        i32::from(x >= SATURATED)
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
    use super::*;

    /// The parity of `floor() as i64`, as the checker used it.
    fn reference(x: f32) -> i32 {
        ((x.floor() as i64) & 1) as i32
    }

    /// `floor_parity` is the parity of `floor() as i64` on every float class: a million bit
    /// patterns spread over the whole range (both signs, subnormals, infinities, NaNs), and
    /// the integers, half-integers and their neighbours around 0, 2²¹, 2²², 2²³, 2²⁴, 2³¹ and
    /// 2⁶³.
    #[test]
    fn floor_parity_is_that_of_floor_then_convert() {
        let mut bits = 0u32;
        for _ in 0..1_000_000 {
            let x = f32::from_bits(bits);
            assert_eq!(floor_parity(x), reference(x), "{x:e} ({bits:#x})");
            bits = bits.wrapping_add(4_294_967_291 / 1_000_000);
        }
        for e in [0, 21, 22, 23, 24, 31, 63] {
            let p = (e as f32).exp2();
            for base in [0.0f32, p, -p] {
                for k in -8..=8 {
                    let x = base + 0.5 * k as f32;
                    for x in [x, f32::from_bits(x.to_bits().wrapping_sub(1)), x.next_up()] {
                        assert_eq!(floor_parity(x), reference(x), "{x:e}");
                    }
                }
            }
        }
        for x in [
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
            -0.0,
            f32::MIN,
            f32::MAX,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
        ] {
            assert_eq!(floor_parity(x), reference(x), "{x}");
        }
    }

    /// The checker's cells are those of `(i + k).rem_euclid(2)` over the floors (the sum
    /// taken wrapping, as a release build does), on a grid of points across cell edges, far
    /// away and at non-finite coordinates.
    #[test]
    fn checker_cells_are_the_floor_sums_parity() {
        let (even, odd) = (Rgb::new(1.0, 0.0, 0.0), Rgb::new(0.0, 1.0, 0.0));
        let board = Albedo::Checker {
            even,
            odd,
            cell_size: 0.5,
            origin: Vec3::new(-8.0, 0.0, -16.0),
            u_axis: Vec3::X,
            v_axis: Vec3::Z,
        };
        let cell = |p: Vec3| {
            let d = p - Vec3::new(-8.0, 0.0, -16.0);
            let i = (d.dot(Vec3::X) / 0.5).floor() as i64;
            let k = (d.dot(Vec3::Z) / 0.5).floor() as i64;
            if i.wrapping_add(k).rem_euclid(2) == 0 {
                even
            } else {
                odd
            }
        };
        let coords = [
            -1e30,
            -3e9,
            -17.25,
            -8.0,
            -7.999,
            -0.5,
            -0.0,
            0.0,
            0.25,
            0.5,
            3.75,
            4.2e6,
            1e19,
            5e19,
            1e30,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        for x in coords {
            for z in coords {
                let p = Vec3::new(x, 0.0, z);
                assert_eq!(board.at(p), cell(p), "{p}");
            }
        }
    }
}
