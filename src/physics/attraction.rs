//! Long-range van der Waals attraction with kernel H = 2h (docs/model.md §4, §10).
//!
//! Because p_L / rhoL^2 = -a for every particle, the attractive force is the
//! pair-potential form +2a sum_j m_j grad_i W_ij(H): it needs positions only,
//! so the long pass needs no density and no exchange of pass-1 fields.
//!   dv_i/dt += 2a m_j grad_i W_ij(H)
//!   du_i/dt += -a m_j v_ij . grad_i W_ij(H)

use crate::kernel::Kernel;
use crate::neighbors::{BlockSources, NeighborList, PairOncePlan};
use crate::particles::Particles;
use crate::threads::{write_blocks, RowBlocks};
use nalgebra::SVector;

/// Scene section `[attraction]`.
#[derive(Clone, Copy, Debug)]
pub struct Attraction {
    /// The vdW attraction parameter a.
    pub a: f64,
}

impl Attraction {
    pub const NAME: &'static str = "attraction";

    /// (acceleration, du/dt) of particle i from the sums over its neighbours
    /// S = sum_j m_j grad_i W_ij(H) and w = sum_j m_j v_ij . grad_i W_ij(H):
    /// the force pass sums first and scales once.
    #[inline]
    pub fn sums<const D: usize>(&self, grad_sum: &SVector<f64, D>, work_sum: f64) -> (SVector<f64, D>, f64) {
        (grad_sum * (2.0 * self.a), -self.a * work_sum)
    }

    /// One pair's term of the first sum that `sums` scales, m_j grad_i W_ij(H),
    /// for a pair at distance r < H (`row_sums` adds it for every neighbour,
    /// short and long part of the row alike); the mass goes into the kernel
    /// factor first, so the sum is the one the scaling factors out.
    #[inline]
    pub fn gradient_term<const D: usize>(
        long: &Kernel<D>,
        m_j: f64,
        x_ij: &SVector<f64, D>,
        r: f64,
    ) -> SVector<f64, D> {
        x_ij * Self::gradient_factor(long, m_j, r)
    }

    /// The scalar of `gradient_term`, m_j dW/dr(H) / r, for r < H.
    #[inline]
    pub fn gradient_factor<const D: usize>(long: &Kernel<D>, m_j: f64, r: f64) -> f64 {
        m_j * long.dwdr_over_r_inside(r)
    }

    /// The attraction's two sums (as `sums` takes them) of every row of
    /// `nl`, in row order, each pair computed once (docs/parallel.md, the
    /// determinism contract). The sums of row i are
    ///   S_i = (terms of its neighbours below it in the canonical order, in
    ///          that order) + (terms of those above it: its short part's,
    ///          then its long part's, each in list order),
    /// terms of pairs at r >= H left out. Row i computes the pair terms of
    /// its upper neighbours; each such pair's term seen from j is the same
    /// arithmetic with the signs of x_ij and v_ij flipped and m_i for m_j,
    /// so row i hands it to j's lower sum, exactly the term j would compute.
    /// The lower sum of a row therefore receives its terms in the canonical
    /// order of the rows below it: blocks take their rows in that order,
    /// and the particles outside a block (ghosts, other blocks' rows; in
    /// `plan`) give their terms at their place in it. A row's sums thus
    /// depend on the global particle set only, not on ranks, threads or
    /// storage order. Into `sums`, whose memory a run reuses.
    pub fn row_sums<const D: usize, const ENERGY: bool>(
        long: &Kernel<D>,
        nl: &NeighborList,
        plan: &PairOncePlan,
        blocks: &RowBlocks,
        p: &Particles<D>,
        sums: &mut Vec<(SVector<f64, D>, f64)>,
    ) {
        let uniform_mass = p.uniform_mass();
        // Every row is written below (each block's rows are its plan's rows).
        sums.clear();
        sums.resize(blocks.rows(), (SVector::zeros(), 0.0));
        // Each block writes its rows' sums in place: no per-block vectors
        // joined on one thread.
        write_blocks(blocks, &mut sums[..], |rows, out| {
            let k = blocks
                .blocks()
                .iter()
                .position(|b| *b == rows)
                .expect("a block of these rows");
            let part = &plan.blocks[k];
            match uniform_mass {
                Some(m) => Self::block_sums::<D, ENERGY>(long, nl, part, rows, p, |_| m, out),
                None => Self::block_sums::<D, ENERGY>(long, nl, part, rows, p, |j| p.mass[j], out),
            }
        });
    }

    /// `row_sums` of the block `rows` (one thread).
    #[inline(always)]
    fn block_sums<const D: usize, const ENERGY: bool>(
        long: &Kernel<D>,
        nl: &NeighborList,
        part: &BlockSources,
        rows: std::ops::Range<usize>,
        p: &Particles<D>,
        mass_of: impl Fn(usize) -> f64 + Copy,
        sums: &mut [(SVector<f64, D>, f64)],
    ) {
        let (base, len) = (rows.start, rows.len());
        debug_assert_eq!(sums.len(), len);
        // The lower sums of the block's rows, and one slot more where the
        // terms for particles outside the block go (never read): a select
        // of the slot instead of a branch per pair.
        let mut lower = LowerSums {
            base,
            grad: vec![SVector::<f64, D>::zeros(); len + 1],
            work: vec![0.0; len + 1],
        };
        let mut next_source = 0;
        for &i in &part.rows {
            let i = i as usize;
            let rank_i = nl.canonical[i];
            // The sources below row i first: their terms come before its own.
            while next_source < part.sources.len() && nl.canonical[part.sources[next_source] as usize] < rank_i {
                let g = part.sources[next_source] as usize;
                Self::add_source::<D, ENERGY>(long, part.targets_of(next_source), p, g, mass_of, &mut lower);
                next_source += 1;
            }
            let (short_upper, long_upper) = nl.upper(i);
            let (mut grad, mut work) = (SVector::<f64, D>::zeros(), 0.0);
            for list in [short_upper, long_upper] {
                Self::add_upper::<D, ENERGY>(long, list, p, i, mass_of, &mut lower, &mut grad, &mut work);
            }
            let slot = lower.slot(i);
            sums[slot] = (lower.grad[slot] + grad, lower.work[slot] + work);
        }
        debug_assert_eq!(next_source, part.sources.len(), "a source below a row of its block");
    }

    /// The terms of source g (a particle outside the block) into the lower
    /// sums of the block's rows `targets` above it: each row's own term,
    /// x_jg m_g dW/dr / r. In blocks of `LANES` as `add_upper`, for the
    /// same reasons. Threads cut the rows in the canonical order, so every
    /// pair across the cut is a source pair of the upper block: with a
    /// scalar loop here, the upper of two blocks of the 3D ball took 15 %
    /// longer than the lower (docs/performance.md).
    #[inline(always)]
    fn add_source<const D: usize, const ENERGY: bool>(
        long: &Kernel<D>,
        targets: &[u32],
        p: &Particles<D>,
        g: usize,
        mass_of: impl Fn(usize) -> f64,
        lower: &mut LowerSums<D>,
    ) {
        let long2 = long.h * long.h;
        let (xg, vg, m_g) = (p.position[g], p.velocity[g], mass_of(g));
        let blocks = targets.chunks_exact(LANES);
        let rest = blocks.remainder();
        for block in blocks {
            let mut x_jg = [[0.0f64; LANES]; D];
            for (k, &j) in block.iter().enumerate() {
                let xj = &p.position[j as usize];
                for d in 0..D {
                    x_jg[d][k] = xj[d] - xg[d];
                }
            }
            let mut r2 = [0.0f64; LANES];
            for axis in &x_jg {
                for k in 0..LANES {
                    r2[k] += axis[k] * axis[k];
                }
            }
            let r = r2.map(f64::sqrt);
            let dwdr_over_r = long.dwdr_over_r_of_block(&r);
            let mut factor = [0.0f64; LANES];
            for k in 0..LANES {
                factor[k] = if r2[k] < long2 { m_g * dwdr_over_r[k] } else { 0.0 };
            }
            for k in 0..LANES {
                let j = block[k] as usize;
                let term = SVector::<f64, D>::from_fn(|d, _| x_jg[d][k] * factor[k]);
                let slot = lower.slot(j);
                lower.grad[slot] += term;
                if ENERGY {
                    lower.work[slot] += Self::work_term(&(p.velocity[j] - vg), &term);
                }
            }
        }
        for &j in rest {
            let j = j as usize;
            let x_jg = p.position[j] - xg;
            let r2 = x_jg.norm_squared();
            if r2 >= long2 {
                continue;
            }
            let term = Self::gradient_term(long, m_g, &x_jg, r2.sqrt());
            let slot = lower.slot(j);
            lower.grad[slot] += term;
            if ENERGY {
                lower.work[slot] += Self::work_term(&(p.velocity[j] - vg), &term);
            }
        }
    }

    /// The terms of row i's upper neighbours `list` into its sums (in list
    /// order) and, seen from each neighbour j, into j's lower sum.
    ///
    /// Why in blocks of `LANES` pairs: the pair terms of a block are computed
    /// without a branch (a pair in the skin gets a zero factor), which the
    /// compiler turns into vector code (the square roots two or four at a
    /// time) and which spares the branch mispredictions of the pairs in the
    /// skin (a fifth of the row in 3D). The sums then take the terms one by
    /// one in list order. A zero term changes no sum: each starts at +0, a
    /// sum of floats that starts at +0 is never -0, so adding (or
    /// subtracting) +0 or -0 leaves its bits unchanged.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn add_upper<const D: usize, const ENERGY: bool>(
        long: &Kernel<D>,
        list: &[u32],
        p: &Particles<D>,
        i: usize,
        mass_of: impl Fn(usize) -> f64,
        lower: &mut LowerSums<D>,
        grad_sum: &mut SVector<f64, D>,
        work_sum: &mut f64,
    ) {
        let long2 = long.h * long.h;
        let (xi, vi, m_i) = (p.position[i], p.velocity[i], mass_of(i));
        let blocks = list.chunks_exact(LANES);
        let rest = blocks.remainder();
        for block in blocks {
            // Component by component, so that each line is one vector operation.
            let mut x_ij = [[0.0f64; LANES]; D];
            let mut mass = [0.0f64; LANES];
            for (k, &j) in block.iter().enumerate() {
                let xj = &p.position[j as usize];
                for d in 0..D {
                    x_ij[d][k] = xi[d] - xj[d];
                }
                mass[k] = mass_of(j as usize);
            }
            // r^2 summed over the axes in order, as `norm_squared` does.
            let mut r2 = [0.0f64; LANES];
            for axis in &x_ij {
                for k in 0..LANES {
                    r2[k] += axis[k] * axis[k];
                }
            }
            let r = r2.map(f64::sqrt);
            let dwdr_over_r = long.dwdr_over_r_of_block(&r);
            // The pair's factor seen from i (m_j) and from j (m_i).
            let (mut factor, mut back) = ([0.0f64; LANES], [0.0f64; LANES]);
            for k in 0..LANES {
                let inside = r2[k] < long2;
                factor[k] = if inside { mass[k] * dwdr_over_r[k] } else { 0.0 };
                back[k] = if inside { m_i * dwdr_over_r[k] } else { 0.0 };
            }
            for k in 0..LANES {
                let j = block[k] as usize;
                let term = SVector::<f64, D>::from_fn(|d, _| x_ij[d][k] * factor[k]);
                let back_term = SVector::<f64, D>::from_fn(|d, _| x_ij[d][k] * back[k]);
                *grad_sum += term;
                let slot = lower.slot(j);
                // j's term is x_ji m_i (...) = -(x_ij m_i (...)), bit for bit.
                lower.grad[slot] -= back_term;
                if ENERGY {
                    let v_ij = vi - p.velocity[j];
                    *work_sum += Self::work_term(&v_ij, &term);
                    // v_ji . (j's term): both factors' signs flip, the products do not.
                    lower.work[slot] += Self::work_term(&v_ij, &back_term);
                }
            }
        }
        for &j in rest {
            let j = j as usize;
            let x_ij = xi - p.position[j];
            let r2 = x_ij.norm_squared();
            if r2 >= long2 {
                continue;
            }
            let r = r2.sqrt();
            let term = Self::gradient_term(long, mass_of(j), &x_ij, r);
            let back_term = Self::gradient_term(long, m_i, &x_ij, r);
            *grad_sum += term;
            let slot = lower.slot(j);
            lower.grad[slot] -= back_term;
            if ENERGY {
                let v_ij = vi - p.velocity[j];
                *work_sum += Self::work_term(&v_ij, &term);
                lower.work[slot] += Self::work_term(&v_ij, &back_term);
            }
        }
    }

    /// The same pair's term of the second sum (energy mode only):
    /// v_ij . m_j grad_i W_ij(H), from its `gradient_term`.
    #[inline]
    pub fn work_term<const D: usize>(v_ij: &SVector<f64, D>, gradient_term: &SVector<f64, D>) -> f64 {
        v_ij.dot(gradient_term)
    }
}

/// Pairs per block of the block loops (`add_upper`, `add_source`).
const LANES: usize = 4;

/// The lower sums of one block's rows (`Attraction::row_sums`), with one
/// slot past the rows where terms for particles outside the block go.
struct LowerSums<const D: usize> {
    base: usize,
    grad: Vec<SVector<f64, D>>,
    work: Vec<f64>,
}

impl<const D: usize> LowerSums<D> {
    /// The slot of particle j: its row's, or the spare one past them.
    #[inline(always)]
    fn slot(&self, j: usize) -> usize {
        let rows = self.grad.len() - 1;
        let offset = j.wrapping_sub(self.base);
        if offset < rows {
            offset
        } else {
            rows
        }
    }
}
