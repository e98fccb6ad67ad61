//! The `cook` integrator: it reduces to `whitted`, its lens blurs as the thin-lens formula
//! says, its glossy lobes conserve energy, and low-discrepancy sampling beats random sampling.

mod common;

use common::*;
use prism_core::*;
use prism_cpu::CpuCore;

fn settings(integrator: IntegratorKind, spp: u32) -> RenderSettings {
    RenderSettings {
        spp,
        jitter: spp > 1,
        integrator,
        ..RenderSettings::default()
    }
}

fn render_with(core: &mut CpuCore, w: u32, h: u32, s: &RenderSettings) -> FrameBuffer {
    let mut fb = FrameBuffer::new(w, h).unwrap();
    core.render(s, &mut fb, &NoProgress).unwrap();
    fb
}

/// Mirrors, glass and diffuse balls on a checker floor under two point lights, on black (an
/// environment that shines would light diffuse surfaces in `cook`, as a sky, not in `whitted`).
fn whitted_like_scene() -> CpuCore {
    let materials = [
        Material::Diffuse {
            albedo: Albedo::Checker {
                even: Rgb::splat(0.8),
                odd: Rgb::new(0.8, 0.1, 0.1),
                cell_size: 0.7,
                origin: Vec3::ZERO,
                u_axis: Vec3::X,
                v_axis: Vec3::Z,
            },
        },
        Material::Mirror {
            tint: Rgb::splat(0.9),
            roughness: 0.0,
        },
        Material::Dielectric {
            ior: 1.5,
            absorption: Rgb::new(0.1, 0.3, 0.6),
            roughness: 0.0,
        },
        Material::PartialSpecular {
            albedo: Albedo::Constant(Rgb::new(0.2, 0.5, 0.8)),
            specularity: 0.3,
            roughness: 0.0,
            metallic_roughness: None,
        },
    ];
    let shapes = [
        Shape {
            geometry: ShapeGeometry::Plane {
                point: Vec3::ZERO,
                normal: Vec3::Y,
            },
            material: 0,
        },
        sphere(Vec3::new(-1.2, 0.8, 0.0), 0.8, 1),
        sphere(Vec3::new(0.4, 0.7, 0.8), 0.7, 2),
        sphere(Vec3::new(1.6, 0.6, -0.6), 0.6, 3),
    ];
    let lights = [
        Light::Point {
            position: Vec3::new(2.0, 5.0, 4.0),
            intensity: Rgb::splat(40.0),
        },
        Light::Point {
            position: Vec3::new(-4.0, 3.0, 2.0),
            intensity: Rgb::new(10.0, 8.0, 6.0),
        },
    ];
    let view = View::look_at(
        Vec3::new(0.0, 1.5, 6.0),
        Vec3::new(0.0, 0.7, 0.0),
        Vec3::Y,
        0.8,
    )
    .unwrap();
    core_with(&materials, &shapes, &lights, Rgb::BLACK, view)
}

#[test]
fn cook_reduces_to_whitted_at_the_pixel_centre_with_a_pinhole_and_smooth_surfaces() {
    let mut core = whitted_like_scene();
    let whitted = render_with(&mut core, 96, 64, &settings(IntegratorKind::Whitted, 1));
    let cook = render_with(&mut core, 96, 64, &settings(IntegratorKind::Cook, 1));
    assert_eq!(whitted.to_rgb(), cook.to_rgb(), "bit for bit");
    // And the ray counts agree: the same tree was traced.
    let mut c2 = whitted_like_scene();
    render_with(&mut c2, 96, 64, &settings(IntegratorKind::Whitted, 1));
    let w_stats = c2.stats();
    render_with(&mut c2, 96, 64, &settings(IntegratorKind::Cook, 1));
    assert_eq!(w_stats.rays, c2.stats().rays);
}

#[test]
fn cook_is_deterministic_for_any_thread_count() {
    let mut core = whitted_like_scene();
    core.set_view(
        &View::look_at(
            Vec3::new(0.0, 1.5, 6.0),
            Vec3::new(0.0, 0.7, 0.0),
            Vec3::Y,
            0.8,
        )
        .unwrap()
        .with_lens(0.1, 6.0),
    )
    .unwrap();
    let images: Vec<_> = [1, 2, 3]
        .into_iter()
        .map(|threads| {
            let s = RenderSettings {
                threads,
                ..settings(IntegratorKind::Cook, 4)
            };
            render_with(&mut core, 40, 24, &s).to_rgb()
        })
        .collect();
    assert_eq!(images[0], images[1]);
    assert_eq!(images[0], images[2]);
}

/// A white wall filling the image right of `x = 0` at depth `depth` in front of a camera at the
/// origin looking down −Z, lit head-on by a directional light (radiance 1/π · π = 1), on black.
fn edge_scene(depth: f32, aperture: f32, focus: f32, fov: f32) -> CpuCore {
    let materials = [diffuse(Rgb::WHITE)];
    let shapes = [Shape {
        geometry: ShapeGeometry::Box {
            min: Vec3::new(0.0, -50.0, -depth - 1.0),
            max: Vec3::new(50.0, 50.0, -depth),
        },
        material: 0,
    }];
    let lights = [Light::Directional {
        direction: Vec3::NEG_Z,
        irradiance: Rgb::splat(std::f32::consts::PI),
    }];
    let view = View::look_at(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, fov)
        .unwrap()
        .with_lens(aperture, focus);
    core_with(&materials, &shapes, &lights, Rgb::BLACK, view)
}

/// The fraction of a disk of radius `r` centred at `x` that lies right of 0 (the edge spread
/// of a uniform disk blur).
fn disk_fraction_right_of_zero(x: f64, r: f64) -> f64 {
    if r == 0.0 {
        return if x > 0.0 { 1.0 } else { 0.0 };
    }
    let d = (x / r).clamp(-1.0, 1.0);
    // Area of the part of the unit disk with X > −d, over π.
    let segment = |t: f64| (t * (1.0 - t * t).sqrt() + t.asin()) / std::f64::consts::PI;
    0.5 + segment(d)
}

/// The mean over the rows of the rendered edge's profile, per column.
fn edge_profile(core: &mut CpuCore, w: u32, h: u32, spp: u32) -> Vec<f64> {
    let s = RenderSettings {
        filter: PixelFilter::Box { radius: 0.5 },
        ..settings(IntegratorKind::Cook, spp)
    };
    let fb = render_with(core, w, h, &s);
    (0..w)
        .map(|x| (0..h).map(|y| fb.pixel(x, y).g as f64).sum::<f64>() / h as f64)
        .collect()
}

#[test]
fn the_focus_plane_is_sharp_and_blur_grows_as_the_thin_lens_predicts() {
    let (w, h, fov) = (64u32, 8u32, 0.5f32);
    let (aperture, focus) = (1.0f32, 4.0f32);
    let pixels_per_unit = 0.5 * h as f64 / (0.5 * fov as f64).tan();
    for depth in [4.0f32, 2.5, 8.0, 16.0] {
        let mut core = edge_scene(depth, aperture, focus, fov);
        let profile = edge_profile(&mut core, w, h, 256);
        // Circle of confusion on the image plane at distance 1: 2·a·|z − f| / (f·z).
        let coc = 2.0 * aperture as f64 * (depth - focus).abs() as f64 / (focus * depth) as f64;
        let r_px = 0.5 * coc * pixels_per_unit;
        // Each pixel is the box-filtered mean of the disk's edge spread over its width.
        let predicted: Vec<f64> = (0..w)
            .map(|x| {
                let n = 64;
                (0..n)
                    .map(|k| {
                        let px = x as f64 + (k as f64 + 0.5) / n as f64 - 0.5 * w as f64;
                        disk_fraction_right_of_zero(px, r_px)
                    })
                    .sum::<f64>()
                    / n as f64
            })
            .collect();
        let worst = profile
            .iter()
            .zip(&predicted)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f64, f64::max);
        assert!(
            worst < 0.03,
            "depth {depth}: blur radius {r_px:.2} px, worst deviation {worst:.4}\n{profile:?}\n{predicted:?}"
        );
        // Width of the 10–90 % transition.
        let cross = |level: f64| {
            profile
                .windows(2)
                .position(|p| p[0] < level && p[1] >= level)
                .map(|i| {
                    let (a, b) = (profile[i], profile[i + 1]);
                    i as f64 + (level - a) / (b - a)
                })
                .unwrap()
        };
        let width = cross(0.9) - cross(0.1);
        if depth == focus {
            assert!(width < 1.0, "in focus the edge is {width:.2} px wide");
        } else {
            assert!(
                width > 1.0,
                "out of focus (depth {depth}) the edge is {width:.2} px wide"
            );
        }
    }
}

/// A sphere of `material` filling the middle of the image under a white sky of radiance 1:
/// the pixels whose centre sees the sphere.
fn furnace_image(material: Material, spp: u32) -> Vec<Rgb> {
    let view = View::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 0.55).unwrap();
    let mut core = core_with(
        &[material],
        &[sphere(Vec3::ZERO, 1.0, 0)],
        &[],
        Rgb::WHITE,
        view,
    );
    // The box filter weighs every sample 1, so the pixel is the plain mean of the lobe's
    // estimates (other filters' weights scatter slightly around 1).
    let s = RenderSettings {
        filter: PixelFilter::Box { radius: 0.5 },
        ..settings(IntegratorKind::Cook, spp)
    };
    let img = render_with(&mut core, 24, 24, &s).to_rgb();
    let depth = render_with(&mut core, 24, 24, &settings(IntegratorKind::Depth, 1)).to_rgb();
    img.into_iter()
        .zip(depth)
        .filter(|(_, d)| d.g > 0.0)
        .map(|(p, _)| p)
        .collect()
}

#[test]
fn furnace_glossy_conductors_never_brighten_and_lose_little_at_low_roughness() {
    // The sky is also sampled as a light by the glossy lobe (MIS), so single samples may
    // exceed 1 while their expectation does not: the sphere's mean must stay at or below 1,
    // every pixel within its noise of it.
    for roughness in [0.05f32, 0.1, 0.3, 0.6, 1.0] {
        let img = furnace_image(
            Material::Mirror {
                tint: Rgb::WHITE,
                roughness,
            },
            256,
        );
        let brightest = img.iter().map(|p| p.max_channel()).fold(0.0f32, f32::max);
        let mean = img.iter().map(|p| p.g as f64).sum::<f64>() / img.len() as f64;
        eprintln!(
            "conductor furnace: roughness {roughness}: mean {mean:.4}, brightest {brightest:.5}"
        );
        assert!(mean <= 1.0 + 2e-3, "roughness {roughness}: mean {mean}");
        assert!(brightest <= 1.03, "roughness {roughness}: {brightest}");
        if roughness <= 0.3 {
            assert!(mean >= 0.95, "roughness {roughness} keeps only {mean:.4}");
        }
    }
}

#[test]
fn furnace_dielectrics_never_brighten() {
    for roughness in [1.0f32, 0.5, 0.2, 0.0] {
        let img = furnace_image(
            Material::Dielectric {
                ior: 1.5,
                absorption: Rgb::BLACK,
                roughness,
            },
            32,
        );
        let brightest = img.iter().map(|p| p.max_channel()).fold(0.0f32, f32::max);
        assert!(
            brightest <= 1.0 + 1e-4,
            "roughness {roughness}: {brightest}"
        );
        let mean = img.iter().map(|p| p.g as f64).sum::<f64>() / img.len() as f64;
        eprintln!(
            "dielectric furnace: roughness {roughness}: mean {mean:.4}, brightest {brightest:.5}"
        );
        if roughness == 0.0 {
            // Only the rays cut at the depth limit inside the ball are lost.
            assert!(mean > 0.98, "smooth glass keeps only {mean:.4}");
        }
    }
}

#[test]
fn sobol_beats_independent_sampling_at_equal_spp() {
    // Depth of field over a glossy floor: pixel, lens and lobe integrals at once.
    let mut core = whitted_like_scene();
    core.set_materials(&[
        Material::PartialSpecular {
            albedo: Albedo::Constant(Rgb::splat(0.7)),
            specularity: 0.5,
            roughness: 0.3,
            metallic_roughness: None,
        },
        Material::Mirror {
            tint: Rgb::splat(0.9),
            roughness: 0.2,
        },
        Material::Dielectric {
            ior: 1.5,
            absorption: Rgb::BLACK,
            roughness: 0.0,
        },
        diffuse(Rgb::new(0.2, 0.5, 0.8)),
    ])
    .unwrap();
    core.set_view(
        &View::look_at(
            Vec3::new(0.0, 1.5, 6.0),
            Vec3::new(0.0, 0.7, 0.0),
            Vec3::Y,
            0.8,
        )
        .unwrap()
        .with_lens(0.15, 5.0),
    )
    .unwrap();
    let (w, h) = (32, 20);
    let reference = render_with(&mut core, w, h, &settings(IntegratorKind::Cook, 1024)).to_rgb();
    let mut rmse = |sequence: SampleSequence, spp: u32, seed: u64| {
        let s = RenderSettings {
            sequence,
            seed,
            ..settings(IntegratorKind::Cook, spp)
        };
        let img = render_with(&mut core, w, h, &s).to_rgb();
        let se: f64 = img
            .iter()
            .zip(&reference)
            .map(|(a, b)| ((a.g - b.g) as f64).powi(2))
            .sum();
        (se / img.len() as f64).sqrt()
    };
    let (sobol, random) = (
        rmse(SampleSequence::Sobol, 16, 7),
        rmse(SampleSequence::Independent, 16, 7),
    );
    assert!(
        sobol < random,
        "Sobol RMSE {sobol:.5} vs independent {random:.5}"
    );
    // Quadrupling the samples at least halves the error, give or take (1/√spp).
    let sobol_64 = rmse(SampleSequence::Sobol, 64, 7);
    assert!(
        sobol_64 < 0.6 * sobol,
        "16 spp {sobol:.5} → 64 spp {sobol_64:.5}"
    );
}
