//! Prism's CPU render core: it implements [`RenderCore`] with its own copy of the scene,
//! exact analytic shapes and watertight triangles, the Whitted integrator, and parallel
//! deterministic tiles.

pub mod accel;
mod batch_query;
pub mod camera;
pub mod cutout;
pub mod emitters;
pub mod environment;
pub mod filter;
pub mod flat_top;
pub mod integrator;
pub mod light;
pub mod microfacet;
pub mod motion_bounds;
pub mod normal_map;
pub mod optics;
pub mod point_emitters;
pub mod render;
pub mod sampler;
pub mod see_through;
pub mod shape;
pub mod sobol;
#[cfg(test)]
mod test_rng;
pub mod texture;
mod validate;
pub mod world;

use accel::{MeshAccel, MotionParams, SceneAccel};
use emitters::{EmitterTriangle, Emitters};
use prism_core::{
    CoreError, CoreStats, CoreTri, EmissiveTexture, Environment, FrameBuffer, Instance, Light,
    Material, Motion, MotionTarget, NormalMap, RenderCore, RenderProgress, RenderSettings, Rgb,
    Shape, Texture, View,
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
    /// Shared with the world (and the cut-out filters) rather than copied into it: a
    /// model's textures are its largest data.
    textures: Arc<[Texture]>,
    normal_maps: Vec<Option<NormalMap>>,
    lights: Vec<Light>,
    /// Emitted radiance per material (empty: nothing emits).
    emission: Vec<Rgb>,
    /// Emissive texture per material (empty: none has one).
    emissive_textures: Vec<Option<EmissiveTexture>>,
    /// BLEND coverage factor per material (empty: everything is opaque).
    blend: Vec<Option<f32>>,
    environment: Environment,
    view: Option<View>,
    motion: Vec<Motion>,
    world: Option<World>,
    pools: Vec<(usize, rayon::ThreadPool)>,
    /// The render workers' buffers, kept from pass to pass.
    workers: render::WorkerBuffers,
    stats: CoreStats,
    /// Whether the Whitted integrator is traced breadth first where the world allows
    /// ([`CpuCore::set_wavefront`]).
    wavefront: bool,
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
            textures: Arc::from([]),
            normal_maps: Vec::new(),
            lights: Vec::new(),
            emission: Vec::new(),
            emissive_textures: Vec::new(),
            blend: Vec::new(),
            environment: Environment::default(),
            view: None,
            motion: Vec::new(),
            world: None,
            pools: Vec::new(),
            workers: render::WorkerBuffers::default(),
            stats: CoreStats::default(),
            wavefront: true,
        }
    }

    /// Whether the Whitted integrator traces batches of camera rays breadth first
    /// ([`integrator::whitted::Wavefront`]) where the world allows it: on by default. Off,
    /// every pixel takes the recursive trace — the same image and statistics bit for bit;
    /// for the tests that check so, and for measuring one against the other.
    pub fn set_wavefront(&mut self, on: bool) {
        self.wavefront = on;
    }

    /// Whether a render of the current scene under `settings` traces breadth first: the
    /// Whitted integrator, [`CpuCore::set_wavefront`] on, and a world the wavefront takes
    /// ([`integrator::whitted::Whitted::breadth_first`]). Assembles the world if needed.
    pub fn traces_breadth_first(&mut self, settings: &RenderSettings) -> Result<bool, CoreError> {
        let on = self.wavefront;
        let world = self.world()?;
        Ok(on
            && settings.integrator == prism_core::IntegratorKind::Whitted
            && integrator::whitted::Whitted::new(world, settings).breadth_first())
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
            texture::references(
                &self.materials,
                &self.emissive_textures,
                &self.environment,
                &self.textures,
            )?;
            if let Some((i, s)) = self.shapes.iter().enumerate().find(|(_, s)| {
                self.emissive_textures
                    .get(s.material as usize)
                    .is_some_and(Option::is_some)
            }) {
                return Err(CoreError::InvalidMaterial {
                    material: s.material as usize,
                    reason: format!(
                        "shape {i} uses it, but emissive textures apply to meshes only \
                         (analytic shapes are sampled as lights of constant radiance)"
                    ),
                });
            }
            validate::motion_references(&self.motion, self.instances.len(), self.shapes.len())?;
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
            let shutter = self
                .view
                .map_or([0.0, 0.0], |v| [v.shutter_open, v.shutter_close]);
            let mut accel = SceneAccel::build_moving(
                &placed,
                geometry,
                &self.motion,
                shutter,
                MotionParams::default(),
            )
            .map_err(|e| {
                CoreError::InvalidSettings(format!("cannot build the scene's top-level BVH: {e}"))
            })?;
            self.attach_cutouts(&mut accel);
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
            let emissive: Vec<EmitterTriangle> = self.emissive_triangles().collect();
            let emitters = Emitters::build(
                &self.lights,
                &self.emission,
                &self.shapes,
                emissive.iter().copied(),
                &self.environment,
                &self.textures,
            );
            let point_emitters =
                point_emitters::build(emissive.into_iter(), &self.emission, &self.shapes);
            self.world = Some(World {
                accel,
                instances,
                mesh_shading: self.meshes.iter().map(|m| Arc::clone(&m.shading)).collect(),
                shapes: self.shapes.clone(),
                materials: self.materials.clone(),
                lights: self.lights.clone(),
                emitters,
                emission: self.emission.clone(),
                emissive_textures: self.emissive_textures.clone(),
                environment: self.environment,
                textures: Arc::clone(&self.textures),
                camera_motion: self
                    .motion
                    .iter()
                    .find(|m| m.target == MotionTarget::Camera)
                    .cloned(),
                uv_unread: World::uv_unread_of(
                    &self.materials,
                    &self.emissive_textures,
                    &self.normal_maps,
                ),
                normal_maps: self.normal_maps.clone(),
                blend: self.blend.clone(),
                see_through: see_through::any_see_through(&self.materials, &self.blend),
                point_emitters,
                plain_triangles: Vec::new(),
            });
            let world = self.world.as_mut().expect("assembled above");
            world.plain_triangles = world.plain_triangles_of();
        }
        Ok(self.world.as_ref().expect("assembled above"))
    }

    /// The world-space triangles of every instance whose material emits, with their emission
    /// and emissive texture, in primitive-id order (the order [`SceneAccel::build`] numbers
    /// them); nothing when no material emits.
    fn emissive_triangles(&self) -> impl Iterator<Item = EmitterTriangle> + '_ {
        let emits = |m: u32| self.emission.get(m as usize).is_some_and(|e| !e.is_black());
        let any = self.emission.iter().any(|e| !e.is_black());
        let mut first_prim = 0u32;
        self.instances
            .iter()
            .filter(move |_| any)
            .flat_map(move |inst| {
                let mesh = &self.meshes[inst.mesh as usize];
                let start = first_prim;
                first_prim += mesh.shading.len() as u32;
                let m = inst.world_from_object;
                mesh.shading
                    .iter()
                    .zip(&mesh.accel.triangles)
                    .enumerate()
                    .filter(move |(_, (sh, _))| emits(sh.material))
                    .map(move |(i, (sh, v))| {
                        EmitterTriangle::new(
                            start + i as u32,
                            v.map(|p| m.transform_point3(p)),
                            sh.uvs,
                            self.emission[sh.material as usize],
                            self.emissive_textures
                                .get(sh.material as usize)
                                .copied()
                                .flatten(),
                            &self.textures,
                        )
                    })
            })
    }

    /// Gives the instances of meshes with alpha-masked materials their alpha test (the
    /// others stay on the unfiltered kernels).
    fn attach_cutouts(&self, accel: &mut SceneAccel) {
        if !self.materials.iter().any(cutout::has_mask) {
            return;
        }
        let shared = Arc::new(cutout::CutoutMaterials {
            materials: self.materials.clone(),
            textures: Arc::clone(&self.textures),
        });
        let per_mesh: Vec<Option<cutout::Cutout>> = self
            .meshes
            .iter()
            .map(|m| cutout::Cutout::of_mesh(&m.shading, &shared))
            .collect();
        for (i, inst) in self.instances.iter().enumerate() {
            accel.set_cutout(i, per_mesh[inst.mesh as usize].clone());
        }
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
        self.textures = textures.into();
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

    fn set_emission(&mut self, emission: &[Rgb]) -> Result<(), CoreError> {
        if let Some((m, e)) = emission
            .iter()
            .enumerate()
            .find(|(_, e)| !(e.is_finite() && e.to_array().iter().all(|c| *c >= 0.0)))
        {
            return Err(CoreError::InvalidMaterial {
                material: m,
                reason: format!("emitted radiance must be finite and ≥ 0, got {e:?}"),
            });
        }
        self.emission = emission.to_vec();
        self.world = None;
        Ok(())
    }

    fn set_emissive_textures(
        &mut self,
        emissive_textures: &[Option<EmissiveTexture>],
    ) -> Result<(), CoreError> {
        for (m, map) in emissive_textures.iter().enumerate() {
            if let Some(map) = map
                && !map.uv_transform.is_finite()
            {
                return Err(CoreError::InvalidTexture {
                    texture: Some(map.texture as usize),
                    reason: format!(
                        "the emissive texture of material {m} has a non-finite uv transform"
                    ),
                });
            }
        }
        self.emissive_textures = if emissive_textures.iter().all(Option::is_none) {
            Vec::new()
        } else {
            emissive_textures.to_vec()
        };
        self.world = None;
        Ok(())
    }

    fn set_blend(&mut self, blend: &[Option<f32>]) -> Result<(), CoreError> {
        if let Some((m, a)) = blend
            .iter()
            .enumerate()
            .find_map(|(m, a)| a.filter(|a| !(0.0..=1.0).contains(a)).map(|a| (m, a)))
        {
            return Err(CoreError::InvalidMaterial {
                material: m,
                reason: format!("a BLEND coverage factor must be in [0, 1], got {a}"),
            });
        }
        self.blend = if blend.iter().all(Option::is_none) {
            Vec::new()
        } else {
            blend.to_vec()
        };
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

    fn set_motion(&mut self, motion: &[Motion]) -> Result<(), CoreError> {
        validate::motion(motion)?;
        self.motion = motion.to_vec();
        self.world = None;
        Ok(())
    }

    fn set_view(&mut self, view: &View) -> Result<(), CoreError> {
        validate::view(view)?;
        // The motion segments of the top level are cut over the shutter.
        let shutter = |v: &View| (v.shutter_open, v.shutter_close);
        if !self.motion.is_empty() && self.view.as_ref().map(shutter) != Some(shutter(view)) {
            self.world = None;
        }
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
        let traced = pool.install(|| {
            render::render_pass(
                world,
                &view,
                settings,
                self.wavefront,
                frame,
                progress,
                &mut self.workers,
            )
        });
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

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::Albedo;

    fn tri(material: u32) -> CoreTri {
        CoreTri {
            tangents: [[0.0; 4]; 3],
            normals: [[0.0, 0.0, 1.0]; 3],
            uvs: [[0.0; 2]; 3],
            material,
        }
    }

    /// A core with two meshes (a dark triangle; a dark and an emissive one), the second
    /// placed twice, so that the emitters must number primitives as the BVH does.
    fn core(emission: &[Rgb]) -> CpuCore {
        let mut core = CpuCore::new();
        let quad = |z: f32| {
            vec![
                [0.0, 0.0, z, 1.0],
                [1.0, 0.0, z, 1.0],
                [0.0, 1.0, z, 1.0],
                [1.0, 0.0, z, 1.0],
                [1.0, 1.0, z, 1.0],
                [0.0, 1.0, z, 1.0],
            ]
        };
        core.set_mesh(0, &quad(0.0)[..3], &[tri(0)]).unwrap();
        core.set_mesh(1, &quad(0.0), &[tri(0), tri(1)]).unwrap();
        let at = |x: f32| Mat4::from_translation(Vec3::new(x, 0.0, -2.0));
        core.set_instances(&[
            Instance {
                mesh: 0,
                world_from_object: at(-5.0),
            },
            Instance {
                mesh: 1,
                world_from_object: at(0.0),
            },
            Instance {
                mesh: 1,
                world_from_object: at(3.0),
            },
        ])
        .unwrap();
        let diffuse = Material::Diffuse {
            albedo: Albedo::Constant(Rgb::splat(0.5)),
        };
        core.set_materials(&[diffuse, diffuse]).unwrap();
        core.set_emission(emission).unwrap();
        core
    }

    #[test]
    fn emissive_triangles_are_numbered_as_the_bvh_numbers_them() {
        let l = Rgb::new(2.0, 3.0, 4.0);
        let mut core = core(&[Rgb::BLACK, l]);
        let world = core.world().unwrap();
        assert_eq!(world.emission(1), l);
        assert_eq!(world.emission(0), Rgb::BLACK);
        assert_eq!(world.emission(7), Rgb::BLACK);
        assert_eq!(world.emitters.strategy_count(), 1);
        let set = world.emitters.emissive_triangles().unwrap();
        assert_eq!(set.len(), 2, "one per placement of mesh 1");
        // Rays at the upper-right half of each placed quad hit its emissive triangle.
        for x in [0.0, 3.0] {
            let origin = Vec3::new(x + 0.8, 0.8, 0.0);
            let ray = prism_math::Ray::new(origin, Vec3::NEG_Z);
            let hit = world.accel.closest_hit(&ray).unwrap();
            let surf = world.surface(&ray, &hit);
            assert_eq!(world.emission(surf.material), l);
            // Seen head-on from distance 2 a triangle of area ½ picked with probability ½:
            // pdf_ω = ½ · d² / (A · cos θ) = 4.
            let pdf = set.pdf_hit(hit.prim, origin, surf.p);
            assert!((pdf - 4.0).abs() < 1e-4, "{x}: {pdf}");
        }
        // The dark triangle of the same mesh is no light.
        let ray = prism_math::Ray::new(Vec3::new(0.2, 0.2, 0.0), Vec3::NEG_Z);
        let hit = world.accel.closest_hit(&ray).unwrap();
        assert_eq!(set.pdf_hit(hit.prim, ray.origin, ray.at(hit.t)), 0.0);
    }

    #[test]
    fn bad_emission_is_refused_and_black_means_no_emitters() {
        let mut c = CpuCore::new();
        for bad in [Rgb::new(f32::NAN, 0.0, 0.0), Rgb::new(0.0, -1.0, 0.0)] {
            let e = c.set_emission(&[Rgb::WHITE, bad]).unwrap_err().to_string();
            assert!(
                e.contains("material 1") && e.contains("finite and ≥ 0"),
                "{e}"
            );
        }
        let mut core = core(&[Rgb::BLACK, Rgb::BLACK]);
        assert_eq!(core.world().unwrap().emitters.strategy_count(), 0);
    }
}
