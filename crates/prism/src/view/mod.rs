//! `prism view`: the interactive viewer. The image converges while nothing changes (one
//! jittered sample per pixel per frame, accumulated) and restarts when anything does (camera,
//! integrator, resolution). `--headless` runs the same frames without a window; `--script`
//! drives either (format: [`script`]).

pub mod camera;
pub mod draw;
pub mod keys;
pub mod script;
pub mod session;
mod window;

use crate::cli::{DEFAULT_HEIGHT, DEFAULT_WIDTH};
use crate::render_cmd::{MAX_DEPTH, MAX_THREADS};
use crate::scene_input;
use anyhow::{Result, bail};
use clap::Args;
use prism_core::{IntegratorKind, MAX_IMAGE_SIDE, RenderSettings};
use script::{Action, Script};
use session::Session;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `prism view`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct ViewArgs {
    /// Scene file (Prism's TOML format). Without it, the built-in default scene.
    #[arg(value_name = "SCENE")]
    pub scene: Option<PathBuf>,

    /// Render (and window) width in pixels.
    #[arg(long, value_name = "PIXELS", default_value_t = DEFAULT_WIDTH)]
    pub width: u32,

    /// Render (and window) height in pixels.
    #[arg(long, value_name = "PIXELS", default_value_t = DEFAULT_HEIGHT)]
    pub height: u32,

    /// Integrator or debug view to start with (names as `prism render --integrator`).
    #[arg(long, value_name = "NAME", default_value = "whitted", value_parser = crate::integrator_arg::parse)]
    pub integrator: IntegratorKind,

    /// Longest chain of reflection/refraction rays after the camera ray.
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub max_depth: u32,

    /// What shadow rays do at solid glass to start with: `block` or `transmit` (as for
    /// `prism render`; `G` toggles it).
    #[arg(long, value_name = "RULE", default_value = "block",
          value_parser = crate::cli::parse_glass_shadows)]
    pub glass_shadows: prism_core::GlassShadows,

    /// Worker threads; 0 uses one per core.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub threads: usize,

    /// Seed of the random numbers (pixel jitter).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,

    /// Stop after this many frames (default: run until closed; headless: 1).
    #[arg(long, value_name = "N")]
    pub frames: Option<u64>,

    /// Stop accumulating at this many samples per pixel (the image then stays as it is until
    /// something changes); 0 = never stop.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub max_spp: u32,

    /// Drive the viewer from FILE: camera moves and key presses by frame, one per line as
    /// `FRAME COMMAND ARGS` — key NAME, move X Y Z, turn YAW PITCH, fov DEG,
    /// look-at PX PY PZ TX TY TZ [FOV], orbit on|off, integrator NAME, aperture R, focus D,
    /// click X Y [ctrl], resize W H, save FILE, grab FILE, pause [SECONDS], quit. Commands of frame F run before frame F renders.
    #[arg(long, value_name = "FILE")]
    pub script: Option<PathBuf>,

    /// After rendering frame N (counting from 0), write the image to FILE (.png, .exr, .pfm;
    /// EXR/PFM keep linear values). May be given several times.
    #[arg(long, value_names = ["N", "FILE"], num_args = 2, action = clap::ArgAction::Append)]
    pub dump_frame: Vec<String>,

    /// Render the same frames without a window (no display needed).
    #[arg(long)]
    pub headless: bool,

    /// Start with the overlay hidden (H toggles it).
    #[arg(long)]
    pub no_overlay: bool,

    /// Print one line per frame on stdout (frame, spp, integrator, lens, render ms, Mrays/s).
    #[arg(long)]
    pub verbose: bool,
}

/// A checked `prism view`.
pub struct ViewPlan {
    /// The frame limit.
    pub frames: Option<u64>,
    /// The script.
    pub script: Script,
    /// Dumps: (frame, file).
    pub dumps: Vec<(u64, PathBuf)>,
    /// Per-frame lines.
    pub verbose: bool,
}

/// What a run measured.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunSummary {
    /// Frames shown.
    pub frames: u64,
    /// Wall-clock seconds of all of them.
    pub seconds: f64,
    /// Seconds inside render calls.
    pub render_seconds: f64,
    /// Rays traced.
    pub rays: u64,
}

impl RunSummary {
    /// One line: frames, fps, render share, Mrays/s.
    pub fn line(&self, size: (u32, u32)) -> String {
        let fps = self.frames as f64 / self.seconds.max(1e-9);
        format!(
            "{} frames at {}×{} in {:.2} s: {fps:.1} frames/s ({:.1} ms per frame, {:.1} ms rendering), {:.1} Mrays/s",
            self.frames,
            size.0,
            size.1,
            self.seconds,
            1e3 * self.seconds / self.frames.max(1) as f64,
            1e3 * self.render_seconds / self.frames.max(1) as f64,
            self.rays as f64 / self.render_seconds.max(1e-9) / 1e6
        )
    }
}

/// Runs `prism view`.
pub fn run(args: &ViewArgs) -> Result<()> {
    for (name, side) in [("--width", args.width), ("--height", args.height)] {
        if side == 0 || side > MAX_IMAGE_SIDE {
            bail!("{name} {side} is outside 1..={MAX_IMAGE_SIDE} pixels");
        }
    }
    if args.max_depth > MAX_DEPTH {
        bail!("--max-depth {} is outside 0..={MAX_DEPTH}", args.max_depth);
    }
    if args.threads > MAX_THREADS {
        bail!("--threads {} is outside 0..={MAX_THREADS}", args.threads);
    }
    let mut dumps = Vec::new();
    for pair in args.dump_frame.chunks(2) {
        let [n, file] = pair else {
            bail!("--dump-frame takes a frame number and a file");
        };
        let n: u64 = n
            .parse()
            .map_err(|_| anyhow::anyhow!("--dump-frame {n}: not a frame number"))?;
        let file = PathBuf::from(file);
        prism_render::image_format_for(&file)?;
        dumps.push((n, file));
    }
    let script = match &args.script {
        Some(p) => Script::load(p)?,
        None => Script::default(),
    };
    if !args.headless {
        // Say why before winit does, and say what to do instead.
        let display = std::env::var_os("DISPLAY").filter(|d| !d.is_empty());
        if display.is_none() {
            bail!(
                "no display: $DISPLAY is not set, so `prism view` cannot open a window; \
                 use `prism view --headless` to run the same frames without one, or \
                 `prism render` to write an image"
            );
        }
    }
    let input = scene_input::load(args.scene.as_deref())?;
    for warning in &input.report.warnings {
        eprintln!("warning: {warning}");
    }
    let settings = RenderSettings {
        max_depth: args.max_depth,
        seed: args.seed,
        threads: args.threads,
        integrator: args.integrator,
        glass_shadows: args.glass_shadows,
        ..RenderSettings::default()
    };
    let mut session = Session::new(input.scene, args.width, args.height, settings)?;
    session.max_spp = args.max_spp;
    session.overlay = !args.no_overlay;
    session.name = input.name.clone();
    let plan = ViewPlan {
        frames: args.frames,
        script,
        dumps,
        verbose: args.verbose,
    };
    let summary = if args.headless {
        run_headless(&mut session, &plan)?
    } else {
        window::run(session, plan)?
    };
    if let Some((summary, size)) = summary {
        say(summary.line(size));
    }
    Ok(())
}

/// Prints a line on stdout; a closed stdout (`prism view … | head`) is not an error of the
/// viewer, so the line is then dropped instead of panicking.
pub fn say(line: impl std::fmt::Display) {
    use std::io::Write as _;
    let _ = writeln!(std::io::stdout().lock(), "{line}");
}

/// One frame's script actions; returns (pause seconds if any, quit).
pub fn apply_script(
    session: &mut Session,
    plan: &ViewPlan,
    frame: u64,
) -> Result<(Option<f32>, bool)> {
    let (mut pause, mut quit) = (None, false);
    for a in plan.script.at(frame) {
        if *a == Action::Quit {
            quit = true;
        } else if let Some(s) = session.apply(a)? {
            pause = Some(s);
        }
    }
    Ok((pause, quit))
}

/// After frame `frame`: the dumps, and the verbose line.
pub fn after_frame(session: &Session, plan: &ViewPlan, frame: u64) -> Result<()> {
    for (n, file) in &plan.dumps {
        if *n == frame {
            session.save(file)?;
        }
    }
    if plan.verbose {
        let t = session.last;
        say(format_args!(
            "frame {frame}: spp {}, {}, {}, render {:.2} ms, {:.2} Mrays/s",
            session.spp(),
            session.integrator().name(),
            session.lens_line(),
            t.render_seconds * 1e3,
            t.rays as f64 / t.render_seconds.max(1e-9) / 1e6
        ));
    }
    Ok(())
}

/// The last frame a run without a window must render: the frame limit, else the last scripted
/// or dumped frame, else frame 0.
fn headless_frames(plan: &ViewPlan) -> u64 {
    plan.frames.unwrap_or_else(|| {
        let last_dump = plan.dumps.iter().map(|(n, _)| *n).max();
        last_dump.max(plan.script.last_frame()).map_or(1, |n| n + 1)
    })
}

/// Renders the frames without a window.
fn run_headless(
    session: &mut Session,
    plan: &ViewPlan,
) -> Result<Option<(RunSummary, (u32, u32))>> {
    let frames = headless_frames(plan);
    let mut summary = RunSummary::default();
    let start = Instant::now();
    for frame in 0..frames {
        let (_, quit) = apply_script(session, plan, frame)?;
        let t0 = Instant::now();
        let timing = session.render_frame()?;
        session.frame_seconds = t0.elapsed().as_secs_f64();
        summary.frames += 1;
        summary.render_seconds += timing.render_seconds;
        summary.rays += timing.rays;
        after_frame(session, plan, frame)?;
        if quit {
            break;
        }
    }
    summary.seconds = start.elapsed().as_secs_f64();
    Ok(Some((summary, session.size())))
}
