//! The simulation state on one rank and its kick-drift-kick step: the
//! neighbour search, the passes with the halo exchanges between them, the
//! migrations and rebalances of the slabs, and the one end-of-step
//! reduction. The driver (`run/mod.rs`) and the relaxation (`setup/relax.rs`)
//! both step it.

use super::health;
use super::progress::PassTimers;
use super::schedule::Requests;
use crate::domain::exchange::{Decomposition, ExchangeMode};
use crate::domain::grid::{balanced_grid, grid_shape, SlabGrid};
use crate::domain::slabs::{imbalance, Slabs};
use crate::domain::Domain;
use crate::integrate;
use crate::neighbors::{self, NeighborList, PairOncePlan};
use crate::particles::{Field, Kind, Particles};
use crate::physics::pair_noise::NoiseClock;
use crate::physics::Physics;
use crate::scene::schema::{Axis, Escape, Scene, TimeStepMode};
use crate::scene::wall::WallFootprint;
use crate::setup::bounds::Bounds;
use crate::threads::{map_blocks, RowBlocks};
use nalgebra::SVector;
use std::time::Instant;

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeControl {
    /// The first (fixed mode: every) step.
    pub dt: f64,
    /// Courant number of the adaptive limit.
    pub cfl: f64,
    /// Adaptive: dt follows `integrate::step_limit` after every step.
    pub adaptive: bool,
    /// Cap of the adaptive step.
    pub dt_max: f64,
}

impl TimeControl {
    pub fn from_scene(scene: &Scene) -> Self {
        Self {
            dt: scene.time.dt,
            cfl: scene.time.cfl,
            adaptive: scene.time.mode == TimeStepMode::Adaptive,
            dt_max: scene.time.dt_max.unwrap_or(f64::INFINITY),
        }
    }

    /// A fixed step (relaxation, tests).
    pub fn fixed(dt: f64) -> Self {
        Self {
            dt,
            cfl: 0.25,
            adaptive: false,
            dt_max: f64::INFINITY,
        }
    }
}

/// What a fluid particle may not do without stopping the run (`health.rs`).
#[derive(Clone, Copy, Debug)]
pub struct Limits<const D: usize> {
    /// Fluid particles must stay inside the domain box.
    pub bounds: Bounds<D>,
    /// `domain.escape = "exclude"`: fluid particles leaving the box are
    /// excluded (`Kind::Excluded`) instead of stopping the run.
    pub exclude_escaped: bool,
    /// The wall's bottom row height and lateral extent: a fluid particle below
    /// that row and above the wall's footprint is behind the wall. (Past the
    /// wall's end a particle may fall freely; the domain box then bounds it.)
    pub wall: Option<WallFootprint>,
    /// Fraction of the pole density 1/b at which the run stops.
    pub density_limit: f64,
}

impl<const D: usize> Limits<D> {
    pub fn from_scene(scene: &Scene, bounds: Bounds<D>) -> Self {
        Self {
            bounds,
            exclude_escaped: scene.domain.as_ref().is_some_and(|b| b.escape == Escape::Exclude),
            wall: scene.wall.as_ref().map(WallFootprint::from_scene),
            density_limit: scene.run.density_limit,
        }
    }
}

/// How the work is laid out: the split axis, the neighbour-list skin and
/// how often the slab faces move. None of it changes the results.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    pub axis: usize,
    /// The axis a column's slabs are cut across (`decomposition.second_axis`).
    pub second_axis: usize,
    /// `decomposition.slabs_per_column`: 1 plain slabs, 0 the most nearly
    /// square grid.
    pub slabs_per_column: usize,
    pub skin: f64,
    pub rebalance_every: u64,
    /// Threads per rank for the neighbour build and the passes.
    pub threads: usize,
    pub exchange: ExchangeMode,
}

/// Inner faces to three decimals, for the log.
fn rounded_faces(slabs: &Slabs) -> Vec<f64> {
    let inner = &slabs.faces[1..slabs.faces.len() - 1];
    inner.iter().map(|f| (f * 1000.0).round() / 1000.0).collect()
}

impl Layout {
    /// [columns, slabs per column] on `ranks` ranks. `run::start` refuses a
    /// `slabs_per_column` that does not divide the rank count before any
    /// rank gets here; should one slip through, plain slabs (same bits,
    /// other speed).
    pub fn shape(&self, ranks: usize) -> [usize; 2] {
        grid_shape(ranks, self.slabs_per_column).unwrap_or([ranks.max(1), 1])
    }

    /// `domain::grid::balanced_grid` with this layout's shape and axes over
    /// the box `bounds`.
    fn balanced_grid<const D: usize>(
        &self,
        domain: &Domain,
        bounds: &Bounds<D>,
        halo_width: f64,
        points: &[SVector<f64, D>],
        work: &[u64],
    ) -> (SlabGrid, Vec<u64>) {
        let axes = [self.axis, self.second_axis];
        let span = axes.map(|a| [bounds.min[a], bounds.max[a]]);
        let shape = self.shape(domain.size as usize);
        balanced_grid(domain, shape, axes, span, halo_width, points, work)
    }

    pub fn from_scene(scene: &Scene) -> Self {
        let d = &scene.decomposition;
        Self {
            axis: d.split_axis.index(),
            second_axis: d.second_axis_index(scene.dimension),
            slabs_per_column: d.slabs_per_column,
            skin: d.skin,
            rebalance_every: d.rebalance_every,
            threads: d.threads,
            exchange: d.exchange,
        }
    }

    /// Rebuild every step, never rebalance (relaxation, tests).
    pub fn plain() -> Self {
        Self {
            axis: 0,
            second_axis: 1,
            slabs_per_column: 1,
            skin: 0.0,
            rebalance_every: 0,
            threads: 1,
            exchange: ExchangeMode::default(),
        }
    }
}

/// A state check that failed: which particle, which step, which quantity.
#[derive(Clone, Debug)]
pub struct StateFailure {
    pub step: u64,
    pub particle: u64,
    pub quantity: &'static str,
    pub detail: String,
}

/// What `close_step` reads off the owned particles of this rank.
struct OwnedScan {
    /// The extremes of the step limit.
    extremes: integrate::StateExtremes,
    /// The largest squared distance a fluid particle moved since the last
    /// rebuild (0 before the first).
    moved2: f64,
    /// The bad particle with the lowest id, if any.
    failure: Option<StateFailure>,
}

/// The state of one running simulation on this rank.
pub struct Simulation<'d, const D: usize> {
    pub physics: Physics<D>,
    pub particles: Particles<D>,
    pub domain: &'d Domain,
    pub neighbors: NeighborList,
    /// The rows of `neighbors` in one block per thread (`crate::threads`).
    row_blocks: RowBlocks,
    /// What the attraction's pair-once sums need of `neighbors` and
    /// `row_blocks` (`PairOncePlan`).
    pair_once: PairOncePlan,
    /// Anchor of the global cell grid: the box's lower corner at the start.
    origin: SVector<f64, D>,
    pub limits: Limits<D>,
    pub time_control: TimeControl,
    /// Particles this rank excluded so far.
    pub excluded: u64,
    pub time: f64,
    pub step: u64,
    pub dt: f64,
    /// Neighbour pairs visited, summed over the run (for the performance report).
    pub pairs_visited: u64,
    /// Attraction pair terms computed (`PairOncePlan::pair_terms` per step).
    pub attraction_terms: u64,
    /// The current plan's pair terms per attraction pass.
    pair_once_terms: u64,
    /// Wall-clock seconds spent in each part of the step, for the end-of-run report.
    pub timers: PassTimers,
    /// Slabs and halo plan of this rank.
    pub decomposition: Decomposition,
    pub layout: Layout,
    /// The fields each pass declares for the halo exchange after it.
    fields_after_density: Vec<Field>,
    fields_after_heat_flux: Vec<Field>,
    /// Owned positions when the neighbour list was built: the skin test,
    /// and the restart of a checkpoint builds its lists from them.
    built_at: Vec<SVector<f64, D>>,
    /// Neighbour-list rebuilds so far.
    pub rebuilds: u64,
    /// Must the next step rebuild the lists? Decided at the end of a step.
    rebuild_next: bool,
    /// Reused buffers for the half-step v and u of `step`.
    half_velocity: Vec<SVector<f64, D>>,
    half_energy: Vec<f64>,
    /// The attraction's row sums of the last force evaluation (memory reused).
    attraction_sums: Vec<(SVector<f64, D>, f64)>,
    /// Reused buffer of the step's particle shifts (`[shifting]` only): made
    /// from the state at the end of each step and used at once, never kept.
    shift: Vec<SVector<f64, D>>,
    /// This rank's first bad particle after the last step (`close_step`).
    pub failure: Option<StateFailure>,
    /// This rank's requests for the end-of-step reduction.
    pub local_requests: Requests,
    /// The same after the reduction: did any rank ask?
    pub requests: Requests,
    /// Did any rank find a bad particle after the last step?
    pub failed_somewhere: bool,
}

impl<'d, const D: usize> Simulation<'d, D> {
    /// Set up and evaluate the forces of the initial state. Every rank passes
    /// a part of the particles, the parts disjoint and together all of them
    /// (any split gives the same bits: the faces come from summed counts and
    /// every rank stores its particles in cell order); the first migration
    /// sends each particle to the rank of its slab.
    pub fn new(
        physics: Physics<D>,
        mut particles: Particles<D>,
        domain: &'d Domain,
        limits: Limits<D>,
        time_control: TimeControl,
        layout: Layout,
    ) -> Self {
        particles.resize_derived(
            physics.needs_long_density(),
            physics.viscosity.is_some(),
            physics.conduction.is_some(),
        );
        let halo_width = physics.cutoffs().max() + layout.skin;
        let bounds = limits.bounds;
        // First faces: equal particle counts, from the histograms of every
        // rank's part summed over the ranks (integer counts: the same faces
        // whichever rank holds which particles). The first migration then
        // sends every particle to its box.
        let counts = vec![1u64; particles.position.len()];
        let (grid, _) = layout.balanced_grid(domain, &bounds, halo_width, &particles.position, &counts);
        let fields_after_density = physics.fields_after_density();
        let fields_after_heat_flux = physics.fields_after_heat_flux();
        let mut sim = Self {
            physics,
            particles,
            domain,
            neighbors: NeighborList::default(),
            row_blocks: RowBlocks::single(0),
            pair_once: PairOncePlan::default(),
            origin: bounds.min,
            limits,
            time_control,
            excluded: 0,
            time: 0.0,
            step: 0,
            dt: time_control.dt,
            pairs_visited: 0,
            attraction_terms: 0,
            pair_once_terms: 0,
            timers: PassTimers::default(),
            decomposition: Decomposition::new(grid, halo_width, layout.exchange),
            layout,
            fields_after_density,
            fields_after_heat_flux,
            built_at: Vec::new(),
            rebuilds: 0,
            rebuild_next: true,
            half_velocity: Vec::new(),
            half_energy: Vec::new(),
            attraction_sums: Vec::new(),
            shift: Vec::new(),
            failure: None,
            local_requests: Requests::default(),
            requests: Requests::default(),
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
            1 + nl.row_len(i) as u64
        } else {
            1
        }
    }

    /// Move the slab faces so that every rank gets about the same work, as
    /// measured by the neighbour pairs of the current list (a count, not a
    /// clock, so the faces and the log are reproducible). Collective; the
    /// caller migrates and rebuilds next.
    pub fn rebalance(&mut self) -> (f64, f64) {
        let n = self.particles.n_owned;
        let work: Vec<u64> = (0..n).map(|i| self.particle_work(i)).collect();
        let before = imbalance(&self.domain.all_gather_u64(work.iter().sum()));
        let (grid, predicted) = self.layout.balanced_grid(
            self.domain,
            &self.limits.bounds,
            self.decomposition.halo_width,
            &self.particles.position[..n],
            &work,
        );
        let after = imbalance(&predicted);
        if self.domain.is_root() {
            let slabs = &grid.across;
            // Every few hundred steps a line; only the moves that matter at info level.
            let level = if self.step == 0 || before > 1.02 {
                log::Level::Info
            } else {
                log::Level::Debug
            };
            log::log!(
                level,
                "step {}: rebalance: work imbalance (max/mean neighbour entries per rank) {before:.3} -> {after:.3} (predicted); faces {:?}{}",
                self.step,
                rounded_faces(slabs),
                if grid.per_column() > 1 {
                    format!(" across {}, and each column's own across {}", Axis::name_of(slabs.axis), Axis::name_of(grid.second_axis()))
                } else {
                    String::new()
                }
            );
            if grid.per_column() > 1 {
                for (c, w) in grid.within.iter().enumerate() {
                    log::debug!("step {}: column {c}: faces {:?}", self.step, rounded_faces(w));
                }
            }
        }
        self.decomposition.grid = grid;
        (before, after)
    }

    /// End of a step (and of the set-up), in ONE collective reduction: the
    /// global extremes for the step limit, the largest distance moved since
    /// the last rebuild, whether any rank holds a bad particle, and the
    /// checkpoint and signal requests. Sets the next dt (adaptive mode;
    /// `first`: no larger than the current dt), the failure flags, and
    /// whether the next step must rebuild: it must when a particle may then
    /// have moved skin/2, bounded with the global speed and acceleration as
    /// moved + dt (v_max + dt/2 a_max). One synchronisation instead of three
    /// keeps ranks from waiting on each other.
    pub fn close_step(&mut self, first: bool) {
        let scan = self.scan_owned();
        // A NaN position does not count here (`max` passes over NaN): the
        // state check stops the run for it, so the next step never comes.
        let mut moved = scan.moved2.sqrt();
        self.failure = scan.failure;
        // Excluding a particle changes the lists: every rank rebuilds next.
        let excluded = if self.limits.exclude_escaped {
            self.exclude_escapees()
        } else {
            Vec::new()
        };
        if !excluded.is_empty() {
            moved = f64::INFINITY;
            // The excluded ones are not failures: check again without them.
            self.failure = self.check_state();
        }
        let extremes = scan.extremes;
        let [c, v, a, rho, moved, failed, timer, usr1, term] = {
            let e = extremes.to_maxima();
            let flag = if self.failure.is_some() { 1.0 } else { 0.0 };
            let [r0, r1, r2] = self.local_requests.to_maxima();
            self.domain
                .global_max_array([e[0], e[1], e[2], e[3], moved, flag, r0, r1, r2])
        };
        self.requests = Requests::from_maxima([timer, usr1, term]);
        self.local_requests = Requests::default();
        let global = integrate::StateExtremes::from_maxima([c, v, a, rho]);
        let time = self.time_control;
        if time.adaptive {
            let limit = integrate::step_limit(&global, &self.physics, time.cfl).min(time.dt_max);
            self.dt = if first { self.dt.min(limit) } else { limit };
        }
        self.failed_somewhere = failed > 0.0;
        let reach = moved + self.dt * (v + 0.5 * self.dt * a);
        self.rebuild_next = self.layout.skin <= 0.0 || !(reach < 0.5 * self.layout.skin);
    }

    /// `close_step`'s look at every owned particle, in one hand-off to the
    /// threads of the passes' row blocks (one per step: a hand-off per loop
    /// cost more than the loops: docs/performance.md). Each part is exact
    /// (max, min, lowest id), so the blocks give the serial result.
    fn scan_owned(&self) -> OwnedScan {
        let (p, physics, limits, step) = (&self.particles, &self.physics, &self.limits, self.step);
        // The positions of the last rebuild (none before the first).
        let built_at = (self.built_at.len() == p.n_owned).then_some(&self.built_at[..]);
        let single;
        let blocks = if self.row_blocks.rows() == p.n_owned {
            &self.row_blocks
        } else {
            single = RowBlocks::single(p.n_owned);
            &single
        };
        let parts = map_blocks(blocks, |rows| {
            let mut moved2 = 0.0f64;
            if let Some(built_at) = built_at {
                for i in rows.clone() {
                    if p.kind[i] == Kind::Fluid {
                        moved2 = moved2.max((p.position[i] - built_at[i]).norm_squared());
                    }
                }
            }
            OwnedScan {
                extremes: integrate::state_extremes_of(p, physics, rows.clone()),
                moved2,
                failure: health::first_failure(p, physics, limits, rows, step),
            }
        });
        parts
            .into_iter()
            .reduce(|a, b| OwnedScan {
                extremes: a.extremes.of_both(b.extremes),
                moved2: a.moved2.max(b.moved2),
                failure: health::first_of(a.failure, b.failure),
            })
            .expect("at least one block")
    }

    /// Exclude this rank's fluid particles that have left the domain box:
    /// frozen where they are, they interact with nothing from the next
    /// (rebuilt) list on. A decision on each particle's own state alone, so
    /// the same on every rank count. Returns the indices excluded now.
    fn exclude_escapees(&mut self) -> Vec<usize> {
        let bounds = self.limits.bounds;
        let p = &mut self.particles;
        let mut excluded = Vec::new();
        for i in 0..p.n_owned {
            let x = p.position[i];
            if p.kind[i] != Kind::Fluid || x.iter().any(|c| c.is_nan()) {
                continue;
            }
            if bounds.outside(&x) {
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
                // No pass computes its density, pressure or temperature any
                // more, and the next step rebuilds the lists without it: 0,
                // as on a rank it migrates to (docs/user-guide.md, kind 2).
                p.clear_derived(i);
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

    /// Where each owned particle was when the lists in use were built: a
    /// checkpoint stores them, and a restart builds its lists from them.
    pub fn list_positions(&self) -> &[SVector<f64, D>] {
        &self.built_at
    }

    /// The decision of the last `close_step`: must the next step rebuild
    /// the lists because particles moved or were excluded? (The rebalance
    /// steps rebuild whatever it says.) A checkpoint stores it.
    pub fn rebuild_next(&self) -> bool {
        self.rebuild_next
    }

    /// Set that decision: a restart takes the one its checkpoint stored.
    pub fn set_rebuild_next(&mut self, rebuild: bool) {
        self.rebuild_next = rebuild;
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
    /// The forces are those of the current state, at step `self.step`.
    pub fn evaluate_forces(&mut self, rebuild: bool) {
        self.evaluate_forces_of(rebuild, self.step);
    }

    /// `evaluate_forces` for the state of step `state_step`: the key of the
    /// pair noise (`physics::pair_noise`), so that a state's noise does not
    /// depend on where the evaluation happens (set-up, step, restart).
    fn evaluate_forces_of(&mut self, rebuild: bool, state_step: u64) {
        let clock = Instant::now();
        let cutoffs = self.physics.cutoffs().widened(self.layout.skin);
        if rebuild {
            self.decomposition.build_halo(self.domain, &mut self.particles);
        } else {
            self.decomposition.update_halo(self.domain, &mut self.particles);
        }
        let t0 = Instant::now();
        if rebuild {
            // The old list's memory is filled again, never held beside a
            // new one: in 3D the list is most of a rank's memory, and two
            // doubled the peak at the rebuild after the first rebalance.
            let old = std::mem::take(&mut self.neighbors);
            self.neighbors = neighbors::rebuild(old, &self.particles, &cutoffs, &self.origin, self.layout.threads);
            // The passes' rows in blocks of about equal neighbour counts.
            let nl = &self.neighbors;
            self.row_blocks =
                RowBlocks::balanced(self.layout.threads, self.particles.n_owned, |i| nl.row_len(i) as u64);
            // Only the attraction takes pairs once: without it no plan is made.
            self.pair_once = if self.physics.attraction.is_some() {
                PairOncePlan::new(nl, &self.row_blocks)
            } else {
                PairOncePlan::default()
            };
            self.pair_once_terms = self.pair_once.pair_terms(nl);
            // Refilled, not allocated anew: like the list, a fresh copy per
            // rebuild (24 MB for a 1M-particle 3D rank) only adds page faults.
            self.built_at.clear();
            self.built_at
                .extend_from_slice(&self.particles.position[..self.particles.n_owned]);
            self.rebuilds += 1;
        }
        self.pairs_visited += self.neighbors.pairs;
        let t1 = Instant::now();
        self.physics
            .density_pass(&mut self.particles, &self.neighbors, &self.row_blocks);
        let t2 = Instant::now();
        self.decomposition
            .exchange_declared(self.domain, &mut self.particles, &self.fields_after_density);
        let t3 = Instant::now();
        self.physics
            .heat_flux_pass(&mut self.particles, &self.neighbors, &self.row_blocks);
        let t4 = Instant::now();
        self.decomposition
            .exchange_declared(self.domain, &mut self.particles, &self.fields_after_heat_flux);
        let t5 = Instant::now();
        let noise_clock = NoiseClock {
            step: state_step,
            dt: self.dt,
        };
        self.physics.attraction_sums(
            &self.particles,
            &self.neighbors,
            &self.row_blocks,
            &self.pair_once,
            &mut self.attraction_sums,
        );
        let t5a = Instant::now();
        self.physics.force_pass(
            &mut self.particles,
            &self.neighbors,
            &self.row_blocks,
            &self.attraction_sums,
            noise_clock,
        );
        let t6 = Instant::now();
        self.attraction_terms += self.pair_once_terms;
        let secs = |a: Instant, b: Instant| (b - a).as_secs_f64();
        self.timers.communication += secs(clock, t0) + secs(t2, t3) + secs(t4, t5);
        self.timers.neighbours += secs(t0, t1);
        self.timers.density_pass += secs(t1, t2);
        self.timers.heat_flux_pass += secs(t3, t4);
        self.timers.force_pass += secs(t5, t6);
        self.timers.attraction += secs(t5, t5a);
    }

    /// `[shifting]`: move the owned fluid particles by their shifts
    /// (`Physics::shifting_pass`), computed from the positions and densities
    /// of this step's force evaluation; velocities and u are unchanged.
    /// Before `close_step`, so the skin test and the state checks see the
    /// moved particles. The densities, pressures and forces kept until the
    /// next evaluation are those of the positions before the shift.
    ///
    /// The step itself would need no exchange (the next step's halo update
    /// refreshes the ghosts before anything reads them), but the diagnostics
    /// measured between steps read ghost positions (the core potential of
    /// pairs across a slab face): without this halo update they would see
    /// the ghosts unshifted and differ from the serial run's.
    fn shift_particles(&mut self) {
        let mut shift = std::mem::take(&mut self.shift);
        self.physics
            .shifting_pass(&self.particles, &self.neighbors, &self.row_blocks, &mut shift);
        let p = &mut self.particles;
        for (i, dr) in shift.iter().enumerate() {
            if p.kind[i] == Kind::Fluid {
                p.position[i] += dr;
            }
        }
        self.shift = shift;
        let clock = Instant::now();
        self.decomposition.update_halo(self.domain, &mut self.particles);
        self.timers.communication += clock.elapsed().as_secs_f64();
    }

    /// One kick-drift-kick step of length `self.dt`. Forces are evaluated
    /// with the predicted velocity v_{n+1/2} + dt/2 a_n (and u likewise), so
    /// velocity-dependent terms see a second-order estimate of v_{n+1}.
    pub fn step(&mut self) {
        let dt = self.dt;
        let energy_mode = self.physics.energy_mode();
        if self.limits.exclude_escaped {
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
        self.evaluate_forces_of(rebuild, self.step + 1);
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
        if self.physics.shifting.is_some() {
            self.shift_particles();
        }
        self.time += dt;
        self.step += 1;
        self.close_step(false);
    }
}
