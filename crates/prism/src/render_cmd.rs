//! `prism render`: check the arguments, load the scene, render on the CPU core, write the
//! image (and the statistics), print the summary.

use crate::cli::RenderArgs;
use crate::progress::BarProgress;
use crate::scene_input;
use crate::stats::{RenderFacts, RenderReport};
use anyhow::{Context, Result, bail};
use prism_core::{FrameBuffer, MAX_IMAGE_SIDE, RenderSettings};
use prism_cpu::CpuCore;
use prism_render::{ImageFormat, RenderSystem, image_format_for, write_file_atomically};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The most samples per pixel one render may ask for.
pub const MAX_SPP: u32 = 65536;
/// The deepest recursion one render may ask for.
pub const MAX_DEPTH: u32 = 256;
/// The most worker threads one render may ask for.
pub const MAX_THREADS: usize = 1024;

/// A render whose arguments were all checked: what to render and where the results go.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderPlan {
    /// The scene file; `None` for the built-in scene.
    pub scene: Option<PathBuf>,
    /// The image file.
    pub output: PathBuf,
    /// Its format, from the extension.
    pub format: ImageFormat,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// What the core is asked to do.
    pub settings: RenderSettings,
    /// Exposure in stops (PNG only).
    pub exposure: f32,
    /// Where the statistics go, if anywhere.
    pub stats_json: Option<PathBuf>,
    /// The lens to put on the scene's camera.
    pub lens: LensOverride,
    /// Stop after the last whole pass started within this many seconds.
    pub time_limit: Option<f64>,
}

/// Lens settings from the command line, each overriding the scene camera's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LensOverride {
    /// Aperture radius, scene units.
    pub aperture_radius: Option<f32>,
    /// Aperture as an f-number.
    pub f_number: Option<f32>,
    /// Focus distance, scene units.
    pub focus_distance: Option<f32>,
}

impl LensOverride {
    /// `view` with these overrides applied.
    pub fn apply(&self, view: prism_core::View) -> prism_core::View {
        let aperture = match (self.aperture_radius, self.f_number) {
            (Some(a), _) => a,
            (None, Some(n)) => view.aperture_radius_for_f_number(n),
            (None, None) => view.aperture_radius,
        };
        view.with_lens(aperture, self.focus_distance.unwrap_or(view.focus_distance))
    }
}

impl RenderPlan {
    /// Checks every argument that can be checked without loading the scene — resolution,
    /// samples, depth, threads, exposure, the output's format and directory — so that a bad
    /// one is reported before any work is done.
    pub fn new(args: &RenderArgs) -> Result<Self> {
        for (name, side) in [("--width", args.width), ("--height", args.height)] {
            if side == 0 || side > MAX_IMAGE_SIDE {
                bail!("{name} {side} is outside 1..={MAX_IMAGE_SIDE} pixels");
            }
        }
        if args.spp == 0 || args.spp > MAX_SPP {
            bail!(
                "--spp {} is outside 1..={MAX_SPP} samples per pixel",
                args.spp
            );
        }
        if args.max_depth > MAX_DEPTH {
            bail!("--max-depth {} is outside 0..={MAX_DEPTH}", args.max_depth);
        }
        if args.threads > MAX_THREADS {
            bail!(
                "--threads {} is outside 0..={MAX_THREADS} (0 = one per core)",
                args.threads
            );
        }
        if !args.exposure.is_finite() {
            bail!(
                "--exposure {} is not a finite number of stops",
                args.exposure
            );
        }
        if let Some(a) = args.aperture
            && !(a.is_finite() && a >= 0.0)
        {
            bail!("--aperture {a} must be a finite radius ≥ 0");
        }
        if let Some(n) = args.f_number
            && !(n.is_finite() && n > 0.0)
        {
            bail!("--f-number {n} must be finite and > 0");
        }
        if let Some(f) = args.focus
            && !(f.is_finite() && f > 0.0)
        {
            bail!("--focus {f} must be a finite distance > 0");
        }
        if let Some(t) = args.time_limit
            && !(t.is_finite() && t > 0.0)
        {
            bail!("--time-limit {t} must be a finite number of seconds > 0");
        }
        let format = image_format_for(&args.output)?;
        check_writable_target(&args.output)?;
        if let Some(stats) = &args.stats_json {
            check_writable_target(stats)?;
            if stats == &args.output {
                bail!(
                    "{}: --stats-json names the same file as --output",
                    stats.display()
                );
            }
        }
        Ok(Self {
            scene: args.scene.clone(),
            output: args.output.clone(),
            format,
            width: args.width,
            height: args.height,
            settings: RenderSettings {
                spp: args.spp,
                jitter: args.spp > 1,
                max_depth: args.max_depth,
                seed: args.seed,
                threads: args.threads,
                integrator: args.integrator,
                filter: args.filter.unwrap_or_default(),
                sequence: args.sequence,
                glass_shadows: args.glass_shadows,
                ..RenderSettings::default()
            },
            exposure: args.exposure,
            stats_json: args.stats_json.clone(),
            lens: LensOverride {
                aperture_radius: args.aperture,
                f_number: args.f_number,
                focus_distance: args.focus,
            },
            time_limit: args.time_limit,
        })
    }
}

/// Fails unless `path` could be created: its directory exists and it is not a directory.
fn check_writable_target(path: &Path) -> Result<()> {
    if path.is_dir() {
        bail!("{}: is a directory, not a file", path.display());
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        bail!(
            "{}: directory {} does not exist",
            path.display(),
            dir.display()
        );
    }
    Ok(())
}

/// Runs `prism render`.
pub fn run(args: &RenderArgs) -> Result<()> {
    let plan = RenderPlan::new(args)?;
    if plan.format.is_linear() && plan.exposure != 0.0 {
        eprintln!(
            "warning: --exposure applies to PNG only; the {} file keeps linear values",
            plan.format
        );
    }

    let options = prism_scene::LoadOptions {
        camera: args.camera,
        time: args.time,
        shutter: args.shutter,
    };
    let mut input = scene_input::load_with(plan.scene.as_deref(), &options)?;
    for warning in &input.report.warnings {
        eprintln!("warning: {warning}");
    }
    input.scene.camera = plan.lens.apply(input.scene.camera);

    let mut frame = FrameBuffer::new(plan.width, plan.height)?;
    let mut system = RenderSystem::new(input.scene, Box::new(CpuCore::new()))
        .with_context(|| format!("{}: the render core refused the scene", input.name))?;

    let progress = BarProgress::stderr();
    let start = Instant::now();
    let core_stats = match plan.time_limit {
        None => system.render(&plan.settings, &mut frame, &progress),
        Some(limit) => render_within(&mut system, &plan.settings, &mut frame, &progress, limit),
    }
    .with_context(|| format!("{}: rendering failed", input.name))?;
    let render_seconds = start.elapsed().as_secs_f64();
    let samples = frame.samples_per_pixel();
    if samples < plan.settings.spp {
        eprintln!(
            "time limit: stopped after {samples} of {} samples per pixel",
            plan.settings.spp
        );
    }
    drop(progress);

    if let Some(scale) =
        crate::integrator_arg::scale_note(plan.settings.integrator, &frame.to_rgb())
    {
        eprintln!("{scale}");
    }
    let pixels =
        crate::integrator_arg::for_format(plan.settings.integrator, plan.format, frame.to_rgb());
    prism_render::write_image(
        &plan.output,
        plan.width,
        plan.height,
        &pixels,
        plan.exposure,
    )?;

    let report = RenderReport::new(
        RenderFacts {
            scene: input.name,
            output: plan.output.display().to_string(),
            width: plan.width,
            height: plan.height,
            spp: samples,
            max_depth: plan.settings.max_depth,
            seed: plan.settings.seed,
            core: system.core_name().to_string(),
        },
        &core_stats,
        render_seconds,
    );
    if let Some(path) = &plan.stats_json {
        let json = report
            .to_json()
            .context("cannot serialise the statistics")?;
        write_file_atomically(path, |w| {
            w.write_all(json.as_bytes())?;
            w.write_all(b"\n")
        })?;
    }
    // The image is written; a closed stdout is no reason to fail now.
    let _ = writeln!(std::io::stdout().lock(), "{report}");
    Ok(())
}

/// Renders passes of one sample per pixel until `settings.spp` are done or a pass ends
/// `limit` seconds or more after the start; the statistics are the sums over the passes.
fn render_within(
    system: &mut RenderSystem,
    settings: &RenderSettings,
    frame: &mut FrameBuffer,
    progress: &BarProgress,
    limit: f64,
) -> Result<prism_core::CoreStats, prism_core::CoreError> {
    let start = Instant::now();
    let pass = RenderSettings {
        spp: 1,
        ..*settings
    };
    let mut total = prism_core::CoreStats::default();
    for _ in 0..settings.spp {
        let s = system.render(&pass, frame, progress)?;
        total = prism_core::CoreStats {
            rays: total.rays.add(&s.rays),
            max_depth_reached: total.max_depth_reached.max(s.max_depth_reached),
            rays_cut_by_weight: total.rays_cut_by_weight + s.rays_cut_by_weight,
            rays_cut_by_depth: total.rays_cut_by_depth + s.rays_cut_by_depth,
            render_seconds: total.render_seconds + s.render_seconds,
            threads: s.threads,
        };
        if start.elapsed().as_secs_f64() >= limit {
            break;
        }
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args() -> RenderArgs {
        RenderArgs {
            width: 64,
            height: 40,
            ..RenderArgs::default()
        }
    }

    fn error(a: RenderArgs) -> String {
        format!("{:#}", RenderPlan::new(&a).unwrap_err())
    }

    #[test]
    fn maps_arguments_to_settings() {
        let plan = RenderPlan::new(&RenderArgs {
            spp: 4,
            seed: 9,
            threads: 3,
            ..args()
        })
        .unwrap();
        assert_eq!(plan.format, ImageFormat::Png);
        let s = plan.settings;
        assert_eq!(
            (s.spp, s.jitter, s.seed, s.threads, s.max_depth),
            (4, true, 9, 3, 8)
        );
        assert_eq!(s.min_weight, RenderSettings::default().min_weight);
        assert!(!RenderPlan::new(&args()).unwrap().settings.jitter);
    }

    #[test]
    fn rejects_bad_numbers() {
        assert!(error(RenderArgs { width: 0, ..args() }).contains("--width 0"));
        assert!(
            error(RenderArgs {
                height: 20000,
                ..args()
            })
            .contains("--height 20000")
        );
        assert!(error(RenderArgs { spp: 0, ..args() }).contains("--spp"));
        assert!(
            error(RenderArgs {
                spp: MAX_SPP + 1,
                ..args()
            })
            .contains("--spp")
        );
        assert!(
            error(RenderArgs {
                max_depth: 100_000,
                ..args()
            })
            .contains("--max-depth")
        );
        assert!(
            error(RenderArgs {
                threads: 100_000,
                ..args()
            })
            .contains("--threads")
        );
        assert!(
            error(RenderArgs {
                exposure: f32::NAN,
                ..args()
            })
            .contains("--exposure")
        );
        assert!(
            RenderPlan::new(&RenderArgs {
                width: MAX_IMAGE_SIDE,
                ..args()
            })
            .is_ok()
        );
    }

    #[test]
    fn rejects_bad_outputs() {
        let e = error(RenderArgs {
            output: "out.jpg".into(),
            ..args()
        });
        assert!(e.contains("out.jpg") && e.contains(".png"), "{e}");
        let e = error(RenderArgs {
            output: "no/such/dir/out.png".into(),
            ..args()
        });
        assert!(
            e.contains("no/such/dir") && e.contains("does not exist"),
            "{e}"
        );
        let dir = std::env::temp_dir();
        let e = error(RenderArgs {
            output: dir.join("x.png"),
            stats_json: Some(dir.clone()),
            ..args()
        });
        assert!(e.contains("is a directory"), "{e}");
        let same = dir.join("same.png");
        let e = error(RenderArgs {
            output: same.clone(),
            stats_json: Some(same),
            ..args()
        });
        assert!(e.contains("same file"), "{e}");
    }
}
