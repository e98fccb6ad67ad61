//! Loading a scene from a file: the size limit, reading, and choosing the loader by extension.

use crate::error::{LoadReport, SceneError};
use crate::scene::Scene;
use crate::source_map::LineIndex;
use crate::toml_loader::parse_toml;
use std::io::Read;
use std::path::Path;

/// The largest scene file [`load`] reads: 256 MiB. Larger files are refused before any of
/// them is read.
pub const MAX_SCENE_FILE_BYTES: u64 = 256 * 1024 * 1024;

/// The file extensions [`load`] understands (compared ignoring case), without the dot.
pub const SUPPORTED_EXTENSIONS: [&str; 5] = ["toml", "gltf", "glb", "obj", "ply"];

/// Choices a caller makes about how a file becomes a scene.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadOptions {
    /// Which of the file's cameras to use (glTF; counted from 0 in the order the default
    /// scene's nodes reach them, as `prism info` lists them). `None`: the first perspective
    /// camera.
    pub camera: Option<usize>,
    /// The frame time T, seconds, at which glTF animations are shown (`prism render --time`).
    /// With neither this nor `shutter`, animations are ignored and the scene is at rest.
    pub time: Option<f32>,
    /// The shutter `[open, close]`, seconds relative to the frame time (`prism render
    /// --shutter`): glTF animations are sampled into motion keys over `[T + open, T + close]`
    /// and the camera's shutter is that interval. `None`: the instant T, no motion blur.
    pub shutter: Option<[f32; 2]>,
}

/// The scene [`builtin_default`] returns, `scenes/whitted-classic.toml` compiled in.
const WHITTED_CLASSIC: &str = include_str!("../../../scenes/whitted-classic.toml");

/// Loads the scene in `path`, choosing the format by the file's extension: `.toml` is
/// Prism's native format (`docs/scene-format.md`). Other extensions are refused with a
/// [`SceneError::Invalid`] that lists the supported ones; unreadable files give
/// [`SceneError::Io`]; files over [`MAX_SCENE_FILE_BYTES`] are refused before reading.
pub fn load(path: &Path) -> Result<(Scene, LoadReport), SceneError> {
    load_with(path, &LoadOptions::default())
}

/// [`load`] with options. `.gltf`/`.glb` are glTF 2.0, `.obj` Wavefront OBJ (with its MTL
/// files), `.ply` the Stanford polygon format; every file is read whole, under
/// [`MAX_SCENE_FILE_BYTES`].
///
/// [`LoadOptions::time`] and [`LoadOptions::shutter`] apply to every format: with a shutter
/// the camera's shutter becomes `[T + open, T + close]` (replacing a TOML `[camera] shutter`);
/// with only a time, a scene with motion is shown at the instant `T` (shutter `[T, T]`).
pub fn load_with(path: &Path, options: &LoadOptions) -> Result<(Scene, LoadReport), SceneError> {
    let invalid = |message: String| SceneError::Invalid {
        path: path.to_owned(),
        line: None,
        column: None,
        message,
    };
    let time = options.time.unwrap_or(0.0);
    if !time.is_finite() {
        return Err(invalid(format!(
            "the frame time must be finite, got {time}"
        )));
    }
    if let Some([open, close]) = options.shutter
        && !(open.is_finite() && close.is_finite() && open <= close)
    {
        return Err(invalid(format!(
            "the shutter must be finite with open ≤ close, got [{open}, {close}]"
        )));
    }
    let (mut scene, report) = load_at_depth(path, options, 0)?;
    match (options.shutter, options.time) {
        (Some([open, close]), _) => {
            scene.camera = scene.camera.with_shutter(time + open, time + close);
        }
        (None, Some(t)) if !scene.motion.is_empty() => {
            scene.camera = scene.camera.with_shutter(t, t);
        }
        _ => {}
    }
    Ok((scene, report))
}

/// Loads a file named by an `[[include]]` of a file `depth − 1` includes deep.
pub(crate) fn load_nested(path: &Path, depth: u32) -> Result<(Scene, LoadReport), SceneError> {
    load_at_depth(path, &LoadOptions::default(), depth)
}

fn load_at_depth(
    path: &Path,
    options: &LoadOptions,
    depth: u32,
) -> Result<(Scene, LoadReport), SceneError> {
    let invalid = |message: String| SceneError::Invalid {
        path: path.to_owned(),
        line: None,
        column: None,
        message,
    };
    let supported = SUPPORTED_EXTENSIONS.map(|e| format!(".{e}")).join(", ");
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match extension.as_deref() {
        Some("toml") => {}
        Some("gltf" | "glb") => {
            return crate::gltf_loader::load_gltf(path, &read_bytes(path)?, options);
        }
        Some("obj") => return crate::obj_loader::load_obj(path, &read_bytes(path)?),
        Some("ply") => return crate::ply_loader::load_ply(path, &read_bytes(path)?),
        Some(other) => {
            return Err(invalid(format!(
                "the .{other} scene format is not supported (yet); supported: {supported}"
            )));
        }
        None => {
            return Err(invalid(format!(
                "cannot tell the scene format: the file name has no extension; supported: \
                 {supported}"
            )));
        }
    }
    let text = read_text(path)?;
    crate::toml_loader::parse_toml_nested(&text, path, depth)
}

/// Prism's default scene: the `whitted_classic` reference scene of `shared/refs`
/// (`scenes/whitted-classic.toml`, compiled in). Never fails; a unit test parses it.
pub fn builtin_default() -> Scene {
    match parse_toml(WHITTED_CLASSIC, Path::new("<built-in whitted-classic>")) {
        Ok((scene, _)) => scene,
        // Unreachable: `builtin_default_parses_without_warnings` parses this very text.
        Err(e) => panic!("the built-in scene is invalid (a bug in Prism): {e}"),
    }
}

/// Reads `path` as UTF-8 text of at most [`MAX_SCENE_FILE_BYTES`].
fn read_text(path: &Path) -> Result<String, SceneError> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let prefix = std::str::from_utf8(&e.as_bytes()[..valid]).unwrap_or("");
        let (line, column) = LineIndex::new(prefix).locate(valid);
        SceneError::Invalid {
            path: path.to_owned(),
            line: Some(line),
            column: Some(column),
            message: "the file is not UTF-8 text (TOML files must be UTF-8)".to_owned(),
        }
    })
}

/// Reads all of `path`, at most [`MAX_SCENE_FILE_BYTES`] (refused before reading when the
/// file says it is larger).
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, SceneError> {
    let io = |source| SceneError::Io {
        path: path.to_owned(),
        source,
    };
    let too_big = |len: u64| SceneError::Invalid {
        path: path.to_owned(),
        line: None,
        column: None,
        message: format!(
            "the file is {:.1} MiB, over the {} MiB limit for scene files",
            len as f64 / (1024.0 * 1024.0),
            MAX_SCENE_FILE_BYTES / (1024 * 1024)
        ),
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    if len > MAX_SCENE_FILE_BYTES {
        return Err(too_big(len));
    }
    // `take` also guards against files that grow, or report no length (pipes, devices).
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(MAX_SCENE_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_SCENE_FILE_BYTES {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_default_parses_without_warnings() {
        let (scene, report) =
            parse_toml(WHITTED_CLASSIC, Path::new("<built-in whitted-classic>")).unwrap();
        assert!(report.warnings.is_empty(), "{:?}", report.warnings);
        assert_eq!(scene, builtin_default());
    }

    #[test]
    fn loads_a_toml_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.TOML");
        std::fs::write(&path, WHITTED_CLASSIC).unwrap();
        let (scene, _) = load(&path).unwrap();
        assert_eq!(scene, builtin_default());
    }

    #[test]
    fn unsupported_extension_lists_supported_formats() {
        let err = load(Path::new("model.fbx")).unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with("model.fbx: "), "{msg}");
        assert!(
            msg.contains(".fbx scene format is not supported (yet)"),
            "{msg}"
        );
        assert!(
            msg.contains("supported: .toml, .gltf, .glb, .obj, .ply"),
            "{msg}"
        );
    }

    #[test]
    fn missing_extension_is_an_error() {
        let msg = load(Path::new("scene")).unwrap_err().to_string();
        assert!(
            msg.contains("no extension") && msg.contains(".toml"),
            "{msg}"
        );
    }

    #[test]
    fn missing_file_is_an_io_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("absent.toml");
        match load(&path) {
            Err(SceneError::Io { path: p, .. }) => assert_eq!(p, path),
            other => panic!("expected Io, got {other:?}"),
        }
    }

    #[test]
    fn directory_is_an_io_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("d.toml");
        std::fs::create_dir(&path).unwrap();
        assert!(matches!(load(&path), Err(SceneError::Io { .. })));
    }

    #[test]
    fn oversized_file_is_refused_before_reading() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.toml");
        let file = std::fs::File::create(&path).unwrap();
        // A sparse file: no disk space used, and nothing of it may be read.
        file.set_len(MAX_SCENE_FILE_BYTES + 1).unwrap();
        let msg = load(&path).unwrap_err().to_string();
        assert!(msg.contains("over the 256 MiB limit"), "{msg}");
    }

    #[test]
    fn non_utf8_file_names_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("latin1.toml");
        std::fs::write(&path, b"# ok\nbackground = [0, 0, 0] # caf\xe9\n").unwrap();
        match load(&path) {
            Err(SceneError::Invalid {
                line,
                column,
                message,
                ..
            }) => {
                assert_eq!((line, column), (Some(2), Some(29)));
                assert!(message.contains("UTF-8"), "{message}");
            }
            other => panic!("expected Invalid, got {other:?}"),
        }
    }
}
