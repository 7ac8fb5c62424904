//! The film-resolution rule (`wall.film_warning`, src/run/film_watch.rs): the
//! paper-sized drop of `input/impact.toml` spreads into a film that thins
//! below 2 H within 3 ms; the run log warns once, and the report names the
//! drop size that would keep the film above 2 H, from the thinnest film of
//! `diagnostics.csv`. With the key at 0 the log says nothing about the film.

use crate::support::{self, scene};
use dropmpi::run::film_watch::{diameter_to_keep, equivalent_diameter};

#[test]
fn the_size_that_keeps_a_film_grows_with_how_thin_it_got() {
    assert_eq!(diameter_to_keep(79.2, 0.5, 2.0), Some(316.8));
    // A film already thick enough needs no larger drop.
    assert_eq!(diameter_to_keep(79.2, 3.0, 2.0), Some(79.2));
    assert_eq!(diameter_to_keep(79.2, 0.0, 2.0), None);
    let d = 12.5;
    assert!((equivalent_diameter(2, std::f64::consts::PI * d * d / 4.0) - d).abs() < 1e-12);
    assert!((equivalent_diameter(3, std::f64::consts::PI * d * d * d / 6.0) - d).abs() < 1e-12);
}

#[test]
fn a_film_thinner_than_the_threshold_is_warned_about_with_the_size_that_keeps_it() {
    let base = [
        "drop.0.diameter=19.8",
        "units.end=\"3 ms\"",
        "output.snapshot_every=100000",
    ];
    let out = support::scratch("run", "film-warn").join("out");
    let stderr = support::run_expecting(1, &scene("impact.toml"), &base, &out, &[], 0);
    let d = support::diagnostics(&out);
    let thinnest = d["thinnest_film_over_H"]
        .iter()
        .copied()
        .filter(|t| !t.is_nan())
        .fold(f64::INFINITY, f64::min);
    println!("thinnest film {thinnest:.3} H by 3 ms");
    assert!(thinnest < 2.0 && thinnest > 0.0, "thinnest film {thinnest} H");
    let warnings = stderr.matches("film: the liquid's film on the wall is").count();
    assert_eq!(warnings, 1, "{stderr}");
    assert!(stderr.contains("below wall.film_warning = 2 H"), "{stderr}");
    // The report: a drop of D 19.8 * 2 / thinnest.
    let report = stderr
        .lines()
        .find(|l| l.contains("film: thinnest"))
        .unwrap_or_else(|| panic!("no film report: {stderr}"));
    let keep: f64 = report
        .split("a drop of D ")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no size in: {report}"));
    let expected = 19.8 * 2.0 / thinnest;
    assert!((keep - expected).abs() <= 0.51, "{report}: expected D {expected:.1}");
    assert!(report.contains(&format!("thinnest {thinnest:.2} H")), "{report}");

    let out = support::scratch("run", "film-quiet").join("out");
    let mut sets = base.to_vec();
    sets.push("wall.film_warning=0");
    let stderr = support::run_expecting(1, &scene("impact.toml"), &sets, &out, &[], 0);
    assert!(!stderr.contains("film:"), "{stderr}");
}
