//! The command line: clap definitions of `prism` and its subcommands.
//!
//! `render` and `compare` exist so far; `bench`, `info`, `view` and `explain` will join them
//! as further [`Command`] variants, each with its own argument struct and module.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Default image width in pixels (the assignment's resolution).
pub const DEFAULT_WIDTH: u32 = 800;
/// Default image height in pixels.
pub const DEFAULT_HEIGHT: u32 = 512;

/// Prism, a Whitted/Cook ray tracer.
///
/// Without a subcommand, `prism` runs `prism render` with its defaults: it renders the
/// built-in scene to render.png in the current directory at 800×512.
#[derive(Debug, Parser)]
#[command(
    name = "prism",
    version,
    about,
    long_about,
    propagate_version = true,
    args_conflicts_with_subcommands = true
)]
pub struct Cli {
    /// What to do; `render` when left out.
    #[command(subcommand)]
    pub command: Option<Command>,

    /// Without a subcommand, `prism` takes `prism render`'s arguments.
    #[command(flatten)]
    pub render: RenderArgs,
}

impl Cli {
    /// The subcommand to run: the one given, or `render` with the top-level arguments.
    pub fn into_command(self) -> Command {
        self.command.unwrap_or(Command::Render(self.render))
    }
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render a scene to an image file (PNG, OpenEXR or PFM).
    ///
    /// Renders SCENE (or the built-in scene) with the Whitted integrator on the CPU and
    /// writes the image atomically: a failed or interrupted run leaves no partial file.
    /// Prints where the image went, the render time and ray statistics. Any invalid input
    /// is reported before rendering, with exit status 2.
    Render(RenderArgs),

    /// Print what a scene file contains: meshes, triangles, instances, materials by kind,
    /// lights by type, cameras, textures, bounds, and the loader's warnings.
    Info(crate::info_cmd::InfoArgs),

    /// Compare a linear image with a reference, as shared/refs/README.md measures it.
    ///
    /// Prints the ratio of mean luminances and the mean and 95th percentile of the relative
    /// luminance error over BLOCK×BLOCK-pixel blocks (blocks whose reference luminance is at
    /// most 1 % of the image mean are skipped). Both images must have the same size.
    Compare(CompareArgs),

    /// Benchmarks: `prism bench rays` builds the BVH over a mesh and traces a ray file.
    Bench(crate::bench_cmd::BenchArgs),

    /// Explain one pixel: its whole Whitted ray tree and how every term adds up to its colour.
    ///
    /// Prints each ray (origin, direction, kind, depth, weight), each hit (surface, material,
    /// normals; for dielectrics entering/leaving, IOR, Fr and Ft, Beer's transmittance over the
    /// distance inside), each shadow ray (its light, blocked or not, N·L · I/d²) and the sum at
    /// every node. The root equals the pixel `prism render` gives for the same arguments, bit
    /// for bit. Without SCENE, the built-in scene.
    Explain(crate::explain_cmd::ExplainArgs),

    /// Open the interactive viewer: the image converges while the camera rests.
    ///
    /// One jittered sample per pixel per frame is added while nothing changes; moving the
    /// camera, switching the view or resizing the window restarts. F1 in the window lists the
    /// keys. `--headless` renders the same frames without a window; `--script` drives either,
    /// `--dump-frame` writes frames to files. Without a display the viewer says so (status 2).
    View(crate::view::ViewArgs),
}

/// Arguments of `prism compare`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct CompareArgs {
    /// The image to judge (.exr, .pfm or .hdr, linear).
    #[arg(value_name = "IMAGE")]
    pub image: PathBuf,

    /// The reference image (.exr, .pfm or .hdr, linear), same size.
    #[arg(value_name = "REFERENCE")]
    pub reference: PathBuf,

    /// Edge length of the averaging blocks, pixels.
    #[arg(long, value_name = "PIXELS", default_value_t = 8)]
    pub block: usize,

    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `prism render`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct RenderArgs {
    /// Scene file to render (Prism's TOML format). Without it, the built-in default scene.
    #[arg(value_name = "SCENE")]
    pub scene: Option<PathBuf>,

    /// Image file to write. The extension picks the format: .png (8-bit sRGB, exposure
    /// applied), .exr (OpenEXR, linear 32-bit float) or .pfm (Portable Float Map, linear
    /// 32-bit float).
    #[arg(short, long, value_name = "OUT", default_value = "render.png")]
    pub output: PathBuf,

    /// Image width in pixels, 1 to 16384.
    #[arg(long, value_name = "PIXELS", default_value_t = DEFAULT_WIDTH, allow_negative_numbers = true)]
    pub width: u32,

    /// Image height in pixels, 1 to 16384.
    #[arg(long, value_name = "PIXELS", default_value_t = DEFAULT_HEIGHT, allow_negative_numbers = true)]
    pub height: u32,

    /// Samples (camera rays) per pixel, 1 to 65536. With 1, every ray goes through the pixel
    /// centre; with more, each sample is jittered uniformly within the pixel and the samples
    /// are averaged (a box filter), which anti-aliases edges.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1,
        allow_negative_numbers = true
    )]
    pub spp: u32,

    /// Longest chain of reflection/refraction rays after the camera ray, 0 to 256
    /// (0 = camera rays and shadow rays only).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 8,
        allow_negative_numbers = true
    )]
    pub max_depth: u32,

    /// Worker threads, 0 to 1024; 0 uses one per available CPU core. The image does not
    /// depend on it.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 0,
        allow_negative_numbers = true
    )]
    pub threads: usize,

    /// Seed of all random numbers (pixel jitter); the same seed gives the same image.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 0,
        allow_negative_numbers = true
    )]
    pub seed: u64,

    /// Exposure in stops for PNG output: every pixel is multiplied by 2^EXPOSURE before
    /// clamping to [0, 1] and sRGB encoding (+1 doubles the brightness, −1 halves it).
    /// EXR and PFM files keep the linear values and ignore it.
    #[arg(
        long,
        value_name = "STOPS",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub exposure: f32,

    /// What to render: `whitted` or `cook` (light transport: Whitted 1980, or Cook's
    /// distributed ray tracing with anti-aliasing, depth of field, motion blur, glossy
    /// reflection and translucency, soft shadows) or a debug view — `normals`, `albedo`,
    /// `depth` (distance to the first hit), `rays` or `rays-primary|shadow|reflection|refraction`
    /// (rays per sample), `recursion-depth`. EXR/PFM keep a view's raw values; PNG maps them to
    /// colours (normals as 0.5 + 0.5·n, counts and depth as a heat ramp over the image's range).
    #[arg(long, value_name = "NAME", default_value = "whitted", value_parser = crate::integrator_arg::parse)]
    pub integrator: prism_core::IntegratorKind,

    /// Pixel reconstruction filter of the `cook` integrator, NAME[:RADIUS] with RADIUS in
    /// pixels: box (default radius 0.5), tent (1), gaussian (1.5), mitchell (2),
    /// blackman-harris (2, the default filter). Samples are drawn from the filter and
    /// weighted by it (filter importance sampling).
    #[arg(long, value_name = "NAME[:RADIUS]", value_parser = parse_filter)]
    pub filter: Option<prism_core::PixelFilter>,

    /// Radius of the thin lens in scene units (0 = pinhole: everything sharp), overriding the
    /// scene's camera. Depth of field is rendered by the `cook` integrator.
    #[arg(
        long,
        value_name = "RADIUS",
        conflicts_with = "f_number",
        allow_negative_numbers = true
    )]
    pub aperture: Option<f32>,

    /// The aperture as an f-number of a full-frame (24 mm high) sensor, instead of --aperture.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub f_number: Option<f32>,

    /// Distance of the plane in focus along the view direction, scene units, overriding the
    /// scene's camera.
    #[arg(long, value_name = "DISTANCE", allow_negative_numbers = true)]
    pub focus: Option<f32>,

    /// Sample sequence of the `cook` integrator: `sobol` (Owen-scrambled, the default) or
    /// `independent` (uniform random numbers, for comparison).
    #[arg(long, value_name = "NAME", default_value = "sobol", value_parser = parse_sequence)]
    pub sequence: prism_core::SampleSequence,

    /// What shadow rays do at solid glass: `block` (Whitted's rule, the default) or
    /// `transmit` (straight on, attenuated by Fresnel at each interface and Beer absorption
    /// inside: lit shadows behind glass panes and cubes; see docs/materials.md).
    #[arg(long, value_name = "RULE", default_value = "block", value_parser = parse_glass_shadows)]
    pub glass_shadows: prism_core::GlassShadows,

    /// Stop after the last whole pass (of one sample per pixel) that starts within SECONDS
    /// of the start of rendering, even if fewer than --spp samples were taken.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub time_limit: Option<f64>,

    /// Which of a glTF file's cameras to render through, counted from 0 as `prism info`
    /// lists them. Default: the first perspective camera (or one framing the scene).
    #[arg(long, value_name = "N")]
    pub camera: Option<usize>,

    /// Frame time in seconds at which a glTF file's animations are shown (without --time or
    /// --shutter they are ignored and the scene is at rest); with motion in a TOML scene and
    /// no --shutter, the instant rendered.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true, value_parser = crate::time_arg::parse_time)]
    pub time: Option<f32>,

    /// Shutter interval `OPEN,CLOSE` in seconds relative to --time (default 0), open ≤ close:
    /// glTF animations are sampled over it into motion keys, and it replaces a TOML
    /// `[camera] shutter`. Moving geometry blurs over it with the `cook` integrator.
    #[arg(long, value_name = "OPEN,CLOSE", allow_negative_numbers = true, value_parser = crate::time_arg::parse_shutter)]
    pub shutter: Option<[f32; 2]>,

    /// Also write the render statistics (resolution, spp, time, rays by kind, Mrays/s,
    /// recursion depth, rays cut) as one JSON object to FILE.
    #[arg(long, value_name = "FILE")]
    pub stats_json: Option<PathBuf>,
}

/// `--filter NAME[:RADIUS]`.
fn parse_filter(s: &str) -> Result<prism_core::PixelFilter, String> {
    let (name, radius) = match s.split_once(':') {
        Some((n, r)) => {
            let r: f32 = r
                .parse()
                .map_err(|_| format!("radius `{r}` is not a number"))?;
            if !(r.is_finite() && r > 0.0 && r <= 16.0) {
                return Err(format!("radius {r} is outside (0, 16] pixels"));
            }
            (n, Some(r))
        }
        None => (s, None),
    };
    let known = prism_core::PixelFilter::NAMES;
    let default = known
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, r)| *r)
        .ok_or_else(|| {
            let names: Vec<_> = known.iter().map(|(n, _)| *n).collect();
            format!("unknown filter `{name}`; one of {}", names.join(", "))
        })?;
    Ok(prism_core::PixelFilter::from_name(name, radius.unwrap_or(default)).expect("known name"))
}

/// `--sequence sobol|independent`.
fn parse_sequence(s: &str) -> Result<prism_core::SampleSequence, String> {
    match s {
        "sobol" => Ok(prism_core::SampleSequence::Sobol),
        "independent" => Ok(prism_core::SampleSequence::Independent),
        _ => Err(format!("unknown sequence `{s}`; sobol or independent")),
    }
}

/// `--glass-shadows block|transmit`.
pub(crate) fn parse_glass_shadows(s: &str) -> Result<prism_core::GlassShadows, String> {
    match s {
        "block" => Ok(prism_core::GlassShadows::Block),
        "transmit" => Ok(prism_core::GlassShadows::Transmit),
        _ => Err(format!(
            "unknown glass shadow rule `{s}`; block or transmit"
        )),
    }
}

impl Default for RenderArgs {
    /// What `prism` without a subcommand renders: the clap defaults, no scene.
    fn default() -> Self {
        // The defaults live in the clap attributes; parse an empty command line to get them.
        #[derive(Parser)]
        struct Wrapper {
            #[command(flatten)]
            args: RenderArgs,
        }
        Wrapper::parse_from(["prism"]).args
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn definitions_are_consistent() {
        <Cli as CommandFactory>::command().debug_assert();
    }

    #[test]
    fn no_subcommand_means_render_with_defaults() {
        let cmd = Cli::parse_from(["prism"]).into_command();
        let Command::Render(args) = cmd else {
            panic!("not render")
        };
        assert_eq!(args, RenderArgs::default());
        assert_eq!(
            (args.width, args.height, args.spp, args.max_depth),
            (800, 512, 1, 8)
        );
        assert_eq!(args.output, PathBuf::from("render.png"));
        assert_eq!((args.threads, args.seed, args.exposure), (0, 0, 0.0));
        assert!(args.scene.is_none() && args.stats_json.is_none());
    }

    #[test]
    fn top_level_arguments_are_render_arguments() {
        let cmd = Cli::parse_from(["prism", "s.toml", "--spp", "4"]).into_command();
        let Command::Render(args) = cmd else {
            panic!("not render")
        };
        assert_eq!(args.scene, Some(PathBuf::from("s.toml")));
        assert_eq!(args.spp, 4);
        let cmd = Cli::parse_from(["prism", "compare", "a.exr", "b.exr"]).into_command();
        assert!(matches!(cmd, Command::Compare(_)));
    }

    #[test]
    fn parses_every_option() {
        let cli = Cli::parse_from([
            "prism",
            "render",
            "s.toml",
            "-o",
            "x.exr",
            "--width",
            "64",
            "--height",
            "40",
            "--spp",
            "4",
            "--max-depth",
            "3",
            "--threads",
            "2",
            "--seed",
            "7",
            "--exposure",
            "-1.5",
            "--stats-json",
            "s.json",
        ]);
        let Command::Render(a) = cli.into_command() else {
            panic!("not render")
        };
        assert_eq!(a.scene, Some(PathBuf::from("s.toml")));
        assert_eq!(a.output, PathBuf::from("x.exr"));
        assert_eq!(
            (a.width, a.height, a.spp, a.max_depth, a.threads, a.seed),
            (64, 40, 4, 3, 2, 7)
        );
        assert_eq!(a.exposure, -1.5);
        assert_eq!(a.stats_json, Some(PathBuf::from("s.json")));
    }
}
