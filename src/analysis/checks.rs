//! The run checks every stress test and study applies to a run's snapshots
//! (docs/analysis.md): fluid behind the wall (the wall the solver builds),
//! ids once in row order, constant rows, the densest fluid particle against
//! the pole 1/b, finite values.

use super::frame::Frame;
use crate::particles::Kind;
use crate::scene::wall::WallFootprint;
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Checks {
    /// The most fluid particles behind the wall in any snapshot.
    pub behind_wall_max: usize,
    /// Every snapshot holds ids 0..N-1 in row order.
    pub ids_once: bool,
    /// Every snapshot has the same number of rows.
    pub rows_constant: bool,
    /// The densest fluid particle of any snapshot, and the pole 1/b.
    pub max_density: f64,
    pub pole: f64,
    /// No NaN or infinity in positions, velocities or densities.
    pub finite: bool,
    #[serde(skip)]
    rows: Option<usize>,
}

/// Fluid particles behind the wall in one snapshot.
pub fn behind_wall<const D: usize>(frame: &Frame<D>, wall: &WallFootprint) -> usize {
    (0..frame.kind.len())
        .filter(|&i| frame.kind[i] == Kind::Fluid.code() && wall.behind(&frame.position[i]))
        .count()
}

impl Checks {
    pub fn new(pole: f64) -> Self {
        Self {
            behind_wall_max: 0,
            ids_once: true,
            rows_constant: true,
            max_density: f64::NEG_INFINITY,
            pole,
            finite: true,
            rows: None,
        }
    }

    pub fn add<const D: usize>(&mut self, frame: &Frame<D>, wall: Option<WallFootprint>) {
        if let Some(w) = wall {
            self.behind_wall_max = self.behind_wall_max.max(behind_wall(frame, &w));
        }
        self.ids_once &= frame.id.iter().enumerate().all(|(k, &id)| id == k as u64);
        let n = frame.id.len();
        self.rows_constant &= *self.rows.get_or_insert(n) == n;
        for i in (0..n).filter(|&i| frame.kind[i] == Kind::Fluid.code()) {
            // Written so that NaN fails the finite check and leaves max_density.
            self.max_density = self.max_density.max(frame.density[i]);
        }
        self.finite &= frame
            .position
            .iter()
            .chain(&frame.velocity)
            .all(|x| x.iter().all(|c| c.is_finite()))
            && frame.density.iter().all(|r| r.is_finite());
    }
}
