//! Prism's CPU render core: it implements [`RenderCore`] with its own copy of the scene,
//! exact analytic shapes and watertight triangles, the Whitted integrator, and parallel
//! deterministic tiles.

pub mod accel;
pub mod camera;
pub mod environment;
pub mod filter;
pub mod integrator;
pub mod light;
pub mod microfacet;
pub mod normal_map;
pub mod optics;
pub mod render;
pub mod sampler;
pub mod shape;
pub mod sobol;
pub mod texture;
mod validate;
pub mod world;

use accel::{MeshAccel, SceneAccel};
use prism_core::{
    CoreError, CoreStats, CoreTri, Environment, FrameBuffer, Instance, Light, Material, NormalMap,
    RenderCore, RenderProgress, RenderSettings, Shape, Texture, View,
};
use prism_math::Vec3;
use prism_math::{Mat3, Mat4};
use std::sync::Arc;
use std::time::Instant;
use world::{InstanceShading, TriShading, World};

/// One mesh as received, with its bottom-level BVH (built on arrival) and its shading data.
#[derive(Clone, Debug)]
struct MeshCopy {
    /// The triangles as received, for checking material references.
    triangles: Vec<CoreTri>,
    accel: Arc<MeshAccel>,
    shading: Arc<Vec<TriShading>>,
}

/// The CPU core. Holds copies of everything it is given; assembles its world (and checks
/// the references between items) on the first render after a change.
pub struct CpuCore {
    meshes: Vec<MeshCopy>,
    instances: Vec<Instance>,
    shapes: Vec<Shape>,
    materials: Vec<Material>,
    textures: Vec<Texture>,
    normal_maps: Vec<Option<NormalMap>>,
    lights: Vec<Light>,
    environment: Environment,
    view: Option<View>,
    world: Option<World>,
    pools: Vec<(usize, rayon::ThreadPool)>,
    stats: CoreStats,
}

impl Default for CpuCore {
    fn default() -> Self {
        Self::new()
    }
}

impl CpuCore {
    /// An empty core: no geometry, black environment, no camera yet.
    pub fn new() -> Self {
        Self {
            meshes: Vec::new(),
            instances: Vec::new(),
            shapes: Vec::new(),
            materials: Vec::new(),
            textures: Vec::new(),
            normal_maps: Vec::new(),
            lights: Vec::new(),
            environment: Environment::default(),
            view: None,
            world: None,
            pools: Vec::new(),
            stats: CoreStats::default(),
        }
    }

    /// The world, assembled from the copies when something changed since the last render.
    /// Meshes keep the BVHs built when they arrived; only the top level is rebuilt.
    fn world(&mut self) -> Result<&World, CoreError> {
        if self.world.is_none() {
            validate::references(
                &self
                    .meshes
                    .iter()
                    .map(|m| m.triangles.as_slice())
                    .collect::<Vec<_>>(),
                &self.instances,
                &self.shapes,
                self.materials.len(),
            )?;
            texture::references(&self.materials, &self.environment, &self.textures)?;
            for (m, map) in self.normal_maps.iter().enumerate() {
                if let Some(map) = map
                    && map.texture as usize >= self.textures.len()
                {
                    return Err(CoreError::InvalidTexture {
                        texture: Some(map.texture as usize),
                        reason: format!(
                            "the normal map of material {m} uses it, but only {} textures are set",
                            self.textures.len()
                        ),
                    });
                }
            }
            let placed: Vec<_> = self
                .instances
                .iter()
                .map(|i| {
                    (
                        Arc::clone(&self.meshes[i.mesh as usize].accel),
                        i.world_from_object,
                    )
                })
                .collect();
            let geometry = self.shapes.iter().map(|s| s.geometry).collect();
            let accel = SceneAccel::build(&placed, geometry).map_err(|e| {
                CoreError::InvalidSettings(format!("cannot build the scene's top-level BVH: {e}"))
            })?;
            let instances = self
                .instances
                .iter()
                .map(|i| {
                    let m = i.world_from_object;
                    let identity = m == Mat4::IDENTITY;
                    InstanceShading {
                        mesh: i.mesh,
                        world_from_object: (!identity).then_some(m),
                        normal_from_object: Mat3::from_mat4(m).inverse().transpose(),
                    }
                })
                .collect();
            self.world = Some(World {
                accel,
                instances,
                mesh_shading: self.meshes.iter().map(|m| Arc::clone(&m.shading)).collect(),
                shapes: self.shapes.clone(),
                materials: self.materials.clone(),
                lights: self.lights.clone(),
                environment: self.environment,
                textures: self.textures.clone(),
                normal_maps: self.normal_maps.clone(),
            });
        }
        Ok(self.world.as_ref().expect("assembled above"))
    }

    fn pool(&mut self, threads: usize) -> Result<usize, CoreError> {
        let threads = if threads == 0 {
            rayon::current_num_threads()
        } else {
            threads
        };
        if !self.pools.iter().any(|(n, _)| *n == threads) {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| {
                    CoreError::InvalidSettings(format!("cannot start {threads} threads: {e}"))
                })?;
            self.pools.push((threads, pool));
        }
        Ok(threads)
    }
}

impl RenderCore for CpuCore {
    fn name(&self) -> &'static str {
        "cpu"
    }

    fn set_mesh(
        &mut self,
        mesh: u32,
        vertices: &[[f32; 4]],
        triangles: &[CoreTri],
    ) -> Result<(), CoreError> {
        let count = self.meshes.len() as u32;
        if mesh > count {
            return Err(CoreError::MeshIndexOutOfRange { index: mesh, count });
        }
        validate::mesh(mesh, vertices, triangles)?;
        let positions: Vec<[Vec3; 3]> = vertices
            .chunks_exact(3)
            .map(|v| [v[0], v[1], v[2]].map(|p| Vec3::new(p[0], p[1], p[2])))
            .collect();
        let shading = triangles
            .iter()
            .zip(&positions)
            .map(|(t, p)| world::tri_shading(t, *p))
            .collect();
        let accel = MeshAccel::build(positions).map_err(|e| CoreError::InvalidMesh {
            mesh,
            reason: format!("cannot build its BVH: {e}"),
        })?;
        let copy = MeshCopy {
            triangles: triangles.to_vec(),
            accel: Arc::new(accel),
            shading: Arc::new(shading),
        };
        if mesh == count {
            self.meshes.push(copy);
        } else {
            self.meshes[mesh as usize] = copy;
        }
        self.world = None;
        Ok(())
    }

    fn set_instances(&mut self, instances: &[Instance]) -> Result<(), CoreError> {
        for (i, inst) in instances.iter().enumerate() {
            validate::transform(i, &inst.world_from_object)?;
        }
        self.instances = instances.to_vec();
        self.world = None;
        Ok(())
    }

    fn set_shapes(&mut self, shapes: &[Shape]) -> Result<(), CoreError> {
        for (i, s) in shapes.iter().enumerate() {
            validate::shape(i, s)?;
        }
        self.shapes = shapes.to_vec();
        self.world = None;
        Ok(())
    }

    fn set_materials(&mut self, materials: &[Material]) -> Result<(), CoreError> {
        for (i, m) in materials.iter().enumerate() {
            validate::material(i, m)?;
        }
        self.materials = materials.to_vec();
        self.world = None;
        Ok(())
    }

    fn set_textures(&mut self, textures: &[Texture]) -> Result<(), CoreError> {
        for (i, t) in textures.iter().enumerate() {
            texture::validate(i, t)?;
        }
        self.textures = textures.to_vec();
        self.world = None;
        Ok(())
    }

    fn set_normal_maps(&mut self, normal_maps: &[Option<NormalMap>]) -> Result<(), CoreError> {
        for (m, map) in normal_maps.iter().enumerate() {
            if let Some(map) = map
                && !(map.scale.is_finite() && map.uv_transform.is_finite())
            {
                return Err(CoreError::InvalidTexture {
                    texture: Some(map.texture as usize),
                    reason: format!(
                        "the normal map of material {m} has a non-finite scale or uv transform"
                    ),
                });
            }
        }
        self.normal_maps = normal_maps.to_vec();
        self.world = None;
        Ok(())
    }

    fn set_lights(&mut self, lights: &[Light]) -> Result<(), CoreError> {
        for (i, l) in lights.iter().enumerate() {
            validate::light(i, l)?;
        }
        self.lights = lights.to_vec();
        self.world = None;
        Ok(())
    }

    fn set_environment(&mut self, environment: &Environment) -> Result<(), CoreError> {
        let c = match *environment {
            Environment::Constant(c) => c,
            Environment::Map { scale, .. } => scale,
        };
        if !c.is_finite() || c.r < 0.0 || c.g < 0.0 || c.b < 0.0 {
            return Err(CoreError::InvalidSettings(format!(
                "environment radiance (or map scale) must be finite and ≥ 0, got {c:?}"
            )));
        }
        self.environment = *environment;
        self.world = None;
        Ok(())
    }

    fn set_view(&mut self, view: &View) -> Result<(), CoreError> {
        validate::view(view)?;
        self.view = Some(*view);
        Ok(())
    }

    fn render(
        &mut self,
        settings: &RenderSettings,
        frame: &mut FrameBuffer,
        progress: &dyn RenderProgress,
    ) -> Result<(), CoreError> {
        validate::settings(settings)?;
        let view = self
            .view
            .ok_or_else(|| CoreError::InvalidView("no camera was set".into()))?;
        let start = Instant::now();
        let threads = self.pool(settings.threads)?;
        self.world()?;
        let world = self.world.as_ref().expect("assembled by world()");
        let pool = &self
            .pools
            .iter()
            .find(|(n, _)| *n == threads)
            .expect("made by pool()")
            .1;
        let traced = pool.install(|| render::render_pass(world, &view, settings, frame, progress));
        self.stats = CoreStats {
            rays: traced.rays,
            max_depth_reached: traced.max_depth_reached,
            rays_cut_by_weight: traced.cut_by_weight,
            rays_cut_by_depth: traced.cut_by_depth,
            render_seconds: start.elapsed().as_secs_f64(),
            threads,
        };
        Ok(())
    }

    fn stats(&self) -> CoreStats {
        self.stats
    }
}
