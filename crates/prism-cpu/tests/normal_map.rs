//! Normal maps through the core API: a flat quad whose constant normal map tilts its normal
//! shades like a quad tilted by the same angle, a core refuses a map naming a missing
//! texture, and a map pointing below the surface still shades the lit side.

mod common;

use common::{diffuse, render};
use prism_core::*;
use prism_cpu::CpuCore;

/// A unit quad centred on the origin in the plane through it with unit normal `n`, facing
/// `n`, its `u` along `right` and `v` along `−n × right` (glTF: `v` runs down the image).
fn quad(n: Vec3, right: Vec3) -> (Vec<[f32; 4]>, Vec<CoreTri>) {
    let up = n.cross(right);
    let corner = |a: f32, b: f32| right * a + up * b;
    let p = [
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ];
    let uv = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let mut vertices = Vec::new();
    let mut tris = Vec::new();
    for t in [[0, 1, 2], [0, 2, 3]] {
        vertices.extend(t.map(|i| p[i].extend(1.0).to_array()));
        tris.push(CoreTri {
            tangents: [[0.0; 4]; 3],
            normals: [n.to_array(); 3],
            uvs: t.map(|i| uv[i]),
            material: 0,
        });
    }
    (vertices, tris)
}

fn core(n: Vec3, right: Vec3) -> CpuCore {
    let mut core = CpuCore::new();
    core.set_materials(&[diffuse(Rgb::splat(0.8))]).unwrap();
    let (v, t) = quad(n, right);
    core.set_mesh(0, &v, &t).unwrap();
    core.set_instances(&[Instance {
        mesh: 0,
        world_from_object: Mat4::IDENTITY,
    }])
    .unwrap();
    core.set_lights(&[Light::Directional {
        direction: Vec3::new(-0.7, -0.4, -0.6).normalize(),
        irradiance: Rgb::splat(3.0),
    }])
    .unwrap();
    core.set_environment(&Environment::Constant(Rgb::BLACK))
        .unwrap();
    core.set_view(&View::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 0.4).unwrap())
        .unwrap();
    core
}

/// A 1×1 linear texture encoding the unit normal `n` (tangent space).
fn normal_texture(n: Vec3) -> Texture {
    let c = n * 0.5 + Vec3::splat(0.5);
    Texture::new(1, 1, vec![[c.x, c.y, c.z, 1.0]], Wrap::Repeat, Wrap::Repeat).unwrap()
}

fn map() -> NormalMap {
    NormalMap {
        texture: 0,
        scale: 1.0,
        uv_transform: UvTransform::IDENTITY,
    }
}

fn centre(core: &mut CpuCore) -> Rgb {
    render(core, 5, 5, 1, 2).pixel(2, 2)
}

#[test]
fn a_constant_tilted_normal_map_shades_like_a_tilted_quad() {
    let angle = 0.5f32;
    // Tangent space: x = +u (world +x), y = up the image (world +y), z = the normal.
    for tangent_normal in [
        Vec3::new(angle.sin(), 0.0, angle.cos()),
        Vec3::new(0.0, -angle.sin(), angle.cos()),
    ] {
        let mut flat = core(Vec3::Z, Vec3::X);
        let untouched = centre(&mut flat);
        flat.set_textures(&[normal_texture(tangent_normal)])
            .unwrap();
        flat.set_normal_maps(&[Some(map())]).unwrap();
        let mapped = centre(&mut flat);
        // The same world normal, as geometry (8-bit-free: the texel is a float).
        let tilted_n = tangent_normal;
        let right = Vec3::Y.cross(tilted_n).normalize();
        let mut tilted = core(tilted_n, right);
        let reference = centre(&mut tilted);
        assert!(
            (mapped.g - reference.g).abs() < 1e-3 * reference.g,
            "normal-mapped {mapped:?} vs tilted {reference:?}"
        );
        assert!(
            (mapped.g - untouched.g).abs() > 0.05 * untouched.g,
            "the map changed nothing: {mapped:?} vs {untouched:?}"
        );
    }
}

#[test]
fn a_map_below_the_surface_stays_on_the_lit_side() {
    let mut flat = core(Vec3::Z, Vec3::X);
    flat.set_textures(&[normal_texture(Vec3::new(1.0, 0.0, -0.2).normalize())])
        .unwrap();
    flat.set_normal_maps(&[Some(map())]).unwrap();
    let c = centre(&mut flat);
    assert!(c.is_finite() && c.g >= 0.0, "{c:?}");
}

#[test]
fn a_map_naming_a_missing_texture_is_refused() {
    let mut flat = core(Vec3::Z, Vec3::X);
    flat.set_normal_maps(&[Some(map())]).unwrap();
    let mut fb = FrameBuffer::new(2, 2).unwrap();
    let err = flat
        .render(&RenderSettings::default(), &mut fb, &NoProgress)
        .unwrap_err();
    assert!(
        err.to_string().contains("normal map of material 0"),
        "{err}"
    );
    let bad = NormalMap {
        scale: f32::NAN,
        ..map()
    };
    assert!(flat.set_normal_maps(&[Some(bad)]).is_err());
}
