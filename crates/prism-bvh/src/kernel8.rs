//! The AVX2 single-ray kernels of [`crate::TriangleBvh8`]: one function per query, with the
//! node test, the child ordering and the stack in one loop (no closure, no stack trait).
//!
//! What makes them fast (measured, see the crate README's "Performance"):
//! - **Root early-out.** A ray is first prepared for the box test only (origin and `1/dir`,
//!   one vector division) and tested against the root's eight boxes; the watertight shear and
//!   permutation ([`WatertightRay`]), the stack and the traversal loop (a separate function)
//!   are reached only by rays that enter some root box. Primary rays that miss the mesh —
//!   most of them in a typical frame — cost one division and one node test.
//! - **A flat stack.** Entries are one `u64` (the entry distance's bits above the child
//!   reference) in an uninitialised array indexed by a masked counter: no capacity branch, no
//!   `Option`, one store per push and one load per pop.
//! - **No per-hit extraction.** A triangle group reports only whether, and in which lane, it
//!   beats the current closest `t` (horizontal minimum in registers); the winner's
//!   barycentrics are computed once, at the end, by the scalar kernel, which is bit-identical
//!   to the SIMD kernel ([`crate::tri4`]).
//!
//! Both kernels answer exactly as the portable traversal in [`crate::wide`] does: same box
//! test (octant-ordered slabs, far distance widened by `ROBUST_FAR`), same triangle kernel,
//! same pop-time cull; the tests compare them with brute force, hit for hit.

use std::arch::x86_64::*;
use std::mem::MaybeUninit;

use prism_math::Ray;

use crate::raybox::{INLINE_STACK, ROBUST_FAR};
use crate::tally::GroupTally;
use crate::tri4::Tri4;
use crate::tri4::sse::{self, Ray4, closest_lane};
use crate::triangle::WatertightRay;
use crate::wide::{LEAF_BIT, Node8, decode_leaf, farthest_lane, sort_keys};

/// Capacity of the kernels' stack. The callers guarantee `stack_need < STACK` (the deepest
/// path's pushes, computed at build); a masked index keeps even a wrong bound in the array.
pub(crate) const STACK: usize = INLINE_STACK;
const _: () = assert!(STACK.is_power_of_two());

/// The closest triangle found: `(group, lane, t)`.
pub(crate) type GroupHit = (u32, u32, f32);

/// The traversal stack: `(distance bits << 32) | child reference` per entry.
struct Stack {
    len: usize,
    items: [MaybeUninit<u64>; STACK],
}

impl Stack {
    #[inline(always)]
    fn new() -> Self {
        Self {
            len: 0,
            items: [const { MaybeUninit::uninit() }; STACK],
        }
    }

    #[inline(always)]
    fn push(&mut self, child: u32, dist: f32) {
        self.items[self.len & (STACK - 1)] =
            MaybeUninit::new(u64::from(dist.to_bits()) << 32 | u64::from(child));
        self.len += 1;
    }

    /// Pops the entries until one is entered no later than `t_max` (widened); `None` when
    /// the stack runs empty.
    #[inline(always)]
    fn pop_within(&mut self, t_max: f32) -> Option<u32> {
        let limit = t_max * ROBUST_FAR;
        while self.len != 0 {
            self.len -= 1;
            // SAFETY: slot `len & (STACK - 1)` was written by the push that made `len` exceed
            // its current value (`push` is the only way `len` grows, and writes the slot of the
            // old `len` before incrementing it), and `u64` has no invalid bit patterns or drop.
            let e = unsafe { self.items[self.len & (STACK - 1)].assume_init() };
            if f32::from_bits((e >> 32) as u32) <= limit {
                return Some(e as u32);
            }
        }
        None
    }
}

/// The ray prepared for the 8-wide box test.
#[derive(Clone, Copy)]
struct BoxRay {
    o: [__m256; 3],
    inv: [__m256; 3],
    /// Per axis, the bounds row of the near plane (`min` row, or `max` for a negative
    /// direction) and of the far plane.
    near: [usize; 3],
    far: [usize; 3],
}

impl BoxRay {
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new(ray: &Ray) -> Self {
        let d = _mm_setr_ps(ray.dir.x, ray.dir.y, ray.dir.z, 1.0);
        let mut inv = [0.0f32; 4];
        // SAFETY: `inv` is a writable `[f32; 4]`, exactly the 16 bytes `storeu` writes.
        // IEEE division, as `RayBox::new`'s scalar `1.0 / d` (zero components give ±∞).
        unsafe { _mm_storeu_ps(inv.as_mut_ptr(), _mm_div_ps(_mm_set1_ps(1.0), d)) };
        let neg = [
            usize::from(ray.dir.x.is_sign_negative()),
            usize::from(ray.dir.y.is_sign_negative()),
            usize::from(ray.dir.z.is_sign_negative()),
        ];
        Self {
            o: [
                _mm256_set1_ps(ray.origin.x),
                _mm256_set1_ps(ray.origin.y),
                _mm256_set1_ps(ray.origin.z),
            ],
            inv: [
                _mm256_set1_ps(inv[0]),
                _mm256_set1_ps(inv[1]),
                _mm256_set1_ps(inv[2]),
            ],
            near: [neg[0], 2 + neg[1], 4 + neg[2]],
            far: [1 - neg[0], 3 - neg[1], 5 - neg[2]],
        }
    }
}

/// The mask of lanes of `$node` that the [`BoxRay`] `$br` enters before `$t_max`, and the
/// entry distances (a macro, so that it is expanded inside each AVX2 function: a
/// `#[target_feature]` function cannot be forced inline).
macro_rules! node_test {
    ($br:expr, $node:expr, $t_max:expr) => {{
        let (br, node, t_max): (&BoxRay, &Node8, f32) = ($br, $node, $t_max);
        let b = &node.bounds;
        let slab = |row: usize, k: usize| {
            // SAFETY: `b[row]` is a readable `[f32; 8]`: exactly the 32 bytes `loadu` reads.
            let v = unsafe { _mm256_loadu_ps(b[row].as_ptr()) };
            _mm256_mul_ps(_mm256_sub_ps(v, br.o[k]), br.inv[k])
        };
        // `max_ps`/`min_ps` return their second operand when one is NaN (a ray lying in a
        // slab's plane): the accumulator goes second, so NaN distances are ignored, exactly as
        // in `wide::traverse_scalar`.
        let t0 = _mm256_max_ps(
            slab(br.near[2], 2),
            _mm256_max_ps(
                slab(br.near[1], 1),
                _mm256_max_ps(slab(br.near[0], 0), _mm256_setzero_ps()),
            ),
        );
        let t1 = _mm256_min_ps(
            slab(br.far[2], 2),
            _mm256_min_ps(
                slab(br.far[1], 1),
                _mm256_min_ps(slab(br.far[0], 0), _mm256_set1_ps(t_max)),
            ),
        );
        let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(t0, _mm256_mul_ps(t1, _mm256_set1_ps(ROBUST_FAR)));
        let mut tn = [0.0f32; 8];
        // SAFETY: `tn` is a writable `[f32; 8]`, exactly the 32 bytes `storeu` writes.
        unsafe { _mm256_storeu_ps(tn.as_mut_ptr(), t0) };
        (_mm256_movemask_ps(hit) as u32, tn)
    }};
}

/// Continues with the nearest hit child of `node` and pushes the others, far first (closest
/// hit), or continues with the farthest ([`farthest_lane`]) and pushes the others in lane
/// order (any hit). Returns
/// the child to visit; the same order as `wide::order_children`, so both traversals visit
/// the same nodes.
/// Plain scalar code (no `#[target_feature]`), so that it can be forced inline.
#[inline(always)]
fn order<const ANY: bool>(node: &Node8, mut mask: u32, tn: &[f32; 8], stack: &mut Stack) -> u32 {
    let first = mask.trailing_zeros() as usize;
    if mask & (mask - 1) == 0 {
        return node.children[first];
    }
    if ANY {
        let far = farthest_lane(mask, tn);
        mask &= !(1 << far);
        while mask != 0 {
            let lane = mask.trailing_zeros() as usize;
            stack.push(node.children[lane], tn[lane]);
            mask &= mask - 1;
        }
        return node.children[far];
    }
    mask &= mask - 1;
    let second = mask.trailing_zeros() as usize;
    mask &= mask - 1;
    if mask == 0 {
        let (near, far) = if tn[second] < tn[first] {
            (second, first)
        } else {
            (first, second)
        };
        stack.push(node.children[far], tn[far]);
        return node.children[near];
    }
    // Three or more: non-negative floats order like their bits; the low three bits carry the
    // lane (rounding the distance down keeps the pop-time cull conservative).
    let key = |lane: usize| (tn[lane].to_bits() & !7) | lane as u32;
    let mut keys = [key(first), key(second), 0, 0, 0, 0, 0, 0];
    let mut n = 2;
    while mask != 0 {
        keys[n] = key(mask.trailing_zeros() as usize);
        n += 1;
        mask &= mask - 1;
    }
    sort_keys(&mut keys[..n]);
    for &k in keys[1..n].iter().rev() {
        stack.push(node.children[(k & 7) as usize], f32::from_bits(k & !7));
    }
    node.children[(keys[0] & 7) as usize]
}

/// The closest hit among `groups`, as `(group, lane, t)`; the caller computes the
/// barycentrics of the winner. `stack_need` of the tree must be below [`STACK`]. The work
/// goes to `tally` (`()` for the plain query: no cost).
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn closest<T: GroupTally>(
    nodes: &[Node8],
    groups: &[Tri4],
    ray: &Ray,
    tally: &mut T,
) -> Option<GroupHit> {
    // The root test alone, so that a ray that misses it (most primary rays of a typical
    // frame) costs one division and one node test.
    let br = BoxRay::new(ray);
    tally.node();
    let (mask, tn) = node_test!(&br, &nodes[0], ray.t_max);
    if mask == 0 {
        return None;
    }
    closest_from_root(nodes, groups, ray, &br, mask, tn, tally)
}

#[inline(never)]
#[target_feature(enable = "avx2")]
fn closest_from_root<T: GroupTally>(
    nodes: &[Node8],
    groups: &[Tri4],
    ray: &Ray,
    br: &BoxRay,
    mask: u32,
    tn: [f32; 8],
    tally: &mut T,
) -> Option<GroupHit> {
    let br = &BoxRay { ..*br };
    let mut t_max = ray.t_max;
    let mut best: Option<GroupHit> = None;
    let r4 = &Ray4::new(&WatertightRay::new(ray));
    let mut stack = Stack::new();
    let mut cur = order::<false>(&nodes[0], mask, &tn, &mut stack);
    loop {
        while cur & LEAF_BIT == 0 {
            let node = &nodes[cur as usize];
            tally.node();
            let (mask, tn) = node_test!(br, node, t_max);
            if mask == 0 {
                match stack.pop_within(t_max) {
                    Some(c) => {
                        cur = c;
                        continue;
                    }
                    None => return best,
                }
            }
            cur = order::<false>(node, mask, &tn, &mut stack);
        }
        // `black_box`: the triangle test reads the prepared ray from memory at each leaf
        // instead of keeping it in registers the box test needs across the whole loop (fewer
        // instructions for closest hit; more for any hit, which keeps it in registers).
        let r4 = std::hint::black_box(r4);
        let (first, count) = decode_leaf(cur);
        for gi in first..first + count {
            tally.group(gi);
            if let Some((lane, t)) = closest_lane(&groups[gi as usize], r4, t_max) {
                t_max = t;
                best = Some((gi, lane, t));
            }
        }
        match stack.pop_within(t_max) {
            Some(c) => cur = c,
            None => return best,
        }
    }
}

/// The any-hit traversal loop from the child reference `$cur`, the rest of the work on
/// `$stack` (a macro, for the reason given at [`node_test`]); it returns from the enclosing
/// function with the answer.
macro_rules! any_loop {
    ($nodes:expr, $groups:expr, $br:expr, $r4:expr, $t_max:expr, $stack:expr, $cur:expr) => {{
        let (nodes, groups, br, r4, t_max): (&[Node8], &[Tri4], &BoxRay, &Ray4, f32) =
            ($nodes, $groups, $br, $r4, $t_max);
        let stack: &mut Stack = $stack;
        let mut cur: u32 = $cur;
        loop {
            while cur & LEAF_BIT == 0 {
                let node = &nodes[cur as usize];
                let (mask, tn) = node_test!(br, node, t_max);
                if mask == 0 {
                    match stack.pop_within(t_max) {
                        Some(c) => {
                            cur = c;
                            continue;
                        }
                        None => return false,
                    }
                }
                cur = order::<true>(node, mask, &tn, stack);
            }
            let (first, count) = decode_leaf(cur);
            for gi in first..first + count {
                if sse::any(&groups[gi as usize], r4, t_max) {
                    return true;
                }
            }
            match stack.pop_within(t_max) {
                Some(c) => cur = c,
                None => return false,
            }
        }
    }};
}

/// Whether any triangle of `groups` is hit; `stack_need` of the tree must be below [`STACK`].
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn any(nodes: &[Node8], groups: &[Tri4], ray: &Ray) -> bool {
    let br = BoxRay::new(ray);
    let (mask, tn) = node_test!(&br, &nodes[0], ray.t_max);
    mask != 0 && any_from_root(nodes, groups, ray, &br, mask, tn)
}

#[inline(never)]
#[target_feature(enable = "avx2")]
fn any_from_root(
    nodes: &[Node8],
    groups: &[Tri4],
    ray: &Ray,
    br: &BoxRay,
    mask: u32,
    tn: [f32; 8],
) -> bool {
    let br = &BoxRay { ..*br };
    let t_max = ray.t_max;
    let r4 = &Ray4::new(&WatertightRay::new(ray));
    let mut stack = Stack::new();
    let cur = order::<true>(&nodes[0], mask, &tn, &mut stack);
    any_loop!(nodes, groups, br, r4, t_max, &mut stack, cur)
}

/// Whether `ray` hits any triangle under the child references `entries` (subtrees or
/// leaves of `nodes`, searched last to first): the one-ray any-hit traversal resumed where a
/// packet left off ([`crate::packet8::any`]). Every entry is searched in full (no box test
/// of its own), so the answer is the one-ray query's over those subtrees. `entries` must hold
/// at most one more reference than `stack_need`, which must be below [`STACK`].
#[inline(never)]
#[target_feature(enable = "avx2")]
pub(crate) fn any_from_entries(
    nodes: &[Node8],
    groups: &[Tri4],
    ray: &Ray,
    r4: &Ray4,
    entries: &[u32],
) -> bool {
    let Some((&cur, rest)) = entries.split_last() else {
        return false;
    };
    let br = &BoxRay::new(ray);
    let mut stack = Stack::new();
    for &e in rest {
        // Distance 0: never culled by `pop_within` (a ray's `t_max` is positive).
        stack.push(e, 0.0);
    }
    any_loop!(nodes, groups, br, r4, ray.t_max, &mut stack, cur)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stack_is_lifo_and_culls_far_entries() {
        let mut s = Stack::new();
        s.push(1, 1.0);
        s.push(2, 5.0);
        s.push(3, 2.0);
        assert_eq!(s.pop_within(10.0), Some(3));
        // Entry 2 lies beyond t_max = 3 and is dropped; entry 1 is returned.
        assert_eq!(s.pop_within(3.0), Some(1));
        assert_eq!(s.pop_within(f32::INFINITY), None);
        // Full capacity round trip.
        for i in 0..STACK as u32 {
            s.push(i, i as f32);
        }
        for i in (0..STACK as u32).rev() {
            assert_eq!(s.pop_within(f32::INFINITY), Some(i));
        }
        assert_eq!(s.pop_within(f32::INFINITY), None);
    }
}
