//! Physics unit tests against docs/model.md:
//! kernel normalisation, lattice density, EOS numbers, neighbour search,
//! pair antisymmetry, momentum and energy conservation, the four-fold shape
//! mode and the wall barrier.
//!
//! Every test prints the number it checks (run with `--nocapture` to see them).

use dropmpi::diagnostics::{fourfold_mode, measure};
use dropmpi::domain::Domain;
use dropmpi::kernel::{lucy_dwdr, lucy_w, Lucy};
use dropmpi::neighbors::{build, Cutoffs, NeighborList};
use dropmpi::particles::{Kind, Particles};
use dropmpi::physics::anti_clumping::AntiClumping;
use dropmpi::physics::artificial_viscosity::ArtificialViscosity;
use dropmpi::physics::attraction::Attraction;
use dropmpi::physics::core::HooverCore;
use dropmpi::physics::eos::VdwEos;
use dropmpi::physics::pressure::{isotropic_pair, tensor_pair};
use dropmpi::physics::thermostat::Thermostat;
use dropmpi::physics::viscosity::Viscosity;
use dropmpi::physics::{CaloricDensity, Physics};
use dropmpi::run::{build_physics, initial_particles, Layout, Simulation};
use dropmpi::scene::init::{drop_lattice, lattice_density};
use dropmpi::scene::schema::{BarrierCheck, Drop, Placement, Shape, WallSection};
use dropmpi::scene::wall::wall_barrier;
use nalgebra::{SMatrix, SVector};
use std::collections::HashMap;
use std::f64::consts::PI;

// ---------------------------------------------------------------------------
// helpers
// ---------------------------------------------------------------------------

/// Deterministic pseudo-random numbers (64-bit LCG, Knuth's constants; the
/// top 53 bits make the f64).
struct Lcg(u64);

impl Lcg {
    fn new(seed: u64) -> Self {
        let mut r = Lcg(seed ^ 0x9E37_79B9_7F4A_7C15);
        for _ in 0..4 {
            r.next_u64();
        }
        r
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn vector<const D: usize>(&mut self, lo: f64, hi: f64) -> SVector<f64, D> {
        SVector::<f64, D>::from_fn(|_, _| self.range(lo, hi))
    }
    /// A uniform point in the ball of radius `r` (rejection), never at 0.
    fn in_ball<const D: usize>(&mut self, r: f64) -> SVector<f64, D> {
        loop {
            let x = self.vector::<D>(-r, r);
            let n2 = x.norm_squared();
            if n2 < r * r && n2 > 1e-6 * r * r {
                return x;
            }
        }
    }
    /// Fisher-Yates permutation of 0..n.
    fn permutation(&mut self, n: usize) -> Vec<usize> {
        let mut p: Vec<usize> = (0..n).collect();
        for k in (1..n).rev() {
            let j = (self.next_u64() % (k as u64 + 1)) as usize;
            p.swap(k, j);
        }
        p
    }
}

/// Composite Simpson rule of f over [a, b] with `n` (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    assert!(n.is_multiple_of(2));
    let dx = (b - a) / n as f64;
    let mut odd = 0.0;
    let mut even = 0.0;
    for k in 1..n {
        let x = a + k as f64 * dx;
        if k % 2 == 1 {
            odd += f(x);
        } else {
            even += f(x);
        }
    }
    (f(a) + f(b) + 4.0 * odd + 2.0 * even) * dx / 3.0
}

/// The paper's material (a = 2, b = 0.5, k = 1), h = 2.5, H = 5, with the
/// given optional effects; no wall, no gravity, no conduction.
fn physics_2d(
    attraction: bool,
    viscosity: Option<(f64, f64)>,
    beta: Option<f64>,
    anti_clumping: bool,
    thermostat: Option<f64>,
) -> Physics<2> {
    Physics {
        eos: VdwEos { a: 2.0, b: 0.5, k: 1.0 },
        heat_capacity: 1.0,
        short: Lucy::new(2.5),
        long: attraction.then(|| Lucy::new(5.0)),
        caloric_density: CaloricDensity::Short,
        attraction: attraction.then_some(Attraction { a: 2.0 }),
        viscosity: viscosity.map(|(shear, bulk)| Viscosity { shear, bulk }),
        artificial_viscosity: beta.map(|beta| ArtificialViscosity { beta }),
        anti_clumping: anti_clumping.then_some(AntiClumping {
            core: HooverCore {
                strength: 1.5,
                range: 0.7,
            },
        }),
        wall: None,
        gravity: None,
        conduction: None,
        thermostat: thermostat.map(|temperature| Thermostat { temperature }),
    }
}

/// Sum over fluid particles of m * field, and the sum of its magnitudes
/// (the scale against which round-off is judged).
fn mass_weighted_sum<const D: usize>(p: &Particles<D>, field: &[SVector<f64, D>]) -> (SVector<f64, D>, f64) {
    let mut sum = SVector::<f64, D>::zeros();
    let mut abs = 0.0;
    for (i, value) in field.iter().enumerate().take(p.n_owned) {
        if p.is_fluid(i) {
            let term = value * p.mass[i];
            sum += term;
            abs += term.norm();
        }
    }
    (sum, abs)
}

fn total_momentum<const D: usize>(p: &Particles<D>) -> (SVector<f64, D>, f64) {
    mass_weighted_sum(p, &p.velocity)
}

fn total_force<const D: usize>(p: &Particles<D>) -> (SVector<f64, D>, f64) {
    mass_weighted_sum(p, &p.acceleration)
}

// ---------------------------------------------------------------------------
// 1. kernel
// ---------------------------------------------------------------------------

#[test]
fn lucy_kernel_is_normalised_in_2d_and_3d() {
    let n = 100_000;
    for &h in &[1.0, 2.5, 5.0] {
        let i2 = simpson(|r| lucy_w::<2>(r, h) * 2.0 * PI * r, 0.0, h, n);
        let i3 = simpson(|r| lucy_w::<3>(r, h) * 4.0 * PI * r * r, 0.0, h, n);
        let k2 = Lucy::<2>::new(h);
        let k3 = Lucy::<3>::new(h);
        let j2 = simpson(|r| k2.w(r) * 2.0 * PI * r, 0.0, h, n);
        let j3 = simpson(|r| k3.w(r) * 4.0 * PI * r * r, 0.0, h, n);
        println!(
            "h = {h}: 2D integral - 1 = {:.3e}, 3D integral - 1 = {:.3e} (Lucy struct: {:.3e}, {:.3e})",
            i2 - 1.0,
            i3 - 1.0,
            j2 - 1.0,
            j3 - 1.0
        );
        for (what, v) in [
            ("2D lucy_w", i2),
            ("3D lucy_w", i3),
            ("2D Lucy::w", j2),
            ("3D Lucy::w", j3),
        ] {
            assert!(
                (v - 1.0).abs() < 1e-10,
                "{what}: integral of W at h = {h} is {v:.15}, expected 1 within 1e-10"
            );
        }
        // Compact support and the self term.
        assert_eq!(lucy_w::<2>(h, h), 0.0);
        assert_eq!(lucy_w::<3>(1.01 * h, h), 0.0);
        assert_eq!(k2.w0(), 5.0 / (PI * h * h));
        assert_eq!(k3.w0(), 105.0 / (16.0 * PI * h * h * h));
    }
}

#[test]
fn lucy_derivative_matches_finite_difference_and_dwdr_over_r() {
    let h = 2.5;
    let k2 = Lucy::<2>::new(h);
    let k3 = Lucy::<3>::new(h);
    let eps = 1e-5 * h;
    let mut worst_fd: f64 = 0.0;
    let mut worst_over_r: f64 = 0.0;
    let scale2 = lucy_dwdr::<2>(h / 3.0, h).abs(); // |dW/dr| is largest at q = 1/3
    let scale3 = lucy_dwdr::<3>(h / 3.0, h).abs();
    for k in 1..200 {
        let r = h * k as f64 / 200.0;
        // Central difference, fourth order (the kernel is a polynomial inside the support).
        let fd = |w: &dyn Fn(f64) -> f64| {
            (-w(r + 2.0 * eps) + 8.0 * w(r + eps) - 8.0 * w(r - eps) + w(r - 2.0 * eps)) / (12.0 * eps)
        };
        if r + 2.0 * eps < h {
            let fd2 = fd(&|x| lucy_w::<2>(x, h));
            let fd3 = fd(&|x| lucy_w::<3>(x, h));
            worst_fd = worst_fd.max((fd2 - lucy_dwdr::<2>(r, h)).abs() / scale2);
            worst_fd = worst_fd.max((fd3 - lucy_dwdr::<3>(r, h)).abs() / scale3);
        }
        for (a, b) in [
            (k2.dwdr_over_r(r) * r, lucy_dwdr::<2>(r, h)),
            (k3.dwdr_over_r(r) * r, lucy_dwdr::<3>(r, h)),
        ] {
            let rel = (a - b).abs() / b.abs();
            worst_over_r = worst_over_r.max(rel);
        }
    }
    println!("dW/dr vs finite difference: worst relative error {worst_fd:.3e}; dwdr_over_r*r vs lucy_dwdr: {worst_over_r:.3e}");
    assert!(
        worst_fd < 1e-8,
        "dW/dr differs from the finite difference of W by {worst_fd:.3e} (relative to max |dW/dr|)"
    );
    assert!(
        worst_over_r < 1e-12,
        "Lucy::dwdr_over_r(r)*r differs from lucy_dwdr(r) by {worst_over_r:.3e} relative"
    );
    // Outside the support, zero; at r -> 0 dwdr_over_r is finite (-12 a_d / h^2).
    assert_eq!(lucy_dwdr::<2>(h, h), 0.0);
    assert_eq!(k2.dwdr_over_r(h), 0.0);
    let at0 = k2.dwdr_over_r(0.0);
    let want = -12.0 * 5.0 / (PI * h * h) / (h * h);
    assert!(
        (at0 - want).abs() <= 1e-14 * want.abs(),
        "dwdr_over_r(0) = {at0}, expected {want}"
    );
}

// ---------------------------------------------------------------------------
// 2. lattice density (docs/model.md §23)
// ---------------------------------------------------------------------------

#[test]
fn lattice_density_matches_spec() {
    let s = 0.8;
    let rho = lattice_density(2, s, 2.5, 1.0);
    let target = 1.0024;
    println!(
        "lattice density s = 0.8, h = 2.5: rho s^2 = {:.7} (spec 1.0024), rho = {rho:.6}",
        rho * s * s
    );
    assert!(
        (rho * s * s - target).abs() < 1e-4,
        "rho s^2 = {:.7}, spec 1.0024 within 1e-4",
        rho * s * s
    );
    // Mass scales the sum linearly.
    let rho2 = lattice_density(2, s, 2.5, 2.0);
    assert!(
        (rho2 - 2.0 * rho).abs() <= 1e-14 * rho2,
        "mass 2 gives {rho2}, expected {}",
        2.0 * rho
    );
}

// ---------------------------------------------------------------------------
// 3. equation of state
// ---------------------------------------------------------------------------

#[test]
fn vdw_eos_numbers() {
    let eos = VdwEos { a: 2.0, b: 0.5, k: 1.0 };
    let tc = eos.critical_temperature();
    println!("T_c = {tc:.7}");
    assert!((tc - 8.0 * 2.0 / (27.0 * 0.5 * 1.0)).abs() < 1e-15);
    assert!((tc - 1.18519).abs() < 1e-5, "T_c = {tc}, spec 1.18519");
    assert!((eos.critical_density() - 1.0 / 1.5).abs() < 1e-15);
    assert_eq!(eos.pole_density(), 2.0);

    let rho_l = eos.zero_pressure_liquid_density(0.4).expect("a liquid exists at T 0.4");
    let p_l = eos.pressure(rho_l, 0.4);
    println!("zero-pressure liquid density at T 0.4: {rho_l:.7}, p there = {p_l:.3e}");
    assert!((rho_l - 1.7746).abs() < 1e-3, "binodal density {rho_l}, spec 1.7746");
    assert!(p_l.abs() < 1e-9, "p(rho_l, 0.4) = {p_l:e}");

    let spin = eos.liquid_spinodal(0.4).expect("below T_c");
    let dpdrho = 0.4 / (1.0 - 0.5 * spin).powi(2) - 4.0 * spin;
    println!("liquid spinodal at T 0.4: {spin:.7} (dp/drho there {dpdrho:.3e})");
    assert!((spin - 1.480).abs() < 1e-3, "spinodal {spin}, spec 1.480");
    assert!(dpdrho.abs() < 1e-9, "dp/drho at the spinodal is {dpdrho}");
    assert!(eos.liquid_spinodal(1.2).is_none(), "no spinodal above T_c");

    // p_s = rho k T / (1 - b rho), p_L = -a rhoL^2: exact values.
    assert_eq!(eos.repulsive_pressure(1.0, 0.4), 0.8);
    assert_eq!(eos.repulsive_pressure(1.5, 0.5), 3.0);
    assert_eq!(eos.repulsive_pressure(0.0, 0.4), 0.0);
    assert!((eos.repulsive_pressure(1.75, 0.4) - 5.6).abs() < 1e-14);
    assert_eq!(eos.attractive_pressure(1.5), -4.5);
    assert_eq!(VdwEos { a: 2.0, b: 0.5, k: 2.0 }.repulsive_pressure(1.0, 0.4), 1.6);

    // Sound speed (docs/model.md §21): c^2 = kT/(1-b rho)^2 - 2 a rho.
    let c2 = eos.sound_speed_sq(1.75, 0.4);
    let by_hand = 0.4 / (0.125 * 0.125) - 2.0 * 2.0 * 1.75; // 25.6 - 7 = 18.6
    println!(
        "c^2(1.75, 0.4) = {c2:.6} (by hand {by_hand}), c = {:.4} (spec: 'about 4.3')",
        c2.sqrt()
    );
    assert!((c2 - by_hand).abs() < 0.1, "c^2 = {c2}, formula {by_hand}");
    assert!((c2 - 18.6).abs() < 1e-12);
    // The spec's 4.3 is the sound speed c itself (c^2 = 18.6).
    assert!(
        (c2.sqrt() - 4.3).abs() < 0.05 * 4.3,
        "c = {}, spec about 4.3",
        c2.sqrt()
    );
    // Clipped at zero inside the spinodal region.
    assert_eq!(eos.sound_speed_sq(1.0, 0.4), 0.0);
}

// ---------------------------------------------------------------------------
// 4. neighbour search
// ---------------------------------------------------------------------------

/// Random fluid particles in [lo, hi]^D plus a layer of wall particles near
/// y = lo; ids are a random permutation (not the storage order).
fn random_particles<const D: usize>(rng: &mut Lcg, n_fluid: usize, n_wall: usize, lo: f64, hi: f64) -> Particles<D> {
    let n = n_fluid + n_wall;
    let ids = rng.permutation(n);
    let mut p = Particles::<D>::default();
    for (k, &id) in ids.iter().enumerate() {
        let (kind, x) = if k < n_fluid {
            (Kind::Fluid, rng.vector::<D>(lo, hi))
        } else {
            let mut x = rng.vector::<D>(lo, hi);
            x[1] = lo + rng.range(-1.0, 1.0);
            (Kind::Wall, x)
        };
        let v = rng.vector::<D>(-1.0, 1.0);
        p.push(
            1000 + id as u64,
            kind,
            if kind == Kind::Fluid { 0 } else { -1 },
            1.0,
            x,
            v,
            0.0,
        );
    }
    p
}

/// Storage-order permutation of a particle set: new slot k holds old particle perm[k].
fn permuted<const D: usize>(p: &Particles<D>, perm: &[usize]) -> Particles<D> {
    let mut q = Particles::<D>::default();
    for &k in perm {
        q.push(
            p.id[k],
            p.kind[k],
            p.origin[k],
            p.mass[k],
            p.position[k],
            p.velocity[k],
            p.internal_energy[k],
        );
    }
    q
}

fn sorted(v: &[u32]) -> Vec<u32> {
    let mut s = v.to_vec();
    s.sort_unstable();
    s
}

/// Compare the lists with brute force; returns (short, long, wall) pair counts.
fn check_against_brute_force<const D: usize>(
    p: &Particles<D>,
    cut: &Cutoffs,
    nl: &NeighborList,
) -> (usize, usize, usize) {
    let n = p.len();
    let h2 = cut.short * cut.short;
    let (mut n_short, mut n_long, mut n_wall) = (0, 0, 0);
    assert_eq!(nl.start.len(), p.n_owned);
    assert_eq!(nl.end.len(), p.n_owned);
    for i in 0..p.n_owned {
        if !p.is_fluid(i) {
            assert!(
                nl.short(i).is_empty() && nl.all(i).is_empty() && nl.walls(i).is_empty(),
                "wall particle {i} has a neighbour row"
            );
            continue;
        }
        let mut short = Vec::new();
        let mut all = Vec::new();
        let mut walls = Vec::new();
        for j in 0..n {
            if j == i {
                continue;
            }
            let r2 = (p.position[j] - p.position[i]).norm_squared();
            match p.kind[j] {
                Kind::Fluid => {
                    if r2 < h2 {
                        short.push(j as u32);
                    }
                    let outer = cut.long.unwrap_or(cut.short);
                    if r2 < outer * outer {
                        all.push(j as u32);
                    }
                }
                Kind::Wall => {
                    if let Some(w) = cut.wall {
                        if r2 < w * w {
                            walls.push(j as u32);
                        }
                    }
                }
                Kind::Excluded => {}
            }
        }
        assert_eq!(
            sorted(nl.short(i)),
            short,
            "short neighbours of particle {i} (id {})",
            p.id[i]
        );
        assert_eq!(
            sorted(nl.all(i)),
            all,
            "all neighbours of particle {i} (id {})",
            p.id[i]
        );
        assert_eq!(
            sorted(nl.walls(i)),
            walls,
            "wall neighbours of particle {i} (id {})",
            p.id[i]
        );
        // Short ones first: the prefix of all(i) is short(i), the rest are at r >= h.
        let k = nl.short(i).len();
        assert_eq!(&nl.all(i)[..k], nl.short(i));
        for &j in &nl.all(i)[k..] {
            assert!((p.position[j as usize] - p.position[i]).norm_squared() >= h2);
        }
        n_short += short.len();
        n_long += all.len() - short.len();
        n_wall += walls.len();
    }
    (n_short, n_long, n_wall)
}

/// Short, all and wall neighbour ids of one particle, in list order.
type IdRows = (Vec<u64>, Vec<u64>, Vec<u64>);

/// Neighbour ids of every fluid particle, keyed by its id, in list order.
fn id_rows<const D: usize>(p: &Particles<D>, nl: &NeighborList) -> HashMap<u64, IdRows> {
    let ids = |row: &[u32]| row.iter().map(|&j| p.id[j as usize]).collect::<Vec<u64>>();
    (0..p.n_owned)
        .filter(|&i| p.is_fluid(i))
        .map(|i| (p.id[i], (ids(nl.short(i)), ids(nl.all(i)), ids(nl.walls(i)))))
        .collect()
}

fn neighbour_case<const D: usize>(seed: u64, n_fluid: usize, n_wall: usize, lo: f64, hi: f64, cut: Cutoffs) {
    let mut rng = Lcg::new(seed);
    let p = random_particles::<D>(&mut rng, n_fluid, n_wall, lo, hi);
    // Storage order with wall and fluid interleaved.
    let mix = rng.permutation(p.len());
    let p = permuted(&p, &mix);
    let origin = SVector::<f64, D>::repeat(lo + 0.37);
    let nl = build(&p, &cut, &origin);
    let (ns, nlong, nw) = check_against_brute_force(&p, &cut, &nl);
    println!("{D}D {n_fluid}+{n_wall} particles, cutoffs {cut:?}: {ns} short, {nlong} long, {nw} wall entries match brute force");
    assert!(ns > 0 && nw > 0, "the case must exercise short and wall neighbours");
    if cut.long.is_some() {
        assert!(nlong > 0);
    } else {
        assert_eq!(nlong, 0);
    }
    // Canonical order: permute storage (ids travel with the particles), rebuild.
    let perm = rng.permutation(p.len());
    let q = permuted(&p, &perm);
    let nq = build(&q, &cut, &origin);
    check_against_brute_force(&q, &cut, &nq);
    let a = id_rows(&p, &nl);
    let b = id_rows(&q, &nq);
    assert_eq!(a.len(), n_fluid);
    for (id, rows) in &a {
        assert_eq!(
            Some(rows),
            b.get(id),
            "neighbour id sequence of particle id {id} depends on storage order"
        );
    }
}

#[test]
fn neighbours_equal_brute_force_2d() {
    let cut = Cutoffs {
        short: 2.5,
        long: Some(5.0),
        wall: Some(1.0),
    };
    neighbour_case::<2>(1, 400, 60, -6.0, 14.0, cut);
    // Without long-range effects all(i) == short(i).
    neighbour_case::<2>(
        2,
        300,
        40,
        -3.0,
        9.0,
        Cutoffs {
            short: 2.5,
            long: None,
            wall: Some(1.0),
        },
    );
}

#[test]
fn neighbours_equal_brute_force_3d() {
    let cut = Cutoffs {
        short: 2.0,
        long: Some(4.0),
        wall: Some(1.0),
    };
    neighbour_case::<3>(3, 400, 80, -4.0, 8.0, cut);
}

// ---------------------------------------------------------------------------
// 5. pair antisymmetry, bit for bit
// ---------------------------------------------------------------------------

fn bits<const D: usize>(v: &SVector<f64, D>) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn pair_antisymmetry<const D: usize>(seed: u64) {
    let mut rng = Lcg::new(seed);
    let short = Lucy::<D>::new(2.5);
    let long = Lucy::<D>::new(5.0);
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

        // Attraction with the long kernel (pairs up to H).
        let xk = xi + rng.in_ball::<D>(5.0);
        let (y_ik, y_ki) = (xi - xk, xk - xi);
        let gl_ik = y_ik * long.dwdr_over_r(y_ik.norm());
        let gl_ki = y_ki * long.dwdr_over_r(y_ki.norm());
        let (l_ik, lu_ik) = attraction.pair(&v_ij, &gl_ik);
        let (l_ki, lu_ki) = attraction.pair(&v_ji, &gl_ki);
        assert_eq!(bits(&l_ik), bits(&(-l_ki)), "Attraction::pair not antisymmetric");
        assert_eq!(lu_ik.to_bits(), lu_ki.to_bits(), "Attraction::pair du not symmetric");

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

// ---------------------------------------------------------------------------
// 6. momentum conservation in vacuum
// ---------------------------------------------------------------------------

#[test]
fn momentum_conserved_to_round_off() {
    let mut rng = Lcg::new(21);
    let mut p = Particles::<2>::default();
    let (nx, ny, s) = (12usize, 12usize, 0.8);
    let mut id = 0u64;
    for ky in 0..ny {
        for kx in 0..nx {
            let x = SVector::<f64, 2>::new(kx as f64 * s, ky as f64 * s) + rng.vector::<2>(-0.12, 0.12);
            let v = rng.vector::<2>(-0.3, 0.3);
            p.push(id, Kind::Fluid, 0, 1.0, x, v, 0.0);
            id += 1;
        }
    }
    let crowded = (0..p.len())
        .flat_map(|i| (0..i).map(move |j| (i, j)))
        .filter(|&(i, j)| (p.position[i] - p.position[j]).norm() < 0.7)
        .count();
    assert!(
        crowded > 0,
        "the jittered lattice must have pairs inside the anti-clumping range"
    );
    let physics = physics_2d(true, Some((0.1, 0.05)), Some(1.0), true, Some(0.4));
    let domain = Domain::serial();
    let lo = SVector::<f64, 2>::repeat(-50.0);
    let hi = SVector::<f64, 2>::repeat(60.0);
    let mut sim = Simulation::new(
        physics,
        p,
        &domain,
        lo,
        hi,
        None,
        0.01,
        0.25,
        false,
        f64::INFINITY,
        Layout::plain(),
    );

    let (f, f_abs) = total_force(&sim.particles);
    println!(
        "sum m a = {:.3e} (|.|), sum |m a| = {f_abs:.4}; ratio {:.3e}; {crowded} crowded pairs",
        f.norm(),
        f.norm() / f_abs
    );
    assert!(f_abs > 1.0, "forces must not vanish: sum |m a| = {f_abs}");
    assert!(
        f.norm() <= 1e-12 * f_abs,
        "sum m a = {:?} against sum |m a| = {f_abs}",
        f
    );

    let (p0, p0_abs) = total_momentum(&sim.particles);
    let mut worst = 0.0f64;
    for _ in 0..100 {
        sim.step();
        assert!(sim.check_state().is_none(), "state went bad at step {}", sim.step);
        let (pk, _) = total_momentum(&sim.particles);
        worst = worst.max((pk - p0).norm());
    }
    let (p1, _) = total_momentum(&sim.particles);
    let (f1, f1_abs) = total_force(&sim.particles);
    println!(
        "momentum drift over 100 steps: {:.3e} (worst {worst:.3e}) against sum |m v| = {p0_abs:.4}: {:.3e} relative; final sum m a / sum |m a| = {:.3e}",
        (p1 - p0).norm(),
        (p1 - p0).norm() / p0_abs,
        f1.norm() / f1_abs
    );
    assert!(
        worst <= 1e-12 * p0_abs,
        "momentum changed by {worst:e}, sum |m v| = {p0_abs}"
    );
    assert!(f1.norm() <= 1e-12 * f1_abs);
}

// ---------------------------------------------------------------------------
// 7. energy conservation in energy mode
// ---------------------------------------------------------------------------

fn energy_drift(extra: &str, steps: usize, dt: f64) -> (f64, f64, f64, f64) {
    let text = format!(
        r#"
dimension = 2
[output]
dir = "/tmp/dropmpi-physics-test-unused"
[run]
steps = {steps}
[time]
mode = "fixed"
dt = {dt}
[[drop]]
shape = "block"
n = [10, 10]
spacing = 0.8
center = [0.0, 0.0]
[attraction]
[anti_clumping]
{extra}
"#
    );
    let scene = dropmpi::scene::parse(&text, &[]).expect("scene parses");
    let setup = dropmpi::scene::validate::validate(scene).expect("scene is valid");
    let physics = build_physics::<2>(&setup.scene, setup.rho_liquid);
    assert!(physics.energy_mode() && physics.viscosity.is_none() && physics.artificial_viscosity.is_none());
    assert_eq!(physics.heat_capacity, 1.0);
    let domain = Domain::serial();
    let particles = initial_particles::<2>(&setup, &physics, &domain).expect("initial particles");
    assert_eq!(particles.n_owned, 100);
    let lo = SVector::<f64, 2>::repeat(-60.0);
    let hi = SVector::<f64, 2>::repeat(60.0);
    let mut sim = Simulation::new(
        physics,
        particles,
        &domain,
        lo,
        hi,
        None,
        dt,
        0.25,
        false,
        f64::INFINITY,
        Layout::plain(),
    );
    // As run_dimension: u = c_v T0 - a rho of the initial density, then re-evaluate.
    for i in 0..sim.particles.n_owned {
        let rho = sim.particles.density[i];
        sim.particles.internal_energy[i] = sim.physics.internal_energy_at(0.4, rho);
    }
    sim.evaluate_forces(true);
    for i in 0..sim.particles.n_owned {
        assert!(
            (sim.particles.temperature[i] - 0.4).abs() < 1e-12,
            "T0 of particle {i} is {}",
            sim.particles.temperature[i]
        );
    }
    let e0 = measure(&domain, &sim.particles, &sim.physics, &sim.neighbors, None);
    let mut worst: f64 = 0.0;
    let mut ke_max: f64 = 0.0;
    let mut pot_max: f64 = 0.0;
    for _ in 0..steps {
        sim.step();
        assert!(sim.check_state().is_none(), "state went bad at step {}", sim.step);
        let d = measure(&domain, &sim.particles, &sim.physics, &sim.neighbors, None);
        worst = worst.max((d.total_energy - e0.total_energy).abs());
        ke_max = ke_max.max(d.kinetic_energy);
        pot_max = pot_max.max(d.potential_energy);
    }
    let e1 = measure(&domain, &sim.particles, &sim.physics, &sim.neighbors, None);
    let t_mean = sim.particles.temperature.iter().sum::<f64>() / 100.0;
    println!(
        "energy mode {extra:?}, dt {dt}, {steps} steps: E0 = {:.6}, E_end = {:.6}, rel drift {:.3e} (worst {:.3e}); max KE {ke_max:.4}, max core potential {pot_max:.3e}, mean T end {t_mean:.4}",
        e0.total_energy,
        e1.total_energy,
        (e1.total_energy - e0.total_energy).abs() / e0.total_energy.abs(),
        worst / e0.total_energy.abs()
    );
    assert!(ke_max > 1e-2, "the block must move (max KE {ke_max})");
    (e0.total_energy, e1.total_energy, worst, ke_max)
}

#[test]
fn energy_conserved_in_energy_mode() {
    let (e0, e1, worst, _) = energy_drift("", 1000, 0.005);
    let rel = (e1 - e0).abs() / e0.abs();
    assert!(rel < 1e-4, "|E_end - E_0| / |E_0| = {rel:.3e} (E0 {e0}, E_end {e1})");
    assert!(worst / e0.abs() < 1e-4, "worst energy error {:.3e}", worst / e0.abs());
}

#[test]
fn energy_conserved_in_energy_mode_with_conduction() {
    let (e0, e1, worst, _) = energy_drift("[conduction]\nkappa = 1.0", 1000, 0.005);
    let rel = (e1 - e0).abs() / e0.abs();
    assert!(
        rel < 1e-4,
        "with conduction: |E_end - E_0| / |E_0| = {rel:.3e} (E0 {e0}, E_end {e1})"
    );
    assert!(
        worst / e0.abs() < 1e-4,
        "with conduction: worst energy error {:.3e}",
        worst / e0.abs()
    );
}

// ---------------------------------------------------------------------------
// 8. four-fold mode
// ---------------------------------------------------------------------------

#[test]
fn fourfold_mode_of_square_and_disk() {
    let s = 0.8;
    let square: Vec<[f64; 2]> = (0..400)
        .map(|k| [(k % 20) as f64 * s + 3.0, (k / 20) as f64 * s - 7.0])
        .collect();
    let m_square = fourfold_mode(&square);
    // Rotating by any angle leaves the modulus unchanged.
    let (c, sn) = (0.3f64.cos(), 0.3f64.sin());
    let rotated: Vec<[f64; 2]> = square
        .iter()
        .map(|p| [c * p[0] - sn * p[1], sn * p[0] + c * p[1]])
        .collect();
    let m_rot = fourfold_mode(&rotated);
    let disk = Drop {
        shape: Shape::Disk,
        n: None,
        diameter: Some(18.0),
        spacing: s,
        center: vec![0.0, 0.0],
        velocity: None,
        place: Placement::Center,
        gap: None,
        stretch: 1.0,
    };
    let disk_pts: Vec<[f64; 2]> = drop_lattice::<2>(&disk).iter().map(|x| [x[0], x[1]]).collect();
    let m_disk = fourfold_mode(&disk_pts);
    println!(
        "m4: 20x20 square {m_square:.5} (rotated {m_rot:.5}); disk lattice of {} points {m_disk:.5}",
        disk_pts.len()
    );
    assert!((m_square - 0.43).abs() < 0.01, "square m4 = {m_square}, spec 0.43");
    assert!(
        (m_rot - m_square).abs() < 1e-12,
        "m4 not rotation invariant: {m_rot} vs {m_square}"
    );
    assert!(
        disk_pts.len() > 350,
        "disk of diameter 18 at spacing 0.8 has {} points",
        disk_pts.len()
    );
    assert!(m_disk < 0.05, "disk m4 = {m_disk}, spec below 0.05");
}

// ---------------------------------------------------------------------------
// 9. wall barrier
// ---------------------------------------------------------------------------

fn wall(strength: f64, spacing: f64) -> WallSection {
    WallSection {
        strength,
        range: 1.0,
        spacing,
        rows: 2,
        y: 0.0,
        x: vec![-20.0, 20.0],
        z: None,
        barrier_check: BarrierCheck::Refuse,
    }
}

#[test]
fn wall_barrier_matches_reference_and_scales() {
    let b = wall_barrier(2, &wall(1.5, 0.4));
    let b15 = wall_barrier(2, &wall(15.0, 0.4));
    let b_half = wall_barrier(2, &wall(1.5, 0.2));
    println!("wall barrier c_r 1.5, sigma 1, spacing 0.4, 2 rows: {b:.5} (spec 1.46); c_r 15: {b15:.5} (ratio {:.12}); spacing 0.2: {b_half:.5} (ratio {:.4})", b15 / b, b_half / b);
    assert!(
        (b - 1.46).abs() < 0.1,
        "barrier {b}, spec at most 1.46 per fluid particle"
    );
    assert!(
        (b15 - 10.0 * b).abs() <= 1e-12 * b15,
        "barrier at strength 15 is {b15}, 10x strength 1.5 gives {}",
        10.0 * b
    );
    // docs/model.md §24: the barrier scales as c_r / wall spacing.
    assert!(
        (b_half / b - 2.0).abs() < 0.1,
        "halving the spacing multiplies the barrier by {}",
        b_half / b
    );
}

/// A NaN in the state is caught by the run-time check, naming particle and quantity.
#[test]
fn nan_state_is_reported() {
    use dropmpi::domain::Domain;
    use dropmpi::run::{build_physics, initial_particles, Layout, Simulation};
    let text = "dimension = 2\n[output]\ndir = \"unused\"\n[run]\nsteps = 1\n[[drop]]\nshape = \"block\"\nn = [5, 5]\ncenter = [0.0, 0.0]\n[attraction]\n[thermostat]\n";
    let setup = dropmpi::scene::validate::validate(dropmpi::scene::parse(text, &[]).unwrap()).unwrap();
    let physics = build_physics::<2>(&setup.scene, setup.rho_liquid);
    let domain = Domain::serial();
    let particles = initial_particles::<2>(&setup, &physics, &domain).unwrap();
    let lo = nalgebra::SVector::<f64, 2>::repeat(-50.0);
    let hi = nalgebra::SVector::<f64, 2>::repeat(50.0);
    let mut sim = Simulation::new(
        physics,
        particles,
        &domain,
        lo,
        hi,
        None,
        0.01,
        0.25,
        false,
        f64::INFINITY,
        Layout::plain(),
    );
    assert!(sim.check_state().is_none());
    let victim = 7;
    sim.particles.velocity[victim][1] = f64::NAN;
    let failure = sim.check_state().expect("NaN must be caught");
    assert_eq!(failure.particle, sim.particles.id[victim]);
    assert!(failure.quantity.contains("velocity"), "{}", failure.quantity);
}
