//! Image textures as they cross into a core: linear RGBA texels with glTF's wrap modes, the
//! affine uv transform of KHR_texture_transform, and tangent-space normal maps.

use crate::CoreError;
use prism_math::Vec2;

/// The largest texture side a core accepts, in texels. [`Texture::new`] refuses larger
/// textures before allocating anything.
pub const MAX_TEXTURE_SIDE: u32 = 16384;

/// What happens to a texture coordinate outside `[0, 1]` (glTF sampler `wrapS`/`wrapT`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wrap {
    /// The texture tiles: only the fractional part counts (glTF `REPEAT`, the default).
    #[default]
    Repeat,
    /// Coordinates are clamped to the edge texels (glTF `CLAMP_TO_EDGE`).
    Clamp,
    /// The texture tiles, every other copy mirrored (glTF `MIRRORED_REPEAT`).
    MirroredRepeat,
}

/// A `width × height` image of linear RGBA texels, row-major, row 0 at `v = 0` (glTF puts
/// `v = 0` at the top of the image), sampled bilinearly with texel centres at
/// `(i + ½) / width`.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    width: u32,
    height: u32,
    texels: Vec<[f32; 4]>,
    /// Wrap mode along `u`.
    pub wrap_s: Wrap,
    /// Wrap mode along `v`.
    pub wrap_t: Wrap,
}

impl Texture {
    /// Checks a texture's size before anything is allocated: both sides in
    /// `1..=MAX_TEXTURE_SIDE`.
    pub fn check_size(width: u32, height: u32) -> Result<(), CoreError> {
        for (name, side) in [("width", width), ("height", height)] {
            if side == 0 || side > MAX_TEXTURE_SIDE {
                return Err(CoreError::InvalidTexture {
                    texture: None,
                    reason: format!("{name} {side} is outside 1..={MAX_TEXTURE_SIDE} texels"),
                });
            }
        }
        Ok(())
    }

    /// A texture of `width × height` texels (`texels.len() == width · height`).
    pub fn new(
        width: u32,
        height: u32,
        texels: Vec<[f32; 4]>,
        wrap_s: Wrap,
        wrap_t: Wrap,
    ) -> Result<Self, CoreError> {
        Self::check_size(width, height)?;
        if texels.len() != width as usize * height as usize {
            return Err(CoreError::InvalidTexture {
                texture: None,
                reason: format!(
                    "{} texels for {width}×{height} (need {})",
                    texels.len(),
                    width as usize * height as usize
                ),
            });
        }
        Ok(Self {
            width,
            height,
            texels,
            wrap_s,
            wrap_t,
        })
    }

    /// Width in texels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The texels, row-major.
    pub fn texels(&self) -> &[[f32; 4]] {
        &self.texels
    }

    /// The texel at column `x`, row `y` (both in range).
    #[inline]
    pub fn texel(&self, x: u32, y: u32) -> [f32; 4] {
        self.texels[y as usize * self.width as usize + x as usize]
    }
}

/// An affine map of texture coordinates, a 2×3 matrix (KHR_texture_transform's
/// `T · R · S` in row-major form): `u' = m[0][0]·u + m[0][1]·v + m[0][2]`,
/// `v' = m[1][0]·u + m[1][1]·v + m[1][2]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    /// The two rows.
    pub m: [[f32; 3]; 2],
}

impl Default for UvTransform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl UvTransform {
    /// The map that changes nothing.
    pub const IDENTITY: Self = Self {
        m: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
    };

    /// KHR_texture_transform's `offset`, `rotation` (radians, counter-clockwise in uv
    /// space as the extension defines it) and `scale`, composed as `T · R · S`.
    pub fn from_offset_rotation_scale(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Self {
        let (s, c) = rotation.sin_cos();
        Self {
            m: [
                [c * scale[0], s * scale[1], offset[0]],
                [-s * scale[0], c * scale[1], offset[1]],
            ],
        }
    }

    /// The transformed coordinates.
    #[inline]
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let [a, b] = self.m;
        Vec2::new(
            a[0] * uv.x + a[1] * uv.y + a[2],
            b[0] * uv.x + b[1] * uv.y + b[2],
        )
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.m.iter().flatten().all(|v| v.is_finite())
    }
}

/// glTF's alpha mask (`alphaMode: MASK`): a surface point exists only where
/// `factor × texel alpha ≥ cutoff`; elsewhere rays pass through it, shadow rays included.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaMask {
    /// The base colour factor's alpha.
    pub factor: f32,
    /// `alphaCutoff`, ≥ 0 (glTF's default 0.5).
    pub cutoff: f32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oversized_textures_are_refused_before_allocation() {
        let e = Texture::check_size(MAX_TEXTURE_SIDE + 1, 1).unwrap_err();
        assert!(e.to_string().contains("16385"), "{e}");
        assert!(Texture::check_size(0, 4).is_err());
        assert!(Texture::new(2, 2, vec![[0.0; 4]; 3], Wrap::Repeat, Wrap::Repeat).is_err());
    }

    #[test]
    fn specularity_snaps_to_the_gltf_mapping_kinds() {
        assert_eq!(specularity(1.0, 0.0), 1.0);
        assert_eq!(specularity(0.99, 0.0), 1.0);
        assert_eq!(specularity(1.0, 0.9), 0.0);
        assert_eq!(specularity(0.0, 0.0), 0.0);
        assert_eq!(specularity(0.5, 0.5), 0.5 * 0.25);
        let map = MetallicRoughnessMap {
            texture: 0,
            metallic: 0.5,
            roughness: 0.5,
            uv_transform: UvTransform::IDENTITY,
        };
        // Blue is metallic, green roughness, each times its factor.
        assert_eq!(map.specular([0.0, 0.4, 1.0, 1.0]), (0.5 * 0.8 * 0.8, 0.2));
    }

    #[test]
    fn uv_transform_matches_the_extension() {
        // KHR_texture_transform's example: rotation by π/2 maps (1, 0) to (0, −1).
        let t = UvTransform::from_offset_rotation_scale(
            [0.5, 0.0],
            std::f32::consts::FRAC_PI_2,
            [2.0, 1.0],
        );
        let p = t.apply(Vec2::new(1.0, 0.0));
        assert!((p - Vec2::new(0.5, -2.0)).length() < 1e-6, "{p}");
        assert_eq!(
            UvTransform::IDENTITY.apply(Vec2::new(0.3, 0.7)),
            Vec2::new(0.3, 0.7)
        );
    }
}

/// A tangent-space normal map of a material (glTF `normalTexture`): the texture's RGB in
/// `[0, 1]` encodes a unit normal `n = 2·rgb − 1` in the frame (tangent, bitangent, shading
/// normal), with the tangent along increasing `u` and the bitangent along increasing `v`
/// of the mesh's texture coordinates (glTF 2.0 § 3.9.3, MikkTSpace convention). The texture
/// is linear (not sRGB).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalMap {
    /// Index of the texture.
    pub texture: u32,
    /// glTF `normalTexture.scale`: the sampled normal's x and y are multiplied by it before
    /// normalisation (1 = as authored, 0 = the mesh's own normal).
    pub scale: f32,
    /// Applied to the mesh's texture coordinates before sampling.
    pub uv_transform: UvTransform,
}

/// The smallest specularity `s = m·(1 − r)²` for which a glTF material is a mirror, and the
/// largest for which it is diffuse: the thresholds of the glTF mapping (docs/materials.md),
/// used per material by the loader and per hit by [`MetallicRoughnessMap::specular`].
pub const MIRROR_SPECULARITY: f32 = 0.98;
/// See [`MIRROR_SPECULARITY`].
pub const DIFFUSE_SPECULARITY: f32 = 0.02;

/// glTF's mirrored fraction `s = m·(1 − r)²` of metallic `m` and perceptual roughness `r`,
/// snapped to 1 from [`MIRROR_SPECULARITY`] up and to 0 from [`DIFFUSE_SPECULARITY`] down
/// (Prism's mapping of the metallic-roughness model onto the Whitted one,
/// docs/materials.md), so that a texel renders as the material of its values would.
#[inline]
pub fn specularity(metallic: f32, roughness: f32) -> f32 {
    let s = metallic * (1.0 - roughness) * (1.0 - roughness);
    if s >= MIRROR_SPECULARITY {
        1.0
    } else if s <= DIFFUSE_SPECULARITY {
        0.0
    } else {
        s
    }
}

/// A per-texel metallic and roughness (glTF `metallicRoughnessTexture`): a linear texture
/// whose blue channel times `metallic` is the metallic `m` and whose green channel times
/// `roughness` is the perceptual roughness `r` (glTF 2.0 § 3.9.2), sampled bilinearly at the
/// hit's uv after `uv_transform`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetallicRoughnessMap {
    /// Index of the texture.
    pub texture: u32,
    /// glTF `metallicFactor`, in `[0, 1]`.
    pub metallic: f32,
    /// glTF `roughnessFactor`, in `[0, 1]`.
    pub roughness: f32,
    /// Applied to the mesh's texture coordinates before sampling (KHR_texture_transform).
    pub uv_transform: UvTransform,
}

impl MetallicRoughnessMap {
    /// The specularity [`specularity`]`(m, r)` and the roughness `r` of the texel `texel`
    /// (linear RGBA).
    #[inline]
    pub fn specular(&self, texel: [f32; 4]) -> (f32, f32) {
        let m = self.metallic * texel[2];
        let r = self.roughness * texel[1];
        (specularity(m, r), r)
    }
}

/// An emissive texture (glTF `emissiveTexture`): the radiance a material emits at a hit is its
/// emission ([`crate::RenderCore::set_emission`]: `emissiveFactor × emissive strength`) times
/// the texel's RGB, sampled bilinearly at the hit's uv after `uv_transform`. The texels are
/// linear (a loader decodes sRGB images) and in `[0, 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmissiveTexture {
    /// Index of the texture.
    pub texture: u32,
    /// Applied to the mesh's texture coordinates before sampling (KHR_texture_transform).
    pub uv_transform: UvTransform,
}
