//! Queries of many rays at once: the wavefront integrator's entry to the acceleration structure.
use crate::accel::{Hit, SceneAccel};
use prism_math::Ray;

impl SceneAccel {
    /// `hits[i] = self.closest_hit(&rays[i])` for every `i`, bit for bit.
    /// `hits.len()` must equal `rays.len()`.
    pub fn closest_hits(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), hits.len());
        for (ray, hit) in rays.iter().zip(hits.iter_mut()) {
            *hit = self.closest_hit(ray);
        }
    }

    /// `blocked[i] = self.any_hit(&rays[i])` for every `i`.
    /// `blocked.len()` must equal `rays.len()`.
    pub fn any_hits(&self, rays: &[Ray], blocked: &mut [bool]) {
        assert_eq!(rays.len(), blocked.len());
        for (ray, b) in rays.iter().zip(blocked.iter_mut()) {
            *b = self.any_hit(ray);
        }
    }
}
