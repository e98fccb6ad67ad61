//! Texture lookups: glTF wrap modes, bilinear filtering, textured albedo and alpha masks.

use prism_core::{
    Albedo, CoreError, EmissiveTexture, Environment, Material, MetallicRoughnessMap, Texture, Wrap,
};
use prism_math::{Rgb, Vec2, Vec3};

/// A continuous texel coordinate `x` (texel centres at `i + ½`) wrapped onto `0..n`:
/// the two texels to blend and the weight of the second.
#[inline]
fn wrap_pair(x: f32, n: u32, wrap: Wrap) -> (u32, u32, f32) {
    let x = x - 0.5;
    let i0 = x.floor();
    let f = x - i0;
    let n_i = n as i64;
    // Texel indices far outside the texture are reduced first, so that huge coordinates
    // cannot overflow; `as i64` saturates and NaN becomes 0.
    let i0 = i0 as i64;
    let map = |i: i64| -> u32 {
        let j = match wrap {
            Wrap::Repeat => i.rem_euclid(n_i),
            Wrap::Clamp => i.clamp(0, n_i - 1),
            Wrap::MirroredRepeat => {
                let period = i.rem_euclid(2 * n_i);
                if period < n_i {
                    period
                } else {
                    2 * n_i - 1 - period
                }
            }
        };
        j as u32
    };
    (map(i0), map(i0.saturating_add(1)), f)
}

/// The texture's RGBA at `uv`, bilinearly interpolated between the four nearest texels,
/// with the texture's wrap modes. `v = 0` is the first row.
pub fn sample(texture: &Texture, uv: Vec2) -> [f32; 4] {
    let (w, h) = (texture.width(), texture.height());
    let (x0, x1, fx) = wrap_pair(uv.x * w as f32, w, texture.wrap_s);
    let (y0, y1, fy) = wrap_pair(uv.y * h as f32, h, texture.wrap_t);
    let (fx, fy) = if fx.is_finite() && fy.is_finite() {
        (fx, fy)
    } else {
        (0.0, 0.0)
    };
    let lerp = |a: [f32; 4], b: [f32; 4], t: f32| -> [f32; 4] {
        std::array::from_fn(|i| a[i] + (b[i] - a[i]) * t)
    };
    let top = lerp(texture.texel(x0, y0), texture.texel(x1, y0), fx);
    let bottom = lerp(texture.texel(x0, y1), texture.texel(x1, y1), fx);
    lerp(top, bottom, fy)
}

/// The reflectance of `albedo` at world point `p` with surface coordinates `uv`. Always
/// inlined into the shading code, which waits for it.
#[inline(always)]
pub fn albedo(albedo: &Albedo, p: Vec3, uv: Vec2, textures: &[Texture]) -> Rgb {
    match *albedo {
        Albedo::Texture {
            texture,
            factor,
            uv_transform,
            ..
        } => {
            let t = sample(&textures[texture as usize], uv_transform.apply(uv));
            factor * Rgb::new(t[0], t[1], t[2])
        }
        _ => albedo.at(p),
    }
}

/// The specularity and perceptual roughness of a partially specular material at surface
/// coordinates `uv`: read from its metallic-roughness map when it has one
/// ([`MetallicRoughnessMap::specular`] of the bilinear texel), else its own `specularity` and
/// `roughness` unchanged.
#[inline]
pub fn specular(
    specularity: f32,
    roughness: f32,
    map: Option<&MetallicRoughnessMap>,
    uv: Vec2,
    textures: &[Texture],
) -> (f32, f32) {
    match map {
        None => (specularity, roughness),
        Some(map) => map.specular(sample(
            &textures[map.texture as usize],
            map.uv_transform.apply(uv),
        )),
    }
}

/// The texel of an emissive texture at surface coordinates `uv`, as the factor that
/// multiplies the material's emission.
#[inline]
pub fn emissive(map: &EmissiveTexture, uv: Vec2, textures: &[Texture]) -> Rgb {
    let t = sample(&textures[map.texture as usize], map.uv_transform.apply(uv));
    Rgb::new(t[0], t[1], t[2])
}

/// Whether `material` exists at surface coordinates `uv` under its alpha mask (always true
/// for a material without one). For the traversal-time alpha test.
pub fn alpha_covered(material: &Material, uv: Vec2, textures: &[Texture]) -> bool {
    let albedo = match material {
        Material::Diffuse { albedo } | Material::PartialSpecular { albedo, .. } => albedo,
        _ => return true,
    };
    match *albedo {
        Albedo::Texture {
            texture,
            uv_transform,
            alpha: Some(mask),
            ..
        } => {
            let t = sample(&textures[texture as usize], uv_transform.apply(uv));
            mask.factor * t[3] >= mask.cutoff
        }
        _ => true,
    }
}

/// A texture's texels are finite and ≥ 0 (an environment map may hold any such radiance;
/// textures used as reflectance are held to `[0, 1]` by [`references`]).
pub fn validate(index: usize, texture: &Texture) -> Result<(), CoreError> {
    if let Some(i) = texture
        .texels()
        .iter()
        .position(|t| !t.iter().all(|c| c.is_finite() && *c >= 0.0))
    {
        return Err(CoreError::InvalidTexture {
            texture: Some(index),
            reason: format!(
                "texel {i} is {:?}; texels must be finite and ≥ 0",
                texture.texels()[i]
            ),
        });
    }
    Ok(())
}

/// Every textured albedo, metallic-roughness map, emissive texture (`emissive`, by material)
/// and the environment map name a texture that exists, and the textures used as reflectance
/// (albedo, coverage, metallic and roughness, emission factor) hold values in `[0, 1]`.
pub fn references(
    materials: &[Material],
    emissive: &[Option<EmissiveTexture>],
    environment: &Environment,
    textures: &[Texture],
) -> Result<(), CoreError> {
    let texture_count = textures.len();
    let missing = |texture: u32, user: String| CoreError::InvalidTexture {
        texture: Some(texture as usize),
        reason: format!("{user} uses it, but only {texture_count} textures are set"),
    };
    let mut reflectance = vec![false; texture_count];
    for (m, material) in materials.iter().enumerate() {
        if let Material::Diffuse {
            albedo: Albedo::Texture { texture, .. },
        }
        | Material::PartialSpecular {
            albedo: Albedo::Texture { texture, .. },
            ..
        } = material
        {
            match reflectance.get_mut(*texture as usize) {
                Some(r) => *r = true,
                None => return Err(missing(*texture, format!("material {m}"))),
            }
        }
        if let Material::PartialSpecular {
            metallic_roughness: Some(map),
            ..
        } = material
        {
            match reflectance.get_mut(map.texture as usize) {
                Some(r) => *r = true,
                None => {
                    return Err(missing(
                        map.texture,
                        format!("the metallic-roughness map of material {m}"),
                    ));
                }
            }
        }
    }
    for (m, map) in emissive.iter().enumerate() {
        if let Some(map) = map {
            match reflectance.get_mut(map.texture as usize) {
                Some(r) => *r = true,
                None => {
                    return Err(missing(
                        map.texture,
                        format!("the emissive texture of material {m}"),
                    ));
                }
            }
        }
    }
    if let Environment::Map { texture, .. } = environment
        && *texture as usize >= texture_count
    {
        return Err(missing(*texture, "the environment".into()));
    }
    for (index, used) in reflectance.into_iter().enumerate() {
        let texels = textures[index].texels();
        if used && let Some(i) = texels.iter().position(|t| t.iter().any(|c| *c > 1.0)) {
            return Err(CoreError::InvalidTexture {
                texture: Some(index),
                reason: format!(
                    "texel {i} is {:?}; a texture used as reflectance must lie in [0, 1]",
                    texels[i]
                ),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::{AlphaMask, UvTransform};

    fn tex(wrap: Wrap) -> Texture {
        // 2×1: black, white.
        Texture::new(2, 1, vec![[0.0, 0.0, 0.0, 0.0], [1.0; 4]], wrap, wrap).unwrap()
    }

    #[test]
    fn bilinear_at_texel_centres_and_between() {
        let t = tex(Wrap::Clamp);
        assert_eq!(sample(&t, Vec2::new(0.25, 0.5))[0], 0.0);
        assert_eq!(sample(&t, Vec2::new(0.75, 0.5))[0], 1.0);
        assert!((sample(&t, Vec2::new(0.5, 0.5))[0] - 0.5).abs() < 1e-6);
        // Clamp: beyond the edge stays at the edge texel.
        assert_eq!(sample(&t, Vec2::new(1.7, 0.5))[0], 1.0);
        assert_eq!(sample(&t, Vec2::new(-3.0, 0.5))[0], 0.0);
    }

    #[test]
    fn wrap_modes() {
        let r = tex(Wrap::Repeat);
        assert_eq!(sample(&r, Vec2::new(1.25, 0.0))[0], 0.0);
        assert_eq!(sample(&r, Vec2::new(-0.25, 0.0))[0], 1.0);
        // Between the last and the first texel, repeat blends them.
        assert!((sample(&r, Vec2::new(1.0, 0.0))[0] - 0.5).abs() < 1e-6);
        let m = tex(Wrap::MirroredRepeat);
        // The second copy is mirrored: u in (1, 2) reads white first.
        assert_eq!(sample(&m, Vec2::new(1.25, 0.0))[0], 1.0);
        assert_eq!(sample(&m, Vec2::new(1.75, 0.0))[0], 0.0);
        // Absurd coordinates neither panic nor give NaN.
        for u in [f32::NAN, f32::INFINITY, -1e30, 1e30] {
            assert!(sample(&m, Vec2::new(u, u))[0].is_finite());
        }
    }

    #[test]
    fn albedo_and_alpha() {
        let textures = [tex(Wrap::Clamp)];
        let a = Albedo::Texture {
            texture: 0,
            factor: Rgb::new(0.5, 1.0, 1.0),
            uv_transform: UvTransform::IDENTITY,
            alpha: Some(AlphaMask {
                factor: 1.0,
                cutoff: 0.5,
            }),
        };
        let c = albedo(&a, Vec3::ZERO, Vec2::new(0.75, 0.5), &textures);
        assert_eq!(c, Rgb::new(0.5, 1.0, 1.0));
        let m = Material::Diffuse { albedo: a };
        assert!(alpha_covered(&m, Vec2::new(0.75, 0.5), &textures));
        assert!(!alpha_covered(&m, Vec2::new(0.25, 0.5), &textures));
        let env = Environment::default();
        assert!(references(&[m], &[], &env, &textures).is_ok());
        assert!(references(&[m], &[], &env, &[]).is_err());
        // HDR texels are fine for the environment, not for a reflectance.
        let hdr =
            [Texture::new(1, 1, vec![[4.0, 2.0, 1.0, 1.0]], Wrap::Clamp, Wrap::Clamp).unwrap()];
        assert!(validate(0, &hdr[0]).is_ok());
        let sky = Environment::Map {
            texture: 0,
            scale: Rgb::WHITE,
        };
        assert!(references(&[], &[], &sky, &hdr).is_ok());
        assert!(references(&[m], &[], &sky, &hdr).is_err());
        assert!(references(&[], &[], &sky, &[]).is_err());
    }
}
