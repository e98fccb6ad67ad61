//! Shared helpers of the integration tests: random soups, rays, and the brute-force oracle.
#![allow(dead_code)]

use prism_bvh::{Hit, RayQuery, Triangle, WatertightRay, brute_force_closest, intersect_triangle};
use prism_math::{Ray, Vec3};

/// SplitMix64: a tiny deterministic generator, so a failing case is reproduced by its seed.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn f(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f()
    }
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
    pub fn vec(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }
    pub fn dir(&mut self) -> Vec3 {
        loop {
            let v = self.vec(-1.0, 1.0);
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
}

/// A random triangle soup mixing ordinary, tiny, huge, axis-aligned and degenerate triangles.
pub fn soup(rng: &mut Rng, n: usize) -> Vec<Triangle> {
    (0..n)
        .map(|_| {
            let c = rng.vec(-10.0, 10.0);
            match rng.below(8) {
                // Ordinary.
                0..=2 => {
                    let s = rng.range(0.1, 3.0);
                    [
                        c + s * rng.vec(-1.0, 1.0),
                        c + s * rng.vec(-1.0, 1.0),
                        c + s * rng.vec(-1.0, 1.0),
                    ]
                }
                // Tiny.
                3 => {
                    let s = rng.range(1e-5, 1e-3);
                    [c, c + s * rng.vec(-1.0, 1.0), c + s * rng.vec(-1.0, 1.0)]
                }
                // Huge.
                4 => [
                    rng.vec(-100.0, 100.0),
                    rng.vec(-100.0, 100.0),
                    rng.vec(-100.0, 100.0),
                ],
                // Axis-aligned: flat in one axis.
                5 => {
                    let a = rng.below(3) as usize;
                    let mut t = [
                        c + rng.vec(-2.0, 2.0),
                        c + rng.vec(-2.0, 2.0),
                        c + rng.vec(-2.0, 2.0),
                    ];
                    for v in &mut t {
                        v[a] = c[a];
                    }
                    t
                }
                // Axis-aligned right triangle (edges along the axes).
                6 => {
                    let s = rng.range(0.1, 2.0);
                    let (a, b) = match rng.below(3) {
                        0 => (Vec3::X, Vec3::Y),
                        1 => (Vec3::Y, Vec3::Z),
                        _ => (Vec3::Z, Vec3::X),
                    };
                    [c, c + s * a, c + s * b]
                }
                // Degenerate: collinear or a point.
                _ => {
                    let d = rng.vec(-1.0, 1.0);
                    if rng.below(2) == 0 {
                        [c, c + d, c + 2.0 * d]
                    } else {
                        [c, c, c]
                    }
                }
            }
        })
        .collect()
}

/// Rays for a soup: random ones through the scene's region, rays aimed at triangle points
/// (so most hit), and finite segments.
pub fn rays(rng: &mut Rng, tris: &[Triangle], n: usize) -> Vec<Ray> {
    (0..n)
        .map(|i| {
            let o = rng.vec(-15.0, 15.0);
            let kind = i % 3;
            let d = if kind == 0 || tris.is_empty() {
                rng.dir()
            } else {
                let t = tris[rng.below(tris.len() as u64) as usize];
                let (u, v) = (rng.f(), rng.f());
                let (u, v) = if u + v > 1.0 {
                    (1.0 - u, 1.0 - v)
                } else {
                    (u, v)
                };
                let p = t[0] + u * (t[1] - t[0]) + v * (t[2] - t[0]);
                let d = p - o;
                if d.length_squared() > 1e-12 {
                    d.normalize()
                } else {
                    rng.dir()
                }
            };
            if kind == 2 {
                Ray::segment(o, d, rng.range(0.0, 30.0))
            } else {
                Ray::new(o, d)
            }
        })
        .collect()
}

/// Asserts that `got` is the brute-force closest hit: the same `t` exactly, and the same
/// triangle unless the other triangle is hit at exactly the same `t` (then its barycentrics
/// must be the kernel's for that triangle).
pub fn assert_closest(tris: &[Triangle], ray: &Ray, got: Option<Hit>, what: &str) {
    let want = brute_force_closest(tris, ray);
    match (want, got) {
        (None, None) => {}
        (Some(w), Some(g)) => {
            assert_eq!(
                w.t.to_bits(),
                g.t.to_bits(),
                "{what}: t differs for {ray:?}: want {w:?}, got {g:?}"
            );
            let [v0, v1, v2] = tris[g.prim as usize];
            let own = intersect_triangle(&WatertightRay::new(ray), ray.t_max, v0, v1, v2)
                .unwrap_or_else(|| {
                    panic!("{what}: reported triangle {} is not hit by {ray:?}", g.prim)
                });
            assert_eq!(
                (own.t, own.b1, own.b2),
                (g.t, g.b1, g.b2),
                "{what}: hit data of {} differ",
                g.prim
            );
            if w.prim != g.prim {
                assert_eq!(own.t, w.t, "{what}: different triangle at a different t");
            }
        }
        _ => panic!("{what}: for {ray:?} want {want:?}, got {got:?}"),
    }
}

/// Checks closest and any hit of `acc` against brute force for every ray.
pub fn check_queries(acc: &impl RayQuery, tris: &[Triangle], rays: &[Ray], what: &str) {
    for ray in rays {
        let got = acc.closest_hit(ray);
        assert_closest(tris, ray, got, what);
        assert_eq!(
            acc.any_hit(ray),
            got.is_some(),
            "{what}: any_hit disagrees for {ray:?}"
        );
    }
}

/// A `w × h` grid of unit quads in the plane z = 0 (a flat mesh).
pub fn flat_grid(w: usize, h: usize) -> Vec<Triangle> {
    let mut out = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let p = |di: usize, dj: usize| Vec3::new((i + di) as f32, (j + dj) as f32, 0.0);
            out.push([p(0, 0), p(1, 0), p(1, 1)]);
            out.push([p(0, 0), p(1, 1), p(0, 1)]);
        }
    }
    out
}

/// A tiny OBJ reader: `v x y z` and `f a b c ...` (fan-triangulated; `a/b/c` forms and
/// negative indices accepted). Enough for the scan meshes in `shared/scenes`.
pub fn read_obj(text: &str) -> Vec<Triangle> {
    let mut v: Vec<Vec3> = Vec::new();
    let mut tris = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f32> = it.take(3).map(|x| x.parse().unwrap()).collect();
                v.push(Vec3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let idx: Vec<usize> = it
                    .map(|t| {
                        let i: i64 = t.split('/').next().unwrap().parse().unwrap();
                        if i < 0 {
                            (v.len() as i64 + i) as usize
                        } else {
                            i as usize - 1
                        }
                    })
                    .collect();
                for k in 1..idx.len().saturating_sub(1) {
                    tris.push([v[idx[0]], v[idx[k]], v[idx[k + 1]]]);
                }
            }
            _ => {}
        }
    }
    tris
}

/// The Stanford bunny from `shared/scenes`, when it is there.
pub fn bunny() -> Option<Vec<Triangle>> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/scenes/stanford-bunny-obj/stanford-bunny.obj"
    );
    std::fs::read_to_string(path).ok().map(|s| read_obj(&s))
}

/// Property-test cases: `PROPTEST_CASES` when set (for a longer soak), else `default`.
pub fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}
