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
