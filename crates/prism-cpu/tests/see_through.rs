//! Thin-walled dielectrics and BLEND coverage against closed forms: what the camera sees
//! through them and what they let through to shadow rays, in both integrators.

mod common;

use common::*;
use prism_core::*;
use prism_cpu::CpuCore;
use prism_cpu::see_through::slab_reflectance;
use std::f32::consts::PI;

/// A thin-walled pane of index 1.5, tinted.
fn pane(tint: Rgb) -> Material {
    Material::ThinDielectric {
        ior: 1.5,
        tint,
        roughness: 0.0,
    }
}

/// A disk of radius `r` at height `y`, facing up.
fn disk(y: f32, r: f32, material: u32) -> Shape {
    Shape {
        geometry: ShapeGeometry::Disk {
            center: Vec3::new(0.0, y, 0.0),
            normal: Vec3::Y,
            radius: r,
        },
        material,
    }
}

/// The one pixel of a 1 × 1 image looking from `eye` at `at` (its centre ray goes through
/// `at`), in `integrator`.
fn pixel(core: &mut CpuCore, integrator: IntegratorKind) -> Rgb {
    let mut fb = FrameBuffer::new(1, 1).unwrap();
    let settings = RenderSettings {
        spp: 1,
        jitter: false,
        integrator,
        ..RenderSettings::default()
    };
    core.render(&settings, &mut fb, &NoProgress).unwrap();
    fb.pixel(0, 0)
}

fn view(eye: Vec3, at: Vec3) -> View {
    View::look_at(eye, at, Vec3::Z, 0.01).unwrap()
}

fn close(got: Rgb, want: Rgb, tol: f32) -> bool {
    got.to_array()
        .iter()
        .zip(want.to_array())
        .all(|(g, w)| (g - w).abs() <= tol)
}

#[test]
fn a_thin_pane_reflects_the_slab_fresnel_and_passes_the_rest_tinted_straight_through() {
    // Head-on in a white furnace: L = R_slab·1 + (1 − R_slab)·tint·1, R_slab = 2R/(1 + R)
    // with R = 0.04 at normal incidence.
    let tint = Rgb::new(0.9, 0.5, 0.2);
    let r_slab = 0.08 / 1.04;
    for integrator in [IntegratorKind::Whitted, IntegratorKind::Cook] {
        let mut core = core_with(
            &[pane(tint)],
            &[disk(0.0, 1.0, 0)],
            &[],
            Rgb::WHITE,
            view(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO),
        );
        let l = pixel(&mut core, integrator);
        let want = Rgb::splat(r_slab) + (1.0 - r_slab) * tint;
        assert!(close(l, want, 1e-4), "{integrator:?}: {l:?} vs {want:?}");
    }
    // Transmission alone: a black environment behind, a white one in front is not seen (the
    // camera looks down onto the pane from above a white diffuse floor below it, lit by
    // nothing): only what passes from a bright emitter below shows.
    let mut core = core_with(
        &[pane(tint), diffuse(Rgb::BLACK)],
        &[disk(0.0, 1.0, 0), disk(-1.0, 50.0, 1)],
        &[],
        Rgb::BLACK,
        view(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO),
    );
    core.set_emission(&[Rgb::BLACK, Rgb::new(2.0, 4.0, 8.0)])
        .unwrap();
    let l = pixel(&mut core, IntegratorKind::Whitted);
    let want = (1.0 - r_slab) * tint * Rgb::new(2.0, 4.0, 8.0);
    assert!(close(l, want, 1e-4), "{l:?} vs {want:?}");
}

#[test]
fn a_shadow_behind_a_thin_pane_is_lit_by_the_slab_transmittance() {
    // Floor ρ at y = 0, point light I at height 2 straight above the origin, a horizontal
    // pane at height 1 between them; the camera looks at the origin from the side, under the
    // pane. Direct light: ρ/π · I/d² · (1 − R_slab(1)) · tint.
    let rho = Rgb::new(0.5, 0.6, 0.7);
    let tint = Rgb::new(0.9, 0.5, 0.2);
    let intensity = Rgb::splat(8.0);
    let light = Light::Point {
        position: Vec3::new(0.0, 2.0, 0.0),
        intensity,
    };
    let floor = Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 1,
    };
    let eye = Vec3::new(3.0, 0.5, 0.0);
    let direct = rho * (1.0 / PI) * intensity * (1.0 / 4.0);
    let passed = (1.0 - slab_reflectance(1.0, 1.5)) * tint;
    for integrator in [IntegratorKind::Whitted, IntegratorKind::Cook] {
        let mut core = core_with(
            &[pane(tint), diffuse(rho)],
            &[disk(1.0, 0.5, 0), floor],
            &[light],
            Rgb::BLACK,
            view(eye, Vec3::ZERO),
        );
        let l = pixel(&mut core, integrator);
        assert!(
            close(l, direct * passed, 1e-5),
            "{integrator:?}: {l:?} vs {:?}",
            direct * passed
        );
        // A solid dielectric in its place blocks the shadow ray (Whitted's rule).
        core.set_materials(&[
            Material::Dielectric {
                ior: 1.5,
                absorption: Rgb::BLACK,
                roughness: 0.0,
            },
            diffuse(rho),
        ])
        .unwrap();
        assert_eq!(pixel(&mut core, integrator), Rgb::BLACK, "{integrator:?}");
    }
}

#[test]
fn a_quarter_covering_blend_surface_passes_three_quarters_of_what_lies_behind() {
    // Camera rays: a black diffuse disk of coverage 0.25 against a white sky shows 0.75.
    for integrator in [IntegratorKind::Whitted, IntegratorKind::Cook] {
        let mut core = core_with(
            &[diffuse(Rgb::BLACK)],
            &[disk(0.0, 1.0, 0)],
            &[],
            Rgb::WHITE,
            view(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO),
        );
        core.set_blend(&[Some(0.25)]).unwrap();
        let l = pixel(&mut core, integrator);
        assert!(close(l, Rgb::splat(0.75), 1e-6), "{integrator:?}: {l:?}");
    }
    // A white diffuse disk lit head-on (radiance 1) under a sky of 0.5, in Whitted (which
    // does not light by the sky): 0.25 · 1 + 0.75 · 0.5.
    let mut core = core_with(
        &[diffuse(Rgb::WHITE)],
        &[disk(0.0, 1.0, 0)],
        &[Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Rgb::splat(PI),
        }],
        Rgb::splat(0.5),
        view(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO),
    );
    core.set_blend(&[Some(0.25)]).unwrap();
    let l = pixel(&mut core, IntegratorKind::Whitted);
    assert!(close(l, Rgb::splat(0.625), 1e-5), "{l:?}");
    // Shadow rays: the floor under a 0.25-covering disk gets 0.75 of the light.
    let floor = Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 1,
    };
    let mut core = core_with(
        &[diffuse(Rgb::WHITE), diffuse(Rgb::WHITE)],
        &[disk(1.0, 0.5, 0), floor],
        &[Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Rgb::splat(PI),
        }],
        Rgb::BLACK,
        view(Vec3::new(3.0, 0.5, 0.0), Vec3::ZERO),
    );
    core.set_blend(&[Some(0.25), None]).unwrap();
    let l = pixel(&mut core, IntegratorKind::Whitted);
    assert!(close(l, Rgb::splat(0.75), 1e-6), "{l:?}");
    assert!(core.set_blend(&[Some(1.5)]).is_err());
    assert!(core.set_blend(&[Some(f32::NAN)]).is_err());
}

#[test]
fn scenes_without_see_through_surfaces_render_as_before() {
    // The plain occlusion path: an opaque disk casts a full shadow.
    let floor = Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 0,
    };
    let mut core = core_with(
        &[diffuse(Rgb::WHITE)],
        &[disk(1.0, 0.5, 0), floor],
        &[Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Rgb::splat(PI),
        }],
        Rgb::BLACK,
        view(Vec3::new(3.0, 0.5, 0.0), Vec3::ZERO),
    );
    assert_eq!(pixel(&mut core, IntegratorKind::Whitted), Rgb::BLACK);
    // An empty blend set, or one of `None`s, is no blending at all.
    core.set_blend(&[None]).unwrap();
    assert_eq!(pixel(&mut core, IntegratorKind::Whitted), Rgb::BLACK);
}

#[test]
fn whitted_sees_an_emissive_disk_and_is_lit_by_it_as_a_lambertian_point() {
    // A disk of radius 0.1 and radiance L at height 2 facing down, over a floor ρ: under the
    // disk's centre E = L·A·cos/d² with A = π r², cos = 1, d = 2.
    let rho = Rgb::splat(0.5);
    let l_e = Rgb::new(10.0, 20.0, 30.0);
    let floor = Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 0,
    };
    let lamp = Shape {
        geometry: ShapeGeometry::Disk {
            center: Vec3::new(0.0, 2.0, 0.0),
            normal: Vec3::NEG_Y,
            radius: 0.1,
        },
        material: 1,
    };
    let mut core = core_with(
        &[diffuse(rho), diffuse(Rgb::BLACK)],
        &[floor, lamp],
        &[],
        Rgb::BLACK,
        view(Vec3::new(3.0, 0.5, 0.0), Vec3::ZERO),
    );
    core.set_emission(&[Rgb::BLACK, l_e]).unwrap();
    let l = pixel(&mut core, IntegratorKind::Whitted);
    let want = rho * (1.0 / PI) * l_e * (PI * 0.01 / 4.0);
    assert!(close(l, want, 1e-5), "{l:?} vs {want:?}");
    // Looking at the disk from below shows its radiance.
    let mut core = core_with(
        &[diffuse(rho), diffuse(Rgb::BLACK)],
        &[lamp],
        &[],
        Rgb::BLACK,
        view(Vec3::ZERO, Vec3::new(0.0, 2.0, 0.0)),
    );
    core.set_emission(&[Rgb::BLACK, l_e]).unwrap();
    assert_eq!(pixel(&mut core, IntegratorKind::Whitted), l_e);
}

#[test]
fn with_glass_shadows_transmit_a_shadow_ray_crosses_solid_glass_by_fresnel_and_beer() {
    // The pane test's layout with a solid absorbing glass slab (a box 0.4 thick, y 0.8–1.2)
    // between the light and the floor. Blocked by default; with `GlassShadows::Transmit`
    // the shadow ray, straight down, crosses two interfaces at normal incidence (each passes
    // 1 − R, R = 0.04) and 0.4 of glass: (1 − R)² · exp(−σa · 0.4).
    let rho = Rgb::new(0.5, 0.6, 0.7);
    let sigma = Rgb::new(0.5, 1.0, 2.0);
    let intensity = Rgb::splat(8.0);
    let glass = Material::Dielectric {
        ior: 1.5,
        absorption: sigma,
        roughness: 0.0,
    };
    let slab = Shape {
        geometry: ShapeGeometry::Box {
            min: Vec3::new(-0.5, 0.8, -0.5),
            max: Vec3::new(0.5, 1.2, 0.5),
        },
        material: 0,
    };
    let floor = Shape {
        geometry: ShapeGeometry::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Y,
        },
        material: 1,
    };
    let light = Light::Point {
        position: Vec3::new(0.0, 2.0, 0.0),
        intensity,
    };
    let direct = rho * (1.0 / PI) * intensity * (1.0 / 4.0);
    let passed = 0.96f32 * 0.96 * Rgb::new((-0.5f32 * 0.4).exp(), (-0.4f32).exp(), (-0.8f32).exp());
    for integrator in [IntegratorKind::Whitted, IntegratorKind::Cook] {
        let mut core = core_with(
            &[glass, diffuse(rho)],
            &[slab, floor],
            &[light],
            Rgb::BLACK,
            view(Vec3::new(3.0, 0.5, 0.0), Vec3::ZERO),
        );
        let render = |core: &mut CpuCore, glass_shadows| {
            let mut fb = FrameBuffer::new(1, 1).unwrap();
            let settings = RenderSettings {
                integrator,
                glass_shadows,
                ..RenderSettings::default()
            };
            core.render(&settings, &mut fb, &NoProgress).unwrap();
            fb.pixel(0, 0)
        };
        assert_eq!(
            render(&mut core, GlassShadows::Block),
            Rgb::BLACK,
            "{integrator:?}"
        );
        let l = render(&mut core, GlassShadows::Transmit);
        assert!(
            close(l, direct * passed, 1e-5),
            "{integrator:?}: {l:?} vs {:?}",
            direct * passed
        );
    }
}
