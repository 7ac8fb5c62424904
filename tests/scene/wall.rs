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
        shape: Default::default(),
        a_w: None,
        contact_angle: None,
        film_warning: 2.0,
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

/// `input/sessile.toml` with overrides: validated, or its one-line error.
fn sessile(sets: &[&str]) -> Result<dropmpi::scene::validate::Setup, dropmpi::scene::SceneError> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    dropmpi::scene::load(&crate::support::scene("sessile.toml"), &sets)
}

#[test]
fn a_contact_angle_resolves_a_w_from_the_calibration_and_refuses_what_it_cannot() {
    let setup = sessile(&[]).expect("input/sessile.toml is valid");
    let resolved = setup.contact_angle.clone().expect("sessile.toml asks for an angle");
    let a_w = setup.scene.wall.as_ref().unwrap().a_w.unwrap();
    println!(
        "100 deg -> a_w/a {:.4} (a_w {a_w:.4}) between {:?} at D {}",
        resolved.a_w_over_a, resolved.between, resolved.diameter
    );
    // The angle lies between its two bracketing calibration points.
    let [(_, t0), (_, t1)] = resolved.between;
    assert!((t0.min(t1)..=t0.max(t1)).contains(&100.0), "{:?}", resolved.between);
    assert!((a_w - resolved.a_w_over_a * setup.scene.material.a).abs() < 1e-12);
    // A larger angle needs less attraction.
    let a_w_150 = sessile(&["wall.contact_angle=150"])
        .unwrap()
        .scene
        .wall
        .unwrap()
        .a_w
        .unwrap();
    assert!(a_w_150 < a_w, "150 deg gives a_w {a_w_150}, 100 deg {a_w}");
    // The derived a_w may be given only with its value.
    let e = sessile(&["wall.a_w=0.123"]).expect_err("a different a_w");
    assert_eq!(e.key, "wall.a_w", "{e}");
    sessile(&[&format!("wall.a_w={a_w:.17}")]).expect("the same a_w is accepted");
    // Below the calibrated range (complete wetting is not in the table), and a wall the table does not know.
    let e = sessile(&["wall.contact_angle=5"]).expect_err("outside the range");
    assert!(
        e.key == "wall.contact_angle" && e.message.contains("outside the calibrated range"),
        "{e}"
    );
    let e = sessile(&["wall.strength=31"]).expect_err("an uncalibrated wall");
    assert!(
        e.key == "wall.contact_angle" && e.message.contains("no contact-angle calibration"),
        "{e}"
    );
    // 180 deg is the wall without attraction, on any wall.
    let free = sessile(&["wall.contact_angle=180", "wall.strength=31"]).expect("180 deg needs no table");
    assert_eq!(free.scene.wall.unwrap().a_w, Some(0.0));
    for bad in [
        "wall.contact_angle=0",
        "wall.contact_angle=180.5",
        "wall.a_w=-1",
        "gravity.incline=91",
    ] {
        let e = sessile(&[bad]).expect_err(bad);
        println!("{bad}: {e}");
        assert!(!e.to_string().contains('\n'));
    }
}
