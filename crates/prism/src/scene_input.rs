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

/// [`load`] with a choice of the file's camera (`--camera N`; glTF).
pub fn load_with(path: Option<&Path>, camera: Option<usize>) -> Result<SceneInput> {
    match (path, camera) {
        (Some(path), Some(_)) => {
            let options = prism_scene::LoadOptions { camera };
            let (scene, report) = prism_scene::load_with(path, &options)?;
            Ok(SceneInput {
                scene,
                name: path.display().to_string(),
                report,
            })
        }
        (None, Some(_)) => anyhow::bail!("--camera needs a scene file"),
        (_, None) => load(path),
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
