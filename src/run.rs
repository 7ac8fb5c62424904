//! The driver: builds the physics and the particles from a scene, runs the
//! kick-drift-kick loop, writes snapshots and diagnostics, and stops cleanly
//! (keeping the last good state) when the state goes bad.

use crate::diagnostics::{self, Diagnostics};
use crate::domain::exchange::Decomposition;
use crate::domain::slabs::{imbalance, Slabs, WorkHistogram};
use crate::domain::Domain;
use crate::integrate;
use crate::io::checkpoint;
use crate::io::csv::CsvWriter;
use crate::io::provenance;
use crate::io::snapshot::{self, SnapshotMeta};
use crate::io::xdmf;
use crate::kernel::Lucy;
use crate::neighbors::{self, NeighborList};
use crate::particles::{Kind, OwnedState, Particles};
use crate::physics::anti_clumping::AntiClumping;
use crate::physics::artificial_viscosity::ArtificialViscosity;
use crate::physics::attraction::Attraction;
use crate::physics::conduction::Conduction;
use crate::physics::core::HooverCore;
use crate::physics::eos::VdwEos;
use crate::physics::gravity::Gravity;
use crate::physics::thermostat::Thermostat;
use crate::physics::viscosity::Viscosity;
use crate::physics::wall::Wall;
use crate::physics::{CaloricDensity, Physics};
use crate::scene::init::{centroid, drop_lattice, extent};
use crate::scene::schema::{BarrierCheck, CaloricDensityChoice, Escape, Placement, Scene, TimeStepMode};
use crate::scene::validate::Setup;
use crate::scene::wall::{wall_barrier, wall_particles, WallFootprint};
use crate::scene::SceneError;
use crate::signals;
use nalgebra::SVector;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why a run ended early.
#[derive(Debug)]
pub enum RunError {
    /// Bad input found while building the initial state (exit 2).
    Scene(SceneError),
    /// The state went bad (exit 3); the last good snapshot was written.
    Unstable(String),
    /// Output could not be written (exit 1).
    Io(String),
    /// Stopped on SIGTERM after writing a checkpoint (exit 4).
    Stopped(String),
}

/// A state check that failed: which particle, which step, which quantity.
#[derive(Clone, Debug)]
pub struct StateFailure {
    pub step: u64,
    pub particle: u64,
    pub quantity: &'static str,
    pub detail: String,
}

/// Build the physics pipeline from the scene: `None` for every effect it does not name.
pub fn build_physics<const D: usize>(scene: &Scene, rho_liquid: f64) -> Physics<D> {
    let m = &scene.material;
    let eos = VdwEos { a: m.a, b: m.b, k: m.k };
    let caloric_density = match m.caloric_density {
        CaloricDensityChoice::Short => CaloricDensity::Short,
        CaloricDensityChoice::Long => CaloricDensity::Long,
    };
    let needs_long = scene.attraction.is_some() || caloric_density == CaloricDensity::Long;
    Physics {
        eos,
        heat_capacity: 0.5 * D as f64 * m.k,
        short: Lucy::new(m.h),
        long: needs_long.then(|| Lucy::new(m.h_long())),
        caloric_density,
        attraction: scene.attraction.as_ref().map(|_| Attraction { a: m.a }),
        viscosity: scene.viscosity.as_ref().map(|v| Viscosity {
            shear: v.shear.unwrap_or_else(|| v.kinematic.unwrap_or(0.0) * rho_liquid),
            bulk: v.bulk,
        }),
        artificial_viscosity: scene
            .artificial_viscosity
            .as_ref()
            .map(|a| ArtificialViscosity { beta: a.beta }),
        anti_clumping: scene.anti_clumping.as_ref().map(|a| AntiClumping {
            core: HooverCore {
                strength: a.strength,
                range: a.range,
            },
        }),
        wall: scene.wall.as_ref().map(|w| Wall {
            core: HooverCore {
                strength: w.strength,
                range: w.range,
            },
        }),
        gravity: scene.gravity.as_ref().map(|g| Gravity { g: g.g() }),
        conduction: scene.conduction.as_ref().map(|c| Conduction { kappa: c.kappa }),
        thermostat: scene.thermostat.as_ref().map(|t| Thermostat {
            temperature: t.temperature.unwrap_or(m.temperature),
        }),
    }
}

/// The state of one running simulation on this rank.
pub struct Simulation<'d, const D: usize> {
    pub physics: Physics<D>,
    pub particles: Particles<D>,
    pub domain: &'d Domain,
    pub neighbors: NeighborList,
    /// Anchor of the global cell grid.
    pub origin: SVector<f64, D>,
    /// Fluid particles must stay inside [box_min, box_max].
    pub box_min: SVector<f64, D>,
    pub box_max: SVector<f64, D>,
    /// `domain.escape = "exclude"`: fluid particles leaving the box are
    /// excluded (`Kind::Excluded`) instead of stopping the run.
    pub exclude_escaped: bool,
    /// Particles this rank excluded so far.
    pub excluded: u64,
    /// The wall's bottom row height and lateral extent: a fluid particle below
    /// that row and above the wall's footprint is behind the wall. (Past the
    /// wall's end a particle may fall freely; the domain box then bounds it.)
    pub wall_bottom: Option<WallFootprint>,
    /// Fraction of the pole density 1/b at which the run stops.
    pub density_limit: f64,
    pub time: f64,
    pub step: u64,
    pub dt: f64,
    pub cfl: f64,
    pub adaptive: bool,
    pub dt_max: f64,
    /// Neighbour pairs visited, summed over the run (for the performance report).
    pub pairs_visited: u64,
    /// Wall-clock seconds spent in each part of the step, for the end-of-run report.
    pub timers: PassTimers,
    /// Slabs and halo plan of this rank.
    pub decomposition: Decomposition,
    pub layout: Layout,
    /// Owned positions when the neighbour list was built (skin test).
    built_at: Vec<SVector<f64, D>>,
    /// Neighbour-list rebuilds so far.
    pub rebuilds: u64,
    /// Must the next step rebuild the lists? Decided at the end of a step.
    rebuild_next: bool,
    /// Reused buffers for the half-step v and u of `step`.
    half_velocity: Vec<SVector<f64, D>>,
    half_energy: Vec<f64>,
    /// This rank's first bad particle after the last step (`close_step`).
    pub failure: Option<StateFailure>,
    /// This rank's requests for the end-of-step reduction: [checkpoint by
    /// the wall clock (root decides), SIGUSR1, SIGTERM] as 0/1.
    pub local_requests: [f64; 3],
    /// The same after the reduction: did any rank ask?
    pub requests: [bool; 3],
    /// Did any rank find a bad particle after the last step?
    pub failed_somewhere: bool,
}

/// How the work is laid out: the split axis, the neighbour-list skin and
/// how often the slab faces move. None of it changes the results.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    pub axis: usize,
    pub skin: f64,
    pub rebalance_every: u64,
}

impl Layout {
    pub fn from_scene(scene: &Scene) -> Self {
        let d = &scene.decomposition;
        Self {
            axis: d.split_axis.index(),
            skin: d.skin,
            rebalance_every: d.rebalance_every,
        }
    }

    /// Rebuild every step, never rebalance (relaxation, tests).
    pub fn plain() -> Self {
        Self {
            axis: 0,
            skin: 0.0,
            rebalance_every: 0,
        }
    }
}

/// Accumulated wall-clock time of the parts of a step.
#[derive(Clone, Copy, Debug, Default)]
pub struct PassTimers {
    pub communication: f64,
    pub neighbours: f64,
    pub density_pass: f64,
    pub heat_flux_pass: f64,
    pub force_pass: f64,
    /// Snapshots, diagnostics rows and checkpoints.
    pub output: f64,
}

impl PassTimers {
    /// Seconds of computing (search and passes), without communication.
    pub fn busy(&self) -> f64 {
        self.neighbours + self.density_pass + self.heat_flux_pass + self.force_pass
    }

    /// "name share%" entries of the largest parts, against `total` seconds.
    pub fn report(&self, total: f64) -> String {
        let parts = [
            ("communication", self.communication),
            ("neighbour search", self.neighbours),
            ("pass 1 (densities)", self.density_pass),
            ("pass 2 (heat flux)", self.heat_flux_pass),
            ("pass 3 (forces)", self.force_pass),
            ("output (snapshots, diagnostics, checkpoints)", self.output),
        ];
        let rest = total - parts.iter().map(|p| p.1).sum::<f64>();
        let mut text: Vec<String> = parts
            .iter()
            .filter(|p| p.1 > 0.0)
            .map(|(name, t)| format!("{name} {:.1}%", 100.0 * t / total.max(1e-12)))
            .collect();
        text.push(format!(
            "integration and the rest {:.1}%",
            100.0 * rest.max(0.0) / total.max(1e-12)
        ));
        text.join("; ")
    }
}

impl<'d, const D: usize> Simulation<'d, D> {
    /// Set up and evaluate the forces of the initial state. Every rank passes
    /// the same (whole) particle set; each keeps the particles of its slab.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        physics: Physics<D>,
        mut particles: Particles<D>,
        domain: &'d Domain,
        box_min: SVector<f64, D>,
        box_max: SVector<f64, D>,
        wall_bottom: Option<WallFootprint>,
        dt: f64,
        cfl: f64,
        adaptive: bool,
        dt_max: f64,
        layout: Layout,
    ) -> Self {
        particles.resize_derived(
            physics.needs_long_density(),
            physics.viscosity.is_some(),
            physics.conduction.is_some(),
        );
        let halo_width = physics.cutoffs().max() + layout.skin;
        // First faces: equal particle counts (every rank holds all particles,
        // so every rank computes the same faces without communication).
        let mut counts = WorkHistogram::for_faces(box_min[layout.axis], box_max[layout.axis], halo_width);
        for x in &particles.position {
            counts.add(x[layout.axis], 1);
        }
        let slabs = if domain.size > 1 {
            counts.balanced_slabs(layout.axis, domain.size as usize)
        } else {
            Slabs::single(layout.axis)
        };
        let me = domain.rank as usize;
        let keep: Vec<bool> = particles
            .position
            .iter()
            .map(|x| slabs.owner(x[layout.axis]) == me)
            .collect();
        particles.retain_owned(&keep);
        let mut sim = Self {
            physics,
            particles,
            domain,
            neighbors: NeighborList::default(),
            origin: box_min,
            box_min,
            box_max,
            exclude_escaped: false,
            excluded: 0,
            wall_bottom,
            density_limit: 0.99,
            time: 0.0,
            step: 0,
            dt,
            cfl,
            adaptive,
            dt_max,
            pairs_visited: 0,
            timers: PassTimers::default(),
            decomposition: Decomposition::new(slabs, halo_width),
            layout,
            built_at: Vec::new(),
            rebuilds: 0,
            rebuild_next: true,
            half_velocity: Vec::new(),
            half_energy: Vec::new(),
            failure: None,
            local_requests: [0.0; 3],
            requests: [false; 3],
            failed_somewhere: false,
        };
        sim.migrate();
        sim.evaluate_forces(true);
        // Then faces by the measured work (neighbour pairs) of the first list.
        if layout.rebalance_every > 0 && domain.size > 1 {
            sim.rebalance();
            sim.migrate();
            sim.evaluate_forces(true);
        }
        sim.close_step(true);
        sim
    }

    /// Send owned particles that left this rank's slab to their owners, then
    /// store the owned particles in cell order (ghosts are sent in that order
    /// too), so that the neighbours of a particle lie in a few contiguous
    /// runs of memory. Only before a rebuild: indices change here.
    pub fn migrate(&mut self) {
        let clock = Instant::now();
        self.decomposition.migrate(self.domain, &mut self.particles);
        self.timers.communication += clock.elapsed().as_secs_f64();
        let cutoffs = self.physics.cutoffs().widened(self.layout.skin);
        let order = neighbors::cell_order(&self.particles, &cutoffs, &self.origin);
        self.particles.permute_owned(&order);
    }

    /// The work of each owned particle: one plus its neighbour entries.
    fn particle_work(&self, i: usize) -> u64 {
        let nl = &self.neighbors;
        if i < nl.start.len() && self.particles.is_fluid(i) {
            1 + (nl.end[i] - nl.start[i]) as u64 + (nl.wall_end[i] - nl.wall_start[i]) as u64
        } else {
            1
        }
    }

    /// Move the slab faces so that every rank gets about the same work, as
    /// measured by the neighbour pairs of the current list (a count, not a
    /// clock, so the faces and the log are reproducible). Collective; the
    /// caller migrates and rebuilds next.
    pub fn rebalance(&mut self) -> (f64, f64) {
        let axis = self.layout.axis;
        let mut local = WorkHistogram::for_faces(self.box_min[axis], self.box_max[axis], self.decomposition.halo_width);
        let mut mine = 0u64;
        for i in 0..self.particles.n_owned {
            let w = self.particle_work(i);
            local.add(self.particles.position[i][axis], w);
            mine += w;
        }
        let before = imbalance(&self.domain.all_gather_u64(mine));
        let global = WorkHistogram {
            work: self.domain.global_sum_u64_vec(&local.work),
            ..local
        };
        let slabs = global.balanced_slabs(axis, self.domain.size as usize);
        let after = imbalance(&slabs.work_per_rank(&global));
        if self.domain.is_root() {
            let inner = &slabs.faces[1..slabs.faces.len() - 1];
            // Every few hundred steps a line; only the moves that matter at info level.
            let level = if self.step == 0 || before > 1.02 {
                log::Level::Info
            } else {
                log::Level::Debug
            };
            log::log!(
                level,
                "step {}: rebalance: work imbalance (max/mean neighbour entries per rank) {before:.3} -> {after:.3} (predicted); faces {:?}",
                self.step,
                inner.iter().map(|f| (f * 1000.0).round() / 1000.0).collect::<Vec<_>>()
            );
        }
        self.decomposition.slabs = slabs;
        (before, after)
    }

    /// End of a step (and of the set-up), in ONE collective reduction: the
    /// global extremes for the step limit, the largest distance moved since
    /// the last rebuild, and whether any rank holds a bad particle. Sets the
    /// next dt (adaptive mode; `first`: no larger than the scene's dt), the
    /// failure flags, and whether the next step must rebuild: it must when
    /// a particle may then have moved skin/2, bounded with the global speed
    /// and acceleration as moved + dt (v_max + dt/2 a_max). One
    /// synchronisation instead of three keeps ranks from waiting on each other.
    pub fn close_step(&mut self, first: bool) {
        let p = &self.particles;
        let extremes = integrate::state_extremes(p, &self.physics);
        let mut moved2 = 0.0f64;
        if self.built_at.len() == p.n_owned {
            for i in 0..p.n_owned {
                if p.kind[i] == Kind::Fluid {
                    moved2 = moved2.max((p.position[i] - self.built_at[i]).norm_squared());
                }
            }
        }
        // NaN positions count as "moved": rebuild, and the state check reports them.
        let mut moved = if moved2.is_nan() { f64::INFINITY } else { moved2.sqrt() };
        // Excluding a particle changes the lists: every rank rebuilds next.
        let excluded = if self.exclude_escaped {
            self.exclude_escapees()
        } else {
            Vec::new()
        };
        if !excluded.is_empty() {
            moved = f64::INFINITY;
        }
        self.failure = self.check_state();
        let [c, v, a, rho, moved, failed, timer, usr1, term] = {
            let e = extremes.to_maxima();
            let flag = if self.failure.is_some() { 1.0 } else { 0.0 };
            let [r0, r1, r2] = self.local_requests;
            self.domain
                .global_max_array([e[0], e[1], e[2], e[3], moved, flag, r0, r1, r2])
        };
        self.requests = [timer > 0.0, usr1 > 0.0, term > 0.0];
        self.local_requests = [0.0; 3];
        let global = integrate::StateExtremes::from_maxima([c, v, a, rho]);
        if self.adaptive {
            let limit = integrate::step_limit(&global, &self.physics, self.cfl).min(self.dt_max);
            self.dt = if first { self.dt.min(limit) } else { limit };
        }
        self.failed_somewhere = failed > 0.0;
        let reach = moved + self.dt * (v + 0.5 * self.dt * a);
        self.rebuild_next = self.layout.skin <= 0.0 || !(reach < 0.5 * self.layout.skin);
    }

    /// Exclude this rank's fluid particles that have left the domain box:
    /// frozen where they are, they interact with nothing from the next
    /// (rebuilt) list on. A decision on each particle's own state alone, so
    /// the same on every rank count. Returns the indices excluded now.
    fn exclude_escapees(&mut self) -> Vec<usize> {
        let p = &mut self.particles;
        let mut excluded = Vec::new();
        for i in 0..p.n_owned {
            let x = p.position[i];
            if p.kind[i] != Kind::Fluid || x.iter().any(|c| c.is_nan()) {
                continue;
            }
            if (0..D).any(|d| x[d] < self.box_min[d] || x[d] > self.box_max[d]) {
                log::warn!(
                    "step {}: particle {} left the domain at {:?} with speed {:.4}: excluded from the run (domain.escape = \"exclude\")",
                    self.step,
                    p.id[i],
                    x.as_slice(),
                    p.velocity[i].norm()
                );
                // It keeps its velocity (it no longer moves), so the momentum
                // and energy it carries out of the box stay in the diagnostics'
                // budget (momentum_*, excluded_energy); it also keeps its
                // acceleration for the half kick still due (kick_just_excluded).
                p.kind[i] = Kind::Excluded;
                self.excluded += 1;
                excluded.push(i);
            }
        }
        excluded
    }

    /// The first half kick of a step, for particles excluded at the end of
    /// the last one (an excluded particle with a stored acceleration; a
    /// checkpoint keeps it): their partners' accelerations still hold the
    /// pair forces from them, so without the reaction, given in the same
    /// kick, the total momentum would jump. Then they are frozen for good.
    fn kick_just_excluded(&mut self, half_dt: f64) {
        let energy_mode = self.physics.energy_mode();
        let p = &mut self.particles;
        for i in 0..p.n_owned {
            if p.kind[i] != Kind::Excluded
                || (p.acceleration[i] == SVector::<f64, D>::zeros() && p.energy_rate[i] == 0.0)
            {
                continue;
            }
            let a = p.acceleration[i];
            p.velocity[i] += a * half_dt;
            if energy_mode {
                p.internal_energy[i] += p.energy_rate[i] * half_dt;
            }
            p.acceleration[i] = SVector::zeros();
            p.energy_rate[i] = 0.0;
        }
    }

    /// Will the next step rebuild the neighbour lists? Then a checkpoint
    /// taken now restarts bit for bit: the restart builds its lists from
    /// the same positions (after the next drift) as this run does.
    pub fn next_step_rebuilds(&self) -> bool {
        self.rebuild_next || self.rebalance_due()
    }

    /// Make the next step rebuild (a checkpoint is due and no rebuild is
    /// coming: with `rebalance_every = 0` a drop at rest may never rebuild).
    pub fn force_rebuild_next(&mut self) {
        self.rebuild_next = true;
    }

    /// Is the step about to be taken a rebalance step? The list is rebuilt
    /// on these steps whatever the rank count, because the order of a list
    /// depends on the positions it was built from: the rebuild steps must be
    /// the same in serial and parallel runs (the faces move only with ranks).
    fn rebalance_due(&self) -> bool {
        let n = self.layout.rebalance_every;
        n > 0 && (self.step + 1).is_multiple_of(n)
    }

    /// Neighbour search and the passes of one force evaluation, with the halo
    /// exchanges between them. `rebuild`: new halo plan and neighbour list
    /// (after a migration); otherwise the ghosts' positions are refreshed.
    pub fn evaluate_forces(&mut self, rebuild: bool) {
        let clock = Instant::now();
        let cutoffs = self.physics.cutoffs().widened(self.layout.skin);
        if rebuild {
            self.decomposition.build_halo(self.domain, &mut self.particles);
        } else {
            self.decomposition.update_halo(self.domain, &mut self.particles);
        }
        let t0 = Instant::now();
        if rebuild {
            self.neighbors = neighbors::build(&self.particles, &cutoffs, &self.origin);
            self.built_at = self.particles.position[..self.particles.n_owned].to_vec();
            self.rebuilds += 1;
        }
        self.pairs_visited += self.neighbors.pairs;
        let t1 = Instant::now();
        self.physics.density_pass(&mut self.particles, &self.neighbors);
        let t2 = Instant::now();
        self.decomposition
            .exchange_pass1_fields(self.domain, &mut self.particles);
        let t3 = Instant::now();
        self.physics.heat_flux_pass(&mut self.particles, &self.neighbors);
        let t4 = Instant::now();
        self.decomposition.exchange_heat_flux(self.domain, &mut self.particles);
        let t5 = Instant::now();
        self.physics.force_pass(&mut self.particles, &self.neighbors);
        let t6 = Instant::now();
        let secs = |a: Instant, b: Instant| (b - a).as_secs_f64();
        self.timers.communication += secs(clock, t0) + secs(t2, t3) + secs(t4, t5);
        self.timers.neighbours += secs(t0, t1);
        self.timers.density_pass += secs(t1, t2);
        self.timers.heat_flux_pass += secs(t3, t4);
        self.timers.force_pass += secs(t5, t6);
    }

    /// One kick-drift-kick step of length `self.dt`. Forces are evaluated
    /// with the predicted velocity v_{n+1/2} + dt/2 a_n (and u likewise), so
    /// velocity-dependent terms see a second-order estimate of v_{n+1}.
    pub fn step(&mut self) {
        let dt = self.dt;
        let energy_mode = self.physics.energy_mode();
        if self.exclude_escaped {
            self.kick_just_excluded(0.5 * dt);
        }
        integrate::kick(&mut self.particles, 0.5 * dt, energy_mode);
        integrate::drift(&mut self.particles, dt);
        let rebuild = self.rebuild_next || self.rebalance_due();
        if rebuild {
            if self.rebalance_due() && self.domain.size > 1 {
                self.rebalance();
            }
            self.migrate();
        }
        let n = self.particles.n_owned;
        // v and u at the half step, kept (in reused buffers) while the forces
        // see the predicted values.
        let mut half_velocity = std::mem::take(&mut self.half_velocity);
        let mut half_energy = std::mem::take(&mut self.half_energy);
        half_velocity.clear();
        half_velocity.extend_from_slice(&self.particles.velocity[..n]);
        half_energy.clear();
        if energy_mode {
            half_energy.extend_from_slice(&self.particles.internal_energy[..n]);
        }
        integrate::kick(&mut self.particles, 0.5 * dt, energy_mode);
        self.evaluate_forces(rebuild);
        self.particles.velocity[..n].copy_from_slice(&half_velocity);
        if energy_mode {
            self.particles.internal_energy[..n].copy_from_slice(&half_energy);
        }
        self.half_velocity = half_velocity;
        self.half_energy = half_energy;
        integrate::kick(&mut self.particles, 0.5 * dt, energy_mode);
        if energy_mode {
            // T and p_s were evaluated from the predicted u; report the corrected one.
            self.physics.refresh_temperature(&mut self.particles);
        }
        self.time += dt;
        self.step += 1;
        self.close_step(false);
    }

    /// What is wrong with owned fluid particle i, if anything: (quantity, detail).
    fn particle_problem(&self, i: usize) -> Option<(&'static str, String)> {
        let p = &self.particles;
        let x = p.position[i];
        if x.iter().chain(p.velocity[i].iter()).any(|v| !v.is_finite()) || !p.internal_energy[i].is_finite() {
            return Some((
                "position/velocity/internal_energy",
                "is not finite (NaN or infinite)".into(),
            ));
        }
        let limit = self.density_limit;
        let pole = limit * self.physics.eos.pole_density();
        if !(p.density[i] < pole) {
            let detail = format!(
                "{:.6} reached {limit}/b = {pole:.4} (the vdW pole is at 1/b; run.density_limit)",
                p.density[i]
            );
            return Some(("density", detail));
        }
        // Energy mode: near the pole the vdW adiabat is steep (T ~ rho/(1 - b rho)
        // in 2D), so a particle whose density falls from 1.78 to 1.5 cools by
        // a factor 2.7; without viscosity or conduction to heat it back, T
        // can reach 0 and below (u < -a rho*), where the pressure turns
        // negative and the particles clump: garbage, not physics.
        if self.physics.energy_mode() && !(p.temperature[i] > 0.0) {
            let detail = format!(
                "{:.6} fell to or below 0 (energy mode: expansion cooled the particle; material.caloric_density = \"long\" or [conduction] keep it warmer, [thermostat] holds T; docs/stability.md)",
                p.temperature[i]
            );
            return Some(("temperature", detail));
        }
        if (0..D).any(|d| x[d] < self.box_min[d] || x[d] > self.box_max[d]) {
            let detail = format!(
                "{:?} left the domain [{:?}, {:?}]",
                x.as_slice(),
                self.box_min.as_slice(),
                self.box_max.as_slice()
            );
            return Some(("position", detail));
        }
        let wall = self.wall_bottom.filter(|w| w.behind(&x))?;
        let detail = format!(
            "y = {:.4} is behind the wall (bottom row at y = {:.4}): the wall leaked",
            x[1], wall.bottom
        );
        Some(("position", detail))
    }

    /// The first bad particle of this rank, in id order, if any.
    pub fn check_state(&self) -> Option<StateFailure> {
        let p = &self.particles;
        let mut worst: Option<StateFailure> = None;
        for i in 0..p.n_owned {
            if p.kind[i] != Kind::Fluid {
                continue;
            }
            let found = self.particle_problem(i).map(|(quantity, detail)| StateFailure {
                step: self.step,
                particle: p.id[i],
                quantity,
                detail,
            });
            if let Some(f) = found {
                if worst.as_ref().is_none_or(|w| f.particle < w.particle) {
                    worst = Some(f);
                }
            }
        }
        worst
    }
}

/// Relax one drop alone in vacuum: isothermal at T0, the scene's fluid effects
/// without wall and gravity, fixed dt. Runs over all ranks of `domain` (each
/// its slab of the drop) and returns, on every rank, the relaxed positions in
/// id order, centred on the centroid.
/// Scale lattice points about their centroid so that a lattice of spacing
/// `spacing` (density m / spacing^D) has the liquid's density instead.
fn scaled_to_density<const D: usize>(
    points: &[SVector<f64, D>],
    mass: f64,
    spacing: f64,
    rho_liquid: f64,
) -> Vec<SVector<f64, D>> {
    let factor = (mass / spacing.powi(D as i32) / rho_liquid).powf(1.0 / D as f64);
    let c = centroid(points);
    points.iter().map(|x| c + (x - c) * factor).collect()
}

/// The relaxed drop: positions (centred) and densities, in id order.
struct RelaxedDrop<const D: usize> {
    position: Vec<SVector<f64, D>>,
    density: Vec<f64>,
}

impl<const D: usize> RelaxedDrop<D> {
    /// Mean density within half the drop's largest centroid distance.
    fn centre_density(&self) -> f64 {
        let reach = self.position.iter().map(|x| x.norm()).fold(0.0, f64::max);
        let inner: Vec<f64> = self
            .position
            .iter()
            .zip(&self.density)
            .filter(|(x, _)| x.norm() < 0.5 * reach)
            .map(|(_, rho)| *rho)
            .collect();
        inner.iter().sum::<f64>() / inner.len().max(1) as f64
    }
}

/// Relax one drop alone in vacuum (isothermal, damped). It starts from its
/// lattice scaled to the liquid's density: a lattice at the paper's spacing
/// 0.8 (density 1.56) is far below the liquid's (1.775 at T 0.4), and damped
/// steps contract only its surface in any affordable number: a D 112 disk
/// kept density 1.57 at its centre after 2,828 steps and imploded once placed.
fn relax_drop<const D: usize>(
    scene: &Scene,
    physics: &Physics<D>,
    points: Vec<SVector<f64, D>>,
    relax: &crate::scene::schema::Relax,
    drop_index: usize,
    domain: &Domain,
) -> Result<RelaxedDrop<D>, SceneError> {
    let mut vacuum = physics.clone();
    vacuum.wall = None;
    vacuum.gravity = None;
    vacuum.conduction = None;
    vacuum.thermostat = Some(Thermostat {
        temperature: scene.material.temperature,
    });
    let mut p = Particles::<D>::default();
    for (k, x) in points.iter().enumerate() {
        p.push(k as u64, Kind::Fluid, 0, scene.material.mass, *x, SVector::zeros(), 0.0);
    }
    let (lo, hi) = bounding_box(&points);
    let pad = SVector::<f64, D>::repeat(10.0 * physics.cutoffs().max() + (hi - lo).max());
    let mut sim = Simulation::new(
        vacuum,
        p,
        domain,
        lo - pad,
        hi + pad,
        None,
        relax.dt,
        0.25,
        false,
        f64::INFINITY,
        Layout {
            rebalance_every: 0,
            ..Layout::from_scene(scene)
        },
    );
    sim.density_limit = scene.run.density_limit;
    let keep = 1.0 - relax.damping;
    for _ in 0..relax.steps {
        sim.step();
        let n = sim.particles.n_owned;
        for v in sim.particles.velocity[..n].iter_mut() {
            *v *= keep;
        }
        if let Some(what) = shared_failure(&sim, true) {
            return Err(SceneError::new(
                "relax",
                &format!("relaxation of drop {drop_index} became unstable at {what}"),
                "a drop spacing whose lattice density is nearer the liquid's, a smaller relax.dt, or more relax.damping",
            ));
        }
    }
    // Every rank needs the whole relaxed drop to place it: gather (id, x, rho).
    let p = &sim.particles;
    let mut mine = Vec::with_capacity(p.n_owned * (D + 2));
    for i in 0..p.n_owned {
        mine.push(f64::from_bits(p.id[i]));
        mine.extend_from_slice(p.position[i].as_slice());
        mine.push(p.density[i]);
    }
    let all = domain.all_gather_f64(&mine);
    let mut records: Vec<&[f64]> = all.chunks_exact(D + 2).collect();
    records.sort_unstable_by_key(|r| r[0].to_bits());
    let x: Vec<SVector<f64, D>> = records
        .iter()
        .map(|r| SVector::<f64, D>::from_column_slice(&r[1..=D]))
        .collect();
    let c = centroid(&x);
    Ok(RelaxedDrop {
        position: x.iter().map(|p| p - c).collect(),
        density: records.iter().map(|r| r[D + 1]).collect(),
    })
}

/// Stretch points about their centroid by `factor` along x and by
/// factor^(-1/(D-1)) along the other axes: the area (2D) or volume (3D) is kept.
fn stretched<const D: usize>(points: &[SVector<f64, D>], factor: f64) -> Vec<SVector<f64, D>> {
    let c = centroid(points);
    let across = factor.powf(-1.0 / (D as f64 - 1.0));
    points
        .iter()
        .map(|p| {
            let mut q = p - c;
            q[0] *= factor;
            for d in 1..D {
                q[d] *= across;
            }
            c + q
        })
        .collect()
}

fn bounding_box<const D: usize>(points: &[SVector<f64, D>]) -> (SVector<f64, D>, SVector<f64, D>) {
    let mut lo = SVector::<f64, D>::repeat(f64::INFINITY);
    let mut hi = SVector::<f64, D>::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, hi)
}

/// The initial particles of a scene: drops (relaxed and placed), then wall.
/// Ids: drop 0's particles first, then drop 1's, ..., then the wall.
pub fn initial_particles<const D: usize>(
    setup: &Setup,
    physics: &Physics<D>,
    domain: &Domain,
) -> Result<Particles<D>, SceneError> {
    let scene = &setup.scene;
    let mut drops: Vec<Vec<SVector<f64, D>>> = Vec::new();
    let mut relaxed: HashMap<String, Vec<SVector<f64, D>>> = HashMap::new();
    for (k, drop) in scene.drops.iter().enumerate() {
        let mut points = drop_lattice::<D>(drop);
        if let Some(relax) = &scene.relax {
            // Equal drops relax to equal shapes: relax each kind once.
            let key = format!("{:?}|{:?}|{:?}|{}", drop.shape, drop.n, drop.diameter, drop.spacing);
            points = match relaxed.get(&key) {
                Some(done) => done.clone(),
                None => {
                    let start = scaled_to_density(&points, scene.material.mass, drop.spacing, setup.rho_liquid);
                    let done = relax_drop(scene, physics, start, relax, k, domain)?;
                    let centre = done.centre_density();
                    let max = done.density.iter().copied().fold(f64::MIN, f64::max);
                    if domain.is_root() {
                        log::info!(
                            "drop {k} ({} particles) relaxed for {} steps from its lattice scaled to the liquid density {:.4}: centre density {centre:.4}, largest {max:.4}",
                            points.len(),
                            relax.steps,
                            setup.rho_liquid
                        );
                        if (centre / setup.rho_liquid - 1.0).abs() > 0.02 {
                            log::warn!(
                                "drop {k}: the relaxed centre density {centre:.4} is more than 2 % from the liquid's {:.4}: raise relax.steps",
                                setup.rho_liquid
                            );
                        }
                    }
                    relaxed.insert(key, done.position.clone());
                    done.position
                }
            };
        }
        if drop.stretch != 1.0 {
            points = stretched(&points, drop.stretch);
        }
        // Placement.
        let center = SVector::<f64, D>::from_iterator(drop.center.iter().copied());
        let shift = match drop.place {
            Placement::Center => center - centroid(&points),
            Placement::TouchPrevious => {
                let previous = drops.last().expect("validated: touch_previous is not the first drop");
                let gap = drop.gap.unwrap_or(drop.spacing);
                let mut s = center - centroid(&points);
                s[0] = extent(previous, 0).1 + gap - extent(&points, 0).0;
                s
            }
            Placement::OnWall => {
                let wall = scene.wall.as_ref().expect("validated: on_wall has a wall");
                let gap = drop.gap.unwrap_or(wall.range);
                let mut s = center - centroid(&points);
                s[1] = wall.y + gap - extent(&points, 1).0;
                s
            }
        };
        drops.push(points.iter().map(|p| p + shift).collect());
    }
    let wall_points = scene.wall.as_ref().map(wall_particles::<D>).unwrap_or_default();
    check_wall_overlap(scene, &drops, &wall_points)?;
    check_barrier(scene, physics, &drops)?;

    let mut particles = Particles::<D>::default();
    let mut id = 0u64;
    for (k, (points, drop)) in drops.iter().zip(&scene.drops).enumerate() {
        let v = drop
            .velocity
            .as_ref()
            .map(|v| SVector::<f64, D>::from_iterator(v.iter().copied()))
            .unwrap_or_else(SVector::zeros);
        for x in points {
            // u is set from T0 and the initial density after the first density pass.
            particles.push(id, Kind::Fluid, k as i32, scene.material.mass, *x, v, f64::NAN);
            id += 1;
        }
    }
    for x in &wall_points {
        particles.push(id, Kind::Wall, -1, scene.material.mass, *x, SVector::zeros(), 0.0);
        id += 1;
    }
    Ok(particles)
}

fn check_wall_overlap<const D: usize>(
    scene: &Scene,
    drops: &[Vec<SVector<f64, D>>],
    wall: &[SVector<f64, D>],
) -> Result<(), SceneError> {
    let Some(w) = &scene.wall else { return Ok(()) };
    for (k, points) in drops.iter().enumerate() {
        for x in points {
            let below = x[1] < w.y + 1e-12;
            let overlapping = wall.iter().any(|p| (p - x).norm() < w.range);
            if below || overlapping {
                return Err(SceneError::new(
                    &format!("drop.{k}.center"),
                    &format!(
                        "drop {k} overlaps the wall: a particle at y = {:.3} is within the core range {} of the wall surface y = {}",
                        x[1], w.range, w.y
                    ),
                    &format!("a placement whose lowest particle is at least wall.range = {} above wall.y (e.g. place = \"on_wall\")", w.range),
                ));
            }
        }
    }
    Ok(())
}

/// The fastest impacts that passed their first contact without a particle
/// reaching the density stop, by drop diameter: (D, reduced speed U), from
/// scripts/stability.sh (docs/stability.md; 2D, T 0.4, h 2.5, c_r 100,
/// Weber-matched units). The next speed tried stopped at first contact.
/// The limit falls with D: a finer drop meets the wall with a flatter
/// bottom, closer to a one-dimensional water hammer (docs/stability.md).
pub const CONTACT_SPEED_LIMITS: [(f64, f64); 4] = [(19.8, 0.9803), (39.6, 0.9252), (79.2, 0.7371), (158.4, 0.6364)];

/// The measured contact-speed limit at drop diameter `d`: interpolated in
/// log D, held at the end values outside the measured range.
pub fn contact_speed_limit(d: f64) -> f64 {
    let t = &CONTACT_SPEED_LIMITS;
    if !(d > t[0].0) {
        return t[0].1;
    }
    for w in t.windows(2) {
        let ((d0, u0), (d1, u1)) = (w[0], w[1]);
        if d <= d1 {
            let f = (d / d0).ln() / (d1 / d0).ln();
            return u0 + f * (u1 - u0);
        }
    }
    t[t.len() - 1].1
}

/// docs/model.md §24 item 2: compare the wall's barrier with the largest kinetic
/// energy per particle the scene can produce (initial speed plus the fall).
fn check_barrier<const D: usize>(
    scene: &Scene,
    physics: &Physics<D>,
    drops: &[Vec<SVector<f64, D>>],
) -> Result<(), SceneError> {
    let Some(w) = &scene.wall else { return Ok(()) };
    let barrier = wall_barrier(D, w);
    let g = physics.gravity.map(|g| g.g).unwrap_or(0.0);
    let mut energy: f64 = 0.0;
    for (drop, points) in scene.drops.iter().zip(drops) {
        let v2: f64 = drop
            .velocity
            .as_ref()
            .map(|v| v.iter().map(|x| x * x).sum())
            .unwrap_or(0.0);
        // The fall of the drop's centre of mass to the wall surface.
        let height = (centroid(points)[1] - w.y).max(0.0);
        energy = energy.max(scene.material.mass * (0.5 * v2 + g * height));
    }
    let message = format!(
        "the wall's barrier {barrier:.3} (summed core potential on the weakest path) is below the largest kinetic energy per particle {energy:.3}: the drop would pass through the wall"
    );
    let allowed = "a barrier above that energy: raise wall.strength (the barrier scales as strength/spacing), lower wall.spacing, or lower the speed; or wall.barrier_check = \"warn\" to run anyway";
    if barrier < energy {
        match w.barrier_check {
            BarrierCheck::Refuse => return Err(SceneError::new("wall.strength", &message, allowed)),
            BarrierCheck::Warn => {
                log::warn!("{message}; running anyway (wall.barrier_check = \"warn\"); a leak stops the run")
            }
        }
    } else if barrier < 3.0 * energy {
        log::warn!("wall barrier {barrier:.3} is less than 3x the largest kinetic energy per particle {energy:.3}: the whole drop pushes its bottom layer, the wall may leak");
    } else {
        log::info!("wall barrier {barrier:.3} against the largest kinetic energy per particle {energy:.3}");
    }
    // After the refusal, so that a refused scene prints its one error line only.
    for (k, (drop, points)) in scene.drops.iter().zip(drops).enumerate() {
        let v2: f64 = drop
            .velocity
            .as_ref()
            .map(|v| v.iter().map(|x| x * x).sum())
            .unwrap_or(0.0);
        // The speed at first contact: the fall of the drop's bottom to the wall.
        let (lo, hi) = bounding_box(points);
        let speed = (v2 + 2.0 * g * (lo[1] - w.y).max(0.0)).sqrt();
        // The table's D is the disk's diameter; a block's is its width.
        let diameter = drop.diameter.unwrap_or(hi[0] - lo[0] + drop.spacing);
        let limit = contact_speed_limit(diameter);
        // 2 % above: the fall from the placement gap adds a little to a
        // drop launched at exactly a measured speed.
        if speed > 1.02 * limit {
            log::warn!(
                "drop {k} meets the wall at speed {speed:.3} (reduced), above {limit:.3}, the fastest impact of a drop this size (D {diameter:.1}) that passed first contact in docs/stability.md: expect the run to stop there on the density"
            );
        }
    }
    Ok(())
}

/// What the run produced (for the command line and tests).
pub struct RunSummary {
    pub steps: u64,
    pub time: f64,
    pub output_dir: PathBuf,
    pub last: Diagnostics,
}

/// Run a validated scene to its end in this domain, writing to `output_dir`.
pub fn run_scene(
    setup: &Setup,
    domain: &Domain,
    output_dir: &Path,
    restart: Option<&Path>,
) -> Result<RunSummary, RunError> {
    match setup.scene.dimension {
        2 => run_dimension::<2>(setup, domain, output_dir, restart),
        3 => run_dimension::<3>(setup, domain, output_dir, restart),
        d => Err(RunError::Scene(SceneError::new(
            "dimension",
            &format!("{d} is not supported"),
            "2 or 3",
        ))),
    }
}

/// One row of diagnostics.csv as (column, value) pairs: the header is the
/// list of names, so the two cannot drift apart.
fn diagnostics_row<const D: usize>(
    sim: &Simulation<D>,
    d: &Diagnostics,
    units: Option<&crate::scene::units::UnitMap>,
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

/// The scene's fingerprint for checkpoints (checkpoint::physics_fingerprint).
fn scene_fingerprint(scene: &Scene) -> String {
    match toml::Value::try_from(scene) {
        Ok(toml::Value::Table(t)) => checkpoint::physics_fingerprint(&t),
        _ => String::new(),
    }
}

fn run_dimension<const D: usize>(
    setup: &Setup,
    domain: &Domain,
    output_dir: &Path,
    restart_from: Option<&Path>,
) -> Result<RunSummary, RunError> {
    let scene = &setup.scene;
    let fingerprint = scene_fingerprint(scene);
    // A restart reads its checkpoint on every rank; every rank reaches the
    // same verdict on the same file, so the message is the same everywhere.
    let restart = match restart_from {
        Some(path) => Some(checkpoint::read_checkpoint::<D>(path, &fingerprint).map_err(|m| {
            RunError::Scene(SceneError::new(
                "--restart",
                &m,
                "a complete checkpoint.h5 written by this scene",
            ))
        })?),
        None => None,
    };
    let physics = build_physics::<D>(scene, setup.rho_liquid);
    if domain.is_root() {
        log::info!(
            "dimension {D}, {} rank(s); active effects: {}",
            domain.size,
            physics.active_effects().join(", ")
        );
        let dec = &scene.decomposition;
        log::info!(
            "decomposition: {} slab(s) across {:?}, faces rebalanced every {} steps, neighbour-list skin {}",
            domain.size,
            dec.split_axis,
            dec.rebalance_every,
            dec.skin
        );
        log::info!(
            "mode: {}; liquid density at T0 = {:.4}; h = {}, H = {}",
            if physics.energy_mode() {
                "energy (u integrated)"
            } else {
                "isothermal (thermostat)"
            },
            setup.rho_liquid,
            physics.short.h,
            physics.long.map(|l| l.h).unwrap_or(f64::NAN)
        );
        if let Some(u) = &setup.units {
            log::info!(
                "units: 1 length = {:.4e} m, 1 time = {:.4e} s; We {:.3}, Re {:.2}, Bo {:.4}; reduced U {:.4}, g {:.5}, nu {:.5} (model gamma {})",
                u.length, u.time, u.weber, u.reynolds, u.bond, u.speed, u.gravity, u.kinematic_viscosity, u.model_surface_tension
            );
        }
    }
    // Every rank builds the same initial state (or reads the same
    // checkpoint); Simulation::new keeps its slab.
    let all = match &restart {
        Some(r) => {
            if domain.is_root() {
                log::info!(
                    "restarting from {} at step {}, t = {} ({} particles)",
                    restart_from.map(|p| p.display().to_string()).unwrap_or_default(),
                    r.clock.step,
                    r.clock.time,
                    r.particles.len()
                );
            }
            r.particles.clone()
        }
        None => initial_particles::<D>(setup, &physics, domain).map_err(RunError::Scene)?,
    };
    let positions: Vec<SVector<f64, D>> = all.position.clone();
    let (lo, hi) = bounding_box(&positions);
    let (box_min, box_max) = match (&restart, &scene.domain) {
        (Some(r), _) => (
            SVector::from_column_slice(&r.clock.box_min),
            SVector::from_column_slice(&r.clock.box_max),
        ),
        (None, Some(b)) => (
            SVector::from_iterator(b.min.iter().copied()),
            SVector::from_iterator(b.max.iter().copied()),
        ),
        (None, None) => {
            let pad = SVector::<f64, D>::repeat((10.0 * physics.cutoffs().max()).max((hi - lo).max()));
            (lo - pad, hi + pad)
        }
    };
    if let Some(k) =
        (0..all.len()).find(|&k| (0..D).any(|d| positions[k][d] < box_min[d] || positions[k][d] > box_max[d]))
    {
        return Err(RunError::Scene(SceneError::new(
            "domain",
            &format!("particle {k} starts outside the domain box"),
            "a domain.min/domain.max that contains every initial particle (or leave [domain] out)",
        )));
    }
    let n_total = all.len() as u64;
    let n_fluid = (0..all.len()).filter(|&i| all.is_fluid(i)).count() as u64;
    let adaptive = scene.time.mode == TimeStepMode::Adaptive;
    let wall_b = scene.wall.as_ref().map(WallFootprint::from_scene);
    let wall_top = scene.wall.as_ref().map(|w| w.y);
    let mut sim = Simulation::new(
        physics,
        all,
        domain,
        box_min,
        box_max,
        wall_b,
        scene.time.dt,
        scene.time.cfl,
        adaptive,
        scene.time.dt_max.unwrap_or(f64::INFINITY),
        Layout::from_scene(scene),
    );
    sim.density_limit = scene.run.density_limit;
    sim.exclude_escaped = scene.domain.as_ref().is_some_and(|b| b.escape == Escape::Exclude);
    // Energy mode starts from u = c_v T0 - a rho* of the initial density.
    if sim.physics.energy_mode() && restart.is_none() {
        for i in 0..sim.particles.n_owned {
            if sim.particles.is_fluid(i) {
                let rho_star = match sim.physics.caloric_density {
                    CaloricDensity::Short => sim.particles.density[i],
                    CaloricDensity::Long => sim.particles.density_long[i],
                };
                sim.particles.internal_energy[i] = sim.physics.internal_energy_at(scene.material.temperature, rho_star);
            }
        }
        sim.evaluate_forces(true);
        // The first step limit was taken while u was not yet set: take it again.
        sim.dt = scene.time.dt;
    }
    if let Some(r) = &restart {
        // The first kick uses the checkpoint's forces, not the ones just
        // evaluated with lists built here (their order differs from the
        // original run's, and so may the last bits).
        let p = &mut sim.particles;
        for i in 0..p.n_owned {
            let k = p.id[i] as usize;
            p.acceleration[i] = r.particles.acceleration[k];
            p.energy_rate[i] = r.particles.energy_rate[k];
        }
        sim.time = r.clock.time;
        sim.step = r.clock.step;
    }
    // The state checks again, now with the scene's density limit and u.
    sim.close_step(true);
    if let Some(r) = &restart {
        // As the original run after this step: its dt, and lists rebuilt next.
        sim.dt = r.clock.dt;
        sim.force_rebuild_next();
    }
    let (start_step, start_time) = (sim.step, sim.time);
    // Every rank takes the same branch with the same message.
    if let Some(what) = shared_failure(&sim, false) {
        return Err(RunError::Scene(SceneError::new(
            "drop",
            &format!("the initial state is bad: {what}"),
            "drops in the liquid window, away from the wall, inside the domain",
        )));
    }

    // ---- only now is output written ----
    // Every I/O outcome is agreed among the ranks, so that a failure on one
    // rank (rank 0 alone writes the CSV) stops all of them with its message.
    let agreed = |r: Result<(), String>| domain.agree(r).map_err(RunError::Io);
    let snapshots = output_dir.join("snapshots");
    agreed(std::fs::create_dir_all(&snapshots).map_err(|e| format!("{}: cannot create: {e}", snapshots.display())))?;
    let scene_record = if domain.is_root() {
        // Record where the output really went (--output may differ from output.dir).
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
            .and_then(|()| provenance::write(output_dir, domain.size as u64))
    } else {
        Ok(())
    };
    agreed(scene_record)?;
    let meta = |sim: &Simulation<D>| SnapshotMeta {
        time: sim.time,
        step: sim.step,
        length_unit_m: setup.units.map(|u| u.length),
        time_unit_s: setup.units.map(|u| u.time),
        mass: scene.material.mass,
        h: scene.material.h,
        h_long: scene.material.h_long(),
    };
    // The XDMF time series (rank 0 writes it; a restart continues it).
    let series = std::cell::RefCell::new(match &restart {
        Some(_) if domain.is_root() => xdmf::Series::resume(&snapshots),
        _ => xdmf::Series::default(),
    });
    let write_snap = |sim: &Simulation<D>| -> Result<(), RunError> {
        let path = snapshots.join(format!("snap_{:08}.h5", sim.step));
        agreed(snapshot::write_snapshot(
            domain,
            &path,
            &sim.particles,
            &sim.physics,
            &meta(sim),
        ))?;
        let sidecar = if domain.is_root() {
            series
                .borrow_mut()
                .add(&snapshots, sim.step, n_total as usize, D, sim.time)
        } else {
            Ok(())
        };
        agreed(sidecar)
    };
    let write_row = |sim: &Simulation<D>, csv: &mut CsvWriter| -> Result<Diagnostics, RunError> {
        let d = diagnostics::measure(domain, &sim.particles, &sim.physics, &sim.neighbors, wall_top);
        let values: Vec<f64> = diagnostics_row(sim, &d, setup.units.as_ref())
            .iter()
            .map(|c| c.1)
            .collect();
        agreed(csv.row(&values).map_err(|e| format!("diagnostics.csv: {e}")))?;
        Ok(d)
    };
    let csv_path = output_dir.join("diagnostics.csv");
    let header: Vec<String> = {
        let d = diagnostics::measure(domain, &sim.particles, &sim.physics, &sim.neighbors, wall_top);
        diagnostics_row(&sim, &d, setup.units.as_ref())
            .iter()
            .map(|c| c.0.to_string())
            .collect()
    };
    let created = match &restart {
        Some(r) => CsvWriter::resume(&csv_path, &header, r.clock.step, domain.is_root()),
        None => CsvWriter::create(&csv_path, &header, domain.is_root()),
    }
    .map_err(|e| format!("{}: {e}", csv_path.display()));
    agreed(created.as_ref().map(|_| ()).map_err(String::clone))?;
    let mut csv = created.map_err(RunError::Io)?;

    // A restart's step was written by the run that made the checkpoint.
    let mut last = if restart.is_none() {
        write_snap(&sim)?;
        write_row(&sim, &mut csv)?
    } else {
        diagnostics::measure(domain, &sim.particles, &sim.physics, &sim.neighbors, wall_top)
    };
    let checkpoint_path = output_dir.join("checkpoint.h5");
    let write_checkpoint = |sim: &Simulation<D>| -> Result<(), RunError> {
        let clock = checkpoint::Clock {
            step: sim.step,
            time: sim.time,
            dt: sim.dt,
            box_min: sim.box_min.as_slice().to_vec(),
            box_max: sim.box_max.as_slice().to_vec(),
        };
        agreed(checkpoint::write_checkpoint(
            domain,
            &checkpoint_path,
            &sim.particles,
            &clock,
            &fingerprint,
        ))?;
        if domain.is_root() {
            log::info!(
                "checkpoint at step {} (t = {}) written to {}",
                sim.step,
                sim.time,
                checkpoint_path.display()
            );
        }
        Ok(())
    };
    let every_steps = scene.checkpoint.every_steps;
    let every_seconds = scene.checkpoint.every_minutes * 60.0;
    let mut next_checkpoint_step = if every_steps > 0 {
        sim.step + every_steps
    } else {
        u64::MAX
    };
    let mut last_checkpoint = Instant::now();
    // A checkpoint asked for (by steps, clock or signal) and not yet written,
    // and whether to stop after it (SIGTERM).
    let mut checkpoint_due = false;
    let mut stop_after_checkpoint = false;
    signals::install();
    let steps_limit = scene.run.steps;
    let end_time = scene.run.end_time;
    let done = |sim: &Simulation<D>| match (steps_limit, end_time) {
        (Some(n), _) => sim.step >= n,
        (None, Some(t)) => sim.time >= t * (1.0 - 1e-12),
        (None, None) => true,
    };
    if domain.is_root() {
        log::info!(
            "{n_total} particles ({n_fluid} fluid); dt = {:.4e}; writing to {}",
            sim.dt,
            output_dir.display()
        );
    }
    // Time only the loop: the set-up force evaluations are not part of it.
    sim.timers = PassTimers::default();
    sim.rebuilds = 0;
    let started = Instant::now();
    let mut last_report = Instant::now();
    let mut good: OwnedState<D> = sim.particles.owned_state();
    let mut good_time = sim.time;
    while !done(&sim) {
        if let (None, Some(t)) = (steps_limit, end_time) {
            // Land exactly on the end time.
            sim.dt = sim.dt.min(t - sim.time);
        }
        // Requests travel in the end-of-step reduction, so that every rank
        // sees them at the same step (the root's clock decides the timer).
        let timer_due =
            domain.is_root() && every_seconds > 0.0 && last_checkpoint.elapsed().as_secs_f64() >= every_seconds;
        sim.local_requests = [
            f64::from(u8::from(timer_due)),
            f64::from(u8::from(signals::take_usr1())),
            f64::from(u8::from(signals::term_requested())),
        ];
        sim.step();
        if let Some(failure) = shared_failure(&sim, true) {
            return Err(stop_unstable(
                &mut sim,
                &good,
                good_time,
                failure,
                &write_snap,
                &mut csv,
            ));
        }
        sim.particles.save_owned_state(&mut good);
        good_time = sim.time;
        let final_step = done(&sim);
        let clock = Instant::now();
        if sim.step.is_multiple_of(scene.output.diagnostics_every) || final_step {
            last = write_row(&sim, &mut csv)?;
        }
        if sim.step.is_multiple_of(scene.output.snapshot_every) || final_step {
            write_snap(&sim)?;
        }
        let [timer, usr1, term] = sim.requests;
        if sim.step >= next_checkpoint_step || timer || usr1 || term {
            checkpoint_due = true;
            stop_after_checkpoint |= term;
        }
        if checkpoint_due && !final_step {
            if !sim.next_step_rebuilds() && scene.decomposition.rebalance_every == 0 {
                sim.force_rebuild_next();
            }
            // Otherwise wait for the next rebuild (at most rebalance_every
            // steps away): a checkpoint then leaves the trajectory unchanged.
            if sim.next_step_rebuilds() {
                agreed(csv.flush().map_err(|e| format!("diagnostics.csv: {e}")))?;
                write_checkpoint(&sim)?;
                checkpoint_due = false;
                last_checkpoint = Instant::now();
                if every_steps > 0 {
                    while next_checkpoint_step <= sim.step {
                        next_checkpoint_step += every_steps;
                    }
                }
                if stop_after_checkpoint {
                    return Err(RunError::Stopped(format!(
                        "stopped on SIGTERM at step {} (t = {}); resume with --restart {}",
                        sim.step,
                        sim.time,
                        checkpoint_path.display()
                    )));
                }
            }
        }
        sim.timers.output += clock.elapsed().as_secs_f64();
        if domain.is_root() && last_report.elapsed().as_secs_f64() > 10.0 {
            last_report = Instant::now();
            let rate = ((sim.step - start_step) as f64 * n_fluid as f64) / started.elapsed().as_secs_f64();
            // Progress of this run (a restart starts part of the way).
            let progress = match (steps_limit, end_time) {
                (Some(n), _) => (sim.step - start_step) as f64 / (n.saturating_sub(start_step)).max(1) as f64,
                (_, Some(t)) => (sim.time - start_time) / (t - start_time).max(1e-300),
                _ => 1.0,
            };
            let eta = started.elapsed().as_secs_f64() * (1.0 - progress) / progress.max(1e-9);
            let physical = setup
                .units
                .map(|u| format!(" ({:.3} ms)", sim.time * u.time * 1e3))
                .unwrap_or_default();
            log::info!(
                "step {} t = {:.4}{physical} dt = {:.3e} {:.3e} fluid particle-steps/s, ETA {:.0} s",
                sim.step,
                sim.time,
                sim.dt,
                rate,
                eta
            );
        }
    }
    agreed(csv.flush().map_err(|e| format!("diagnostics.csv: {e}")))?;
    let wall = started.elapsed().as_secs_f64();
    let pairs = domain.global_sum_u64(sim.pairs_visited);
    // Load imbalance in time: max/mean over ranks of the time spent in the
    // passes and the search (waiting at reductions and exchanges excluded).
    let busy = domain.all_gather_f64(&[sim.timers.busy()]);
    let busy_imbalance =
        busy.iter().cloned().fold(0.0, f64::max) / (busy.iter().sum::<f64>() / busy.len() as f64).max(1e-12);
    let excluded = domain.global_sum_u64(sim.excluded);
    if domain.is_root() {
        log::info!(
            "done: {} steps to t = {:.5} in {:.2} s; {:.3e} fluid particle-steps/s, {:.3e} neighbour pairs/s",
            sim.step - start_step,
            sim.time,
            wall,
            (sim.step - start_step) as f64 * n_fluid as f64 / wall.max(1e-12),
            pairs as f64 / wall.max(1e-12)
        );
        log::info!("time per part (rank 0): {}", sim.timers.report(wall));
        log::info!(
            "neighbour lists rebuilt {} times in {} steps; load imbalance (max/mean busy time over ranks) {busy_imbalance:.3}",
            sim.rebuilds,
            sim.step
        );
        log::info!(
            "final state: kinetic energy {:.6e}, total energy {:.6e}, max density {:.4}, spread {:.3}, apex {:.3}, {} fluid particles ({excluded} excluded in this run)",
            last.kinetic_energy,
            last.total_energy,
            last.max_density,
            last.spread_diameter,
            last.apex_height,
            last.n_fluid
        );
    }
    Ok(RunSummary {
        steps: sim.step,
        time: sim.time,
        output_dir: output_dir.to_path_buf(),
        last,
    })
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

/// After `close_step`: the failure with the lowest particle id over all
/// ranks, described the same on every rank (None when no rank found one).
/// Collective only when some rank failed (every rank knows that flag).
fn shared_failure<const D: usize>(sim: &Simulation<D>, with_step: bool) -> Option<String> {
    if !sim.failed_somewhere {
        return None;
    }
    sim.domain.first_message(sim.failure.clone().map(|f| {
        let step = if with_step {
            format!("step {}: ", f.step)
        } else {
            String::new()
        };
        (
            f.particle,
            format!("{step}particle {}: {} {}", f.particle, f.quantity, f.detail),
        )
    }))
}

/// The state went bad: restore the last good state, write it as a snapshot,
/// and describe the failure. Collective.
fn stop_unstable<const D: usize>(
    sim: &mut Simulation<D>,
    good: &OwnedState<D>,
    good_time: f64,
    failure: String,
    write_snap: &dyn Fn(&Simulation<D>) -> Result<(), RunError>,
    csv: &mut CsvWriter,
) -> RunError {
    sim.particles.restore(good);
    sim.step -= 1;
    sim.time = good_time;
    sim.migrate();
    sim.evaluate_forces(true);
    let _ = csv.flush();
    let saved = write_snap(sim);
    let kept = match saved {
        Ok(()) => format!(
            "last good state (step {}) written to snapshots/snap_{:08}.h5",
            sim.step, sim.step
        ),
        Err(RunError::Io(e)) => format!("could not write the last good state: {e}"),
        Err(_) => "could not write the last good state".into(),
    };
    RunError::Unstable(format!("the run became unstable at {failure}; {kept}"))
}

/// `dropmpi check`: build the physics and the unrelaxed initial particles,
/// run the wall and overlap checks, but write nothing and run no step.
pub fn check_initial_state(setup: &Setup) -> Result<String, SceneError> {
    let mut unrelaxed = setup.clone();
    unrelaxed.scene.relax = None;
    let n = match setup.scene.dimension {
        2 => initial_particles::<2>(
            &unrelaxed,
            &build_physics::<2>(&setup.scene, setup.rho_liquid),
            &Domain::serial(),
        )?
        .len(),
        _ => initial_particles::<3>(
            &unrelaxed,
            &build_physics::<3>(&setup.scene, setup.rho_liquid),
            &Domain::serial(),
        )?
        .len(),
    };
    Ok(format!(
        "{n} particles, {}D{}",
        setup.scene.dimension,
        if setup.scene.relax.is_some() {
            " (relaxation not run by check; overlap checked on the unrelaxed lattice)"
        } else {
            ""
        }
    ))
}
