//! The continued equation of state (`material.continued_above`, docs/model.md
//! §3): the paper-sized drop at 0.8 m/s drives its contact zone into the
//! density pole and the run stops there (exit 3); with the repulsive factor
//! continued above 0.95/b, as `input/impact.toml` ships, the same impact runs
//! through its spreading.

use crate::support::{self, scene};

#[test]
fn the_paper_sized_impact_stops_at_the_pole_and_runs_through_with_the_continued_eos() {
    let base = [
        "drop.0.diameter=19.8",
        "units.end=\"4 ms\"",
        "output.snapshot_every=100000",
    ];
    // The shipped scene without the option: the paper's equation of state.
    let dir = support::scratch("run", "eos-pole");
    let shipped = std::fs::read_to_string(scene("impact.toml")).unwrap();
    let line = "continued_above = 0.95\n";
    assert!(shipped.contains(line), "input/impact.toml no longer ships {line}");
    let paper_eos = dir.join("impact-paper-eos.toml");
    std::fs::write(&paper_eos, shipped.replace(line, "")).unwrap();
    let out = dir.join("out");
    let stderr = support::run_expecting(1, paper_eos.to_str().unwrap(), &base, &out, &[], 3);
    assert!(stderr.contains("reached 0.99/b"), "{stderr}");
    let out = support::scratch("run", "eos-continued").join("out");
    support::run_expecting(1, &scene("impact.toml"), &base, &out, &[], 0);
    let d = support::diagnostics(&out);
    let rho_max = d["max_density"].iter().copied().fold(0.0, f64::max);
    let end_ms = *d["time_ms"].last().unwrap();
    println!("continued EOS: ran to {end_ms:.2} ms, max density {rho_max:.4} (rho_x 1.9, the pole 2)");
    assert!(end_ms >= 3.99, "the run ended at {end_ms} ms");
    assert!(
        rho_max > 1.9,
        "the contact never used the continued branch (max density {rho_max})"
    );
}
