//! Linear images read back from disk (OpenEXR, PFM, Radiance HDR), for comparing renders
//! with references.

use prism_math::Rgb;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A linear RGB image, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height` pixels.
    pub pixels: Vec<Rgb>,
}

/// Why an image could not be read.
#[derive(Debug, Error)]
pub enum InputError {
    /// The file could not be read or decoded.
    #[error("{}: cannot read image: {reason}", path.display())]
    Unreadable {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The extension names no linear format Prism reads.
    #[error("{}: not a linear image (supported: .exr, .pfm, .hdr)", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
    },
}

/// Reads a linear image: `.exr` and `.hdr` through the `image` crate, `.pfm` by hand.
pub fn read_linear_image(path: &Path) -> Result<LinearImage, InputError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let unreadable = |reason: String| InputError::Unreadable {
        path: path.to_owned(),
        reason,
    };
    match ext.as_str() {
        "exr" | "hdr" => {
            let img = image::open(path)
                .map_err(|e| unreadable(e.to_string()))?
                .into_rgb32f();
            let (width, height) = img.dimensions();
            let pixels = img
                .pixels()
                .map(|p| Rgb::new(p.0[0], p.0[1], p.0[2]))
                .collect();
            Ok(LinearImage {
                width,
                height,
                pixels,
            })
        }
        "pfm" => {
            let bytes = std::fs::read(path).map_err(|e| unreadable(e.to_string()))?;
            parse_pfm(&bytes).map_err(unreadable)
        }
        _ => Err(InputError::Unsupported {
            path: path.to_owned(),
        }),
    }
}

/// Parses a colour Portable Float Map (`PF`, three header lines, rows bottom to top; the
/// sign of the scale says the byte order: negative is little-endian).
fn parse_pfm(bytes: &[u8]) -> Result<LinearImage, String> {
    let mut fields = Vec::new();
    let mut start = 0;
    // The header is three whitespace-separated tokens after "PF", ended by one whitespace byte.
    let mut pos = 0;
    while fields.len() < 4 && pos < bytes.len().min(256) {
        if bytes[pos].is_ascii_whitespace() {
            if pos > start {
                fields.push(String::from_utf8_lossy(&bytes[start..pos]).into_owned());
            }
            start = pos + 1;
        }
        pos += 1;
    }
    let [magic, w, h, scale] = fields.as_slice() else {
        return Err("truncated PFM header".into());
    };
    if magic != "PF" {
        return Err(format!("not a colour PFM (magic {magic:?})"));
    }
    let parse = |s: &str| s.parse::<u32>().map_err(|_| format!("bad PFM size {s:?}"));
    let (width, height) = (parse(w)?, parse(h)?);
    let scale: f32 = scale
        .parse()
        .map_err(|_| format!("bad PFM scale {scale:?}"))?;
    let n = width as usize * height as usize;
    let data = &bytes[start..];
    if data.len() != n * 12 {
        return Err(format!(
            "{} data bytes for {width}×{height} (need {})",
            data.len(),
            n * 12
        ));
    }
    let value = |i: usize| {
        let b: [u8; 4] = data[4 * i..4 * i + 4].try_into().expect("4 bytes");
        if scale < 0.0 {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    };
    let mut pixels = Vec::with_capacity(n);
    for y in (0..height as usize).rev() {
        for x in 0..width as usize {
            let i = 3 * (y * width as usize + x);
            pixels.push(Rgb::new(value(i), value(i + 1), value(i + 2)));
        }
    }
    Ok(LinearImage {
        width,
        height,
        pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pfm_round_trips_through_the_writer() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.pfm");
        let pixels: Vec<Rgb> = (0..6).map(|i| Rgb::new(i as f32, 0.5, -1.0)).collect();
        crate::write_image(&path, 3, 2, &pixels, 0.0).unwrap();
        let img = read_linear_image(&path).unwrap();
        assert_eq!((img.width, img.height), (3, 2));
        assert_eq!(img.pixels, pixels);
    }

    #[test]
    fn bad_files_are_errors() {
        assert!(parse_pfm(b"PF\n2 2\n-1.0\n1234").is_err());
        assert!(parse_pfm(b"Pf\n1 1\n-1.0\n123456789012").is_err());
        assert!(matches!(
            read_linear_image(Path::new("x.png")),
            Err(InputError::Unsupported { .. })
        ));
    }
}
