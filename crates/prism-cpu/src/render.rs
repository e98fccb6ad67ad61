//! The image loop: the frame is cut into bands of rows rendered in parallel, each straight
//! into its own rows of the frame buffer; each pixel's samples are summed in a fixed order and
//! added to the pixel once per pass, so the image does not depend on the thread count.

use crate::camera::Camera;
use crate::filter::FilterSampler;
use crate::integrator::{Integrator, TraceStats};
use crate::sampler::{IndependentSampler, Sampler, SequenceSampler};
use crate::world::World;
use prism_core::{FrameBuffer, RenderProgress, RenderSettings, View};
use prism_math::{Ray, Vec2};
use rayon::prelude::*;

/// Rows per band, the unit of parallel work (and of progress). Two rows of an 800-pixel
/// image make 256 bands per frame: fine enough that both threads stay busy to the end, large
/// enough that scheduling costs nothing measurable.
pub const BAND_ROWS: u32 = 2;

/// Renders `settings.spp` samples per pixel of `world` seen through `view` into `frame`,
/// on the current rayon pool. Returns what was traced.
///
/// Every band adds its pixels' sums to its own rows of `frame` in place (no per-band buffers:
/// at 30 frames a second their allocation, page faults included, was a few percent of a
/// frame). A pixel receives exactly one addition per pass, of the sum of its samples in
/// sample order, so the result is the same bit for bit whatever the order of the bands.
pub fn render_pass(
    world: &World,
    view: &View,
    settings: &RenderSettings,
    frame: &mut FrameBuffer,
    progress: &dyn RenderProgress,
) -> TraceStats {
    let (width, height) = (frame.width(), frame.height());
    let camera = Camera::new(view, width, height).with_motion(world.camera_motion.clone());
    let first_sample = frame.samples_per_pixel() as u64;
    progress.begin(height.div_ceil(BAND_ROWS) as u64);
    let integrator = Integrator::new(world, settings);
    let cook = match &integrator {
        Integrator::Cook(c) => Some((c, CookCamera::new(camera.clone(), view, settings))),
        _ => None,
    };
    let band_pixels = (BAND_ROWS * width) as usize;
    let total = frame
        .sums_mut()
        .par_chunks_mut(band_pixels)
        .enumerate()
        .map(|(band, sums)| {
            let mut stats = TraceStats::default();
            let y0 = band as u32 * BAND_ROWS;
            let pixels = sums
                .chunks_mut(width as usize)
                .enumerate()
                .flat_map(|(row, line)| {
                    let y = y0 + row as u32;
                    line.iter_mut()
                        .enumerate()
                        .map(move |(x, s)| (x as u32, y, s))
                });
            for (x, y, pixel_sum) in pixels {
                let pixel_index = y as u64 * width as u64 + x as u64;
                let mut sum = [0.0f64; 3];
                for s in 0..settings.spp as u64 {
                    let l = match &cook {
                        Some((cook, camera)) => {
                            let mut sampler = camera.sampler(pixel_index, first_sample + s);
                            let (ray, w) = camera.ray(x, y, &mut sampler);
                            w * cook.radiance(&ray, &mut sampler, &mut stats)
                        }
                        None => {
                            let ray =
                                camera_ray(&camera, settings, pixel_index, x, y, first_sample + s);
                            integrator.radiance(&ray, &mut stats)
                        }
                    };
                    sum[0] += l.r as f64;
                    sum[1] += l.g as f64;
                    sum[2] += l.b as f64;
                }
                // As `FrameBuffer::add_to_pixel`.
                pixel_sum[0] += sum[0];
                pixel_sum[1] += sum[1];
                pixel_sum[2] += sum[2];
            }
            progress.advance(1);
            stats
        })
        .reduce(TraceStats::default, |a, b| a.merge(&b));
    frame.end_pass(settings.spp);
    progress.finish();
    total
}

/// The camera samples of the `cook` integrator: each sample of a pixel draws, in this order,
/// its offset from the pixel centre (2-D, importance-sampled from the pixel filter; the
/// sample's value is then multiplied by the filter weight), its point on the lens (2-D) and its
/// instant in the shutter interval (1-D); the integrator draws the following dimensions.
/// Without `settings.jitter` every sample goes through the pixel centre with weight 1.
pub struct CookCamera {
    camera: Camera,
    filter: FilterSampler,
    settings: RenderSettings,
    shutter: (f32, f32),
}

impl CookCamera {
    /// The camera samples of `camera` (made from `view`) under `settings`.
    pub fn new(camera: Camera, view: &View, settings: &RenderSettings) -> Self {
        Self {
            camera,
            filter: FilterSampler::new(settings.filter),
            settings: *settings,
            shutter: (view.shutter_open, view.shutter_close),
        }
    }

    /// The sampler of sample `sample` of pixel `pixel_index` (`y · width + x`).
    #[inline]
    pub fn sampler(&self, pixel_index: u64, sample: u64) -> SequenceSampler {
        SequenceSampler::new(
            self.settings.sequence,
            pixel_index,
            sample,
            self.settings.seed,
        )
    }

    /// The camera ray of pixel `(x, y)` for the sample `sampler` belongs to, and its filter
    /// weight.
    #[inline]
    pub fn ray<S: Sampler>(&self, x: u32, y: u32, sampler: &mut S) -> (Ray, f32) {
        let u_pixel = sampler.next_2d();
        let u_lens = sampler.next_2d();
        let u_time = sampler.next_1d();
        let (offset, weight) = if self.settings.jitter {
            self.filter.sample(u_pixel)
        } else {
            (Vec2::ZERO, 1.0)
        };
        let raster = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) + offset;
        let (open, close) = self.shutter;
        let time = if close > open {
            open + u_time * (close - open)
        } else {
            open
        };
        (self.camera.lens_ray_at(raster, u_lens, time), weight)
    }
}

/// The camera ray of sample `sample` of pixel `(x, y)` (`pixel_index = y · width + x`): through
/// the pixel centre, or jittered within the pixel by the sample's own random numbers when
/// `settings.jitter` is set. Rendering and `prism explain` both start here.
#[inline]
pub fn camera_ray(
    camera: &Camera,
    settings: &RenderSettings,
    pixel_index: u64,
    x: u32,
    y: u32,
    sample: u64,
) -> Ray {
    let jitter = if settings.jitter {
        IndependentSampler::new(pixel_index, sample, settings.seed).next_2d()
    } else {
        Vec2::splat(0.5)
    };
    camera.shutter_ray(Vec2::new(x as f32, y as f32) + jitter)
}
