//! The budgets of a run from its diagnostics.csv (docs/analysis.md): finite
//! values, the densest particle, fluid plus excluded count, the momentum
//! drift without external forces, and the energy budget in energy mode
//! (total plus what excluded particles carried out of the box).

use crate::io::csv::read_columns;
use crate::scene::schema::Scene;
use serde::Serialize;
use std::path::Path;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Budget {
    pub rows: usize,
    /// Every column finite, but spread, apex and bottom (infinite when no
    /// particle is attached: a gas) and the thinnest film (NaN while the
    /// liquid is off the wall; the other columns catch a state gone bad).
    pub finite: bool,
    pub max_density: f64,
    /// Fluid plus excluded particles the same in every row.
    pub count_conserved: bool,
    /// No wall and no gravity: no external force, the momentum is conserved.
    pub free: bool,
    /// The largest |P(t) - P(0)|, and its scale: the fluid's mass times its
    /// largest r.m.s. speed, sqrt(2 M KE_max).
    pub momentum_drift: f64,
    pub momentum_scale: f64,
    /// momentum_drift / momentum_scale, when `free`.
    pub momentum_rel: Option<f64>,
    /// No thermostat: the energy is integrated.
    pub energy_mode: bool,
    /// The largest |E(t) - E(0)| / |E(0)| of E = total + excluded energy, in energy mode.
    pub energy_rel: Option<f64>,
    /// The same drift over the largest kinetic energy.
    pub energy_per_ke: Option<f64>,
}

/// The budget of the run in `dir`; `None` without diagnostics.csv rows.
pub fn budget(dir: &Path, scene: &Scene) -> Result<Option<Budget>, String> {
    let path = dir.join("diagnostics.csv");
    if !path.exists() {
        return Ok(None);
    }
    let d = read_columns(&path)?;
    let col = |name: &str| -> Result<&Vec<f64>, String> {
        d.get(name)
            .ok_or_else(|| format!("{}: no column '{name}'", path.display()))
    };
    let rows = col("step")?.len();
    if rows == 0 {
        return Ok(None);
    }
    let zeros = vec![0.0; rows];
    let excluded = d.get("n_excluded").unwrap_or(&zeros);
    let excluded_energy = d.get("excluded_energy").unwrap_or(&zeros);
    let count: Vec<f64> = col("n_fluid")?.iter().zip(excluded).map(|(f, e)| f + e).collect();
    let kinetic = col("kinetic_energy")?;
    let ke_max = kinetic.iter().copied().fold(0.0, f64::max);
    let mass = scene.material.mass * count[0];
    let axes: Vec<&Vec<f64>> = ["momentum_x", "momentum_y", "momentum_z"]
        .iter()
        .filter_map(|k| d.get(*k))
        .collect();
    let momentum_drift = (0..rows)
        .map(|r| axes.iter().map(|a| (a[r] - a[0]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    let momentum_scale = (2.0 * mass * ke_max).sqrt();
    let free = scene.wall.is_none() && scene.gravity.is_none();
    let energy_mode = scene.thermostat.is_none();
    let budget: Vec<f64> = col("total_energy")?
        .iter()
        .zip(excluded_energy)
        .map(|(e, x)| e + x)
        .collect();
    let energy_drift = budget.iter().map(|e| (e - budget[0]).abs()).fold(0.0, f64::max);
    Ok(Some(Budget {
        rows,
        finite: d
            .iter()
            .filter(|(k, _)| {
                !["spread_diameter", "apex_height", "bottom_height", "thinnest_film"]
                    .iter()
                    .any(|c| k.starts_with(c))
            })
            .all(|(_, v)| v.iter().all(|x| x.is_finite())),
        max_density: col("max_density")?.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        count_conserved: count.iter().all(|&n| n == count[0]),
        free,
        momentum_drift,
        momentum_scale,
        momentum_rel: free.then(|| momentum_drift / momentum_scale),
        energy_mode,
        energy_rel: energy_mode.then(|| energy_drift / budget[0].abs()),
        energy_per_ke: (energy_mode && ke_max > 0.0).then(|| energy_drift / ke_max),
    }))
}
