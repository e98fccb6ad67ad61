//! `prism info FILE`: what a scene file loads to, and what the loader had to say.

use anyhow::Result;
use clap::Args;
use prism_core::{Albedo, Environment, Light, Material};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `prism info`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct InfoArgs {
    /// The scene file (.toml, .gltf, .glb, .obj, .ply).
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,

    /// Which of a glTF file's cameras the scene would use (as `prism render --camera`).
    #[arg(long, value_name = "N")]
    pub camera: Option<usize>,
}

/// Runs `prism info`.
pub fn run(args: &InfoArgs) -> Result<()> {
    let start = Instant::now();
    let options = prism_scene::LoadOptions {
        camera: args.camera,
        ..prism_scene::LoadOptions::default()
    };
    let (scene, report) = prism_scene::load_with(&args.scene, &options)?;
    let load_s = start.elapsed().as_secs_f64();
    println!("{}", args.scene.display());
    println!("  loaded in {load_s:.3} s");
    let unique: usize = scene.meshes.iter().map(|m| m.triangles.len()).sum();
    let instanced: usize = scene
        .instances
        .iter()
        .filter_map(|i| scene.meshes.get(i.mesh as usize))
        .map(|m| m.triangles.len())
        .sum();
    println!(
        "  meshes: {} ({unique} triangles, {} vertices)",
        scene.meshes.len(),
        scene
            .meshes
            .iter()
            .map(|m| m.positions.len())
            .sum::<usize>()
    );
    println!(
        "  instances: {} ({instanced} triangles placed)",
        scene.instances.len()
    );
    println!("  analytic shapes: {}", scene.shapes.len());
    let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
    for m in &scene.materials {
        let kind = match m {
            Material::Diffuse {
                albedo: Albedo::Texture { .. },
            } => "diffuse (textured)",
            Material::Diffuse { .. } => "diffuse",
            Material::Mirror { .. } => "mirror",
            Material::PartialSpecular {
                metallic_roughness: Some(_),
                ..
            } => "partial specular (per-texel metallic-roughness)",
            Material::PartialSpecular { .. } => "partial specular",
            Material::Dielectric { .. } => "dielectric",
            Material::ThinDielectric { .. } => "thin-walled dielectric",
        };
        *kinds.entry(kind).or_default() += 1;
    }
    println!("  materials: {} ({})", scene.materials.len(), join(&kinds));
    let emissive = scene.emission.iter().filter(|e| !e.is_black()).count();
    if emissive > 0 {
        let textured = scene.emissive_textures.iter().flatten().count();
        println!(
            "  emissive materials: {emissive}, {textured} through an emissive texture (lights: \
             area-sampled by cook, point emitters in whitted)"
        );
    }
    let mut lights: BTreeMap<&str, usize> = BTreeMap::new();
    for l in &scene.lights {
        let kind = match l {
            Light::Point { .. } => "point",
            Light::Directional { .. } => "directional",
            Light::Spot { .. } => "spot",
            Light::Sphere { .. } => "sphere",
            Light::Rect { .. } => "rectangle",
            Light::Disk { .. } => "disk",
        };
        *lights.entry(kind).or_default() += 1;
    }
    let default = if report.default_light {
        ", the default light"
    } else {
        ""
    };
    println!(
        "  lights: {} ({}{default})",
        scene.lights.len(),
        join(&lights)
    );
    match scene.environment {
        Environment::Constant(c) => {
            println!("  environment: constant [{}, {}, {}]", c.r, c.g, c.b)
        }
        Environment::Map { texture, scale } => {
            let t = &scene.textures[texture as usize];
            println!(
                "  environment: {}×{} equirectangular map × [{}, {}, {}] (a light for the cook \
                 integrator)",
                t.width(),
                t.height(),
                scale.r,
                scale.g,
                scale.b
            )
        }
    }
    if report.cameras.is_empty() {
        println!("  cameras in the file: none");
    } else {
        println!("  cameras in the file: {}", report.cameras.len());
        for c in &report.cameras {
            println!("    {c}");
        }
    }
    let used = match (report.camera_used, report.camera_generated) {
        (Some(i), _) => format!("camera {i}"),
        (None, true) => "generated, framing the bounds".to_owned(),
        (None, false) => "the file's".to_owned(),
    };
    let cam = scene.camera;
    println!(
        "  camera used: {used}: at {:.3}, vertical fov {:.1}°",
        cam.position(),
        cam.fov_y.to_degrees()
    );
    if cam.aperture_radius > 0.0 {
        println!(
            "  lens: aperture radius {}, focus distance {}",
            cam.aperture_radius, cam.focus_distance
        );
    }
    if cam.shutter_close > cam.shutter_open || !scene.motion.is_empty() {
        let count = |f: fn(&prism_core::MotionTarget) -> bool| {
            scene.motion.iter().filter(|m| f(&m.target)).count()
        };
        println!(
            "  shutter: [{}, {}] s; moving: {} instances, {} shapes{}",
            cam.shutter_open,
            cam.shutter_close,
            count(|t| matches!(t, prism_core::MotionTarget::Instance(_))),
            count(|t| matches!(t, prism_core::MotionTarget::Shape(_))),
            if count(|t| *t == prism_core::MotionTarget::Camera) > 0 {
                ", the camera"
            } else {
                ""
            }
        );
    }
    let texels: u64 = scene
        .textures
        .iter()
        .map(|t| t.width() as u64 * t.height() as u64)
        .sum();
    println!(
        "  textures: {} ({:.1} Mtexels, {:.0} MiB as linear RGBA f32)",
        scene.textures.len(),
        texels as f64 / 1e6,
        texels as f64 * 16.0 / (1024.0 * 1024.0)
    );
    match prism_scene::framing::scene_bounds(&scene) {
        Some(b) => println!(
            "  bounds: {:.3} .. {:.3} (size {:.3})",
            b.min,
            b.max,
            b.max - b.min
        ),
        None => println!("  bounds: none (nothing bounded)"),
    }
    if report.warnings.is_empty() {
        println!("  warnings: none");
    } else {
        println!("  warnings: {}", report.warnings.len());
        for w in &report.warnings {
            println!("    {w}");
        }
    }
    Ok(())
}

fn join(counts: &BTreeMap<&str, usize>) -> String {
    if counts.is_empty() {
        return "none".to_owned();
    }
    counts
        .iter()
        .map(|(k, n)| format!("{n} {k}"))
        .collect::<Vec<_>>()
        .join(", ")
}
