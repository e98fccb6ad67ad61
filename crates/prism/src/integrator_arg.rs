//! The `--integrator NAME` argument, and how a debug view's raw values become a picture.
//!
//! Debug views carry raw quantities (normals in `[−1, 1]`, distances, ray counts). EXR and PFM
//! keep them; PNG output and the viewer map them for display:
//! - normals: `0.5 + 0.5·n` as 8-bit display values (the usual normal-map look);
//! - albedo: unchanged (linear reflectance, sRGB-encoded like any image);
//! - depth: grey from white (nearest hit) to 0.1 (farthest), misses black;
//! - ray counts and recursion depth: a heat ramp (dark blue → cyan → green → yellow → red)
//!   from 0 to the largest value in the image, printed by `prism render` ([`scale_note`]).

use prism_core::{IntegratorKind, Rgb};
use prism_render::ImageFormat;

/// Parses an integrator or debug-view name (clap value parser).
pub fn parse(name: &str) -> Result<IntegratorKind, String> {
    IntegratorKind::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = IntegratorKind::ALL.iter().map(|k| k.name()).collect();
        format!("unknown integrator `{name}`; one of: {}", names.join(", "))
    })
}

/// The pixels to write in `format`: linear formats keep raw values; PNG gets [`display`].
pub fn for_format(kind: IntegratorKind, format: ImageFormat, pixels: Vec<Rgb>) -> Vec<Rgb> {
    if format.is_linear() {
        pixels
    } else {
        display(kind, pixels)
    }
}

/// sRGB display value → linear (so that an sRGB-encoding writer gives back `v`).
fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// A display colour given as sRGB values, in linear RGB.
fn display_colour(r: f32, g: f32, b: f32) -> Rgb {
    Rgb::new(srgb_to_linear(r), srgb_to_linear(g), srgb_to_linear(b))
}

/// The heat ramp at `t ∈ [0, 1]`, as sRGB display values.
pub fn heat(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.05, 0.05, 0.35],
        [0.0, 0.65, 1.0],
        [0.2, 0.9, 0.2],
        [1.0, 0.9, 0.0],
        [0.9, 0.1, 0.05],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f32;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|c| a[c] + f * (b[c] - a[c]))
}

/// Whether [`display`] shows `kind`'s pixels as they are (the images and the albedo view),
/// so that they can be encoded straight from the frame buffer.
pub fn displays_as_is(kind: IntegratorKind) -> bool {
    matches!(
        kind,
        IntegratorKind::Whitted | IntegratorKind::Cook | IntegratorKind::Albedo
    )
}

/// Linear pixels that show debug view `kind`'s raw `pixels` as described in the module docs;
/// the Whitted image and the albedo view are returned as they are.
pub fn display(kind: IntegratorKind, mut pixels: Vec<Rgb>) -> Vec<Rgb> {
    match kind {
        IntegratorKind::Whitted | IntegratorKind::Cook | IntegratorKind::Albedo => {}
        IntegratorKind::Normals => {
            for p in &mut pixels {
                if !p.is_black() {
                    let n = p.map(|c| (0.5 + 0.5 * c).clamp(0.0, 1.0));
                    *p = display_colour(n.r, n.g, n.b);
                }
            }
        }
        IntegratorKind::Depth => {
            let hits = pixels.iter().map(|p| p.r).filter(|&d| d > 0.0);
            let (lo, hi) = hits.fold((f32::INFINITY, 0.0f32), |(lo, hi), d| {
                (lo.min(d), hi.max(d))
            });
            let span = (hi - lo).max(1e-6);
            for p in &mut pixels {
                if p.r > 0.0 {
                    let v = 1.0 - 0.9 * ((p.r - lo) / span);
                    *p = display_colour(v, v, v);
                }
            }
        }
        IntegratorKind::Rays(_) | IntegratorKind::RecursionDepth | IntegratorKind::BvhCost => {
            let hi = pixels.iter().map(|p| p.r).fold(0.0f32, f32::max).max(1.0);
            for p in &mut pixels {
                let [r, g, b] = heat(p.r / hi);
                *p = display_colour(r, g, b);
            }
        }
    }
    pixels
}

/// The scale of a heat-ramp view, for the user: what red stands for (the largest pixel value,
/// as [`display`] maps it); `None` for the other views.
pub fn scale_note(kind: IntegratorKind, pixels: &[Rgb]) -> Option<String> {
    let unit = match kind {
        IntegratorKind::BvhCost => "nodes visited + primitives tested by the primary ray",
        IntegratorKind::Rays(_) => "rays per camera sample",
        IntegratorKind::RecursionDepth => "recursion levels",
        _ => return None,
    };
    let hi = pixels.iter().map(|p| p.r).fold(0.0f32, f32::max).max(1.0);
    Some(format!(
        "{}: heat ramp, dark blue = 0, red = {hi} {unit} (pixel averages)",
        kind.name()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_back() {
        for k in IntegratorKind::ALL {
            assert_eq!(parse(k.name()), Ok(k));
        }
        let e = parse("bvh").unwrap_err();
        assert!(e.contains("whitted") && e.contains("rays-shadow"), "{e}");
    }

    #[test]
    fn display_maps_ranges() {
        let n = display(IntegratorKind::Normals, vec![Rgb::new(0.0, 1.0, 0.0)]);
        assert!((n[0].g - 1.0).abs() < 1e-6 && (n[0].r - srgb_to_linear(0.5)).abs() < 1e-6);
        let d = display(
            IntegratorKind::Depth,
            vec![Rgb::splat(2.0), Rgb::splat(4.0), Rgb::BLACK],
        );
        assert_eq!(d[0], Rgb::WHITE);
        assert!(d[1].r < d[0].r && d[2] == Rgb::BLACK);
        let r = display(
            IntegratorKind::Rays(None),
            vec![Rgb::splat(1.0), Rgb::splat(8.0)],
        );
        assert!(
            r[1].r > r[1].b && r[0].b > r[0].r,
            "low is blue, high is red"
        );
        assert_eq!(heat(2.0), heat(1.0));
    }

    #[test]
    fn heat_views_print_their_scale() {
        let px = [Rgb::splat(3.0), Rgb::splat(41.5), Rgb::BLACK];
        assert_eq!(
            scale_note(IntegratorKind::BvhCost, &px).as_deref(),
            Some(
                "bvh-cost: heat ramp, dark blue = 0, red = 41.5 nodes visited + primitives \
                 tested by the primary ray (pixel averages)"
            )
        );
        assert!(
            scale_note(IntegratorKind::RecursionDepth, &[])
                .unwrap()
                .contains("red = 1 ")
        );
        assert_eq!(scale_note(IntegratorKind::Depth, &px), None);
    }
}
