//! The Whitted integrator's view of emissive surfaces: each emissive triangle (or group of
//! them) and each emissive sphere or disk shape becomes a deterministic point emitter at its
//! centre, as area lights already are ([`crate::light::sample_light`]). A flat emitter of
//! area `A`, radiance `L` and unit normal `n` is a Lambertian point of intensity
//! `I(ω) = L·A·|n·ω|` (two-sided, as Prism's emissive surfaces emit from both sides); a
//! sphere of radius `r` is an isotropic point of intensity `π r² L`. The `cook` integrator
//! samples the same surfaces over their area instead ([`crate::emitters`]).

use crate::emitters::EmitterTriangle;
use crate::light::LightSample;
use prism_core::{Rgb, Shape, ShapeGeometry};
use prism_math::Vec3;

/// The most point emitters made from emissive triangles. A mesh with more emissive triangles
/// is cut, in primitive order (which follows the mesh's order, usually coherent in space),
/// into this many runs of consecutive triangles, each one point emitter: at the run's
/// area-weighted centroid, with its total area, its area-weighted radiance and the
/// direction of its summed area-weighted normals (oriented along its first triangle's).
pub const MAX_TRIANGLE_EMITTERS: usize = 16;

/// How a point emitter radiates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Radiator {
    /// A flat surface of unit normal `normal`, Lambertian on both sides.
    Flat {
        /// Unit normal of the surface.
        normal: Vec3,
        /// Its area.
        area: f32,
    },
    /// A sphere of radius `radius`: the same intensity in every direction.
    Sphere {
        /// Its radius; shadow rays stop at its surface.
        radius: f32,
    },
}

/// An emissive surface seen as a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointEmitter {
    /// Where the point is: the centroid of the surface.
    pub center: Vec3,
    /// Emitted radiance, W/(m²·sr).
    pub radiance: Rgb,
    /// How it radiates.
    pub radiator: Radiator,
}

impl PointEmitter {
    /// How the emitter lights point `p`: direction, distance to its centre, and irradiance
    /// `I(ω)/d²` on a surface facing it; `None` at the centre or edge-on.
    #[inline]
    pub fn sample(&self, p: Vec3) -> Option<LightSample> {
        let to = self.center - p;
        let d2 = to.length_squared();
        if d2 == 0.0 {
            return None;
        }
        let distance = d2.sqrt();
        let wi = to / distance;
        let intensity = match self.radiator {
            Radiator::Flat { normal, area } => area * wi.dot(normal).abs(),
            Radiator::Sphere { radius } => {
                if distance <= radius {
                    return None;
                }
                std::f32::consts::PI * radius * radius
            }
        };
        (intensity > 0.0).then(|| LightSample {
            wi,
            distance,
            irradiance: self.radiance * (intensity / d2),
        })
    }

    /// Where a shadow ray from `p` toward the emitter ends, just off the emitter's own
    /// surface (which is in the BVH) on `p`'s side: a flat emitter's centre moved along its
    /// normal by `10⁻³·√A` (so that a ray grazing a thin emitter's edge does not hit its
    /// other faces by rounding), a sphere's surface point facing `p` moved out by `10⁻⁴ r`.
    #[inline]
    pub fn shadow_target(&self, p: Vec3) -> Vec3 {
        match self.radiator {
            Radiator::Flat { normal, area } => {
                let side = if (p - self.center).dot(normal) >= 0.0 {
                    1.0
                } else {
                    -1.0
                };
                self.center + (side * 1e-3 * area.sqrt()) * normal
            }
            Radiator::Sphere { radius } => {
                self.center + (radius * (1.0 + 1e-4)) * (p - self.center).normalize_or_zero()
            }
        }
    }
}

/// The point emitters of the emissive triangles `triangles` (in primitive order; each of
/// its mean radiance [`EmitterTriangle::mean`], so an emissive texture counts by its mean
/// over the triangle) and of the emissive sphere and disk shapes of `shapes` (`emission` per
/// material; boxes and planes are not emitters, as for the `cook` integrator's sampling).
pub fn build(
    triangles: impl Iterator<Item = EmitterTriangle>,
    emission: &[Rgb],
    shapes: &[Shape],
) -> Vec<PointEmitter> {
    let emitted = |m: u32| emission.get(m as usize).copied().unwrap_or(Rgb::BLACK);
    let triangles: Vec<(Vec3, Vec3, f32, Rgb)> = triangles
        .filter_map(|t| {
            let [a, b, c] = t.vertices;
            let n = (b - a).cross(c - a);
            let area = 0.5 * n.length();
            let l = t.mean;
            (area > 0.0 && area.is_finite() && !l.is_black())
                .then(|| ((a + b + c) / 3.0, n.normalize(), area, l))
        })
        .collect();
    let per_run = triangles.len().div_ceil(MAX_TRIANGLE_EMITTERS).max(1);
    let mut out: Vec<PointEmitter> = triangles
        .chunks(per_run)
        .map(|run| {
            let first = run[0].1;
            let (mut area, mut centroid, mut normal, mut power) =
                (0.0f32, Vec3::ZERO, Vec3::ZERO, Rgb::BLACK);
            for &(c, n, a, l) in run {
                area += a;
                centroid += a * c;
                normal += a * if n.dot(first) < 0.0 { -n } else { n };
                power += a * l;
            }
            PointEmitter {
                center: centroid / area,
                radiance: power * (1.0 / area),
                radiator: Radiator::Flat {
                    normal: normal.try_normalize().unwrap_or(first),
                    area,
                },
            }
        })
        .collect();
    for s in shapes {
        let l = emitted(s.material);
        if l.is_black() {
            continue;
        }
        match s.geometry {
            ShapeGeometry::Sphere { center, radius } => out.push(PointEmitter {
                center,
                radiance: l,
                radiator: Radiator::Sphere { radius },
            }),
            ShapeGeometry::Disk {
                center,
                normal,
                radius,
            } => out.push(PointEmitter {
                center,
                radiance: l,
                radiator: Radiator::Flat {
                    normal,
                    area: std::f32::consts::PI * radius * radius,
                },
            }),
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_math::Vec2;

    fn tri(prim: u32, vertices: [Vec3; 3], l: Rgb) -> EmitterTriangle {
        EmitterTriangle::new(prim, vertices, [Vec2::ZERO; 3], l, None, &[])
    }

    #[test]
    fn a_triangle_is_a_two_sided_lambertian_point_at_its_centroid() {
        let l = Rgb::new(1.0, 2.0, 3.0);
        let t = tri(0, [Vec3::ZERO, Vec3::X * 2.0, Vec3::Z * 2.0], l);
        let e = build([t].into_iter(), &[l], &[]);
        assert_eq!(e.len(), 1);
        let c = Vec3::new(2.0 / 3.0, 0.0, 2.0 / 3.0);
        assert!((e[0].center - c).length() < 1e-6);
        // From straight below and above, 2 away: L·A·1/d² with A = 2.
        for dy in [-2.0f32, 2.0] {
            let s = e[0].sample(c + Vec3::new(0.0, dy, 0.0)).unwrap();
            assert!((s.irradiance.b - 3.0 * 2.0 / 4.0).abs() < 1e-5);
            assert_eq!(s.distance, 2.0);
        }
        // Edge-on it gives nothing.
        assert!(e[0].sample(c + Vec3::X).is_none());
    }

    #[test]
    fn many_triangles_are_grouped_into_a_bounded_number_keeping_their_power() {
        let n = 1000;
        let tris: Vec<_> = (0..n)
            .map(|i| {
                let x = i as f32;
                tri(
                    i,
                    [
                        Vec3::new(x, 0.0, 0.0),
                        Vec3::new(x + 1.0, 0.0, 0.0),
                        Vec3::new(x, 0.0, 1.0),
                    ],
                    Rgb::WHITE,
                )
            })
            .collect();
        let e = build(tris.into_iter(), &[Rgb::WHITE], &[]);
        assert!(e.len() <= MAX_TRIANGLE_EMITTERS, "{}", e.len());
        let area: f32 = e
            .iter()
            .map(|p| match p.radiator {
                Radiator::Flat { area, .. } => area,
                Radiator::Sphere { .. } => 0.0,
            })
            .sum();
        assert!((area - 0.5 * n as f32).abs() < 1e-2, "{area}");
    }
}
