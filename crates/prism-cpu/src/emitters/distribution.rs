//! Piecewise-constant densities on `[0, 1)` and `[0, 1)²`, sampled by inverting their
//! cumulative distributions (pbrt-v4 §A.4.1 `PiecewiseConstant1D` and §A.4.2
//! `PiecewiseConstant2D`).

use prism_math::Vec2;

/// A density proportional to `n` non-negative values over equal bins of `[0, 1)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution1D {
    func: Vec<f32>,
    /// `cdf[i]` = share of the integral in bins `0..i`; `cdf[n] = 1`.
    cdf: Vec<f32>,
    /// `∫₀¹ f(x) dx = Σ fᵢ / n`.
    integral: f32,
}

impl Distribution1D {
    /// The density of `func` (values finite and ≥ 0, at least one). When every value is 0
    /// the density is uniform and [`Distribution1D::integral`] is 0.
    pub fn new(func: Vec<f32>) -> Self {
        let n = func.len().max(1);
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0f64);
        let mut sum = 0.0f64;
        for &f in &func {
            sum += f64::from(f) / n as f64;
            cdf.push(sum);
        }
        let integral = sum;
        let cdf = if integral > 0.0 {
            cdf.iter().map(|c| (c / integral) as f32).collect()
        } else {
            (0..=n).map(|i| i as f32 / n as f32).collect()
        };
        let func = if func.is_empty() { vec![0.0] } else { func };
        Self {
            func,
            cdf,
            integral: integral as f32,
        }
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.func.len()
    }

    /// Always false: there is at least one bin.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// `∫₀¹ f(x) dx` of the unnormalised values.
    pub fn integral(&self) -> f32 {
        self.integral
    }

    /// The bin of `u ∈ [0, 1)` under the inverse cdf (bins of zero probability are skipped).
    #[inline]
    fn bin(&self, u: f32) -> usize {
        let n = self.func.len();
        (self.cdf.partition_point(|&c| c <= u).max(1) - 1).min(n - 1)
    }

    /// Probability of picking bin `i` in [`Distribution1D::sample_discrete`].
    #[inline]
    pub fn discrete_pdf(&self, i: usize) -> f32 {
        self.cdf[i + 1] - self.cdf[i]
    }

    /// A bin picked with probability proportional to its value, and that probability.
    #[inline]
    pub fn sample_discrete(&self, u: f32) -> (usize, f32) {
        let i = self.bin(u);
        (i, self.discrete_pdf(i))
    }

    /// A point `x ∈ [0, 1)` with density `f(x) / ∫f`, that density, and its bin.
    #[inline]
    pub fn sample_continuous(&self, u: f32) -> (f32, f32, usize) {
        let i = self.bin(u);
        let (lo, hi) = (self.cdf[i], self.cdf[i + 1]);
        let du = if hi > lo {
            ((u - lo) / (hi - lo)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let n = self.func.len() as f32;
        let x = ((i as f32 + du) / n).min(1.0 - f32::EPSILON / 2.0);
        (x, self.pdf_bin(i), i)
    }

    /// The density of bin `i` (uniform 1 when every value is 0).
    #[inline]
    fn pdf_bin(&self, i: usize) -> f32 {
        if self.integral > 0.0 {
            self.func[i] / self.integral
        } else {
            1.0
        }
    }

    /// The density at `x ∈ [0, 1]`.
    #[inline]
    pub fn pdf(&self, x: f32) -> f32 {
        let n = self.func.len();
        let i = ((x * n as f32) as usize).min(n - 1);
        self.pdf_bin(i)
    }
}

/// A density on `[0, 1)²` proportional to a `width × height` grid of non-negative values
/// (row-major, row `j` covering `y ∈ [j/height, (j+1)/height)`): a marginal density over rows
/// and a conditional one over the columns of each row.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The density of `func` (`width · height` values, finite and ≥ 0).
    pub fn new(func: &[f32], width: usize, height: usize) -> Self {
        debug_assert_eq!(func.len(), width * height);
        let rows: Vec<_> = func
            .chunks_exact(width)
            .map(|row| Distribution1D::new(row.to_vec()))
            .collect();
        let marginal = Distribution1D::new(rows.iter().map(|r| r.integral()).collect());
        Self { rows, marginal }
    }

    /// `∫∫ f` of the unnormalised values.
    pub fn integral(&self) -> f32 {
        self.marginal.integral()
    }

    /// A point with density `f / ∫∫f` from `u` (`u.y` picks the row, `u.x` the column), and
    /// its density.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (y, pdf_y, row) = self.marginal.sample_continuous(u.y);
        let (x, pdf_x, _) = self.rows[row].sample_continuous(u.x);
        (Vec2::new(x, y), pdf_x * pdf_y)
    }

    /// The density at `p ∈ [0, 1]²`.
    #[inline]
    pub fn pdf(&self, p: Vec2) -> f32 {
        let h = self.rows.len();
        let row = ((p.y * h as f32) as usize).min(h - 1);
        self.marginal.pdf_bin(row) * self.rows[row].pdf(p.x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_d_inverts_its_cdf_and_skips_empty_bins() {
        let d = Distribution1D::new(vec![1.0, 0.0, 3.0, 0.0]);
        assert_eq!(d.integral(), 1.0);
        assert_eq!(d.sample_discrete(0.0), (0, 0.25));
        assert_eq!(d.sample_discrete(0.25), (2, 0.75));
        assert_eq!(d.sample_discrete(0.9999), (2, 0.75));
        let (x, pdf, bin) = d.sample_continuous(0.125);
        assert_eq!((x, pdf, bin), (0.125, 1.0, 0));
        let (x, pdf, bin) = d.sample_continuous(0.625);
        assert!(
            (x - 0.625).abs() < 1e-6 && pdf == 3.0 && bin == 2,
            "{x} {pdf}"
        );
        assert_eq!(d.pdf(0.3), 0.0);
        // All zero: uniform, never NaN.
        let z = Distribution1D::new(vec![0.0; 3]);
        let (x, pdf, _) = z.sample_continuous(0.5);
        assert!((x - 0.5).abs() < 1e-6 && pdf == 1.0);
    }

    #[test]
    fn two_d_density_integrates_to_one_and_matches_its_samples() {
        let f = [0.0, 1.0, 2.0, 0.5, 4.0, 0.0];
        let d = Distribution2D::new(&f, 3, 2);
        let n = 60;
        let mut total = 0.0;
        let mut hist = [0.0f32; 6];
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                total += d.pdf(u) / (n * n) as f32;
                let (p, pdf) = d.sample(u);
                assert!((pdf - d.pdf(p)).abs() < 1e-5, "{p} {pdf}");
                let cell = (p.y * 2.0) as usize * 3 + (p.x * 3.0) as usize;
                hist[cell] += 1.0 / (n * n) as f32;
            }
        }
        assert!((total - 1.0).abs() < 1e-4, "{total}");
        let sum: f32 = f.iter().sum();
        for (h, v) in hist.iter().zip(f) {
            assert!((h - v / sum).abs() < 0.01, "{hist:?}");
        }
    }
}
