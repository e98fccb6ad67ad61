//! Each strategy's estimator against closed-form irradiance, densities that integrate to one
//! and agree with the samples, ray hits on the lights, and a penumbra whose width follows
//! from the geometry.
//!
//! The estimators are integrated with midpoint rules over the unit square (and over the
//! triangle pick), so the tests compare *expectations* — what unbiasedness is about — with
//! little quadrature error and no randomness.

use super::*;
use crate::accel::SceneAccel;
use prism_core::{ShapeGeometry, Wrap};
use std::f32::consts::PI;

/// The midpoints of an `n × n` grid over the unit square.
fn grid(n: usize) -> impl Iterator<Item = Vec2> {
    (0..n * n).map(move |k| {
        Vec2::new(
            ((k % n) as f32 + 0.5) / n as f32,
            ((k / n) as f32 + 0.5) / n as f32,
        )
    })
}

/// The expectation of the irradiance estimator `radiance_over_pdf · max(0, cos θ)` of
/// `strategy` at `p` with normal `n`, over an `n2 × n2` grid times `picks` strata of `u_pick`.
fn irradiance(e: &Emitters, strategy: usize, p: Vec3, n: Vec3, n2: usize, picks: usize) -> Rgb {
    let mut sum = Rgb::BLACK;
    for k in 0..picks {
        let u_pick = (k as f32 + 0.5) / picks as f32;
        for u in grid(n2) {
            if let Some(s) = e.sample(strategy, p, n, u, u_pick, &[]) {
                assert!((s.wi.length() - 1.0).abs() < 1e-4, "{s:?}");
                assert!(s.radiance_over_pdf.is_finite() && s.distance > 0.0, "{s:?}");
                sum += s.radiance_over_pdf * s.wi.dot(n).max(0.0);
            }
        }
    }
    sum / (picks * n2 * n2) as f32
}

/// [`irradiance`] of strategy 0 with one uniformly jittered point per cell of the `n2 × n2`
/// grid: unbiased for any integrand (the midpoint rule aliases with the steep warps of a
/// peaked map's cdf).
fn irradiance_jittered(e: &Emitters, p: Vec3, n: Vec3, n2: usize) -> Rgb {
    use crate::sampler::{IndependentSampler, Sampler};
    let mut rng = IndependentSampler::new(0, 0, 1);
    let mut sum = Rgb::BLACK;
    for k in 0..n2 * n2 {
        let cell = Vec2::new((k % n2) as f32, (k / n2) as f32);
        let u = (cell + rng.next_2d()) / n2 as f32;
        if let Some(s) = e.sample(0, p, n, u, 0.5, &[]) {
            sum += s.radiance_over_pdf * s.wi.dot(n).max(0.0);
        }
    }
    sum / (n2 * n2) as f32
}

/// `∫ pdf dω` over the whole sphere, by a midpoint rule in `(cos θ, φ)`.
fn pdf_integral(e: &Emitters, strategy: usize, p: Vec3, n: Vec3, steps: usize) -> f32 {
    let mut sum = 0.0f64;
    for u in grid(steps) {
        let z = 1.0 - 2.0 * u.x;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * u.y;
        let wi = Vec3::new(r * phi.cos(), r * phi.sin(), z);
        sum += f64::from(e.pdf(strategy, p, n, wi));
    }
    (sum * 4.0 * f64::from(PI) / (steps * steps) as f64) as f32
}

fn close(a: f32, b: f32, rel: f32) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-6)
}

/// Lambert's irradiance from a uniformly emitting polygon of unit radiance at `p` with unit
/// normal `n` (polygon entirely above the horizon): `E = ½ Σᵢ γᵢ · n·(r̂ᵢ × r̂ᵢ₊₁)/|…|`, up to
/// the sign of the winding (Lambert 1760; Arvo, "Applications of Irradiance Tensors", 1995).
fn polygon_irradiance(vertices: &[Vec3], p: Vec3, n: Vec3) -> f32 {
    let r: Vec<Vec3> = vertices.iter().map(|v| (*v - p).normalize()).collect();
    let mut sum = 0.0;
    for i in 0..r.len() {
        let (a, b) = (r[i], r[(i + 1) % r.len()]);
        let gamma = a.dot(b).clamp(-1.0, 1.0).acos();
        sum += gamma * n.dot(a.cross(b).normalize());
    }
    0.5 * sum.abs()
}

fn emitters(lights: &[Light]) -> Emitters {
    Emitters::build(lights, &[], &[], [], &Environment::default(), &[])
}

#[test]
fn sphere_light_estimator_matches_pi_l_sin2_alpha_cos_theta() {
    let (radius, d, theta) = (0.5f32, 3.0f32, 0.6f32);
    let l = Rgb::new(2.0, 1.0, 0.5);
    let center = Vec3::new(0.2, 0.1, -0.3);
    let p = center - d * Vec3::new(theta.sin(), theta.cos(), 0.0);
    let e = emitters(&[Light::Sphere {
        center,
        radius,
        radiance: l,
    }]);
    assert_eq!(e.strategy_count(), 1);
    let got = irradiance(&e, 0, p, Vec3::Y, 128, 1);
    let sin2 = (radius / d).powi(2);
    let want = l * (PI * sin2 * theta.cos());
    for (g, w) in got.to_array().into_iter().zip(want.to_array()) {
        assert!(close(g, w, 1e-3), "{got:?} vs {want:?}");
    }
    // A distant small sphere (cone of 1e-3 rad) is still right: no cancellation in 1 − cos.
    let far = emitters(&[Light::Sphere {
        center: Vec3::new(0.0, 1000.0, 0.0),
        radius: 1.0,
        radiance: Rgb::WHITE,
    }]);
    let got = irradiance(&far, 0, Vec3::ZERO, Vec3::Y, 16, 1).r;
    assert!(close(got, PI * 1e-6, 1e-3), "{got}");
    // From inside the sphere nothing is seen (it emits outward).
    assert!(
        far.sample(
            0,
            Vec3::new(0.0, 1000.5, 0.0),
            Vec3::Y,
            Vec2::splat(0.5),
            0.5,
            &[]
        )
        .is_none()
    );
}

#[test]
fn disk_light_on_axis_matches_pi_l_r2_over_r2_plus_h2() {
    let (r, h) = (0.7f32, 1.3f32);
    let e = emitters(&[Light::Disk {
        center: Vec3::new(0.0, h, 0.0),
        normal: Vec3::NEG_Y,
        radius: r,
        radiance: Rgb::splat(3.0),
    }]);
    let got = irradiance(&e, 0, Vec3::ZERO, Vec3::Y, 128, 1).r;
    let want = PI * 3.0 * r * r / (r * r + h * h);
    assert!(close(got, want, 1e-3), "{got} vs {want}");
    // One-sided: from above (behind it) nothing.
    let above = Vec3::new(0.1, 2.0 * h, 0.0);
    assert!(grid(8).all(|u| e.sample(0, above, Vec3::NEG_Y, u, 0.5, &[]).is_none()));
}

#[test]
fn rect_light_estimator_matches_lamberts_polygon_formula() {
    let corner = Vec3::new(-0.5, 2.0, -1.0);
    let (edge_u, edge_v) = (Vec3::new(1.5, 0.0, 0.0), Vec3::new(0.0, 0.3, 1.2));
    let l = 1.7;
    let e = emitters(&[Light::Rect {
        corner,
        edge_u,
        edge_v,
        radiance: Rgb::splat(l),
    }]);
    // edge_u × edge_v points down (−y, +z), toward a point below.
    assert!(edge_u.cross(edge_v).y < 0.0);
    let (p, n) = (
        Vec3::new(0.8, 0.0, 0.4),
        Vec3::new(0.1, 1.0, -0.2).normalize(),
    );
    let quad = [
        corner,
        corner + edge_u,
        corner + edge_u + edge_v,
        corner + edge_v,
    ];
    let want = l * polygon_irradiance(&quad, p, n);
    let got = irradiance(&e, 0, p, n, 128, 1).r;
    assert!(close(got, want, 2e-3), "{got} vs {want}");
    // Behind it: nothing.
    assert!(
        e.sample(
            0,
            Vec3::new(0.0, 5.0, 0.0),
            Vec3::Y,
            Vec2::splat(0.5),
            0.5,
            &[]
        )
        .is_none()
    );
}

#[test]
fn emissive_triangles_picked_by_power_sum_to_the_polygon_irradiance() {
    let emission = [Rgb::BLACK, Rgb::new(4.0, 2.0, 1.0), Rgb::splat(0.5)];
    let t = |prim, vertices, material: usize| {
        let l = emission.get(material).copied().unwrap_or(Rgb::BLACK);
        EmitterTriangle::new(prim, vertices, [Vec2::ZERO; 3], l, None, &[])
    };
    let a = [
        Vec3::new(-1.0, 2.0, 0.0),
        Vec3::new(0.0, 2.0, -1.0),
        Vec3::new(0.5, 2.5, 0.5),
    ];
    // Wound the other way round: emission is two-sided, so it still lights the point.
    let b = [
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(2.0, 1.5, 1.0),
        Vec3::new(1.0, 1.2, 2.0),
    ];
    let dark = [
        Vec3::new(0.0, 3.0, 0.0),
        Vec3::new(1.0, 3.0, 0.0),
        Vec3::new(0.0, 3.0, 1.0),
    ];
    let flat = [Vec3::ONE, Vec3::ONE, Vec3::new(2.0, 2.0, 2.0)];
    let tris = [
        t(3, a, 1),
        t(7, dark, 0),
        t(8, b, 2),
        t(9, flat, 1),
        t(12, a, 9),
    ];
    let e = Emitters::build(&[], &emission, &[], tris, &Environment::default(), &[]);
    let set = e.emissive_triangles().expect("two emit");
    assert_eq!(
        set.len(),
        2,
        "black, degenerate and unknown materials are dropped"
    );
    assert_eq!(e.strategy_count(), 1);
    assert_eq!(e.strategy(0), Strategy::EmissiveTriangles);
    let (p, n) = (Vec3::new(0.2, 0.0, 0.1), Vec3::Y);
    let want =
        emission[1] * polygon_irradiance(&a, p, n) + emission[2] * polygon_irradiance(&b, p, n);
    let got = irradiance(&e, 0, p, n, 32, 512);
    for (g, w) in got.to_array().into_iter().zip(want.to_array()) {
        assert!(close(g, w, 2e-3), "{got:?} vs {want:?}");
    }
    // The density of a hit point matches the sample's weight, and the summed directional
    // density agrees (the two triangles do not overlap as seen from p).
    for u in grid(8) {
        for u_pick in [0.05, 0.99] {
            let s = e.sample(0, p, n, u, u_pick, &[]).unwrap();
            let q = p + s.distance * s.wi;
            let (prim, l) = if u_pick < 0.5 {
                (3, emission[1])
            } else {
                (8, emission[2])
            };
            let pdf = set.pdf_hit(prim, p, q);
            assert!(
                close((s.radiance_over_pdf * pdf).r, l.r, 1e-3),
                "{s:?} {pdf}"
            );
            assert!(close(e.pdf(0, p, n, s.wi), pdf, 1e-3));
            assert_eq!(set.pdf_hit(7, p, q), 0.0);
        }
    }
    assert!(close(pdf_integral(&e, 0, p, n, 1024), 1.0, 1e-2));
    // Nothing emits: no strategy.
    assert_eq!(
        Emitters::build(&[], &[Rgb::BLACK], &[], tris, &Environment::default(), &[])
            .strategy_count(),
        0
    );
}

/// Emissive triangles through an emissive texture `[white, white, black, black]` (clamped):
/// one triangle reads only white texels, one only black, one crosses the bilinear ramp.
fn textured_triangles(l: Rgb) -> (Vec<Texture>, [EmitterTriangle; 3], [[Vec3; 3]; 3]) {
    let (w, k) = ([1.0; 4], [0.0, 0.0, 0.0, 1.0]);
    let textures = vec![Texture::new(4, 1, vec![w, w, k, k], Wrap::Clamp, Wrap::Clamp).unwrap()];
    let map = prism_core::EmissiveTexture {
        texture: 0,
        uv_transform: prism_core::UvTransform::IDENTITY,
    };
    let lit = [
        Vec3::new(-1.0, 2.0, -0.5),
        Vec3::new(0.0, 2.0, -1.0),
        Vec3::new(-0.5, 2.5, 0.5),
    ];
    let dark = [
        Vec3::new(0.5, 2.0, 0.0),
        Vec3::new(1.5, 2.0, 0.0),
        Vec3::new(0.5, 2.0, 1.0),
    ];
    let ramp = [
        Vec3::new(-1.0, 1.5, 1.0),
        Vec3::new(1.0, 1.5, 1.0),
        Vec3::new(0.0, 1.5, 2.0),
    ];
    let u = |a: f32, b: f32, c: f32| [a, b, c].map(|u| Vec2::new(u, 0.5));
    let t = |prim, v, uvs| EmitterTriangle::new(prim, v, uvs, l, Some(map), &textures);
    let tris = [
        t(0, lit, u(0.0, 0.3, 0.1)),
        t(1, dark, u(0.7, 1.0, 0.9)),
        t(2, ramp, u(0.0, 1.0, 0.5)),
    ];
    (textures, tris, [lit, dark, ramp])
}

#[test]
fn a_half_black_emissive_texture_lights_as_its_lit_half() {
    let l = Rgb::new(4.0, 2.0, 1.0);
    let (textures, [lit, dark, ramp], [lit_v, _, ramp_v]) = textured_triangles(l);
    // The all-black triangle is not a light; the others are, picked by their mean.
    assert_eq!(dark.mean, Rgb::BLACK);
    assert_eq!(lit.mean, l);
    assert!(ramp.mean.r > 0.0 && ramp.mean.r < l.r, "{:?}", ramp.mean);
    let e = Emitters::build(
        &[],
        &[l],
        &[],
        [lit, dark],
        &Environment::default(),
        &textures,
    );
    assert_eq!(e.emissive_triangles().map(|t| t.len()), Some(1));
    let (p, n) = (Vec3::new(0.2, 0.0, 0.1), Vec3::Y);
    let got = irradiance_with(&e, p, n, 32, 64, &textures);
    let want = l * polygon_irradiance(&lit_v, p, n);
    for (g, w) in got.to_array().into_iter().zip(want.to_array()) {
        assert!(close(g, w, 2e-3), "{got:?} vs {want:?}");
    }
    // Across the ramp, each sampled point carries its own texel: the estimator's expectation
    // is the irradiance of the ramp's radiance, integrated here over the triangle's area.
    let e = Emitters::build(
        &[],
        &[l],
        &[],
        [lit, ramp],
        &Environment::default(),
        &textures,
    );
    let got = irradiance_with(&e, p, n, 64, 256, &textures);
    let want = l * polygon_irradiance(&lit_v, p, n)
        + area_irradiance(ramp_v, p, n, 400, |b1, b2| {
            crate::texture::sample(&textures[0], Vec2::new(b1 + 0.5 * b2, 0.5))[0]
        }) * l;
    for (g, w) in got.to_array().into_iter().zip(want.to_array()) {
        assert!(close(g, w, 3e-3), "{got:?} vs {want:?}");
    }
}

/// [`irradiance`] of strategy 0, the emissive triangles reading `textures`.
fn irradiance_with(
    e: &Emitters,
    p: Vec3,
    n: Vec3,
    n2: usize,
    picks: usize,
    textures: &[Texture],
) -> Rgb {
    let mut sum = Rgb::BLACK;
    for k in 0..picks {
        let u_pick = (k as f32 + 0.5) / picks as f32;
        for u in grid(n2) {
            if let Some(s) = e.sample(0, p, n, u, u_pick, textures) {
                sum += s.radiance_over_pdf * s.wi.dot(n).max(0.0);
            }
        }
    }
    sum / (picks * n2 * n2) as f32
}

/// `∫ f(q) cos θ_p |cos θ_q| / d² dA` over triangle `v` for a radiance factor `f(b1, b2)` of
/// the barycentric coordinates (`q = v0 + b1 (v1 − v0) + b2 (v2 − v0)`), by the midpoint rule
/// over `steps²` sub-triangles.
fn area_irradiance(
    v: [Vec3; 3],
    p: Vec3,
    n: Vec3,
    steps: usize,
    f: impl Fn(f32, f32) -> f32,
) -> f32 {
    let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
    let c = e1.cross(e2);
    let (area, nl) = (0.5 * c.length(), c.normalize());
    let cell = area / (steps * steps) as f32;
    let mut sum = 0.0f64;
    let h = 1.0 / steps as f32;
    let mut add = |b1: f32, b2: f32| {
        let q = v[0] + b1 * e1 + b2 * e2;
        let to = q - p;
        let d2 = to.length_squared();
        let wi = to / d2.sqrt();
        let g = wi.dot(n).max(0.0) * wi.dot(nl).abs() / d2;
        sum += f64::from(f(b1, b2) * g * cell);
    };
    for i in 0..steps {
        for j in 0..steps - i {
            add((i as f32 + 1.0 / 3.0) * h, (j as f32 + 1.0 / 3.0) * h);
            if i + j + 1 < steps {
                add((i as f32 + 2.0 / 3.0) * h, (j as f32 + 2.0 / 3.0) * h);
            }
        }
    }
    sum as f32
}

#[test]
fn constant_environment_gives_pi_l_cosine_weighted_or_uniform() {
    let l = Rgb::new(0.3, 0.6, 0.9);
    let e = Emitters::build(&[], &[], &[], [], &Environment::Constant(l), &[]);
    assert_eq!(e.strategy(0), Strategy::Environment);
    let n = Vec3::new(1.0, 2.0, 3.0).normalize();
    let p = Vec3::new(5.0, -1.0, 2.0);
    let cosine = irradiance(&e, 0, p, n, 64, 1);
    let uniform = {
        let mut sum = Rgb::BLACK;
        for u in grid(256) {
            let s = e.sample(0, p, Vec3::ZERO, u, 0.5, &[]).unwrap();
            assert_eq!(s.distance, f32::INFINITY);
            sum += s.radiance_over_pdf * s.wi.dot(n).max(0.0);
        }
        sum / (256.0 * 256.0)
    };
    for (got, tol) in [(cosine, 1e-4), (uniform, 2e-3)] {
        for (g, w) in got.to_array().into_iter().zip(l.to_array()) {
            assert!(close(g, PI * w, tol), "{got:?}");
        }
    }
    assert!(close(pdf_integral(&e, 0, p, n, 512), 1.0, 1e-3));
    assert!(close(pdf_integral(&e, 0, p, Vec3::ZERO, 64), 1.0, 1e-5));
    assert_eq!(
        Emitters::build(&[], &[], &[], [], &Environment::Constant(Rgb::BLACK), &[])
            .strategy_count(),
        0
    );
}

/// A 16 × 8 equirect map: `background` everywhere, `bright` in a 2 × 2 block at the `u` seam.
fn map(background: f32, bright: f32) -> Texture {
    let (w, h) = (16u32, 8u32);
    let texels = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let v = if (x == 0 || x == w - 1) && (2..4).contains(&y) {
                bright
            } else {
                background
            };
            [v, 0.5 * v, 0.25 * v, 1.0]
        })
        .collect();
    Texture::new(w, h, texels, Wrap::Repeat, Wrap::Clamp).unwrap()
}

/// `∫ L(ω) max(0, n·ω) dω` of a map by a fine midpoint rule in `(θ, φ)`.
fn map_irradiance(sky: &Sky, n: Vec3) -> Rgb {
    let (nt, np) = (512usize, 1024usize);
    let mut sum = Rgb::BLACK;
    for i in 0..nt {
        let theta = (i as f32 + 0.5) / nt as f32 * PI;
        for j in 0..np {
            let phi = (j as f32 + 0.5) / np as f32 * 2.0 * PI;
            let d = crate::environment::uv_to_direction(Vec2::new(phi / (2.0 * PI), theta / PI));
            sum += sky.radiance(d) * (d.dot(n).max(0.0) * theta.sin());
        }
    }
    sum * (PI / nt as f32 * 2.0 * PI / np as f32)
}

#[test]
fn environment_map_is_importance_sampled_without_bias() {
    for (background, bright) in [(0.1, 40.0), (0.0, 25.0)] {
        let textures = [map(background, bright)];
        let env = Environment::Map {
            texture: 0,
            scale: Rgb::new(1.0, 2.0, 2.0),
        };
        let e = Emitters::build(&[], &[], &[], [], &env, &textures);
        assert_eq!(e.strategy_count(), 1);
        let sky = e.sky().unwrap();
        // The bright block is toward +z (u ≈ 0 or 1) and above the horizon (v in ¼..½).
        let n = Vec3::new(0.2, 0.7, 0.6).normalize();
        let p = Vec3::new(1.0, 2.0, 3.0);
        let want = map_irradiance(sky, n);
        let got = irradiance_jittered(&e, p, n, 512);
        for (g, w) in got.to_array().into_iter().zip(want.to_array()) {
            assert!(close(g, w, 3e-3), "{background}: {got:?} vs {want:?}");
        }
        assert!(close(pdf_integral(&e, 0, p, n, 1024), 1.0, 5e-3));
        // Samples agree with the density, and most go to the bright block.
        let mut toward_block = 0;
        for u in grid(32) {
            // Where the density bounds a black filtered texel the sample carries nothing.
            let Some(s) = e.sample(0, p, n, u, 0.5, &[]) else {
                assert_eq!(background, 0.0);
                continue;
            };
            let pdf = e.pdf(0, p, n, s.wi);
            let l = sky.radiance(s.wi);
            assert!(close((s.radiance_over_pdf * pdf).g, l.g, 1e-3), "{s:?}");
            let uv = crate::environment::direction_to_uv(s.wi);
            toward_block +=
                usize::from((uv.x < 0.13 || uv.x > 0.87) && (0.12..0.63).contains(&uv.y));
        }
        assert!(toward_block > 32 * 32 / 2, "{toward_block}");
    }
    // A black map or a black scale is no light.
    let black = [map(0.0, 0.0)];
    let env = Environment::Map {
        texture: 0,
        scale: Rgb::WHITE,
    };
    assert_eq!(
        Emitters::build(&[], &[], &[], [], &env, &black).strategy_count(),
        0
    );
    let env = Environment::Map {
        texture: 0,
        scale: Rgb::BLACK,
    };
    assert_eq!(
        Emitters::build(&[], &[], &[], [], &env, &[map(0.1, 1.0)]).strategy_count(),
        0
    );
}

fn three_area_lights() -> [Light; 4] {
    [
        Light::Point {
            position: Vec3::ZERO,
            intensity: Rgb::WHITE,
        },
        Light::Sphere {
            center: Vec3::new(0.0, 3.0, 0.0),
            radius: 1.0,
            radiance: Rgb::splat(2.0),
        },
        Light::Rect {
            corner: Vec3::new(-1.0, 1.5, -1.0),
            edge_u: Vec3::new(1.0, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 1.5),
            radiance: Rgb::splat(3.0),
        },
        Light::Disk {
            center: Vec3::new(1.0, 1.0, 0.5),
            normal: Vec3::new(-1.0, -1.0, 0.0).normalize(),
            radius: 0.6,
            radiance: Rgb::splat(5.0),
        },
    ]
}

#[test]
fn area_light_densities_integrate_to_one_and_match_their_samples() {
    let lights = three_area_lights();
    let e = emitters(&lights);
    assert_eq!(e.strategy_count(), 3);
    assert_eq!(
        (0..3).map(|s| e.strategy(s)).collect::<Vec<_>>(),
        [
            Strategy::AreaLight(1),
            Strategy::AreaLight(2),
            Strategy::AreaLight(3)
        ]
    );
    let p = Vec3::new(0.2, 0.0, 0.3);
    for s in 0..3 {
        let total = pdf_integral(&e, s, p, Vec3::Y, 1024);
        assert!(close(total, 1.0, 1e-2), "strategy {s}: {total}");
        for u in grid(16) {
            let smp = e.sample(s, p, Vec3::Y, u, 0.5, &[]).unwrap();
            let l = match lights[s + 1] {
                Light::Sphere { radiance, .. }
                | Light::Rect { radiance, .. }
                | Light::Disk { radiance, .. } => radiance,
                _ => unreachable!(),
            };
            let pdf = e.pdf(s, p, Vec3::Y, smp.wi);
            assert!(
                close((smp.radiance_over_pdf * pdf).r, l.r, 2e-3),
                "{s} {smp:?} {pdf}"
            );
        }
    }
}

#[test]
fn hit_agrees_with_sampled_directions() {
    let lights = three_area_lights();
    // Each light alone: a ray along each sample meets it at the sampled distance, with the
    // light's radiance.
    for (i, light) in lights.iter().enumerate().skip(1) {
        let e = emitters(&[*light]);
        let p = Vec3::new(0.2, 0.0, 0.3);
        for u in grid(16) {
            let s = e.sample(0, p, Vec3::Y, u, 0.5, &[]).unwrap();
            let (t, l) = e
                .hit(&Ray::new(p, s.wi))
                .expect("the sampled direction sees the light");
            assert!(
                close(t, s.distance, 1e-3),
                "light {i}: {t} vs {}",
                s.distance
            );
            assert!(!l.is_black());
            // A segment that stops short of the light misses it.
            assert!(e.hit(&Ray::segment(p, s.wi, 0.99 * s.distance)).is_none());
        }
    }
    // All together: the closest wins, and its strategy is reported.
    let e = emitters(&lights);
    let up = Ray::new(Vec3::new(-0.5, 0.0, -0.5), Vec3::Y);
    let h = e.hit_light(&up).unwrap();
    assert_eq!((h.t, h.radiance, h.strategy), (1.5, Rgb::splat(3.0), 1));
    // From above, the rect shows its black back; the sphere from inside is black.
    let down = Ray::new(Vec3::new(-0.5, 1.9, -0.5), Vec3::NEG_Y);
    let (t, l) = e.hit(&down).unwrap();
    assert!((t - 0.4).abs() < 1e-5 && l.is_black(), "{t} {l:?}");
    let inside = Ray::new(Vec3::new(0.0, 3.0, 0.0), Vec3::Y);
    let (t, l) = e.hit(&inside).unwrap();
    assert!((t - 1.0).abs() < 1e-5 && l.is_black());
    assert!(
        e.hit(&Ray::new(Vec3::new(5.0, 0.0, 5.0), Vec3::X))
            .is_none()
    );
}

/// A sphere light of radius `r` at height `H` right above the edge of a thin shelf at height
/// `h` (shelf over `x < 0`). From the floor, the lines through the edge tangent to the sphere
/// bound the penumbra: similar triangles about the edge give the floor half-width
/// `x_e = h·tan α = h·r / √(D² − r²)` with `D = H − h` (`≈ h·r/D` for a small light). Inside
/// `|x| < x_e` the light is partly hidden; outside it is wholly hidden (`x < −x_e`) or wholly
/// seen (`x > x_e`); on the edge's vertical (`x = 0`) exactly half of it shows.
#[test]
fn sphere_light_penumbra_behind_a_box_edge_has_the_similar_triangles_width() {
    let (r, big_h, h) = (0.5f32, 4.0f32, 1.0f32);
    let e = emitters(&[Light::Sphere {
        center: Vec3::new(0.0, big_h, 0.0),
        radius: r,
        radiance: Rgb::WHITE,
    }]);
    let shelf = ShapeGeometry::Box {
        min: Vec3::new(-10.0, h - 1e-3, -10.0),
        max: Vec3::new(0.0, h, 10.0),
    };
    let accel = SceneAccel::build(&[], vec![shelf]).unwrap();
    let d = big_h - h;
    let x_e = h * r / (d * d - r * r).sqrt();
    // Share of the light's (irradiance-weighted) samples that reach floor point (x, 0, 0).
    let lit = |x: f32| {
        let p = Vec3::new(x, 0.0, 0.0);
        let (mut seen, mut all) = (0.0, 0.0);
        for u in grid(96) {
            let s = e.sample(0, p, Vec3::Y, u, 0.5, &[]).unwrap();
            let w = s.radiance_over_pdf.r * s.wi.y;
            all += w;
            if !accel.any_hit(&Ray::segment(p, s.wi, s.distance)) {
                seen += w;
            }
        }
        seen / all
    };
    assert_eq!(lit(-1.02 * x_e), 0.0, "umbra");
    assert_eq!(lit(1.02 * x_e), 1.0, "fully lit");
    assert!(lit(-0.95 * x_e) > 0.0, "penumbra reaches −x_e");
    assert!(lit(0.95 * x_e) < 1.0, "penumbra reaches +x_e");
    assert!((lit(0.0) - 0.5).abs() < 0.01, "{}", lit(0.0));
    let (a, b) = (lit(-0.5 * x_e), lit(0.5 * x_e));
    assert!(a < 0.5 && b > 0.5 && (a + b - 1.0).abs() < 0.01, "{a} {b}");
}

/// A 64 × 32 sky: a dim gradient and a small sun (one texel of radiance 2 · 10⁴, about
/// 0.2 % of the solid angle, giving most of the light).
fn sun_and_sky() -> Texture {
    let (w, h) = (64u32, 32u32);
    let texels = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let sky = 0.2 + 0.8 * (1.0 - y as f32 / h as f32);
            let v = if (x, y) == (40, 8) { 2e4 } else { sky };
            [v, v, v, 1.0]
        })
        .collect();
    Texture::new(w, h, texels, Wrap::Repeat, Wrap::Clamp).unwrap()
}

/// Relative RMS error of `trials` irradiance estimates of `n` samples each, against `want`,
/// with independent numbers from [`crate::sampler::IndependentSampler`].
fn relative_rms(estimate: impl Fn(Vec2) -> f32, want: f32, n: usize, trials: usize) -> f32 {
    use crate::sampler::{IndependentSampler, Sampler};
    let mut sq = 0.0f64;
    for t in 0..trials {
        let mut s = IndependentSampler::new(t as u64, 0, 7);
        let mean = (0..n).map(|_| estimate(s.next_2d())).sum::<f32>() / n as f32;
        sq += f64::from((mean - want) / want).powi(2);
    }
    (sq / trials as f64).sqrt() as f32
}

#[test]
fn importance_sampling_a_sunny_map_beats_cosine_sampling() {
    let textures = [sun_and_sky()];
    let env = Environment::Map {
        texture: 0,
        scale: Rgb::WHITE,
    };
    let e = Emitters::build(&[], &[], &[], [], &env, &textures);
    let sky = e.sky().unwrap();
    let n = Vec3::Y;
    let want = map_irradiance(sky, n).r;
    let importance = |u: Vec2| {
        e.sample(0, Vec3::ZERO, n, u, 0.5, &[])
            .map_or(0.0, |s| s.radiance_over_pdf.r * s.wi.dot(n).max(0.0))
    };
    // Cosine-weighted hemisphere sampling: L · π per sample.
    let cosine = |u: Vec2| {
        sky.radiance(
            prism_math::Frame::from_normal(n).to_world(prism_math::sampling::cosine_hemisphere(u)),
        )
        .r * PI
    };
    let (is, cos) = (
        relative_rms(importance, want, 16, 400),
        relative_rms(cosine, want, 16, 400),
    );
    eprintln!(
        "sun-and-sky irradiance, 16 samples: relative RMS error {is:.4} (map importance) vs {cos:.4} (cosine)"
    );
    assert!(is < 0.1 * cos, "{is} vs {cos}");
}

#[test]
fn emissive_spheres_and_disks_are_sampled_like_area_lights_and_disks_from_both_sides() {
    let l = Rgb::new(3.0, 2.0, 1.0);
    let emission = [Rgb::BLACK, l];
    let shape = |geometry, material| prism_core::Shape { geometry, material };
    let (r, h) = (0.7f32, 1.3f32);
    let shapes = [
        shape(
            ShapeGeometry::Plane {
                point: Vec3::ZERO,
                normal: Vec3::Y,
            },
            1,
        ),
        shape(
            ShapeGeometry::Sphere {
                center: Vec3::new(0.0, 3.0, 0.0),
                radius: 0.5,
            },
            1,
        ),
        shape(
            ShapeGeometry::Sphere {
                center: Vec3::new(5.0, 3.0, 0.0),
                radius: 0.5,
            },
            0,
        ),
        shape(
            ShapeGeometry::Disk {
                center: Vec3::new(0.0, h, 0.0),
                normal: Vec3::Y,
                radius: r,
            },
            1,
        ),
        shape(
            ShapeGeometry::Box {
                min: Vec3::splat(4.0),
                max: Vec3::splat(5.0),
            },
            1,
        ),
    ];
    let lights = [Light::Point {
        position: Vec3::ONE,
        intensity: Rgb::WHITE,
    }];
    let e = Emitters::build(
        &lights,
        &emission,
        &shapes,
        [],
        &Environment::default(),
        &[],
    );
    assert_eq!(
        e.strategy_count(),
        2,
        "the emissive sphere and disk; not planes or boxes"
    );
    assert_eq!(e.strategy(0), Strategy::EmissiveShape(1));
    assert_eq!(e.strategy(1), Strategy::EmissiveShape(3));
    assert_eq!(
        (e.shape_strategy(1), e.shape_strategy(3)),
        (Some(0), Some(1))
    );
    assert_eq!((e.shape_strategy(0), e.shape_strategy(2)), (None, None));
    // The sphere: the same estimator as the sphere light.
    let p = Vec3::new(0.0, 0.0, 0.0);
    let got = irradiance(&e, 0, p, Vec3::Y, 64, 1);
    let want = l * (PI * (0.5f32 / 3.0).powi(2));
    assert!(close(got.r, want.r, 1e-3), "{got:?} vs {want:?}");
    // The disk, whose normal points away from p: seen from below and from above alike.
    let want = PI * l.r * r * r / (r * r + h * h);
    let below = irradiance(&e, 1, p, Vec3::Y, 128, 1).r;
    let above = irradiance(&e, 1, Vec3::new(0.0, 2.0 * h, 0.0), Vec3::NEG_Y, 128, 1).r;
    assert!(
        close(below, want, 1e-3) && close(above, want, 1e-3),
        "{below} {above} {want}"
    );
    assert!(close(pdf_integral(&e, 1, p, Vec3::Y, 1024), 1.0, 1e-2));
    // Shapes are in the BVH: `hit` reports area lights only.
    assert!(e.hit(&Ray::new(p, Vec3::Y)).is_none());
}
