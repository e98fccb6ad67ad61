//! `prism explain`: the explained ray tree adds up to the rendered pixel bit for bit, and its
//! structure on the built-in scene shows what the issue asks (glass: entering/leaving, IOR,
//! Fr/Ft, Beer; floor: shadow rays with N·L · I/d² and blocked flags).

use prism_core::{FrameBuffer, Material, NoProgress, RenderCore, RenderSettings, Vec3};
use prism_cpu::CpuCore;
use prism_cpu::integrator::explain::{Outcome, RayNode, Surface, TermSource};
use prism_render::RenderSystem;
use serde_json::Value;
use std::process::Command;

const W: u32 = 160;
const H: u32 = 100;

fn core() -> CpuCore {
    let mut core = CpuCore::new();
    RenderSystem::upload_scene(&prism_scene::builtin_default(), &mut core).unwrap();
    core
}

fn explain_json(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_prism"))
        .arg("explain")
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn f(v: &Value) -> f32 {
    v.as_f64().unwrap() as f32
}

fn rgb(v: &Value) -> [f32; 3] {
    let a = v.as_array().unwrap();
    [f(&a[0]), f(&a[1]), f(&a[2])]
}

/// The first pixel of a coarse scan whose camera ray hits analytic shape `shape` (built-in
/// scene: 0 mirror, 1 clear glass, 2 absorbing glass) with a tree that satisfies `ok`.
fn find_pixel(core: &mut CpuCore, ok: impl Fn(&RayNode) -> bool) -> (u32, u32) {
    let s = RenderSettings::default();
    for y in (0..H).step_by(3) {
        for x in (0..W).step_by(3) {
            let e = core.explain_pixel(&s, W, H, x, y, 0).unwrap();
            if ok(&e.root) {
                return (x, y);
            }
        }
    }
    panic!("no pixel found");
}

fn hits_shape(n: &RayNode, shape: usize) -> bool {
    matches!(n.hit().map(|h| h.surface), Some(Surface::Shape { index, .. }) if index == shape)
}

#[test]
fn explained_radiance_equals_the_rendered_pixel_bit_for_bit() {
    explained_pixels_add_up(RenderSettings::default());
}

#[test]
fn with_transmitted_glass_shadows_the_tree_still_adds_up() {
    // Shadow rays through the glass balls carry Fresnel and Beer factors into the light terms.
    explained_pixels_add_up(RenderSettings {
        glass_shadows: prism_core::GlassShadows::Transmit,
        ..RenderSettings::default()
    });
}

fn explained_pixels_add_up(settings: RenderSettings) {
    let mut core = core();
    let mut fb = FrameBuffer::new(W, H).unwrap();
    core.render(&settings, &mut fb, &NoProgress).unwrap();
    let mut checked = 0;
    let mut deep = 0;
    for y in (0..H).step_by(2) {
        for x in (0..W).step_by(2) {
            let e = core.explain_pixel(&settings, W, H, x, y, 0).unwrap();
            let px = fb.pixel(x, y);
            assert_eq!(e.radiance, px, "pixel ({x}, {y})");
            assert_eq!(e.root.radiance, e.radiance);
            let again = e.root.evaluate();
            assert_eq!(
                again.to_array().map(f32::to_bits),
                px.to_array().map(f32::to_bits),
                "the terms of pixel ({x}, {y}) add up to {again:?}, the render gave {px:?}"
            );
            // Every node's recorded radiance is its own recomputed sum.
            for n in e.root.walk() {
                assert_eq!(n.evaluate(), n.radiance);
            }
            checked += 1;
            deep += (e.stats.max_depth_reached >= 2) as u32;
        }
    }
    assert_eq!(checked, (W / 2) * (H / 2));
    assert!(deep > 100, "the scan must cover deep glass trees ({deep})");
}

#[test]
fn emission_blend_coverage_and_thin_walls_are_explained_bit_for_bit() {
    // The built-in scene with every material half covering, the glass made thin-walled and
    // the floor emitting: the tree still adds up to the rendered pixel exactly.
    let scene = prism_scene::builtin_default();
    let n = scene.materials.len();
    let mut core = core();
    let materials: Vec<Material> = scene
        .materials
        .iter()
        .map(|m| match *m {
            Material::Dielectric { ior, .. } => Material::ThinDielectric {
                ior,
                tint: prism_core::Rgb::new(0.9, 0.6, 0.3),
                roughness: 0.0,
            },
            m => m,
        })
        .collect();
    core.set_materials(&materials).unwrap();
    core.set_blend(&vec![Some(0.5); n]).unwrap();
    let mut emission = vec![prism_core::Rgb::BLACK; n];
    emission[0] = prism_core::Rgb::new(0.1, 0.2, 0.3);
    core.set_emission(&emission).unwrap();
    let settings = RenderSettings::default();
    let mut fb = FrameBuffer::new(W, H).unwrap();
    core.render(&settings, &mut fb, &NoProgress).unwrap();
    let (mut covered, mut emitted) = (0, 0);
    for y in (0..H).step_by(4) {
        for x in (0..W).step_by(4) {
            let e = core.explain_pixel(&settings, W, H, x, y, 0).unwrap();
            let px = fb.pixel(x, y);
            assert_eq!(
                e.root.evaluate().to_array().map(f32::to_bits),
                px.to_array().map(f32::to_bits),
                "pixel ({x}, {y})"
            );
            for n in e.root.walk() {
                assert_eq!(n.evaluate(), n.radiance);
                if let Some(h) = n.hit() {
                    covered += h.coverage.is_some() as u32;
                    emitted += h.emitted.is_some() as u32;
                }
            }
        }
    }
    assert!(
        covered > 100 && emitted > 10,
        "{covered} covered, {emitted} emitting"
    );
}

#[test]
fn jittered_samples_are_explained_too() {
    let mut core = core();
    let settings = RenderSettings {
        spp: 3,
        jitter: true,
        seed: 5,
        ..RenderSettings::default()
    };
    let mut fb = FrameBuffer::new(W, H).unwrap();
    core.render(&settings, &mut fb, &NoProgress).unwrap();
    for (x, y) in [(80, 50), (60, 70), (10, 90), (120, 40)] {
        let sum: [f64; 3] = (0..3).fold([0.0; 3], |acc, s| {
            let l = core
                .explain_pixel(&settings, W, H, x, y, s)
                .unwrap()
                .radiance;
            [
                acc[0] + l.r as f64,
                acc[1] + l.g as f64,
                acc[2] + l.b as f64,
            ]
        });
        let mean = sum.map(|v| (v / 3.0) as f32);
        assert_eq!(mean, fb.pixel(x, y).to_array(), "pixel ({x}, {y})");
    }
}

#[test]
fn glass_pixel_shows_entering_leaving_fresnel_and_beer() {
    let mut core = core();
    // A camera ray that enters the absorbing glass ball (shape 2) and leaves it.
    let (x, y) = find_pixel(&mut core, |n| {
        hits_shape(n, 2)
            && n.hit().unwrap().terms.iter().any(|t| {
                matches!(&t.source, TermSource::Ray(c) if c.hit().is_some_and(|h| h.dielectric.is_some_and(|d| !d.entering)))
            })
    });
    let j = explain_json(&[
        "--pixel",
        &format!("{x},{y}"),
        "--width",
        &W.to_string(),
        "--height",
        &H.to_string(),
    ]);
    let root = &j["tree"];
    assert_eq!(root["kind"], "primary");
    let hit = &root["hit"];
    assert_eq!(hit["material"], "absorbing_glass");
    assert_eq!(hit["material_kind"], "dielectric");
    let d = &hit["dielectric"];
    assert_eq!(d["entering"], true);
    assert_eq!(f(&d["ior"]), 1.5);
    assert!((f(&d["eta"]) - 1.0 / 1.5).abs() < 1e-6);
    let (fr, ft) = (f(&d["fr"]), f(&d["ft"]));
    assert!(
        fr > 0.03 && fr < 1.0 && (fr + ft - 1.0).abs() < 1e-6,
        "{fr} {ft}"
    );
    let terms = hit["terms"].as_array().unwrap();
    let refr = terms
        .iter()
        .find(|t| t["ray"]["kind"] == "refraction")
        .expect("a refraction ray");
    assert_eq!(rgb(&refr["factor"]), [ft; 3]);
    let inside = &refr["ray"];
    assert_eq!(inside["depth"], 1);
    let ih = &inside["hit"];
    assert_eq!(ih["dielectric"]["entering"], false);
    assert!((f(&ih["dielectric"]["eta"]) - 1.5).abs() < 1e-6);
    // Beer over the chord: exp(−σa·d), σa = −ln(c)/0.8 for c = (0.25, 0.65, 0.95).
    let beer = &ih["beer"];
    let dist = f(&beer["distance_inside"]);
    assert!(
        dist > 0.0 && dist <= 1.4 + 1e-4,
        "a chord of a 0.7 m ball: {dist}"
    );
    let sigma = rgb(&beer["sigma_a"]);
    let c = [0.25f32, 0.65, 0.95];
    for i in 0..3 {
        assert!((sigma[i] + c[i].ln() / 0.8).abs() < 1e-5);
        let t = rgb(&beer["transmittance"])[i];
        assert!((t - (-sigma[i] * dist).exp()).abs() < 1e-6);
    }
    // The JSON numbers add up: root = Fr·L_r + Ft·L_t (white transmittance outside).
    let l: Vec<[f32; 3]> = terms
        .iter()
        .filter(|t| t["added"] == true)
        .map(|t| {
            let fac = rgb(&t["factor"]);
            let v = rgb(&t["ray"]["radiance"]);
            [fac[0] * v[0], fac[1] * v[1], fac[2] * v[2]]
        })
        .collect();
    let sum = l
        .iter()
        .fold([0.0f32; 3], |a, b| [a[0] + b[0], a[1] + b[1], a[2] + b[2]]);
    assert_eq!(sum, rgb(&root["radiance"]));
    assert_eq!(rgb(&j["radiance"]), rgb(&root["radiance"]));
}

#[test]
fn clear_glass_pixel_has_a_reflection_and_a_refraction_branch() {
    let mut core = core();
    let (x, y) = find_pixel(&mut core, |n| hits_shape(n, 1));
    let e = core
        .explain_pixel(&RenderSettings::default(), W, H, x, y, 0)
        .unwrap();
    let h = e.root.hit().unwrap();
    assert!(matches!(h.material, Material::Dielectric { ior, .. } if ior == 1.5));
    let kinds: Vec<_> = h
        .terms
        .iter()
        .filter_map(|t| match &t.source {
            TermSource::Ray(c) => Some(c.kind.name()),
            _ => None,
        })
        .collect();
    assert_eq!(kinds, ["reflection", "refraction"]);
    let d = h.dielectric.unwrap();
    assert!(d.entering && d.fr + d.ft == 1.0);
}

#[test]
fn floor_pixel_shows_shadow_rays_with_their_terms_and_blocked_flags() {
    let mut core = core();
    let scene = prism_scene::builtin_default();
    // A floor pixel in the shadow of a ball for one light and lit by the other.
    let (x, y) = find_pixel(&mut core, |n| {
        let Some(h) = n.hit() else { return false };
        let Some(TermSource::Direct(d)) = h.terms.first().map(|t| &t.source) else {
            return false;
        };
        matches!(h.surface, Surface::Triangle { .. })
            && d.lights.iter().any(|l| {
                matches!(
                    l,
                    prism_cpu::integrator::explain::LightContribution::Shadow { blocked: true, .. }
                )
            })
            && d.lights.iter().any(|l| l.term().is_some())
    });
    let j = explain_json(&[
        "--pixel",
        &format!("{x},{y}"),
        "--width",
        &W.to_string(),
        "--height",
        &H.to_string(),
    ]);
    let hit = &j["tree"]["hit"];
    assert_eq!(hit["material"], "floor");
    assert_eq!(hit["material_kind"], "diffuse");
    assert!(hit["surface"].as_str().unwrap().contains("mesh \"floor\""));
    let direct = &hit["terms"][0]["direct"];
    let p = rgb(&hit["point"]);
    let p = Vec3::from(p);
    let lights = direct["lights"].as_array().unwrap();
    assert_eq!(lights.len(), 2);
    let (mut blocked, mut lit) = (0, 0);
    let mut e = [0.0f32; 3];
    for l in lights {
        assert_eq!(l["shadow_ray"]["kind"], "shadow");
        let i = l["light"].as_u64().unwrap() as usize;
        let prism_core::Light::Point {
            position,
            intensity,
        } = scene.lights[i]
        else {
            panic!("point lights")
        };
        let d2 = (position - p).length_squared();
        let irr = rgb(&l["irradiance"]);
        assert!((irr[0] - intensity.r / d2).abs() < 1e-4 * irr[0], "I/d²");
        let cos = f(&l["n_dot_l"]);
        let n_dot_l = (position - p).normalize().y; // floor normal +Y
        assert!((cos - n_dot_l).abs() < 1e-4);
        assert_eq!(rgb(&l["term"]), irr.map(|c| c * cos));
        if l["blocked"] == true {
            assert_eq!(l["status"], "blocked");
            blocked += 1;
        } else {
            lit += 1;
            e = [0, 1, 2].map(|c| e[c] + rgb(&l["term"])[c]);
        }
    }
    assert_eq!((blocked, lit), (1, 1));
    let rho = rgb(&direct["rho"]);
    let expect = [0, 1, 2].map(|c| rho[c] * std::f32::consts::FRAC_1_PI * e[c]);
    assert_eq!(expect, rgb(&direct["radiance"]));
    assert_eq!(expect, rgb(&j["radiance"]));
}

#[test]
fn text_output_names_the_terms_and_bad_pixels_fail() {
    let out = Command::new(env!("CARGO_BIN_EXE_prism"))
        .args(["explain", "--pixel", "400,300"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("pixel (400, 300) of <built-in> at 800×512"),
        "{text}"
    );
    assert!(text.contains("primary ray, depth 0"), "{text}");
    let out = Command::new(env!("CARGO_BIN_EXE_prism"))
        .args(["explain", "--pixel", "800,3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("outside the 800×512 image"));
}

#[test]
fn a_miss_is_the_environment() {
    let mut core = core();
    // The top row of the built-in scene looks into the black sky.
    let e = core
        .explain_pixel(&RenderSettings::default(), W, H, 0, 0, 0)
        .unwrap();
    assert!(matches!(e.root.outcome, Outcome::Miss { .. }));
    assert_eq!(e.radiance, prism_core::Rgb::BLACK);
}
