//! The core's own copy of the scene, ready for rendering: the acceleration structure over
//! every primitive (hot), the meshes' shading data (cold), materials and lights.

use crate::accel::{Hit, SceneAccel};
use crate::emitters::Emitters;
use crate::point_emitters::PointEmitter;
use crate::shape;
use prism_bvh::F32x4;
use prism_core::{
    Albedo, CoreTri, EmissiveTexture, Environment, Light, Material, MetallicRoughnessMap, Motion,
    NormalMap, Shape, Texture,
};
#[cfg(doc)]
use prism_math::offset_ray_origin;
use prism_math::{Mat3, Mat4, Ray, Rgb, Vec2, Vec3, Vec4};
use std::sync::Arc;

/// Per-triangle shading data in object space.
#[derive(Clone, Copy, Debug)]
pub struct TriShading {
    /// Unit shading normals at the vertices.
    pub normals: [Vec3; 3],
    /// Texture coordinates at the vertices.
    pub uvs: [Vec2; 3],
    /// Material index.
    pub material: u32,
    /// Tangents at the vertices for normal maps (unit `xyz` along increasing `u`, handedness
    /// in `w`): the mesh's own (glTF `TANGENT`) when it gives them, else three copies of the
    /// triangle's [`crate::normal_map::triangle_tangent`] (zero where the uv mapping is
    /// degenerate).
    pub tangents: [Vec4; 3],
    /// The unit geometric normal [`face_normal`] of the triangle's vertices, as a hit on an
    /// instance placed without a transform uses it: the same bits as computed per hit.
    pub unit_normal: Vec3,
    /// The unnormalised geometric normal `(v1 − v0) × (v2 − v0)` in object space, which a hit
    /// on a placed or moving instance takes through the normal matrix: the same bits as
    /// computed per hit, without the vertices kept live for the rare case.
    pub cross: Vec3,
}

/// A triangle whose hits need nothing but its world-space vertices and normals: of a still
/// instance placed without a transform, under a material that reads no surface coordinates
/// and has no normal map ([`World::plain_triangles`]). Its hit's surface is computed from
/// this one record, with the same operations on the same values as the general case
/// (whose vertices and normals are the object-space ones, here the world-space ones), so
/// with the same bits; built once with the world, so that a hit skips the lookups of
/// instance, mesh and shading records and the per-material and per-instance tests.
#[derive(Clone, Copy, Debug)]
pub struct PlainTri {
    /// The vertices (object space = world space).
    pub vertices: [Vec3; 3],
    /// Unit shading normals at the vertices ([`TriShading::normals`]).
    pub normals: [Vec3; 3],
    /// [`TriShading::unit_normal`].
    pub unit_normal: Vec3,
    /// Material index; [`PlainTri::NOT_PLAIN`] for a triangle that is not plain.
    pub material: u32,
}

impl PlainTri {
    /// The material index that marks a triangle as not plain: its hits take the general
    /// case.
    pub const NOT_PLAIN: u32 = u32::MAX;
}

/// The surface at a hit, computed once for the winning primitive (shading phase).
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    /// Hit point, as accurate as the primitive allows.
    pub p: Vec3,
    /// Unit geometric normal of the primitive's front (outward) side.
    pub ng: Vec3,
    /// Unit shading normal, on the same side as `ng`.
    pub ns: Vec3,
    /// Surface coordinates.
    pub uv: Vec2,
    /// Material index.
    pub material: u32,
    /// A bound on the absolute rounding error of `p` per coordinate that the relative offset of
    /// [`offset_ray_origin`] does not cover: zero for geometry given in world space; for a
    /// placed instance, what its transform adds ([`transformed_point_error`]).
    pub p_error: Vec3,
}

impl SurfaceHit {
    /// `−1` for a ray of direction `dir` that arrives from behind the geometric normal
    /// (`dir · ng > 0`), else `1`: the sign that turns the normals to the side the ray came
    /// from (surfaces are two-sided).
    #[inline(always)]
    pub fn facing(&self, dir: Vec3) -> f32 {
        if dir.dot(self.ng) > 0.0 { -1.0 } else { 1.0 }
    }

    /// The origin of a ray leaving the surface to the side of the unit geometric normal `n`
    /// (the side it goes to): [`offset_ray_origin`], pushed on along `n` past the error box of
    /// `p` (by `|n|·p_error`, as pbrt-v4's `OffsetRayOrigin`, §6.8.6) when the point came
    /// through a transform.
    #[inline(always)]
    pub fn origin(&self, n: Vec3) -> Vec3 {
        let origin = offset_origin_lanes(self.p, n);
        if self.p_exact() {
            return origin;
        }
        origin + n.abs().dot(self.p_error) * n
    }

    /// Whether `p_error` is zero, so that [`SurfaceHit::origin`] is [`offset_ray_origin`]
    /// alone.
    #[inline(always)]
    pub fn p_exact(&self) -> bool {
        // `p_error == Vec3::ZERO` (every coordinate ±0) on the bit patterns: one test of
        // their or, where the float comparisons were three compares and six branches.
        let e = self.p_error;
        (e.x.to_bits() | e.y.to_bits() | e.z.to_bits()) & 0x7FFF_FFFF == 0
    }
}

/// [`offset_ray_origin`] with the three axes in SIMD lanes, bit for bit (tested): the scalar
/// form's two branches and saturating float-to-integer conversion per axis were ~90
/// instructions per spawned ray. `n` is a unit normal, so the `256·n` ulps lie well within
/// what [`F32x4::add_ulps`] converts exactly.
#[inline(always)]
fn offset_origin_lanes(p: Vec3, n: Vec3) -> Vec3 {
    let [x, y, z, _] = offset_origin_axes(
        F32x4::new([p.x, p.y, p.z, 0.0]),
        F32x4::new([n.x, n.y, n.z, 0.0]),
    )
    .to_array();
    Vec3::new(x, y, z)
}

/// One coordinate of [`offset_ray_origin`] per lane, each lane on its own: the point's
/// coordinate `p` and the unit normal's `n` (any four, e.g. one ray's three axes, or one axis
/// of four rays), bit for bit (tested through [`offset_origin_lanes`]).
#[inline(always)]
pub(crate) fn offset_origin_axes(p: F32x4, n: F32x4) -> F32x4 {
    // The constants of `offset_ray_origin` (Wächter & Binder, RTG ch. 6, listing 6-1).
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let steps = F32x4::splat(INT_SCALE) * n;
    // `−(s as i32)` is `(−s) as i32`: truncation is symmetric about zero.
    let zero = F32x4::splat(0.0);
    let steps = p.lt(zero).select(-steps, steps);
    let far = p.add_ulps(steps);
    let near = p + F32x4::splat(FLOAT_SCALE) * n;
    p.abs().lt(F32x4::splat(ORIGIN)).select(near, far)
}

/// A bound on the absolute error of `m · p` computed in `f32`, per world coordinate, for a
/// point `p` that is itself a rounded barycentric combination: `γ₁₀ · (|M|·|p| + |t|)` with
/// `γₙ = n·u/(1 − n·u)`, `u = 2⁻²⁴` — γ₃ for the transform's three products and sums (pbrt-v4
/// §6.8.3), the rest for the object-space point (barycentric interpolation, §6.8.5) carried
/// through. The relative offset of [`offset_ray_origin`] assumes an error relative to the
/// *world* coordinate; a translation makes a world coordinate near 0 carry the error of the
/// object coordinate it came from (a Cornell box built around (−278, 274, −280): its walls at
/// world x ≈ 0 shadowed themselves in speckles).
pub fn transformed_point_error(m: &Mat4, p: Vec3) -> Vec3 {
    const U: f32 = f32::EPSILON * 0.5;
    const GAMMA_10: f32 = 10.0 * U / (1.0 - 10.0 * U);
    let a = p.abs();
    let linear = m.x_axis.truncate().abs() * a.x
        + m.y_axis.truncate().abs() * a.y
        + m.z_axis.truncate().abs() * a.z;
    GAMMA_10 * (linear + m.w_axis.truncate().abs())
}

/// How an instance's shading data reaches world space.
#[derive(Clone, Debug)]
pub struct InstanceShading {
    /// The mesh it places.
    pub mesh: u32,
    /// Object → world; `None` for the identity.
    pub world_from_object: Option<Mat4>,
    /// Object → world for normals: the inverse transpose of the linear part.
    pub normal_from_object: Mat3,
}

/// Everything a render reads.
#[derive(Clone, Debug, Default)]
pub struct World {
    /// The ray-query structure over all primitives.
    pub accel: SceneAccel,
    /// Per instance, how to bring its mesh's shading data to world space.
    pub instances: Vec<InstanceShading>,
    /// Object-space shading data of each mesh's triangles, by mesh index.
    pub mesh_shading: Vec<Arc<Vec<TriShading>>>,
    /// The analytic shapes (primitive ids after the triangles).
    pub shapes: Vec<Shape>,
    /// Materials by index.
    pub materials: Vec<Material>,
    /// Lights.
    pub lights: Vec<Light>,
    /// What integrators that sample lights over their extent sample: area lights, emissive
    /// triangles, the environment.
    pub emitters: Emitters,
    /// Emitted radiance per material (empty, or shorter than the material list, where nothing
    /// emits).
    pub emission: Vec<Rgb>,
    /// The emissive texture of each material, by material index (shorter, or empty, where
    /// materials have none): their emission is `emission × texel`.
    pub emissive_textures: Vec<Option<EmissiveTexture>>,
    /// What escaping rays see.
    pub environment: Environment,
    /// Textures by index (shared with the core's copy).
    pub textures: Arc<[Texture]>,
    /// The camera's keyframed `world_from_camera`, when it moves (see
    /// [`crate::camera::Camera::with_motion`]).
    pub camera_motion: Option<Motion>,
    /// The normal map of each material, by material index (shorter when the last have none).
    pub normal_maps: Vec<Option<NormalMap>>,
    /// BLEND coverage factor of each material, by material index (shorter, or empty, where
    /// materials are opaque): [`crate::see_through::coverage`].
    pub blend: Vec<Option<f32>>,
    /// Whether some material lets light straight through (thin-walled dielectric, BLEND
    /// coverage), so that shadow rays need their transmittance, not just an occlusion test.
    pub see_through: bool,
    /// The emissive triangles and shapes as point emitters, for the Whitted integrator.
    pub point_emitters: Vec<PointEmitter>,
    /// Per material, whether nothing reads the surface coordinates of its hits (no image
    /// texture, no normal map: [`World::uv_unread_of`]), so that [`World::surface`] leaves
    /// them zero; materials past its end (all, when it is empty) get them computed.
    pub uv_unread: Vec<bool>,
    /// Per triangle primitive up to the last plain one ([`World::plain_triangles_of`]), its
    /// [`PlainTri`] (marked [`PlainTri::NOT_PLAIN`] where it is not one); empty when none
    /// is, or where it was not built (then every hit takes the general case).
    pub plain_triangles: Vec<PlainTri>,
}

/// The most triangles a world copies into [`World::plain_triangles`]: the copy is 88 bytes
/// per triangle (more than the BVH's ~51), and it pays where shading is a large part of a
/// frame (few triangles, many hits on each: the default scene's floor: `shade` 157.1 → 146.9 M instructions a frame),
/// not in a mesh of millions, where traversal dominates and memory counts. 2²⁰ triangles
/// bound the copy at 92 MB.
pub const PLAIN_TABLE_MAX_TRIANGLES: usize = 1 << 20;

impl World {
    /// The reflectance of `albedo` at the surface `surf` (textures sampled at its uv).
    #[inline(always)]
    pub fn albedo(&self, albedo: &Albedo, surf: &SurfaceHit) -> Rgb {
        crate::texture::albedo(albedo, surf.p, surf.uv, &self.textures)
    }

    /// The specularity and perceptual roughness at the surface `surf` of a partially specular
    /// material with these fields: per texel with a metallic-roughness `map`
    /// ([`crate::texture::specular`]), else the material's own.
    #[inline]
    pub fn specular(
        &self,
        specularity: f32,
        roughness: f32,
        map: &Option<MetallicRoughnessMap>,
        surf: &SurfaceHit,
    ) -> (f32, f32) {
        crate::texture::specular(
            specularity,
            roughness,
            map.as_ref(),
            surf.uv,
            &self.textures,
        )
    }

    /// [`World::uv_unread`] of these materials, emissive textures and normal maps (each by
    /// material index): true for a material that reads no image texture (its albedo, its
    /// metallic-roughness map, its emission) and has no normal map, the only readers of a
    /// hit's surface coordinates.
    pub fn uv_unread_of(
        materials: &[Material],
        emissive_textures: &[Option<EmissiveTexture>],
        normal_maps: &[Option<NormalMap>],
    ) -> Vec<bool> {
        materials
            .iter()
            .enumerate()
            .map(|(m, material)| {
                let textured = matches!(
                    material,
                    Material::Diffuse {
                        albedo: Albedo::Texture { .. }
                    } | Material::PartialSpecular {
                        albedo: Albedo::Texture { .. },
                        ..
                    } | Material::PartialSpecular {
                        metallic_roughness: Some(_),
                        ..
                    }
                );
                let emissive = emissive_textures.get(m).is_some_and(Option::is_some);
                let normal_map = normal_maps.get(m).is_some_and(Option::is_some);
                !(textured || emissive || normal_map)
            })
            .collect()
    }

    /// [`World::plain_triangles`] of this world (of its acceleration structure, instances,
    /// meshes' shading data, normal maps and [`World::uv_unread`]): 88 bytes per triangle
    /// primitive up to the last plain one; none (the general case for every hit) in a world
    /// of more than [`PLAIN_TABLE_MAX_TRIANGLES`] triangles.
    pub fn plain_triangles_of(&self) -> Vec<PlainTri> {
        self.plain_triangles_within(PLAIN_TABLE_MAX_TRIANGLES)
    }

    /// [`World::plain_triangles_of`] with the bound `max_triangles` in place of
    /// [`PLAIN_TABLE_MAX_TRIANGLES`].
    pub fn plain_triangles_within(&self, max_triangles: usize) -> Vec<PlainTri> {
        if self.accel.triangle_count() as usize > max_triangles {
            return Vec::new();
        }
        let not_plain = PlainTri {
            vertices: [Vec3::ZERO; 3],
            normals: [Vec3::ZERO; 3],
            unit_normal: Vec3::ZERO,
            material: PlainTri::NOT_PLAIN,
        };
        let mut table: Vec<PlainTri> = (0..self.accel.triangle_count())
            .map(|prim| {
                let (instance, local) = self.accel.locate_triangle(prim);
                let inst = &self.instances[instance];
                let still = !self.accel.moves() || self.accel.instance_motion(instance).is_none();
                let sh = &self.mesh_shading[inst.mesh as usize][local as usize];
                let normal_map = self
                    .normal_maps
                    .get(sh.material as usize)
                    .is_some_and(Option::is_some);
                if !still
                    || inst.world_from_object.is_some()
                    || normal_map
                    || self.reads_uv(sh.material)
                {
                    return not_plain;
                }
                PlainTri {
                    vertices: self.accel.instance_mesh(instance).triangles[local as usize],
                    normals: sh.normals,
                    unit_normal: sh.unit_normal,
                    material: sh.material,
                }
            })
            .collect();
        let plain = table
            .iter()
            .rposition(|t| t.material != PlainTri::NOT_PLAIN)
            .map_or(0, |last| last + 1);
        table.truncate(plain);
        table.shrink_to_fit();
        table
    }

    /// Whether the hits of material `material` need their surface coordinates (an unknown
    /// index, or a world without [`World::uv_unread`], does).
    #[inline(always)]
    fn reads_uv(&self, material: u32) -> bool {
        self.uv_unread.get(material as usize) != Some(&true)
    }

    /// The emissive texture of material `material`, if it has one.
    #[inline]
    fn emissive_texture(&self, material: u32) -> Option<&EmissiveTexture> {
        self.emissive_textures
            .get(material as usize)
            .and_then(Option::as_ref)
    }

    /// The radiance material `material` emits from both sides of its surfaces, before its
    /// emissive texture (black when it does not emit).
    #[inline]
    pub fn emission(&self, material: u32) -> Rgb {
        self.emission
            .get(material as usize)
            .copied()
            .unwrap_or(Rgb::BLACK)
    }

    /// The radiance the surface `surf` emits from both sides: its material's
    /// [`World::emission`] times its emissive texture's texel at `surf.uv` when it has one.
    #[inline]
    pub fn emitted(&self, surf: &SurfaceHit) -> Rgb {
        let e = self.emission(surf.material);
        match self.emissive_texture(surf.material) {
            Some(map) if !e.is_black() => {
                e * crate::texture::emissive(map, surf.uv, &self.textures)
            }
            _ => e,
        }
    }

    /// Radiance of the environment seen along unit direction `dir` by a ray that escapes.
    #[inline]
    pub fn escaped(&self, dir: Vec3) -> Rgb {
        crate::environment::radiance(&self.environment, &self.textures, dir)
    }

    /// The surface of the hit `hit` of `ray`, with moving geometry where it is at `ray.time`.
    /// Always inlined: called, its 60-byte answer went through memory, written field by field
    /// and read back by the shading code at once.
    #[inline(always)]
    pub fn surface(&self, ray: &Ray, hit: &Hit) -> SurfaceHit {
        match self.exact_surface(ray, hit) {
            Some(surf) => surf,
            None => self.triangle_surface(ray, hit),
        }
    }

    /// [`World::surface`] where its point is known exact (`p_error` zero, so
    /// [`SurfaceHit::p_exact`]): the hits of plain triangles ([`World::plain_triangles`]) and
    /// of shapes; `None` for the other triangles' ([`World::triangle_surface`]). A caller that
    /// shades the two apart lets the compiler drop the tests of `p_error` from the first.
    #[inline(always)]
    pub fn exact_surface(&self, ray: &Ray, hit: &Hit) -> Option<SurfaceHit> {
        if let Some(t) = self.plain_triangles.get(hit.prim as usize)
            && t.material != PlainTri::NOT_PLAIN
        {
            // The general case's functions on the same values: the same bits.
            let b0 = 1.0 - hit.b1 - hit.b2;
            let p = interpolate(b0, hit, t.vertices);
            let ng = t.unit_normal;
            let ns = facing_shading_normal(interpolate(b0, hit, t.normals), ng);
            return Some(SurfaceHit {
                p,
                ng,
                ns,
                uv: Vec2::ZERO,
                material: t.material,
                p_error: Vec3::ZERO,
            });
        }
        if hit.prim < self.accel.triangle_count() {
            return None;
        }
        let index = (hit.prim - self.accel.triangle_count()) as usize;
        let s = &self.shapes[index];
        let with_uv = self.reads_uv(s.material);
        let surf = if self.accel.moves() {
            shape::surface_with(&self.accel.shape_at(index, ray.time), ray, hit.t, with_uv)
        } else {
            shape::surface_with(&s.geometry, ray, hit.t, with_uv)
        };
        Some(SurfaceHit {
            p: surf.p,
            ng: surf.n,
            ns: surf.n,
            uv: surf.uv,
            material: s.material,
            p_error: Vec3::ZERO,
        })
    }

    /// [`World::surface`] of a triangle's hit (`hit.prim` below the triangle count), through
    /// its instance and mesh records: every case, plain triangles included.
    #[inline(always)]
    pub fn triangle_surface(&self, ray: &Ray, hit: &Hit) -> SurfaceHit {
        let (instance, local) = self.accel.locate_triangle(hit.prim);
        let [v0, v1, v2] = self.accel.instance_mesh(instance).triangles[local as usize];
        let inst = &self.instances[instance];
        let sh = &self.mesh_shading[inst.mesh as usize][local as usize];
        let b0 = 1.0 - hit.b1 - hit.b2;
        // Barycentric interpolation is more accurate than origin + t·dir
        // (Wächter & Binder, RTG ch. 6, section 6.2.2).
        let p = interpolate(b0, hit, [v0, v1, v2]);
        let ns = interpolate(b0, hit, sh.normals);
        let uv = if self.reads_uv(sh.material) {
            b0 * sh.uvs[0] + hit.b1 * sh.uvs[1] + hit.b2 * sh.uvs[2]
        } else {
            Vec2::ZERO
        };
        let (p, ng, ns, p_error) = match (
            self.accel
                .moves()
                .then(|| self.accel.instance_motion(instance))
                .flatten(),
            &inst.world_from_object,
        ) {
            // A moving instance is where its keys put it at the ray's instant.
            (Some(motion), _) => {
                let m = motion.at(ray.time).matrix();
                let normal_from_object = Mat3::from_mat4(m).inverse().transpose();
                (
                    m.transform_point3(p),
                    (normal_from_object * sh.cross).normalize_or_zero(),
                    normal_from_object * ns,
                    transformed_point_error(&m, p),
                )
            }
            // World space: the normal computed once per triangle (`face_normal`).
            (None, None) => (p, sh.unit_normal, ns, Vec3::ZERO),
            (None, Some(m)) => (
                m.transform_point3(p),
                (inst.normal_from_object * sh.cross).normalize_or_zero(),
                inst.normal_from_object * ns,
                transformed_point_error(m, p),
            ),
        };
        let ns = facing_shading_normal(ns, ng);
        let ns = match self.normal_maps.get(sh.material as usize) {
            Some(Some(map)) => crate::normal_map::perturb(
                map,
                &self.textures,
                ns,
                ng,
                inst.tangent_to_world(sh.tangent_at(b0, hit.b1, hit.b2)),
                uv,
            ),
            _ => ns,
        };
        SurfaceHit {
            p,
            ng,
            ns,
            uv,
            material: sh.material,
            p_error,
        }
    }
}

/// `b0·a + b1·b + b2·c` of a triangle hit's barycentrics (`b0 = 1 − b1 − b2`) and the
/// three vertex values, in that order: the one interpolation every triangle hit's point and
/// shading normal go through, so that both paths of [`World::surface`] give the same bits.
#[inline(always)]
fn interpolate(b0: f32, hit: &Hit, [a, b, c]: [Vec3; 3]) -> Vec3 {
    b0 * a + hit.b1 * b + hit.b2 * c
}

/// The interpolated shading normal `ns` normalised (`ng` where it has no direction) and
/// turned to the side of the geometric normal `ng`.
#[inline(always)]
fn facing_shading_normal(ns: Vec3, ng: Vec3) -> Vec3 {
    let ns = normalize_or(ns, ng);
    if ns.dot(ng) < 0.0 { -ns } else { ns }
}

/// `v.try_normalize().unwrap_or(fallback)` bit for bit (tested). glam's test of the
/// reciprocal length `r`, `is_finite() && r > 0`, is `0 < r < ∞` (NaN fails both): the bit
/// patterns `1..=0x7F7F_FFFF`, one unsigned comparison, where the float comparisons compiled
/// to a dozen integer operations and a select of both vectors.
#[inline(always)]
fn normalize_or(v: Vec3, fallback: Vec3) -> Vec3 {
    let r = 1.0 / v.length();
    if r.to_bits().wrapping_sub(1) < 0x7F7F_FFFF {
        v * r
    } else {
        fallback
    }
}

/// The unit geometric normal of the triangle `v`, `(v1 − v0) × (v2 − v0)` normalised (zero
/// for a degenerate triangle): the front side is the counter-clockwise one.
#[inline(always)]
pub fn face_normal([v0, v1, v2]: [Vec3; 3]) -> Vec3 {
    (v1 - v0).cross(v2 - v0).normalize_or_zero()
}

/// Object-space shading data of a core triangle with vertices `p` (normals renormalised;
/// zero normals stay zero and fall back to the geometric normal when shading).
pub fn tri_shading(tri: &CoreTri, p: [Vec3; 3]) -> TriShading {
    let uvs = tri.uvs.map(Vec2::from);
    let [v0, v1, v2] = p;
    TriShading {
        unit_normal: face_normal(p),
        cross: (v1 - v0).cross(v2 - v0),
        normals: tri.normals.map(|n| Vec3::from(n).normalize_or_zero()),
        uvs,
        material: tri.material,
        tangents: match tri.tangents.map(Vec4::from) {
            given if given.iter().any(|t| t.truncate() != Vec3::ZERO) => given,
            _ => [crate::normal_map::triangle_tangent(p, uvs); 3],
        },
    }
}

impl TriShading {
    /// The tangent at barycentric coordinates `(b0, b1, b2)`: the vertices' tangents
    /// interpolated (their common value when all three are the same, so that a derived
    /// per-triangle tangent is exact), with the first vertex's handedness. Not normalised:
    /// [`crate::normal_map::perturb`] orthonormalises it against the shading normal.
    #[inline]
    pub fn tangent_at(&self, b0: f32, b1: f32, b2: f32) -> Vec4 {
        let [t0, t1, t2] = self.tangents;
        if t0 == t1 && t1 == t2 {
            return t0;
        }
        let xyz = b0 * t0.truncate() + b1 * t1.truncate() + b2 * t2.truncate();
        xyz.extend(if t0.w < 0.0 { -1.0 } else { 1.0 })
    }
}

impl InstanceShading {
    /// An object-space tangent (`w` = handedness) in world space: the direction through the
    /// linear part of object → world, the handedness flipped by a mirroring transform (whose
    /// normal matrix has a negative determinant), since the bitangent is rebuilt as `N × T`.
    pub fn tangent_to_world(&self, tangent: Vec4) -> Vec4 {
        match &self.world_from_object {
            None => tangent,
            Some(m) => {
                let t = m.transform_vector3(tangent.truncate());
                let w = if self.normal_from_object.determinant() < 0.0 {
                    -tangent.w
                } else {
                    tangent.w
                };
                t.extend(w)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::{ShapeGeometry, UvTransform};
    use prism_math::offset_ray_origin;
    use proptest::prelude::*;

    /// A coordinate near the `1/32` switch of the offset, at ±0, tiny, huge, or anywhere.
    fn coord() -> impl Strategy<Value = f32> {
        prop_oneof![
            Just(0.0f32),
            Just(-0.0f32),
            Just(1.0f32 / 32.0),
            Just(-1.0f32 / 32.0),
            -0.04f32..0.04,
            -1e6f32..1e6,
            -1e-30f32..1e-30,
        ]
    }

    proptest! {
        /// The lane offset is `offset_ray_origin` bit for bit.
        #[test]
        fn lane_offset_is_the_scalar_one(
            px in coord(), py in coord(), pz in coord(),
            nx in -1.0f32..1.0, ny in -1.0f32..1.0, nz in -1.0f32..1.0,
        ) {
            let n = Vec3::new(nx, ny, nz).normalize_or_zero();
            let p = Vec3::new(px, py, pz);
            for n in [n, -n, Vec3::ZERO, Vec3::X, -Vec3::Y] {
                let (want, got) = (offset_ray_origin(p, n), offset_origin_lanes(p, n));
                prop_assert_eq!(got.to_array().map(f32::to_bits), want.to_array().map(f32::to_bits));
            }
        }
    }

    /// A vector component: zero of either sign, tiny (squares underflow), huge (squares
    /// overflow), non-finite, or ordinary.
    fn component() -> impl Strategy<Value = f32> {
        prop_oneof![
            Just(0.0f32),
            Just(-0.0f32),
            Just(f32::INFINITY),
            Just(f32::NEG_INFINITY),
            Just(f32::NAN),
            Just(f32::MIN_POSITIVE),
            -1e-19f32..1e-19,
            -1e-38f32..1e-38,
            -3e19f32..3e19,
            -1e38f32..1e38,
            -2.0f32..2.0,
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4096))]
        /// `normalize_or` is glam's `try_normalize().unwrap_or(..)` bit for bit.
        #[test]
        fn normalize_or_is_try_normalize(
            x in component(), y in component(), z in component(),
        ) {
            let (v, fallback) = (Vec3::new(x, y, z), Vec3::new(0.25, -0.5, 1.0));
            let want = v.try_normalize().unwrap_or(fallback).to_array().map(f32::to_bits);
            prop_assert_eq!(normalize_or(v, fallback).to_array().map(f32::to_bits), want);
        }
    }

    /// Two spheres, the first under a textured material, the second under a constant one.
    #[test]
    fn shape_uv_is_computed_for_textured_materials_only() {
        let sphere = |x: f32, material| Shape {
            geometry: ShapeGeometry::Sphere {
                center: Vec3::new(x, 0.0, 0.0),
                radius: 1.0,
            },
            material,
        };
        let textured = Albedo::Texture {
            texture: 0,
            factor: Rgb::new(1.0, 1.0, 1.0),
            uv_transform: UvTransform::IDENTITY,
            alpha: None,
        };
        let materials = vec![
            Material::Diffuse { albedo: textured },
            Material::Diffuse {
                albedo: Albedo::Constant(Rgb::new(0.5, 0.5, 0.5)),
            },
        ];
        let world = World {
            shapes: vec![sphere(0.0, 0), sphere(5.0, 1)],
            uv_unread: World::uv_unread_of(&materials, &[], &[]),
            materials,
            ..World::default()
        };
        for (index, x) in [(0u32, 0.3f32), (1, 5.3)] {
            let ray = Ray::new(Vec3::new(x, 4.0, 0.2), Vec3::NEG_Y);
            let geometry = &world.shapes[index as usize].geometry;
            let t = shape::intersect(geometry, &ray).unwrap();
            let hit = Hit {
                t,
                prim: index,
                b1: 0.0,
                b2: 0.0,
            };
            let surf = world.surface(&ray, &hit);
            let full = shape::surface(geometry, &ray, t);
            assert_eq!((surf.p, surf.ng), (full.p, full.n));
            let expect = if index == 0 { full.uv } else { Vec2::ZERO };
            assert_ne!(full.uv, Vec2::ZERO);
            assert_eq!(surf.uv, expect, "shape {index}");
        }
    }

    /// Which materials read surface coordinates: image textures (albedo, metallic-roughness
    /// map, emission) and normal maps do, nothing else; and a triangle's hit differs from the
    /// full one (every coordinate computed) by its zero uv alone where they are unread.
    #[test]
    fn triangle_uv_is_computed_where_read_only() {
        let texture = |texture| Albedo::Texture {
            texture,
            factor: Rgb::WHITE,
            uv_transform: UvTransform::IDENTITY,
            alpha: None,
        };
        let plain = Material::Diffuse {
            albedo: Albedo::Constant(Rgb::splat(0.5)),
        };
        let materials = vec![
            plain,
            Material::Diffuse { albedo: texture(0) },
            Material::PartialSpecular {
                albedo: Albedo::Constant(Rgb::WHITE),
                specularity: 0.5,
                roughness: 0.0,
                metallic_roughness: None,
            },
            plain,
            plain,
            Material::Mirror {
                tint: Rgb::WHITE,
                roughness: 0.0,
            },
        ];
        let emissive = [
            None,
            None,
            None,
            Some(EmissiveTexture {
                texture: 0,
                uv_transform: UvTransform::IDENTITY,
            }),
        ];
        let normal_maps = [
            None,
            None,
            None,
            None,
            Some(NormalMap {
                texture: 0,
                scale: 1.0,
                uv_transform: UvTransform::IDENTITY,
            }),
        ];
        let unread = World::uv_unread_of(&materials, &emissive, &normal_maps);
        assert_eq!(unread, [true, false, true, false, false, true]);
        // One triangle with vertex normals and uvs, under a material that reads them or not.
        let p = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, -2.0),
        ];
        let tri = CoreTri {
            normals: [[0.0, 1.0, 0.0], [0.3, 1.0, 0.0], [0.0, 1.0, 0.2]],
            uvs: [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            material: 0,
            tangents: [[0.0; 4]; 3],
        };
        let mesh = Arc::new(crate::accel::MeshAccel::build(vec![p]).unwrap());
        for (material, read) in [(0, false), (1, true)] {
            let tri = CoreTri { material, ..tri };
            let world = |uv_unread: Vec<bool>| World {
                accel: SceneAccel::build(&[(Arc::clone(&mesh), Mat4::IDENTITY)], vec![]).unwrap(),
                instances: vec![InstanceShading {
                    mesh: 0,
                    world_from_object: None,
                    normal_from_object: Mat3::IDENTITY,
                }],
                mesh_shading: vec![Arc::new(vec![tri_shading(&tri, p)])],
                materials: materials.clone(),
                uv_unread,
                ..World::default()
            };
            let (fast, full) = (world(unread.clone()), world(Vec::new()));
            let ray = Ray::new(Vec3::new(0.5, 3.0, -0.25), Vec3::NEG_Y);
            let hit = full
                .accel
                .closest_hit(&ray)
                .expect("the ray hits the triangle");
            let (a, b) = (fast.surface(&ray, &hit), full.surface(&ray, &hit));
            let bits = |s: &SurfaceHit| [s.p, s.ng, s.ns, s.p_error].map(|v| v.to_array());
            assert_eq!(bits(&a), bits(&b));
            assert_ne!(b.uv, Vec2::ZERO);
            assert_eq!(
                a.uv,
                if read { b.uv } else { Vec2::ZERO },
                "material {material}"
            );
        }
    }
    /// A plain triangle's hit (from [`World::plain_triangles`]) is the general case's bit for
    /// bit; only still, untransformed triangles under materials that read no uv and have no
    /// normal map are plain.
    #[test]
    fn plain_triangles_shade_as_the_general_case() {
        let mut next = crate::test_rng::stream(0x2545_F491_4F6C_DD1Du64);
        let textured = Albedo::Texture {
            texture: 0,
            factor: Rgb::WHITE,
            uv_transform: UvTransform::IDENTITY,
            alpha: None,
        };
        let plain = Material::Diffuse {
            albedo: Albedo::Constant(Rgb::splat(0.5)),
        };
        let materials = vec![plain, Material::Diffuse { albedo: textured }, plain];
        let normal_maps = [
            None,
            None,
            Some(NormalMap {
                texture: 0,
                scale: 1.0,
                uv_transform: UvTransform::IDENTITY,
            }),
        ];
        // Triangles side by side along x, with vertex normals bent, zero (the fallback) or
        // turned against the face (the flip), under the three materials in turn.
        let mut positions = Vec::new();
        let mut tris = Vec::new();
        for i in 0..12 {
            let x = 3.0 * i as f32 - 10.0;
            let p = [
                Vec3::new(x, 0.1 * next(), 0.5),
                Vec3::new(x + 2.0, 0.3 * next(), 0.2),
                Vec3::new(x + 0.5 * next(), 0.2, -2.0),
            ];
            let bent = |_| [next() - 0.5, 1.0, next() - 0.5];
            let normals = match i % 4 {
                0 => std::array::from_fn(bent),
                1 => [[0.0; 3]; 3],
                2 => [[0.0, -1.0, 0.0], [0.1, -1.0, 0.0], [0.0, -1.0, 0.3]],
                _ => [[0.0, 1.0, 0.0]; 3],
            };
            positions.push(p);
            tris.push(CoreTri {
                normals,
                uvs: [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
                material: (i % 3) as u32,
                tangents: [[0.0; 4]; 3],
            });
        }
        let shading: Vec<TriShading> = tris
            .iter()
            .zip(&positions)
            .map(|(t, &p)| tri_shading(t, p))
            .collect();
        let mesh = Arc::new(crate::accel::MeshAccel::build(positions).unwrap());
        let moved = Mat4::from_translation(Vec3::new(0.25, 5.0, -0.5));
        let placed = [
            (Arc::clone(&mesh), Mat4::IDENTITY),
            (Arc::clone(&mesh), moved),
        ];
        let mut world = World {
            accel: SceneAccel::build(&placed, vec![]).unwrap(),
            instances: vec![
                InstanceShading {
                    mesh: 0,
                    world_from_object: None,
                    normal_from_object: Mat3::IDENTITY,
                },
                InstanceShading {
                    mesh: 0,
                    world_from_object: Some(moved),
                    normal_from_object: Mat3::IDENTITY,
                },
            ],
            mesh_shading: vec![Arc::new(shading)],
            uv_unread: World::uv_unread_of(&materials, &[], &normal_maps),
            normal_maps: normal_maps.to_vec(),
            materials,
            ..World::default()
        };
        assert!(
            world.plain_triangles_within(23).is_empty(),
            "above the bound"
        );
        assert_eq!(world.plain_triangles_within(24).len(), 10, "at the bound");
        let table = world.plain_triangles_of();
        // Only the first instance's triangles under material 0 (every third) are plain: the
        // table ends with the last of them.
        assert_eq!(table.len(), 10);
        for (prim, t) in table.iter().enumerate() {
            let expect = if prim % 3 == 0 {
                0
            } else {
                PlainTri::NOT_PLAIN
            };
            assert_eq!(t.material, expect, "triangle {prim}");
        }
        let full = world.clone();
        world.plain_triangles = table;
        let (mut hits, mut plain_hits) = (0, 0);
        for i in 0..4000 {
            let (x, z) = (40.0 * next() - 20.0, 3.0 * next() - 2.5);
            // From above both instances, between them, and from below.
            let (y, down) = [(9.0, -1.0), (2.5, -1.0), (-3.0, 1.0)][i % 3];
            let origin = Vec3::new(x, y, z);
            let dir = Vec3::new(next() - 0.5, down, next() - 0.5);
            let ray = Ray::new(origin, dir.normalize());
            let Some(hit) = full.accel.closest_hit(&ray) else {
                continue;
            };
            hits += 1;
            if hit.prim < world.accel.triangle_count() && world.exact_surface(&ray, &hit).is_some()
            {
                plain_hits += 1;
            }
            let (a, b) = (world.surface(&ray, &hit), full.surface(&ray, &hit));
            let bits = |s: &SurfaceHit| {
                (
                    [s.p, s.ng, s.ns, s.p_error].map(|v| v.to_array().map(f32::to_bits)),
                    s.uv.to_array().map(f32::to_bits),
                    s.material,
                )
            };
            assert_eq!(bits(&a), bits(&b), "{ray:?} {hit:?}");
        }
        assert!(
            hits > 500 && plain_hits > 100,
            "{hits} hits, {plain_hits} plain"
        );
    }
}
