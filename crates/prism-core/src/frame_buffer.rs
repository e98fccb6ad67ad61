//! The image a core renders into: linear RGB sums that accumulate over passes.

use crate::{CoreError, MAX_IMAGE_SIDE};
use prism_math::Rgb;

/// A `width × height` image of linear RGB that accumulates samples: each pass adds every
/// pixel's sample sum and the number of samples it took. Sums are `f64` so that long
/// progressive renders do not lose precision. Pixels are row-major, row 0 at the top.
///
/// [`FrameBuffer::clear`] does not zero the sums (at the viewer's frame rate that fill was
/// 1.7 % of a frame's instructions): it marks them stale, and they are zeroed only if read
/// through [`FrameBuffer::sums_mut`] or [`FrameBuffer::add_to_pixel`]; a renderer that writes
/// every pixel takes [`FrameBuffer::pass_sums_mut`] and overwrites them instead.
#[derive(Clone, Debug)]
pub struct FrameBuffer {
    width: u32,
    height: u32,
    sums: Vec<[f64; 3]>,
    samples_per_pixel: u32,
    /// The sums hold leftovers of samples forgotten by `clear`, to be zeroed before use.
    stale: bool,
}

/// Equal sizes and sample counts, and equal sums where there are samples (the sums of a buffer
/// without any are not looked at: they may be stale).
impl PartialEq for FrameBuffer {
    fn eq(&self, other: &Self) -> bool {
        self.width == other.width
            && self.height == other.height
            && self.samples_per_pixel == other.samples_per_pixel
            && (self.samples_per_pixel == 0 || self.sums == other.sums)
    }
}

impl FrameBuffer {
    /// An empty (zero-sample) buffer. Fails unless both sides are in `1..=MAX_IMAGE_SIDE`,
    /// before any memory is committed.
    pub fn new(width: u32, height: u32) -> Result<Self, CoreError> {
        for (name, side) in [("width", width), ("height", height)] {
            if side == 0 || side > MAX_IMAGE_SIDE {
                return Err(CoreError::InvalidSettings(format!(
                    "image {name} {side} is outside 1..={MAX_IMAGE_SIDE}"
                )));
            }
        }
        Ok(Self {
            width,
            height,
            sums: vec![[0.0; 3]; width as usize * height as usize],
            samples_per_pixel: 0,
            stale: false,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Samples accumulated in every pixel so far.
    pub fn samples_per_pixel(&self) -> u32 {
        self.samples_per_pixel
    }

    /// Forgets every sample (a restart: the camera or the scene changed). The sums are only
    /// marked stale, not zeroed (see the type's doc).
    pub fn clear(&mut self) {
        self.samples_per_pixel = 0;
        self.stale = true;
    }

    /// Zeroes stale sums (left by [`FrameBuffer::clear`]) before they are added to.
    fn zero_if_stale(&mut self) {
        if self.stale {
            self.sums.fill([0.0; 3]);
            self.stale = false;
        }
    }

    /// Adds `sum`, the sum of this pass's samples of pixel `(x, y)`.
    #[inline]
    pub fn add_to_pixel(&mut self, x: u32, y: u32, sum: [f64; 3]) {
        self.zero_if_stale();
        let s = &mut self.sums[(y * self.width + x) as usize];
        s[0] += sum[0];
        s[1] += sum[1];
        s[2] += sum[2];
    }

    /// Every pixel's sums, row-major from the top row, for a renderer that adds a pass in
    /// place (each pixel's sum of this pass added once, as [`FrameBuffer::add_to_pixel`] does;
    /// then [`FrameBuffer::end_pass`]).
    #[inline]
    pub fn sums_mut(&mut self) -> &mut [[f64; 3]] {
        self.zero_if_stale();
        &mut self.sums
    }

    /// Every pixel's sums, as [`FrameBuffer::sums_mut`], for a renderer that writes each pixel
    /// exactly once in this pass, and whether it must overwrite them (`true`: the buffer holds
    /// no samples and its sums may be stale; write `+0 + s`, the same bits as adding `s` to a
    /// zeroed sum) rather than add to them (`false`). Then [`FrameBuffer::end_pass`].
    #[inline]
    pub fn pass_sums_mut(&mut self) -> (&mut [[f64; 3]], bool) {
        (&mut self.sums, self.samples_per_pixel == 0)
    }

    /// Closes a pass in which every pixel received `spp` samples.
    pub fn end_pass(&mut self, spp: u32) {
        self.samples_per_pixel += spp;
        self.stale = false;
    }

    /// The mean of pixel `(x, y)`'s samples (black before any sample).
    pub fn pixel(&self, x: u32, y: u32) -> Rgb {
        self.mean(self.sums[(y * self.width + x) as usize])
    }

    /// Row `y`'s means into `out` as `r, g, b` of each pixel left to right (`3 × width`
    /// values), the same values as [`FrameBuffer::pixel`]. For the viewer, which converts
    /// every pixel of every frame for display: one pass over the row's sums, its divisions
    /// vectorised (`vdivpd`, four at a time; the same IEEE division as one at a time).
    pub fn row_means(&self, y: u32, out: &mut [f32]) {
        let w = self.width as usize;
        let sums = self.sums[y as usize * w..][..w].as_flattened();
        let out = &mut out[..3 * w];
        if self.samples_per_pixel == 0 {
            out.fill(0.0);
            return;
        }
        let n = self.samples_per_pixel as f64;
        for (o, &s) in out.iter_mut().zip(sums) {
            *o = (s / n) as f32;
        }
    }

    /// Every pixel's mean, row-major from the top row.
    pub fn to_rgb(&self) -> Vec<Rgb> {
        self.sums.iter().map(|&s| self.mean(s)).collect()
    }

    fn mean(&self, s: [f64; 3]) -> Rgb {
        if self.samples_per_pixel == 0 {
            return Rgb::BLACK;
        }
        let n = self.samples_per_pixel as f64;
        Rgb::new((s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_impossible_sizes() {
        assert!(FrameBuffer::new(0, 10).is_err());
        assert!(FrameBuffer::new(10, MAX_IMAGE_SIDE + 1).is_err());
        assert!(FrameBuffer::new(MAX_IMAGE_SIDE, 1).is_ok());
    }

    #[test]
    fn accumulates_means_over_passes() {
        let mut fb = FrameBuffer::new(2, 1).unwrap();
        fb.add_to_pixel(1, 0, [1.0, 2.0, 3.0]);
        fb.end_pass(1);
        fb.add_to_pixel(1, 0, [3.0, 2.0, 1.0]);
        fb.end_pass(1);
        assert_eq!(fb.pixel(1, 0), Rgb::new(2.0, 2.0, 2.0));
        assert_eq!(fb.pixel(0, 0), Rgb::BLACK);
        fb.clear();
        assert_eq!(fb.samples_per_pixel(), 0);
        assert_eq!(fb.pixel(1, 0), Rgb::BLACK);
        assert_eq!(fb, FrameBuffer::new(2, 1).unwrap());
    }

    #[test]
    fn a_cleared_buffer_starts_again_from_zero() {
        let mut fb = FrameBuffer::new(2, 1).unwrap();
        fb.add_to_pixel(0, 0, [4.0, 4.0, 4.0]);
        fb.end_pass(1);
        fb.clear();
        // Added to: the stale sums are zeroed first.
        fb.add_to_pixel(1, 0, [1.0, 2.0, 3.0]);
        fb.end_pass(1);
        assert_eq!(fb.pixel(0, 0), Rgb::BLACK);
        assert_eq!(fb.pixel(1, 0), Rgb::new(1.0, 2.0, 3.0));
        // Through `sums_mut`, the same.
        fb.clear();
        assert_eq!(fb.sums_mut(), &[[0.0; 3]; 2]);
        // A pass is told to overwrite exactly when the buffer has no samples.
        fb.clear();
        fb.end_pass(0);
        let (_, overwrite) = fb.pass_sums_mut();
        assert!(overwrite);
        fb.end_pass(1);
        assert!(!fb.pass_sums_mut().1);
    }

    /// The plain mean of one channel.
    fn divided(s: f64, n: u32) -> f32 {
        (s / n as f64) as f32
    }

    /// SplitMix64, for reproducible cases without a dependency.
    fn next(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    #[test]
    fn row_means_and_to_rgb_are_the_pixels() {
        let mut fb = FrameBuffer::new(3, 2).unwrap();
        let mut row = [f32::NAN; 10];
        fb.row_means(1, &mut row);
        assert_eq!(row[..9], [0.0; 9], "black before any sample");
        let mut state = 3;
        for _ in 0..3 {
            for y in 0..2 {
                for x in 0..3 {
                    let mut v =
                        || f32::from_bits(0x3C00_0000 + (next(&mut state) % 0x0400_0000) as u32);
                    let sum = [v() as f64, v() as f64, v() as f64];
                    fb.add_to_pixel(x, y, sum);
                }
            }
            fb.end_pass(1);
        }
        // Odd values: the vectorised loop divides them as one division at a time does.
        fb.sums[4] = [f64::MIN_POSITIVE, 1e300, f64::NAN];
        fb.sums[2] = [-0.0, f64::INFINITY, 5e-324];
        let all = fb.to_rgb();
        row = [f32::NAN; 10];
        for y in 0..2 {
            fb.row_means(y, &mut row);
            assert!(row[9].is_nan(), "only 3 × width values are written");
            for x in 0..3 {
                let i = 3 * x as usize;
                let bits = |c: Rgb| [c.r, c.g, c.b].map(f32::to_bits);
                let s = fb.sums[(y * 3 + x) as usize];
                let want = Rgb::new(divided(s[0], 3), divided(s[1], 3), divided(s[2], 3));
                assert_eq!(
                    [row[i], row[i + 1], row[i + 2]].map(f32::to_bits),
                    bits(want)
                );
                assert_eq!(bits(fb.pixel(x, y)), bits(want));
                assert_eq!(bits(all[(y * 3 + x) as usize]), bits(want));
            }
        }
    }
}
