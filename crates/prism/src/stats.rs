//! What a render did, as printed on stdout and as written by `--stats-json`.

use prism_core::{CoreStats, RayCounts};
use serde::Serialize;
use std::fmt;

/// The statistics of one `prism render`: its settings, its time and the core's ray counts.
/// Serialises to the `--stats-json` object.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RenderReport {
    /// The scene file, or `<built-in>`.
    pub scene: String,
    /// The image file written.
    pub output: String,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// The recursion limit asked for.
    pub max_depth: u32,
    /// The seed of the random numbers.
    pub seed: u64,
    /// Threads the render ran on.
    pub threads: usize,
    /// The render core's name.
    pub core: String,
    /// Wall-clock time of the render call (not loading, not writing), seconds.
    pub render_seconds: f64,
    /// All rays traced.
    pub rays_total: u64,
    /// Rays traced, by kind.
    pub rays_by_kind: RayCounts,
    /// Millions of rays per second of render time (0 when the time is too short to measure).
    pub mrays_per_second: f64,
    /// The deepest recursion level reached (0 = camera rays only).
    pub max_depth_reached: u32,
    /// Secondary rays not traced because their weight fell below the threshold.
    pub rays_cut_by_weight: u64,
    /// Secondary rays not traced because the depth limit was reached.
    pub rays_cut_by_depth: u64,
}

/// The settings of a render, as the report repeats them.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderFacts {
    /// The scene file, or `<built-in>`.
    pub scene: String,
    /// The image file written.
    pub output: String,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// The recursion limit.
    pub max_depth: u32,
    /// The seed.
    pub seed: u64,
    /// The core's name.
    pub core: String,
}

impl RenderReport {
    /// The report of a render described by `facts` that the core summarised as `stats`,
    /// taking `render_seconds` of wall-clock time.
    pub fn new(facts: RenderFacts, stats: &CoreStats, render_seconds: f64) -> Self {
        let rays_total = stats.rays.total();
        let mrays_per_second = if render_seconds > 0.0 {
            rays_total as f64 / render_seconds / 1e6
        } else {
            0.0
        };
        Self {
            scene: facts.scene,
            output: facts.output,
            width: facts.width,
            height: facts.height,
            spp: facts.spp,
            max_depth: facts.max_depth,
            seed: facts.seed,
            threads: stats.threads,
            core: facts.core,
            render_seconds,
            rays_total,
            rays_by_kind: stats.rays,
            mrays_per_second,
            max_depth_reached: stats.max_depth_reached,
            rays_cut_by_weight: stats.rays_cut_by_weight,
            rays_cut_by_depth: stats.rays_cut_by_depth,
        }
    }

    /// The report as one pretty-printed JSON object.
    pub fn to_json(&self) -> serde_json::Result<String> {
        serde_json::to_string_pretty(self)
    }
}

/// The summary printed on stdout after a render.
impl fmt::Display for RenderReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = &self.rays_by_kind;
        writeln!(f, "wrote {}", self.output)?;
        writeln!(f, "  scene        {}", self.scene)?;
        writeln!(
            f,
            "  image        {}×{}, {} spp, max depth {}, seed {}",
            self.width, self.height, self.spp, self.max_depth, self.seed
        )?;
        writeln!(
            f,
            "  render time  {:.3} s on {} thread{} ({} core)",
            self.render_seconds,
            self.threads,
            if self.threads == 1 { "" } else { "s" },
            self.core
        )?;
        writeln!(
            f,
            "  rays         {} total, {:.2} Mrays/s",
            grouped(self.rays_total),
            self.mrays_per_second
        )?;
        for (kind, n) in [
            ("primary", r.primary),
            ("shadow", r.shadow),
            ("reflection", r.reflection),
            ("refraction", r.refraction),
        ] {
            writeln!(f, "    {kind:<12} {:>15}", grouped(n))?;
        }
        writeln!(
            f,
            "  recursion    deepest level reached {}",
            self.max_depth_reached
        )?;
        write!(
            f,
            "  rays cut     {} by weight, {} by depth",
            grouped(self.rays_cut_by_weight),
            grouped(self.rays_cut_by_depth)
        )
    }
}

/// `n` with thin groups of three digits: `1234567` → `1 234 567`.
fn grouped(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report() -> RenderReport {
        let stats = CoreStats {
            rays: RayCounts {
                primary: 100,
                shadow: 250,
                reflection: 30,
                refraction: 20,
            },
            max_depth_reached: 3,
            rays_cut_by_weight: 5,
            rays_cut_by_depth: 2,
            render_seconds: 0.5,
            threads: 2,
        };
        let facts = RenderFacts {
            scene: "<built-in>".into(),
            output: "out.png".into(),
            width: 10,
            height: 10,
            spp: 1,
            max_depth: 8,
            seed: 0,
            core: "cpu".into(),
        };
        RenderReport::new(facts, &stats, 0.0002)
    }

    #[test]
    fn groups_digits() {
        assert_eq!(grouped(0), "0");
        assert_eq!(grouped(999), "999");
        assert_eq!(grouped(1000), "1 000");
        assert_eq!(grouped(1_234_567), "1 234 567");
    }

    #[test]
    fn derived_numbers() {
        let r = report();
        assert_eq!(r.rays_total, 400);
        assert!((r.mrays_per_second - 2.0).abs() < 1e-9);
        assert_eq!(r.threads, 2);
        let zero = RenderReport::new(report_facts(), &CoreStats::default(), 0.0);
        assert_eq!(zero.mrays_per_second, 0.0);
    }

    fn report_facts() -> RenderFacts {
        RenderFacts {
            scene: "s".into(),
            output: "o".into(),
            width: 1,
            height: 1,
            spp: 1,
            max_depth: 0,
            seed: 0,
            core: "cpu".into(),
        }
    }

    #[test]
    fn json_has_the_documented_keys() {
        let v: serde_json::Value = serde_json::from_str(&report().to_json().unwrap()).unwrap();
        for key in [
            "width",
            "height",
            "spp",
            "render_seconds",
            "rays_total",
            "rays_by_kind",
            "mrays_per_second",
            "max_depth_reached",
            "rays_cut_by_weight",
            "rays_cut_by_depth",
            "threads",
            "scene",
            "output",
        ] {
            assert!(v.get(key).is_some(), "missing {key}");
        }
        let kinds = &v["rays_by_kind"];
        assert_eq!(kinds["primary"], 100);
        assert_eq!(kinds["shadow"], 250);
        assert_eq!(kinds["reflection"], 30);
        assert_eq!(kinds["refraction"], 20);
    }

    #[test]
    fn summary_mentions_every_count() {
        let text = report().to_string();
        for part in [
            "out.png",
            "10×10",
            "1 spp",
            "primary",
            "shadow",
            "reflection",
            "refraction",
        ] {
            assert!(text.contains(part), "{part} missing from\n{text}");
        }
        assert!(
            text.contains("400 total") && text.contains("Mrays/s"),
            "{text}"
        );
        assert!(text.contains("deepest level reached 3"), "{text}");
        assert!(text.contains("5 by weight, 2 by depth"), "{text}");
    }
}
