//! Prepare a run: the physics, the initial particles (from `setup/`, or this
//! rank's id block of a checkpoint), the domain box, the simulation on this
//! rank's slab, energy mode's initial u, the restart's patches, and the first state
//! check. Nothing is written here.

use super::output::scene_fingerprint;
use super::simulation::{Layout, Limits, Simulation, TimeControl};
use super::{health, RunError};
use crate::domain::grid::grid_shape;
use crate::domain::Domain;
use crate::io::checkpoint::{self, Restart};
use crate::physics::Physics;
use crate::scene::validate::Setup;
use crate::scene::SceneError;
use crate::setup::bounds::Bounds;
use crate::setup::initial_particles;
use crate::setup::part::Part;
use nalgebra::SVector;
use std::path::Path;

/// A prepared run.
pub struct Start<'d, const D: usize> {
    pub sim: Simulation<'d, D>,
    /// The checkpoint's step when restarting.
    pub restart_step: Option<u64>,
    pub n_total: u64,
    pub n_fluid: u64,
}

pub fn prepare<'d, const D: usize>(
    setup: &Setup,
    domain: &'d Domain,
    restart_from: Option<&Path>,
) -> Result<Start<'d, D>, RunError> {
    let scene = &setup.scene;
    let dec = &scene.decomposition;
    if grid_shape(domain.size as usize, dec.slabs_per_column).is_none() {
        // Before anything is read or built: every rank refuses alike.
        return Err(RunError::Scene(SceneError::new(
            "decomposition.slabs_per_column",
            &format!(
                "{} slabs per column do not divide the {} ranks of this run",
                dec.slabs_per_column, domain.size
            ),
            "a divisor of the rank count, 1 (plain slabs) or 0 (the most nearly square grid)",
        )));
    }
    // A restart reads its id block of the checkpoint on every rank; every
    // rank reaches the same verdict, so the message is the same everywhere.
    let restart = match restart_from {
        Some(path) => Some(
            checkpoint::read_checkpoint::<D>(domain, path, &scene_fingerprint(scene)).map_err(|m| {
                RunError::Scene(SceneError::new(
                    "--restart",
                    &m,
                    "a complete checkpoint.h5 written by this scene",
                ))
            })?,
        ),
        None => None,
    };
    let physics = Physics::<D>::from_scene(scene, setup.rho_liquid);
    if domain.is_root() {
        log_configuration(setup, &physics, domain);
    }
    // This rank's part of the particles: its id block of the checkpoint, or
    // its part of the initial state (each rank builds and relaxes its part).
    let (part, bounds, n_total) = match &restart {
        Some(r) => {
            if domain.is_root() {
                log::info!(
                    "restarting from {} at step {}, t = {} ({} particles)",
                    restart_from.map(|p| p.display().to_string()).unwrap_or_default(),
                    r.clock.step,
                    r.clock.time,
                    r.n_total
                );
            }
            // The box (and with it the cell grid's anchor) of the original run.
            let bounds = Bounds::new(
                SVector::from_column_slice(&r.clock.box_min),
                SVector::from_column_slice(&r.clock.box_max),
            );
            // The lists are built where the run built its own (the order of
            // a list depends on those positions); `restore_checkpoint_state`
            // then puts the particles where they are.
            let mut part = r.particles.clone();
            if let Some(list_position) = &r.list_position {
                part.position.clone_from(list_position);
            }
            (part, bounds, r.n_total)
        }
        None => {
            // Each rank builds its part (`setup::part`).
            let part = initial_particles::<D>(setup, &physics, domain).map_err(RunError::Scene)?;
            let bounds = match &scene.domain {
                Some(b) => Bounds::new(
                    SVector::from_iterator(b.min.iter().copied()),
                    SVector::from_iterator(b.max.iter().copied()),
                ),
                None => {
                    // A plane wall has no particles: its footprint enters the box as the
                    // particle wall's particles do.
                    let mut points = Part::whole(part.position.clone());
                    if let Some(w) = &scene.wall {
                        points.points.extend(crate::scene::wall::plane_wall_corners::<D>(w));
                    }
                    points.bounds(domain).for_scene_without_domain(physics.cutoffs().max())
                }
            };
            let n_total = domain.global_sum_u64(part.len() as u64);
            (part, bounds, n_total)
        }
    };
    let n_fluid = domain.global_sum_u64((0..part.len()).filter(|&i| part.is_fluid(i)).count() as u64);
    let mut sim = Simulation::new(
        physics,
        part,
        domain,
        Limits::from_scene(scene, bounds),
        TimeControl::from_scene(scene),
        Layout::from_scene(scene),
    );
    if sim.physics.energy_mode() && restart.is_none() {
        set_initial_internal_energy(&mut sim, scene.material.temperature);
        // The first step limit was taken while u was not yet set: take it again.
        sim.dt = scene.time.dt;
    }
    if let Some(r) = &restart {
        restore_checkpoint_state(&mut sim, r);
        // Before the check below: its skin test looks ahead by dt.
        sim.dt = r.clock.dt;
    }
    // The state checks again, now with u set (and the restart's clock).
    sim.close_step(true);
    if let Some(r) = &restart {
        // As the original run after this step: its dt, and its decision on
        // the next rebuild (which saw the particles it excluded in the step).
        sim.dt = r.clock.dt;
        sim.set_rebuild_next(r.clock.rebuild_next);
    }
    // Every rank takes the same branch with the same message.
    if let Some(what) = health::shared_failure(&sim, false) {
        return Err(RunError::Scene(SceneError::new(
            "drop",
            &format!("the initial state is bad: {what}"),
            "drops in the liquid window, away from the wall, inside the domain",
        )));
    }
    Ok(Start {
        restart_step: restart.as_ref().map(|r| r.clock.step),
        sim,
        n_total,
        n_fluid,
    })
}

/// Energy mode starts from u = c_v T0 - a rho* of the initial density; the
/// forces are evaluated again with it.
fn set_initial_internal_energy<const D: usize>(sim: &mut Simulation<D>, temperature: f64) {
    for i in 0..sim.particles.n_owned {
        if sim.particles.is_fluid(i) {
            let rho_star = sim.physics.caloric_density_of(&sim.particles, i);
            sim.particles.internal_energy[i] = sim.physics.internal_energy_at(temperature, rho_star);
        }
    }
    sim.evaluate_forces(true);
}

/// The checkpoint's state beside what `Simulation::new` was given: the
/// clock, the positions (the set-up built the lists from the list
/// positions, as the original run had built them) and the last forces,
/// which the first kick uses (the ones just evaluated may differ in the
/// last bits: formats 1 and 2 rebuild lists the run never had). Each rank
/// read an id block of the checkpoint and the particles have migrated
/// since: each block's records go to the rank whose box holds the position
/// the set-up had (which it did not change), in one exchange.
fn restore_checkpoint_state<const D: usize>(sim: &mut Simulation<D>, r: &Restart<D>) {
    // Each record: id, then the position (when the lists were built from
    // other ones), the acceleration and du/dt.
    let moved = r.list_position.is_some();
    let record = 2 + D + if moved { D } else { 0 };
    let grid = &sim.decomposition.grid;
    let me = sim.domain.rank as usize;
    let mut out = vec![Vec::new(); sim.domain.size as usize];
    let mut local = Vec::new();
    let read = &r.particles;
    for k in 0..read.len() {
        // The slab was chosen by the position the simulation was built with.
        let built = r.list_position.as_ref().map_or(&read.position[k], |l| &l[k]);
        let owner = grid.owner(built.as_slice());
        let rec = if owner == me { &mut local } else { &mut out[owner] };
        rec.push(f64::from_bits(read.id[k]));
        if moved {
            rec.extend_from_slice(read.position[k].as_slice());
        }
        rec.extend_from_slice(read.acceleration[k].as_slice());
        rec.push(read.energy_rate[k]);
    }
    let mut arrived = sim.domain.exchange(&out, None);
    arrived.extend_from_slice(&local);
    let p = &sim.particles;
    let mut row_of: Vec<(u64, usize)> = (0..p.n_owned).map(|i| (p.id[i], i)).collect();
    row_of.sort_unstable();
    let mut forces = vec![(SVector::zeros(), 0.0); p.n_owned];
    let mut restored = 0usize;
    sim.time = r.clock.time;
    sim.step = r.clock.step;
    for rec in arrived.chunks_exact(record) {
        let id = rec[0].to_bits();
        let i = row_of
            .binary_search_by_key(&id, |&(id, _)| id)
            .map(|k| row_of[k].1)
            .expect("a restored particle is owned by the rank of its slab");
        let mut rest = &rec[1..];
        if moved {
            sim.particles.position[i] = SVector::from_column_slice(&rest[..D]);
            rest = &rest[D..];
        }
        forces[i] = (SVector::from_column_slice(&rest[..D]), rest[D]);
        restored += 1;
    }
    assert_eq!(
        restored, sim.particles.n_owned,
        "every owned particle gets its checkpoint state once"
    );
    if moved {
        // The ghosts' positions, and the fields of this state, through the
        // lists built from the list positions, as the run had them.
        sim.evaluate_forces(false);
    }
    let p = &mut sim.particles;
    for (i, (acceleration, energy_rate)) in forces.into_iter().enumerate() {
        p.acceleration[i] = acceleration;
        p.energy_rate[i] = energy_rate;
    }
}

/// The run's configuration in the log (rank 0).
fn log_configuration<const D: usize>(setup: &Setup, physics: &Physics<D>, domain: &Domain) {
    let scene = &setup.scene;
    log::info!(
        "dimension {D}, {} rank(s); active effects: {}",
        domain.size,
        physics.active_effects().join(", ")
    );
    let dec = &scene.decomposition;
    let [columns, per_column] = Layout::from_scene(scene).shape(domain.size as usize);
    let axis_name = crate::scene::schema::Axis::name_of;
    let boxes = if per_column > 1 {
        format!(
            "{columns} x {per_column} grid ({columns} column(s) across {}, each cut into {per_column} slabs across {})",
            axis_name(dec.split_axis.index()),
            axis_name(dec.second_axis_index(D))
        )
    } else {
        format!("{columns} slab(s) across {}", axis_name(dec.split_axis.index()))
    };
    log::info!(
        "decomposition: {boxes}, faces rebalanced every {} steps, neighbour-list skin {}, {} thread(s) per rank, exchanges {}",
        dec.rebalance_every,
        dec.skin,
        dec.threads,
        dec.exchange.name()
    );
    log::info!(
        "mode: {}; liquid density at T0 = {:.4}; {} kernel, h = {}, H = {}",
        if physics.energy_mode() {
            "energy (u integrated)"
        } else {
            "isothermal (thermostat)"
        },
        setup.rho_liquid,
        physics.short.shape.name(),
        physics.short.h,
        physics.long.map(|l| l.h).unwrap_or(f64::NAN)
    );
    if let Some(n) = &physics.pair_noise {
        log::info!(
            "pair noise: k T_n = {}, friction {}, amplitude sigma = {:.4e}, seed {}",
            n.temperature,
            n.friction,
            n.amplitude(),
            n.seed
        );
    }
    if let (Some(w), Some(summary)) = (physics.wall.as_ref(), setup.wall_attraction_summary()) {
        log::info!("wall: core c_r {} range {}; {summary}", w.core.strength, w.core.range);
    }
    if let Some(u) = &setup.units {
        log::info!(
            "units: 1 length = {:.4e} m, 1 time = {:.4e} s; We {:.3}, Re {:.2}, Bo {:.4}; reduced U {:.4}, g {:.5}, nu {:.5} (model gamma {})",
            u.length, u.time, u.weber, u.reynolds, u.bond, u.speed, u.gravity, u.kinematic_viscosity, u.model_surface_tension
        );
    }
}
