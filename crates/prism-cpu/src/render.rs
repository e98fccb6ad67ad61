//! The image loop: the frame is cut into bands of rows rendered in parallel, each straight
//! into its own rows of the frame buffer; each pixel's samples are summed in a fixed order and
//! added to the pixel once per pass, so the image does not depend on the thread count.

use crate::camera::Camera;
use crate::filter::FilterSampler;
use crate::integrator::whitted::{Wavefront, Whitted};
use crate::integrator::{Integrator, TraceStats};
use crate::sampler::{IndependentSampler, PixelJitter, Sampler, SequenceSampler};
use crate::world::World;
use prism_core::{FrameBuffer, RenderProgress, RenderSettings, View};
use prism_math::{Ray, Rgb, Vec2, Vec3};
use rayon::prelude::*;
use std::sync::{Mutex, MutexGuard};

/// Rows per band, the unit of parallel work (and of progress). Two rows of an 800-pixel
/// image make 256 bands per frame: fine enough that both threads stay busy to the end, large
/// enough that scheduling costs nothing measurable.
pub const BAND_ROWS: u32 = 2;

/// Renders `settings.spp` samples per pixel of `world` seen through `view` into `frame`,
/// on the current rayon pool. Returns what was traced. With `wavefront`, the Whitted
/// integrator traces batches of [`WAVE_BATCH`] pixels breadth first where the world allows
/// ([`Whitted::breadth_first`]); the image is the same either way.
///
/// Every band adds its pixels' sums to its own rows of `frame` in place (no per-band buffers:
/// at 30 frames a second their allocation, page faults included, was a few percent of a
/// frame). A pixel receives exactly one addition per pass, of the sum of its samples in
/// sample order, so the result is the same bit for bit whatever the order of the bands. The
/// first pass after `FrameBuffer::clear` overwrites instead (`FrameBuffer::pass_sums_mut`):
/// the clear leaves the sums unzeroed.
pub fn render_pass(
    world: &World,
    view: &View,
    settings: &RenderSettings,
    wavefront: bool,
    frame: &mut FrameBuffer,
    progress: &dyn RenderProgress,
    workers: &mut WorkerBuffers,
) -> TraceStats {
    let (width, height) = (frame.width(), frame.height());
    let workers = workers.for_threads(rayon::current_num_threads());
    let camera = Camera::new(view, width, height).with_motion(world.camera_motion.clone());
    let first_sample = frame.samples_per_pixel() as u64;
    progress.begin(height.div_ceil(BAND_ROWS) as u64);
    let integrator = Integrator::new(world, settings);
    let cook = match &integrator {
        Integrator::Cook(c) => Some((c, CookCamera::new(camera.clone(), view, settings))),
        _ => None,
    };
    let wavefront = match &integrator {
        Integrator::Whitted(w) if wavefront && w.breadth_first() => Some(w),
        _ => None,
    };
    let band_pixels = (BAND_ROWS * width) as usize;
    // The first pass after a clear overwrites the (unzeroed) sums: every pixel is written once.
    let (frame_sums, overwrite) = frame.pass_sums_mut();
    let total = frame_sums
        .par_chunks_mut(band_pixels)
        .enumerate()
        // Every band its own piece of work: otherwise rayon hands out runs of bands that,
        // once begun, cannot be stolen, and on two threads one ran out of work ~3 ms before
        // the other finished (a tenth of a viewer frame).
        .with_max_len(1)
        .map(|(band, sums)| {
            let mut buffers = workers.of_current_thread();
            let buffers = &mut *buffers;
            let mut stats = TraceStats::default();
            let y0 = band as u32 * BAND_ROWS;
            for (row, line) in sums.chunks_mut(width as usize).enumerate() {
                let y = y0 + row as u32;
                if let Some(whitted) = wavefront {
                    for (chunk, pixels) in line.chunks_mut(WAVE_BATCH).enumerate() {
                        let batch = Batch {
                            x0: (chunk * WAVE_BATCH) as u32,
                            y,
                            width,
                            first_sample,
                            overwrite,
                        };
                        batch.render_wavefront(
                            whitted, buffers, &camera, settings, pixels, &mut stats,
                        );
                    }
                    continue;
                }
                for (chunk, pixels) in line.chunks_mut(RAY_BATCH).enumerate() {
                    let x0 = (chunk * RAY_BATCH) as u32;
                    let batch = Batch {
                        x0,
                        y,
                        width,
                        first_sample,
                        overwrite,
                    };
                    match &cook {
                        Some((cook, camera)) => {
                            batch.render_cook(cook, camera, settings, pixels, &mut stats)
                        }
                        None => {
                            batch.render_plain(&integrator, &camera, settings, pixels, &mut stats)
                        }
                    }
                }
            }
            progress.advance(1);
            stats
        })
        .reduce(TraceStats::default, |a, b| a.merge(&b));
    frame.end_pass(settings.spp);
    progress.finish();
    total
}

/// Pixels per batch of camera rays: a batch's camera rays are all made before the first is
/// traced. Each ray is a chain of dependent divisions and square roots (and the jitter's
/// hash a chain of multiplications); made one at a time between two traces, each waited for
/// its own latencies, while a batch of independent ones overlaps them (the camera rays were
/// 12 % of a frame of the default scene made one by one).
const RAY_BATCH: usize = 16;

/// Pixels per batch of the breadth-first Whitted trace ([`Wavefront`]): a batch's camera rays
/// are traced level by level together, so that each level's queries take many rays at once.
pub const WAVE_BATCH: usize = 256;

/// The buffers of a render's workers, one set per thread of the pool, kept from pass to pass
/// (by the render core): the breadth-first trace's buffers grow to what a batch needs once,
/// instead of once per piece of work that rayon splits off (`map_init`: 14 times a frame on
/// two threads), each growth a run of allocations and page faults. What a buffer holds
/// between batches is never read, so the image does not depend on which set a band gets.
#[derive(Default)]
pub struct WorkerBuffers {
    slots: Vec<Mutex<WaveBuffers>>,
}

impl WorkerBuffers {
    /// At least `threads` sets (grown, never shrunk: a core keeps pools of several sizes).
    fn for_threads(&mut self, threads: usize) -> &Self {
        let threads = threads.max(1);
        if self.slots.len() < threads {
            self.slots.resize_with(threads, Mutex::default);
        }
        self
    }

    /// The set of the current rayon thread (the first outside a pool). Locked per band:
    /// nothing in a band waits on other rayon work, so a thread never asks for its set while
    /// it holds it, and no two threads share an index, so the lock is never contended.
    fn of_current_thread(&self) -> MutexGuard<'_, WaveBuffers> {
        let index = rayon::current_thread_index().unwrap_or(0) % self.slots.len();
        // A panic in another band poisons nothing we read: the buffers are scratch.
        self.slots[index]
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

/// What a worker keeps from batch to batch of the breadth-first trace: its buffers, the
/// batch's camera rays, their values and the pixels' sums of samples.
#[derive(Default)]
struct WaveBuffers {
    wave: Wavefront,
    rays: Vec<Ray>,
    values: Vec<Rgb>,
    sums: Vec<[f64; 3]>,
}

/// A run of at most [`RAY_BATCH`] (or [`WAVE_BATCH`]) pixels of one row: `(x0, y)` the first, `first_sample` the
/// first sample of the pass; `overwrite`: the pass writes the pixels' sums rather than adding
/// to them ([`FrameBuffer::pass_sums_mut`]).
struct Batch {
    x0: u32,
    y: u32,
    width: u32,
    first_sample: u64,
    overwrite: bool,
}

impl Batch {
    /// The index `y · width + x` of the batch's pixel `i`.
    #[inline]
    fn pixel_index(&self, i: usize) -> u64 {
        self.y as u64 * self.width as u64 + (self.x0 + i as u32) as u64
    }

    /// Adds the sum of `settings.spp` samples of each pixel of the batch (sample order) to
    /// its entry of `pixels`, the `cook` integrator drawing its camera samples.
    #[inline]
    fn render_cook(
        &self,
        cook: &crate::integrator::cook::Cook,
        camera: &CookCamera,
        settings: &RenderSettings,
        pixels: &mut [[f64; 3]],
        stats: &mut TraceStats,
    ) {
        for (i, pixel_sum) in pixels.iter_mut().enumerate() {
            let (x, pixel_index) = (self.x0 + i as u32, self.pixel_index(i));
            let mut sum = [0.0f64; 3];
            for s in 0..settings.spp as u64 {
                let mut sampler = camera.sampler(pixel_index, self.first_sample + s);
                let (ray, w) = camera.ray(x, self.y, &mut sampler);
                add(&mut sum, w * cook.radiance(&ray, &mut sampler, stats));
            }
            add_sum(pixel_sum, &sum, self.overwrite);
        }
    }

    /// [`Batch::render_cook`] for the integrators whose camera ray is [`camera_ray`]: per
    /// sample, the batch's camera rays first (the same rays, made four at a time), then their
    /// traces.
    #[inline]
    fn render_plain(
        &self,
        integrator: &Integrator,
        camera: &Camera,
        settings: &RenderSettings,
        pixels: &mut [[f64; 3]],
        stats: &mut TraceStats,
    ) {
        let n = pixels.len().min(RAY_BATCH);
        let mut rays = [Ray::new(Vec3::ZERO, Vec3::NEG_Z); RAY_BATCH];
        let rays = &mut rays[..n];
        if settings.spp == 1 {
            // One sample (the viewer's pass): added straight to the pixel. The same bits as
            // through a sum of one: `0 + x` is `x` but for `x = −0`, and a pixel's sum is never
            // `−0` (it starts at `+0`), so adding `−0` or `+0` to it gives the same.
            self.camera_rays(camera, settings, self.first_sample, rays);
            for (ray, pixel_sum) in rays.iter().zip(pixels.iter_mut()) {
                let l = integrator.radiance(ray, stats);
                add_sum(
                    pixel_sum,
                    &[l.r as f64, l.g as f64, l.b as f64],
                    self.overwrite,
                );
            }
            return;
        }
        let mut sums = [[0.0f64; 3]; RAY_BATCH];
        for s in 0..settings.spp as u64 {
            self.camera_rays(camera, settings, self.first_sample + s, rays);
            for (ray, sum) in rays.iter().zip(&mut sums) {
                add(sum, integrator.radiance(ray, stats));
            }
        }
        for (pixel_sum, sum) in pixels.iter_mut().zip(&sums) {
            add_sum(pixel_sum, sum, self.overwrite);
        }
    }
}

impl Batch {
    /// [`Batch::render_plain`] for the Whitted integrator traced breadth first: per sample,
    /// the batch's camera rays, traced together by [`Wavefront::radiance`] (the same values
    /// as [`Whitted::radiance`] ray by ray), added to the pixels in the same order.
    fn render_wavefront(
        &self,
        whitted: &Whitted,
        buffers: &mut WaveBuffers,
        camera: &Camera,
        settings: &RenderSettings,
        pixels: &mut [[f64; 3]],
        stats: &mut TraceStats,
    ) {
        let n = pixels.len();
        let WaveBuffers {
            wave,
            rays,
            values,
            sums,
        } = buffers;
        // Not refilled: `camera_rays` writes every ray before it is read.
        rays.resize(n, Ray::new(Vec3::ZERO, Vec3::NEG_Z));
        values.clear();
        values.resize(n, Rgb::BLACK);
        if settings.spp == 1 {
            // Straight to the pixel, as in `render_plain`.
            self.camera_rays(camera, settings, self.first_sample, rays);
            wave.radiance(whitted, rays, values, stats);
            add_values(pixels, values, self.overwrite);
            return;
        }
        sums.clear();
        sums.resize(n, [0.0; 3]);
        for s in 0..settings.spp as u64 {
            self.camera_rays(camera, settings, self.first_sample + s, rays);
            wave.radiance(whitted, rays, values, stats);
            for (l, sum) in values.iter().zip(sums.iter_mut()) {
                add(sum, *l);
            }
        }
        for (pixel_sum, sum) in pixels.iter_mut().zip(sums.iter()) {
            add_sum(pixel_sum, sum, self.overwrite);
        }
    }

    /// The camera rays ([`camera_ray`]) of sample `sample` of the batch's first
    /// `rays.len()` pixels, bit for bit: for a camera that does not move, [`CAMERA_LANES`]
    /// at a time in lanes ([`PixelJitter::lanes`], [`Camera::still_rays`]; built for AVX2
    /// where the CPU has it), else four at a time ([`Camera::shutter_rays`]; a last group of
    /// fewer repeats its last pixel in the spare lanes).
    #[inline]
    fn camera_rays(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
        sample: u64,
        rays: &mut [Ray],
    ) {
        if !camera.moves() {
            let jitter = settings.jitter.then(|| PixelJitter::new(settings.seed));
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (just detected), all `still_camera_rays_avx2`
                // requires.
                return unsafe { self.still_camera_rays_avx2(camera, jitter, sample, rays) };
            }
            return self.still_camera_rays(camera, jitter, sample, rays);
        }
        let n = rays.len();
        for (group, four) in rays.chunks_mut(4).enumerate() {
            let raster = std::array::from_fn(|lane| {
                let i = (4 * group + lane).min(n - 1);
                let x = self.x0 + i as u32;
                raster_position(settings, self.pixel_index(i), x, self.y, sample)
            });
            let made = camera.shutter_rays(raster);
            four.copy_from_slice(&made[..four.len()]);
        }
    }
}

/// Camera rays made side by side for a camera that does not move ([`Batch::camera_rays`]):
/// eight `f32` lanes fill an AVX2 register.
const CAMERA_LANES: usize = 8;

impl Batch {
    /// [`Batch::still_camera_rays`] compiled for AVX2: the same integer and IEEE operations,
    /// four 64-bit or eight 32-bit lanes per register.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn still_camera_rays_avx2(
        &self,
        camera: &Camera,
        jitter: Option<PixelJitter>,
        sample: u64,
        rays: &mut [Ray],
    ) {
        self.still_camera_rays(camera, jitter, sample, rays);
    }

    /// The camera rays of [`Batch::camera_rays`] for a camera that does not move,
    /// [`CAMERA_LANES`] pixels at a time: `raster_position` of each (the pixel's corner plus
    /// its jitter, or the centre without `jitter`), then [`Camera::still_rays`]. A last group
    /// of fewer makes the rays of the pixels to its right too (plain numbers, whether or not
    /// such pixels exist) and keeps its own.
    #[inline(always)]
    fn still_camera_rays(
        &self,
        camera: &Camera,
        jitter: Option<PixelJitter>,
        sample: u64,
        rays: &mut [Ray],
    ) {
        let y = self.y as f32;
        let mut made = [Ray::new(Vec3::ZERO, Vec3::NEG_Z); CAMERA_LANES];
        for (group, out) in rays.chunks_mut(CAMERA_LANES).enumerate() {
            let first = group * CAMERA_LANES;
            let (jx, jy) = match &jitter {
                Some(j) => j.lanes::<CAMERA_LANES>(self.pixel_index(first), sample),
                None => ([0.5; CAMERA_LANES], [0.5; CAMERA_LANES]),
            };
            let x0 = self.x0 + first as u32;
            let rx: [f32; CAMERA_LANES] = std::array::from_fn(|i| (x0 + i as u32) as f32 + jx[i]);
            let ry: [f32; CAMERA_LANES] = std::array::from_fn(|i| y + jy[i]);
            if out.len() == CAMERA_LANES {
                let out: &mut [Ray; CAMERA_LANES] = out.try_into().expect("a full group");
                camera.still_rays(&rx, &ry, out);
            } else {
                camera.still_rays(&rx, &ry, &mut made);
                out.copy_from_slice(&made[..out.len()]);
            }
        }
    }
}

/// Adds a sample's value to a pixel's sum of samples (in `f64`).
#[inline]
fn add(sum: &mut [f64; 3], l: Rgb) {
    sum[0] += l.r as f64;
    sum[1] += l.g as f64;
    sum[2] += l.b as f64;
}

/// [`add`] of each value to its pixel's sum, four pixels at a time: their twelve channels
/// side by side, so that the compiler converts and adds several in one SIMD instruction (the
/// `f32 → f64` conversions are exact, each channel gets the same one addition: the same bits);
/// with `overwrite`, to `+0` instead ([`pixel_base`]).
#[inline]
fn add_values(sums: &mut [[f64; 3]], values: &[Rgb], overwrite: bool) {
    let mut sum_quads = sums.chunks_exact_mut(4);
    let mut value_quads = values.chunks_exact(4);
    for (s, v) in (&mut sum_quads).zip(&mut value_quads) {
        let v: [f32; 12] = std::array::from_fn(|k| {
            let c = v[k / 3];
            [c.r, c.g, c.b][k % 3]
        });
        for (s, v) in s.as_flattened_mut().iter_mut().zip(v) {
            *s = pixel_base(*s, overwrite) + v as f64;
        }
    }
    let rest = sum_quads.into_remainder().iter_mut();
    for (s, v) in rest.zip(value_quads.remainder()) {
        add_sum(s, &[v.r as f64, v.g as f64, v.b as f64], overwrite);
    }
}

/// Adds a pixel's sum of samples to its entry of the frame buffer, as
/// `FrameBuffer::add_to_pixel`; with `overwrite`, to `+0` instead ([`pixel_base`]).
#[inline]
fn add_sum(pixel_sum: &mut [f64; 3], sum: &[f64; 3], overwrite: bool) {
    for (p, s) in pixel_sum.iter_mut().zip(sum) {
        *p = pixel_base(*p, overwrite) + s;
    }
}

/// What a pixel's sum of this pass is added to: its entry of the frame buffer, or `+0` in a
/// pass that overwrites ([`FrameBuffer::pass_sums_mut`]) — the same bits as adding to a zeroed
/// entry, `−0` included (`+0 + −0 = +0`).
#[inline(always)]
fn pixel_base(entry: f64, overwrite: bool) -> f64 {
    if overwrite { 0.0 } else { entry }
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
    camera.shutter_ray(raster_position(settings, pixel_index, x, y, sample))
}

/// The image position [`camera_ray`] goes through: the pixel centre, or with
/// `settings.jitter` a point drawn uniformly in the pixel by the sample's own random numbers.
#[inline]
fn raster_position(
    settings: &RenderSettings,
    pixel_index: u64,
    x: u32,
    y: u32,
    sample: u64,
) -> Vec2 {
    let jitter = if settings.jitter {
        IndependentSampler::new(pixel_index, sample, settings.seed).next_2d()
    } else {
        Vec2::splat(0.5)
    };
    Vec2::new(x as f32, y as f32) + jitter
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `add_values` is `add` pixel by pixel, bit for bit, for runs of every length up to 11
    /// (whole quads and a remainder), with awkward values (tiny, huge, negative zero).
    #[test]
    fn add_values_is_add_pixel_by_pixel_or_to_zero() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state = crate::sampler::splitmix64(state);
            let special = [0.0, -0.0, 1e-30, 3.0e38, 0.1];
            match state % 7 {
                k @ 0..5 => special[k as usize],
                _ => f32::from_bits((state >> 33) as u32) * if state & 1 == 0 { 1.0 } else { -1.0 },
            }
        };
        for n in 0..12 {
            let values: Vec<Rgb> = (0..n).map(|_| Rgb::new(next(), next(), next())).collect();
            let start: Vec<[f64; 3]> = (0..n)
                .map(|_| [next() as f64 * 7.0, next() as f64, 0.0])
                .collect();
            let bits = |v: &[[f64; 3]]| -> Vec<u64> {
                v.as_flattened().iter().map(|x| x.to_bits()).collect()
            };
            let mut quads = start.clone();
            add_values(&mut quads, &values, false);
            let mut one = start.clone();
            for (s, v) in one.iter_mut().zip(&values) {
                add(s, *v);
            }
            assert_eq!(bits(&quads), bits(&one), "{n} pixels");
            // Overwriting stale sums is adding to zeroed ones, `−0` values included.
            let mut overwritten = start;
            add_values(&mut overwritten, &values, true);
            let mut zeroed = vec![[0.0; 3]; n];
            for (s, v) in zeroed.iter_mut().zip(&values) {
                add(s, *v);
            }
            assert_eq!(bits(&overwritten), bits(&zeroed), "{n} pixels overwritten");
        }
    }

    /// A batch's camera rays, made in lanes, are [`camera_ray`]'s pixel by pixel bit for bit:
    /// still and moving cameras, with and without jitter, batches of every length up to 19
    /// (whole groups of eight and a last group of fewer) anywhere in the image, several
    /// samples and seeds.
    #[test]
    fn batch_camera_rays_are_the_one_pixel_rays_bit_for_bit() {
        let bits = |r: &Ray| {
            (
                r.origin.to_array().map(f32::to_bits),
                r.dir.to_array().map(f32::to_bits),
                r.t_max.to_bits(),
                r.time.to_bits(),
            )
        };
        let view = View::look_at(
            Vec3::new(0.3, 1.6, 6.5),
            Vec3::new(0.2, 0.9, -1.0),
            Vec3::Y,
            0.7,
        )
        .unwrap();
        let (width, height) = (37u32, 23u32);
        let key = |time: f32, x: f32| prism_core::TransformKey {
            time,
            translation: Vec3::new(x, 1.0, 5.0),
            rotation: prism_math::Quat::from_rotation_y(0.3 * x),
            scale: Vec3::ONE,
        };
        let moving = prism_core::Motion {
            target: prism_core::MotionTarget::Camera,
            keys: vec![key(0.0, 0.0), key(1.0, 1.0)],
        };
        let still = Camera::new(&view, width, height);
        let cameras = [still.clone(), still.with_motion(Some(moving))];
        for camera in &cameras {
            for (jitter, seed) in [(false, 0), (true, 0), (true, 0x5EED)] {
                let settings = RenderSettings {
                    jitter,
                    seed,
                    ..RenderSettings::default()
                };
                for sample in [0u64, 1, 9] {
                    // Columns past 2²⁴ and 2³¹ too (beyond the image: plain numbers).
                    let far = [((1 << 24) - 12, 2, 19), (3_000_000_000, 1, 19)];
                    let near = [(0, 0, 1), (0, 5, 8), (3, 22, 19), (29, 11, 8), (30, 7, 7)];
                    for (x0, y, n) in near.into_iter().chain(far) {
                        let batch = Batch {
                            x0,
                            y,
                            width,
                            first_sample: 0,
                            overwrite: false,
                        };
                        let mut rays = vec![Ray::new(Vec3::ZERO, Vec3::ZERO); n];
                        batch.camera_rays(camera, &settings, sample, &mut rays);
                        for (i, ray) in rays.iter().enumerate() {
                            let x = x0 + i as u32;
                            let index = y as u64 * width as u64 + x as u64;
                            let one = camera_ray(camera, &settings, index, x, y, sample);
                            assert_eq!(bits(ray), bits(&one), "pixel ({x}, {y}), sample {sample}");
                        }
                    }
                }
            }
        }
    }
}
