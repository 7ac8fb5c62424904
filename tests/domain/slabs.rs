//! Slab geometry (src/domain/slabs.rs), its edge cases: who owns a face, the
//! balanced faces of uneven, empty and one-bin histograms, the histogram's
//! bins, and the file rows of each writer (`id_block`) at the ends of the
//! integer range. (The plain cases are the unit tests in slabs.rs.)

use dropmpi::domain::slabs::{id_block, id_block_owner, imbalance, Slabs, WorkHistogram};

/// A histogram of unit bins over [0, n) holding this work.
fn histogram(work: &[u64]) -> WorkHistogram {
    let mut h = WorkHistogram::new(0.0, work.len() as f64, 1.0);
    for (b, &w) in work.iter().enumerate() {
        h.add(b as f64 + 0.5, w);
    }
    h
}

#[test]
fn a_face_belongs_to_the_slab_above_it() {
    let s = Slabs::from_inner_faces(1, &[-1.0, 1.0]);
    assert_eq!((s.axis, s.ranks()), (1, 3));
    assert_eq!(s.faces, [f64::NEG_INFINITY, -1.0, 1.0, f64::INFINITY]);
    assert_eq!(s.owner(f64::NEG_INFINITY), 0);
    assert_eq!(s.owner(-1.0 - f64::EPSILON), 0);
    assert_eq!(s.owner(-1.0), 1);
    assert_eq!(s.owner(1.0 - f64::EPSILON), 1);
    assert_eq!(s.owner(1.0), 2);
    assert_eq!(s.owner(f64::INFINITY), 2);
    // One slab owns everything.
    let one = Slabs::single(2);
    assert_eq!((one.axis, one.ranks()), (2, 1));
    assert_eq!([one.owner(-1e300), one.owner(0.0), one.owner(1e300)], [0, 0, 0]);
}

#[test]
fn balanced_faces_of_uneven_work() {
    // Work 1, 1, 1, 5 on two ranks: the running sum reaches half of 8 only
    // with the last bin, so the face sits after it, at 4: rank 0 takes all.
    let h = histogram(&[1, 1, 1, 5]);
    let s = h.balanced_slabs(0, 2);
    assert_eq!(s.faces[1..2], [4.0]);
    assert_eq!(s.work_per_rank(&h), [8, 0]);
    assert_eq!(imbalance(&s.work_per_rank(&h)), 2.0);
    // Work 5, 1, 1, 1: the first bin already holds half, the face is at 1.
    let h = histogram(&[5, 1, 1, 1]);
    let s = h.balanced_slabs(0, 2);
    assert_eq!(s.faces[1..2], [1.0]);
    assert_eq!(s.work_per_rank(&h), [5, 3]);
    assert_eq!(imbalance(&s.work_per_rank(&h)), 1.25);
    // All work in bin 2 of four, on three ranks: both inner faces at 3, so
    // rank 1 is an empty slab [3, 3) and rank 2 owns from 3 on.
    let h = histogram(&[0, 0, 7, 0]);
    let s = h.balanced_slabs(0, 3);
    assert_eq!(s.faces[1..3], [3.0, 3.0]);
    assert_eq!(s.work_per_rank(&h), [7, 0, 0]);
    assert_eq!([s.owner(2.5), s.owner(3.0)], [0, 2]);
    // One rank: no inner face.
    assert_eq!(h.balanced_slabs(0, 1), Slabs::single(0));
}

#[test]
fn balanced_faces_without_work_split_the_box_evenly() {
    let h = WorkHistogram::new(0.0, 10.0, 1.0);
    let s = h.balanced_slabs(1, 4);
    assert_eq!(s.axis, 1);
    assert_eq!(s.faces, [f64::NEG_INFINITY, 2.5, 5.0, 7.5, f64::INFINITY]);
    assert_eq!(s.work_per_rank(&h), [0, 0, 0, 0]);
    assert_eq!(imbalance(&s.work_per_rank(&h)), 1.0);
}

#[test]
fn histogram_bins_clamp_and_face_bins_are_fine_but_bounded() {
    let mut h = WorkHistogram::new(0.0, 10.0, 1.0);
    assert_eq!(h.work.len(), 10);
    assert_eq!([h.bin(-5.0), h.bin(0.0), h.bin(0.999), h.bin(1.0)], [0, 0, 0, 1]);
    assert_eq!([h.bin(9.5), h.bin(10.0), h.bin(1e300)], [9, 9, 9]);
    h.add(-100.0, 3);
    h.add(100.0, 4);
    assert_eq!((h.work[0], h.work[9]), (3, 4));
    assert_eq!(h.center(3), 3.5);
    // An empty box still has one bin.
    assert_eq!(WorkHistogram::new(5.0, 5.0, 1.0).work.len(), 1);
    // Face bins: 1/32 of the halo width (0.1 for 3.2) ...
    let fine = WorkHistogram::for_faces(0.0, 100.0, 3.2);
    assert_eq!((fine.width, fine.work.len()), (0.1, 1000));
    // ... but at most 2^16 over the box.
    let wide = WorkHistogram::for_faces(0.0, 1e6, 3.2);
    assert_eq!((wide.width, wide.work.len()), (1e6 / 65536.0, 65536));
}

#[test]
fn imbalance_is_max_over_mean() {
    assert_eq!(imbalance(&[]), 1.0);
    assert_eq!(imbalance(&[0, 0]), 1.0);
    assert_eq!(imbalance(&[3, 1]), 1.5);
    assert_eq!(imbalance(&[0, 0, 9]), 3.0);
}

#[test]
fn id_blocks_at_the_edges() {
    // 10 ids on 3 writers: floor(10 r / 3) = 0, 3, 6, 10.
    let blocks: Vec<_> = (0..3).map(|r| id_block(10, 3, r)).collect();
    assert_eq!(blocks, [0..3, 3..6, 6..10]);
    // More writers than ids: floor(2 r / 5) = 0, 0, 0, 1, 1, 2.
    let blocks: Vec<_> = (0..5).map(|r| id_block(2, 5, r)).collect();
    assert_eq!(blocks, [0..0, 0..0, 0..1, 1..1, 1..2]);
    assert_eq!([id_block_owner(2, 5, 0), id_block_owner(2, 5, 1)], [2, 4]);
    // No ids: every block empty.
    assert!((0..4).all(|r| id_block(0, 4, r).is_empty()));
    // At the top of u64 (no overflow: the product is formed in u128):
    // floor((2^64 - 1) / 2) = 2^63 - 1.
    let half = (1u64 << 63) - 1;
    assert_eq!(id_block(u64::MAX, 2, 0), 0..half);
    assert_eq!(id_block(u64::MAX, 2, 1), half..u64::MAX);
    assert_eq!(id_block_owner(u64::MAX, 2, half - 1), 0);
    assert_eq!(id_block_owner(u64::MAX, 2, half), 1);
    assert_eq!(id_block_owner(u64::MAX, 2, u64::MAX - 1), 1);
}
