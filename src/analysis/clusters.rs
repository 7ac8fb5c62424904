//! Connected fluid clusters: two particles are linked when closer than the
//! link length (`link_length`); a cluster is a connected component.

use super::grid::Grid;
use nalgebra::SVector;

/// The link length: h/2, 1.6 times the liquid's nearest-neighbour distance
/// (about 0.76 at T 0.4, h 2.5) and below its second-neighbour distance
/// (about 1.32), so a drop is one cluster while a gap of one missing row of
/// particles separates two (docs/analysis.md).
pub fn link_length(h: f64) -> f64 {
    0.5 * h
}

/// Clusters with at least this many particles are fragments (or the main
/// drop); smaller ones are lone, ejected particles.
pub const FRAGMENT_MIN: usize = 5;

/// The connected components of the points, largest first.
#[derive(Clone, Debug, PartialEq)]
pub struct Clustering {
    /// Per point, the index of its cluster in `members`.
    pub label: Vec<usize>,
    /// The points of each cluster, in ascending order; clusters by size,
    /// largest first (ties: by their smallest point).
    pub members: Vec<Vec<usize>>,
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Cluster `points` with links shorter than `link`.
pub fn clusters<const D: usize>(points: &[SVector<f64, D>], link: f64) -> Clustering {
    let grid = Grid::new(points, link);
    let mut parent: Vec<usize> = (0..points.len()).collect();
    for i in 0..points.len() {
        grid.for_each_within(i, link, |j, _| {
            if j > i {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        });
    }
    let mut by_root: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in 0..points.len() {
        let root = find(&mut parent, i);
        by_root.entry(root).or_default().push(i);
    }
    let mut members: Vec<Vec<usize>> = by_root.into_values().collect();
    members.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    let mut label = vec![0; points.len()];
    for (c, m) in members.iter().enumerate() {
        for &i in m {
            label[i] = c;
        }
    }
    Clustering { label, members }
}
