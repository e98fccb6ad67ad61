//! Images on disk: linear RGB pixels to PNG (8-bit sRGB, exposed), OpenEXR or PFM (linear
//! 32-bit float, untouched), written atomically.
//!
//! The format follows the file's extension, case-insensitively: `.png`, `.exr`, `.pfm`.
//! Every file goes first to a temporary file beside the target (`.NAME.PID-N.tmp`), is flushed
//! and synced, and is then renamed over the target, so a failed or interrupted write never
//! leaves a partial image under the target's name; on an error the temporary file is removed.

use prism_math::Rgb;
use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use thiserror::Error;

/// The image file formats Prism writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ImageFormat {
    /// PNG, 8 bits per channel, sRGB-encoded after exposure and clamping.
    Png,
    /// OpenEXR, linear 32-bit float RGB (lossless ZIP compression), untouched by exposure.
    Exr,
    /// Portable Float Map, linear 32-bit float RGB little-endian, rows bottom to top,
    /// untouched by exposure.
    Pfm,
}

impl ImageFormat {
    /// Every supported format.
    pub const ALL: [ImageFormat; 3] = [ImageFormat::Png, ImageFormat::Exr, ImageFormat::Pfm];

    /// The file extension, lower case, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            ImageFormat::Png => "png",
            ImageFormat::Exr => "exr",
            ImageFormat::Pfm => "pfm",
        }
    }

    /// Whether the file keeps linear floats (exposure does not apply).
    pub fn is_linear(self) -> bool {
        !matches!(self, ImageFormat::Png)
    }

    /// The format of extension `ext` (without the dot, any case), if supported.
    pub fn from_extension(ext: &str) -> Option<ImageFormat> {
        ImageFormat::ALL
            .into_iter()
            .find(|f| ext.eq_ignore_ascii_case(f.extension()))
    }
}

impl fmt::Display for ImageFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ImageFormat::Png => "PNG",
            ImageFormat::Exr => "OpenEXR",
            ImageFormat::Pfm => "PFM",
        })
    }
}

/// The supported extensions as the error messages list them: `.png, .exr, .pfm`.
fn supported_list() -> String {
    ImageFormat::ALL
        .map(|f| format!(".{}", f.extension()))
        .join(", ")
}

/// Why an image (or another output file) could not be written. Every variant names the file.
#[derive(Debug, Error)]
pub enum OutputError {
    /// The path's extension names no supported format (or there is none).
    #[error(
        "{}: {}; supported image formats: {}",
        path.display(),
        match extension {
            Some(e) => format!("unsupported image extension \".{e}\""),
            None => "no file extension to choose the image format by".to_string(),
        },
        supported_list()
    )]
    UnsupportedFormat {
        /// The target file.
        path: PathBuf,
        /// Its extension, if it has one.
        extension: Option<String>,
    },
    /// The pixels do not describe a `width × height` image, or a parameter is out of range.
    #[error("{}: {reason}", path.display())]
    InvalidInput {
        /// The target file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Writing, syncing or renaming failed.
    #[error("{}: cannot write: {source}", path.display())]
    Io {
        /// The target file.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// The encoder of the format failed.
    #[error("{}: cannot encode {format}: {message}", path.display())]
    Encode {
        /// The target file.
        path: PathBuf,
        /// The format being written.
        format: ImageFormat,
        /// The encoder's message.
        message: String,
    },
}

/// The format `path`'s extension (case-insensitive) asks for; an [`OutputError::UnsupportedFormat`]
/// listing the supported ones otherwise. Cheap: call it before rendering.
pub fn image_format_for(path: &Path) -> Result<ImageFormat, OutputError> {
    let extension = path.extension().map(|e| e.to_string_lossy().into_owned());
    extension
        .as_deref()
        .and_then(ImageFormat::from_extension)
        .ok_or_else(|| OutputError::UnsupportedFormat {
            path: path.to_path_buf(),
            extension,
        })
}

/// The exact sRGB opto-electronic transfer function (IEC 61966-2-1) of a linear value in
/// `[0, 1]`: `12.92·x` below 0.0031308, else `1.055·x^(1/2.4) − 0.055`.
#[inline]
pub fn srgb_oetf(x: f32) -> f32 {
    if x < 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// One linear channel as an 8-bit sRGB code value: multiplied by `scale` (= 2^exposure),
/// clamped to `[0, 1]` (NaN counts as 0), encoded with [`srgb_oetf`], rounded to nearest.
#[inline]
pub fn to_srgb8(linear: f32, scale: f32) -> u8 {
    let x = linear * scale;
    let x = if x > 0.0 { x.min(1.0) } else { 0.0 }; // NaN and negatives → 0
    (srgb_oetf(x) * 255.0).round() as u8
}

/// Writes a `width × height` image of linear RGB `pixels` (row-major, row 0 at the top) to
/// `path`, in the format its extension names (see [`image_format_for`]).
///
/// `exposure` is in stops and applies to PNG only: each channel is multiplied by
/// `2^exposure` before clamping to `[0, 1]` and sRGB encoding (0 leaves values as they are,
/// +1 doubles them). EXR and PFM files keep the linear values bit for bit.
///
/// The write is atomic (a temporary file beside the target, then a rename); on error no file
/// is left behind, and an existing file at `path` is left untouched.
pub fn write_image(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Rgb],
    exposure: f32,
) -> Result<(), OutputError> {
    let format = image_format_for(path)?;
    let invalid = |reason: String| OutputError::InvalidInput {
        path: path.to_path_buf(),
        reason,
    };
    if width == 0 || height == 0 {
        return Err(invalid(format!(
            "cannot write an empty {width}×{height} image"
        )));
    }
    let expected = width as u64 * height as u64;
    if pixels.len() as u64 != expected {
        return Err(invalid(format!(
            "{} pixels given for a {width}×{height} image ({expected} expected)",
            pixels.len()
        )));
    }
    if !exposure.is_finite() {
        return Err(invalid(format!(
            "exposure {exposure} is not a finite number of stops"
        )));
    }
    let encode_error = |message: String| OutputError::Encode {
        path: path.to_path_buf(),
        format,
        message,
    };
    let (w, h) = (width as usize, height as usize);
    match format {
        ImageFormat::Png => {
            let scale = exposure.exp2();
            let bytes: Vec<u8> = pixels
                .iter()
                .flat_map(|p| p.to_array().map(|c| to_srgb8(c, scale)))
                .collect();
            write_file_atomically_with(path, encode_error, |out| {
                use image::ImageEncoder;
                image::codecs::png::PngEncoder::new(out)
                    .write_image(&bytes, width, height, image::ExtendedColorType::Rgb8)
                    .map_err(|e| e.to_string())
            })
        }
        ImageFormat::Exr => write_file_atomically_with(path, encode_error, |out| {
            use exr::prelude::*;
            let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
                let p = pixels[pos.y() * w + pos.x()];
                (p.r, p.g, p.b)
            });
            Image::from_encoded_channels((w, h), Encoding::SMALL_LOSSLESS, channels)
                .write()
                .to_buffered(out)
                .map_err(|e| e.to_string())
        }),
        ImageFormat::Pfm => write_file_atomically(path, |out| {
            write!(out, "PF\n{width} {height}\n-1.0\n")?;
            let mut row = Vec::with_capacity(w * 12);
            for y in (0..h).rev() {
                row.clear();
                for p in &pixels[y * w..(y + 1) * w] {
                    for c in p.to_array() {
                        row.extend_from_slice(&c.to_le_bytes());
                    }
                }
                out.write_all(&row)?;
            }
            Ok(())
        }),
    }
}

/// Writes `path` atomically: `write` fills a buffered temporary file beside it, which is then
/// flushed, synced and renamed over `path`. On any error the temporary file is removed and
/// `path` is untouched. For any output file (images, statistics).
pub fn write_file_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> Result<(), OutputError> {
    let io_error = |source: io::Error| OutputError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut temp = TempFile::create(path).map_err(io_error)?;
    write(&mut temp.writer).map_err(io_error)?;
    temp.commit().map_err(io_error)
}

/// [`write_file_atomically`] for writers whose errors are not `io::Error` (encoders):
/// `to_error` turns their message into an [`OutputError`].
fn write_file_atomically_with(
    path: &Path,
    to_error: impl FnOnce(String) -> OutputError,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<(), String>,
) -> Result<(), OutputError> {
    let io_error = |source: io::Error| OutputError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut temp = TempFile::create(path).map_err(io_error)?;
    write(&mut temp.writer).map_err(to_error)?;
    temp.commit().map_err(io_error)
}

/// A temporary file beside a target, removed on drop unless committed (renamed over the
/// target). Removal on drop covers errors and panics alike.
struct TempFile {
    writer: BufWriter<File>,
    temp_path: PathBuf,
    target: PathBuf,
    committed: bool,
}

/// Distinguishes temporary files of one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

impl TempFile {
    fn create(target: &Path) -> io::Result<Self> {
        let name = target.file_name().ok_or_else(|| {
            io::Error::new(io::ErrorKind::InvalidInput, "the path does not name a file")
        })?;
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp_name = format!(".{}.{}-{n}.tmp", name.to_string_lossy(), std::process::id());
        let temp_path = dir.join(temp_name);
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp_path)?;
        Ok(Self {
            writer: BufWriter::new(file),
            temp_path,
            target: target.to_path_buf(),
            committed: false,
        })
    }

    fn commit(mut self) -> io::Result<()> {
        self.writer.flush()?;
        self.writer.get_ref().sync_all()?;
        fs::rename(&self.temp_path, &self.target)?;
        self.committed = true;
        // Make the rename itself durable where the platform allows; failure here is harmless.
        #[cfg(unix)]
        if let Some(dir) = self.target.parent() {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_file(&self.temp_path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient(w: u32, h: u32) -> Vec<Rgb> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                Rgb::new(
                    x * 0.37 + 0.001,
                    y * 1.5e-3,
                    (x + y) * 1e5 + std::f32::consts::PI,
                )
            })
            .collect()
    }

    fn dir_entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    fn read_png(path: &Path) -> image::RgbImage {
        image::open(path).unwrap().to_rgb8()
    }

    #[test]
    fn format_follows_extension_case_insensitively() {
        assert_eq!(
            image_format_for(Path::new("a/b.png")).unwrap(),
            ImageFormat::Png
        );
        assert_eq!(
            image_format_for(Path::new("B.EXR")).unwrap(),
            ImageFormat::Exr
        );
        assert_eq!(
            image_format_for(Path::new("c.Pfm")).unwrap(),
            ImageFormat::Pfm
        );
        let e = image_format_for(Path::new("out.jpg"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("out.jpg") && e.contains(".jpg"), "{e}");
        assert!(
            e.contains(".png") && e.contains(".exr") && e.contains(".pfm"),
            "{e}"
        );
        let e = image_format_for(Path::new("noext"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("noext") && e.contains("no file extension"),
            "{e}"
        );
    }

    #[test]
    fn srgb_encoding_values() {
        assert_eq!(to_srgb8(0.0, 1.0), 0);
        assert_eq!(to_srgb8(1.0, 1.0), 255);
        assert_eq!(to_srgb8(0.5, 1.0), 188);
        assert_eq!(
            to_srgb8(0.002, 1.0),
            (0.002f32 * 12.92 * 255.0).round() as u8
        ); // linear part
        assert_eq!(to_srgb8(f32::NAN, 1.0), 0);
        assert_eq!(to_srgb8(-3.0, 1.0), 0);
        assert_eq!(to_srgb8(f32::INFINITY, 1.0), 255);
        // The two pieces meet (continuity at the threshold).
        let t = 0.003_130_8f32;
        assert!((12.92 * t - (1.055 * t.powf(1.0 / 2.4) - 0.055)).abs() < 1e-6);
    }

    #[test]
    fn png_values_exposure_and_clamping() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v.png");
        let px = [
            Rgb::new(0.5, 0.25, 0.0),
            Rgb::new(2.0, -1.0, 1.0),
            Rgb::new(0.214_041_14, 0.0, 0.0), // sRGB 0.5 exactly → 128
        ];
        write_image(&path, 3, 1, &px, 0.0).unwrap();
        let img = read_png(&path);
        assert_eq!(img.dimensions(), (3, 1));
        assert_eq!(img.get_pixel(0, 0).0, [188, 137, 0]);
        assert_eq!(img.get_pixel(1, 0).0, [255, 0, 255]); // clamped above and below
        assert_eq!(img.get_pixel(2, 0).0[0], 128);

        // +1 stop doubles: 0.25 renders as 0.5 did, 0.5 clamps to white.
        write_image(&path, 3, 1, &px, 1.0).unwrap();
        let img = read_png(&path);
        assert_eq!(img.get_pixel(0, 0).0, [255, 188, 0]);
        // −1 stop halves.
        write_image(
            &path,
            3,
            1,
            &[Rgb::splat(1.0), Rgb::splat(0.0), Rgb::splat(0.0)],
            -1.0,
        )
        .unwrap();
        assert_eq!(read_png(&path).get_pixel(0, 0).0, [188; 3]);
        assert_eq!(dir_entries(dir.path()), ["v.png"]);
    }

    #[test]
    fn png_rows_start_at_the_top() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rows.PNG");
        write_image(&path, 1, 2, &[Rgb::WHITE, Rgb::BLACK], 0.0).unwrap();
        let img = read_png(&path);
        assert_eq!(img.get_pixel(0, 0).0, [255; 3]);
        assert_eq!(img.get_pixel(0, 1).0, [0; 3]);
    }

    #[test]
    fn exr_round_trip_is_bit_exact_and_ignores_exposure() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("img.exr");
        let (w, h) = (7, 5);
        let px = gradient(w, h);
        write_image(&path, w, h, &px, 3.0).unwrap();
        let img = image::open(&path).unwrap().into_rgb32f();
        assert_eq!(img.dimensions(), (w, h));
        for y in 0..h {
            for x in 0..w {
                let got = img.get_pixel(x, y).0;
                let want = px[(y * w + x) as usize].to_array();
                assert_eq!(
                    got.map(f32::to_bits),
                    want.map(f32::to_bits),
                    "pixel ({x}, {y})"
                );
            }
        }
        assert_eq!(dir_entries(dir.path()), ["img.exr"]);
    }

    #[test]
    fn pfm_round_trip_with_bottom_to_top_rows() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("img.pfm");
        let (w, h) = (4u32, 3u32);
        let px = gradient(w, h);
        write_image(&path, w, h, &px, -2.0).unwrap();
        let bytes = fs::read(&path).unwrap();
        let header = b"PF\n4 3\n-1.0\n";
        assert_eq!(&bytes[..header.len()], header);
        let data = &bytes[header.len()..];
        assert_eq!(data.len(), (w * h * 12) as usize);
        let floats: Vec<f32> = data
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        for file_row in 0..h {
            let y = h - 1 - file_row; // first row in the file is the bottom of the image
            for x in 0..w {
                let i = ((file_row * w + x) * 3) as usize;
                let want = px[(y * w + x) as usize].to_array();
                assert_eq!(
                    [floats[i], floats[i + 1], floats[i + 2]].map(f32::to_bits),
                    want.map(f32::to_bits)
                );
            }
        }
    }

    #[test]
    fn unknown_extension_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("img.bmp");
        let err = write_image(&path, 1, 1, &[Rgb::WHITE], 0.0).unwrap_err();
        assert!(matches!(err, OutputError::UnsupportedFormat { .. }));
        assert!(dir_entries(dir.path()).is_empty());
    }

    #[test]
    fn bad_sizes_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("img.png");
        assert!(write_image(&path, 2, 2, &[Rgb::WHITE; 3], 0.0).is_err());
        assert!(write_image(&path, 0, 0, &[], 0.0).is_err());
        assert!(write_image(&path, 1, 1, &[Rgb::WHITE], f32::NAN).is_err());
        assert!(dir_entries(dir.path()).is_empty());
    }

    #[test]
    fn failing_write_leaves_no_file_and_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        for ext in ["png", "exr", "pfm"] {
            let path = dir.path().join("missing").join(format!("img.{ext}"));
            let err = write_image(&path, 1, 1, &[Rgb::WHITE], 0.0).unwrap_err();
            assert!(err.to_string().contains("missing"), "{err}");
            assert!(matches!(err, OutputError::Io { .. }));
        }
        // The target is a directory: the rename fails after the temp file was written.
        let target = dir.path().join("taken.pfm");
        fs::create_dir(&target).unwrap();
        assert!(write_image(&target, 1, 1, &[Rgb::WHITE], 0.0).is_err());
        assert_eq!(dir_entries(dir.path()), ["taken.pfm"]);
        assert!(dir_entries(&target).is_empty());
    }

    #[test]
    fn failing_writer_removes_temp_and_keeps_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("stats.json");
        fs::write(&path, "old").unwrap();
        let err = write_file_atomically(&path, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("stats.json") && err.to_string().contains("boom"));
        assert_eq!(dir_entries(dir.path()), ["stats.json"]);
        assert_eq!(fs::read_to_string(&path).unwrap(), "old");
        write_file_atomically(&path, |w| w.write_all(b"new")).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "new");
    }
}
