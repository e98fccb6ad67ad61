//! Every model in `shared/scenes/` (glTF, GLB, OBJ, PLY) loads and renders at 64×40, one
//! sample per pixel, to finite pixels. Set `PRISM_LOOK_DIR` to also write a 400×256 PNG of
//! each into that folder, for a person to look at.

use prism_core::{FrameBuffer, NoProgress, RenderSettings};
use prism_cpu::CpuCore;
use prism_render::{RenderSystem, write_image};
use std::path::{Path, PathBuf};

fn scene_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            scene_files(&p, out);
        } else if let Some(ext) = p.extension().and_then(|e| e.to_str())
            && ["gltf", "glb", "obj", "ply"].contains(&ext.to_ascii_lowercase().as_str())
        {
            out.push(p);
        }
    }
}

#[test]
fn every_shared_scene_loads_and_renders() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes");
    let mut files = Vec::new();
    scene_files(&root, &mut files);
    files.sort();
    assert!(files.len() >= 30, "found only {} scene files", files.len());
    let look = std::env::var_os("PRISM_LOOK_DIR").map(PathBuf::from);
    for path in &files {
        let start = std::time::Instant::now();
        let (scene, report) = prism_scene::load(path)
            .unwrap_or_else(|e| panic!("{} does not load: {e}", path.display()));
        let load_s = start.elapsed().as_secs_f64();
        let triangles: usize = scene
            .instances
            .iter()
            .map(|i| scene.meshes[i.mesh as usize].triangles.len())
            .sum();
        let mut system = RenderSystem::new(scene, Box::new(CpuCore::new()))
            .unwrap_or_else(|e| panic!("{}: upload: {e}", path.display()));
        let (w, h) = if look.is_some() { (400, 256) } else { (64, 40) };
        let mut fb = FrameBuffer::new(w, h).unwrap();
        system
            .render(&RenderSettings::default(), &mut fb, &NoProgress)
            .unwrap_or_else(|e| panic!("{}: render: {e}", path.display()));
        let px = fb.to_rgb();
        assert!(px.iter().all(|c| c.is_finite()), "{}", path.display());
        let mean = px.iter().map(|c| c.luminance() as f64).sum::<f64>() / px.len() as f64;
        eprintln!(
            "{}: {triangles} triangles, load {load_s:.2} s, total {:.2} s, mean luminance {mean:.4}, {} warnings",
            path.strip_prefix(&root).unwrap().display(),
            start.elapsed().as_secs_f64(),
            report.warnings.len()
        );
        if let Some(dir) = &look {
            let name = path.file_stem().unwrap().to_string_lossy().into_owned();
            let _ = std::fs::create_dir_all(dir);
            write_image(&dir.join(format!("{name}.png")), w, h, &px, 0.0).expect("png");
        }
    }
}

/// glTF `alphaMode: MASK` cuts holes during traversal: Khronos' AlphaBlendModeTest, seen
/// from its framing camera, is nowhere nearer with its masks than with the same materials
/// made opaque, and farther (the bed or the background seen through the bars' holes) on a
/// good share of the pixels the masked bars cover.
#[test]
fn alpha_blend_mode_test_sees_through_its_masks() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes/AlphaBlendModeTest/glTF/AlphaBlendModeTest.gltf");
    let (scene, _) = prism_scene::load(&path).expect("loads");
    let masked = scene
        .materials
        .iter()
        .filter(|m| {
            matches!(
                m,
                prism_core::Material::Diffuse {
                    albedo: prism_core::Albedo::Texture { alpha: Some(_), .. }
                } | prism_core::Material::PartialSpecular {
                    albedo: prism_core::Albedo::Texture { alpha: Some(_), .. },
                    ..
                }
            )
        })
        .count();
    assert_eq!(masked, 3, "the three MASK materials keep their masks");
    let mut opaque = scene.clone();
    for m in &mut opaque.materials {
        if let prism_core::Material::Diffuse {
            albedo: prism_core::Albedo::Texture { alpha, .. },
        }
        | prism_core::Material::PartialSpecular {
            albedo: prism_core::Albedo::Texture { alpha, .. },
            ..
        } = m
        {
            *alpha = None;
        }
    }
    let depth = |scene| {
        let mut system = RenderSystem::new(scene, Box::new(CpuCore::new())).expect("upload");
        let mut fb = FrameBuffer::new(160, 100).unwrap();
        let settings = RenderSettings {
            integrator: prism_core::IntegratorKind::Depth,
            ..RenderSettings::default()
        };
        system
            .render(&settings, &mut fb, &NoProgress)
            .expect("render");
        fb.to_rgb()
    };
    let (cut, solid) = (depth(scene), depth(opaque));
    // A miss is depth 0: count it as infinitely far.
    let far = |d: f32| if d == 0.0 { f32::INFINITY } else { d };
    let mut farther = 0;
    for (c, s) in cut.iter().zip(&solid) {
        assert!(
            far(c.r) >= far(s.r),
            "a mask brought a hit nearer: {c:?} {s:?}"
        );
        farther += usize::from(far(c.r) > far(s.r) * 1.001);
    }
    eprintln!(
        "AlphaBlendModeTest: {farther} of {} pixels see through the masks",
        cut.len()
    );
    assert!(farther > 200, "only {farther} pixels see through the masks");
}
