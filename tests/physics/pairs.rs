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

/// `Attraction::add_row`, the block loop the force pass runs, against the
/// pair-by-pair sum it replaced (`gradient_term`, `work_term`, pairs at
/// r >= H skipped): the same bits, for rows of every length mod the block
/// size, with pairs in the skin, both kernel shapes and both modes.
fn attraction_row_matches_the_pair_loop<const D: usize>(seed: u64) {
    use dropmpi::kernel::KernelShape;
    use dropmpi::particles::{Kind, Particles};
    let mut rng = Lcg::new(seed);
    for shape in [KernelShape::Lucy, KernelShape::Wendland] {
        let long = Kernel::<D>::new(shape, 5.0);
        for len in 0..40 {
            let mut p = Particles::<D>::default();
            let xi = rng.vector::<D>(-3.0, 3.0);
            p.push(0, Kind::Fluid, 0, 1.0, xi, rng.vector::<D>(-1.0, 1.0), 0.0);
            for id in 1..=len {
                // Within H + skin (5.4): about a fifth in the skin in 3D.
                let x = xi + rng.in_ball::<D>(5.4);
                p.push(
                    id,
                    Kind::Fluid,
                    0,
                    rng.range(0.5, 1.5),
                    x,
                    rng.vector::<D>(-1.0, 1.0),
                    0.0,
                );
            }
            let list: Vec<u32> = (1..=len as u32).collect();
            let (mut grad_ref, mut work_ref) = (SVector::<f64, D>::zeros(), 0.0);
            for &j in &list {
                let j = j as usize;
                let x_ij = xi - p.position[j];
                let r2 = x_ij.norm_squared();
                if r2 >= long.h * long.h {
                    continue;
                }
                let g = Attraction::gradient_term(&long, p.mass[j], &x_ij, r2.sqrt());
                grad_ref += g;
                work_ref += Attraction::work_term(&(p.velocity[0] - p.velocity[j]), &g);
            }
            let (mut grad, mut work) = (SVector::<f64, D>::zeros(), 0.0);
            Attraction::add_row::<D, true>(&long, &list, &p, 0, None, &mut grad, &mut work);
            assert_eq!(bits(&grad), bits(&grad_ref), "{shape:?}, row of {len}");
            assert_eq!(work.to_bits(), work_ref.to_bits(), "{shape:?}, row of {len}");
            let (mut grad_iso, mut untouched) = (SVector::<f64, D>::zeros(), 0.0);
            Attraction::add_row::<D, false>(&long, &list, &p, 0, None, &mut grad_iso, &mut untouched);
            assert_eq!(bits(&grad_iso), bits(&grad_ref), "{shape:?}, row of {len}, isothermal");
            assert_eq!(untouched, 0.0);
            // Equal masses: the number instead of the loads, the same bits.
            let mut q = p.clone();
            q.mass.iter_mut().for_each(|m| *m = 1.25);
            assert_eq!(q.uniform_mass(), Some(1.25));
            if len > 0 {
                assert_eq!(p.uniform_mass(), None, "random masses");
            }
            let (mut g_loaded, mut w_loaded) = (SVector::<f64, D>::zeros(), 0.0);
            Attraction::add_row::<D, true>(&long, &list, &q, 0, None, &mut g_loaded, &mut w_loaded);
            let (mut g_uniform, mut w_uniform) = (SVector::<f64, D>::zeros(), 0.0);
            Attraction::add_row::<D, true>(&long, &list, &q, 0, Some(1.25), &mut g_uniform, &mut w_uniform);
            assert_eq!(
                bits(&g_uniform),
                bits(&g_loaded),
                "{shape:?}, row of {len}, uniform mass"
            );
            assert_eq!(
                w_uniform.to_bits(),
                w_loaded.to_bits(),
                "{shape:?}, row of {len}, uniform mass"
            );
        }
    }
}

#[test]
fn attraction_row_is_the_pair_loop_bit_for_bit() {
    attraction_row_matches_the_pair_loop::<2>(11);
    attraction_row_matches_the_pair_loop::<3>(12);
}
