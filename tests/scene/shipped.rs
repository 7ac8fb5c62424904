//! The shipped impact scenes: `input/impact-converged.toml` is
//! `input/impact.toml` at twice the drop diameter, key for key apart from the
//! keys that grow with the drop (its size, the wall, the box, the relaxation,
//! the snapshot interval and the output directory), so that the resolution
//! series of docs/validation.md compares one physics.

use crate::support;

/// The keys that may differ, as dotted paths.
const SIZE_KEYS: [&str; 7] = [
    "drop.diameter",
    "wall.x",
    "domain.min",
    "domain.max",
    "relax.steps",
    "output.snapshot_every",
    "output.dir",
];

fn table(name: &str) -> toml::Table {
    let text = std::fs::read_to_string(support::scene(name)).unwrap();
    toml::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Remove a dotted path from a table (through an array: its first element).
fn remove(table: &mut toml::Table, path: &str) {
    let parts: Vec<&str> = path.split('.').collect();
    let (last, parents) = parts.split_last().unwrap();
    let mut here = Some(table);
    for p in parents {
        here = here.and_then(|t| match t.get_mut(*p) {
            Some(toml::Value::Table(inner)) => Some(inner),
            Some(toml::Value::Array(items)) => items.first_mut().and_then(|v| v.as_table_mut()),
            _ => None,
        });
    }
    if let Some(t) = here {
        t.remove(*last);
    }
}

#[test]
fn the_converged_impact_is_the_shipped_impact_at_twice_the_diameter() {
    let mut shipped = table("impact.toml");
    let mut converged = table("impact-converged.toml");
    let d = |t: &toml::Table| t["drop"][0]["diameter"].as_float().unwrap();
    assert_eq!(d(&converged), 2.0 * d(&shipped));
    // [units] stays: the same physical drop; only its resolution changes.
    assert_eq!(shipped["units"], converged["units"]);
    for key in SIZE_KEYS {
        remove(&mut shipped, key);
        remove(&mut converged, key);
    }
    assert_eq!(shipped, converged, "the two scenes differ in a physics key");
}
