//! Bounds of moving geometry over time: conservative boxes of an object over a time interval,
//! and the cut of the shutter into time segments that the top-level BVH indexes separately
//! (multi-segment motion blur, as in Embree's `RTC_GEOMETRY_TYPE_*` with several time steps:
//! Woop et al., "STBVH: A Spatial-Temporal BVH for Efficient Multi-Segment Motion Blur",
//! HPG 2017).
//!
//! One box swept over the whole shutter makes a fast object look huge to every ray that
//! passes anywhere near its path. Cut into `K` segments, each entry's box holds only where the
//! object is during its own stretch of time, and a ray whose time lies outside that stretch
//! skips the entry without testing the geometry.

use prism_core::{Motion, TransformKey};
use prism_math::{Aabb, Vec3};

/// A stretch of time `[start, end)` (either end may be infinite) and the box that holds the
/// moving object at every instant of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeSegment {
    /// First instant of the segment (inclusive); `-∞` for the first one.
    pub start: f32,
    /// End of the segment (exclusive); `+∞` for the last one.
    pub end: f32,
    /// Holds the object at every instant in `[start, end)`.
    pub bounds: Aabb,
}

impl TimeSegment {
    /// True when instant `time` lies in this segment.
    #[inline]
    pub fn contains(&self, time: f32) -> bool {
        self.start <= time && time < self.end
    }
}

/// Smallest angle step (radians) between the sub-samples of a rotating stretch: 1/64 turn.
const ROTATION_STEP: f32 = std::f32::consts::PI / 32.0;

/// How `bounds_at(key)` (the world box of the object under one transform) changes over time,
/// for an object whose object-space box is `local` (used only to bound how fast rotating
/// points move).
pub struct MovingBounds<'a> {
    /// The motion.
    pub motion: &'a Motion,
    /// The object's box in the space the keys transform (object space of an instance; for a
    /// shape, its world box at rest, since shapes only translate).
    pub local: Aabb,
    /// The object's world box under one transform.
    pub bounds_at: &'a dyn Fn(&TransformKey) -> Aabb,
}

impl MovingBounds<'_> {
    /// The largest `|s ⊙ p|` over the corners `p` of `local`: with `|R v| = |v|`, how far from
    /// the pivot a rotating point can be under scale `s` (a convex function of `p`, so its
    /// maximum over the box is at a corner).
    fn reach(&self, scale: Vec3) -> f32 {
        let (a, b) = (self.local.min * scale, self.local.max * scale);
        a.abs().max(b.abs()).length()
    }

    /// A box that holds the object at every instant of `[t0, t1]`.
    ///
    /// Between consecutive keys a corner `p` of the object is at `c(s) = T(s) + R(s)(S(s) ⊙ p)`
    /// with `T`, `S` linear in `s` and `R` a slerp at constant angular speed `θ / span`. With
    /// `R` constant, `c` is linear, so the boxes at the two ends of a stretch bound it exactly.
    /// Otherwise the stretch is cut into sub-steps of at most `ROTATION_STEP` (π/32) and each
    /// sub-step's two end boxes are grown by half of a bound on the path length of any corner
    /// over it, `L = Δs/span · (|ΔT| + θ · max|S ⊙ p| + max|ΔS ⊙ p|)` (the speed `|c'|` is at
    /// most `|T'| + θ/span · |S ⊙ p| + |S' ⊙ p|`): every corner is then within `L/2` of one end
    /// of its path, so the box of the corners is within the grown union.
    pub fn over(&self, t0: f32, t1: f32) -> Aabb {
        let keys = &self.motion.keys;
        let mut cuts = vec![t0];
        cuts.extend(keys.iter().map(|k| k.time).filter(|&t| t > t0 && t < t1));
        cuts.push(t1);
        let mut out = (self.bounds_at)(&self.motion.at(t0));
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            out = out.union(self.stretch(a, b));
        }
        out
    }

    /// [`MovingBounds::over`] for `[a, b]` inside one key interval (or outside the keys).
    fn stretch(&self, a: f32, b: f32) -> Aabb {
        let keys = &self.motion.keys;
        let (ka, kb) = (self.motion.at(a), self.motion.at(b));
        // The key pair around the stretch, for the angular speed and the scale change.
        let i = keys.partition_point(|k| k.time <= 0.5 * (a + b));
        let pair = (i > 0 && i < keys.len()).then(|| (keys[i - 1], keys[i]));
        let theta = pair.map_or(0.0, |(k0, k1)| k0.rotation.angle_between(k1.rotation));
        if theta == 0.0 || b <= a {
            return (self.bounds_at)(&ka).union((self.bounds_at)(&kb));
        }
        let (k0, k1) = pair.expect("θ > 0 needs a key pair");
        let span = k1.time - k0.time;
        let steps = ((theta * (b - a) / span) / ROTATION_STEP).ceil().max(1.0) as u32;
        let ds = (b - a) / steps as f32;
        let speed = ((k1.translation - k0.translation).length()
            + theta * self.reach(k0.scale).max(self.reach(k1.scale))
            + self.reach(k1.scale - k0.scale))
            / span;
        let half_path = Vec3::splat(0.5 * speed * ds);
        let mut out = (self.bounds_at)(&ka);
        let mut prev = out;
        for j in 1..=steps {
            let t = if j == steps { b } else { a + ds * j as f32 };
            let next = (self.bounds_at)(&self.motion.at(t));
            let both = prev.union(next);
            out = out.union(Aabb::new(both.min - half_path, both.max + half_path));
            prev = next;
        }
        out
    }

    /// A bound on how far any point of the object travels over `[t0, t1]`: the longest path
    /// of the corners of its world box, measured over 16 sub-steps.
    pub fn travel(&self, t0: f32, t1: f32) -> f32 {
        const STEPS: u32 = 16;
        let corners = |b: Aabb| {
            (0..8).map(move |i| {
                Vec3::new(
                    if i & 1 == 0 { b.min.x } else { b.max.x },
                    if i & 2 == 0 { b.min.y } else { b.max.y },
                    if i & 4 == 0 { b.min.z } else { b.max.z },
                )
            })
        };
        let mut path = [0.0f32; 8];
        let mut prev = (self.bounds_at)(&self.motion.at(t0));
        for j in 1..=STEPS {
            let t = t0 + (t1 - t0) * j as f32 / STEPS as f32;
            let next = (self.bounds_at)(&self.motion.at(t));
            for (len, (p, q)) in path.iter_mut().zip(corners(prev).zip(corners(next))) {
                *len += (q - p).length();
            }
            prev = next;
        }
        path.into_iter().fold(0.0, f32::max)
    }

    /// The time segments of this object for a shutter `[open, close]`, covering all time.
    ///
    /// Outside its keys the object holds still, so only `[lo, hi]`, the shutter clamped to the
    /// keys, is cut: into `K = ⌈2 · travel / size⌉` equal segments (`size` the largest edge of
    /// the object's box at `lo`), so that a segment's box is at most 1.5 times the object's
    /// along its motion; `K ≤ max_segments`. Before `lo` and after `hi` one segment each
    /// (bounded over the keys outside the shutter) covers the rest of time.
    pub fn segments(&self, open: f32, close: f32, max_segments: u32) -> Vec<TimeSegment> {
        let keys = &self.motion.keys;
        let (k0, kn) = (keys[0].time, keys[keys.len() - 1].time);
        let lo = open.clamp(k0, kn);
        let hi = close.clamp(k0, kn).max(lo);
        let mut cuts = Vec::new();
        if lo > k0 {
            cuts.push(lo);
        }
        if hi > lo {
            let size = (self.bounds_at)(&self.motion.at(lo)).extent().max_element();
            let ratio = 2.0 * self.travel(lo, hi) / size.max(f32::MIN_POSITIVE);
            let k = if ratio.is_finite() {
                (ratio.ceil() as u32).clamp(1, max_segments.max(1))
            } else {
                max_segments.max(1)
            };
            cuts.extend((1..k).map(|j| lo + (hi - lo) * j as f32 / k as f32));
            if hi < kn {
                cuts.push(hi);
            }
        } else if hi < kn && cuts.last() != Some(&hi) {
            cuts.push(hi);
        }
        cuts.dedup();
        let mut ends = vec![f32::NEG_INFINITY];
        ends.extend(cuts);
        ends.push(f32::INFINITY);
        ends.windows(2)
            .map(|w| {
                let (start, end) = (w[0], w[1]);
                let bounds = pad(self.over(start.max(k0), end.min(kn)));
                TimeSegment { start, end, bounds }
            })
            .collect()
    }
}

/// `b` grown by a relative 10⁻⁵ of its size and magnitude, so that rounding in the
/// interpolated transforms never puts the object a hair outside its box.
fn pad(b: Aabb) -> Aabb {
    let e = 1e-5 * (b.extent() + b.min.abs().max(b.max.abs()));
    Aabb::new(b.min - e, b.max + e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use prism_core::MotionTarget;
    use prism_math::Quat;

    fn key(time: f32, t: Vec3, r: Quat, s: f32) -> TransformKey {
        TransformKey {
            time,
            translation: t,
            rotation: r,
            scale: Vec3::splat(s),
        }
    }

    fn corners_at(local: &Aabb, k: &TransformKey) -> Vec<Vec3> {
        let m = k.matrix();
        (0..8)
            .map(|i| {
                m.transform_point3(Vec3::new(
                    if i & 1 == 0 { local.min.x } else { local.max.x },
                    if i & 2 == 0 { local.min.y } else { local.max.y },
                    if i & 4 == 0 { local.min.z } else { local.max.z },
                ))
            })
            .collect()
    }

    /// Every segment holds the object's corners at 1000 instants of its time range, for a
    /// motion that translates, spins by more than half a turn and scales.
    #[test]
    fn segments_hold_a_spinning_scaling_moving_box_at_every_instant() {
        let motion = Motion {
            target: MotionTarget::Instance(0),
            keys: vec![
                key(0.0, Vec3::ZERO, Quat::IDENTITY, 1.0),
                key(
                    0.5,
                    Vec3::new(3.0, 1.0, 0.0),
                    Quat::from_rotation_y(2.0),
                    1.5,
                ),
                key(
                    1.0,
                    Vec3::new(3.0, 4.0, -2.0),
                    Quat::from_rotation_x(-1.0),
                    0.5,
                ),
            ],
        };
        let local = Aabb::new(Vec3::new(-1.0, -0.2, -0.5), Vec3::new(2.0, 0.3, 0.5));
        let bounds_at = |k: &TransformKey| Aabb::from_points(corners_at(&local, k));
        let mb = MovingBounds {
            motion: &motion,
            local,
            bounds_at: &bounds_at,
        };
        let segs = mb.segments(0.1, 0.9, 64);
        assert!(segs.len() > 3, "{} segments", segs.len());
        assert_eq!(segs[0].start, f32::NEG_INFINITY);
        assert_eq!(segs[segs.len() - 1].end, f32::INFINITY);
        for w in segs.windows(2) {
            assert_eq!(w[0].end, w[1].start, "segments tile time");
        }
        for i in 0..=1000 {
            let t = -0.2 + 1.4 * i as f32 / 1000.0;
            let seg = segs.iter().find(|s| s.contains(t)).unwrap();
            for c in corners_at(&local, &motion.at(t)) {
                assert!(seg.bounds.contains(c), "t = {t}: {c:?} outside {seg:?}");
            }
        }
    }

    #[test]
    fn a_fast_sphere_gets_segments_about_its_own_size_and_a_still_one_gets_one() {
        let r = 0.5;
        let motion = Motion {
            target: MotionTarget::Shape(0),
            keys: vec![
                key(0.0, Vec3::ZERO, Quat::IDENTITY, 1.0),
                key(1.0, Vec3::new(10.0, 0.0, 0.0), Quat::IDENTITY, 1.0),
            ],
        };
        let local = Aabb::new(Vec3::splat(-r), Vec3::splat(r));
        let bounds_at =
            |k: &TransformKey| Aabb::new(local.min + k.translation, local.max + k.translation);
        let mb = MovingBounds {
            motion: &motion,
            local,
            bounds_at: &bounds_at,
        };
        let segs = mb.segments(0.0, 1.0, 64);
        // travel 10, size 1: K = 20 segments, each 1 + 0.5 long along x.
        assert_eq!(segs.len(), 20);
        for s in &segs {
            assert!((s.bounds.extent().x - 1.5).abs() < 1e-3, "{s:?}");
        }
        let still = Motion {
            keys: vec![key(0.0, Vec3::ZERO, Quat::IDENTITY, 1.0)],
            ..motion
        };
        let mb = MovingBounds {
            motion: &still,
            ..mb
        };
        assert_eq!(mb.segments(0.0, 1.0, 64).len(), 1);
    }
}
