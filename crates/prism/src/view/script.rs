//! Viewer scripts: camera moves and key presses by frame, for tests and demos.
//!
//! One command per line, `FRAME COMMAND ARGUMENTS…`; `#` starts a comment. Commands of frame
//! F run, in file order, before frame F is rendered (frames count from 0):
//!
//! | command | effect |
//! |---|---|
//! | `key NAME` | a key press, as in the window (`W`, `Tab`, `F12`, `Shift+F12`, `1`, …); a movement key moves for 0.1 s |
//! | `move X Y Z` | move the camera in its own frame: X right, Y up, Z backward (scene units) |
//! | `turn YAW PITCH` | turn right / up by degrees (in orbit mode: swing around the centre) |
//! | `fov DEGREES` | set the vertical field of view |
//! | `look-at PX PY PZ TX TY TZ [FOV]` | put the camera at P looking at T, up +Y (as a scene file) |
//! | `orbit on\|off` | orbit mode |
//! | `integrator NAME` | switch integrator or debug view (`prism render --integrator` names) |
//! | `aperture R` | set the lens's aperture radius (scene units; 0 = pinhole) |
//! | `focus D` | set the focus distance along the view axis (scene units, > 0) |
//! | `click X Y [ctrl]` | a left click on pixel (X, Y): focus there; with `ctrl`, explain the pixel (tree drawn, text on stdout) |
//! | `resize W H` | change the resolution (the window too) |
//! | `save FILE` | write the current image (.png, .exr, .pfm) |
//! | `grab FILE` | write the picture as shown, with overlay and ray tree (.png) |
//! | `pause [SECONDS]` | window only: after rendering this frame, hold it until Space is pressed or SECONDS (default 10) pass, printing `paused at frame F` on stdout |
//! | `quit` | stop after this frame |

use anyhow::{Context, Result, bail};
use prism_core::{IntegratorKind, Vec3};
use std::path::{Path, PathBuf};

/// One scripted action.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// A key press (name as in [`super::keys`]).
    Key(String),
    /// Move in the camera frame.
    Move(Vec3),
    /// Turn by (yaw, pitch) degrees.
    Turn(f32, f32),
    /// Set the field of view, degrees.
    Fov(f32),
    /// Camera at the first point looking at the second, with an optional fov (degrees).
    LookAt(Vec3, Vec3, Option<f32>),
    /// Orbit mode on or off.
    Orbit(bool),
    /// Switch integrator.
    Integrator(IntegratorKind),
    /// Set the aperture radius.
    Aperture(f32),
    /// Set the focus distance.
    Focus(f32),
    /// A left click on a pixel: focus, or (Ctrl) explain.
    Click {
        /// Column.
        x: u32,
        /// Row.
        y: u32,
        /// Ctrl held: explain instead of focusing.
        explain: bool,
    },
    /// Write the displayed picture.
    Grab(PathBuf),
    /// New resolution.
    Resize(u32, u32),
    /// Save the image.
    Save(PathBuf),
    /// Hold the frame (window only), at most this many seconds.
    Pause(f32),
    /// Stop after this frame.
    Quit,
}

/// A parsed script: actions sorted by frame (stable: file order within a frame).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Script {
    actions: Vec<(u64, Action)>,
}

impl Script {
    /// Reads and parses `path`.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read the script", path.display()))?;
        Self::parse(&text).with_context(|| format!("{}: invalid script", path.display()))
    }

    /// Parses script text.
    pub fn parse(text: &str) -> Result<Self> {
        let mut actions = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let parsed = parse_line(line).with_context(|| format!("line {}: `{line}`", i + 1))?;
            actions.push(parsed);
        }
        actions.sort_by_key(|(f, _)| *f);
        Ok(Self { actions })
    }

    /// The actions of frame `frame`.
    pub fn at(&self, frame: u64) -> impl Iterator<Item = &Action> {
        let start = self.actions.partition_point(|(f, _)| *f < frame);
        self.actions[start..]
            .iter()
            .take_while(move |(f, _)| *f == frame)
            .map(|(_, a)| a)
    }

    /// The last frame with an action, if any.
    pub fn last_frame(&self) -> Option<u64> {
        self.actions.last().map(|(f, _)| *f)
    }
}

fn parse_line(line: &str) -> Result<(u64, Action)> {
    let mut words = line.split_whitespace();
    let frame: u64 = words
        .next()
        .unwrap_or("")
        .parse()
        .context("a line starts with its frame number (0, 1, 2, …)")?;
    let command = words.next().context("a command follows the frame number")?;
    let args: Vec<&str> = words.collect();
    let nums = |n: usize| -> Result<Vec<f32>> {
        if args.len() != n {
            bail!("`{command}` takes {n} numbers, got {}", args.len());
        }
        args.iter()
            .map(|a| {
                a.parse::<f32>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .with_context(|| format!("`{a}` is not a number"))
            })
            .collect()
    };
    let action = match command {
        "key" => {
            let [name] = args[..] else {
                bail!("`key` takes one key name");
            };
            if super::keys::parse_key(name).is_none() {
                bail!("unknown key `{name}`");
            }
            Action::Key(name.to_string())
        }
        "move" => {
            let v = nums(3)?;
            Action::Move(Vec3::new(v[0], v[1], v[2]))
        }
        "turn" => {
            let v = nums(2)?;
            Action::Turn(v[0], v[1])
        }
        "fov" => Action::Fov(nums(1)?[0]),
        "look-at" => {
            let v = if args.len() == 7 { nums(7)? } else { nums(6)? };
            Action::LookAt(
                Vec3::new(v[0], v[1], v[2]),
                Vec3::new(v[3], v[4], v[5]),
                v.get(6).copied(),
            )
        }
        "orbit" => match args[..] {
            ["on"] => Action::Orbit(true),
            ["off"] => Action::Orbit(false),
            _ => bail!("`orbit` takes on or off"),
        },
        "integrator" => {
            let [name] = args[..] else {
                bail!("`integrator` takes one name");
            };
            Action::Integrator(crate::integrator_arg::parse(name).map_err(anyhow::Error::msg)?)
        }
        "aperture" => {
            let r = nums(1)?[0];
            if r < 0.0 {
                bail!("an aperture radius is ≥ 0, got {r}");
            }
            Action::Aperture(r)
        }
        "focus" => {
            let d = nums(1)?[0];
            if d <= 0.0 {
                bail!("a focus distance is > 0, got {d}");
            }
            Action::Focus(d)
        }
        "click" => {
            let (x, y, explain) = match args[..] {
                [x, y] => (x, y, false),
                [x, y, "ctrl"] => (x, y, true),
                _ => bail!("`click` takes a column, a row and optionally `ctrl`"),
            };
            let px = |s: &str| -> Result<u32> {
                s.parse()
                    .with_context(|| format!("`{s}` is not a pixel coordinate"))
            };
            Action::Click {
                x: px(x)?,
                y: px(y)?,
                explain,
            }
        }
        "grab" => {
            let [file] = args[..] else {
                bail!("`grab` takes one file name");
            };
            if prism_render::image_format_for(Path::new(file))? != prism_render::ImageFormat::Png {
                bail!("`grab` writes the displayed picture as .png, not `{file}`");
            }
            Action::Grab(PathBuf::from(file))
        }
        "resize" => {
            let [w, h] = args[..] else {
                bail!("`resize` takes a width and a height");
            };
            let side = |s: &str| -> Result<u32> {
                let v: u32 = s.parse().with_context(|| format!("`{s}` is not a size"))?;
                if v == 0 || v > prism_core::MAX_IMAGE_SIDE {
                    bail!("{v} is outside 1..={}", prism_core::MAX_IMAGE_SIDE);
                }
                Ok(v)
            };
            Action::Resize(side(w)?, side(h)?)
        }
        "save" => {
            let [file] = args[..] else {
                bail!("`save` takes one file name");
            };
            prism_render::image_format_for(Path::new(file))?;
            Action::Save(PathBuf::from(file))
        }
        "pause" => match args[..] {
            [] => Action::Pause(10.0),
            [s] => Action::Pause(
                s.parse::<f32>()
                    .ok()
                    .filter(|v| v.is_finite() && *v >= 0.0)
                    .with_context(|| format!("`{s}` is not a number of seconds"))?,
            ),
            _ => bail!("`pause` takes at most one number of seconds"),
        },
        "quit" => Action::Quit,
        other => bail!(
            "unknown command `{other}` (key, move, turn, fov, look-at, orbit, integrator, aperture, focus, click, resize, save, grab, pause, quit)"
        ),
    };
    Ok((frame, action))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_command_in_frame_order() {
        let s = Script::parse(
            "# a demo\n5 move 0 0 -1\n0 key W\n2 turn 10 -5  # look\n2 fov 30\n\
             3 look-at 0 1 5 0 0 0\n3 look-at 0 1 5 0 0 0 25\n4 integrator normals\n\
             4 resize 64 40\n4 save a.png\n4 orbit on\n6 pause\n6 pause 0.5\n7 quit\n\
             8 aperture 0.05\n8 focus 3.5\n8 click 10 20\n8 click 3 4 ctrl\n8 grab g.png\n\
             8 key ]\n",
        )
        .unwrap();
        assert_eq!(s.at(0).collect::<Vec<_>>(), [&Action::Key("W".into())]);
        assert_eq!(
            s.at(2).collect::<Vec<_>>(),
            [&Action::Turn(10.0, -5.0), &Action::Fov(30.0)]
        );
        assert_eq!(s.at(1).count(), 0);
        assert_eq!(s.at(4).count(), 4);
        assert_eq!(
            s.at(6).collect::<Vec<_>>(),
            [&Action::Pause(10.0), &Action::Pause(0.5)]
        );
        assert_eq!(s.last_frame(), Some(8));
        assert_eq!(
            s.at(8).collect::<Vec<_>>(),
            [
                &Action::Aperture(0.05),
                &Action::Focus(3.5),
                &Action::Click {
                    x: 10,
                    y: 20,
                    explain: false
                },
                &Action::Click {
                    x: 3,
                    y: 4,
                    explain: true
                },
                &Action::Grab("g.png".into()),
                &Action::Key("]".into()),
            ]
        );
        assert!(matches!(
            s.at(3).nth(1),
            Some(Action::LookAt(_, _, Some(25.0)))
        ));
    }

    #[test]
    fn errors_name_the_line() {
        for (text, what) in [
            ("x key W", "frame number"),
            ("1 jump", "unknown command `jump`"),
            ("1 move 1 2", "3 numbers"),
            ("1 key Banana", "unknown key"),
            ("1 integrator glossy", "unknown integrator"),
            ("1 aperture -1", "≥ 0"),
            ("1 focus 0", "> 0"),
            ("1 click 1 2 alt", "`ctrl`"),
            ("1 click -1 2", "pixel coordinate"),
            ("1 grab a.exr", ".png"),
            ("1 resize 0 10", "outside"),
            ("1 save a.jpg", ".jpg"),
        ] {
            let e = format!(
                "{:#}",
                Script::parse(&format!("# c\n{text}\n")).unwrap_err()
            );
            assert!(e.contains("line 2") && e.contains(what), "{text}: {e}");
        }
    }
}
