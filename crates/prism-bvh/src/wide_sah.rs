//! The SAH-optimal collapse of a BVH2 into 8-wide nodes: which BVH2 nodes become wide nodes,
//! chosen for the least expected node-test cost instead of greedily.
//!
//! The leaves stay the BVH2's (each becomes one leaf lane, whatever the collapse), so their
//! SAH cost is the same for every collapse and only the wide nodes' cost differs: a wide node
//! made of BVH2 node `x` is tested whenever a ray enters `x`'s box, so (MacDonald & Booth's
//! surface-area argument) the collapse minimises `Σ A(x)` over the BVH2 nodes kept as wide
//! nodes, each kept node's children being a cut of at most eight nodes below it. The dynamic
//! programme is that of Ylitie, Karras & Laine, "Efficient Incoherent Ray Traversal on GPUs
//! Through Compressed Wide BVHs", HPG 2017 (§4.1), with their leaf choice left out (fixed
//! leaves):
//!
//! - `F(x, k)`, the least cost of the subtree of `x` given as at most `k` lanes: a leaf costs
//!   0 (in any number of lanes); an inner node `F(x, 1) = W(x)`, `F(x, k) = min(W(x),
//!   D(x, k))` for `k ≥ 2`;
//! - `D(x, k) = min over 0 < j < k of F(left, j) + F(right, k − j)`, `x` opened into its
//!   children's cuts;
//! - `W(x) = A(x) + D(x, 8)`, `x` kept as a wide node whose eight lanes hold its children's
//!   cuts.
//!
//! The greedy rule ([`crate::wide`]: open the inner child of largest area while a lane is free)
//! looks at one node at a time; the programme also weighs what a child left whole saves below
//! it. The cost of the choices is 36 additions per inner BVH2 node, one bottom-up pass.

use crate::bvh::BvhNode;

/// Per BVH2 node, for `k = 1..=8` lanes (index `k − 1`), how its subtree is given as at most
/// `k` lanes: 0 = the node whole (one lane: a leaf, or a wide node of its own), `j > 0` = `j`
/// lanes to the left child's cut and `k − j` to the right child's. Entry 7 of an inner node is
/// always its own wide node's split.
pub(crate) struct Cuts {
    choice: Vec<[u8; 8]>,
}

impl Cuts {
    /// The SAH-optimal choices for the BVH2 `nodes` (root first, children after parents,
    /// siblings adjacent).
    pub fn new(nodes: &[BvhNode]) -> Self {
        let mut choice = vec![[0u8; 8]; nodes.len()];
        if !nodes.is_empty() && !nodes[0].is_leaf() {
            cost(nodes, 0, &mut choice);
        }
        Self { choice }
    }

    /// Appends to `out` the lanes of the wide node made of inner BVH2 node `x`: the cut of
    /// its left child in `j` lanes and of its right child in `8 − j`, in tree order.
    pub fn lanes(&self, nodes: &[BvhNode], x: usize, out: &mut Vec<usize>) {
        let l = nodes[x].left_or_first as usize;
        let j = self.choice[x][7] as usize;
        self.cut(nodes, l, j, out);
        self.cut(nodes, l + 1, 8 - j, out);
    }

    /// Appends the cut of node `x`'s subtree in at most `k` lanes.
    fn cut(&self, nodes: &[BvhNode], x: usize, k: usize, out: &mut Vec<usize>) {
        let j = if nodes[x].is_leaf() {
            0
        } else {
            self.choice[x][k - 1] as usize
        };
        if j == 0 {
            out.push(x);
            return;
        }
        let l = nodes[x].left_or_first as usize;
        self.cut(nodes, l, j, out);
        self.cut(nodes, l + 1, k - j, out);
    }
}

/// `F(x, k)` for `k = 1..=8` (index `k − 1`) of inner node `x`, its choices recorded. Post
/// order by recursion (the BVH2 is at most 92 deep, `build.rs`), so only the choices are kept.
fn cost(nodes: &[BvhNode], x: usize, choice: &mut [[u8; 8]]) -> [f32; 8] {
    let l = nodes[x].left_or_first as usize;
    let side = |c: usize, choice: &mut [[u8; 8]]| {
        if nodes[c].is_leaf() {
            [0.0; 8]
        } else {
            cost(nodes, c, choice)
        }
    };
    let fl = side(l, choice);
    let fr = side(l + 1, choice);
    // D(x, k) and its first minimising j (a NaN area keeps j = 1: still a valid split).
    let mut d = [0.0f32; 8];
    let mut dj = [0u8; 8];
    for k in 2..=8 {
        let (mut best, mut bj) = (fl[0] + fr[k - 2], 1);
        for j in 2..k {
            let c = fl[j - 1] + fr[k - j - 1];
            if c < best {
                (best, bj) = (c, j);
            }
        }
        d[k - 1] = best;
        dj[k - 1] = bj as u8;
    }
    let w = nodes[x].bounds().surface_area() + d[7];
    let mut f = [w; 8];
    let ch = &mut choice[x];
    for k in 2..=8 {
        // Ties open the node (fewer wide nodes for the same cost).
        if d[k - 1] <= w {
            f[k - 1] = d[k - 1];
            ch[k - 1] = dj[k - 1];
        }
    }
    // A kept node's own split, whatever `d[7] <= w` said (NaN).
    ch[7] = dj[7];
    f
}

#[cfg(test)]
mod tests {
    use prism_math::{Aabb, Vec3};

    use crate::build::BuildParams;
    use crate::bvh::{Bvh, BvhNode};
    use crate::test_rng::unit_floats;
    use crate::wide::{Collapse, EMPTY_LANE, LEAF_BIT, Nodes8, collapse, leaf_ref};

    /// Random boxes, some thin or tiny, some large.
    fn boxes(seed: u64, n: usize) -> Vec<Aabb> {
        let mut r = unit_floats(seed);
        (0..n)
            .map(|_| {
                let c = Vec3::new(r(), r(), r()) * 10.0;
                let s = r() * r() * 3.0;
                let e = Vec3::new(r() * s, r() * s, r() * s * r());
                Aabb::new(c - e, c + e)
            })
            .collect()
    }

    fn collapsed(bvh: &Bvh, how: Collapse) -> Nodes8 {
        let mut leaves = 0;
        collapse(bvh, how, |_| {
            leaves += 1;
            leaf_ref(leaves - 1, 1)
        })
    }

    /// The cost the programme minimises: the summed areas of the wide nodes below the root.
    fn node_cost(n8: &Nodes8) -> f64 {
        n8.nodes[1..]
            .iter()
            .map(|n| f64::from(n.bounds_union().surface_area()))
            .sum()
    }

    /// The least cost over every collapse, by enumerating each wide node's cuts explicitly
    /// (`memo`: the least cost below each inner node kept as a wide node).
    fn exhaustive(n2: &[BvhNode], x: usize, memo: &mut [Option<f64>]) -> f64 {
        /// Every cut of `x`'s subtree of at most `k` nodes, each once.
        fn cuts(n2: &[BvhNode], x: usize, k: usize) -> Vec<Vec<usize>> {
            let mut all = vec![vec![x]];
            if !n2[x].is_leaf() && k >= 2 {
                let l = n2[x].left_or_first as usize;
                let right = cuts(n2, l + 1, k - 1);
                for a in cuts(n2, l, k - 1) {
                    for b in right.iter().filter(|b| a.len() + b.len() <= k) {
                        all.push([a.clone(), b.clone()].concat());
                    }
                }
            }
            all
        }
        if let Some(c) = memo[x] {
            return c;
        }
        let l = n2[x].left_or_first as usize;
        let right = cuts(n2, l + 1, 7);
        let mut best = f64::INFINITY;
        for a in cuts(n2, l, 7) {
            for b in right.iter().filter(|b| a.len() + b.len() <= 8) {
                let cost: f64 = a
                    .iter()
                    .chain(b)
                    .filter(|&&c| !n2[c].is_leaf())
                    .map(|&c| f64::from(n2[c].bounds().surface_area()) + exhaustive(n2, c, memo))
                    .sum();
                best = best.min(cost);
            }
        }
        memo[x] = Some(best);
        best
    }

    /// Leaves of one box, so that the BVH2 is deep and the collapse has choices.
    fn params() -> BuildParams {
        BuildParams {
            max_leaf_size: 1,
            ..BuildParams::default()
        }
    }

    #[test]
    fn the_sah_collapse_is_the_least_cost_collapse() {
        for seed in 1..=12u64 {
            let bvh = Bvh::build(&boxes(seed, 40), &params()).unwrap();
            let sah = collapsed(&bvh, Collapse::Sah);
            let best = exhaustive(bvh.nodes(), 0, &mut vec![None; bvh.nodes().len()]);
            let got = node_cost(&sah);
            assert!(
                (got - best).abs() <= 1e-5 * best.max(1.0),
                "seed {seed}: {got} against the least {best}"
            );
            let greedy = node_cost(&collapsed(&bvh, Collapse::Greedy));
            assert!(
                got <= greedy * (1.0 + 1e-6),
                "seed {seed}: {got} > greedy {greedy}"
            );
        }
    }

    #[test]
    fn the_sah_collapse_keeps_every_leaf_once_and_beats_greedy_on_large_trees() {
        let mut fewer = 0;
        for seed in 20..26u64 {
            let bvh = Bvh::build(&boxes(seed, 3000), &params()).unwrap();
            let sah = collapsed(&bvh, Collapse::Sah);
            let mut seen = vec![false; bvh.len()];
            for n in &sah.nodes {
                assert!(n.child_count() >= 1);
                for &c in n.children.iter().filter(|&&c| c != EMPTY_LANE) {
                    if c & LEAF_BIT != 0 {
                        let (first, _) = crate::wide::decode_leaf(c);
                        assert!(!std::mem::replace(&mut seen[first as usize], true));
                    }
                }
            }
            let leaves = bvh.nodes().iter().filter(|n| n.is_leaf()).count();
            assert_eq!(seen.iter().filter(|&&s| s).count(), leaves);
            let greedy = collapsed(&bvh, Collapse::Greedy);
            assert!(node_cost(&sah) <= node_cost(&greedy));
            fewer += usize::from(sah.nodes.len() < greedy.nodes.len());
        }
        assert!(fewer > 0, "the SAH collapse never made fewer nodes");
    }
}
