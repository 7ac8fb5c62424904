//! Long-range van der Waals attraction with kernel H = 2h (docs/model.md §4, §10).
//!
//! Because p_L / rhoL^2 = -a for every particle, the attractive force is the
//! pair-potential form +2a sum_j m_j grad_i W_ij(H): it needs positions only,
//! so the long pass needs no density and no exchange of pass-1 fields.
//!   dv_i/dt += 2a m_j grad_i W_ij(H)
//!   du_i/dt += -a m_j v_ij . grad_i W_ij(H)

use crate::kernel::Kernel;
use crate::particles::Particles;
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
    /// for a pair at distance r < H. The force pass adds it for every
    /// neighbour (short and long part of the row alike); the mass goes into
    /// the kernel factor first, so the sum is the one the scaling factors out.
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

    /// The attraction's two sums over `list`, the fluid row of particle i
    /// (its pairs within H + skin), added to `grad_sum` and `work_sum` in
    /// list order: the same bits as adding `gradient_term` and `work_term`
    /// pair by pair and skipping the pairs at r >= H.
    ///
    /// Why it is written in blocks of `LANES` pairs: the pair terms of a
    /// block are computed without a branch (a pair in the skin gets a zero
    /// factor), which the compiler turns into vector code (the square roots
    /// four or two at a time) and which spares the branch mispredictions of
    /// the pairs in the skin (a fifth of the row in 3D). The sums then
    /// take the terms one by one in list order. A zero term changes no sum:
    /// both start at +0 and a sum of floats that starts at +0 is never -0,
    /// so adding +0 or -0 leaves its bits unchanged.
    ///
    /// `uniform_mass`: the mass every particle has, when they all have the
    /// same (`Particles::uniform_mass`): the same number, without loading
    /// it for every pair.
    #[inline]
    pub fn add_row<const D: usize, const ENERGY: bool>(
        long: &Kernel<D>,
        list: &[u32],
        p: &Particles<D>,
        i: usize,
        uniform_mass: Option<f64>,
        grad_sum: &mut SVector<f64, D>,
        work_sum: &mut f64,
    ) {
        match uniform_mass {
            Some(m) => Self::add_row_with::<D, ENERGY>(long, list, p, i, |_| m, grad_sum, work_sum),
            None => Self::add_row_with::<D, ENERGY>(long, list, p, i, |j| p.mass[j], grad_sum, work_sum),
        }
    }

    #[inline(always)]
    fn add_row_with<const D: usize, const ENERGY: bool>(
        long: &Kernel<D>,
        list: &[u32],
        p: &Particles<D>,
        i: usize,
        mass_of: impl Fn(usize) -> f64,
        grad_sum: &mut SVector<f64, D>,
        work_sum: &mut f64,
    ) {
        const LANES: usize = 4;
        let long2 = long.h * long.h;
        let (xi, vi) = (p.position[i], p.velocity[i]);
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
            let mut factor = [0.0f64; LANES];
            for k in 0..LANES {
                factor[k] = if r2[k] < long2 { mass[k] * dwdr_over_r[k] } else { 0.0 };
            }
            for k in 0..LANES {
                let term = SVector::<f64, D>::from_fn(|d, _| x_ij[d][k] * factor[k]);
                *grad_sum += term;
                if ENERGY {
                    *work_sum += Self::work_term(&(vi - p.velocity[block[k] as usize]), &term);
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
            let term = Self::gradient_term(long, mass_of(j), &x_ij, r2.sqrt());
            *grad_sum += term;
            if ENERGY {
                *work_sum += Self::work_term(&(vi - p.velocity[j]), &term);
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
