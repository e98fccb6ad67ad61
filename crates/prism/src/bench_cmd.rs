//! `prism bench rays`: build the BVH over a mesh and trace a ray file through it, or write
//! one of the standard ray sets. Speed is reported, never asserted.

use crate::bench_rays::{self, FileRay};
use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use prism_bvh::{BuildParams, BuildQuality, RayQuery, Triangle, TriangleBvh8, WideLeaves};
use prism_math::{Aabb, Vec3};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `prism bench`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct BenchArgs {
    /// Which benchmark.
    #[command(subcommand)]
    pub what: BenchCommand,
}

/// The benchmarks.
#[derive(Debug, Clone, PartialEq, Subcommand)]
pub enum BenchCommand {
    /// Build the BVH over MESH and trace RAYS (or write a standard ray set with --generate).
    ///
    /// Reports build time, Mrays/s, the number of hits and the sum of hit distances (a
    /// checksum comparable across engines), and bytes per triangle of BVH + triangle data.
    /// File formats: see README.md ("Benchmark files").
    Rays(BenchRaysArgs),
}

/// What a ray query asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Query {
    /// The nearest hit.
    Closest,
    /// Whether there is any hit (occlusion).
    Any,
}

/// The standard ray sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RaySet {
    /// One ray per pixel centre of an 800×512 pinhole camera framing the mesh.
    Primary,
    /// From each primary hit, one cosine-distributed direction about the normal.
    Diffuse,
    /// From each primary hit toward a point light above the mesh, tmax = its distance.
    Shadow,
}

/// The BVH build of `prism bench rays --quality`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Quality {
    /// Binned SAH, object splits only (what rendering uses).
    Fast,
    /// Binned SAH with spatial splits (SBVH): slower build, triangles in several leaves.
    High,
}

/// Arguments of `prism bench rays`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct BenchRaysArgs {
    /// The mesh: any scene file Prism reads (all its triangles, in world space) or a raw
    /// triangle soup `.tri`.
    #[arg(long, value_name = "MESH")]
    pub mesh: PathBuf,

    /// Split every triangle into four, this many times, before building (×4 each).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub subdivide: u32,

    /// The ray file to trace.
    #[arg(
        long,
        value_name = "RAYS",
        required_unless_present = "generate",
        conflicts_with = "generate"
    )]
    pub rays: Option<PathBuf>,

    /// The query to run.
    #[arg(long, value_enum, default_value_t = Query::Closest)]
    pub query: Query,

    /// Write this standard ray set to --out instead of tracing.
    #[arg(long, value_enum, requires = "out")]
    pub generate: Option<RaySet>,

    /// Camera position for --generate (`x,y,z`), instead of the framing camera; for scenes
    /// seen from inside, such as Sponza.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, requires = "target")]
    pub eye: Option<Vec3>,

    /// Point the --eye camera looks at (`x,y,z`).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, requires = "eye")]
    pub target: Option<Vec3>,

    /// Where --generate writes the rays.
    #[arg(long, value_name = "RAYS")]
    pub out: Option<PathBuf>,

    /// Also write the (subdivided) triangles as a `.tri` soup to FILE, for other engines.
    #[arg(long, value_name = "FILE")]
    pub write_tri: Option<PathBuf>,

    /// The BVH build.
    #[arg(long, value_enum, default_value_t = Quality::Fast)]
    pub quality: Quality,

    /// Let the collapse to 8-wide nodes choose the leaves (`WideLeaves::Chosen`): a
    /// 4-triangle group test costs C wide-node tests (finite, above 0). Off by default: each
    /// leaf of the binary BVH is one leaf lane.
    #[arg(long, value_name = "C")]
    pub group_cost: Option<f32>,

    /// With --group-cost: the binary BVH's largest leaf (1 to 8).
    #[arg(long, value_name = "N", default_value_t = 4, requires = "group_cost")]
    pub bvh2_leaf: u32,

    /// Worker threads for build and traversal; 0 = one per core.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub threads: usize,

    /// Repetitions; the fastest build and trace are reported.
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub reps: u32,

    /// Trace in packets of this many consecutive rays of the file (1: one ray per query;
    /// 16: `TriangleBvh8`'s 16-ray packets, for coherent rays; the same grouping as Embree's
    /// `rtcIntersect16` in `bench/embree/trace.c`).
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = parse_packet)]
    pub packet: usize,

    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `--packet`: 1 or [`prism_bvh::PACKET`].
fn parse_packet(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n == 1 || n == prism_bvh::PACKET => Ok(n),
        _ => Err(format!("must be 1 or {}", prism_bvh::PACKET)),
    }
}

/// Parses `x,y,z` into a finite point.
fn parse_point(s: &str) -> Result<Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| c.trim().parse::<f32>().map_err(|e| format!("{c:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Vec3::new(x, y, z)),
        _ => Err(format!("expected three finite numbers x,y,z, got {s:?}")),
    }
}

/// Runs `prism bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.what {
        BenchCommand::Rays(a) => rays(a),
    }
}

/// All triangles of `path`: a `.tri` soup, or every instance of every mesh of a scene.
fn load_triangles(path: &Path) -> Result<Vec<Triangle>> {
    let is_tri = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("tri"));
    if is_tri {
        return bench_rays::read_tri(path);
    }
    let (scene, _report) = prism_scene::load(path)?;
    let mut tris = Vec::new();
    for inst in &scene.instances {
        let mesh = &scene.meshes[inst.mesh as usize];
        let m = inst.world_from_object;
        tris.extend(
            mesh.triangles
                .iter()
                .map(|t| t.map(|i| m.transform_point3(mesh.positions[i as usize]))),
        );
    }
    if tris.is_empty() {
        bail!("{}: has no triangles to build a BVH over", path.display());
    }
    Ok(tris)
}

fn rays(args: &BenchRaysArgs) -> Result<()> {
    if args.reps == 0 {
        bail!("--reps must be at least 1");
    }
    if args.subdivide > 6 {
        bail!(
            "--subdivide {} would multiply the mesh by 4^{0}; at most 6",
            args.subdivide
        );
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .context("cannot start the worker threads")?;
    let threads = pool.current_num_threads();
    let triangles = bench_rays::subdivide(&load_triangles(&args.mesh)?, args.subdivide);
    if let Some(path) = &args.write_tri {
        bench_rays::write_tri(path, &triangles)?;
    }

    let params = BuildParams {
        quality: match args.quality {
            Quality::Fast => BuildQuality::Fast,
            Quality::High => BuildQuality::High,
        },
        wide_leaves: match args.group_cost {
            Some(group_cost) => WideLeaves::Chosen {
                bvh2_leaf_size: args.bvh2_leaf,
                group_cost,
            },
            None => WideLeaves::Bvh2,
        },
        ..TriangleBvh8::params()
    };
    let mut build_s = f64::INFINITY;
    let mut bvh = None;
    for _ in 0..args.reps {
        let start = Instant::now();
        let built = pool.install(|| TriangleBvh8::new(&triangles, &params))?;
        build_s = build_s.min(start.elapsed().as_secs_f64());
        bvh = Some(built);
    }
    let bvh = bvh.expect("reps ≥ 1");

    if let Some(set) = args.generate {
        let out = args.out.as_deref().expect("clap requires --out");
        let bounds = Aabb::from_points(triangles.iter().flatten().copied());
        let (eye, target) = match (args.eye, args.target) {
            (Some(eye), Some(target)) if eye != target => (eye, target),
            (Some(_), Some(_)) => bail!("--eye and --target must differ"),
            _ => bench_rays::framing_camera(&bounds),
        };
        let primary = bench_rays::primary_rays(eye, target);
        let rays = match set {
            RaySet::Primary => primary,
            RaySet::Diffuse => bench_rays::diffuse_rays(&bvh, &triangles, &primary),
            RaySet::Shadow => {
                let light = bench_rays::shadow_light(&bounds);
                bench_rays::shadow_rays(&bvh, &triangles, &primary, light)
            }
        };
        bench_rays::write_rays(out, &rays)?;
        println!("wrote {} {:?} rays to {}", rays.len(), set, out.display());
        return Ok(());
    }

    let ray_path = args.rays.as_deref().expect("clap requires --rays");
    let rays: Vec<FileRay> = bench_rays::read_rays(ray_path)?;
    let traced: Vec<_> = rays.iter().map(|r| r.to_ray()).collect();
    let any = args.query == Query::Any;
    let mut trace_s = f64::INFINITY;
    let (mut hits, mut sum_t) = (0u64, 0.0f64);
    for _ in 0..args.reps {
        let start = Instant::now();
        // Fixed chunks summed in order: the checksum does not depend on the thread count.
        let per_chunk: Vec<(u64, f64)> = pool.install(|| {
            traced
                .par_chunks(1024)
                .zip(rays.par_chunks(1024))
                .map(|(chunk, file)| {
                    let (mut h, mut s) = (0u64, 0.0f64);
                    if args.packet > 1 {
                        let mut found = [None; prism_bvh::PACKET];
                        for (rs, fs) in chunk.chunks(args.packet).zip(file.chunks(args.packet)) {
                            if any {
                                h += u64::from(bvh.any_hit_packet(rs).count_ones());
                                continue;
                            }
                            let found = &mut found[..rs.len()];
                            bvh.closest_hit_packet(rs, found);
                            for (hit, f) in found.iter().zip(fs) {
                                if let Some(hit) = hit {
                                    h += 1;
                                    s += (hit.t + f.t_min) as f64;
                                }
                            }
                        }
                        return (h, s);
                    }
                    for (r, f) in chunk.iter().zip(file) {
                        if any {
                            h += u64::from(bvh.any_hit(r));
                        } else if let Some(hit) = bvh.closest_hit(r) {
                            h += 1;
                            s += (hit.t + f.t_min) as f64;
                        }
                    }
                    (h, s)
                })
                .collect()
        });
        trace_s = trace_s.min(start.elapsed().as_secs_f64());
        hits = per_chunk.iter().map(|c| c.0).sum();
        sum_t = per_chunk.iter().map(|c| c.1).sum();
    }
    let mrays = rays.len() as f64 / trace_s / 1e6;
    let bytes_per_triangle = bvh.memory_bytes() as f64 / triangles.len() as f64;
    let query = if any { "any" } else { "closest" };
    if args.json {
        let json = serde_json::json!({
            "mesh": args.mesh,
            "triangles": triangles.len(),
            "rays": rays.len(),
            "query": query,
            "threads": threads,
            "build_ms": build_s * 1e3,
            "trace_seconds": trace_s,
            "mrays_per_second": mrays,
            "hits": hits,
            "sum_t": sum_t,
            "bytes_per_triangle": bytes_per_triangle,
            "quality": format!("{:?}", args.quality).to_lowercase(),
            "group_cost": args.group_cost,
            "references": bvh.reference_count(),
            "accelerator": "TriangleBvh8",
            "packet": args.packet,
            "reps": args.reps,
        });
        println!("{json}");
    } else {
        println!(
            "{} ({} triangles), {} rays, {query} hit, {threads} thread(s), packets of {}",
            args.mesh.display(),
            triangles.len(),
            rays.len(),
            args.packet
        );
        println!(
            "  build        {:.1} ms (best of {})",
            build_s * 1e3,
            args.reps
        );
        println!(
            "  trace        {mrays:.2} Mrays/s ({:.3} s, best of {})",
            trace_s, args.reps
        );
        println!("  hits         {hits}, sum of t {sum_t:.6}");
        println!("  memory       {bytes_per_triangle:.1} bytes/triangle (BVH + triangles)");
        println!(
            "  build        {:?} quality, {} references ({:.3} per triangle)",
            args.quality,
            bvh.reference_count(),
            bvh.reference_count() as f64 / triangles.len() as f64
        );
    }
    Ok(())
}
