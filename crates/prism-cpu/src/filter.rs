//! Pixel reconstruction filters and their importance sampling (filter importance sampling:
//! Ernst et al., "Filter Importance Sampling", IEEE RT 2006; pbrt-v4 §8.8.3).
//!
//! Every filter here is separable, `f(x, y) = f₁(x)·f₁(y)`. A camera sample's offset from the
//! pixel centre is drawn with density `p ∝ |f̃|`, a 256-bin piecewise-constant tabulation of
//! `|f₁|` per axis, and carries the weight `w = f(x, y) / (p(x, y) · ∫f)`. Then
//! `E[w·L] = ∫ f·L / ∫ f`: the filtered pixel value, estimated by the plain mean of `w·L` over
//! the pixel's samples. Each sample contributes to its own pixel only, so tiles stay
//! independent and images deterministic. For the box filter `w = 1`; for positive filters
//! `w` is nearly constant; Mitchell–Netravali's negative lobes give negative weights.

use prism_math::Vec2;

pub use prism_core::PixelFilter;

/// Bins of the per-axis tabulation.
const BINS: usize = 256;

/// Draws pixel offsets with density proportional to a filter's magnitude; built once per
/// render.
#[derive(Clone, Debug)]
pub struct FilterSampler {
    filter: PixelFilter,
    radius: f32,
    /// Normalised cumulative distribution of `|f₁|` over the bins (`BINS + 1` entries).
    cdf: Vec<f32>,
    /// Density of each bin, per pixel of offset.
    pdf: Vec<f32>,
    /// `∫ f` over the support (2-D), for the weight's normalisation.
    integral: f32,
}

impl FilterSampler {
    /// Tabulates `filter`.
    pub fn new(filter: PixelFilter) -> Self {
        let radius = filter.radius();
        let width = 2.0 * radius / BINS as f32;
        // Midpoint rule per bin; the box filter is exact, the others accurate to ~1e-5.
        let values: Vec<f32> = (0..BINS)
            .map(|i| filter.eval_1d(-radius + (i as f32 + 0.5) * width))
            .collect();
        let abs_total: f32 = values.iter().map(|v| v.abs()).sum::<f32>() * width;
        let signed_total: f32 = values.iter().sum::<f32>() * width;
        let mut cdf = Vec::with_capacity(BINS + 1);
        cdf.push(0.0);
        let mut acc = 0.0;
        for v in &values {
            acc += v.abs() * width / abs_total;
            cdf.push(acc);
        }
        *cdf.last_mut().expect("BINS + 1 entries") = 1.0;
        let pdf = values.iter().map(|v| v.abs() / abs_total).collect();
        Self {
            filter,
            radius,
            cdf,
            pdf,
            integral: signed_total * signed_total,
        }
    }

    /// The filter.
    pub fn filter(&self) -> PixelFilter {
        self.filter
    }

    fn sample_1d(&self, u: f32) -> (f32, f32) {
        let bin = self.cdf.partition_point(|&c| c <= u).clamp(1, BINS) - 1;
        let (c0, c1) = (self.cdf[bin], self.cdf[bin + 1]);
        let frac = if c1 > c0 {
            ((u - c0) / (c1 - c0)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let width = 2.0 * self.radius / BINS as f32;
        (-self.radius + (bin as f32 + frac) * width, self.pdf[bin])
    }

    /// An offset from the pixel centre for `u ∈ [0,1)²` and its weight
    /// `f(offset) / (p(offset) · ∫f)`.
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (x, px) = self.sample_1d(u.x);
        let (y, py) = self.sample_1d(u.y);
        let offset = Vec2::new(x, y);
        let p = px * py;
        let w = if p > 0.0 {
            self.filter.eval(offset) / (p * self.integral)
        } else {
            0.0
        };
        (offset, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filters() -> [PixelFilter; 5] {
        [
            PixelFilter::Box { radius: 0.5 },
            PixelFilter::Tent { radius: 1.0 },
            PixelFilter::Gaussian { radius: 1.5 },
            PixelFilter::Mitchell { radius: 2.0 },
            PixelFilter::BlackmanHarris { radius: 2.0 },
        ]
    }

    #[test]
    fn profiles_peak_at_the_centre_and_vanish_at_the_support() {
        for f in filters() {
            let r = f.radius();
            assert!(f.eval_1d(0.0) > 0.0);
            assert!(f.eval_1d(0.0) >= f.eval_1d(0.3 * r), "{f:?}");
            assert_eq!(f.eval_1d(1.01 * r), 0.0);
            assert!(
                f.eval_1d(0.999 * r).abs() < 0.02 * f.eval_1d(0.0)
                    || matches!(f, PixelFilter::Box { .. }),
                "{f:?}"
            );
        }
        // Mitchell–Netravali has its negative lobe between 1 and 2 (of its natural support).
        assert!(PixelFilter::Mitchell { radius: 2.0 }.eval_1d(1.5) < 0.0);
    }

    #[test]
    fn box_filter_samples_the_pixel_uniformly_with_unit_weight() {
        let s = FilterSampler::new(PixelFilter::Box { radius: 0.5 });
        for (u, x) in [(0.0, -0.5), (0.25, -0.25), (0.5, 0.0), (0.999, 0.499)] {
            let (o, w) = s.sample(Vec2::new(u, 0.5));
            assert!((o.x - x).abs() < 1e-3, "{u} → {}", o.x);
            assert!((w - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn weighted_samples_estimate_the_normalised_filter_integral() {
        // Per axis, E[w₁ · g(x)] = ∫ f₁ g / ∫ f₁: with g = 1 it is 1, with g = x² the filter's
        // variance. Stratified u resolves every bin; the 2-D weight is the product of two.
        for f in filters() {
            let s = FilterSampler::new(f);
            let integral_1d = s.integral.sqrt();
            let n = 200_000;
            let (mut mean_w, mut mean_x2) = (0.0f64, 0.0f64);
            for i in 0..n {
                let (x, p) = s.sample_1d((i as f32 + 0.5) / n as f32);
                let w = f.eval_1d(x) / (p * integral_1d);
                mean_w += w as f64;
                mean_x2 += (w * x * x) as f64;
            }
            let (mean_w, mean_x2) = (mean_w / n as f64, mean_x2 / n as f64);
            let r = f.radius();
            let m = 20000;
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for k in 0..m {
                let x = -r + (k as f32 + 0.5) * 2.0 * r / m as f32;
                num += (f.eval_1d(x) * x * x) as f64;
                den += f.eval_1d(x) as f64;
            }
            assert!((mean_w - 1.0).abs() < 1e-3, "{f:?}: mean weight {mean_w}");
            let var = num / den;
            assert!(
                (mean_x2 - var).abs() < 2e-3 * (1.0 + var),
                "{f:?}: {mean_x2} vs {var}"
            );
            // And the 2-D sample's weight is the product of the axes'.
            let (o, w) = s.sample(Vec2::new(0.3, 0.7));
            let (x, px) = s.sample_1d(0.3);
            let (y, py) = s.sample_1d(0.7);
            assert_eq!(o, Vec2::new(x, y));
            let w1 = |v: f32, p: f32| f.eval_1d(v) / (p * integral_1d);
            assert!((w - w1(x, px) * w1(y, py)).abs() < 1e-4 * w.abs().max(1.0));
        }
    }
}
