//! Counting the work of a query (the `bvh-cost` heat map): nodes visited and primitives
//! tested.
//!
//! The traversals are generic over a [`Tally`]; the plain queries pass `()`, a zero-sized
//! no-op whose calls compile to nothing, so counting costs the fast path nothing. What counts:
//! - a **node** is counted each time the traversal tests its boxes: an 8-wide node when its
//!   eight child boxes are tested (a BVH8 leaf is a lane reference, not a node); a BVH2 node
//!   when it is entered, the root also when the ray misses its box;
//! - a **primitive** is counted each time it is tested: every real triangle of a 4-wide group
//!   the traversal tests (padding lanes excluded), every instance or shape a TLAS tests is up
//!   to its caller.

/// What a traversal reports its work to.
pub trait Tally {
    /// One node visited (see the [module docs](self)).
    fn node(&mut self);
    /// `n` primitives tested.
    fn prims(&mut self, n: u32);
}

/// The no-op tally of the plain queries.
impl Tally for () {
    #[inline(always)]
    fn node(&mut self) {}
    #[inline(always)]
    fn prims(&mut self, _n: u32) {}
}

/// Nodes visited and primitives tested, summed over the queries that reported to it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalCounts {
    /// Nodes visited.
    pub nodes: u32,
    /// Primitives tested.
    pub prims: u32,
}

impl TraversalCounts {
    /// Nodes plus primitives: the value of the `bvh-cost` view.
    pub fn total(&self) -> u32 {
        self.nodes + self.prims
    }
}

impl Tally for TraversalCounts {
    #[inline]
    fn node(&mut self) {
        self.nodes += 1;
    }
    #[inline]
    fn prims(&mut self, n: u32) {
        self.prims += n;
    }
}

/// What the 8-wide kernels report: node visits, and triangle groups by index (a [`Tally`]
/// behind it turns a group into its count of real triangles).
pub(crate) trait GroupTally {
    /// One node visited.
    fn node(&mut self);
    /// Group `gi` tested.
    fn group(&mut self, gi: u32);
}

impl GroupTally for () {
    #[inline(always)]
    fn node(&mut self) {}
    #[inline(always)]
    fn group(&mut self, _gi: u32) {}
}

/// A [`GroupTally`] feeding a [`Tally`]: group `gi` counts as its real (non-padding) triangles.
pub(crate) struct Lanes<'a, T: Tally> {
    /// Where the counts go.
    pub tally: &'a mut T,
    /// The caller's triangle index per lane of each group ([`crate::TriangleBvh8::group_prims`]).
    pub lanes: &'a [[u32; 4]],
}

impl<T: Tally> GroupTally for Lanes<'_, T> {
    #[inline]
    fn node(&mut self) {
        self.tally.node();
    }
    #[inline]
    fn group(&mut self, gi: u32) {
        self.tally
            .prims(crate::triangle_bvh8::real_lanes(&self.lanes[gi as usize]) as u32);
    }
}
