//! glTF node animation: keyframe tracks of translation, rotation and scale, sampled at any
//! instant (glTF 2.0 specification §3.11 "Animations" and Appendix C "Interpolation").

use prism_math::{Mat4, Quat, Vec3, Vec4};
use std::collections::HashMap;

/// How a track moves between its keys (`sampler.interpolation`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Linear (spherical linear for rotations).
    Linear,
    /// The value of the key at or before the instant.
    Step,
    /// Cubic Hermite spline with per-key in and out tangents.
    CubicSpline,
}

/// One animated property: key times and values (`n` components each: 3 or 4).
#[derive(Clone, Debug)]
pub struct Track {
    times: Vec<f32>,
    /// For [`Interpolation::CubicSpline`], three per key: in-tangent, value, out-tangent.
    values: Vec<Vec4>,
    interpolation: Interpolation,
    /// Whether the values are rotations (unit quaternions `x, y, z, w`).
    rotation: bool,
}

impl Track {
    /// A track, or why its data cannot be one: times must be finite and strictly increasing,
    /// values finite, one per key (three per key for cubic splines).
    pub fn new(
        times: Vec<f32>,
        values: Vec<Vec4>,
        interpolation: Interpolation,
        rotation: bool,
    ) -> Result<Self, String> {
        if times.is_empty() {
            return Err("the input accessor has no keys".into());
        }
        if let Some(i) = times.iter().position(|t| !t.is_finite()) {
            return Err(format!("input time {i} is not finite"));
        }
        if let Some(i) = (1..times.len()).find(|&i| times[i] <= times[i - 1]) {
            return Err(format!(
                "input times must increase, but key {i} at {} follows {}",
                times[i],
                times[i - 1]
            ));
        }
        let per_key = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        if values.len() != per_key * times.len() {
            return Err(format!(
                "{} output values for {} keys (need {per_key} per key)",
                values.len(),
                times.len()
            ));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err("an output value is not finite".into());
        }
        Ok(Self {
            times,
            values,
            interpolation,
            rotation,
        })
    }

    /// The value of key `k`.
    fn value(&self, k: usize) -> Vec4 {
        match self.interpolation {
            Interpolation::CubicSpline => self.values[3 * k + 1],
            _ => self.values[k],
        }
    }

    /// The value at instant `t`; before the first key (after the last) the first (last)
    /// value holds. Rotations come out normalised.
    pub fn sample(&self, t: f32) -> Vec4 {
        let n = self.times.len();
        let v = if n == 1 || t <= self.times[0] {
            self.value(0)
        } else if t >= self.times[n - 1] {
            self.value(n - 1)
        } else {
            let k = self.times.partition_point(|&k| k <= t) - 1;
            let (t0, t1) = (self.times[k], self.times[k + 1]);
            let td = t1 - t0;
            let s = (t - t0) / td;
            match self.interpolation {
                Interpolation::Step => self.value(k),
                Interpolation::Linear if self.rotation => {
                    let (a, b) = (
                        Quat::from_vec4(self.value(k)),
                        Quat::from_vec4(self.value(k + 1)),
                    );
                    Vec4::from(a.normalize().slerp(b.normalize(), s))
                }
                Interpolation::Linear => self.value(k).lerp(self.value(k + 1), s),
                Interpolation::CubicSpline => {
                    // Appendix C: p(s) = (2s³ − 3s² + 1)·v_k + td·(s³ − 2s² + s)·b_k
                    //                   + (−2s³ + 3s²)·v_k+1 + td·(s³ − s²)·a_k+1,
                    // with b_k the out-tangent of key k and a_k+1 the in-tangent of key k+1.
                    let (s2, s3) = (s * s, s * s * s);
                    let b_k = self.values[3 * k + 2];
                    let a_k1 = self.values[3 * (k + 1)];
                    (2.0 * s3 - 3.0 * s2 + 1.0) * self.value(k)
                        + td * (s3 - 2.0 * s2 + s) * b_k
                        + (-2.0 * s3 + 3.0 * s2) * self.value(k + 1)
                        + td * (s3 - s2) * a_k1
                }
            }
        };
        if self.rotation {
            Vec4::from(Quat::from_vec4(v).normalize())
        } else {
            v
        }
    }

    /// The instants of its keys.
    pub fn times(&self) -> &[f32] {
        &self.times
    }
}

/// The animated properties of one node; what is not animated keeps the node's own value.
#[derive(Clone, Debug, Default)]
pub struct NodeTracks {
    /// Translation.
    pub translation: Option<Track>,
    /// Rotation.
    pub rotation: Option<Track>,
    /// Scale.
    pub scale: Option<Track>,
}

impl NodeTracks {
    /// The node's local transform at `t`, from its rest `(translation, rotation, scale)`
    /// with the animated parts replaced.
    pub fn local(&self, rest: (Vec3, Quat, Vec3), t: f32) -> Mat4 {
        let (mut tr, mut rot, mut sc) = rest;
        if let Some(track) = &self.translation {
            tr = track.sample(t).truncate();
        }
        if let Some(track) = &self.rotation {
            rot = Quat::from_vec4(track.sample(t));
        }
        if let Some(track) = &self.scale {
            sc = track.sample(t).truncate();
        }
        Mat4::from_scale_rotation_translation(sc, rot, tr)
    }
}

/// Every animated node of a document, by node index.
#[derive(Clone, Debug, Default)]
pub struct Animations {
    /// Node index → its tracks.
    pub nodes: HashMap<usize, NodeTracks>,
}

impl Animations {
    /// Whether any of `chain` (node indices) is animated.
    pub fn moves(&self, chain: &[usize]) -> bool {
        chain.iter().any(|n| self.nodes.contains_key(n))
    }

    /// The world transform at `t` of the last node of `chain` (root first), given each
    /// node's rest transform and local matrix.
    pub fn world(&self, chain: &[(usize, (Vec3, Quat, Vec3), Mat4)], t: f32) -> Mat4 {
        chain
            .iter()
            .fold(Mat4::IDENTITY, |parent, (node, rest, local)| {
                parent
                    * match self.nodes.get(node) {
                        Some(tracks) => tracks.local(*rest, t),
                        None => *local,
                    }
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(values: Vec<Vec4>, interpolation: Interpolation, rotation: bool) -> Track {
        let per = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        let times = (0..values.len() / per).map(|i| i as f32).collect();
        Track::new(times, values, interpolation, rotation).unwrap()
    }

    #[test]
    fn linear_step_and_cubic_spline_tracks_sample_as_the_specification_says() {
        let v = |x: f32| Vec4::new(x, 0.0, 0.0, 0.0);
        let lin = track(vec![v(0.0), v(2.0), v(3.0)], Interpolation::Linear, false);
        assert_eq!(lin.sample(0.5).x, 1.0);
        assert_eq!(lin.sample(1.5).x, 2.5);
        assert_eq!(lin.sample(-1.0).x, 0.0);
        assert_eq!(lin.sample(9.0).x, 3.0);
        let step = track(vec![v(0.0), v(2.0)], Interpolation::Step, false);
        assert_eq!(step.sample(0.99).x, 0.0);
        assert_eq!(step.sample(1.0).x, 2.0);
        // Hermite with zero tangents: smoothstep between the values; through the values at
        // the keys.
        let cubic = track(
            vec![v(0.0), v(0.0), v(0.0), v(0.0), v(4.0), v(0.0)],
            Interpolation::CubicSpline,
            false,
        );
        assert_eq!(cubic.sample(0.0).x, 0.0);
        assert_eq!(cubic.sample(1.0).x, 4.0);
        assert!((cubic.sample(0.5).x - 2.0).abs() < 1e-6);
        assert!((cubic.sample(0.25).x - 4.0 * (3.0 * 0.0625 - 2.0 * 0.015625)).abs() < 1e-6);
        // A tangent of 1 per second with equal values: p(s) = td·(s³ − 2s² + s) + ...
        let tangent = track(
            vec![v(0.0), v(1.0), v(1.0), v(0.0), v(1.0), v(0.0)],
            Interpolation::CubicSpline,
            false,
        );
        assert!((tangent.sample(0.5).x - (1.0 + 0.125)).abs() < 1e-6);
        let q = |a: f32| Vec4::from(Quat::from_rotation_y(a));
        let rot = track(vec![q(0.0), q(2.0)], Interpolation::Linear, true);
        let mid = Quat::from_vec4(rot.sample(0.5));
        assert!(mid.angle_between(Quat::from_rotation_y(1.0)) < 1e-3);
    }

    #[test]
    fn bad_tracks_are_refused() {
        let v = Vec4::ZERO;
        let e = Track::new(vec![0.0, 0.0], vec![v, v], Interpolation::Linear, false);
        assert!(e.unwrap_err().contains("must increase"));
        let e = Track::new(
            vec![0.0, 1.0],
            vec![v, v],
            Interpolation::CubicSpline,
            false,
        );
        assert!(e.unwrap_err().contains("need 3 per key"));
        let e = Track::new(vec![f32::NAN], vec![v], Interpolation::Step, false);
        assert!(e.unwrap_err().contains("not finite"));
    }
}
