//! A liquid, not a polycrystal (issue 13; docs/validation.md, the liquid case):
//! a small drop at rest under the model the impact scenes ship with
//! (`input/impact.toml`'s kernel and `[pair_noise]`) has a bulk median
//! |psi6| below 0.6, where the paper's model has crystallised above it by
//! the same time. Both numbers come from `dropmpi analyse`.

use crate::support::{self, scene};
use dropmpi::analysis::{analyse_dir, Options};

/// The liquid's threshold of the validation case (docs/validation.md).
const PSI6_LIQUID: f64 = 0.6;

/// The model keys of `input/impact.toml` as `--set` arguments: its kernel
/// and its `[pair_noise]` section, whatever they are.
fn impact_model_sets() -> Vec<String> {
    let text = std::fs::read_to_string(scene("impact.toml")).unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let mut sets = Vec::new();
    if let Some(kernel) = table["material"].get("kernel") {
        sets.push(format!("material.kernel={kernel}"));
    }
    if let Some(toml::Value::Table(noise)) = table.get("pair_noise") {
        for (k, v) in noise {
            sets.push(format!("pair_noise.{k}={v}"));
        }
    }
    sets
}

/// The bulk median |psi6| at the end of a D 25.5 drop (about 480 particles),
/// round, isothermal with eta 0.5, at rest until t = 300.
fn psi6_at_rest(name: &str, model: &[String]) -> f64 {
    let out = support::scratch("run", name).join("out");
    let mut sets: Vec<String> = [
        "drop.0.diameter=25.5",
        "drop.0.stretch=1.0",
        "run.end_time=300",
        "output.snapshot_every=100000",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.extend(model.iter().cloned());
    support::run_expecting(1, &scene("validate/liquid.toml"), &sets, &out, &[], 0);
    let a = analyse_dir(&out, &Options::default()).unwrap();
    a.order.psi6_median_last.expect("a bulk psi6")
}

#[test]
fn a_small_drop_at_rest_is_a_liquid_under_the_impact_model_and_a_crystal_under_the_papers() {
    let model = impact_model_sets();
    assert!(
        !model.is_empty(),
        "input/impact.toml ships the paper's model: nothing to compare"
    );
    let liquid = psi6_at_rest("liquid-impact-model", &model);
    let paper = psi6_at_rest("liquid-paper-model", &[]);
    println!(
        "bulk median |psi6| at t 300: impact model ({}) {liquid:.3}, paper model {paper:.3}",
        model.join(" ")
    );
    assert!(
        liquid < PSI6_LIQUID,
        "under {model:?} the drop's bulk |psi6| is {liquid:.3}, not below {PSI6_LIQUID}"
    );
    assert!(
        paper > PSI6_LIQUID,
        "the paper's model gives {paper:.3}: the measure no longer tells a crystal"
    );
}
