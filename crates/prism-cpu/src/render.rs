//! The image loop: the frame is cut into tiles rendered in parallel; each pixel's samples
//! are summed in a fixed order, so the image does not depend on the thread count.

use crate::camera::Camera;
use crate::filter::FilterSampler;
use crate::integrator::{Integrator, TraceStats};
use crate::sampler::{IndependentSampler, Sampler, SequenceSampler};
use crate::world::World;
use prism_core::{FrameBuffer, RenderProgress, RenderSettings, View};
use prism_math::{Ray, Vec2};
use rayon::prelude::*;

/// Edge length of a square tile, pixels.
pub const TILE_SIZE: u32 = 16;

/// A rectangle of pixels.
#[derive(Clone, Copy, Debug)]
struct Tile {
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
}

/// Renders `settings.spp` samples per pixel of `world` seen through `view` into `frame`,
/// on the current rayon pool. Returns what was traced.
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
    let tiles: Vec<Tile> = (0..height.div_ceil(TILE_SIZE))
        .flat_map(|ty| {
            (0..width.div_ceil(TILE_SIZE)).map(move |tx| Tile {
                x0: tx * TILE_SIZE,
                y0: ty * TILE_SIZE,
                x1: ((tx + 1) * TILE_SIZE).min(width),
                y1: ((ty + 1) * TILE_SIZE).min(height),
            })
        })
        .collect();
    progress.begin(tiles.len() as u64);
    let integrator = Integrator::new(world, settings);
    let cook = match &integrator {
        Integrator::Cook(c) => Some((c, CookCamera::new(camera.clone(), view, settings))),
        _ => None,
    };
    let results: Vec<(Tile, Vec<[f64; 3]>, TraceStats)> = tiles
        .par_iter()
        .map(|&tile| {
            let mut stats = TraceStats::default();
            let mut sums = Vec::with_capacity(((tile.x1 - tile.x0) * (tile.y1 - tile.y0)) as usize);
            for y in tile.y0..tile.y1 {
                for x in tile.x0..tile.x1 {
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
                                let ray = camera_ray(
                                    &camera,
                                    settings,
                                    pixel_index,
                                    x,
                                    y,
                                    first_sample + s,
                                );
                                integrator.radiance(&ray, &mut stats)
                            }
                        };
                        sum[0] += l.r as f64;
                        sum[1] += l.g as f64;
                        sum[2] += l.b as f64;
                    }
                    sums.push(sum);
                }
            }
            progress.advance(1);
            (tile, sums, stats)
        })
        .collect();
    let mut total = TraceStats::default();
    for (tile, sums, stats) in results {
        let mut it = sums.into_iter();
        for y in tile.y0..tile.y1 {
            for x in tile.x0..tile.x1 {
                if let Some(s) = it.next() {
                    frame.add_to_pixel(x, y, s);
                }
            }
        }
        total = total.merge(&stats);
    }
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
