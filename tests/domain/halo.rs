//! The halo plan (src/domain/exchange.rs, `halo_plan`): which owned
//! particles each other rank gets as ghosts. Pure, so tested here without
//! MPI, at its edges: the widened slab is closed below and open above, a
//! ghost reaches past an empty slab, a zero width sends nothing, and one
//! rank has no one to send to.

use dropmpi::domain::exchange::{halo_plan, Decomposition, ExchangeMode};
use dropmpi::domain::grid::SlabGrid;
use dropmpi::domain::slabs::Slabs;

#[test]
fn the_widened_slab_is_closed_below_and_open_above() {
    // Ranks (-inf, 0), [0, 10), [10, inf); rank 1 sends within 2 of its faces.
    let s = Slabs::from_inner_faces(0, &[0.0, 10.0]);
    let x = [0.0, 1.999, 2.0, 5.0, 7.999, 8.0, 9.9];
    let plan = halo_plan(&s, 1, 2.0, &x);
    println!("plan {plan:?}");
    // Rank 0 takes x < 0 + 2; rank 2 takes x >= 10 - 2; nothing to itself.
    assert_eq!(plan, vec![vec![0, 1], vec![], vec![5, 6]]);
}

#[test]
fn a_ghost_reaches_past_an_empty_slab() {
    // Rank 1 is the empty slab [0, 0); rank 2 owns [0, 10).
    let s = Slabs::from_inner_faces(0, &[0.0, 0.0, 10.0]);
    let plan = halo_plan(&s, 2, 1.0, &[0.5, 5.0, 9.5]);
    // 0.5 is within 1 of rank 0's slab (and of the empty one); 9.5 of rank 3's.
    assert_eq!(plan, vec![vec![0], vec![0], vec![], vec![2]]);
    // A slab thinner than the width: every rank it spans gets the ghost.
    let thin = Slabs::from_inner_faces(0, &[0.0, 1.0, 2.0, 3.0]);
    let plan = halo_plan(&thin, 0, 2.5, &[-0.5]);
    assert_eq!(plan, vec![vec![], vec![0], vec![0], vec![0], vec![]]);
}

/// The partners of a rank are symmetric and cover its halo plan: every
/// rank a ghost goes to, and every owner of a position less than the halo
/// width outside the slab (a particle that moved between rebuilds), is a
/// partner; far slabs are not.
#[test]
fn partners_are_symmetric_and_cover_the_halo_plan() {
    // Slabs 1 and 2 thinner than the width, 3 empty, 4 and 5 wide.
    let s = Slabs::from_inner_faces(0, &[0.0, 1.0, 2.0, 2.0, 10.0, 30.0]);
    let width = 2.5;
    let ranks = s.ranks();
    for me in 0..ranks {
        let partners = s.partners(me, width);
        assert!(!partners.contains(&me));
        for r in 0..ranks {
            assert_eq!(
                partners.contains(&r),
                s.partners(r, width).contains(&me),
                "{me} and {r}"
            );
        }
        let (lo, hi) = (s.faces[me].max(-40.0), s.faces[me + 1].min(40.0));
        let xs: Vec<f64> = (0..=400)
            .map(|k| lo + (hi - lo) * k as f64 / 400.0)
            .filter(|&x| x < hi)
            .collect();
        for (r, list) in halo_plan(&s, me, width, &xs).iter().enumerate() {
            assert!(
                list.is_empty() || partners.contains(&r),
                "rank {me} sends ghosts to {r}"
            );
        }
        for &x in &xs {
            for moved in [x - 0.99 * width, x + 0.99 * width] {
                let owner = s.owner(moved);
                assert!(owner == me || partners.contains(&owner), "{x} -> {moved}: rank {owner}");
            }
        }
    }
    assert_eq!(s.partners(0, width), vec![1, 2, 3, 4]);
    assert_eq!(s.partners(4, width), vec![0, 1, 2, 3, 5]);
    assert_eq!(s.partners(5, width), vec![4, 6]);
}

#[test]
fn zero_width_and_one_rank_send_nothing() {
    let s = Slabs::from_inner_faces(0, &[0.0, 10.0]);
    let plan = halo_plan(&s, 1, 0.0, &[0.0, 5.0, 9.999]);
    assert_eq!(plan, vec![Vec::<u32>::new(); 3]);
    let one = Slabs::single(0);
    assert_eq!(halo_plan(&one, 0, 5.0, &[-1e9, 0.0, 1e9]), vec![Vec::<u32>::new()]);
    // A fresh decomposition holds no ghosts and sends none.
    let d = Decomposition::new(SlabGrid::slabs(s, 1), 5.0, ExchangeMode::Partners);
    assert_eq!((d.ghost_count(), d.sent_count(), d.halo_width), (0, 0, 5.0));
}
