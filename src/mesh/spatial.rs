//! Nearest-neighbour queries on point sets: a thin wrapper over kiddo's k-d tree
//! so the rest of the crate speaks nalgebra points and `usize` indices.

use kiddo::{Eytzinger, FlatVec, KdTree, SquaredEuclidean};
use nalgebra::Point3;
use std::num::NonZeroUsize;

type Tree = KdTree<f64, u32, Eytzinger, FlatVec<f64, u32, 3, 32>, 3, 32>;

/// A static k-d tree over points; queries return indices into the original slice.
pub struct PointIndex {
    tree: Option<Tree>,
    len: usize,
}

impl PointIndex {
    /// Build the tree over `points` (may be empty).
    pub fn new(points: &[Point3<f64>]) -> PointIndex {
        let raw: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let tree = if raw.is_empty() {
            None
        } else {
            Tree::new_from_slice(&raw).ok()
        };
        PointIndex {
            tree,
            len: points.len(),
        }
    }

    /// Number of indexed points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no point is indexed.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The nearest point: `(index, distance)`.
    pub fn nearest(&self, p: &Point3<f64>) -> Option<(usize, f64)> {
        let tree = self.tree.as_ref()?;
        let r = tree
            .query(&[p.x, p.y, p.z])
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        Some((r.item as usize, r.distance.max(0.0).sqrt()))
    }

    /// The `k` nearest points, nearest first: `(index, distance)`.
    pub fn nearest_n(&self, p: &Point3<f64>, k: usize) -> Vec<(usize, f64)> {
        let (Some(tree), Some(k)) = (self.tree.as_ref(), NonZeroUsize::new(k)) else {
            return Vec::new();
        };
        tree.query(&[p.x, p.y, p.z])
            .nearest_n::<SquaredEuclidean<f64>>(k)
            .execute()
            .into_iter()
            .map(|n| (n.item as usize, n.distance.max(0.0).sqrt()))
            .collect()
    }

    /// All points within `radius` (unsorted): indices.
    pub fn within(&self, p: &Point3<f64>, radius: f64) -> Vec<usize> {
        let Some(tree) = self.tree.as_ref() else {
            return Vec::new();
        };
        tree.query(&[p.x, p.y, p.z])
            .within::<SquaredEuclidean<f64>>(radius * radius)
            .unsorted()
            .execute()
            .iter()
            .map(|n| n.item as usize)
            .collect()
    }
}
