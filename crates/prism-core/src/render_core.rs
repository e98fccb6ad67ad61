//! The `RenderCore` trait: the whole contract between the render system and a core.

use crate::{
    CoreError, CoreStats, CoreTri, EmissiveTexture, Environment, FrameBuffer, Instance, Light,
    Material, Motion, NormalMap, RenderSettings, Rgb, Shape, Texture, View,
};

/// A render core: it receives plain scene data, keeps its own copy in whatever layout it likes
/// (acceleration structures included), and renders into a [`FrameBuffer`].
///
/// Contract:
/// - every `set_*` copies its input; the caller may free or reuse its buffers on return;
/// - each `set_*` replaces the whole previous set of that kind (meshes are replaced one
///   index at a time);
/// - references between items (a shape's material, an instance's mesh) are checked when
///   `render` is called, since items may arrive in any order; a failure is a [`CoreError`],
///   never a panic;
/// - `render` adds `settings.spp` samples to every pixel of `frame` (clear the frame to
///   restart); given the same data, settings and frame contents, the result is identical bit
///   for bit whatever `settings.threads`.
pub trait RenderCore: Send {
    /// A short name for logs ("cpu").
    fn name(&self) -> &'static str;

    /// Sets mesh `mesh` (replacing it, or appending it when `mesh` equals the number of meshes
    /// held). `vertices` holds three object-space positions per triangle (`w` is ignored);
    /// `triangles` holds their shading data, so `vertices.len() == 3 · triangles.len()`.
    fn set_mesh(
        &mut self,
        mesh: u32,
        vertices: &[[f32; 4]],
        triangles: &[CoreTri],
    ) -> Result<(), CoreError>;

    /// Sets the placements of meshes in the world.
    fn set_instances(&mut self, instances: &[Instance]) -> Result<(), CoreError>;

    /// Sets the analytic shapes (world space).
    fn set_shapes(&mut self, shapes: &[Shape]) -> Result<(), CoreError>;

    /// Sets the materials; geometry refers to them by index.
    fn set_materials(&mut self, materials: &[Material]) -> Result<(), CoreError>;

    /// Sets the textures; [`crate::Albedo::Texture`] refers to them by index. A core that
    /// cannot sample textures refuses a non-empty set (the default).
    fn set_textures(&mut self, textures: &[Texture]) -> Result<(), CoreError> {
        if textures.is_empty() {
            Ok(())
        } else {
            Err(CoreError::InvalidTexture {
                texture: None,
                reason: format!("the {} core does not support textures", self.name()),
            })
        }
    }

    /// Sets the normal map of each material, by material index (`None`, or an index past the
    /// end, for none); empty (the default) when no material has one. A core that cannot
    /// apply normal maps refuses a set with any map in it (the default).
    fn set_normal_maps(&mut self, normal_maps: &[Option<NormalMap>]) -> Result<(), CoreError> {
        if normal_maps.iter().all(Option::is_none) {
            Ok(())
        } else {
            Err(CoreError::InvalidTexture {
                texture: None,
                reason: format!("the {} core does not apply normal maps", self.name()),
            })
        }
    }

    /// Sets the radiance (W/(m²·sr)) each material emits from both sides of its surfaces, by
    /// material index; empty (the default) when nothing emits. An emissive texture
    /// ([`RenderCore::set_emissive_textures`]) multiplies it per hit. Emissive triangles are
    /// lights for integrators that sample areas (`cook`); the `whitted` integrator sees each as
    /// a point emitter at its centroid.
    /// A core that cannot render emission refuses a non-black set (the default).
    fn set_emission(&mut self, emission: &[Rgb]) -> Result<(), CoreError> {
        if emission.iter().all(|e| e.is_black()) {
            Ok(())
        } else {
            Err(CoreError::InvalidSettings(format!(
                "the {} core does not render emissive materials",
                self.name()
            )))
        }
    }

    /// Sets the emissive texture of each material, by material index (`None`, or an index past
    /// the end, for none; empty, the default, when no material has one): a material's emitted
    /// radiance at a hit is its [`RenderCore::set_emission`] value times the texel there. A
    /// core that cannot sample them refuses a set with any texture in it (the default).
    fn set_emissive_textures(
        &mut self,
        emissive_textures: &[Option<EmissiveTexture>],
    ) -> Result<(), CoreError> {
        if emissive_textures.iter().all(Option::is_none) {
            Ok(())
        } else {
            Err(CoreError::InvalidTexture {
                texture: None,
                reason: format!("the {} core does not sample emissive textures", self.name()),
            })
        }
    }

    /// Sets glTF `alphaMode: BLEND` coverage per material, by material index: `Some(α)` makes
    /// the material's surfaces partially covering, with coverage `α × texel alpha` of its
    /// base colour texture (α alone without one); `None`, or an index past the end, is opaque.
    /// A covering fraction `c` shows `c × surface + (1 − c) × what lies behind` and passes
    /// `1 − c` of the light to shadow rays. Empty (the default) when nothing blends. A core
    /// that cannot blend refuses a set with any `Some` (the default).
    fn set_blend(&mut self, blend: &[Option<f32>]) -> Result<(), CoreError> {
        if blend.iter().all(Option::is_none) {
            Ok(())
        } else {
            Err(CoreError::InvalidSettings(format!(
                "the {} core does not blend partially covering materials",
                self.name()
            )))
        }
    }

    /// Sets the motions over the shutter (replacing any previous set); what no motion names
    /// stays still. A core that cannot render motion refuses a non-empty set (the default).
    fn set_motion(&mut self, motion: &[Motion]) -> Result<(), CoreError> {
        if motion.is_empty() {
            Ok(())
        } else {
            Err(CoreError::InvalidSettings(format!(
                "the {} core does not render motion",
                self.name()
            )))
        }
    }

    /// Sets the lights.
    fn set_lights(&mut self, lights: &[Light]) -> Result<(), CoreError>;

    /// Sets what escaping rays see.
    fn set_environment(&mut self, environment: &Environment) -> Result<(), CoreError>;

    /// Sets the camera.
    fn set_view(&mut self, view: &View) -> Result<(), CoreError>;

    /// Renders `settings.spp` more samples per pixel into `frame`, reporting to `progress`.
    fn render(
        &mut self,
        settings: &RenderSettings,
        frame: &mut FrameBuffer,
        progress: &dyn RenderProgress,
    ) -> Result<(), CoreError>;

    /// Statistics of the last `render` call.
    fn stats(&self) -> CoreStats;
}

/// Hears how a render call is going; called from worker threads.
pub trait RenderProgress: Sync {
    /// The call is about to render `work_units` units (tiles × passes).
    fn begin(&self, _work_units: u64) {}
    /// One more unit is done.
    fn advance(&self, _units: u64) {}
    /// The call is done.
    fn finish(&self) {}
}

/// A [`RenderProgress`] that ignores everything.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl RenderProgress for NoProgress {}
