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
