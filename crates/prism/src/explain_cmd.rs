//! `prism explain`: the whole Whitted ray tree behind one pixel, as text or JSON, with every
//! term that adds up to the pixel's colour.

use crate::cli::{DEFAULT_HEIGHT, DEFAULT_WIDTH};
use crate::render_cmd::{MAX_DEPTH, MAX_SPP};
use crate::scene_input;
use anyhow::{Context, Result, bail};
use clap::Args;
use prism_core::{Light, MAX_IMAGE_SIDE, Material, RenderSettings, Rgb, ShapeGeometry, Vec3};
use prism_cpu::CpuCore;
use prism_cpu::integrator::explain::{
    Explanation, LightContribution, Outcome, RayNode, Surface, TermSource,
};
use prism_cpu::integrator::recorder::Cut;
use prism_render::{RenderSystem, Scene};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;

/// Arguments of `prism explain`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct ExplainArgs {
    /// Scene file (Prism's TOML format). Without it, the built-in default scene.
    #[arg(value_name = "SCENE")]
    pub scene: Option<PathBuf>,

    /// The pixel to explain, `X,Y` (column, row; 0,0 is the top-left corner).
    #[arg(long, value_name = "X,Y", value_parser = parse_pixel)]
    pub pixel: (u32, u32),

    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,

    /// Image width in pixels (as `prism render --width`).
    #[arg(long, value_name = "PIXELS", default_value_t = DEFAULT_WIDTH)]
    pub width: u32,

    /// Image height in pixels (as `prism render --height`).
    #[arg(long, value_name = "PIXELS", default_value_t = DEFAULT_HEIGHT)]
    pub height: u32,

    /// Longest chain of reflection/refraction rays after the camera ray (as `prism render`).
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub max_depth: u32,

    /// Samples per pixel of the render being explained: with more than 1 the camera rays are
    /// jittered, as `prism render --spp` does.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub spp: u32,

    /// Which of those samples to explain, 0 to SPP − 1.
    #[arg(long, value_name = "I", default_value_t = 0)]
    pub sample: u32,

    /// Seed of the random numbers (pixel jitter), as `prism render --seed`.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,

    /// What shadow rays do at solid glass, as for `prism render`: `block` or `transmit`.
    #[arg(long, value_name = "RULE", default_value = "block",
          value_parser = crate::cli::parse_glass_shadows)]
    pub glass_shadows: prism_core::GlassShadows,
}

/// `X,Y` → `(X, Y)`.
fn parse_pixel(s: &str) -> Result<(u32, u32), String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("`{s}` is not X,Y (two whole numbers, e.g. 400,256)"))?;
    let n = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("`{v}` in `{s}` is not a whole number ≥ 0"))
    };
    Ok((n(x)?, n(y)?))
}

/// Runs `prism explain`.
pub fn run(args: &ExplainArgs) -> Result<()> {
    for (name, side) in [("--width", args.width), ("--height", args.height)] {
        if side == 0 || side > MAX_IMAGE_SIDE {
            bail!("{name} {side} is outside 1..={MAX_IMAGE_SIDE} pixels");
        }
    }
    let (x, y) = args.pixel;
    if x >= args.width || y >= args.height {
        bail!(
            "--pixel {x},{y} is outside the {}×{} image (columns 0..{}, rows 0..{})",
            args.width,
            args.height,
            args.width - 1,
            args.height - 1
        );
    }
    if args.max_depth > MAX_DEPTH {
        bail!("--max-depth {} is outside 0..={MAX_DEPTH}", args.max_depth);
    }
    if args.spp == 0 || args.spp > MAX_SPP {
        bail!("--spp {} is outside 1..={MAX_SPP}", args.spp);
    }
    if args.sample >= args.spp {
        bail!(
            "--sample {} is outside 0..{} (the samples of --spp {})",
            args.sample,
            args.spp,
            args.spp
        );
    }
    let input = scene_input::load(args.scene.as_deref())?;
    for warning in &input.report.warnings {
        eprintln!("warning: {warning}");
    }
    let settings = RenderSettings {
        spp: args.spp,
        jitter: args.spp > 1,
        max_depth: args.max_depth,
        seed: args.seed,
        glass_shadows: args.glass_shadows,
        ..RenderSettings::default()
    };
    let explanation = explain(
        &input.scene,
        &settings,
        args.width,
        args.height,
        x,
        y,
        args.sample,
    )
    .with_context(|| format!("{}: cannot explain pixel {x},{y}", input.name))?;
    let text = if args.json {
        let mut v = to_json(&explanation, &input.scene);
        v["scene"] = json!(input.name);
        v["width"] = json!(args.width);
        v["height"] = json!(args.height);
        v["spp"] = json!(args.spp);
        v["max_depth"] = json!(args.max_depth);
        serde_json::to_string_pretty(&v).context("cannot serialise the explanation")?
    } else {
        to_text(
            &explanation,
            &input.scene,
            &input.name,
            args.width,
            args.height,
        )
    };
    let _ = writeln!(std::io::stdout().lock(), "{text}");
    Ok(())
}

/// The explanation of sample `sample` of pixel `(x, y)` of `scene` rendered `width × height`
/// with `settings` on the CPU core.
pub fn explain(
    scene: &Scene,
    settings: &RenderSettings,
    width: u32,
    height: u32,
    x: u32,
    y: u32,
    sample: u32,
) -> Result<Explanation> {
    let mut core = CpuCore::new();
    RenderSystem::upload_scene(scene, &mut core).context("the render core refused the scene")?;
    Ok(core.explain_pixel(settings, width, height, x, y, sample as u64)?)
}

fn v3(v: Vec3) -> Value {
    json!([v.x, v.y, v.z])
}

fn rgb(c: Rgb) -> Value {
    json!([c.r, c.g, c.b])
}

fn cut_name(c: Cut) -> &'static str {
    match c {
        Cut::Depth => "depth limit",
        Cut::Weight => "weight below threshold",
    }
}

fn material_kind(m: &Material) -> &'static str {
    match m {
        Material::Diffuse { .. } => "diffuse",
        Material::Mirror { .. } => "mirror",
        Material::PartialSpecular { .. } => "partial-specular",
        Material::Dielectric { .. } => "dielectric",
        Material::ThinDielectric { .. } => "thin-walled dielectric",
    }
}

fn shape_kind(g: &ShapeGeometry) -> &'static str {
    match g {
        ShapeGeometry::Sphere { .. } => "sphere",
        ShapeGeometry::Plane { .. } => "plane",
        ShapeGeometry::Disk { .. } => "disk",
        ShapeGeometry::Box { .. } => "box",
    }
}

/// A short description of the surface: `shape 1 (sphere)`, `triangle 3 of mesh "floor"`.
fn surface_name(s: &Surface, scene: &Scene) -> String {
    match *s {
        Surface::Shape { index, geometry } => format!("shape {index} ({})", shape_kind(&geometry)),
        Surface::Triangle {
            instance, triangle, ..
        } => {
            let mesh = scene
                .instances
                .get(instance)
                .and_then(|i| scene.meshes.get(i.mesh as usize))
                .map_or(String::from("?"), |m| m.name.clone());
            format!("triangle {triangle} of mesh \"{mesh}\" (instance {instance})")
        }
    }
}

fn material_name(index: u32, scene: &Scene) -> String {
    scene
        .material_names
        .get(index as usize)
        .cloned()
        .unwrap_or_else(|| format!("#{index}"))
}

fn light_name(index: usize, scene: &Scene) -> String {
    match scene.lights.get(index) {
        Some(Light::Point { position, .. }) => {
            format!("light {index} (point at {})", fv(*position))
        }
        Some(Light::Spot { position, .. }) => format!("light {index} (spot at {})", fv(*position)),
        Some(Light::Directional { direction, .. }) => {
            format!("light {index} (directional toward {})", fv(*direction))
        }
        Some(Light::Sphere { center, radius, .. }) => format!(
            "light {index} (sphere of radius {radius} at {}, as a point)",
            fv(*center)
        ),
        Some(Light::Rect { corner, .. }) => format!(
            "light {index} (rectangle at corner {}, as a point at its centre)",
            fv(*corner)
        ),
        Some(Light::Disk { center, radius, .. }) => format!(
            "light {index} (disk of radius {radius} at {}, as a point)",
            fv(*center)
        ),
        None => format!("light {index}"),
    }
}

/// The explanation as a JSON object (full `f32` precision: the numbers add up exactly).
pub fn to_json(e: &Explanation, scene: &Scene) -> Value {
    json!({
        "pixel": [e.x, e.y],
        "sample": e.sample,
        "radiance": rgb(e.radiance),
        "rays": e.stats.rays,
        "max_depth_reached": e.stats.max_depth_reached,
        "tree": node_json(&e.root, scene),
    })
}

fn node_json(n: &RayNode, scene: &Scene) -> Value {
    let mut v = json!({
        "kind": n.kind.name(),
        "depth": n.depth,
        "origin": v3(n.origin),
        "direction": v3(n.dir),
        "weight": rgb(n.weight),
        "radiance": rgb(n.radiance),
    });
    if let Some(m) = n.medium {
        v["inside_sigma_a"] = rgb(m);
    }
    match &n.outcome {
        Outcome::Miss { environment } => {
            v["miss"] = json!({ "environment": rgb(*environment) });
        }
        Outcome::Hit(h) => {
            let mut hit = json!({
                "t": h.t,
                "surface": surface_name(&h.surface, scene),
                "point": v3(h.point),
                "geometric_normal": v3(h.ng),
                "shading_normal": v3(h.ns),
                "material": material_name(h.material_index, scene),
                "material_kind": material_kind(&h.material),
                "transmittance": rgb(h.transmittance),
                "formula": "radiance = transmittance × Σ factor × term",
            });
            if let Some(b) = &h.beer {
                hit["beer"] = json!({
                    "sigma_a": rgb(b.sigma_a),
                    "distance_inside": b.distance,
                    "transmittance": rgb(b.transmittance),
                });
            }
            if let Some(d) = &h.dielectric {
                hit["dielectric"] = json!({
                    "entering": d.entering,
                    "ior": d.ior,
                    "eta": d.eta,
                    "cos_i": d.cos_i,
                    "fr": d.fr,
                    "ft": d.ft,
                    "total_internal_reflection": d.fr >= 1.0,
                });
            }
            let terms: Vec<Value> = h
                .terms
                .iter()
                .map(|t| {
                    let mut tv = json!({
                        "factor": t.factor.map(rgb),
                        "added": t.factor.is_some(),
                    });
                    match &t.source {
                        TermSource::Ray(child) => tv["ray"] = node_json(child, scene),
                        TermSource::Cut {
                            kind,
                            reason,
                            weight,
                        } => {
                            tv["cut"] = json!({
                                "kind": kind.name(),
                                "reason": cut_name(*reason),
                                "weight": rgb(*weight),
                            });
                        }
                        TermSource::Direct(d) => tv["direct"] = direct_json(d, scene),
                    }
                    tv
                })
                .collect();
            hit["terms"] = json!(terms);
            if let Some(e) = h.emitted {
                hit["emitted"] = rgb(e);
            }
            if let Some(c) = h.coverage {
                hit["coverage"] = json!(c);
                hit["behind"] = match h.behind.as_ref().map(|t| &t.source) {
                    Some(TermSource::Ray(child)) => node_json(child, scene),
                    _ => Value::Null,
                };
            }
            v["hit"] = hit;
        }
    }
    v
}

fn direct_json(d: &prism_cpu::integrator::explain::DirectLight, scene: &Scene) -> Value {
    let lights: Vec<Value> = d
        .lights
        .iter()
        .map(|l| match *l {
            LightContribution::Unreached { light } => json!({
                "light": light, "name": light_name(light, scene), "status": "unreached",
            }),
            LightContribution::Behind { light, cos } => json!({
                "light": light, "name": light_name(light, scene), "status": "behind", "n_dot_l": cos,
            }),
            LightContribution::Shadow {
                light,
                origin,
                dir,
                t_max,
                distance,
                irradiance,
                cos,
                blocked,
            } => json!({
                "light": light,
                "name": light_name(light, scene),
                "status": if blocked { "blocked" } else { "lit" },
                "shadow_ray": {
                    "kind": "shadow",
                    "origin": v3(origin),
                    "direction": v3(dir),
                    "t_max": if t_max.is_finite() { json!(t_max) } else { json!(null) },
                },
                "blocked": blocked,
                "distance": if distance.is_finite() { json!(distance) } else { json!(null) },
                "irradiance": rgb(irradiance),
                "n_dot_l": cos,
                "term": rgb(irradiance * cos),
            }),
        })
        .collect();
    json!({
        "rho": rgb(d.rho),
        "formula": "rho / pi × Σ (unblocked) n_dot_l × irradiance",
        "lights": lights,
        "radiance": rgb(d.radiance),
    })
}

fn fv(v: Vec3) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}

fn fc(c: Rgb) -> String {
    format!("({:.6}, {:.6}, {:.6})", c.r, c.g, c.b)
}

/// A factor that is the same in all channels prints as one number.
fn ff(c: Rgb) -> String {
    if c.r == c.g && c.g == c.b {
        format!("{:.6}", c.r)
    } else {
        fc(c)
    }
}

/// The explanation as indented text.
pub fn to_text(e: &Explanation, scene: &Scene, name: &str, width: u32, height: u32) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "pixel ({}, {}) of {name} at {width}×{height}, sample {}",
        e.x, e.y, e.sample
    );
    let _ = writeln!(
        s,
        "pixel radiance {} (linear RGB): the root of the tree below, which adds up to it exactly",
        fc(e.radiance)
    );
    let r = e.stats.rays;
    let _ = writeln!(
        s,
        "rays: {} primary, {} shadow, {} reflection, {} refraction; deepest level {}",
        r.primary, r.shadow, r.reflection, r.refraction, e.stats.max_depth_reached
    );
    let _ = writeln!(s);
    node_text(&mut s, &e.root, scene, "");
    s.trim_end().to_string()
}

fn node_text(s: &mut String, n: &RayNode, scene: &Scene, ind: &str) {
    let _ = writeln!(
        s,
        "{ind}{} ray, depth {}: origin {} direction {} weight {}",
        n.kind.name(),
        n.depth,
        fv(n.origin),
        fv(n.dir),
        ff(n.weight)
    );
    let ind2 = format!("{ind}  ");
    match &n.outcome {
        Outcome::Miss { environment } => {
            let _ = writeln!(s, "{ind2}miss: environment radiance {}", fc(*environment));
        }
        Outcome::Hit(h) => {
            let _ = writeln!(
                s,
                "{ind2}hit {} at t = {:.6}, point {}",
                surface_name(&h.surface, scene),
                h.t,
                fv(h.point)
            );
            let _ = writeln!(
                s,
                "{ind2}material \"{}\" ({}), geometric normal {}, shading normal {}",
                material_name(h.material_index, scene),
                material_kind(&h.material),
                fv(h.ng),
                fv(h.ns)
            );
            if let Some(b) = &h.beer {
                let _ = writeln!(
                    s,
                    "{ind2}Beer: inside σa {} over distance {:.6}: transmittance exp(−σa·d) = {}",
                    fc(b.sigma_a),
                    b.distance,
                    fc(b.transmittance)
                );
            }
            if let Some(d) = &h.dielectric {
                let _ = writeln!(
                    s,
                    "{ind2}{}, IOR {}, η = {:.6}, cos θi = {:.6}: Fr = {:.6}, Ft = 1 − Fr = {:.6}{}",
                    if d.entering { "entering" } else { "leaving" },
                    d.ior,
                    d.eta,
                    d.cos_i,
                    d.fr,
                    d.ft,
                    if d.fr >= 1.0 {
                        " (total internal reflection)"
                    } else {
                        ""
                    }
                );
            }
            let sum: Vec<String> = h
                .terms
                .iter()
                .filter_map(|t| {
                    let f = t.factor?;
                    let what = match &t.source {
                        TermSource::Ray(c) => format!("L_{}", c.kind.name()),
                        TermSource::Cut { kind, .. } => format!("L_{} (cut: 0)", kind.name()),
                        TermSource::Direct(_) => "L_direct".to_string(),
                    };
                    Some(format!("{} × {what}", ff(f)))
                })
                .collect();
            let t = if h.transmittance == Rgb::WHITE {
                String::new()
            } else {
                format!("{} × ", fc(h.transmittance))
            };
            let mut sum = if sum.is_empty() {
                "0".to_string()
            } else {
                sum.join(" + ")
            };
            if let Some(e) = h.emitted {
                sum = format!("L_emitted {} + {sum}", fc(e));
            }
            if let Some(c) = h.coverage {
                sum = format!(
                    "{c:.6} × ({sum}) + {:.6} × L_behind (BLEND coverage {c:.6})",
                    1.0 - c
                );
            }
            let _ = writeln!(s, "{ind2}L = {t}({sum}) = {}", fc(n.radiance));
            for term in h.terms.iter().chain(&h.behind) {
                match &term.source {
                    TermSource::Ray(child) => node_text(s, child, scene, &format!("{ind2}│ ")),
                    TermSource::Cut {
                        kind,
                        reason,
                        weight,
                    } => {
                        let _ = writeln!(
                            s,
                            "{ind2}│ {} ray not traced: {} (weight {}){}",
                            kind.name(),
                            cut_name(*reason),
                            ff(*weight),
                            if term.factor.is_none() {
                                ", nothing added"
                            } else {
                                ", contributes 0"
                            }
                        );
                    }
                    TermSource::Direct(d) => {
                        let _ = writeln!(
                            s,
                            "{ind2}│ L_direct = ρ/π × Σ N·L × I/d² with ρ = {}",
                            fc(d.rho)
                        );
                        for l in &d.lights {
                            let who = light_name(l.light(), scene);
                            let line = match *l {
                                LightContribution::Unreached { .. } => {
                                    "does not reach this point".to_string()
                                }
                                LightContribution::Behind { cos, .. } => {
                                    format!("behind the surface (N·L = {cos:.6}), no shadow ray")
                                }
                                LightContribution::Shadow {
                                    origin,
                                    dir,
                                    distance,
                                    irradiance,
                                    cos,
                                    blocked,
                                    ..
                                } => format!(
                                    "shadow ray origin {} direction {}, distance {:.6}: {}; N·L = {:.6}, I/d² = {}, N·L·I/d² = {}",
                                    fv(origin),
                                    fv(dir),
                                    distance,
                                    if blocked {
                                        "BLOCKED (adds 0)"
                                    } else {
                                        "unblocked"
                                    },
                                    cos,
                                    fc(irradiance),
                                    fc(irradiance * cos)
                                ),
                            };
                            let _ = writeln!(s, "{ind2}│   {who}: {line}");
                        }
                        let _ = writeln!(s, "{ind2}│   = {}", fc(d.radiance));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_pixels() {
        assert_eq!(parse_pixel("12,34"), Ok((12, 34)));
        assert_eq!(parse_pixel(" 1, 2"), Ok((1, 2)));
        assert!(parse_pixel("12").is_err());
        assert!(parse_pixel("-1,3").unwrap_err().contains("-1"));
    }
}
