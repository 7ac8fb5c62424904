//! The wall (src/scene/wall.rs, docs/model.md §24): the energy barrier a
//! fluid particle meets, against the reference value, and how it scales.

use dropmpi::scene::schema::{BarrierCheck, WallSection};
use dropmpi::scene::wall::wall_barrier;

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
