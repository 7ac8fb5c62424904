//! The pair terms are antisymmetric bit for bit (force on i from j is minus
//! the force on j from i), so the momentum sum cancels to round-off.

use dropmpi::kernel::Kernel;
use dropmpi::physics::artificial_viscosity::ArtificialViscosity;
use dropmpi::physics::attraction::Attraction;
use dropmpi::physics::core::HooverCore;
use dropmpi::physics::pressure::{isotropic_pair, tensor_pair};
use nalgebra::{SMatrix, SVector};

use crate::support::Lcg;

fn bits<const D: usize>(v: &SVector<f64, D>) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn pair_antisymmetry<const D: usize>(seed: u64) {
    let mut rng = Lcg::new(seed);
    let short = Kernel::<D>::lucy(2.5);
    let long = Kernel::<D>::lucy(5.0);
    let attraction = Attraction { a: 2.0 };
    let core = HooverCore {
        strength: 1.5,
        range: 0.7,
    };
    let av = ArtificialViscosity { beta: 1.0 };
    let (mut n_av, mut n_core) = (0, 0);
    for _ in 0..2000 {
        let xi = rng.vector::<D>(-20.0, 20.0);
        let xj = xi + rng.in_ball::<D>(2.5);
        let vi = rng.vector::<D>(-1.0, 1.0);
        let vj = rng.vector::<D>(-1.0, 1.0);
        let (x_ij, x_ji) = (xi - xj, xj - xi);
        let (v_ij, v_ji) = (vi - vj, vj - vi);
        let (r2_ij, r2_ji) = (x_ij.norm_squared(), x_ji.norm_squared());
        let g_ij = x_ij * short.dwdr_over_r(r2_ij.sqrt());
        let g_ji = x_ji * short.dwdr_over_r(r2_ji.sqrt());
        assert_eq!(bits(&g_ij), bits(&(-g_ji)), "grad W is not antisymmetric");
        let (rho_i, rho_j) = (rng.range(1.4, 1.9), rng.range(1.4, 1.9));

        // Artificial viscosity: symmetric exactly.
        let pi_ij = av.pair(2.5, &v_ij, &x_ij, r2_ij, rho_i, rho_j);
        let pi_ji = av.pair(2.5, &v_ji, &x_ji, r2_ji, rho_j, rho_i);
        assert_eq!(pi_ij.to_bits(), pi_ji.to_bits(), "Pi_ij {pi_ij:e} != Pi_ji {pi_ji:e}");
        if pi_ij > 0.0 {
            n_av += 1;
        }

        // Isotropic pressure pair.
        let (s_i, s_j) = (rng.range(0.5, 3.0), rng.range(0.5, 3.0));
        let (a_ij, du_ij) = isotropic_pair(s_i, s_j, pi_ij, &v_ij, &g_ij);
        let (a_ji, du_ji) = isotropic_pair(s_j, s_i, pi_ji, &v_ji, &g_ji);
        assert_eq!(
            bits(&a_ij),
            bits(&(-a_ji)),
            "isotropic_pair: a_ij {a_ij:?} != -a_ji {a_ji:?}"
        );
        assert_eq!(du_ij.to_bits(), du_ji.to_bits(), "isotropic_pair: du_ij != du_ji");

        // Tensor pressure pair.
        let st_i = SMatrix::<f64, D, D>::from_fn(|_, _| rng.range(-1.0, 3.0));
        let st_j = SMatrix::<f64, D, D>::from_fn(|_, _| rng.range(-1.0, 3.0));
        let (t_ij, tu_ij) = tensor_pair(&st_i, &st_j, pi_ij, &v_ij, &g_ij);
        let (t_ji, tu_ji) = tensor_pair(&st_j, &st_i, pi_ji, &v_ji, &g_ji);
        assert_eq!(
            bits(&t_ij),
            bits(&(-t_ji)),
            "tensor_pair: a_ij {t_ij:?} != -a_ji {t_ji:?}"
        );
        assert_eq!(tu_ij.to_bits(), tu_ji.to_bits(), "tensor_pair: du_ij != du_ji");

        // Attraction with the long kernel (pairs up to H): the terms the
        // force loop adds (`Attraction::gradient_term`, `work_term`), equal masses, then the
        // scaling it applies once (`Attraction::sums`).
        let xk = xi + rng.in_ball::<D>(5.0);
        let (y_ik, y_ki) = (xi - xk, xk - xi);
        let m = 0.6;
        let g_ik = Attraction::gradient_term(&long, m, &y_ik, y_ik.norm());
        let g_ki = Attraction::gradient_term(&long, m, &y_ki, y_ki.norm());
        let (w_ik, w_ki) = (Attraction::work_term(&v_ij, &g_ik), Attraction::work_term(&v_ji, &g_ki));
        assert_eq!(
            bits(&g_ik),
            bits(&(-g_ki)),
            "Attraction::gradient_term not antisymmetric"
        );
        assert_eq!(w_ik.to_bits(), w_ki.to_bits(), "Attraction::work_term not symmetric");
        let (l_ik, lu_ik) = attraction.sums(&g_ik, w_ik);
        let (l_ki, lu_ki) = attraction.sums(&g_ki, w_ki);
        assert_eq!(bits(&l_ik), bits(&(-l_ki)), "Attraction::sums not antisymmetric");
        assert_eq!(lu_ik.to_bits(), lu_ki.to_bits(), "Attraction::sums du not symmetric");
        if y_ik.norm() < 5.0 {
            assert!(g_ik.norm() > 0.0, "a pair inside H has a nonzero attraction term");
        }

        // Hoover core inside its range.
        let xc = xi + rng.in_ball::<D>(0.7);
        let (c_ic, c_ci) = (xi - xc, xc - xi);
        let f_ic = core.force(&c_ic, c_ic.norm_squared());
        let f_ci = core.force(&c_ci, c_ci.norm_squared());
        assert_eq!(bits(&f_ic), bits(&(-f_ci)), "HooverCore::force not antisymmetric");
        if f_ic.norm() > 0.0 {
            n_core += 1;
        }
    }
    println!("{D}D: 2000 random pairs antisymmetric bit for bit; {n_av} approaching (Pi > 0), {n_core} core pairs with force");
    assert!(
        n_av > 500,
        "too few approaching pairs exercised the artificial viscosity: {n_av}"
    );
    assert!(n_core > 1900, "too few core pairs with a non-zero force: {n_core}");
}

#[test]
fn pair_terms_antisymmetric_bit_for_bit() {
    pair_antisymmetry::<2>(11);
    pair_antisymmetry::<3>(12);
}

/// The attraction's sums of one row by the contract, pair by pair and in
/// one thread (the scalar path `Attraction::row_sums` must equal): the
/// terms of the neighbours below i in the canonical order, in that order,
/// plus those above it, short part then long part in list order; pairs at
/// r >= H left out.
fn attraction_sums_by_the_contract<const D: usize>(
    long: &Kernel<D>,
    nl: &dropmpi::neighbors::NeighborList,
    p: &dropmpi::particles::Particles<D>,
    i: usize,
) -> (SVector<f64, D>, f64) {
    let term = |j: usize| {
        let x_ij = p.position[i] - p.position[j];
        let r2 = x_ij.norm_squared();
        (r2 < long.h * long.h).then(|| {
            let g = Attraction::gradient_term(long, p.mass[j], &x_ij, r2.sqrt());
            (g, Attraction::work_term(&(p.velocity[i] - p.velocity[j]), &g))
        })
    };
    let sum = |entries: &[u32]| {
        let (mut grad, mut work) = (SVector::<f64, D>::zeros(), 0.0);
        for &j in entries {
            if let Some((g, w)) = term(j as usize) {
                grad += g;
                work += w;
            }
        }
        (grad, work)
    };
    let (short_lower, long_lower) = nl.lower(i);
    let mut lower: Vec<u32> = short_lower.iter().chain(long_lower).copied().collect();
    lower.sort_by_key(|&j| nl.canonical[j as usize]);
    let (short_upper, long_upper) = nl.upper(i);
    let upper: Vec<u32> = short_upper.iter().chain(long_upper).copied().collect();
    let (grad_lower, work_lower) = sum(&lower);
    let (grad_upper, work_upper) = sum(&upper);
    (grad_lower + grad_upper, work_lower + work_upper)
}

/// `Attraction::row_sums`, each pair once with the terms handed to the
/// lower row, against the contract computed row by row: the same bits for
/// every row, on 1, 2 and 3 threads, with ghosts (no rows, reached only as
/// neighbours), wall particles, both kernel shapes, both modes, uniform
/// and random masses.
fn attraction_sums_match_the_contract<const D: usize>(seed: u64) {
    use dropmpi::kernel::KernelShape;
    use dropmpi::neighbors::{self, Cutoffs, PairOncePlan};
    use dropmpi::particles::{Kind, Particles};
    use dropmpi::threads::RowBlocks;
    let mut rng = Lcg::new(seed);
    let n = if D == 2 { 700 } else { 1500 };
    for shape in [KernelShape::Lucy, KernelShape::Wendland] {
        for uniform in [true, false] {
            let long = Kernel::<D>::new(shape, 5.0);
            let mut p = Particles::<D>::default();
            let extent = if D == 2 { 14.0 } else { 7.0 };
            for id in 0..n as u64 {
                let kind = if id % 29 == 0 { Kind::Wall } else { Kind::Fluid };
                let mass = if uniform { 1.25 } else { rng.range(0.5, 1.5) };
                let x = rng.vector::<D>(-extent, extent);
                p.push(id, kind, 0, mass, x, rng.vector::<D>(-1.0, 1.0), 0.0);
            }
            // Ghosts: a layer beside the owned box, ids interleaved with the owned ones' cells.
            for id in 0..(n as u64 / 5) {
                let mut x = rng.vector::<D>(-extent, extent);
                x[0] = extent + rng.range(0.0, 5.4);
                let mass = if uniform { 1.25 } else { rng.range(0.5, 1.5) };
                p.push_ghost(n as u64 + id, Kind::Fluid, mass, x, rng.vector::<D>(-1.0, 1.0));
            }
            assert_eq!(p.uniform_mass().is_some(), uniform);
            let cutoffs = Cutoffs {
                short: 2.5,
                long: Some(5.0),
                wall: None,
            }
            .widened(0.4);
            let origin = SVector::<f64, D>::repeat(-extent);
            for threads in [1, 2, 3] {
                let nl = neighbors::build(&p, &cutoffs, &origin, threads);
                let blocks = RowBlocks::balanced(threads, p.n_owned, |i| nl.row_len(i) as u64);
                let plan = PairOncePlan::new(&nl, &blocks);
                let (mut energy, mut isothermal) = (Vec::new(), Vec::new());
                Attraction::row_sums::<D, true>(&long, &nl, &plan, &blocks, &p, &mut energy);
                Attraction::row_sums::<D, false>(&long, &nl, &plan, &blocks, &p, &mut isothermal);
                let mut pairs = 0;
                for i in 0..p.n_owned {
                    if p.kind[i] != Kind::Fluid {
                        continue;
                    }
                    pairs += nl.all(i).len();
                    let (grad, work) = attraction_sums_by_the_contract(&long, &nl, &p, i);
                    let what = format!("{shape:?}, uniform mass {uniform}, {threads} thread(s), row {i}");
                    assert_eq!(bits(&energy[i].0), bits(&grad), "{what}");
                    assert_eq!(energy[i].1.to_bits(), work.to_bits(), "{what}");
                    assert_eq!(bits(&isothermal[i].0), bits(&grad), "{what}, isothermal");
                    assert_eq!(isothermal[i].1, 0.0, "{what}, isothermal");
                }
                // Rows long enough for the blocks of four and their remainders.
                assert!(pairs > 40 * p.n_owned, "too few pairs: {pairs}");
                if threads > 1 {
                    let sources: usize = plan.blocks.iter().map(|b| b.sources.len()).sum();
                    assert!(sources > 0, "no pair crosses a block's edge");
                }
                // The terms a pass computes (what the scaling model prices):
                // a pair inside a block once, any other entry of a row once.
                let block_of = |i: usize| blocks.blocks().iter().position(|b| b.contains(&i));
                let (mut terms, mut entries, mut to_ghosts) = (0u64, 0u64, 0u64);
                for i in 0..p.n_owned {
                    for &j in nl.all(i) {
                        let j = j as usize;
                        let inside = j < p.n_owned && block_of(j) == block_of(i);
                        if !inside || nl.canonical[j] > nl.canonical[i] {
                            terms += 1;
                        }
                        entries += 1;
                        to_ghosts += u64::from(j >= p.n_owned);
                    }
                }
                assert_eq!(plan.pair_terms(&nl), terms, "{shape:?}, {threads} thread(s)");
                // One block: each owned pair once, each pair with a ghost once
                // (the model's E/2 + X_G/2, docs/scaling.md).
                if threads == 1 {
                    assert!(to_ghosts > 0);
                    assert_eq!(2 * terms, entries + to_ghosts, "{shape:?}: one thread");
                }
            }
        }
    }
}

#[test]
fn attraction_sums_are_the_contract_bit_for_bit() {
    attraction_sums_match_the_contract::<2>(11);
    attraction_sums_match_the_contract::<3>(12);
}
