//! The environment as a light. A constant environment is sampled cosine-weighted about the
//! surface normal (uniformly over the sphere when none is given); an equirectangular map
//! through a piecewise-constant density over its texels weighted by luminance × sin θ, mapped
//! to directions with the Jacobian `pdf_ω = pdf_uv / (2π² sin θ)` (pbrt-v4 §12.5,
//! `ImageInfiniteLight`, with the equirect rather than the octahedral map).

use super::EmitterSample;
use super::distribution::Distribution2D;
use crate::environment::{direction_to_uv, uv_to_direction};
use prism_core::{Environment, Texture, Wrap};
use prism_math::sampling::{cosine_hemisphere, uniform_sphere};
use prism_math::{Frame, Rgb, Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// The largest side of the sampling grid of a map; larger maps are sampled through a coarser
/// grid whose cells average the texels they overlap.
const MAX_GRID_SIDE: u32 = 1024;

/// The environment, ready to be sampled.
#[derive(Clone, Debug, PartialEq)]
pub enum Sky {
    /// The same radiance from every direction.
    Constant(Rgb),
    /// An equirectangular map (its own copy of the texture), times `scale`.
    Map {
        /// The map.
        texture: Texture,
        /// Multiplies every texel.
        scale: Rgb,
        /// Density over `uv`.
        grid: Distribution2D,
    },
}

/// Texel index `i` (at most one outside `0..n`) folded back into range as the bilinear
/// lookup's `wrap` does.
fn wrap_index(i: i64, n: u32, wrap: Wrap) -> u32 {
    let n = i64::from(n);
    let j = match wrap {
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::Clamp | Wrap::MirroredRepeat => {
            // One texel beyond either edge mirrors onto the edge texel itself.
            i.clamp(0, n - 1)
        }
    };
    j as u32
}

impl Sky {
    /// The environment as a light, or `None` when it is black (no texels, black scale or
    /// black radiance). `textures` must hold the map's texture (checked by the core).
    pub fn build(environment: &Environment, textures: &[Texture]) -> Option<Self> {
        match *environment {
            Environment::Constant(l) => (!l.is_black()).then_some(Sky::Constant(l)),
            Environment::Map { texture, scale } => {
                let texture = textures.get(texture as usize)?.clone();
                if scale.is_black() {
                    return None;
                }
                let grid = map_density(&texture, scale)?;
                Some(Sky::Map {
                    texture,
                    scale,
                    grid,
                })
            }
        }
    }

    /// Radiance arriving from unit direction `d`.
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Rgb {
        match self {
            Sky::Constant(l) => *l,
            Sky::Map { texture, scale, .. } => {
                let t = crate::texture::sample(texture, direction_to_uv(d));
                *scale * Rgb::new(t[0], t[1], t[2])
            }
        }
    }

    /// One direction toward the environment (`n`: unit normal of the lit side, or zero).
    pub fn sample(&self, n: Vec3, u: Vec2) -> Option<EmitterSample> {
        match self {
            Sky::Constant(l) => {
                let (wi, pdf) = if n == Vec3::ZERO {
                    (uniform_sphere(u), 0.25 * FRAC_1_PI)
                } else {
                    let local = cosine_hemisphere(u);
                    (Frame::from_normal(n).to_world(local), local.z * FRAC_1_PI)
                };
                (pdf > 0.0).then(|| EmitterSample {
                    wi,
                    distance: f32::INFINITY,
                    radiance_over_pdf: *l / pdf,
                })
            }
            Sky::Map { grid, .. } => {
                let (uv, pdf_uv) = grid.sample(u);
                let sin_t = (uv.y * PI).sin();
                let pdf = pdf_uv / (2.0 * PI * PI * sin_t);
                if !(pdf > 0.0 && pdf.is_finite()) {
                    return None;
                }
                let wi = uv_to_direction(uv);
                let l = self.radiance(wi);
                (!l.is_black()).then(|| EmitterSample {
                    wi,
                    distance: f32::INFINITY,
                    radiance_over_pdf: l / pdf,
                })
            }
        }
    }

    /// The solid-angle density with which [`Sky::sample`] picks unit direction `wi`.
    pub fn pdf(&self, n: Vec3, wi: Vec3) -> f32 {
        match self {
            Sky::Constant(_) => {
                if n == Vec3::ZERO {
                    0.25 * FRAC_1_PI
                } else {
                    wi.dot(n).max(0.0) * FRAC_1_PI
                }
            }
            Sky::Map { grid, .. } => {
                let uv = direction_to_uv(wi);
                let sin_t = (uv.y * PI).sin();
                if sin_t <= 0.0 {
                    return 0.0;
                }
                grid.pdf(uv) / (2.0 * PI * PI * sin_t)
            }
        }
    }
}

/// The sampling density of an equirect map, on a grid of at most [`MAX_GRID_SIDE`] cells a
/// side. At the map's resolution a texel's cell gets the mean over the cell of the luminance
/// of `scale ×` the bilinear lookup — exactly `Σ w(dx)·w(dy)·Y(x+dx, y+dy)` with weights
/// `(⅛, ¾, ⅛)` over the 3 × 3 neighbours (through the wrap modes), since bilinear
/// interpolation with texel centres at `i + ½` integrates to that over `[i, i+1]`. A coarser
/// cell takes the mean of the texel cells it overlaps. Either way a cell's value is positive
/// wherever the filtered radiance is, so the estimator stays unbiased. Each value is then
/// weighted by sin θ at the cell's centre (the equirect map's area element). `None` when every
/// cell is black.
fn map_density(texture: &Texture, scale: Rgb) -> Option<Distribution2D> {
    const W: [f32; 3] = [0.125, 0.75, 0.125];
    let (w, h) = (texture.width(), texture.height());
    let (gw, gh) = (w.min(MAX_GRID_SIDE), h.min(MAX_GRID_SIDE));
    let lum = |x: u32, y: u32| {
        let t = texture.texel(x, y);
        (scale * Rgb::new(t[0], t[1], t[2])).luminance()
    };
    // Mean luminance of the bilinear lookup over texel (x, y)'s cell.
    let cell_mean = |x: u32, y: u32| {
        let mut sum = 0.0f32;
        for (dy, wy) in W.iter().enumerate() {
            let yy = wrap_index(i64::from(y) + dy as i64 - 1, h, texture.wrap_t);
            for (dx, wx) in W.iter().enumerate() {
                let xx = wrap_index(i64::from(x) + dx as i64 - 1, w, texture.wrap_s);
                sum += wx * wy * lum(xx, yy);
            }
        }
        sum
    };
    // The texels [lo, hi) whose cells overlap grid cell c of g cells over n texels.
    let span = |c: u32, g: u32, n: u32| {
        let lo = u64::from(c) * u64::from(n) / u64::from(g);
        let hi = (u64::from(c + 1) * u64::from(n)).div_ceil(u64::from(g));
        lo as u32..hi as u32
    };
    let mut func = Vec::with_capacity(gw as usize * gh as usize);
    for cy in 0..gh {
        let sin_t = ((cy as f32 + 0.5) / gh as f32 * PI).sin();
        let ys = span(cy, gh, h);
        for cx in 0..gw {
            let xs = span(cx, gw, w);
            let count = (xs.len() * ys.len()) as f32;
            let sum: f32 = ys
                .clone()
                .flat_map(|y| xs.clone().map(move |x| (x, y)))
                .map(|(x, y)| cell_mean(x, y))
                .sum();
            func.push(sum / count * sin_t);
        }
    }
    let grid = Distribution2D::new(&func, gw as usize, gh as usize);
    (grid.integral() > 0.0).then_some(grid)
}
