//! The wetting wall through `wall.contact_angle` (docs/validation.md, the
//! angles case): `input/sessile.toml` as shipped asks for 100 deg; the
//! binary interpolates a_w from its calibration table, and the drop at rest
//! (gravity off) must show that angle within 5 deg, as `dropmpi analyse`
//! fits it. The shorter run (t 600 rather than 1000) still settles: the
//! angle stops changing by t 300 at this size (docs/validation.md, the
//! wetting case's settling panel).

use crate::support::{self, scene};
use dropmpi::analysis::{analyse_dir, Options};

/// The angle the validation case allows around the asked one.
const TOLERANCE_DEG: f64 = 5.0;

#[test]
fn the_shipped_sessile_drop_shows_the_contact_angle_it_asks_for() {
    let text = std::fs::read_to_string(scene("sessile.toml")).unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let asked = table["wall"]["contact_angle"]
        .as_float()
        .expect("input/sessile.toml asks for an angle");
    let out = support::scratch("run", "sessile-angle").join("out");
    let sets = ["run.end_time=600", "output.snapshot_every=500"];
    support::run_expecting(2, &scene("sessile.toml"), &sets, &out, &[], 0);
    // The resolved scene the run wrote holds the a_w the angle chose.
    let resolved: toml::Table = toml::from_str(&std::fs::read_to_string(out.join("scene.toml")).unwrap()).unwrap();
    let a_w = resolved["wall"]["a_w"]
        .as_float()
        .expect("the resolved scene has wall.a_w");
    let a = analyse_dir(&out, &Options::default()).unwrap();
    let settled: Vec<f64> = a
        .snapshots
        .iter()
        .filter(|s| s.time >= 300.0)
        .filter_map(|s| s.main.as_ref().and_then(|m| m.contact_angle_deg))
        .collect();
    assert!(
        settled.len() >= 5,
        "only {} snapshots with an angle after t 300",
        settled.len()
    );
    let mean = settled.iter().sum::<f64>() / settled.len() as f64;
    println!(
        "asked {asked} deg (resolved a_w {a_w:.4}); measured {mean:.1} deg (mean of {} snapshots, t 300-600)",
        settled.len()
    );
    assert!(
        (mean - asked).abs() <= TOLERANCE_DEG,
        "asked {asked} deg, the drop shows {mean:.1} deg"
    );
}
