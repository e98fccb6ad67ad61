//! Image comparison as `../shared/refs/README.md` defines it, for tests against trusted
//! renderers: mean luminance ratio and 8×8-block relative luminance errors.

use prism_math::Rgb;

/// How an image compares with a reference of the same size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comparison {
    /// Mean luminance of the image divided by that of the reference.
    pub mean_luminance_ratio: f64,
    /// Mean over the counted blocks of `|Y − Y_ref| / Y_ref`.
    pub block_error_mean: f64,
    /// 95th percentile of the same block errors.
    pub block_error_p95: f64,
    /// Blocks counted: those whose reference luminance is above 1 % of the image mean.
    pub blocks: usize,
    /// Root mean square of the per-pixel, per-channel differences (linear radiance), the
    /// error measure of convergence studies.
    pub rmse: f64,
}

/// Compares `image` against `reference` (both `width × height`, row-major). Luminance is
/// `Y = 0.2126 R + 0.7152 G + 0.0722 B`; each image is averaged over `block × block` pixel
/// blocks (partial blocks at the right and bottom edges are dropped); blocks whose reference
/// luminance is at most 1 % of the reference image's mean are skipped.
pub fn compare(
    image: &[Rgb],
    reference: &[Rgb],
    width: usize,
    height: usize,
    block: usize,
) -> Comparison {
    assert_eq!(image.len(), width * height, "image size");
    assert_eq!(reference.len(), width * height, "reference size");
    let lum = |c: &Rgb| c.luminance() as f64;
    let mean = |img: &[Rgb]| img.iter().map(lum).sum::<f64>() / img.len() as f64;
    let (mean_img, mean_ref) = (mean(image), mean(reference));
    let mut errors = Vec::new();
    for by in 0..height / block {
        for bx in 0..width / block {
            let (mut yi, mut yr) = (0.0, 0.0);
            for y in by * block..(by + 1) * block {
                for x in bx * block..(bx + 1) * block {
                    yi += lum(&image[y * width + x]);
                    yr += lum(&reference[y * width + x]);
                }
            }
            let n = (block * block) as f64;
            let (yi, yr) = (yi / n, yr / n);
            if yr > 0.01 * mean_ref {
                errors.push((yi - yr).abs() / yr);
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let block_error_mean = if errors.is_empty() {
        0.0
    } else {
        errors.iter().sum::<f64>() / errors.len() as f64
    };
    let block_error_p95 = if errors.is_empty() {
        0.0
    } else {
        errors[((errors.len() as f64 * 0.95).ceil() as usize).clamp(1, errors.len()) - 1]
    };
    let squared: f64 = image
        .iter()
        .zip(reference)
        .map(|(a, b)| {
            let d = (*a - *b).to_array();
            d.iter().map(|c| (*c as f64).powi(2)).sum::<f64>()
        })
        .sum();
    Comparison {
        rmse: (squared / (3 * image.len()) as f64).sqrt(),
        mean_luminance_ratio: mean_img / mean_ref,
        block_error_mean,
        block_error_p95,
        blocks: errors.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_compare_perfectly_and_scaled_ones_do_not() {
        let img: Vec<Rgb> = (0..64 * 16)
            .map(|i| Rgb::splat(0.1 + (i % 7) as f32 * 0.1))
            .collect();
        let c = compare(&img, &img, 64, 16, 8);
        assert_eq!(c.mean_luminance_ratio, 1.0);
        assert_eq!(c.block_error_mean, 0.0);
        assert_eq!(c.blocks, 16);
        assert_eq!(c.rmse, 0.0);
        let offset: Vec<Rgb> = img.iter().map(|&c| c + Rgb::new(0.3, 0.0, 0.0)).collect();
        // One channel off by 0.3 everywhere: sqrt(0.09 / 3).
        assert!((compare(&offset, &img, 64, 16, 8).rmse - 0.03f64.sqrt()).abs() < 1e-6);
        let brighter: Vec<Rgb> = img.iter().map(|&c| c * 1.1).collect();
        let c = compare(&brighter, &img, 64, 16, 8);
        assert!((c.mean_luminance_ratio - 1.1).abs() < 1e-5);
        assert!((c.block_error_mean - 0.1).abs() < 1e-5);
    }
}
