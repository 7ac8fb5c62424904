//! `[time]` and `[relax]`: their values, and their steps against the
//! stability limit of the initial state. The limit is the run's own rule,
//! `integrate::StepRule`, applied to an estimate of the initial extremes.

use super::checks::{err, positive};
use crate::integrate::{StateExtremes, StepRule};
use crate::physics::eos::{heat_capacity, VdwEos};
use crate::scene::init::lattice_density;
use crate::scene::schema::{Relax, Scene, TimeStep, TimeStepMode};
use crate::scene::SceneError;

/// The values of `[time]` and `[relax]` (their steps against the stability
/// limit are checked at the end: `step_limits`).
pub(super) fn time_and_relax(time: &TimeStep, relax: Option<&Relax>) -> Result<(), SceneError> {
    positive("time.dt", time.dt)?;
    if !(time.cfl > 0.0 && time.cfl <= 1.0) {
        return Err(err(
            "time.cfl",
            format!("{} is outside (0, 1]", time.cfl),
            "0 < cfl <= 1 (default 0.25)",
        ));
    }
    if let Some(cap) = time.dt_max {
        positive("time.dt_max", cap)?;
    }
    if let Some(relax) = relax {
        positive("relax.dt", relax.dt)?;
        if !(relax.damping >= 0.0 && relax.damping < 1.0) {
            return Err(err(
                "relax.damping",
                format!("{} is outside [0, 1)", relax.damping),
                "a fraction in [0, 1), default 0.01",
            ));
        }
    }
    Ok(())
}

/// The run's time-step rule for this scene, as `Physics::from_scene` builds
/// its physics: eta = max(shear, bulk), with the shear from
/// `viscosity.shear` or `viscosity.kinematic` times the liquid's density.
pub fn step_rule(scene: &Scene, rho_liquid: f64) -> StepRule {
    let m = &scene.material;
    StepRule {
        h: m.h,
        cfl: scene.time.cfl,
        viscosity: scene
            .viscosity
            .as_ref()
            .map_or(0.0, |v| v.dynamic_shear(rho_liquid).max(v.bulk)),
        kappa: scene.conduction.as_ref().map_or(0.0, |c| c.kappa),
        heat_capacity: heat_capacity(scene.dimension, m.k),
    }
}

/// An estimate of the initial state's extremes: the sound speed of the
/// densest of the lattice and the relaxed liquid (at the thermostat's
/// temperature if it sets one), the fastest given drop speed, no
/// acceleration, and the liquid's density as the smallest density.
pub fn initial_extremes(scene: &Scene, eos: &VdwEos, rho_liquid: f64) -> StateExtremes {
    let m = &scene.material;
    let temperature = scene
        .thermostat
        .as_ref()
        .and_then(|t| t.temperature)
        .unwrap_or(m.temperature);
    let mut c_max: f64 = eos.sound_speed_sq(rho_liquid, temperature).sqrt();
    let mut v_max: f64 = 0.0;
    for drop in &scene.drops {
        let rho = lattice_density(scene.dimension, drop.spacing, m.h, m.mass, m.kernel);
        c_max = c_max.max(eos.sound_speed_sq(rho, temperature).sqrt());
        if let Some(v) = &drop.velocity {
            v_max = v_max.max(v.iter().map(|x| x * x).sum::<f64>().sqrt());
        }
    }
    StateExtremes {
        sound_speed_max: c_max,
        speed_max: v_max,
        acceleration_max: 0.0,
        density_min: rho_liquid,
    }
}

/// The time-step limit of docs/model.md §21 for the initial state:
/// `step_rule(..).limit(&initial_extremes(..))`, the CFL, viscous
/// (shear and bulk) and conduction limits; no force limit.
pub fn initial_step_limit(scene: &Scene, eos: &VdwEos, rho_liquid: f64) -> f64 {
    step_rule(scene, rho_liquid).limit(&initial_extremes(scene, eos, rho_liquid))
}

/// A fixed `time.dt`, and `relax.dt`, against the stability limit of the
/// initial state (relaxation starts at rest: without the drops' speeds).
pub(super) fn step_limits(scene: &Scene, eos: &VdwEos, rho_liquid: f64) -> Result<(), SceneError> {
    let rule = step_rule(scene, rho_liquid);
    let extremes = initial_extremes(scene, eos, rho_liquid);
    if scene.time.mode == TimeStepMode::Fixed {
        let limit = rule.limit(&extremes);
        if scene.time.dt > limit {
            return Err(err(
                "time.dt",
                format!(
                    "fixed dt {} is above the stability limit {limit:.4} of the initial state",
                    scene.time.dt
                ),
                &format!("dt <= {limit:.4}, or time.mode = \"adaptive\""),
            ));
        }
    }
    if let Some(relax) = &scene.relax {
        let at_rest = StateExtremes {
            speed_max: 0.0,
            ..extremes
        };
        let limit = rule.limit(&at_rest);
        if relax.dt > limit {
            return Err(err(
                "relax.dt",
                format!(
                    "{} is above the stability limit {limit:.4} of the drops at rest",
                    relax.dt
                ),
                &format!("relax.dt <= {limit:.4}"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{initial_extremes, initial_step_limit, step_rule};
    use crate::integrate::{self, StateExtremes, StepRule};
    use crate::physics::eos::VdwEos;
    use crate::scene::{parse, validate::validate, Scene};

    const DISK: &str = "dimension = 2\n[output]\ndir = \"out/x\"\n[run]\nsteps = 10\n[[drop]]\nshape = \"disk\"\ndiameter = 10.0\nspacing = 0.8\ncenter = [0.0, 0.0]\nvelocity = [0.0, -1.5]\n";

    fn scene(extra: &str, sets: &[&str]) -> Scene {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        parse(&format!("{DISK}{extra}"), &sets).expect("parses")
    }

    fn eos(scene: &Scene) -> (VdwEos, f64) {
        let m = &scene.material;
        let eos = VdwEos {
            a: m.a,
            b: m.b,
            k: m.k,
            continued_above: m.continued_above,
        };
        let rho = eos.zero_pressure_liquid_density(m.temperature).unwrap();
        (eos, rho)
    }

    #[test]
    fn the_fixed_step_limit_includes_a_bulk_viscosity_larger_than_the_shear_one() {
        // Before the shared rule, validation took nu = shear/rho and ignored
        // eta_v; the run uses max(eta, eta_v).
        let shear_only = scene("[viscosity]\nshear = 0.1\n", &[]);
        let with_bulk = scene("[viscosity]\nshear = 0.1\nbulk = 50.0\n", &[]);
        let (eos, rho) = eos(&shear_only);
        let shear_limit = initial_step_limit(&shear_only, &eos, rho);
        let bulk_limit = initial_step_limit(&with_bulk, &eos, rho);
        let h_e = 0.5 * with_bulk.material.h;
        assert_eq!(bulk_limit.to_bits(), (0.125 * h_e * h_e * rho / 50.0).to_bits());
        assert!(bulk_limit < 0.2 * shear_limit, "{bulk_limit} {shear_limit}");
        // A fixed dt between the two limits: accepted without the bulk
        // viscosity, refused with it (the old estimate accepted both).
        let dt = (bulk_limit * shear_limit).sqrt();
        let fixed = ["time.mode=fixed".to_string(), format!("time.dt={dt}")];
        let fixed: Vec<&str> = fixed.iter().map(|s| s.as_str()).collect();
        validate(scene("[viscosity]\nshear = 0.1\n", &fixed)).expect("below the shear limit");
        let e = validate(scene("[viscosity]\nshear = 0.1\nbulk = 50.0\n", &fixed)).expect_err("refused");
        assert_eq!(e.key, "time.dt", "{e}");
        assert!(e.message.contains(&format!("stability limit {bulk_limit:.4}")), "{e}");
        // relax.dt too (at rest, the bulk limit is the same).
        let relax = scene(
            "[viscosity]\nshear = 0.1\nbulk = 50.0\n[relax]\nsteps = 10\n",
            &[&format!("relax.dt={dt}")],
        );
        let e = validate(relax).expect_err("refused");
        assert_eq!(e.key, "relax.dt", "{e}");
    }

    /// The validation's rule is the run's rule for the physics the run builds
    /// from the same scene, and gives the same bits for the same extremes.
    fn agrees<const D: usize>(scene: Scene) {
        let setup = validate(scene).expect("valid");
        let (scene, rho) = (&setup.scene, setup.rho_liquid);
        let physics = crate::physics::Physics::<D>::from_scene(scene, rho);
        let cfl = scene.time.cfl;
        assert_eq!(step_rule(scene, rho), StepRule::of(&physics, cfl));
        let initial = initial_extremes(scene, &physics.eos, rho);
        let run = integrate::step_limit(&initial, &physics, cfl);
        assert_eq!(run.to_bits(), initial_step_limit(scene, &physics.eos, rho).to_bits());
        for e in [
            initial,
            StateExtremes {
                acceleration_max: 40.0,
                ..initial
            },
            StateExtremes {
                sound_speed_max: 0.0,
                speed_max: 0.0,
                acceleration_max: 0.0,
                density_min: 0.3,
            },
            StateExtremes {
                density_min: f64::INFINITY,
                ..initial
            },
        ] {
            let run = integrate::step_limit(&e, &physics, cfl);
            assert_eq!(run.to_bits(), step_rule(scene, rho).limit(&e).to_bits(), "{e:?}");
        }
    }

    #[test]
    fn the_validation_limit_and_the_run_limit_agree() {
        agrees::<2>(scene("", &[]));
        agrees::<2>(scene("[viscosity]\nkinematic = 0.3\nbulk = 0.9\n", &[]));
        agrees::<2>(scene("[viscosity]\nshear = 2.0\nbulk = 0.5\n", &[]));
        agrees::<2>(scene("[viscosity]\nshear = 0.5\n[conduction]\nkappa = 4.0\n", &[]));
        agrees::<3>(scene(
            "[conduction]\nkappa = 40.0\n[viscosity]\nbulk = 3.0\n",
            &[
                "dimension=3",
                "drop.0.center=[0,0,0]",
                "drop.0.velocity=[0,0,-1]",
                "drop.0.diameter=6",
            ],
        ));
    }
}
