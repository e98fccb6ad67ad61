//! Alpha cut-outs (glTF `MASK`) during traversal: a quad with a checkerboard alpha texture is
//! seen through where its alpha is 0, and casts a checkerboard shadow.

mod common;

use common::*;
use prism_core::*;
use prism_cpu::CpuCore;

/// An 8×8 texture whose alpha is a 2×2 checkerboard (blocks of 4×4 texels, so that bilinear
/// filtering crosses the 0.5 cutoff exactly at the block edges); colour white.
fn checker_alpha() -> Texture {
    let texels = (0..64)
        .map(|i| {
            let (x, y) = (i % 8, i / 8);
            let a = if (x / 4 + y / 4) % 2 == 0 { 1.0 } else { 0.0 };
            [1.0, 1.0, 1.0, a]
        })
        .collect();
    Texture::new(8, 8, texels, Wrap::Clamp, Wrap::Clamp).unwrap()
}

/// The unit-uv quad over `x, z ∈ [−1, 1]` at height `y = 1`, two triangles, material 1.
fn quad() -> (Vec<[f32; 4]>, Vec<CoreTri>) {
    let p = |x: f32, z: f32| [x, 1.0, z, 1.0];
    let uv = |x: f32, z: f32| [(x + 1.0) * 0.5, (z + 1.0) * 0.5];
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    let mut verts = Vec::new();
    let mut tris = Vec::new();
    for [a, b, c] in [[0, 1, 2], [0, 2, 3]] {
        let (v, t): (Vec<_>, Vec<_>) = [a, b, c]
            .iter()
            .map(|&i: &usize| {
                let (x, z) = corners[i];
                (p(x, z), uv(x, z))
            })
            .unzip();
        verts.extend(v);
        tris.push(CoreTri {
            tangents: [[0.0; 4]; 3],
            normals: [[0.0, 1.0, 0.0]; 3],
            uvs: [t[0], t[1], t[2]],
            material: 1,
        });
    }
    (verts, tris)
}

/// The ground plane y = 0 (material 0), the quad above it (material 1: white, masked by the
/// checker when `masked`), a far point light low in −x (its light travels along about
/// (3, −1, 0), so the quad's shadow falls on `x ∈ [2, 4]`), camera `view`.
fn scene(masked: bool, view: View) -> CpuCore {
    let albedo = Albedo::Texture {
        texture: 0,
        factor: Rgb::WHITE,
        uv_transform: UvTransform::IDENTITY,
        alpha: masked.then_some(AlphaMask {
            factor: 1.0,
            cutoff: 0.5,
        }),
    };
    let ground = Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 0,
    };
    let light = Light::Point {
        position: Vec3::new(-3000.0, 1001.0, 0.0),
        intensity: Rgb::splat(4e7),
    };
    let mut core = core_with(
        &[diffuse(Rgb::WHITE), Material::Diffuse { albedo }],
        &[ground],
        &[light],
        Rgb::BLACK,
        view,
    );
    core.set_textures(&[checker_alpha()]).unwrap();
    let (verts, tris) = quad();
    core.set_mesh(0, &verts, &tris).unwrap();
    core.set_instances(&[Instance {
        mesh: 0,
        world_from_object: Mat4::IDENTITY,
    }])
    .unwrap();
    core
}

fn render_kind(core: &mut CpuCore, integrator: IntegratorKind) -> FrameBuffer {
    let mut fb = FrameBuffer::new(40, 40).unwrap();
    let settings = RenderSettings {
        integrator,
        ..RenderSettings::default()
    };
    core.render(&settings, &mut fb, &NoProgress).unwrap();
    fb
}

/// Points in the image's four quadrants, symmetric about the centre, in order: two on each
/// diagonal.
const QUADRANTS: [(u32, u32); 4] = [(9, 9), (30, 30), (30, 9), (9, 30)];

/// A camera 5 above the point `(x, 0, 0)`, looking straight down, seeing `x ± 1, z ± 1`
/// (the vertical field of view at distance 5 to the quad's height is wider: the quad at
/// y = 1 fills more than the frame).
fn looking_down(x: f32) -> View {
    let fov = 2.0 * (1.0f32 / 5.0).atan();
    View::look_at(Vec3::new(x, 5.0, 0.0), Vec3::new(x, 0.0, 0.0), Vec3::Z, fov).unwrap()
}

#[test]
fn the_checkerboard_is_seen_through() {
    let depth = render_kind(&mut scene(true, looking_down(0.0)), IntegratorKind::Depth);
    let d = QUADRANTS.map(|(x, y)| depth.pixel(x, y).r);
    // One diagonal sees the quad (4 below the camera), the other the ground through it (5);
    // the pixels lie off the axis, a little farther.
    let (quad, ground) = if d[0] < d[2] {
        (d[0], d[2])
    } else {
        (d[2], d[0])
    };
    assert!(
        (4.0..4.1).contains(&quad) && (5.0..5.1).contains(&ground),
        "{d:?}"
    );
    assert_eq!(d[0], d[1], "{d:?}");
    assert_eq!(d[2], d[3], "{d:?}");
    // Unmasked, the quad is solid everywhere.
    let solid = render_kind(&mut scene(false, looking_down(0.0)), IntegratorKind::Depth);
    for (x, y) in QUADRANTS {
        assert!((4.0..4.1).contains(&solid.pixel(x, y).r));
    }
}

#[test]
fn the_checkerboard_casts_a_checkerboard_shadow() {
    // Looking at the ground under the shadow, beside the quad.
    let lit = render_kind(&mut scene(true, looking_down(3.0)), IntegratorKind::Whitted);
    let v = QUADRANTS.map(|(x, y)| lit.pixel(x, y).g);
    // One diagonal in shadow (black: no ambient light), the other lit.
    let close = |a: f32, b: f32| (a - b).abs() <= 0.01 * a.max(b);
    assert!(close(v[0], v[1]) && close(v[2], v[3]), "{v:?}");
    assert!(v[0].min(v[2]) == 0.0 && v[0].max(v[2]) > 0.1, "{v:?}");
    // The solid quad shadows all four.
    let solid = render_kind(
        &mut scene(false, looking_down(3.0)),
        IntegratorKind::Whitted,
    );
    for (x, y) in QUADRANTS {
        assert_eq!(solid.pixel(x, y), Rgb::BLACK);
    }
}
