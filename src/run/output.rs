//! Everything a run writes, as one `Output` value: the resolved scene and
//! provenance, snapshots with their XDMF series, `diagnostics.csv` and the
//! checkpoint. Every I/O outcome is agreed among the ranks, so that a
//! failure on one rank (rank 0 alone writes the CSV) stops all of them with
//! its message.

use super::simulation::Simulation;
use super::RunError;
use crate::diagnostics::{self, Diagnostics};
use crate::domain::Domain;
use crate::io::checkpoint;
use crate::io::csv::CsvWriter;
use crate::io::provenance;
use crate::io::snapshot::{self, SnapshotMeta};
use crate::io::xdmf;
use crate::scene::schema::Scene;
use crate::scene::units::UnitMap;
use crate::scene::validate::Setup;
use std::path::{Path, PathBuf};

/// The output of one run on this rank.
pub struct Output<'d, const D: usize> {
    domain: &'d Domain,
    snapshots: PathBuf,
    checkpoint_path: PathBuf,
    /// The scene's physics fingerprint, stored in checkpoints.
    fingerprint: String,
    /// The XDMF time series (rank 0 writes it; a restart continues it).
    series: xdmf::Series,
    csv: CsvWriter,
    units: Option<UnitMap>,
    /// The wall surface, for the heights in diagnostics.
    wall_top: Option<f64>,
    mass: f64,
    h: f64,
    h_long: f64,
    /// Every particle, for the XDMF sidecars.
    n_total: usize,
}

/// The scene's fingerprint for checkpoints (`checkpoint::physics_fingerprint`).
pub fn scene_fingerprint(scene: &Scene) -> String {
    match toml::Value::try_from(scene) {
        Ok(toml::Value::Table(t)) => checkpoint::physics_fingerprint(&t),
        _ => String::new(),
    }
}

impl<'d, const D: usize> Output<'d, D> {
    /// Create the output directory, write the resolved scene and the
    /// provenance, and open `diagnostics.csv` (continued after a restart at
    /// `restart_step`). Collective: measures the state for the CSV header.
    pub fn create(
        setup: &Setup,
        sim: &Simulation<'d, D>,
        output_dir: &Path,
        restart_step: Option<u64>,
        n_total: usize,
    ) -> Result<Self, RunError> {
        let domain = sim.domain;
        let scene = &setup.scene;
        let agreed = |r: Result<(), String>| domain.agree(r).map_err(RunError::Io);
        let snapshots = output_dir.join("snapshots");
        agreed(
            std::fs::create_dir_all(&snapshots).map_err(|e| format!("{}: cannot create: {e}", snapshots.display())),
        )?;
        let record = if domain.is_root() {
            write_scene_record(scene, output_dir, domain.size as u64)
        } else {
            Ok(())
        };
        agreed(record)?;
        let series = match restart_step {
            Some(_) if domain.is_root() => xdmf::Series::resume(&snapshots),
            _ => xdmf::Series::default(),
        };
        let wall_top = scene.wall.as_ref().map(|w| w.y);
        let csv_path = output_dir.join("diagnostics.csv");
        let header: Vec<String> = {
            let d = diagnostics::measure(domain, &sim.particles, &sim.physics, &sim.neighbors, wall_top);
            diagnostics_row(sim, &d, setup.units.as_ref(), scene.material.h_long())
                .iter()
                .map(|c| c.0.to_string())
                .collect()
        };
        let created = match restart_step {
            Some(step) => CsvWriter::resume(&csv_path, &header, step, domain.is_root()),
            None => CsvWriter::create(&csv_path, &header, domain.is_root()),
        }
        .map_err(|e| format!("{}: {e}", csv_path.display()));
        agreed(created.as_ref().map(|_| ()).map_err(String::clone))?;
        let csv = created.map_err(RunError::Io)?;
        Ok(Self {
            domain,
            snapshots,
            checkpoint_path: output_dir.join("checkpoint.h5"),
            fingerprint: scene_fingerprint(scene),
            series,
            csv,
            units: setup.units,
            wall_top,
            mass: scene.material.mass,
            h: scene.material.h,
            h_long: scene.material.h_long(),
            n_total,
        })
    }

    fn agreed(&self, r: Result<(), String>) -> Result<(), RunError> {
        self.domain.agree(r).map_err(RunError::Io)
    }

    /// Write `snapshots/snap_<step>.h5` and its XDMF entry. Collective.
    pub fn snapshot(&mut self, sim: &Simulation<D>) -> Result<(), RunError> {
        let path = self.snapshots.join(format!("snap_{:08}.h5", sim.step));
        let meta = SnapshotMeta {
            time: sim.time,
            step: sim.step,
            length_unit_m: self.units.map(|u| u.length),
            time_unit_s: self.units.map(|u| u.time),
            mass: self.mass,
            h: self.h,
            h_long: self.h_long,
        };
        self.agreed(snapshot::write_snapshot(
            self.domain,
            &path,
            &sim.particles,
            &sim.physics,
            &meta,
        ))?;
        let sidecar = if self.domain.is_root() {
            self.series.add(&self.snapshots, sim.step, self.n_total, D, sim.time)
        } else {
            Ok(())
        };
        self.agreed(sidecar)
    }

    /// Measure the state (collective) without writing it.
    pub fn measure(&self, sim: &Simulation<D>) -> Diagnostics {
        diagnostics::measure(self.domain, &sim.particles, &sim.physics, &sim.neighbors, self.wall_top)
    }

    /// Measure the state and append its row to `diagnostics.csv`. Collective.
    pub fn row(&mut self, sim: &Simulation<D>) -> Result<Diagnostics, RunError> {
        let d = self.measure(sim);
        let values: Vec<f64> = diagnostics_row(sim, &d, self.units.as_ref(), self.h_long)
            .iter()
            .map(|c| c.1)
            .collect();
        let written = self.csv.row(&values).map_err(|e| format!("diagnostics.csv: {e}"));
        self.agreed(written)?;
        Ok(d)
    }

    /// Flush `diagnostics.csv` on this rank only (on the way out of a failed run).
    pub fn flush_rows(&mut self) -> std::io::Result<()> {
        self.csv.flush()
    }

    /// Flush `diagnostics.csv`, agreed among the ranks.
    pub fn flush_rows_agreed(&mut self) -> Result<(), RunError> {
        let flushed = self.csv.flush().map_err(|e| format!("diagnostics.csv: {e}"));
        self.agreed(flushed)
    }

    /// Where checkpoints go.
    pub fn checkpoint_path(&self) -> &Path {
        &self.checkpoint_path
    }

    /// Write `checkpoint.h5` (after flushing the CSV, so a restart continues
    /// from complete rows). Collective.
    pub fn checkpoint(&mut self, sim: &Simulation<D>) -> Result<(), RunError> {
        self.flush_rows_agreed()?;
        let bounds = sim.limits.bounds;
        let clock = checkpoint::Clock {
            step: sim.step,
            time: sim.time,
            dt: sim.dt,
            box_min: bounds.min.as_slice().to_vec(),
            box_max: bounds.max.as_slice().to_vec(),
            rebuild_next: sim.rebuild_next(),
        };
        self.agreed(checkpoint::write_checkpoint(
            self.domain,
            &self.checkpoint_path,
            &sim.particles,
            sim.list_positions(),
            &clock,
            &self.fingerprint,
        ))?;
        if self.domain.is_root() {
            log::info!(
                "checkpoint at step {} (t = {}) written to {}",
                sim.step,
                sim.time,
                self.checkpoint_path.display()
            );
        }
        Ok(())
    }
}

/// `scene.toml` (every value as resolved, with the real output directory:
/// `--output` may differ from `output.dir`) and `provenance.toml`. Rank 0.
fn write_scene_record(scene: &Scene, output_dir: &Path, ranks: u64) -> Result<(), String> {
    let mut recorded = scene.clone();
    recorded.output.dir = output_dir.display().to_string();
    let header = "# Every value of the scene as dropmpi resolved it (defaults and [units] filled in).\n";
    toml::to_string(&recorded)
        .map_err(|e| format!("cannot serialise the scene: {e}"))
        .and_then(|resolved| {
            let path = output_dir.join("scene.toml");
            std::fs::write(&path, format!("{header}{resolved}")).map_err(|e| format!("{}: {e}", path.display()))
        })
        // What made this output (a restart rewrites it): src/io/provenance.rs.
        .and_then(|()| provenance::write(output_dir, ranks, scene.decomposition.threads as u64))
}

/// One row of diagnostics.csv as (column, value) pairs: the header is the
/// list of names, so the two cannot drift apart. Collective (m4 in 2D).
/// The film is given over `h_long` (H), blank while the liquid is off the wall.
fn diagnostics_row<const D: usize>(
    sim: &Simulation<D>,
    d: &Diagnostics,
    units: Option<&UnitMap>,
    h_long: f64,
) -> Vec<(&'static str, f64)> {
    let mut row = vec![
        ("step", sim.step as f64),
        ("time", sim.time),
        ("dt", sim.dt),
        ("kinetic_energy", d.kinetic_energy),
        ("internal_energy", d.internal_energy),
        ("potential_energy", d.potential_energy),
        ("total_energy", d.total_energy),
        ("spread_diameter", d.spread_diameter),
        ("apex_height", d.apex_height),
        ("bottom_height", d.bottom_height),
        ("max_density", d.max_density),
        ("n_fluid", d.n_fluid as f64),
        ("thinnest_film_over_H", d.thinnest_film.map_or(f64::NAN, |t| t / h_long)),
    ];
    for (name, value) in ["com_x", "com_y", "com_z"].iter().zip(&d.center_of_mass) {
        row.push((name, *value));
    }
    for (name, value) in ["momentum_x", "momentum_y", "momentum_z"].iter().zip(&d.momentum) {
        row.push((name, *value));
    }
    row.push(("n_excluded", d.n_excluded as f64));
    row.push(("excluded_energy", d.excluded_energy));
    if D == 2 {
        row.push(("shape_m4", fourfold_of(sim)));
    }
    if let Some(u) = units {
        row.extend([
            ("time_ms", sim.time * u.time * 1e3),
            ("spread_diameter_mm", d.spread_diameter * u.length * 1e3),
            ("apex_height_mm", d.apex_height * u.length * 1e3),
            ("bottom_height_mm", d.bottom_height * u.length * 1e3),
        ]);
    }
    row
}

/// m4 of the fluid of a 2D simulation, over all ranks (collective).
fn fourfold_of<const D: usize>(sim: &Simulation<D>) -> f64 {
    let p = &sim.particles;
    let pts: Vec<[f64; 2]> = (0..p.n_owned)
        .filter(|&i| p.is_fluid(i))
        .map(|i| [p.position[i][0], p.position[i][1]])
        .collect();
    diagnostics::fourfold_mode_in(sim.domain, &pts)
}
