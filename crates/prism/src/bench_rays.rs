//! The data of `prism bench rays`: triangle soups and ray sets in raw files any engine can
//! read, and the standard ray sets (primary, diffuse, shadow) generated over a mesh.
//!
//! Formats (documented in the README, no header, little-endian `f32`):
//! - `.tri`: 9 values per triangle, `v0.xyz v1.xyz v2.xyz`;
//! - rays: 8 values per ray, `origin.xyz tmin direction.xyz tmax` (`tmax` may be `+inf`).

use anyhow::{Context, Result, bail};
use prism_bvh::{RayQuery, Triangle, TriangleBvh8};
use prism_math::{Aabb, Frame, Ray, Vec2, Vec3, offset_ray_origin, sampling::cosine_hemisphere};
use std::path::Path;

/// Width of the primary ray set's image.
pub const IMAGE_WIDTH: u32 = 800;
/// Height of the primary ray set's image.
pub const IMAGE_HEIGHT: u32 = 512;
/// Seed of the diffuse ray set.
pub const DIFFUSE_SEED: u64 = 0x5052_4953_4d00_0001;
/// Largest soup or ray file read, bytes.
pub const MAX_FILE_BYTES: u64 = 4 << 30;

/// A ray as the files store it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FileRay {
    /// Start of the ray.
    pub origin: Vec3,
    /// Hits closer than this are ignored.
    pub t_min: f32,
    /// Direction (any length; `t` is in its units).
    pub dir: Vec3,
    /// Hits at or beyond this are ignored.
    pub t_max: f32,
}

impl FileRay {
    /// The ray Prism traces: the origin moved to `t_min` (so a hit's `t` is the traced
    /// distance plus `t_min`).
    pub fn to_ray(self) -> Ray {
        Ray::segment(
            self.origin + self.t_min * self.dir,
            self.dir,
            self.t_max - self.t_min,
        )
    }
}

fn read_f32s(path: &Path, per_item: usize, what: &str) -> Result<Vec<f32>> {
    let len = std::fs::metadata(path)
        .with_context(|| format!("{}: cannot read", path.display()))?
        .len();
    if len > MAX_FILE_BYTES {
        bail!(
            "{}: {len} bytes is more than the {MAX_FILE_BYTES}-byte limit",
            path.display()
        );
    }
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let item = 4 * per_item;
    if bytes.len() % item != 0 {
        bail!(
            "{}: {} bytes is not a whole number of {what} ({item} bytes each)",
            path.display(),
            bytes.len()
        );
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().expect("4 bytes")))
        .collect())
}

fn write_f32s(path: &Path, values: impl Iterator<Item = f32>) -> Result<()> {
    use std::io::Write;
    let bytes: Vec<u8> = values.flat_map(f32::to_le_bytes).collect();
    prism_render::write_file_atomically(path, |w| w.write_all(&bytes))
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// Reads a `.tri` soup; refuses non-finite coordinates (naming the triangle).
pub fn read_tri(path: &Path) -> Result<Vec<Triangle>> {
    let v = read_f32s(path, 9, "triangles")?;
    v.chunks_exact(9)
        .enumerate()
        .map(|(i, c)| {
            if c.iter().any(|x| !x.is_finite()) {
                bail!(
                    "{}: triangle {i} has a non-finite coordinate",
                    path.display()
                );
            }
            Ok([
                Vec3::new(c[0], c[1], c[2]),
                Vec3::new(c[3], c[4], c[5]),
                Vec3::new(c[6], c[7], c[8]),
            ])
        })
        .collect()
}

/// Writes a `.tri` soup.
pub fn write_tri(path: &Path, triangles: &[Triangle]) -> Result<()> {
    write_f32s(path, triangles.iter().flatten().flat_map(|v| v.to_array()))
}

/// Reads a ray file; refuses NaNs, zero directions and `tmin > tmax` (naming the ray).
pub fn read_rays(path: &Path) -> Result<Vec<FileRay>> {
    let v = read_f32s(path, 8, "rays")?;
    v.chunks_exact(8)
        .enumerate()
        .map(|(i, c)| {
            let r = FileRay {
                origin: Vec3::new(c[0], c[1], c[2]),
                t_min: c[3],
                dir: Vec3::new(c[4], c[5], c[6]),
                t_max: c[7],
            };
            let ok = r.origin.is_finite()
                && r.dir.is_finite()
                && r.dir != Vec3::ZERO
                && r.t_min.is_finite()
                && !r.t_max.is_nan()
                && r.t_min <= r.t_max;
            if !ok {
                bail!("{}: ray {i} is invalid: {r:?}", path.display());
            }
            Ok(r)
        })
        .collect()
}

/// Writes a ray file.
pub fn write_rays(path: &Path, rays: &[FileRay]) -> Result<()> {
    write_f32s(
        path,
        rays.iter().flat_map(|r| {
            [
                r.origin.x, r.origin.y, r.origin.z, r.t_min, r.dir.x, r.dir.y, r.dir.z, r.t_max,
            ]
        }),
    )
}

/// Splits every triangle into four at its edge midpoints, `levels` times (×4 each level).
pub fn subdivide(triangles: &[Triangle], levels: u32) -> Vec<Triangle> {
    let mut tris = triangles.to_vec();
    for _ in 0..levels {
        tris = tris
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = ((a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5);
                [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
            })
            .collect();
    }
    tris
}

/// The standard camera: a pinhole with 40° vertical field of view looking down −Z at the
/// centre of `bounds`, from where its bounding sphere fills the frame's height
/// (distance `1.05·r / tan 20°` along +Z).
pub fn framing_camera(bounds: &Aabb) -> (Vec3, Vec3) {
    let c = bounds.center();
    let r = 0.5 * bounds.extent().length();
    (
        c + Vec3::new(0.0, 0.0, 1.05 * r / 20f32.to_radians().tan()),
        c,
    )
}

/// One ray per pixel centre of an `IMAGE_WIDTH × IMAGE_HEIGHT` pinhole camera at `eye`
/// looking at `target` (up +Y), 40° vertical field of view, rows from the top, unit
/// directions, `tmin = 0`, `tmax = ∞`.
pub fn primary_rays(eye: Vec3, target: Vec3) -> Vec<FileRay> {
    let forward = (target - eye).normalize();
    let right = forward.cross(Vec3::Y).try_normalize().unwrap_or(Vec3::X);
    let up = right.cross(forward);
    let half = 20f32.to_radians().tan();
    let aspect = IMAGE_WIDTH as f32 / IMAGE_HEIGHT as f32;
    let mut rays = Vec::with_capacity((IMAGE_WIDTH * IMAGE_HEIGHT) as usize);
    for y in 0..IMAGE_HEIGHT {
        for x in 0..IMAGE_WIDTH {
            let u = (2.0 * (x as f32 + 0.5) / IMAGE_WIDTH as f32 - 1.0) * half * aspect;
            let v = (1.0 - 2.0 * (y as f32 + 0.5) / IMAGE_HEIGHT as f32) * half;
            let dir = (forward + u * right + v * up).normalize();
            rays.push(FileRay {
                origin: eye,
                t_min: 0.0,
                dir,
                t_max: f32::INFINITY,
            });
        }
    }
    rays
}

/// The hit points of `primary` with the geometric normal facing the ray, in ray order.
fn primary_hits(
    bvh: &TriangleBvh8,
    triangles: &[Triangle],
    primary: &[FileRay],
) -> Vec<(Vec3, Vec3)> {
    primary
        .iter()
        .filter_map(|r| {
            let h = bvh.closest_hit(&r.to_ray())?;
            let [v0, v1, v2] = triangles[h.prim as usize];
            let p = (1.0 - h.b1 - h.b2) * v0 + h.b1 * v1 + h.b2 * v2;
            let n = (v1 - v0).cross(v2 - v0).try_normalize()?;
            Some((p, if n.dot(r.dir) > 0.0 { -n } else { n }))
        })
        .collect()
}

/// From every primary hit, its origin offset off the surface (Wächter & Binder), one
/// cosine-distributed direction about the normal facing the camera; random numbers from a
/// PCG32 stream per ray index under [`DIFFUSE_SEED`].
pub fn diffuse_rays(
    bvh: &TriangleBvh8,
    triangles: &[Triangle],
    primary: &[FileRay],
) -> Vec<FileRay> {
    primary_hits(bvh, triangles, primary)
        .into_iter()
        .enumerate()
        .map(|(i, (p, n))| {
            use prism_cpu::sampler::{IndependentSampler, Sampler};
            let mut rng = IndependentSampler::new(i as u64, 0, DIFFUSE_SEED);
            let u = Vec2::new(rng.next_1d(), rng.next_1d());
            let dir = Frame::from_normal(n)
                .to_world(cosine_hemisphere(u))
                .normalize();
            FileRay {
                origin: offset_ray_origin(p, n),
                t_min: 0.0,
                dir,
                t_max: f32::INFINITY,
            }
        })
        .collect()
}

/// The point light of the shadow ray set: above the mesh, `bounds.max.y + r`, offset by
/// `(0.3 r, 0.4 r)` in x and z from the centre (r the bounding-sphere radius).
pub fn shadow_light(bounds: &Aabb) -> Vec3 {
    let c = bounds.center();
    let r = 0.5 * bounds.extent().length();
    Vec3::new(c.x + 0.3 * r, bounds.max.y + r, c.z + 0.4 * r)
}

/// From every primary hit (offset toward the light's side), a unit ray toward `light` with
/// `tmax` its distance.
pub fn shadow_rays(
    bvh: &TriangleBvh8,
    triangles: &[Triangle],
    primary: &[FileRay],
    light: Vec3,
) -> Vec<FileRay> {
    primary_hits(bvh, triangles, primary)
        .into_iter()
        .filter_map(|(p, n)| {
            let side = if (light - p).dot(n) >= 0.0 { n } else { -n };
            let origin = offset_ray_origin(p, side);
            let to = light - origin;
            let d = to.length();
            (d > 0.0).then(|| FileRay {
                origin,
                t_min: 0.0,
                dir: to / d,
                t_max: d,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let tris = vec![
            [Vec3::ZERO, Vec3::X, Vec3::Y],
            [Vec3::Z, Vec3::ONE, -Vec3::X],
        ];
        write_tri(&dir.path().join("a.tri"), &tris).unwrap();
        assert_eq!(read_tri(&dir.path().join("a.tri")).unwrap(), tris);
        let rays = vec![FileRay {
            origin: Vec3::ONE,
            t_min: 0.5,
            dir: -Vec3::Z,
            t_max: f32::INFINITY,
        }];
        write_rays(&dir.path().join("r.rays"), &rays).unwrap();
        assert_eq!(read_rays(&dir.path().join("r.rays")).unwrap(), rays);
        std::fs::write(dir.path().join("bad.rays"), [0u8; 30]).unwrap();
        assert!(read_rays(&dir.path().join("bad.rays")).is_err());
    }

    #[test]
    fn subdivision_quadruples_and_keeps_area() {
        let t = [[Vec3::ZERO, Vec3::X, Vec3::Y]];
        let s = subdivide(&t, 2);
        assert_eq!(s.len(), 16);
        let area: f32 = s
            .iter()
            .map(|[a, b, c]| 0.5 * (b - a).cross(c - a).length())
            .sum();
        assert!((area - 0.5).abs() < 1e-6);
    }
}
