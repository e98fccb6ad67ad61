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
        core.set_emission(&scene.emission)?;
        core.set_textures(&scene.textures)?;
        core.set_normal_maps(&scene.normal_maps)?;
        core.set_blend(&scene.blend)?;
        core.set_emissive_textures(&scene.emissive_textures)?;
        for (index, mesh) in scene.meshes.iter().enumerate() {
            let (vertices, triangles) = mesh_to_core(mesh);
            core.set_mesh(index as u32, &vertices, &triangles)?;
        }
        core.set_instances(&scene.instances)?;
        core.set_shapes(&scene.shapes)?;
        core.set_motion(&scene.motion)?;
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
        let tangents = match &mesh.tangents {
            Some(tg) => tri.map(|i| tg[i as usize].to_array()),
            None => [[0.0; 4]; 3],
        };
        triangles.push(CoreTri {
            normals,
            uvs,
            material: mesh.materials[t],
            tangents,
        });
    }
    (vertices, triangles)
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::{Environment, Instance, Light, Material, Rgb, Shape, Vec3, View};

    /// A core that keeps what it is given and renders nothing.
    #[derive(Default)]
    struct Recorder {
        emission: Vec<Rgb>,
    }

    impl RenderCore for Recorder {
        fn name(&self) -> &'static str {
            "recorder"
        }
        fn set_mesh(&mut self, _: u32, _: &[[f32; 4]], _: &[CoreTri]) -> Result<(), CoreError> {
            Ok(())
        }
        fn set_instances(&mut self, _: &[Instance]) -> Result<(), CoreError> {
            Ok(())
        }
        fn set_shapes(&mut self, _: &[Shape]) -> Result<(), CoreError> {
            Ok(())
        }
        fn set_materials(&mut self, _: &[Material]) -> Result<(), CoreError> {
            Ok(())
        }
        fn set_emission(&mut self, emission: &[Rgb]) -> Result<(), CoreError> {
            self.emission = emission.to_vec();
            Ok(())
        }
        fn set_lights(&mut self, _: &[Light]) -> Result<(), CoreError> {
            Ok(())
        }
        fn set_environment(&mut self, _: &Environment) -> Result<(), CoreError> {
            Ok(())
        }
        fn set_view(&mut self, _: &View) -> Result<(), CoreError> {
            Ok(())
        }
        fn render(
            &mut self,
            _: &RenderSettings,
            _: &mut FrameBuffer,
            _: &dyn RenderProgress,
        ) -> Result<(), CoreError> {
            Ok(())
        }
        fn stats(&self) -> CoreStats {
            CoreStats::default()
        }
    }

    #[test]
    fn upload_passes_the_emission_on() {
        let scene = Scene {
            camera: View::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 1.0).unwrap(),
            materials: Vec::new(),
            material_names: Vec::new(),
            meshes: Vec::new(),
            instances: Vec::new(),
            shapes: Vec::new(),
            lights: Vec::new(),
            environment: Environment::default(),
            textures: Vec::new(),
            emission: vec![Rgb::BLACK, Rgb::new(1.0, 2.0, 3.0)],
            motion: Vec::new(),
            normal_maps: Vec::new(),
            blend: Vec::new(),
            emissive_textures: Vec::new(),
        };
        let mut core = Recorder::default();
        RenderSystem::upload_scene(&scene, &mut core).unwrap();
        assert_eq!(core.emission, scene.emission);
    }
}
