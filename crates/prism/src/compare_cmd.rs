//! `prism compare`: an image against a reference, by the measures of shared/refs/README.md.

use crate::cli::CompareArgs;
use anyhow::{Result, bail};
use prism_render::compare::compare;
use prism_render::read_linear_image;

/// Reads both images, compares them and prints the figures.
pub fn run(args: &CompareArgs) -> Result<()> {
    if args.block == 0 {
        bail!("--block must be at least 1 pixel");
    }
    let image = read_linear_image(&args.image)?;
    let reference = read_linear_image(&args.reference)?;
    if (image.width, image.height) != (reference.width, reference.height) {
        bail!(
            "{} is {}×{} but {} is {}×{}",
            args.image.display(),
            image.width,
            image.height,
            args.reference.display(),
            reference.width,
            reference.height
        );
    }
    let (w, h) = (image.width as usize, image.height as usize);
    if w < args.block || h < args.block {
        bail!("images of {w}×{h} have no whole {0}×{0} block", args.block);
    }
    let c = compare(&image.pixels, &reference.pixels, w, h, args.block);
    if args.json {
        let json = serde_json::json!({
            "image": args.image,
            "reference": args.reference,
            "width": w,
            "height": h,
            "block": args.block,
            "mean_luminance_ratio": c.mean_luminance_ratio,
            "block_error_mean": c.block_error_mean,
            "block_error_p95": c.block_error_p95,
            "blocks": c.blocks,
            "rmse": c.rmse,
        });
        println!("{json}");
    } else {
        println!(
            "{} against {}",
            args.image.display(),
            args.reference.display()
        );
        println!("  mean luminance ratio   {:.5}", c.mean_luminance_ratio);
        println!(
            "  {0}×{0} block error      mean {1:.3} %, 95th percentile {2:.3} % ({3} blocks)",
            args.block,
            100.0 * c.block_error_mean,
            100.0 * c.block_error_p95,
            c.blocks
        );
        println!("  RMSE                   {:.6}", c.rmse);
    }
    Ok(())
}
