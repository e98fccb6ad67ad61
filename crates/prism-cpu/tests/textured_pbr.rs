//! Per-texel metallic, roughness and emission: a partially specular quad whose
//! metallic-roughness map is a mirror on one half and diffuse on the other renders each half
//! exactly as the untextured mirror and diffuse materials do, in both integrators; a constant
//! map is exactly the untextured partial specular of its values; an emissive texture shows its
//! texels.

mod common;

use common::*;
use prism_core::*;
use prism_cpu::CpuCore;

/// The unit-uv quad over `x, z ∈ [−1, 1]` at height `y = 1`, two triangles, material 1, its
/// `u = (x + 1)/2`, `v = (z + 1)/2`.
fn quad() -> (Vec<[f32; 4]>, Vec<CoreTri>) {
    let corners = [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    let mut verts = Vec::new();
    let mut tris = Vec::new();
    for idx in [[0usize, 1, 2], [0, 2, 3]] {
        let uvs = idx.map(|i| {
            let (x, z) = corners[i];
            verts.push([x, 1.0, z, 1.0]);
            [(x + 1.0) * 0.5, (z + 1.0) * 0.5]
        });
        tris.push(CoreTri {
            tangents: [[0.0; 4]; 3],
            normals: [[0.0, 1.0, 0.0]; 3],
            uvs,
            material: 1,
        });
    }
    (verts, tris)
}

/// A camera 5 above the origin looking straight down, seeing `x, z ∈ [−0.8, 0.8]` of the quad.
fn looking_down() -> View {
    let fov = 2.0 * (1.0f32 / 5.0).atan();
    View::look_at(Vec3::new(0.0, 5.0, 0.1), Vec3::ZERO, Vec3::Z, fov).unwrap()
}

/// A 4×1 linear texture: its first two texels metallic 1, roughness `r` (a mirror for
/// `r = 0`), the last two metallic 0 (diffuse). Clamped, so `u ≤ 0.375` reads the first texels
/// only and `u ≥ 0.625` the last.
fn split_texture(r: f32) -> Texture {
    let metal = [0.0, r, 1.0, 1.0];
    let dull = [0.0, 1.0, 0.0, 1.0];
    Texture::new(
        4,
        1,
        vec![metal, metal, dull, dull],
        Wrap::Clamp,
        Wrap::Clamp,
    )
    .unwrap()
}

/// The quad's albedo.
fn rho() -> Rgb {
    Rgb::new(0.9, 0.6, 0.3)
}

/// The quad under `material` (index 1) over a grey floor (material 0), lit by a point light,
/// under a blue sky that a mirror shows.
fn scene(material: Material, textures: &[Texture]) -> CpuCore {
    let floor = Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 0,
    };
    let light = Light::Point {
        position: Vec3::new(1.0, 4.0, 2.0),
        intensity: Rgb::splat(30.0),
    };
    let mut core = core_with(
        &[diffuse(Rgb::splat(0.5)), material],
        &[floor],
        &[light],
        Rgb::new(0.2, 0.4, 0.8),
        looking_down(),
    );
    core.set_textures(textures).unwrap();
    let (verts, tris) = quad();
    core.set_mesh(0, &verts, &tris).unwrap();
    core.set_instances(&[Instance {
        mesh: 0,
        world_from_object: Mat4::IDENTITY,
    }])
    .unwrap();
    core
}

fn frame(core: &mut CpuCore, integrator: IntegratorKind, spp: u32) -> FrameBuffer {
    let mut fb = FrameBuffer::new(40, 40).unwrap();
    let settings = RenderSettings {
        integrator,
        spp,
        jitter: false,
        ..RenderSettings::default()
    };
    core.render(&settings, &mut fb, &NoProgress).unwrap();
    fb
}

fn mapped() -> Material {
    Material::PartialSpecular {
        albedo: Albedo::Constant(rho()),
        specularity: 0.5,
        roughness: 0.5,
        metallic_roughness: Some(MetallicRoughnessMap {
            texture: 0,
            metallic: 1.0,
            roughness: 1.0,
            uv_transform: UvTransform::IDENTITY,
        }),
    }
}

/// Columns of `a` that equal the same columns of `b` bit for bit.
fn equal_columns(a: &FrameBuffer, b: &FrameBuffer) -> Vec<u32> {
    (0..a.width())
        .filter(|&x| (0..a.height()).all(|y| a.pixel(x, y) == b.pixel(x, y)))
        .collect()
}

#[test]
fn a_half_mirror_half_diffuse_map_renders_each_half_as_that_material() {
    let textures = [split_texture(0.0)];
    let mirror = Material::Mirror {
        tint: rho(),
        roughness: 0.0,
    };
    for (integrator, spp) in [(IntegratorKind::Whitted, 1), (IntegratorKind::Cook, 2)] {
        let both = frame(&mut scene(mapped(), &textures), integrator, spp);
        let m = frame(&mut scene(mirror, &textures), integrator, spp);
        let d = frame(&mut scene(diffuse(rho()), &textures), integrator, spp);
        let as_mirror = equal_columns(&both, &m);
        let as_diffuse = equal_columns(&both, &d);
        // The quad spans u ∈ [0.1, 0.9] across the image: about a third of the columns on
        // each side read only mirror or only diffuse texels.
        assert!(
            as_mirror.len() >= 12 && as_diffuse.len() >= 12,
            "{integrator:?}: {as_mirror:?} {as_diffuse:?}"
        );
        // The two halves are on opposite sides, and a mirror and a diffuse surface differ.
        assert!(
            as_mirror.iter().all(|x| !as_diffuse.contains(x)),
            "{integrator:?}"
        );
        assert!(
            as_mirror.iter().all(|&x| x < 20) || as_mirror.iter().all(|&x| x >= 20),
            "{integrator:?}: {as_mirror:?}"
        );
        let (y, xm, xd) = (
            20,
            as_mirror[as_mirror.len() / 2],
            as_diffuse[as_diffuse.len() / 2],
        );
        // The mirror shows the tinted sky; the diffuse half is lit by the point light.
        let sky = rho() * Rgb::new(0.2, 0.4, 0.8);
        assert_eq!(both.pixel(xm, y), sky, "{integrator:?}");
        assert_ne!(both.pixel(xd, y), sky, "{integrator:?}");
    }
}

#[test]
fn a_constant_map_is_the_untextured_partial_specular_of_its_values() {
    // Metallic 1, roughness 0.3: s = 0.49, a glossy lobe of roughness 0.3 in `cook`.
    let r = 0.3f32;
    let textures =
        [Texture::new(1, 1, vec![[0.0, r, 1.0, 1.0]], Wrap::Repeat, Wrap::Repeat).unwrap()];
    let plain = Material::PartialSpecular {
        albedo: Albedo::Constant(rho()),
        specularity: specularity(1.0, r),
        roughness: r,
        metallic_roughness: None,
    };
    for (integrator, spp) in [(IntegratorKind::Whitted, 1), (IntegratorKind::Cook, 4)] {
        let a = frame(&mut scene(mapped(), &textures), integrator, spp);
        let b = frame(&mut scene(plain, &textures), integrator, spp);
        assert_eq!(equal_columns(&a, &b).len(), 40, "{integrator:?}");
    }
    // The lobe's roughness is read per hit: a map of roughness 0.3 is not a smooth surface.
    let smooth = Material::PartialSpecular {
        albedo: Albedo::Constant(rho()),
        specularity: specularity(1.0, r),
        roughness: 0.0,
        metallic_roughness: None,
    };
    let a = frame(&mut scene(mapped(), &textures), IntegratorKind::Cook, 4);
    let b = frame(&mut scene(smooth, &textures), IntegratorKind::Cook, 4);
    assert!(equal_columns(&a, &b).len() < 40);
}

/// The quad black, emitting `l` through the 4×1 texture `[a, a, b, b]` (linear, as a loader
/// hands over a decoded sRGB image), with no other light.
fn emissive_scene(l: Rgb, [a, b]: [[f32; 4]; 2]) -> CpuCore {
    let textures = [Texture::new(4, 1, vec![a, a, b, b], Wrap::Clamp, Wrap::Clamp).unwrap()];
    let mut core = scene(diffuse(Rgb::BLACK), &textures);
    core.set_lights(&[]).unwrap();
    core.set_environment(&Environment::Constant(Rgb::BLACK))
        .unwrap();
    core.set_emission(&[Rgb::BLACK, l]).unwrap();
    core.set_emissive_textures(&[
        None,
        Some(EmissiveTexture {
            texture: 0,
            uv_transform: UvTransform::IDENTITY,
        }),
    ])
    .unwrap();
    core
}

#[test]
fn an_emissive_texture_is_seen_per_texel() {
    let l = Rgb::new(2.0, 1.0, 0.5);
    let white = [1.0; 4];
    let black = [0.0, 0.0, 0.0, 1.0];
    for integrator in [IntegratorKind::Whitted, IntegratorKind::Cook] {
        let half = frame(&mut emissive_scene(l, [white, black]), integrator, 1);
        let seen: Vec<Rgb> = (0..40).map(|x| half.pixel(x, 20)).collect();
        // The quad shows `l` where it reads the white texel, black where the black one, and
        // the bilinear ramp between.
        assert!(seen.iter().filter(|c| **c == l).count() >= 10, "{seen:?}");
        assert!(
            seen.iter().filter(|c| c.is_black()).count() >= 10,
            "{seen:?}"
        );
        assert!(seen.iter().all(|c| c.r <= l.r && c.g <= l.g && c.b <= l.b));
        // All black: no emission is seen (and the quad is no light: no emitter is built).
        let dark = frame(&mut emissive_scene(l, [black, black]), integrator, 1);
        assert!(
            (0..40).all(|x| (0..40).all(|y| dark.pixel(x, y).is_black())),
            "{integrator:?}"
        );
    }
}

#[test]
fn emissive_textures_on_shapes_are_refused() {
    let mut core = emissive_scene(Rgb::WHITE, [[1.0; 4]; 2]);
    core.set_shapes(&[sphere(Vec3::ZERO, 1.0, 1)]).unwrap();
    let mut fb = FrameBuffer::new(4, 4).unwrap();
    let e = core
        .render(&RenderSettings::default(), &mut fb, &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(e.contains("emissive textures apply to meshes only"), "{e}");
}
