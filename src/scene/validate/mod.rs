//! Scene validation: every check that can be made before any particle moves,
//! each failing with one `SceneError` line. Also resolves `[units]` into
//! reduced values, so that the resolved scene is self-contained.
//!
//! One file per group of schema sections (`schema.rs`): `output` (`[output]`,
//! `[run]`, `[checkpoint]`, `[decomposition]`), `material` (the vdW liquid
//! and its window of lattice spacings), `time` (`[time]`, `[relax]` and
//! their steps against the stability limit), `effects`, `wall`, `domain`,
//! `drops` and `units`; `checks` holds the checks they share. `validate`
//! calls them in a fixed order, and the first failing check is the one
//! reported, so the order is part of the interface.

mod checks;
mod domain;
mod drops;
mod effects;
mod material;
mod output;
mod time;
mod units;
mod wall;

pub use checks::{MAX_COORDINATE_IN_H, MAX_SPEED};
pub use drops::estimated_drop_particles;
pub use material::liquid_spacing_window;
pub use time::{initial_extremes, initial_step_limit, step_rule};
pub use wall::{barrier_terms, estimated_wall_particles, MAX_BARRIER_TERMS};

use super::schema::Scene;
use super::units::UnitMap;
use super::SceneError;
use checks::err;

/// A validated scene with its units resolved.
#[derive(Clone, Debug)]
pub struct Setup {
    pub scene: Scene,
    pub units: Option<UnitMap>,
    /// Density of the free liquid at T0 (zero pressure).
    pub rho_liquid: f64,
    /// `wall.contact_angle` resolved into a_w (written into the scene's wall.a_w).
    pub contact_angle: Option<crate::scene::contact_angle::Resolved>,
}

impl Setup {
    /// The wall's attraction in words, for the run log and `dropmpi check`:
    /// a_w and, when it came from `wall.contact_angle`, the calibration it
    /// was interpolated from. None without a wall.
    pub fn wall_attraction_summary(&self) -> Option<String> {
        let w = self.scene.wall.as_ref()?;
        let a_w = w.a_w.unwrap_or(0.0);
        let source = match (&self.contact_angle, w.contact_angle) {
            (Some(_), Some(180.0)) => {
                " from wall.contact_angle = 180 deg: the wall without attraction".to_string()
            }
            (Some(r), Some(angle)) => format!(
                " from wall.contact_angle = {angle} deg: a_w/a = {:.4}, interpolated between (a_w/a {}, {} deg) and ({}, {} deg) of the calibration at D {} (src/scene/contact_angle.csv)",
                r.a_w_over_a, r.between[0].0, r.between[0].1, r.between[1].0, r.between[1].1, r.diameter
            ),
            _ => String::new(),
        };
        Some(format!("{} wall, attraction a_w = {a_w:.6}{source}", w.shape.name()))
    }
}

/// Check the scene and resolve its units.
pub fn validate(mut scene: Scene) -> Result<Setup, SceneError> {
    let d = scene.dimension;
    if d != 2 && d != 3 {
        return Err(err("dimension", format!("{d} is not supported"), "2 or 3"));
    }
    output::output_and_run(&scene.output, &scene.run)?;
    let liquid = material::material(&scene.material)?;
    let h = scene.material.h;
    time::time_and_relax(&scene.time, scene.relax.as_ref())?;
    effects::effects(&scene, h, liquid.critical_temperature)?;
    if let Some(w) = &scene.wall {
        wall::wall(w, d, h, scene.run.max_particles)?;
    }
    effects::gravity(&scene)?;
    output::checkpoint(&scene.checkpoint)?;
    output::decomposition(&scene.decomposition, d, h)?;
    if let Some(dom) = &scene.domain {
        domain::domain(dom, d, h)?;
    }
    drops::drops(&scene, &liquid.eos)?;
    drops::size(&scene)?;
    let unit_map = units::resolve(&mut scene, liquid.rho_liquid)?;
    let contact_angle = wall::resolve_adhesion(&mut scene)?;
    output::run_length(&scene.run)?;
    time::step_limits(&scene, &liquid.eos, liquid.rho_liquid)?;
    Ok(Setup {
        scene,
        units: unit_map,
        rho_liquid: liquid.rho_liquid,
        contact_angle,
    })
}

#[cfg(test)]
mod tests {
    use crate::scene::{parse, SceneError};
    use std::time::Instant;

    const DISK: &str = "dimension = 2\n[output]\ndir = \"out/x\"\n[run]\nsteps = 10\n[[drop]]\nshape = \"disk\"\ndiameter = 10.0\nspacing = 0.8\ncenter = [0.0, 0.0]\n";
    const WALL: &str = "[wall]\nx = [-20.0, 20.0]\ny = -8.0\n";

    const BLOCK: &str = "dimension = 2\n[output]\ndir = \"out/x\"\n[run]\nsteps = 10\n[[drop]]\nshape = \"block\"\nn = [10, 10]\ncenter = [0.0, 0.0]\n";

    /// Validate DISK (plus `extra` text) with overrides: the error, fast.
    fn refused(extra: &str, sets: &[&str]) -> SceneError {
        refused_in(DISK, extra, sets)
    }

    fn refused_in(base: &str, extra: &str, sets: &[&str]) -> SceneError {
        let started = Instant::now();
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let result = parse(&format!("{base}{extra}"), &sets).and_then(super::validate);
        assert!(
            started.elapsed().as_secs_f64() < 5.0,
            "validation took {:?}",
            started.elapsed()
        );
        let e = result.expect_err("refused");
        let line = e.to_string();
        assert!(!line.contains('\n') && !e.key.is_empty(), "{line}");
        e
    }

    fn accepted(extra: &str, sets: &[&str]) {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        if let Err(e) = parse(&format!("{DISK}{extra}"), &sets).and_then(super::validate) {
            panic!("refused: {e}");
        }
    }

    #[test]
    fn the_base_scenes_are_valid() {
        accepted("", &[]);
        accepted(WALL, &[]);
    }

    #[test]
    fn a_huge_h_is_refused_without_summing_a_huge_lattice() {
        // Fuzzing: h = 1e300 made the error message sum (h/spacing)^2 lattice sites: a hang.
        for h in ["1e300", "1e6"] {
            let e = refused("", &[&format!("material.h={h}"), "decomposition.skin=0.1"]);
            assert_eq!(e.key, "drop.0.spacing", "{e}");
            assert!(e.message.contains("h/spacing"), "{e}");
        }
    }

    #[test]
    fn an_absurd_particle_count_is_refused_before_any_particle_is_made() {
        let e = refused("", &["drop.0.diameter=1e6"]);
        assert_eq!(e.key, "drop.0.diameter");
        assert!(e.message.contains("more than run.max_particles = 10000000"), "{e}");
        // A block whose counts overflow an integer product.
        let e = refused_in(BLOCK, "", &["drop.0.n=[4294967296, 4294967296]"]);
        assert_eq!(e.key, "drop.0.n", "{e}");
        let e = refused_in(
            BLOCK,
            "",
            &[
                "dimension=3",
                "drop.0.center=[0,0,0]",
                "drop.0.spacing=0.83",
                "drop.0.n=[1000000000000, 1000000000000, 1000000000000]",
            ],
        );
        assert_eq!(e.key, "drop.0.n", "{e}");
        // The limit is a key: lower it, or raise it.
        let e = refused("", &["drop.0.diameter=40", "run.max_particles=1000"]);
        assert!(e.message.contains("more than run.max_particles = 1000"), "{e}");
        accepted("", &["drop.0.diameter=40"]);
        let e = refused("", &["run.max_particles=0"]);
        assert_eq!(e.key, "run.max_particles");
        // Drops and wall together.
        let e = refused(WALL, &["run.max_particles=250"]);
        assert_eq!(e.key, "run.max_particles", "{e}");
    }

    #[test]
    fn a_wall_of_absurd_size_or_cost_is_refused() {
        let e = refused(WALL, &["wall.x=[-1e9, 1e9]", "drop.0.center=[0, 0]"]);
        assert!(e.key == "wall.x" || e.key == "wall", "{e}");
        let e = refused(WALL, &["wall.spacing=1e-300"]);
        assert_eq!(e.key, "wall", "{e}");
        assert!(e.message.contains("particles"), "{e}");
        // 10,000 rows: a million particles is allowed, but the barrier
        // check would sum 7e11 terms (hours).
        let e = refused(WALL, &["wall.rows=10000"]);
        assert_eq!(e.key, "wall", "{e}");
        assert!(e.message.contains("barrier check would sum"), "{e}");
        let e = refused(WALL, &["wall.range=1e300"]);
        assert_eq!(e.key, "wall", "{e}");
    }

    #[test]
    fn coordinates_beyond_reach_and_absurd_speeds_are_refused() {
        // Fuzzing: a drop at 1e300 collapsed to a line and ran "fine".
        for (key, set) in [
            ("drop.0.center", "drop.0.center=[1e300, 0]"),
            ("drop.0.center", "drop.0.center=[0, 1e15]"),
            ("wall.y", "wall.y=-1e300"),
            ("wall.x", "wall.x=[-1e300, 1e300]"),
            ("drop.0.gap", "drop.0.gap=1e300"),
        ] {
            let e = refused(WALL, &[set]);
            assert_eq!(e.key, key, "{e}");
        }
        let e = refused("[domain]\nmin = [-1e300, -1e300]\nmax = [1e300, 1e300]\n", &[]);
        assert_eq!(e.key, "domain.min", "{e}");
        accepted("", &["drop.0.center=[200000.0, 0]"]);
        let e = refused("", &["drop.0.velocity=[1e300, 0]"]);
        assert_eq!(e.key, "drop.0.velocity", "{e}");
        accepted("", &["drop.0.velocity=[0, -999]"]);
    }

    #[test]
    fn units_whose_derived_values_overflow_are_refused() {
        let units = "[units]\ndiameter = \"2.8 mm\"\nspeed = \"0.8 m/s\"\nmodel_surface_tension = 2.3\n";
        accepted(units, &[]);
        let e = refused(units, &["units.speed=1e300 m/s"]);
        assert_eq!(e.key, "units", "{e}");
        let e = refused(units, &["units.speed=1e6 m/s"]);
        assert_eq!(e.key, "units.speed", "{e}");
        let e = refused(units, &["units.diameter=1e-300 mm"]);
        assert!(e.key.starts_with("units"), "{e}");
    }
}
