//! Small scenes built straight through the core API, for the CPU core's tests.
#![allow(dead_code)]

use prism_core::*;
use prism_cpu::CpuCore;

/// A core holding `shapes` and `materials`, lit by `lights`, seen by `view`, with a constant
/// environment.
pub fn core_with(
    materials: &[Material],
    shapes: &[Shape],
    lights: &[Light],
    environment: Rgb,
    view: View,
) -> CpuCore {
    let mut core = CpuCore::new();
    core.set_materials(materials).unwrap();
    core.set_shapes(shapes).unwrap();
    core.set_lights(lights).unwrap();
    core.set_environment(&Environment::Constant(environment))
        .unwrap();
    core.set_view(&view).unwrap();
    core
}

/// Renders `spp` samples (pixel centres when `spp == 1`) into a new `w × h` frame.
pub fn render(core: &mut CpuCore, w: u32, h: u32, spp: u32, threads: usize) -> FrameBuffer {
    let mut fb = FrameBuffer::new(w, h).unwrap();
    let settings = RenderSettings {
        spp,
        jitter: spp > 1,
        threads,
        ..RenderSettings::default()
    };
    core.render(&settings, &mut fb, &NoProgress).unwrap();
    fb
}

pub fn diffuse(c: Rgb) -> Material {
    Material::Diffuse {
        albedo: Albedo::Constant(c),
    }
}

pub fn sphere(center: Vec3, radius: f32, material: u32) -> Shape {
    Shape {
        geometry: ShapeGeometry::Sphere { center, radius },
        material,
    }
}

/// A unit-ish icosphere mesh (closed, outward-wound) of `subdivisions` levels, three
/// vertices per triangle as the core takes them.
pub fn icosphere(subdivisions: u32, radius: f32, center: Vec3) -> (Vec<[f32; 4]>, Vec<CoreTri>) {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut v: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut cache = std::collections::HashMap::new();
        let mut mid = |a: usize, b: usize, v: &mut Vec<Vec3>| {
            *cache.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a] + v[b]) * 0.5).normalize());
                v.len() - 1
            })
        };
        let mut next = Vec::new();
        for [a, b, c] in f {
            let (ab, bc, ca) = (mid(a, b, &mut v), mid(b, c, &mut v), mid(c, a, &mut v));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    let mut verts = Vec::new();
    let mut tris = Vec::new();
    for [a, b, c] in f {
        let n = [v[a], v[b], v[c]].map(|n| n.to_array());
        for i in [a, b, c] {
            verts.push((center + radius * v[i]).extend(1.0).to_array());
        }
        tris.push(CoreTri {
            tangents: [[0.0; 4]; 3],
            normals: n,
            uvs: [[0.0; 2]; 3],
            material: 0,
        });
    }
    (verts, tris)
}
