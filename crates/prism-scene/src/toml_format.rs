//! The serde schema of Prism's native TOML scene format (`docs/scene-format.md`).
//!
//! These types mirror the file one to one: one struct per table kind, every struct
//! `deny_unknown_fields`, every number a [`Num`] that remembers where it was written. They
//! check only what a single value can tell (a finite number, an array of the right length);
//! what a value means — a positive radius, a reflectance in `[0, 1]` — is checked by
//! [`crate::toml_loader`], which uses the remembered spans to name the line.
//!
//! Kinds that TOML writes as `type = "..."` (materials, lights, shapes) are not serde enums:
//! serde's internally tagged enums buffer their content and lose every span inside. The loader
//! reads `type` itself and hands the rest of the table to the one struct of that kind.

use serde::Deserialize;
use serde::de::{self, Deserializer, Error as _, SeqAccess, Visitor};
use std::fmt;
use std::marker::PhantomData;
use std::ops::Range;
use toml::Spanned;

/// A finite number (integer or float in the file) that fits an `f32`, and where it was
/// written. TOML's `nan` and `inf` literals are refused here, so no NaN or infinity reaches
/// the scene.
#[derive(Clone, Debug)]
pub(crate) struct Num {
    /// The value.
    pub value: f32,
    /// Byte range in the file.
    pub span: Range<usize>,
}

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let spanned = Spanned::<FiniteF32>::deserialize(deserializer)?;
        Ok(Num {
            span: spanned.span(),
            value: spanned.into_inner().0,
        })
    }
}

/// A finite `f32` without its span. The check runs inside the value's own deserializer, so
/// toml gives the error the span of this very number (not of an array around it).
struct FiniteF32(f32);

impl<'de> Deserialize<'de> for FiniteF32 {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = FiniteF32;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<FiniteF32, E> {
                Ok(FiniteF32(v as f32))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<FiniteF32, E> {
                Ok(FiniteF32(v as f32))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<FiniteF32, E> {
                finite_f32(v).map(FiniteF32).map_err(E::custom)
            }
        }
        deserializer.deserialize_f64(V)
    }
}

/// `v` as an `f32`, or why it cannot be one (NaN, infinite, too large).
fn finite_f32(v: f64) -> Result<f32, String> {
    if v.is_nan() {
        Err("expected a finite number, got nan".to_owned())
    } else if v.is_infinite() {
        let sign = if v < 0.0 { "-" } else { "" };
        Err(format!("expected a finite number, got {sign}inf"))
    } else if v.abs() > f64::from(f32::MAX) {
        Err(format!(
            "number {v:e} is too large (single precision ends near 3.4e38)"
        ))
    } else {
        Ok(v as f32)
    }
}

/// An array of exactly `N` values, and where it was written.
#[derive(Clone, Debug)]
pub(crate) struct Fixed<T, const N: usize> {
    /// The values, each with its own span where `T` keeps one.
    pub items: [T; N],
    /// Byte range of the whole array in the file.
    pub span: Range<usize>,
}

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Fixed<T, N> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let spanned = Spanned::<Exactly<T, N>>::deserialize(deserializer)?;
        Ok(Fixed {
            span: spanned.span(),
            items: spanned.into_inner().0,
        })
    }
}

/// `N` values without their span; like [`FiniteF32`], checked inside the array's own
/// deserializer so that a wrong length points at this array.
struct Exactly<T, const N: usize>([T; N]);

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Exactly<T, N> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V<T, const N: usize>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for V<T, N> {
            type Value = Exactly<T, N>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "an array of {N} values")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Exactly<T, N>, A::Error> {
                let mut items = Vec::with_capacity(N);
                while let Some(item) = seq.next_element::<T>()? {
                    items.push(item);
                }
                let len = items.len();
                let items: [T; N] = items.try_into().map_err(|_| {
                    A::Error::custom(format!(
                        "expected an array of exactly {N} values, got {len} value{}",
                        if len == 1 { "" } else { "s" }
                    ))
                })?;
                Ok(Exactly(items))
            }
        }
        deserializer.deserialize_seq(V(PhantomData))
    }
}

/// `[x, y, z]`: a point, a direction or an RGB triple.
pub(crate) type Triple = Fixed<Num, 3>;

impl Triple {
    /// The three values.
    pub fn values(&self) -> [f32; 3] {
        [
            self.items[0].value,
            self.items[1].value,
            self.items[2].value,
        ]
    }
}

/// `[camera]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CameraToml {
    /// Eye point.
    pub position: Triple,
    /// The point looked at.
    pub look_at: Triple,
    /// Approximate up direction; default `[0, 1, 0]`.
    pub up: Option<Triple>,
    /// Vertical field of view, degrees, in `(0, 180)`.
    pub fov_y: Num,
    /// Radius of the thin lens, scene units, ≥ 0; default 0 (a pinhole).
    pub aperture_radius: Option<Num>,
    /// The aperture as an f-number (> 0) of a full-frame sensor, instead of `aperture_radius`.
    pub f_number: Option<Num>,
    /// Distance of the plane in focus along the view direction, > 0; default the distance
    /// from `position` to `look_at`.
    pub focus_distance: Option<Num>,
    /// `[open, close]`, seconds, open ≤ close; default `[0, 0]` (no motion blur).
    pub shutter: Option<Fixed<Num, 2>>,
    /// Keyframes of the camera's placement over time.
    pub motion: Option<Spanned<Vec<CameraKeyToml>>>,
}

/// One key of `[camera] motion = [...]`: the camera at `time`, each missing key taken from
/// `[camera]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CameraKeyToml {
    /// The instant, seconds.
    pub time: Num,
    /// Eye point.
    pub position: Option<Triple>,
    /// The point looked at.
    pub look_at: Option<Triple>,
    /// Approximate up direction.
    pub up: Option<Triple>,
}

/// One key of `motion = [...]` on a shape, mesh or include: the placement at `time`, like
/// `transform` (shapes take `translate` only, an offset from where the shape is defined).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MotionKeyToml {
    /// The instant, seconds.
    pub time: Num,
    /// Translation; default zero.
    pub translate: Option<Triple>,
    /// Rotation angles about x, y, z in degrees, applied in that order; default zero.
    pub rotate_degrees: Option<Triple>,
    /// Scale, one number or one per axis; default 1.
    pub scale: Option<Scale>,
}

/// The `motion` key of a shape, mesh or include.
pub(crate) type MotionToml = Option<Spanned<Vec<MotionKeyToml>>>;

/// `checker = { ... }` of a diffuse or partially specular material.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CheckerToml {
    /// Reflectance of cells with even `i + k`.
    pub even: Triple,
    /// Reflectance of cells with odd `i + k`.
    pub odd: Triple,
    /// Cell edge length; default 1.
    pub cell_size: Option<Num>,
    /// Where cell (0, 0) starts; default the origin.
    pub origin: Option<Triple>,
    /// First board axis; default `[1, 0, 0]`.
    pub u_axis: Option<Triple>,
    /// Second board axis; default `[0, 0, 1]`.
    pub v_axis: Option<Triple>,
}

/// `type = "diffuse"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DiffuseToml {
    /// Constant reflectance.
    pub color: Option<Triple>,
    /// Checkerboard reflectance.
    pub checker: Option<Spanned<CheckerToml>>,
    /// Emitted radiance, W/(m²·sr); default none.
    pub emission: Option<Triple>,
}

/// `type = "mirror"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MirrorToml {
    /// Reflectance; default white.
    pub tint: Option<Triple>,
    /// Perceptual roughness in `[0, 1]` (GGX α = roughness²); default 0 (smooth).
    pub roughness: Option<Num>,
    /// Emitted radiance, W/(m²·sr); default none.
    pub emission: Option<Triple>,
}

/// `type = "partial_specular"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PartialSpecularToml {
    /// Constant reflectance.
    pub color: Option<Triple>,
    /// Checkerboard reflectance.
    pub checker: Option<Spanned<CheckerToml>>,
    /// Mirrored fraction in `[0, 1]`.
    pub specularity: Num,
    /// Perceptual roughness in `[0, 1]` (GGX α = roughness²); default 0 (smooth).
    pub roughness: Option<Num>,
    /// Emitted radiance, W/(m²·sr); default none.
    pub emission: Option<Triple>,
}

/// `type = "dielectric"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DielectricToml {
    /// Index of refraction, ≥ 1.
    pub ior: Num,
    /// σa per channel, per scene unit.
    pub absorption: Option<Triple>,
    /// The colour white light takes after `attenuation_distance` inside.
    pub attenuation_color: Option<Triple>,
    /// The distance at which the light has `attenuation_color`.
    pub attenuation_distance: Option<Num>,
    /// Perceptual roughness in `[0, 1]` (GGX α = roughness²); default 0 (smooth).
    pub roughness: Option<Num>,
    /// A thin-walled slab (a pane, a bubble) instead of a solid; default false.
    pub thin: Option<Spanned<bool>>,
    /// Colour of the light a thin wall passes, each channel in `[0, 1]`; default white.
    pub tint: Option<Triple>,
    /// Emitted radiance, W/(m²·sr); default none.
    pub emission: Option<Triple>,
}

/// `type = "point"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PointLightToml {
    /// Where it is.
    pub position: Triple,
    /// Colour; default white.
    pub color: Option<Triple>,
    /// Radiant intensity, W/sr.
    pub intensity: Num,
}

/// `type = "directional"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DirectionalLightToml {
    /// The direction the light travels in.
    pub direction: Triple,
    /// Colour; default white.
    pub color: Option<Triple>,
    /// Irradiance on a perpendicular surface, W/m².
    pub intensity: Num,
}

/// `type = "spot"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SpotLightToml {
    /// Where it is.
    pub position: Triple,
    /// The cone's axis, the way it shines.
    pub direction: Triple,
    /// Colour; default white.
    pub color: Option<Triple>,
    /// Radiant intensity on the axis, W/sr.
    pub intensity: Num,
    /// Full-intensity half-angle, degrees; default 0.
    pub inner_cone: Option<Num>,
    /// Cut-off half-angle, degrees; default 45.
    pub outer_cone: Option<Num>,
}

/// A light `type = "sphere"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SphereLightToml {
    /// Centre.
    pub center: Triple,
    /// Radius, > 0.
    pub radius: Num,
    /// Colour; default white.
    pub color: Option<Triple>,
    /// Emitted radiance, W/(m²·sr).
    pub radiance: Num,
}

/// A light `type = "rect"`: the parallelogram `corner + s·edge_u + t·edge_v`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RectLightToml {
    /// One corner.
    pub corner: Triple,
    /// First edge from `corner`.
    pub edge_u: Triple,
    /// Second edge from `corner`; the light emits toward `edge_u × edge_v`.
    pub edge_v: Triple,
    /// Colour; default white.
    pub color: Option<Triple>,
    /// Emitted radiance, W/(m²·sr).
    pub radiance: Num,
}

/// A light `type = "disk"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DiskLightToml {
    /// Centre.
    pub center: Triple,
    /// The side it emits toward, non-zero.
    pub normal: Triple,
    /// Radius, > 0.
    pub radius: Num,
    /// Colour; default white.
    pub color: Option<Triple>,
    /// Emitted radiance, W/(m²·sr).
    pub radiance: Num,
}

/// `[environment]`: an equirectangular map seen by rays that escape.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct EnvironmentToml {
    /// The image (`.hdr`, `.exr`; PNG or JPEG are read as sRGB), relative to the scene file.
    pub map: Spanned<String>,
    /// Multiplies every texel: a number or `[r, g, b]`, ≥ 0; default 1.
    pub scale: Option<Scale>,
}

/// `type = "sphere"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SphereToml {
    /// Centre.
    pub center: Triple,
    /// Radius, > 0.
    pub radius: Num,
    /// Material name.
    pub material: Spanned<String>,
    /// Keyframed translation over time.
    pub motion: MotionToml,
}

/// `type = "plane"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PlaneToml {
    /// Any point on the plane.
    pub point: Triple,
    /// Front-side normal, non-zero.
    pub normal: Triple,
    /// Material name.
    pub material: Spanned<String>,
    /// Keyframed translation over time.
    pub motion: MotionToml,
}

/// `type = "disk"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DiskToml {
    /// Centre.
    pub center: Triple,
    /// Front-side normal, non-zero.
    pub normal: Triple,
    /// Radius, > 0.
    pub radius: Num,
    /// Material name.
    pub material: Spanned<String>,
    /// Keyframed translation over time.
    pub motion: MotionToml,
}

/// `type = "box"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BoxToml {
    /// Lower corner.
    pub min: Triple,
    /// Upper corner.
    pub max: Triple,
    /// Material name.
    pub material: Spanned<String>,
    /// Keyframed translation over time.
    pub motion: MotionToml,
}

/// `type = "triangle"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TriangleToml {
    /// The corners, counter-clockwise seen from the front.
    pub vertices: Fixed<Triple, 3>,
    /// Material name.
    pub material: Spanned<String>,
}

/// `type = "mesh"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MeshToml {
    /// Name for messages; default `shape N`.
    pub name: Option<String>,
    /// Vertex positions, object space.
    pub positions: Spanned<Vec<Triple>>,
    /// Vertex indices, three per triangle.
    pub triangles: Spanned<Vec<Fixed<Spanned<u32>, 3>>>,
    /// Vertex normals, one per position.
    pub normals: Option<Spanned<Vec<Triple>>>,
    /// Texture coordinates, one per position.
    pub uvs: Option<Spanned<Vec<Fixed<Num, 2>>>>,
    /// Material name.
    pub material: Spanned<String>,
    /// Object → world placement; default identity.
    pub transform: Option<TransformToml>,
    /// Keyframed placement over time, instead of `transform`.
    pub motion: MotionToml,
}

/// `transform = { ... }` of a mesh: `world_from_object = T · Rz · Ry · Rx · S`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TransformToml {
    /// Translation; default zero.
    pub translate: Option<Triple>,
    /// Rotation angles about x, y, z in degrees, applied in that order; default zero.
    pub rotate_degrees: Option<Triple>,
    /// Scale, one number or one per axis; default 1.
    pub scale: Option<Scale>,
}

/// `scale = s` or `scale = [sx, sy, sz]`.
#[derive(Clone, Debug)]
pub(crate) enum Scale {
    /// The same on every axis.
    Uniform(Num),
    /// One per axis.
    PerAxis(Triple),
}

impl<'de> Deserialize<'de> for Scale {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        // Not `#[serde(untagged)]`: that buffers the value and loses its span.
        let spanned = Spanned::<ScaleValue>::deserialize(deserializer)?;
        let span = spanned.span();
        Ok(match spanned.into_inner() {
            ScaleValue::Uniform(value) => Scale::Uniform(Num { value, span }),
            ScaleValue::PerAxis(items) => Scale::PerAxis(Fixed { items, span }),
        })
    }
}

/// The two spellings of a scale, before their span is attached.
enum ScaleValue {
    Uniform(f32),
    PerAxis([Num; 3]),
}

impl<'de> Deserialize<'de> for ScaleValue {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ScaleValue;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or an array of 3 numbers")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<ScaleValue, E> {
                Ok(ScaleValue::Uniform(v as f32))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<ScaleValue, E> {
                Ok(ScaleValue::Uniform(v as f32))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<ScaleValue, E> {
                finite_f32(v).map(ScaleValue::Uniform).map_err(E::custom)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<ScaleValue, A::Error> {
                let de = de::value::SeqAccessDeserializer::new(seq);
                Ok(ScaleValue::PerAxis(Exactly::<Num, 3>::deserialize(de)?.0))
            }
        }
        deserializer.deserialize_any(V)
    }
}

/// `[[include]]`: another scene file placed into this one.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct IncludeToml {
    /// The file, relative to this file's folder (any format Prism reads).
    pub file: Spanned<String>,
    /// Placement of everything in the file; default identity.
    pub transform: Option<TransformToml>,
    /// A material of this file that replaces every material of the included one.
    pub material: Option<Spanned<String>>,
    /// Whether the included file's own lights come along; default true.
    pub lights: Option<bool>,
    /// Keyframed placement over time, instead of `transform`.
    pub motion: MotionToml,
}
