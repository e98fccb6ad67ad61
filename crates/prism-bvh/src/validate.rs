//! Structural checks of the BVH layouts, for tests and debugging.
//!
//! Each `validate()` walks the whole tree from the root and reports the first violated
//! invariant as a [`ValidateError`]. The invariants:
//!
//! - every node reference points inside the node array and every node is reached exactly once
//!   (the tree is a tree: no cycle, no sharing, nothing unreachable);
//! - every inner node has at least one child (two for the BVH2), and no leaf is empty, except
//!   the root leaf of a tree over no primitives;
//! - every leaf range lies inside the primitive (or triangle-group) array;
//! - every node's box contains its children's boxes and the boxes of its primitives;
//! - every primitive is referenced exactly once (with spatial splits: at least once, and the
//!   boxes of its leaves cover it).

use prism_math::Aabb;
use thiserror::Error;

use crate::bvh::BvhNode;

/// The first invariant a BVH was found to violate.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ValidateError {
    /// The node array is empty (even a tree over no primitives has a root).
    #[error("the node array is empty")]
    NoRoot,
    /// A node refers to a child past the end of the node array.
    #[error("node {node} refers to child {child}, but there are only {nodes} nodes")]
    ChildOutOfRange {
        /// The parent.
        node: usize,
        /// The reference.
        child: usize,
        /// Length of the node array.
        nodes: usize,
    },
    /// A node is reached twice (a cycle or a shared subtree).
    #[error("node {node} is reached more than once")]
    NodeReachedTwice {
        /// The node.
        node: usize,
    },
    /// A node is not reachable from the root.
    #[error("node {node} is not reachable from the root")]
    NodeUnreachable {
        /// The node.
        node: usize,
    },
    /// An inner node without (enough) children.
    #[error("inner node {node} has {children} children")]
    EmptyInnerNode {
        /// The node.
        node: usize,
        /// How many it has.
        children: usize,
    },
    /// A leaf without primitives in a tree that has some.
    #[error("leaf {node} holds no primitive")]
    EmptyLeaf {
        /// The node.
        node: usize,
    },
    /// A leaf's range runs past the end of the primitive (or group) array.
    #[error("leaf {node} covers {first}..{end}, but the array has {len} entries")]
    LeafRangeOutOfBounds {
        /// The leaf.
        node: usize,
        /// Start of its range.
        first: usize,
        /// End of its range (exclusive).
        end: usize,
        /// Length of the array.
        len: usize,
    },
    /// A node's box does not contain a child's box.
    #[error("the box of node {node} does not contain the box of its child {child}")]
    ChildNotContained {
        /// The parent.
        node: usize,
        /// The child (a node index, or a lane index of a wide node).
        child: usize,
    },
    /// A node's box does not contain one of its primitives.
    #[error("the box of node {node} does not contain primitive {prim}")]
    PrimitiveNotContained {
        /// The leaf (for a wide BVH: the node whose lane holds the leaf).
        node: usize,
        /// The primitive.
        prim: u32,
    },
    /// A primitive index past the number of primitives.
    #[error("primitive index {prim} at position {position}, but there are only {count} primitives")]
    PrimitiveOutOfRange {
        /// Where in the index array.
        position: usize,
        /// The index.
        prim: u32,
        /// Number of primitives.
        count: usize,
    },
    /// A primitive referenced by more than one leaf entry.
    #[error("primitive {prim} is referenced more than once")]
    PrimitiveReferencedTwice {
        /// The primitive.
        prim: u32,
    },
    /// A primitive no leaf refers to.
    #[error("primitive {prim} is referenced by no leaf")]
    PrimitiveUnreferenced {
        /// The primitive.
        prim: u32,
    },
    /// The primitive data disagrees with what the tree was built over.
    #[error("the tree holds {found} primitives, but {expected} were expected")]
    PrimitiveCountMismatch {
        /// Expected count.
        expected: usize,
        /// Count in the tree.
        found: usize,
    },
    /// After spatial splits, a point of a triangle lies in none of the boxes of the leaves
    /// holding it.
    #[error("the leaves holding triangle {prim} do not cover it")]
    TriangleNotCovered {
        /// The triangle.
        prim: u32,
    },
    /// The triangle data stored beside the tree is not the triangle it claims to be.
    #[error("stored triangle for primitive {prim} differs from the input")]
    TriangleMismatch {
        /// The primitive.
        prim: u32,
    },
}

/// Tracks which primitives have been referenced.
pub(crate) struct Seen {
    seen: Vec<bool>,
}

impl Seen {
    pub fn new(count: usize) -> Self {
        Self {
            seen: vec![false; count],
        }
    }

    pub fn mark(&mut self, position: usize, prim: u32) -> Result<(), ValidateError> {
        let count = self.seen.len();
        let slot = self
            .seen
            .get_mut(prim as usize)
            .ok_or(ValidateError::PrimitiveOutOfRange {
                position,
                prim,
                count,
            })?;
        if *slot {
            return Err(ValidateError::PrimitiveReferencedTwice { prim });
        }
        *slot = true;
        Ok(())
    }

    /// Like [`Seen::mark`], but a primitive may be referenced again (spatial splits).
    pub fn mark_again(&mut self, position: usize, prim: u32) -> Result<(), ValidateError> {
        let count = self.seen.len();
        *self
            .seen
            .get_mut(prim as usize)
            .ok_or(ValidateError::PrimitiveOutOfRange {
                position,
                prim,
                count,
            })? = true;
        Ok(())
    }

    pub fn finish(&self) -> Result<(), ValidateError> {
        match self.seen.iter().position(|&s| !s) {
            Some(p) => Err(ValidateError::PrimitiveUnreferenced { prim: p as u32 }),
            None => Ok(()),
        }
    }
}

/// Marks node `child` reached from `node`.
pub(crate) fn reach(reached: &mut [bool], node: usize, child: usize) -> Result<(), ValidateError> {
    let nodes = reached.len();
    let r = reached
        .get_mut(child)
        .ok_or(ValidateError::ChildOutOfRange { node, child, nodes })?;
    if *r {
        return Err(ValidateError::NodeReachedTwice { node: child });
    }
    *r = true;
    Ok(())
}

pub(crate) fn all_reached(reached: &[bool]) -> Result<(), ValidateError> {
    match reached.iter().position(|&r| !r) {
        Some(node) => Err(ValidateError::NodeUnreachable { node }),
        None => Ok(()),
    }
}

/// Validates a BVH2 over `count` primitives whose boxes `prim_bounds(p)` gives.
pub(crate) fn validate_bvh2(
    nodes: &[BvhNode],
    prims: &[u32],
    count: usize,
    prim_bounds: impl Fn(u32) -> Aabb,
) -> Result<(), ValidateError> {
    if nodes.is_empty() {
        return Err(ValidateError::NoRoot);
    }
    if prims.len() != count {
        return Err(ValidateError::PrimitiveCountMismatch {
            expected: count,
            found: prims.len(),
        });
    }
    let mut reached = vec![false; nodes.len()];
    reached[0] = true;
    let mut seen = Seen::new(count);
    let mut todo = vec![0usize];
    while let Some(i) = todo.pop() {
        let n = &nodes[i];
        let b = n.bounds();
        if n.is_leaf() {
            if n.count == 0 && !(i == 0 && count == 0) {
                return Err(ValidateError::EmptyLeaf { node: i });
            }
            let (first, end) = (
                n.left_or_first as usize,
                n.left_or_first as usize + n.count as usize,
            );
            if end > prims.len() {
                return Err(ValidateError::LeafRangeOutOfBounds {
                    node: i,
                    first,
                    end,
                    len: prims.len(),
                });
            }
            for (pos, &p) in prims[first..end].iter().enumerate() {
                seen.mark(first + pos, p)?;
                if !b.contains_box(&prim_bounds(p)) {
                    return Err(ValidateError::PrimitiveNotContained { node: i, prim: p });
                }
            }
        } else {
            let l = n.left_or_first as usize;
            for c in [l, l + 1] {
                reach(&mut reached, i, c)?;
                if !b.contains_box(&nodes[c].bounds()) {
                    return Err(ValidateError::ChildNotContained { node: i, child: c });
                }
                todo.push(c);
            }
        }
    }
    all_reached(&reached)?;
    seen.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BuildParams, Bvh};
    use prism_math::Vec3;

    #[test]
    fn corruptions_are_reported() {
        let b: Vec<Aabb> = (0..64)
            .map(|i| Aabb::new(Vec3::splat(i as f32), Vec3::splat(i as f32 + 0.5)))
            .collect();
        // Costly node visits: leaves of up to 4.
        let params = BuildParams {
            max_leaf_size: 4,
            traversal_cost: 100.0,
            ..Default::default()
        };
        let bvh = Bvh::build(&b, &params).unwrap();
        bvh.validate(&b).unwrap();
        let nodes = bvh.nodes().to_vec();
        let prims = bvh.prim_indices().to_vec();
        let check = |nodes: &[BvhNode], prims: &[u32]| {
            validate_bvh2(nodes, prims, b.len(), |p| b[p as usize])
        };

        // A primitive moved outside its leaf.
        let mut moved = b.clone();
        moved[prims[0] as usize] = Aabb::new(Vec3::splat(1000.0), Vec3::splat(1001.0));
        assert!(matches!(
            validate_bvh2(&nodes, &prims, b.len(), |p| moved[p as usize]),
            Err(ValidateError::PrimitiveNotContained { .. })
        ));
        // A primitive referenced twice.
        let big = nodes.iter().find(|n| n.count >= 2).unwrap().left_or_first as usize;
        let mut p2 = prims.clone();
        p2[big + 1] = p2[big];
        assert!(matches!(
            check(&nodes, &p2),
            Err(ValidateError::PrimitiveReferencedTwice { .. })
        ));
        // A child box that pokes out of its parent.
        let mut n2 = nodes.clone();
        n2[1].max[0] += 100.0;
        assert!(matches!(
            check(&n2, &prims),
            Err(ValidateError::ChildNotContained { node: 0, child: 1 })
        ));
        // A cycle.
        let mut n3 = nodes.clone();
        let l = n3[0].left_or_first as usize;
        let inner = (1..n3.len()).find(|&i| !n3[i].is_leaf()).unwrap();
        n3[inner].left_or_first = l as u32;
        assert!(matches!(
            check(&n3, &prims),
            Err(ValidateError::NodeReachedTwice { .. })
        ));
        // A leaf range past the end.
        let mut n4 = nodes.clone();
        let leaf = n4.iter().position(|n| n.count > 0).unwrap();
        n4[leaf].left_or_first = 1000;
        assert!(matches!(
            check(&n4, &prims),
            Err(ValidateError::LeafRangeOutOfBounds { .. })
        ));
        // A child index past the end.
        let mut n5 = nodes.clone();
        n5[0].left_or_first = 5000;
        assert!(matches!(
            check(&n5, &prims),
            Err(ValidateError::ChildOutOfRange { .. })
        ));
        // An empty leaf.
        let mut n6 = nodes.clone();
        n6[leaf].count = 0;
        n6[leaf].left_or_first = 0;
        assert!(check(&n6, &prims).is_err());
    }
}
