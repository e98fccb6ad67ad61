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

/// Decodes `bytes` (any format the image crate was built with) into a texture. With `srgb`
/// the colour channels are sRGB-decoded to linear (alpha never is). Values are clamped to
/// `[0, 1]` (textures are reflectances and coverage). Fails, saying why, for an unknown
/// format, a corrupt image, or one whose side exceeds [`MAX_TEXTURE_SIDE`] — the last read
/// from the header, before decoding.
pub fn decode(bytes: &[u8], srgb: bool, wrap_s: Wrap, wrap_t: Wrap) -> Result<Texture, String> {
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
    let img = reader
        .decode()
        .map_err(|e| format!("cannot decode the image: {e}"))?;
    let texels: Vec<[f32; 4]> = match &img {
        image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_) => img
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

    #[test]
    fn refuses_garbage_and_huge_images_from_the_header() {
        assert!(decode(b"not an image", true, Wrap::Repeat, Wrap::Repeat).is_err());
        // A 16385×1 image: refused from its header.
        let e = decode(&png(16385, 1, [0; 4]), true, Wrap::Repeat, Wrap::Repeat).unwrap_err();
        assert!(e.contains("16385×1"), "{e}");
    }
}
