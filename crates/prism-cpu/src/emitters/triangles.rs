//! The emissive triangles as one light: a triangle picked with probability proportional to
//! its emitted power (area × luminance of its radiance), then a uniform point on it (the
//! square-root warp, Shirley & Chiu; pbrt-v4 §6.5.4). Emission is two-sided, as
//! [`prism_core::RenderCore::set_emission`] specifies.

use super::EmitterSample;
use super::distribution::Distribution1D;
use prism_math::{Rgb, Vec2, Vec3};

/// A world-space triangle offered to [`super::Emitters::build`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmitterTriangle {
    /// Its primitive id in the world's acceleration structure (ascending across the offer).
    pub prim: u32,
    /// World-space vertices.
    pub vertices: [Vec3; 3],
    /// Material index (its emission decides whether it is a light).
    pub material: u32,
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
    radiance: Rgb,
}

/// All emissive triangles with the power distribution that picks among them.
#[derive(Clone, Debug, PartialEq)]
pub struct EmissiveTriangles {
    tris: Vec<Emissive>,
    power: Distribution1D,
}

impl EmissiveTriangles {
    /// The triangles among `triangles` whose material emits (by `emission`, per material;
    /// materials beyond its end emit nothing), dropping degenerate ones. `None` when none
    /// emits.
    pub fn build(
        emission: &[Rgb],
        triangles: impl IntoIterator<Item = EmitterTriangle>,
    ) -> Option<Self> {
        let tris: Vec<Emissive> = triangles
            .into_iter()
            .filter_map(|t| {
                let radiance = *emission.get(t.material as usize)?;
                if radiance.is_black() {
                    return None;
                }
                let [v0, v1, v2] = t.vertices;
                let (e1, e2) = (v1 - v0, v2 - v0);
                let c = e1.cross(e2);
                let area = 0.5 * c.length();
                (area > 0.0 && area.is_finite()).then(|| Emissive {
                    prim: t.prim,
                    v0,
                    e1,
                    e2,
                    n: c.normalize(),
                    area,
                    radiance,
                })
            })
            .collect();
        if tris.is_empty() {
            return None;
        }
        let power = Distribution1D::new(
            tris.iter()
                .map(|t| t.area * t.radiance.luminance())
                .collect(),
        );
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

    /// One sample seen from `p`: `L / pdf_ω = L·A·|cos θ_l| / (d²·P(pick))`.
    pub fn sample(&self, p: Vec3, u: Vec2, u_pick: f32) -> Option<EmitterSample> {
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
        (cos_l > 0.0).then(|| EmitterSample {
            wi,
            distance,
            radiance_over_pdf: t.radiance * (t.area * cos_l / (d2 * pick)),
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
