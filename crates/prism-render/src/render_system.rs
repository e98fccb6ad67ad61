//! The render system: a scene, a core, and the pushing of one into the other.

use prism_core::{
    CoreError, CoreStats, CoreTri, FrameBuffer, RenderCore, RenderProgress, RenderSettings,
};
use prism_scene::{Mesh, Scene};

/// Owns a scene and a core. [`RenderSystem::upload`] copies the whole scene into the core;
/// [`RenderSystem::render`] renders into a frame buffer.
pub struct RenderSystem {
    scene: Scene,
    core: Box<dyn RenderCore>,
}

impl RenderSystem {
    /// Pairs `scene` with `core` and uploads the scene.
    pub fn new(scene: Scene, core: Box<dyn RenderCore>) -> Result<Self, CoreError> {
        let mut system = Self { scene, core };
        system.upload()?;
        Ok(system)
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The core's name.
    pub fn core_name(&self) -> &'static str {
        self.core.name()
    }

    /// Copies the whole scene into the core.
    pub fn upload(&mut self) -> Result<(), CoreError> {
        Self::upload_scene(&self.scene, self.core.as_mut())
    }

    /// Copies the whole of `scene` into `core`: what [`RenderSystem::upload`] does, for a
    /// caller that keeps a core of its own (the viewer and `prism explain` hold a CPU core).
    pub fn upload_scene(scene: &Scene, core: &mut dyn RenderCore) -> Result<(), CoreError> {
        core.set_materials(&scene.materials)?;
        core.set_textures(&scene.textures)?;
        core.set_normal_maps(&scene.normal_maps)?;
        for (index, mesh) in scene.meshes.iter().enumerate() {
            let (vertices, triangles) = mesh_to_core(mesh);
            core.set_mesh(index as u32, &vertices, &triangles)?;
        }
        core.set_instances(&scene.instances)?;
        core.set_shapes(&scene.shapes)?;
        core.set_lights(&scene.lights)?;
        core.set_environment(&scene.environment)?;
        core.set_view(&scene.camera)
    }

    /// Renders `settings.spp` more samples into `frame`.
    pub fn render(
        &mut self,
        settings: &RenderSettings,
        frame: &mut FrameBuffer,
        progress: &dyn RenderProgress,
    ) -> Result<CoreStats, CoreError> {
        self.core.render(settings, frame, progress)?;
        Ok(self.core.stats())
    }
}

/// An indexed mesh in the core's layout: three positions per triangle (`w = 1`) and the
/// per-triangle shading data. A mesh without normals gets each triangle's face normal
/// (flat shading); one without uvs gets zeros.
pub fn mesh_to_core(mesh: &Mesh) -> (Vec<[f32; 4]>, Vec<CoreTri>) {
    let mut vertices = Vec::with_capacity(mesh.triangles.len() * 3);
    let mut triangles = Vec::with_capacity(mesh.triangles.len());
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let p = tri.map(|i| mesh.positions[i as usize]);
        vertices.extend(p.iter().map(|v| v.extend(1.0).to_array()));
        let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        let normals = match &mesh.normals {
            Some(n) => tri.map(|i| n[i as usize].to_array()),
            None => [face.to_array(); 3],
        };
        let uvs = match &mesh.uvs {
            Some(uv) => tri.map(|i| uv[i as usize].to_array()),
            None => [[0.0; 2]; 3],
        };
        triangles.push(CoreTri {
            normals,
            uvs,
            material: mesh.materials[t],
        });
    }
    (vertices, triangles)
}
