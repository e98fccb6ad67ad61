//! The emissive triangles as one light: a triangle picked with probability proportional to
//! its emitted power (area × luminance of its mean radiance), then a uniform point on it (the
//! square-root warp, Shirley & Chiu; pbrt-v4 §6.5.4), whose radiance is the emission times
//! the emissive texture's texel there. Emission is two-sided, as
//! [`prism_core::RenderCore::set_emission`] specifies.

use super::EmitterSample;
use super::distribution::Distribution1D;
use prism_core::{EmissiveTexture, Texture};
use prism_math::{Rgb, Vec2, Vec3};

/// The most subdivisions per edge of a triangle's uv footprint in [`mean_texel`].
const MAX_MEAN_SUBDIVISIONS: u32 = 16;

/// A world-space triangle offered to [`super::Emitters::build`] and
/// [`crate::point_emitters::build`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmitterTriangle {
    /// Its primitive id in the world's acceleration structure (ascending across the offer).
    pub prim: u32,
    /// World-space vertices.
    pub vertices: [Vec3; 3],
    /// Texture coordinates at the vertices (read with `texture` only).
    pub uvs: [Vec2; 3],
    /// Its material's emitted radiance, before the texture.
    pub emission: Rgb,
    /// Its material's emissive texture, if any.
    pub texture: Option<EmissiveTexture>,
    /// Its mean emitted radiance over the triangle: `emission × mean_texel` (black: it is not
    /// a light).
    pub mean: Rgb,
}

impl EmitterTriangle {
    /// A triangle emitting `emission` times the texels of `texture` (indexing `textures`)
    /// over its uvs, its [`EmitterTriangle::mean`] from [`mean_texel`].
    pub fn new(
        prim: u32,
        vertices: [Vec3; 3],
        uvs: [Vec2; 3],
        emission: Rgb,
        texture: Option<EmissiveTexture>,
        textures: &[Texture],
    ) -> Self {
        let mean = match &texture {
            Some(map) if !emission.is_black() => emission * mean_texel(map, uvs, textures),
            _ => emission,
        };
        Self {
            prim,
            vertices,
            uvs,
            emission,
            texture,
            mean,
        }
    }
}

/// The mean texel of the emissive texture `map` over the triangle of texture coordinates `uvs`,
/// by the midpoint rule: the triangle is cut into `n²` equal triangles (`n` subdivisions per
/// edge, enough for each to span at most one texel along `u` and `v` after the uv transform,
/// at most [`MAX_MEAN_SUBDIVISIONS`]) and the texture is sampled bilinearly at their centroids.
/// Up to that size, every texel whose centre lies inside the footprint weighs on some
/// centroid (a small triangle's centroid is within one texel of all its points, inside the
/// texel's bilinear support), so the mean is black only if those texels are; larger
/// footprints are sub-sampled, an estimate that only sets how often the triangle is picked.
pub fn mean_texel(map: &EmissiveTexture, uvs: [Vec2; 3], textures: &[Texture]) -> Rgb {
    let texture = &textures[map.texture as usize];
    let [a, b, c] = uvs.map(|uv| map.uv_transform.apply(uv));
    let size = Vec2::new(texture.width() as f32, texture.height() as f32);
    let span = [b - a, c - a, c - b]
        .iter()
        .map(|e| (*e * size).abs().max_element())
        .fold(0.0f32, f32::max);
    // NaN and huge spans give the most subdivisions.
    let n = if span <= MAX_MEAN_SUBDIVISIONS as f32 {
        (span.ceil() as u32).max(1)
    } else {
        MAX_MEAN_SUBDIVISIONS
    };
    let (e1, e2) = (b - a, c - a);
    let inv = 1.0 / n as f32;
    let mut sum = [0.0f64; 3];
    let mut add = |i: f32, j: f32| {
        let t = crate::texture::sample(texture, a + (i * inv) * e1 + (j * inv) * e2);
        for (s, v) in sum.iter_mut().zip(t) {
            *s += f64::from(v);
        }
    };
    for i in 0..n {
        for j in 0..n - i {
            // The upright cell (i, j), (i + 1, j), (i, j + 1) and, but on the diagonal, the
            // inverted one beside it.
            add(i as f32 + 1.0 / 3.0, j as f32 + 1.0 / 3.0);
            if i + j + 1 < n {
                add(i as f32 + 2.0 / 3.0, j as f32 + 2.0 / 3.0);
            }
        }
    }
    let k = 1.0 / f64::from(n * n);
    Rgb::new(
        (sum[0] * k) as f32,
        (sum[1] * k) as f32,
        (sum[2] * k) as f32,
    )
}

/// One emissive triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Emissive {
    prim: u32,
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
    /// Unit geometric normal.
    n: Vec3,
    area: f32,
    /// The material's emission, times `texture` at the sampled point.
    radiance: Rgb,
    texture: Option<EmissiveTexture>,
    uvs: [Vec2; 3],
}

/// All emissive triangles with the power distribution that picks among them.
#[derive(Clone, Debug, PartialEq)]
pub struct EmissiveTriangles {
    tris: Vec<Emissive>,
    power: Distribution1D,
}

impl EmissiveTriangles {
    /// The triangles among `triangles` that emit (non-black [`EmitterTriangle::mean`]),
    /// dropping degenerate ones, picked in proportion to area × luminance of the mean. `None`
    /// when none emits.
    pub fn build(triangles: impl IntoIterator<Item = EmitterTriangle>) -> Option<Self> {
        let (tris, power): (Vec<Emissive>, Vec<f32>) = triangles
            .into_iter()
            .filter_map(|t| {
                if t.mean.is_black() {
                    return None;
                }
                let [v0, v1, v2] = t.vertices;
                let (e1, e2) = (v1 - v0, v2 - v0);
                let c = e1.cross(e2);
                let area = 0.5 * c.length();
                (area > 0.0 && area.is_finite()).then(|| {
                    (
                        Emissive {
                            prim: t.prim,
                            v0,
                            e1,
                            e2,
                            n: c.normalize(),
                            area,
                            radiance: t.emission,
                            texture: t.texture,
                            uvs: t.uvs,
                        },
                        area * t.mean.luminance(),
                    )
                })
            })
            .unzip();
        if tris.is_empty() {
            return None;
        }
        let power = Distribution1D::new(power);
        Some(Self { tris, power })
    }

    /// Number of emissive triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// Always false: an empty set is not built.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// One sample seen from `p`: `L / pdf_ω = L·A·|cos θ_l| / (d²·P(pick))`, `L` the emission
    /// times the texel of the triangle's emissive texture (in `textures`) at the point;
    /// `None` where that is black.
    pub fn sample(
        &self,
        p: Vec3,
        u: Vec2,
        u_pick: f32,
        textures: &[Texture],
    ) -> Option<EmitterSample> {
        let (i, pick) = self.power.sample_discrete(u_pick);
        if pick <= 0.0 {
            return None;
        }
        let t = &self.tris[i];
        let s = u.x.sqrt();
        let (b1, b2) = (s * (1.0 - u.y), s * u.y);
        let q = t.v0 + b1 * t.e1 + b2 * t.e2;
        let to = q - p;
        let d2 = to.length_squared();
        if d2 == 0.0 {
            return None;
        }
        let distance = d2.sqrt();
        let wi = to / distance;
        let cos_l = wi.dot(t.n).abs();
        let radiance = match &t.texture {
            None => t.radiance,
            Some(map) => {
                let [a, b, c] = t.uvs;
                let uv = (1.0 - b1 - b2) * a + b1 * b + b2 * c;
                t.radiance * crate::texture::emissive(map, uv, textures)
            }
        };
        (cos_l > 0.0 && !radiance.is_black()).then(|| EmitterSample {
            wi,
            distance,
            radiance_over_pdf: radiance * (t.area * cos_l / (d2 * pick)),
        })
    }

    /// The solid-angle density with which [`EmissiveTriangles::sample`] from `p` picks the
    /// point `q` of the emissive triangle of primitive id `prim` (0 when `prim` does not
    /// emit): for multiple importance sampling when a ray hits an emissive triangle.
    pub fn pdf_hit(&self, prim: u32, p: Vec3, q: Vec3) -> f32 {
        let Ok(i) = self.tris.binary_search_by_key(&prim, |t| t.prim) else {
            return 0.0;
        };
        let t = &self.tris[i];
        let to = q - p;
        let d2 = to.length_squared();
        let cos_l = (to.dot(t.n) / d2.sqrt()).abs();
        if cos_l > 0.0 {
            self.power.discrete_pdf(i) * d2 / (t.area * cos_l)
        } else {
            0.0
        }
    }

    /// The solid-angle density of direction `wi` from `p`: the sum over every emissive
    /// triangle the line `p + t·wi` (t > 0) crosses, since sampling ignores occlusion. Linear
    /// in the number of triangles: for tests and small sets.
    pub fn pdf(&self, p: Vec3, wi: Vec3) -> f32 {
        self.tris
            .iter()
            .enumerate()
            .filter_map(|(i, t)| {
                let tt = crossing(t, p, wi)?;
                let cos_l = wi.dot(t.n).abs();
                Some(self.power.discrete_pdf(i) * tt * tt / (t.area * cos_l))
            })
            .sum()
    }
}

/// Where the half-line `p + t·wi` crosses triangle `t` (Möller–Trumbore), if it does.
fn crossing(t: &Emissive, p: Vec3, wi: Vec3) -> Option<f32> {
    let h = wi.cross(t.e2);
    let a = t.e1.dot(h);
    if a == 0.0 {
        return None;
    }
    let f = 1.0 / a;
    let s = p - t.v0;
    let b1 = f * s.dot(h);
    let q = s.cross(t.e1);
    let b2 = f * wi.dot(q);
    let tt = f * t.e2.dot(q);
    (b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0 && tt > 0.0).then_some(tt)
}
