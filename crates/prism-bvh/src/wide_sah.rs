//! The SAH-optimal collapse of a BVH2 into 8-wide nodes: which BVH2 nodes become wide nodes,
//! and (optionally) which subtrees become leaf lanes, chosen for the least expected cost
//! instead of greedily.
//!
//! A wide node made of BVH2 node `x` is tested whenever a ray enters `x`'s box, and so is a
//! leaf lane made of `x`'s subtree: by MacDonald & Booth's surface-area argument the expected
//! cost of a collapse is `Σ C_node·A(x)` over the BVH2 nodes kept as wide nodes plus
//! `Σ C_group·⌈n(x)/4⌉·A(x)` over the subtrees given as leaf lanes (`n(x)` triangles tested in
//! groups of four), each kept node's children being a cut of at most eight nodes below it.
//! The dynamic programme is that of Ylitie, Karras & Laine, "Efficient Incoherent Ray
//! Traversal on GPUs Through Compressed Wide BVHs", HPG 2017 (§4.1):
//!
//! - `F(x, k)`, the least cost of the subtree of `x` given as at most `k` lanes:
//!   `F(x, 1) = min(L(x), W(x))`, `F(x, k) = min(F(x, 1), D(x, k))` for `k ≥ 2`;
//! - `L(x) = C_group·⌈n(x)/4⌉·A(x)`, `x`'s subtree as one leaf lane: allowed for a BVH2 leaf,
//!   and for an inner node whose subtree holds at most `max` triangles in one contiguous range
//!   of the BVH2's primitive order (both builders lay a subtree's primitives out together);
//!   `∞` otherwise;
//! - `D(x, k) = min over 0 < j < k of F(left, j) + F(right, k − j)`, inner `x` opened into its
//!   children's cuts (`∞` for a BVH2 leaf);
//! - `W(x) = C_node·A(x) + D(x, 8)`, inner `x` kept as a wide node whose eight lanes hold its
//!   children's cuts.
//!
//! The root is always a wide node (its test is paid whatever the collapse); its lanes are the
//! cut of `D(root, 8)`, or one leaf lane when `L(root)` is less.
//!
//! Without the leaf term ([`Cuts::new`] with no [`LeafTerm`]) every BVH2 leaf is one lane at
//! cost 0 and no inner node may become one: the leaves' cost is then the same for every
//! collapse, only the wide nodes' differs, and the programme minimises `Σ A(x)` alone (units
//! of `C_node`). With it ([`crate::WideLeaves::Chosen`]) the BVH2 is built down to small
//! leaves and the programme decides, per subtree, between one lane holding all of its groups
//! and a cut of several lanes each holding fewer (Ylitie et al.'s full programme; their
//! `p(n) ≤ P_max` is our `max`).
//!
//! The greedy rule ([`crate::wide`]: open the inner child of largest area while a lane is free)
//! looks at one node at a time; the programme also weighs what a child left whole saves below
//! it. The cost of the choices is 36 additions per inner BVH2 node, one bottom-up pass.

use crate::bvh::BvhNode;

/// The leaf term of the programme: which subtrees may become one leaf lane, and at what cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LeafTerm {
    /// The most primitives (references) one leaf lane may hold.
    pub max: u32,
    /// Primitives per group: a lane of `n` primitives tests `⌈n/block⌉` groups.
    pub block: u32,
    /// `C_group / C_node`: one group test in units of one wide-node test.
    pub group_cost: f32,
}

/// Per BVH2 node, for `k = 1..=8` lanes (index `k − 1`), how its subtree is given as at most
/// `k` lanes: 0 = the node whole (one lane: a leaf lane or a wide node of its own, by
/// `leaf`), `j > 0` = `j` lanes to the left child's cut and `k − j` to the right child's.
/// Entry 7 of an inner node is always its own wide node's split.
pub(crate) struct Cuts {
    choice: Vec<[u8; 8]>,
    /// Whether the node, given whole, is one leaf lane (always for a BVH2 leaf).
    leaf: Vec<bool>,
}

/// A subtree's primitive range as the programme sees it: `first`, and `count` (`u32::MAX`
/// where the subtree's leaves are not one contiguous range or hold more than the leaf term's
/// `max`, so it cannot be one lane).
#[derive(Clone, Copy)]
struct Span {
    first: u32,
    count: u32,
}

impl Cuts {
    /// The SAH-optimal choices for the BVH2 `nodes` (root first, children after parents,
    /// siblings adjacent); with `leaves`, the leaf lanes are chosen too.
    pub fn new(nodes: &[BvhNode], leaves: Option<&LeafTerm>) -> Self {
        let mut cuts = Self {
            choice: vec![[0u8; 8]; nodes.len()],
            leaf: nodes.iter().map(BvhNode::is_leaf).collect(),
        };
        if !nodes.is_empty() && !nodes[0].is_leaf() {
            let root = cuts.cost(nodes, leaves, 0);
            // The root's own test is paid either way: one leaf lane against its lanes' cut.
            cuts.leaf[0] = root.leaf_cost.is_some_and(|l| l < root.open8);
        }
        cuts
    }

    /// Whether the whole tree is one leaf lane of the root.
    pub fn root_is_leaf(&self) -> bool {
        self.leaf.first() == Some(&true)
    }

    /// Whether node `x`, given whole, is one leaf lane.
    pub fn is_leaf(&self, x: usize) -> bool {
        self.leaf[x]
    }

    /// The primitive range `(first, count)` of node `x`'s subtree (contiguous wherever
    /// [`Cuts::is_leaf`] holds).
    pub fn range(nodes: &[BvhNode], x: usize) -> (u32, u32) {
        let n = &nodes[x];
        if n.is_leaf() {
            return (n.left_or_first, n.count);
        }
        let l = n.left_or_first as usize;
        let (first, a) = Self::range(nodes, l);
        let (_, b) = Self::range(nodes, l + 1);
        (first, a + b)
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

    /// `F(x, k)` for `k = 1..=8` of any node `x`, the choices of inner nodes recorded. Post
    /// order by recursion (the BVH2 is at most 92 deep, `build.rs`), so only the choices are
    /// kept.
    fn cost(&mut self, nodes: &[BvhNode], term: Option<&LeafTerm>, x: usize) -> Sub {
        let n = &nodes[x];
        // `L(x)`, where `x` may be one lane (without the leaf term: BVH2 leaves, at 0).
        let leaf_cost = |count: u32| match term {
            Some(t) => t.group_cost * count.div_ceil(t.block) as f32 * n.bounds().surface_area(),
            None => 0.0,
        };
        if n.is_leaf() {
            let l = leaf_cost(n.count);
            let fits = term.is_some_and(|t| n.count <= t.max);
            return Sub {
                f: [l; 8],
                span: Span {
                    first: n.left_or_first,
                    count: if fits { n.count } else { u32::MAX },
                },
                leaf_cost: Some(l),
                open8: f32::INFINITY,
            };
        }
        let l = n.left_or_first as usize;
        let left = self.cost(nodes, term, l);
        let right = self.cost(nodes, term, l + 1);
        let (fl, fr) = (&left.f, &right.f);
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
        let (a, b) = (left.span, right.span);
        let joined = a.count.checked_add(b.count);
        let span = match (term, joined) {
            (Some(t), Some(count)) if a.first + a.count == b.first && count <= t.max => Span {
                first: a.first,
                count,
            },
            _ => Span {
                first: a.first,
                count: u32::MAX,
            },
        };
        let leaf = (span.count != u32::MAX).then(|| leaf_cost(span.count));
        let w = n.bounds().surface_area() + d[7];
        // `F(x, 1)`: one leaf lane where allowed and no dearer than a wide node.
        let f1 = match leaf {
            Some(l) if l <= w => {
                self.leaf[x] = true;
                l
            }
            _ => w,
        };
        let mut f = [f1; 8];
        let ch = &mut self.choice[x];
        for k in 2..=8 {
            // Ties open the node (fewer wide nodes for the same cost).
            if d[k - 1] <= f1 {
                f[k - 1] = d[k - 1];
                ch[k - 1] = dj[k - 1];
            }
        }
        // A kept node's own split, whatever `d[7] <= f1` said (NaN).
        ch[7] = dj[7];
        Sub {
            f,
            span,
            leaf_cost: leaf,
            open8: d[7],
        }
    }
}

/// What the programme knows of a subtree once its choices are made.
struct Sub {
    /// `F(x, k)`, index `k − 1`.
    f: [f32; 8],
    span: Span,
    /// `L(x)` where `x` may be one lane.
    leaf_cost: Option<f32>,
    /// `D(x, 8)` (`∞` for a BVH2 leaf).
    open8: f32,
}

#[cfg(test)]
mod tests {
    use prism_math::{Aabb, Vec3};

    use super::{Cuts, LeafTerm};
    use crate::build::BuildParams;
    use crate::bvh::{Bvh, BvhNode};
    use crate::test_rng::unit_floats;
    use crate::wide::{Collapse, EMPTY_LANE, LEAF_BIT, Nodes8, collapse, decode_leaf, leaf_ref};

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

    /// The collapse, each leaf lane's reference holding its primitive range.
    fn collapsed(bvh: &Bvh, how: Collapse) -> Nodes8 {
        collapse(bvh, how, leaf_ref)
    }

    /// `L(x)` of a lane of `count` primitives and box area `area` (0 without a leaf term).
    fn lane_cost(term: Option<&LeafTerm>, count: u32, area: f64) -> f64 {
        term.map_or(0.0, |t| {
            f64::from(t.group_cost) * f64::from(count.div_ceil(t.block)) * area
        })
    }

    /// The cost the programme minimises: the summed areas of the wide nodes below the root and,
    /// with a leaf term, the leaf lanes' costs.
    fn cost_of(n8: &Nodes8, term: Option<&LeafTerm>) -> f64 {
        let lanes: f64 = n8
            .nodes
            .iter()
            .flat_map(|n| (0..8).map(move |l| (n.children[l], n.lane_bounds(l))))
            .filter(|&(c, _)| c != EMPTY_LANE && c & LEAF_BIT != 0)
            .map(|(c, b)| lane_cost(term, decode_leaf(c).1, f64::from(b.surface_area())))
            .sum();
        let nodes: f64 = n8.nodes[1..]
            .iter()
            .map(|n| f64::from(n.bounds_union().surface_area()))
            .sum();
        nodes + lanes
    }

    /// The least cost over every collapse, by enumerating each wide node's cuts explicitly and
    /// every choice of leaf lanes (`memo`: the least cost below each inner node kept as a wide
    /// node).
    fn exhaustive(
        n2: &[BvhNode],
        term: Option<&LeafTerm>,
        x: usize,
        memo: &mut [Option<f64>],
    ) -> f64 {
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
                let mut cost = 0.0;
                for &c in a.iter().chain(b) {
                    let area = f64::from(n2[c].bounds().surface_area());
                    let count = Cuts::range(n2, c).1;
                    let as_leaf = (n2[c].is_leaf() || term.is_some_and(|t| count <= t.max))
                        .then(|| lane_cost(term, count, area));
                    let as_node = (!n2[c].is_leaf()).then(|| area + exhaustive(n2, term, c, memo));
                    cost += as_leaf
                        .unwrap_or(f64::INFINITY)
                        .min(as_node.unwrap_or(f64::INFINITY));
                }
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
            let sah = collapsed(&bvh, Collapse::Sah(None));
            let best = exhaustive(bvh.nodes(), None, 0, &mut vec![None; bvh.nodes().len()]);
            let got = cost_of(&sah, None);
            assert!(
                (got - best).abs() <= 1e-5 * best.max(1.0),
                "seed {seed}: {got} against the least {best}"
            );
            let greedy = cost_of(&collapsed(&bvh, Collapse::Greedy), None);
            assert!(
                got <= greedy * (1.0 + 1e-6),
                "seed {seed}: {got} > greedy {greedy}"
            );
        }
    }

    /// With the leaf term, the least cost over every collapse and every choice of leaf lanes,
    /// for cheap, middling and dear group tests; and the lanes it picks hold one contiguous
    /// range each, every primitive once.
    #[test]
    fn the_collapse_with_the_leaf_term_is_the_least_cost_collapse() {
        let (mut merged, mut single) = (0, 0);
        for group_cost in [0.3f32, 1.4, 4.0] {
            let term = LeafTerm {
                max: 4,
                block: 2,
                group_cost,
            };
            for seed in 1..=8u64 {
                let bvh = Bvh::build(&boxes(seed, 40), &params()).unwrap();
                let sah = collapsed(&bvh, Collapse::Sah(Some(term)));
                let n2 = bvh.nodes();
                let best = exhaustive(n2, Some(&term), 0, &mut vec![None; n2.len()]);
                let got = cost_of(&sah, Some(&term));
                assert!(
                    (got - best).abs() <= 1e-5 * best.max(1.0),
                    "cost {group_cost}, seed {seed}: {got} against the least {best}"
                );
                // With fixed leaves the same tree costs at least as much.
                let fixed = cost_of(&collapsed(&bvh, Collapse::Sah(None)), Some(&term));
                assert!(got <= fixed * (1.0 + 1e-6), "{got} > fixed leaves {fixed}");
                let mut seen = vec![false; bvh.len()];
                for n in &sah.nodes {
                    for &c in n
                        .children
                        .iter()
                        .filter(|&&c| c != EMPTY_LANE && c & LEAF_BIT != 0)
                    {
                        let (first, count) = decode_leaf(c);
                        assert!(count <= term.max);
                        for p in &bvh.prim_indices()[first as usize..(first + count) as usize] {
                            assert!(!std::mem::replace(&mut seen[*p as usize], true));
                        }
                        if count > 1 {
                            merged += 1;
                        } else {
                            single += 1;
                        }
                    }
                }
                assert!(seen.iter().all(|&s| s));
            }
        }
        assert!(
            merged > 0 && single > 0,
            "{merged} merged, {single} single lanes"
        );
    }

    #[test]
    fn the_sah_collapse_keeps_every_leaf_once_and_beats_greedy_on_large_trees() {
        let mut fewer = 0;
        for seed in 20..26u64 {
            let bvh = Bvh::build(&boxes(seed, 3000), &params()).unwrap();
            let sah = collapsed(&bvh, Collapse::Sah(None));
            let mut seen = vec![false; bvh.len()];
            for n in &sah.nodes {
                assert!(n.child_count() >= 1);
                for &c in n.children.iter().filter(|&&c| c != EMPTY_LANE) {
                    if c & LEAF_BIT != 0 {
                        let (first, _) = decode_leaf(c);
                        assert!(!std::mem::replace(&mut seen[first as usize], true));
                    }
                }
            }
            let leaves = bvh.nodes().iter().filter(|n| n.is_leaf()).count();
            assert_eq!(seen.iter().filter(|&&s| s).count(), leaves);
            let greedy = collapsed(&bvh, Collapse::Greedy);
            assert!(cost_of(&sah, None) <= cost_of(&greedy, None));
            fewer += usize::from(sah.nodes.len() < greedy.nodes.len());
        }
        assert!(fewer > 0, "the SAH collapse never made fewer nodes");
    }
}
