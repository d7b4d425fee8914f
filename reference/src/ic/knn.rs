//! Stage `ic/knn` (§3.6 phase 1): records as points in an auxiliary spatial structure for k-nearest and sphere
//! queries. A kiddo immutable k-d tree (any k-NN structure will do, says the issue; this one is tested against
//! brute force in `tests/ic_core/clamp.rs`), rebuilt per batch over all records.
use glam::Vec3;
use kiddo::{immutable::float::kdtree::ImmutableKdTree, SquaredEuclidean};

pub struct PointSet {
    tree: ImmutableKdTree<f32, u64, 3, 32>,
    pub points: Vec<Vec3>,
}

impl PointSet {
    pub fn new(points: Vec<Vec3>) -> PointSet {
        let arr: Vec<[f32; 3]> = points.iter().map(|p| p.to_array()).collect();
        PointSet { tree: ImmutableKdTree::new_from_slice(&arr), points }
    }

    /// The `k` nearest points to `p`, nearest first (ties broken by index), as (index, distance).
    pub fn nearest(&self, p: Vec3, k: usize) -> Vec<(u32, f32)> {
        if self.points.is_empty() || k == 0 {
            return vec![];
        }
        let mut v: Vec<(u32, f32)> = self
            .tree
            .nearest_n::<SquaredEuclidean>(&p.to_array(), std::num::NonZero::new(k.min(self.points.len())).unwrap())
            .into_iter()
            .map(|n| (n.item as u32, n.distance.sqrt()))
            .collect();
        v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        v
    }

    /// All points within distance `r` of `p` (inclusive), sorted by index.
    pub fn within(&self, p: Vec3, r: f32) -> Vec<(u32, f32)> {
        if self.points.is_empty() {
            return vec![];
        }
        let mut v: Vec<(u32, f32)> = self
            .tree
            .within_unsorted::<SquaredEuclidean>(&p.to_array(), r * r)
            .into_iter()
            .map(|n| (n.item as u32, n.distance.sqrt()))
            .collect();
        // the tree's f32 distances may round across the boundary; recheck exactly
        v.retain(|&(i, _)| (self.points[i as usize] - p).length() <= r);
        v.iter_mut().for_each(|x| x.1 = (self.points[x.0 as usize] - p).length());
        v.sort_by_key(|x| x.0);
        v
    }
}
