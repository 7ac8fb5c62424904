//! The neighbour search (src/neighbors.rs) against brute force, in 2D and
//! 3D, with and without long-range effects, and its canonical order: the
//! neighbour ids of a particle do not depend on the storage order
//! (docs/parallel.md, rule 2).

use dropmpi::neighbors::{build, rebuild, Cutoffs, NeighborList};
use dropmpi::particles::{Kind, Particles};
use nalgebra::SVector;
use std::collections::HashMap;

use crate::permuted;
use crate::support::Lcg;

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
    let nl = build(&p, &cut, &origin, 1);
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
    let nq = build(&q, &cut, &origin, 1);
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
    // On threads, each filling its own segment, refilled from the last
    // list's segments (one grown to three, three cut to two, two to one):
    // the same rows.
    let n3 = rebuild(nl.clone(), &p, &cut, &origin, 3);
    assert_eq!(n3.fluid.len(), 3, "one segment per thread");
    let n2 = rebuild(n3.clone(), &p, &cut, &origin, 2);
    let n1 = rebuild(n2.clone(), &p, &cut, &origin, 1);
    for (threads, list) in [(3, &n3), (2, &n2), (1, &n1)] {
        assert_eq!(id_rows(&p, list), a, "rows on {threads} thread(s), refilled");
        assert_eq!(list.pairs, nl.pairs, "entries on {threads} thread(s)");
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
