//! Decoding image files (PNG, JPEG, Radiance HDR, OpenEXR) into core textures, with the size
//! limit checked from the header before any texel is decoded, and sRGB decoding.

use prism_core::{MAX_TEXTURE_SIDE, Rgb, Texture, Wrap};
use std::io::Cursor;

/// The most bytes one decoded image may take while decoding (the image crate's limit).
const MAX_DECODE_BYTES: u64 = 2 * 1024 * 1024 * 1024;

/// The sRGB transfer function's inverse: an encoded value in `[0, 1]` to linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Decodes `bytes` into an image, refusing an unknown format, a corrupt image, or one whose
/// side exceeds [`MAX_TEXTURE_SIDE`] — the last read from the header, before decoding.
fn decode_image(bytes: &[u8]) -> Result<image::DynamicImage, String> {
    let reader = image::ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("cannot read the image: {e}"))?;
    if reader.format().is_none() {
        return Err("the image format is not recognised (Prism reads PNG, JPEG, HDR, EXR)".into());
    }
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| format!("cannot read the image header: {e}"))?;
    Texture::check_size(w, h).map_err(|_| {
        format!("the image is {w}×{h}; textures may be at most {MAX_TEXTURE_SIDE} texels a side")
    })?;
    let mut reader = image::ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("cannot read the image: {e}"))?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_TEXTURE_SIDE);
    limits.max_image_height = Some(MAX_TEXTURE_SIDE);
    limits.max_alloc = Some(MAX_DECODE_BYTES);
    reader.limits(limits);
    reader
        .decode()
        .map_err(|e| format!("cannot decode the image: {e}"))
}

/// Whether the image holds floating-point (linear, high dynamic range) channels.
fn is_float(img: &image::DynamicImage) -> bool {
    matches!(
        img,
        image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_)
    )
}

/// Decodes `bytes` as an environment map of radiance: floating-point images (Radiance HDR,
/// OpenEXR) keep their linear values, which must be finite and ≥ 0; 8- and 16-bit images are
/// read as sRGB. `u` repeats (the map wraps around the vertical axis), `v` is clamped at the
/// poles. Fails, saying why and at which texel, like [`decode`].
pub fn decode_radiance(bytes: &[u8]) -> Result<Texture, String> {
    let img = decode_image(bytes)?;
    if !is_float(&img) {
        return decode(bytes, true, Wrap::Repeat, Wrap::Clamp);
    }
    let (w, h) = (img.width(), img.height());
    let texels: Vec<[f32; 4]> = img
        .to_rgb32f()
        .pixels()
        .map(|p| [p.0[0], p.0[1], p.0[2], 1.0])
        .collect();
    if let Some(i) = texels
        .iter()
        .position(|t| !t.iter().all(|c| c.is_finite() && *c >= 0.0))
    {
        let [r, g, b, _] = texels[i];
        return Err(format!(
            "texel ({}, {}) is [{r}, {g}, {b}]; radiance must be finite and ≥ 0",
            i as u32 % w,
            i as u32 / w
        ));
    }
    Texture::new(w, h, texels, Wrap::Repeat, Wrap::Clamp).map_err(|e| e.to_string())
}

/// Decodes `bytes` (any format the image crate was built with) into a texture. With `srgb`
/// the colour channels are sRGB-decoded to linear (alpha never is). Values are clamped to
/// `[0, 1]` (textures are reflectances and coverage). Fails, saying why, for an unknown
/// format, a corrupt image, or one whose side exceeds [`MAX_TEXTURE_SIDE`] — the last read
/// from the header, before decoding.
pub fn decode(bytes: &[u8], srgb: bool, wrap_s: Wrap, wrap_t: Wrap) -> Result<Texture, String> {
    let img = decode_image(bytes)?;
    let (w, h) = (img.width(), img.height());
    let texels: Vec<[f32; 4]> = match &img {
        _ if is_float(&img) => img
            .to_rgba32f()
            .pixels()
            .map(|p| {
                p.0.map(|c| {
                    if c.is_finite() {
                        c.clamp(0.0, 1.0)
                    } else {
                        0.0
                    }
                })
            })
            .collect(),
        _ if img.color().bytes_per_pixel() / img.color().channel_count().max(1) > 1 => {
            let decode = |c: f32| if srgb { srgb_to_linear(c) } else { c };
            img.to_rgba32f()
                .pixels()
                .map(|p| {
                    let [r, g, b, a] = p.0.map(|c| c.clamp(0.0, 1.0));
                    [decode(r), decode(g), decode(b), a]
                })
                .collect()
        }
        _ => {
            let lut: [f32; 256] = std::array::from_fn(|i| {
                let c = i as f32 / 255.0;
                if srgb { srgb_to_linear(c) } else { c }
            });
            img.to_rgba8()
                .pixels()
                .map(|p| {
                    let [r, g, b, a] = p.0;
                    [
                        lut[r as usize],
                        lut[g as usize],
                        lut[b as usize],
                        a as f32 / 255.0,
                    ]
                })
                .collect()
        }
    };
    Texture::new(w, h, texels, wrap_s, wrap_t).map_err(|e| e.to_string())
}

/// Checks that `bytes` decode as an image Prism could use (format, size limit, complete
/// data) without converting the texels: for images a scene does not use.
pub fn check(bytes: &[u8]) -> Result<(), String> {
    let reader = image::ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("cannot read the image: {e}"))?;
    if reader.format().is_none() {
        return Err("the image format is not recognised (Prism reads PNG, JPEG, HDR, EXR)".into());
    }
    let mut reader = reader;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_TEXTURE_SIDE);
    limits.max_image_height = Some(MAX_TEXTURE_SIDE);
    limits.max_alloc = Some(MAX_DECODE_BYTES);
    reader.limits(limits);
    reader
        .decode()
        .map(drop)
        .map_err(|e| format!("cannot decode the image: {e}"))
}

/// The mean RGB of a texture's texels (for materials that take one colour where the file
/// gives a texture).
pub fn mean_rgb(texture: &Texture) -> Rgb {
    let n = texture.texels().len().max(1) as f64;
    let mut sum = [0.0f64; 3];
    for t in texture.texels() {
        for i in 0..3 {
            sum[i] += t[i] as f64;
        }
    }
    Rgb::new(
        (sum[0] / n) as f32,
        (sum[1] / n) as f32,
        (sum[2] / n) as f32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(w: u32, h: u32, rgba: [u8; 4]) -> Vec<u8> {
        let img = image::RgbaImage::from_pixel(w, h, image::Rgba(rgba));
        let mut out = Vec::new();
        img.write_to(&mut Cursor::new(&mut out), image::ImageFormat::Png)
            .unwrap();
        out
    }

    #[test]
    fn decodes_srgb_png_to_linear() {
        let t = decode(
            &png(2, 3, [255, 188, 0, 128]),
            true,
            Wrap::Repeat,
            Wrap::Clamp,
        )
        .unwrap();
        assert_eq!((t.width(), t.height()), (2, 3));
        let [r, g, b, a] = t.texel(1, 2);
        assert_eq!((r, b), (1.0, 0.0));
        assert!((g - 0.5029).abs() < 1e-3, "{g}");
        assert!((a - 128.0 / 255.0).abs() < 1e-6);
        let lin = decode(
            &png(1, 1, [188, 0, 0, 255]),
            false,
            Wrap::Repeat,
            Wrap::Repeat,
        )
        .unwrap();
        assert!((lin.texel(0, 0)[0] - 188.0 / 255.0).abs() < 1e-6);
    }

    /// A Radiance HDR file of `w × h` texels from `f(x, y)`.
    pub(crate) fn hdr(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> Vec<u8> {
        let img = image::Rgb32FImage::from_fn(w, h, |x, y| image::Rgb(f(x, y)));
        let mut out = Vec::new();
        image::DynamicImage::ImageRgb32F(img)
            .write_to(&mut Cursor::new(&mut out), image::ImageFormat::Hdr)
            .unwrap();
        out
    }

    #[test]
    fn radiance_maps_keep_their_dynamic_range() {
        let t = decode_radiance(&hdr(4, 2, |x, y| [x as f32 * 10.0, y as f32, 0.5])).unwrap();
        assert_eq!((t.width(), t.height()), (4, 2));
        assert_eq!((t.wrap_s, t.wrap_t), (Wrap::Repeat, Wrap::Clamp));
        let [r, g, b, a] = t.texel(3, 1);
        assert!((r - 30.0).abs() < 0.2 && (g - 1.0).abs() < 0.01, "{r} {g}");
        assert!((b - 0.5).abs() < 0.01 && a == 1.0);
        // An sRGB PNG is read as a (low dynamic range) map.
        let ldr = decode_radiance(&png(1, 1, [255, 0, 0, 255])).unwrap();
        assert_eq!(ldr.texel(0, 0)[0], 1.0);
        assert!(decode_radiance(b"#?RADIANCE\ngarbage").is_err());
        // OpenEXR can hold what radiance cannot be.
        for bad in [f32::NAN, -1.0] {
            let img = image::Rgb32FImage::from_fn(3, 2, |x, y| {
                image::Rgb(if (x, y) == (2, 1) {
                    [0.0, bad, 0.0]
                } else {
                    [1.0; 3]
                })
            });
            let mut exr = Vec::new();
            image::DynamicImage::ImageRgb32F(img)
                .write_to(&mut Cursor::new(&mut exr), image::ImageFormat::OpenExr)
                .unwrap();
            let e = decode_radiance(&exr).unwrap_err();
            assert!(
                e.contains("texel (2, 1)") && e.contains("finite and ≥ 0"),
                "{e}"
            );
        }
        let e = decode_radiance(&png(16385, 1, [0; 4])).unwrap_err();
        assert!(e.contains("16385×1"), "{e}");
    }

    #[test]
    fn refuses_garbage_and_huge_images_from_the_header() {
        assert!(decode(b"not an image", true, Wrap::Repeat, Wrap::Repeat).is_err());
        // A 16385×1 image: refused from its header.
        let e = decode(&png(16385, 1, [0; 4]), true, Wrap::Repeat, Wrap::Repeat).unwrap_err();
        assert!(e.contains("16385×1"), "{e}");
    }
}
