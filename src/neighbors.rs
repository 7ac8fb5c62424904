//! Cell lists on a GLOBAL grid with a canonical neighbour order.
//!
//! The determinism contract (docs/parallel.md) needs every rank to visit the
//! neighbours of a particle in the same order whatever the decomposition:
//! cells of a grid anchored at a global origin are visited in a fixed stencil
//! order, and particles inside a cell in global-id order. The order therefore
//! depends only on the global particle set, never on storage order or ranks.
//!
//! For each owned fluid particle the list holds, in that order, first the fluid
//! neighbours inside the short radius h, then the fluid neighbours in
//! h <= r < H (only when a long-range effect is on), and separately the wall
//! particles inside the wall core radius.
//!
//! With a skin s the list is built with every radius grown by s and kept
//! while no particle has moved s/2: the short part then holds every pair
//! that can come within h, and the physics loops test the true radius. A
//! pair of the long part can never come within h (it would have to close
//! the gap of s).

use crate::particles::{Kind, Particles};
use crate::threads::{map_blocks, RowBlocks};
use nalgebra::SVector;

/// Cells per largest cutoff: the stencil reaches this many cells each way.
const CELLS_PER_CUTOFF: i64 = 2;

/// Interaction radii the active effects need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cutoffs {
    /// Short kernel support h.
    pub short: f64,
    /// Long kernel support H, or None when no effect needs it.
    pub long: Option<f64>,
    /// Wall core radius sigma, or None without a wall.
    pub wall: Option<f64>,
}

impl Cutoffs {
    /// The largest radius: cell size and halo width.
    pub fn max(&self) -> f64 {
        let mut r = self.short;
        if let Some(l) = self.long {
            r = r.max(l);
        }
        if let Some(w) = self.wall {
            r = r.max(w);
        }
        r
    }

    /// The radius of a row's fluid neighbours: H, or h without long-range
    /// effects (the wall's radius is for the wall part of the row).
    pub fn fluid(&self) -> f64 {
        self.long.unwrap_or(self.short).max(self.short)
    }

    /// Every radius grown by a neighbour-list skin.
    pub fn widened(&self, skin: f64) -> Self {
        Self {
            short: self.short + skin,
            long: self.long.map(|l| l + skin),
            wall: self.wall.map(|w| w + skin),
        }
    }
}

/// Neighbour lists in compressed rows, indexed by owned particle index.
///
/// The rows live in segments, one per thread of the build (a block of
/// cells each): row i is `fluid[segment[i]][start[i]..end[i]]`. Joining the
/// segments into one array was a serial copy of the whole list at every
/// rebuild (a fifth of a 2D build on 2 threads); a row never spans two.
#[derive(Clone, Debug, Default)]
pub struct NeighborList {
    /// The segment holding row i (its fluid and its wall part alike).
    pub segment: Vec<u16>,
    /// Row of particle i in its segment: `fluid[segment[i]][start[i]..end[i]]`.
    /// Rows are filled cell by cell, so row i+1 need not follow row i.
    pub start: Vec<u32>,
    pub end: Vec<u32>,
    /// End of the short part of row i (`start[i]..short_end[i]` has r < h).
    pub short_end: Vec<u32>,
    /// Where the neighbours above particle i in the canonical order begin
    /// in its short part (`short_upper[i]..short_end[i]`) and in its long
    /// part (`long_upper[i]..end[i]`): each part is in that order, so the
    /// neighbours below i come first in both.
    pub short_upper: Vec<u32>,
    pub long_upper: Vec<u32>,
    /// The position of every particle (owned and ghosts) in the canonical
    /// order of this build: (cell of the global grid, last axis slowest;
    /// global id). Positions of two particles compare as on any rank.
    pub canonical: Vec<u32>,
    pub fluid: Vec<Vec<u32>>,
    pub wall_start: Vec<u32>,
    pub wall_end: Vec<u32>,
    pub wall: Vec<Vec<u32>>,
    /// Number of (i, j) entries visited, for performance reports.
    pub pairs: u64,
}

impl NeighborList {
    /// Fluid neighbours with r < h.
    #[inline]
    pub fn short(&self, i: usize) -> &[u32] {
        &self.fluid[self.segment[i] as usize][self.start[i] as usize..self.short_end[i] as usize]
    }

    /// All fluid neighbours (r < H, or r < h without long-range effects);
    /// the short ones come first.
    #[inline]
    pub fn all(&self, i: usize) -> &[u32] {
        &self.fluid[self.segment[i] as usize][self.start[i] as usize..self.end[i] as usize]
    }

    /// The neighbours of row i above it in the canonical order: those of
    /// its short part, then those of its long part, each in list order.
    #[inline]
    pub fn upper(&self, i: usize) -> (&[u32], &[u32]) {
        let seg = &self.fluid[self.segment[i] as usize];
        (
            &seg[self.short_upper[i] as usize..self.short_end[i] as usize],
            &seg[self.long_upper[i] as usize..self.end[i] as usize],
        )
    }

    /// The neighbours of row i below it in the canonical order: those of
    /// its short part, then those of its long part (each in that order).
    #[inline]
    pub fn lower(&self, i: usize) -> (&[u32], &[u32]) {
        let seg = &self.fluid[self.segment[i] as usize];
        (
            &seg[self.start[i] as usize..self.short_upper[i] as usize],
            &seg[self.short_end[i] as usize..self.long_upper[i] as usize],
        )
    }

    /// Wall particles within the wall core radius.
    #[inline]
    pub fn walls(&self, i: usize) -> &[u32] {
        &self.wall[self.segment[i] as usize][self.wall_start[i] as usize..self.wall_end[i] as usize]
    }

    /// The entries of row i (fluid and wall): its work in the passes.
    #[inline]
    pub fn row_len(&self, i: usize) -> u32 {
        self.end[i] - self.start[i] + self.wall_end[i] - self.wall_start[i]
    }
}

/// Integer cell coordinates of a position on the global grid.
#[inline]
fn cell_of<const D: usize>(x: &SVector<f64, D>, origin: &SVector<f64, D>, inv_cell: f64) -> [i64; D] {
    let mut c = [0i64; D];
    for d in 0..D {
        c[d] = ((x[d] - origin[d]) * inv_cell).floor() as i64;
    }
    c
}

/// The owned particles in cell order (cells of the neighbour grid, last axis
/// slowest; global id inside a cell): stored this way, the neighbours of a
/// particle sit in a few contiguous runs of memory.
pub fn cell_order<const D: usize>(particles: &Particles<D>, cutoffs: &Cutoffs, origin: &SVector<f64, D>) -> Vec<usize> {
    let inv_cell = CELLS_PER_CUTOFF as f64 / cutoffs.max();
    let mut keys: Vec<([i64; D], u64, usize)> = (0..particles.n_owned)
        .map(|k| {
            let mut c = cell_of(&particles.position[k], origin, inv_cell);
            c.reverse();
            (c, particles.id[k], k)
        })
        .collect();
    keys.sort_unstable();
    keys.into_iter().map(|k| k.2).collect()
}

/// Build the lists for all owned fluid particles, searching owned + ghosts,
/// on `threads` threads (the same rows for any count).
///
/// `origin` is the global grid anchor (the domain's lower corner) so that every
/// rank uses the same cells.
pub fn build<const D: usize>(
    particles: &Particles<D>,
    cutoffs: &Cutoffs,
    origin: &SVector<f64, D>,
    threads: usize,
) -> NeighborList {
    rebuild(NeighborList::default(), particles, cutoffs, origin, threads)
}

/// `build`, filling the segments of the `old` list again: their memory is
/// already mapped, so the threads do not take page faults (which the kernel
/// serialises within a process) as the rows grow, and the peak memory stays
/// that of one list.
pub fn rebuild<const D: usize>(
    old: NeighborList,
    particles: &Particles<D>,
    cutoffs: &Cutoffs,
    origin: &SVector<f64, D>,
    threads: usize,
) -> NeighborList {
    let n_all = particles.len();
    let n_owned = particles.n_owned;
    // Cells of half the largest cutoff with a 5^D stencil scan 31 % (2D) and
    // 42 % (3D) fewer candidates than cutoff-sized cells with a 3^D stencil.
    let cell = cutoffs.max() / CELLS_PER_CUTOFF as f64;
    let inv_cell = 1.0 / cell;

    // Cell coordinates and their bounding box.
    let cells: Vec<[i64; D]> = particles
        .position
        .iter()
        .map(|x| cell_of(x, origin, inv_cell))
        .collect();
    let mut lo = [i64::MAX; D];
    let mut hi = [i64::MIN; D];
    for c in &cells {
        for d in 0..D {
            lo[d] = lo[d].min(c[d]);
            hi[d] = hi[d].max(c[d]);
        }
    }
    // Linear key with padding cells on each side, so stencil keys never wrap.
    let mut extent = [0u64; D];
    for d in 0..D {
        extent[d] = if n_all == 0 {
            1
        } else {
            (hi[d] - lo[d] + 1 + 2 * CELLS_PER_CUTOFF) as u64
        };
    }
    let key_of = |c: &[i64; D]| -> u64 {
        let mut key = 0u64;
        for d in (0..D).rev() {
            key = key * extent[d] + (c[d] - lo[d] + CELLS_PER_CUTOFF) as u64;
        }
        key
    };

    // Sort by (cell key, global id): the canonical order inside each cell.
    let mut order: Vec<(u64, u64, u32)> = (0..n_all)
        .map(|k| (key_of(&cells[k]), particles.id[k], k as u32))
        .collect();
    order.sort_unstable();
    // Occupied cells as runs of `order`: (key, first, last + 1).
    let mut runs: Vec<(u64, usize, usize)> = Vec::new();
    for (k, o) in order.iter().enumerate() {
        match runs.last_mut() {
            Some(run) if run.0 == o.0 => run.2 = k + 1,
            _ => runs.push((o.0, k, k + 1)),
        }
    }
    let range_of = |key: u64| -> (usize, usize) {
        match runs.binary_search_by_key(&key, |r| r.0) {
            Ok(c) => (runs[c].1, runs[c].2),
            Err(_) => (0, 0),
        }
    };

    // Stencil offsets in fixed order (first axis fastest), (2k+1)^D cells.
    let width = (2 * CELLS_PER_CUTOFF + 1) as usize;
    let stencil: Vec<[i64; D]> = (0..width.pow(D as u32))
        .map(|s| {
            let mut off = [0i64; D];
            let mut rest = s;
            for o in off.iter_mut() {
                *o = (rest % width) as i64 - CELLS_PER_CUTOFF;
                rest /= width;
            }
            off
        })
        .collect();

    let radii = SquaredRadii {
        short: cutoffs.short * cutoffs.short,
        long: cutoffs.long.map(|l| l * l),
        wall: cutoffs.wall.map(|w| w * w),
    };
    let grid = Grid {
        particles,
        cells: &cells,
        order: &order,
        runs: &runs,
        stencil: &stencil,
        radii,
    };
    // The occupied cells in blocks of about equal counts of rows (owned
    // fluid particles; cells of ghosts alone have none), one per thread.
    // Each block's rows are filled as one thread would fill them, into a
    // segment of its own.
    let rows_in = |c: usize| {
        let (_, first, last) = runs[c];
        order[first..last]
            .iter()
            .filter(|o| (o.2 as usize) < n_owned && particles.kind[o.2 as usize] == Kind::Fluid)
            .count() as u64
    };
    let cell_blocks = RowBlocks::balanced(threads.min(usize::from(u16::MAX)), runs.len(), rows_in);
    let mut recycled: Vec<std::sync::Mutex<RowsOfCells>> = Vec::with_capacity(cell_blocks.threads());
    let (mut old_fluid, mut old_wall) = (old.fluid.into_iter(), old.wall.into_iter());
    for _ in 0..cell_blocks.threads() {
        let mut fluid = old_fluid.next().unwrap_or_default();
        let mut wall = old_wall.next().unwrap_or_default();
        fluid.clear();
        wall.clear();
        recycled.push(std::sync::Mutex::new(RowsOfCells {
            rows: Vec::new(),
            fluid,
            wall,
        }));
    }
    // Segments the old list had beyond this build's threads are freed here.
    drop((old_fluid, old_wall));
    let block_of = |cells: &std::ops::Range<usize>| {
        cell_blocks
            .blocks()
            .iter()
            .position(|b| b.start == cells.start)
            .expect("a block of this build")
    };
    let parts = map_blocks(&cell_blocks, |cells| {
        let mut part = std::mem::take(&mut *recycled[block_of(&cells)].lock().expect("one thread per block"));
        grid.fill_rows(cells, &key_of, &range_of, &mut part);
        part
    });
    let mut list = NeighborList {
        segment: old.segment,
        start: old.start,
        end: old.end,
        short_end: old.short_end,
        short_upper: old.short_upper,
        long_upper: old.long_upper,
        canonical: old.canonical,
        wall_start: old.wall_start,
        wall_end: old.wall_end,
        ..Default::default()
    };
    for v in [
        &mut list.start,
        &mut list.end,
        &mut list.short_end,
        &mut list.short_upper,
        &mut list.long_upper,
        &mut list.wall_start,
        &mut list.wall_end,
    ] {
        v.clear();
        v.resize(n_owned, 0);
    }
    list.segment.clear();
    list.segment.resize(n_owned, 0);
    list.canonical.clear();
    list.canonical.resize(n_all, 0);
    for (k, o) in order.iter().enumerate() {
        list.canonical[o.2 as usize] = k as u32;
    }
    for (k, part) in parts.into_iter().enumerate() {
        for row in &part.rows {
            let i = row.i as usize;
            list.segment[i] = k as u16;
            list.start[i] = row.start;
            list.short_end[i] = row.short_end;
            list.short_upper[i] = row.short_upper;
            list.long_upper[i] = row.long_upper;
            list.end[i] = row.end;
            list.wall_start[i] = row.wall_start;
            list.wall_end[i] = row.wall_end;
        }
        list.pairs += (part.fluid.len() + part.wall.len()) as u64;
        list.fluid.push(part.fluid);
        list.wall.push(part.wall);
    }
    list
}

/// What a pass that takes each pair once (`physics::attraction`) needs
/// besides the list: for every block of rows (one per thread), its rows in
/// the canonical order, and the particles outside the block that are below
/// some of its rows in that order (ghosts, or rows of other blocks), each
/// with those rows. A pair inside a block is computed once, by its lower
/// row; a pair across the block's edge is computed by both sides.
#[derive(Clone, Debug, Default)]
pub struct PairOncePlan {
    pub blocks: Vec<BlockSources>,
}

/// One block's part of a `PairOncePlan`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BlockSources {
    /// The block's rows, in the canonical order.
    pub rows: Vec<u32>,
    /// The particles outside the block below some of its rows, in the
    /// canonical order; source k reaches `targets[targets_end[k-1]..targets_end[k]]`.
    pub sources: Vec<u32>,
    pub targets_end: Vec<u32>,
    pub targets: Vec<u32>,
}

impl BlockSources {
    /// The rows of the block that source k is below.
    #[inline]
    pub fn targets_of(&self, k: usize) -> &[u32] {
        let start = if k == 0 { 0 } else { self.targets_end[k - 1] as usize };
        &self.targets[start..self.targets_end[k] as usize]
    }
}

impl PairOncePlan {
    /// The plan of list `nl` with its rows in `blocks` (made on their threads).
    pub fn new(nl: &NeighborList, blocks: &RowBlocks) -> Self {
        let parts = map_blocks(blocks, |rows| {
            let mut own: Vec<u32> = rows.clone().map(|i| i as u32).collect();
            own.sort_unstable_by_key(|&i| nl.canonical[i as usize]);
            // (canonical position of the source, source, row), sorted.
            let mut pairs: Vec<(u32, u32, u32)> = Vec::new();
            for j in rows.clone() {
                let (short, long) = nl.lower(j);
                for &i in short.iter().chain(long) {
                    if !rows.contains(&(i as usize)) {
                        pairs.push((nl.canonical[i as usize], i, j as u32));
                    }
                }
            }
            pairs.sort_unstable();
            let mut part = BlockSources {
                rows: own,
                ..Default::default()
            };
            for (k, &(_, i, j)) in pairs.iter().enumerate() {
                if k == 0 || pairs[k - 1].1 != i {
                    if k > 0 {
                        part.targets_end.push(k as u32);
                    }
                    part.sources.push(i);
                }
                part.targets.push(j);
            }
            if !pairs.is_empty() {
                part.targets_end.push(pairs.len() as u32);
            }
            part
        });
        Self { blocks: parts }
    }

    /// The pair terms one attraction pass computes with this plan: every
    /// row's upper entries and every source's targets. A pair inside a
    /// block counts once, a pair across a block's edge or with a ghost once
    /// on each side (what the scaling model prices, docs/scaling.md).
    pub fn pair_terms(&self, nl: &NeighborList) -> u64 {
        self.blocks
            .iter()
            .map(|b| {
                let upper: usize = b
                    .rows
                    .iter()
                    .map(|&i| {
                        let (short, long) = nl.upper(i as usize);
                        short.len() + long.len()
                    })
                    .sum();
                (upper + b.targets.len()) as u64
            })
            .sum()
    }
}

/// The squared search radii of a build.
#[derive(Clone, Copy)]
struct SquaredRadii {
    short: f64,
    long: Option<f64>,
    wall: Option<f64>,
}

/// One build's sorted particles and cells, shared read-only by its threads.
struct Grid<'a, const D: usize> {
    particles: &'a Particles<D>,
    /// Cell coordinates of every particle (owned and ghosts).
    cells: &'a [[i64; D]],
    /// (cell key, global id, index), sorted: the canonical order.
    order: &'a [(u64, u64, u32)],
    /// Occupied cells as runs of `order`: (key, first, last + 1).
    runs: &'a [(u64, usize, usize)],
    stencil: &'a [[i64; D]],
    radii: SquaredRadii,
}

/// Where row i lies in its block's arrays.
struct RowSpan {
    i: u32,
    start: u32,
    short_end: u32,
    short_upper: u32,
    long_upper: u32,
    end: u32,
    wall_start: u32,
    wall_end: u32,
}

/// The rows of a block of cells, with offsets into its own arrays.
#[derive(Default)]
struct RowsOfCells {
    rows: Vec<RowSpan>,
    fluid: Vec<u32>,
    wall: Vec<u32>,
}

impl<const D: usize> Grid<'_, D> {
    /// The rows of the owned fluid particles in cells `cells` (indices into
    /// `runs`), cell by cell: the stencil's ranges are looked up once per
    /// occupied cell.
    fn fill_rows(
        &self,
        cells: std::ops::Range<usize>,
        key_of: &(impl Fn(&[i64; D]) -> u64 + Sync),
        range_of: &(impl Fn(u64) -> (usize, usize) + Sync),
        out: &mut RowsOfCells,
    ) {
        let particles = self.particles;
        let n_owned = particles.n_owned;
        let radii = self.radii;
        let mut long_scratch: Vec<u32> = Vec::new();
        let mut ranges: Vec<(usize, usize)> = Vec::with_capacity(self.stencil.len());
        for &(_, first, last) in &self.runs[cells] {
            let ci = self.cells[self.order[first].2 as usize];
            ranges.clear();
            for off in self.stencil {
                let mut c = ci;
                for d in 0..D {
                    c[d] += off[d];
                }
                ranges.push(range_of(key_of(&c)));
            }
            for (rank_i, &(_, _, i)) in (first..).zip(&self.order[first..last]) {
                let i = i as usize;
                // Rows exist for owned fluid particles only; the rest stay empty.
                if i >= n_owned || particles.kind[i] != Kind::Fluid {
                    continue;
                }
                let xi = particles.position[i];
                let start = out.fluid.len() as u32;
                let wall_start = out.wall.len() as u32;
                long_scratch.clear();
                // Entries below i in the canonical order (the stencil and
                // the cells' runs visit it in that order).
                let (mut short_below, mut long_below) = (0u32, 0u32);
                for &(a, b) in &ranges {
                    for (rank_j, &(_, _, j)) in (a..).zip(&self.order[a..b]) {
                        let j = j as usize;
                        if j == i {
                            continue;
                        }
                        let r2 = (particles.position[j] - xi).norm_squared();
                        let below = u32::from(rank_j < rank_i);
                        match particles.kind[j] {
                            Kind::Fluid => {
                                if r2 < radii.short {
                                    out.fluid.push(j as u32);
                                    short_below += below;
                                } else if let Some(l2) = radii.long {
                                    if r2 < l2 {
                                        long_scratch.push(j as u32);
                                        long_below += below;
                                    }
                                }
                            }
                            Kind::Wall => {
                                if let Some(w2) = radii.wall {
                                    if r2 < w2 {
                                        out.wall.push(j as u32);
                                    }
                                }
                            }
                            Kind::Excluded => {}
                        }
                    }
                }
                let short_end = out.fluid.len() as u32;
                out.fluid.extend_from_slice(&long_scratch);
                out.rows.push(RowSpan {
                    i: i as u32,
                    start,
                    short_end,
                    short_upper: start + short_below,
                    long_upper: short_end + long_below,
                    end: out.fluid.len() as u32,
                    wall_start,
                    wall_end: out.wall.len() as u32,
                });
            }
        }
    }
}
