//! What an integrator tells an observer while it traces: the events of the Whitted ray tree.
//!
//! The Whitted integrator is generic over a [`Recorder`]; rendering uses [`NoRecorder`], whose
//! methods are empty and vanish when inlined, so the image costs nothing extra, while
//! `prism explain` uses [`crate::integrator::explain::TreeRecorder`] and gets the ray tree of a
//! pixel from the very code that rendered it.
//!
//! Event order for one traced ray: [`Recorder::ray`], then either [`Recorder::miss`] or
//! [`Recorder::hit`] followed by the events of its shading (direct light, dielectric split,
//! cuts, nested rays, terms), and finally [`Recorder::end`] with the ray's radiance.

use crate::accel::Hit;
use crate::light::LightSample;
use crate::world::SurfaceHit;
use prism_core::RayKind;
use prism_math::{Ray, Rgb};

/// Why a secondary ray was not traced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cut {
    /// The recursion depth limit was reached.
    Depth,
    /// The ray's weight fell below the threshold.
    Weight,
}

/// What a [`Recorder::term`] adds to the radiance of the current hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Term {
    /// The factor times the radiance of the secondary ray just traced (or just cut: then the
    /// radiance is black).
    Secondary,
    /// The factor times the direct light just computed.
    Direct,
}

/// Hears the events of the Whitted ray tree. Every method has an empty default.
pub trait Recorder {
    /// A ray of `kind` at recursion `depth` with path `weight` is traced; `medium` is the
    /// absorption σa of the dielectric it travels inside, if any.
    #[inline(always)]
    fn ray(&mut self, _kind: RayKind, _ray: &Ray, _depth: u32, _weight: Rgb, _medium: Option<Rgb>) {
    }
    /// The current ray left the scene and sees `radiance`.
    #[inline(always)]
    fn miss(&mut self, _radiance: Rgb) {}
    /// The current ray hit `surf`; Beer's law over the way there gave `transmittance`.
    #[inline(always)]
    fn hit(&mut self, _hit: &Hit, _surf: &SurfaceHit, _transmittance: Rgb) {}
    /// Direct diffuse lighting of reflectance `rho` begins at the current hit.
    #[inline(always)]
    fn direct(&mut self, _rho: Rgb) {}
    /// Light `light` gives nothing here: `None` when it does not reach the point at all (outside
    /// a spot cone), else its sample and the cosine that put it behind the surface.
    #[inline(always)]
    fn light_skipped(&mut self, _light: usize, _sample: Option<(&LightSample, f32)>) {}
    /// A shadow ray toward light `light` (`sample`, cosine `cos`) was `blocked` or not.
    #[inline(always)]
    fn shadow(
        &mut self,
        _light: usize,
        _ray: &Ray,
        _sample: &LightSample,
        _cos: f32,
        _blocked: bool,
    ) {
    }
    /// Direct lighting is done and gave `radiance`.
    #[inline(always)]
    fn direct_done(&mut self, _radiance: Rgb) {}
    /// A dielectric interface splits the ray: Fresnel reflectance `fr`, transmittance `ft`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn dielectric(
        &mut self,
        _entering: bool,
        _ior: f32,
        _eta: f32,
        _cos_i: f32,
        _fr: f32,
        _ft: f32,
    ) {
    }
    /// A secondary ray of `kind` and `weight` was not traced, for `reason`.
    #[inline(always)]
    fn cut(&mut self, _kind: RayKind, _reason: Cut, _weight: Rgb) {}
    /// The current hit's surface emits `radiance`, added to its terms.
    #[inline(always)]
    fn emitted(&mut self, _radiance: Rgb) {}
    /// The current hit's surface covers only the fraction `coverage` (BLEND): the next
    /// secondary term is the ray that goes on through it, and the hit's radiance is
    /// `coverage × (emitted + terms) + (1 − coverage) × L_behind`.
    #[inline(always)]
    fn coverage(&mut self, _coverage: f32) {}
    /// `factor ×` (the secondary ray or the direct light just done) was added to the radiance
    /// of the current hit.
    #[inline(always)]
    fn term(&mut self, _factor: Rgb, _term: Term) {}
    /// The current ray is done; it brings back `radiance`.
    #[inline(always)]
    fn end(&mut self, _radiance: Rgb) {}
}

/// The recorder that records nothing (rendering).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoRecorder;

impl Recorder for NoRecorder {}
