//! Tangent-space normal mapping: a tangent per triangle from its uv derivatives, and the
//! shading normal perturbed by a material's [`NormalMap`].
//!
//! The tangent frame follows glTF 2.0 (§ 3.7.2.1 and § 3.9.3): the tangent `T` points
//! along increasing `u`, the bitangent is `w · (N × T)` with the handedness `w = ±1`
//! chosen so that it points along *decreasing* `v` (glTF's `v` runs down the image, the
//! normal map's +Y runs up it). Per-triangle tangents orthogonalised against the
//! interpolated normal are MikkTSpace's per-face step without its averaging across
//! vertices; on the sample models the difference is a faceting of the tangent that a normal
//! map's low frequencies hide.

use crate::texture;
use prism_core::{NormalMap, Texture};
use prism_math::{Vec2, Vec3, Vec4};

/// The object-space tangent of a triangle with vertices `p` and texture coordinates `uv`:
/// `xyz` = the unit `∂p/∂u`, `w` = the handedness (±1). Zero when the uv mapping is
/// degenerate (the triangle then keeps its unperturbed normal).
///
/// `∂p/∂u` and `∂p/∂v` solve `e1 = Δu1·∂p/∂u + Δv1·∂p/∂v`, `e2 = Δu2·∂p/∂u + Δv2·∂p/∂v`
/// (Lengyel, "Computing Tangent Space Basis Vectors for an Arbitrary Mesh", 2001).
pub fn triangle_tangent(p: [Vec3; 3], uv: [Vec2; 3]) -> Vec4 {
    let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
    let (d1, d2) = (uv[1] - uv[0], uv[2] - uv[0]);
    let det = d1.x * d2.y - d2.x * d1.y;
    if !(det.is_finite() && det.abs() > 1e-20) {
        return Vec4::ZERO;
    }
    let r = 1.0 / det;
    let dpdu = (e1 * d2.y - e2 * d1.y) * r;
    let dpdv = (e2 * d1.x - e1 * d2.x) * r;
    let n = e1.cross(e2);
    let Some(t) = dpdu.try_normalize() else {
        return Vec4::ZERO;
    };
    // N × T along −∂p/∂v (up the image) is the right-handed case.
    let w = if n.cross(t).dot(dpdv) <= 0.0 {
        1.0
    } else {
        -1.0
    };
    t.extend(w)
}

/// The shading normal `ns` perturbed by the normal map `map` at uv `uv`, with the surface's
/// `tangent` (world space, `w` = handedness) and unit geometric normal `ng` on the same
/// side as `ns`. The result is a unit vector on `ng`'s side of the surface: a mapped normal
/// that would face away from it is tilted back to just above the surface.
pub fn perturb(
    map: &NormalMap,
    textures: &[Texture],
    ns: Vec3,
    ng: Vec3,
    tangent: Vec4,
    uv: Vec2,
) -> Vec3 {
    let Some(tex) = textures.get(map.texture as usize) else {
        return ns;
    };
    // Gram–Schmidt: the tangent made orthogonal to the interpolated normal.
    let Some(t) = (tangent.truncate() - ns * ns.dot(tangent.truncate())).try_normalize() else {
        return ns;
    };
    let b = ns.cross(t) * tangent.w;
    let c = texture::sample(tex, map.uv_transform.apply(uv));
    let local = Vec3::new(
        (2.0 * c[0] - 1.0) * map.scale,
        (2.0 * c[1] - 1.0) * map.scale,
        2.0 * c[2] - 1.0,
    );
    let Some(n) = (t * local.x + b * local.y + ns * local.z).try_normalize() else {
        return ns;
    };
    // Keep the normal at least slightly on the geometric side (cos ≥ 0.01).
    let cos = n.dot(ng);
    const MIN_COS: f32 = 0.01;
    if cos >= MIN_COS {
        n
    } else {
        (n + ng * (MIN_COS - cos)).try_normalize().unwrap_or(ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::{UvTransform, Wrap};

    /// A quad in the xy plane facing +z, `u` along +x and `v` along −y (glTF's layout).
    fn quad() -> ([Vec3; 3], [Vec2; 3]) {
        (
            [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            [
                Vec2::new(0.0, 1.0),
                Vec2::new(1.0, 1.0),
                Vec2::new(0.0, 0.0),
            ],
        )
    }

    fn constant_map(n: Vec3) -> (NormalMap, Vec<Texture>) {
        let c = (n * 0.5 + 0.5).to_array();
        let tex = Texture::new(
            1,
            1,
            vec![[c[0], c[1], c[2], 1.0]],
            Wrap::Repeat,
            Wrap::Repeat,
        )
        .unwrap();
        (
            NormalMap {
                texture: 0,
                scale: 1.0,
                uv_transform: UvTransform::IDENTITY,
            },
            vec![tex],
        )
    }

    #[test]
    fn tangent_follows_u_and_handedness_follows_the_mirror() {
        let (p, uv) = quad();
        let t = triangle_tangent(p, uv);
        assert!((t - Vec4::new(1.0, 0.0, 0.0, 1.0)).length() < 1e-6, "{t}");
        // u mirrored: the tangent turns round and the handedness flips.
        let mirrored = uv.map(|c| Vec2::new(1.0 - c.x, c.y));
        let t = triangle_tangent(p, mirrored);
        assert!((t - Vec4::new(-1.0, 0.0, 0.0, -1.0)).length() < 1e-6, "{t}");
        assert_eq!(triangle_tangent(p, [Vec2::ZERO; 3]), Vec4::ZERO);
    }

    #[test]
    fn map_x_tilts_toward_u_and_y_toward_up_in_the_image() {
        let (p, uv) = quad();
        let t = triangle_tangent(p, uv);
        let z = Vec3::Z;
        let s = 0.5f32.sqrt();
        let (map, tex) = constant_map(Vec3::new(s, 0.0, s));
        let n = perturb(&map, &tex, z, z, t, Vec2::splat(0.5));
        assert!((n - Vec3::new(s, 0.0, s)).length() < 0.01, "{n}");
        let (map, tex) = constant_map(Vec3::new(0.0, s, s));
        let n = perturb(&map, &tex, z, z, t, Vec2::splat(0.5));
        assert!((n - Vec3::new(0.0, s, s)).length() < 0.01, "{n}");
        // Mirrored uvs: the same texel means the same world tilt once the frame is mirrored.
        let mirrored = uv.map(|c| Vec2::new(1.0 - c.x, c.y));
        let tm = triangle_tangent(p, mirrored);
        let (map, tex) = constant_map(Vec3::new(s, 0.0, s));
        let n = perturb(&map, &tex, z, z, tm, Vec2::splat(0.5));
        assert!((n - Vec3::new(-s, 0.0, s)).length() < 0.01, "{n}");
    }

    #[test]
    fn scale_zero_keeps_the_normal_and_the_result_stays_above_the_surface() {
        let (p, uv) = quad();
        let t = triangle_tangent(p, uv);
        let z = Vec3::Z;
        let (mut map, tex) = constant_map(Vec3::new(1.0, 0.0, 0.0));
        map.scale = 0.0;
        assert!((perturb(&map, &tex, z, z, t, Vec2::ZERO) - z).length() < 1e-6);
        // A texel pointing below the surface (z < 0) is tilted back above it.
        let tex = vec![
            Texture::new(1, 1, vec![[1.0, 0.5, 0.0, 1.0]], Wrap::Repeat, Wrap::Repeat).unwrap(),
        ];
        map.scale = 1.0;
        let n = perturb(&map, &tex, z, z, t, Vec2::ZERO);
        assert!(n.dot(z) > 0.0 && (n.length() - 1.0).abs() < 1e-5, "{n}");
    }
}
