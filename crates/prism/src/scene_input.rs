//! Where the scene comes from: a file given on the command line, or the built-in scene.

use anyhow::Result;
use prism_scene::{LoadReport, Scene};
use std::path::Path;

/// The name the built-in scene goes by in messages and statistics.
pub const BUILTIN_NAME: &str = "<built-in>";

/// A scene ready to render, with its name and the loader's warnings.
pub struct SceneInput {
    /// The scene.
    pub scene: Scene,
    /// The file it came from, or [`BUILTIN_NAME`].
    pub name: String,
    /// What the loader wants the user to know.
    pub report: LoadReport,
}

/// [`load`] with the loader's options: the file's camera (`--camera N`; glTF), the frame
/// time and the shutter (`--time`, `--shutter`).
pub fn load_with(path: Option<&Path>, options: &prism_scene::LoadOptions) -> Result<SceneInput> {
    match path {
        Some(path) if *options != prism_scene::LoadOptions::default() => {
            let (scene, report) = prism_scene::load_with(path, options)?;
            Ok(SceneInput {
                scene,
                name: path.display().to_string(),
                report,
            })
        }
        None if options.camera.is_some() => anyhow::bail!("--camera needs a scene file"),
        None if options.time.is_some() || options.shutter.is_some() => {
            anyhow::bail!("--time and --shutter need a scene file")
        }
        _ => load(path),
    }
}

/// Loads `path`, or takes the built-in default scene when there is none. A loader error
/// already names the file, line and column, so it is passed on as it is.
pub fn load(path: Option<&Path>) -> Result<SceneInput> {
    Ok(match path {
        Some(path) => {
            let (scene, report) = prism_scene::load(path)?;
            SceneInput {
                scene,
                name: path.display().to_string(),
                report,
            }
        }
        None => SceneInput {
            scene: prism_scene::builtin_default(),
            name: BUILTIN_NAME.to_string(),
            report: LoadReport::default(),
        },
    })
}
