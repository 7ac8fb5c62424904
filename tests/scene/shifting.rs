//! `[shifting]` (src/scene/validate/effects.rs): each key out of its range
//! is refused with one line that names the key and the allowed range; the
//! section's defaults and the range's ends are accepted.

use dropmpi::scene::{self, validate, SceneError};

use crate::support;

/// A small isothermal drop with `[shifting]` and the given `--set`s.
fn validated(sets: &[&str]) -> Result<validate::Setup, SceneError> {
    let out = std::env::temp_dir().join("dropmpi-scene-shifting-unused");
    let text = support::scene_text(&out, &format!("{}[shifting]\n", support::DROP));
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    scene::parse(&text, &sets).and_then(validate::validate)
}

#[test]
fn shifting_out_of_range_is_refused_in_one_line() {
    let setup = validated(&[]).expect("[shifting] with its defaults is valid");
    let s = setup.scene.shifting.as_ref().expect("the section is kept");
    assert_eq!((s.coefficient, s.max_fraction, s.surface), (0.001, 0.05, 0.9));
    for ok in [
        "shifting.coefficient=0.5",
        "shifting.coefficient=1e-6",
        "shifting.max_fraction=0.5",
        "shifting.surface=1.0",
    ] {
        if let Err(e) = validated(&[ok]) {
            panic!("{ok} refused: {e}");
        }
    }
    for (set, key, range) in [
        ("shifting.coefficient=0", "shifting.coefficient", "(0, 0.5]"),
        ("shifting.coefficient=-0.01", "shifting.coefficient", "(0, 0.5]"),
        ("shifting.coefficient=0.51", "shifting.coefficient", "(0, 0.5]"),
        ("shifting.coefficient=nan", "shifting.coefficient", "(0, 0.5]"),
        ("shifting.coefficient=inf", "shifting.coefficient", "(0, 0.5]"),
        ("shifting.max_fraction=0", "shifting.max_fraction", "(0, 0.5]"),
        ("shifting.max_fraction=2", "shifting.max_fraction", "(0, 0.5]"),
        ("shifting.surface=0", "shifting.surface", "(0, 1]"),
        ("shifting.surface=1.5", "shifting.surface", "(0, 1]"),
    ] {
        let e = validated(&[set]).expect_err(set);
        let line = e.to_string();
        println!("{set}: {line}");
        assert_eq!(e.key, key, "{set}: {line}");
        assert!(!line.contains('\n'), "one line: {line}");
        assert!(e.message.contains(range), "{set}: {line}");
        assert!(
            e.allowed.starts_with("0 < "),
            "{set}: the allowed range is given: {line}"
        );
    }
    // A key the section does not have.
    let e = validated(&["shifting.strength=1"]).expect_err("unknown key");
    println!("shifting.strength=1: {e}");
    assert!(!e.to_string().contains('\n'));
}
