//! The render-core API: the only door between Prism's render system and a render core.
//!
//! The render system owns the scene and knows file formats; a core knows only the plain data
//! of this crate and how to turn it into pixels (the split of Lighthouse 2's
//! `core_api_base.h`). Every `set_*` call of [`RenderCore`] *copies* what it receives: the
//! caller may drop or overwrite its buffers as soon as the call returns.
//!
//! Units follow `docs/design.md`: lengths in scene units, point-light intensity in W/sr,
//! directional irradiance in W/m², radiance in W/(m²·sr), linear Rec. 709 RGB.

pub mod error;
pub mod frame_buffer;
pub mod geometry;
pub mod light;
pub mod material;
pub mod motion;
pub mod render_core;
pub mod settings;
pub mod stats;
pub mod texture;
pub mod view;

pub use error::CoreError;
pub use frame_buffer::FrameBuffer;
pub use geometry::{CoreTri, Instance, Shape, ShapeGeometry};
pub use light::Light;
pub use material::{Albedo, Environment, Material};
pub use motion::{Motion, MotionTarget, TransformKey};
pub use prism_math::{Mat4, Rgb, Vec2, Vec3};
pub use render_core::{NoProgress, RenderCore, RenderProgress};
pub use settings::{GlassShadows, IntegratorKind, PixelFilter, RenderSettings, SampleSequence};
pub use stats::{CoreStats, RayCounts, RayKind};
pub use texture::{
    AlphaMask, DIFFUSE_SPECULARITY, EmissiveTexture, MAX_TEXTURE_SIDE, MIRROR_SPECULARITY,
    MetallicRoughnessMap, NormalMap, Texture, UvTransform, Wrap, specularity,
};
pub use view::View;

/// The largest image side a core accepts, in pixels.
pub const MAX_IMAGE_SIDE: u32 = 16384;
