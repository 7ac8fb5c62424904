//! The initial state of a scene: the drops' lattices, the checks that need
//! no relaxed drop (the wall and the box, on the lattice), the relaxation,
//! the placement, the exact checks and the wall. Reads the scene, steps a
//! `run::simulation::Simulation` to relax, writes nothing.

pub mod bounds;
pub mod checks;
pub mod contact_speed;
pub mod part;
pub mod place;
pub mod relax;

use crate::domain::Domain;
use crate::particles::{Kind, Particles};
use crate::physics::Physics;
use crate::scaling::advice::{best_layout, measured_costs, Layout, Spread, MAX_THREADS_PER_RANK};
use crate::scaling::cost::Traffic;
use crate::scaling::decompose::Neighbourhood;
use crate::scene::init::{drop_particle_count, for_each_lattice_point};
use crate::scene::schema::{Axis, Scene, WallSection, WallShape};
use crate::scene::validate::Setup;
use crate::scene::wall::for_each_wall_particle;
use crate::scene::SceneError;
use bounds::Bounds;
use nalgebra::SVector;
use part::Part;
use relax::RelaxedDrop;
use std::collections::HashMap;
use std::path::Path;

/// Lattice spacings by which relaxation may move a drop's surface, for the
/// checks made before it (`checks::check_lattice`).
const RELAXATION_MARGIN_IN_SPACINGS: f64 = 2.0;

/// This rank's part of the initial particles of a scene: drops (relaxed and
/// placed), then wall. Ids: drop 0's particles first, then drop 1's, ...,
/// then the wall. Each rank generates, relaxes, places and checks only its
/// id block of every drop (`part.rs`) and keeps its id block of the wall:
/// N/P particles per rank, and the same particles (to the bit) as one
/// process makes. Collective; every rank returns the same error.
pub fn initial_particles<const D: usize>(
    setup: &Setup,
    physics: &Physics<D>,
    domain: &Domain,
) -> Result<Particles<D>, SceneError> {
    let scene = &setup.scene;
    let lattices: Vec<Part<D>> = scene
        .drops
        .iter()
        .map(|drop| {
            Part::of_block(domain, drop_particle_count(D, drop), |keep| {
                for_each_lattice_point::<D>(drop, keep)
            })
        })
        .collect();
    if scene.relax.is_some() {
        // What the relaxation starts from, placed: a drop inside the wall or
        // outside the box is refused now, not after the relaxation.
        let starts: Vec<Part<D>> = scene
            .drops
            .iter()
            .zip(&lattices)
            .map(|(drop, points)| {
                relax::scaled_to_density(points, scene.material.mass, drop.spacing, setup.rho_liquid, domain)
            })
            .collect();
        let placed = place_all(scene, starts, domain);
        let margin = RELAXATION_MARGIN_IN_SPACINGS * scene.drops.iter().map(|d| d.spacing).fold(0.0, f64::max);
        checks::check_lattice(scene, &placed, margin, domain)?;
    }
    let shapes = match &scene.relax {
        Some(_) => relaxed_shapes(setup, physics, &lattices, domain)?,
        None => lattices,
    };
    let drops = place_all(scene, shapes, domain);
    // A plane wall has no particles: its force is a function of the height
    // (physics/plane_wall.rs). Each rank walks the wall and keeps its id
    // block, and for the overlap check the points near its drops' particles.
    let wall = scene.wall.as_ref().filter(|w| w.shape == WallShape::Particles);
    let (wall_block, wall_points) = match wall {
        Some(w) => wall_points_of_rank(w, &drops, domain),
        None => (0..0, WallPoints::default()),
    };
    checks::check_wall_overlap(scene, &drops, &wall_points.near, domain)?;
    checks::check_barrier(scene, physics, &drops, domain)?;

    let mut particles = Particles::<D>::default();
    let mut first_id = 0u64;
    for (k, (part, drop)) in drops.iter().zip(&scene.drops).enumerate() {
        let v = drop
            .velocity
            .as_ref()
            .map(|v| SVector::<f64, D>::from_iterator(v.iter().copied()))
            .unwrap_or_else(SVector::zeros);
        for (i, x) in part.points.iter().enumerate() {
            // u is set from T0 and the initial density after the first density pass.
            let id = first_id + (part.first + i) as u64;
            particles.push(id, Kind::Fluid, k as i32, scene.material.mass, *x, v, f64::NAN);
        }
        first_id += part.n as u64;
    }
    for (i, x) in wall_block.zip(wall_points.block) {
        let id = first_id + i as u64;
        particles.push(id, Kind::Wall, -1, scene.material.mass, x, SVector::zeros(), 0.0);
    }
    if let Some(b) = &scene.domain {
        let bounds = Bounds::new(
            SVector::from_iterator(b.min.iter().copied()),
            SVector::from_iterator(b.max.iter().copied()),
        );
        checks::check_inside_box(&bounds, &particles, domain)?;
    }
    Ok(particles)
}

/// Every drop stretched and moved to its place, in scene order (collective).
fn place_all<const D: usize>(scene: &Scene, shapes: Vec<Part<D>>, domain: &Domain) -> Vec<Part<D>> {
    let mut drops: Vec<Part<D>> = Vec::with_capacity(shapes.len());
    for (drop, mut points) in scene.drops.iter().zip(shapes) {
        if drop.stretch != 1.0 {
            points = place::stretched(&points, drop.stretch, domain);
        }
        let placed = place::placed(scene, drop, &points, drops.last(), domain);
        drops.push(placed);
    }
    drops
}

/// The relaxed shape of every drop (centred positions), this rank's part of
/// each. Equal lattices relax to equal shapes: each relaxes once, or is
/// read from `relax.cache_dir`.
fn relaxed_shapes<const D: usize>(
    setup: &Setup,
    physics: &Physics<D>,
    lattices: &[Part<D>],
    domain: &Domain,
) -> Result<Vec<Part<D>>, SceneError> {
    let scene = &setup.scene;
    let relax = scene.relax.as_ref().expect("called with [relax]");
    let mut done: HashMap<String, Part<D>> = HashMap::new();
    let mut shapes = Vec::with_capacity(lattices.len());
    for (k, (drop, lattice)) in scene.drops.iter().zip(lattices).enumerate() {
        let key = relax::relaxation_key(scene, drop, relax, setup.rho_liquid);
        if let Some(shape) = done.get(&key) {
            shapes.push(shape.clone());
            continue;
        }
        let cache = relax
            .cache_dir
            .as_deref()
            .map(|dir| relax::cache_file(Path::new(dir), &key));
        let cached = cache
            .as_deref()
            .and_then(|file| relax::read_cached::<D>(file, &key, lattice.n, domain));
        let relaxed = match cached {
            Some(r) => {
                if domain.is_root() {
                    log::info!(
                        "drop {k} ({} particles): relaxed drop read from {}",
                        lattice.n,
                        cache.as_deref().map(|f| f.display().to_string()).unwrap_or_default()
                    );
                }
                r
            }
            None => {
                let start =
                    relax::scaled_to_density(lattice, scene.material.mass, drop.spacing, setup.rho_liquid, domain);
                let r = relax::relax_drop(scene, physics, &start, relax, k, domain)?;
                if let Some(file) = cache.as_deref() {
                    if let (Err(e), true) = (relax::write_cached(file, &key, &r, domain), domain.is_root()) {
                        log::warn!("relax.cache_dir: cannot store drop {k}'s relaxed shape: {e}");
                    }
                }
                r
            }
        };
        report_relaxed(setup, k, lattice.n, &relaxed, domain);
        done.insert(key, relaxed.position.clone());
        shapes.push(relaxed.position);
    }
    Ok(shapes)
}

/// The relaxed drop's centre density against the liquid's (rank 0 logs;
/// collective).
fn report_relaxed<const D: usize>(setup: &Setup, k: usize, n: usize, relaxed: &RelaxedDrop<D>, domain: &Domain) {
    let centre = relaxed.centre_density(domain);
    let max = relaxed.largest_density(domain);
    if !domain.is_root() {
        return;
    }
    let steps = setup.scene.relax.as_ref().map(|r| r.steps).unwrap_or(0);
    log::info!(
        "drop {k} ({n} particles) relaxed for {steps} steps from its lattice scaled to the liquid density {:.4}: centre density {centre:.4}, largest {max:.4}",
        setup.rho_liquid
    );
    if (centre / setup.rho_liquid - 1.0).abs() > 0.02 {
        log::warn!(
            "drop {k}: the relaxed centre density {centre:.4} is more than 2 % from the liquid's {:.4}: raise relax.steps",
            setup.rho_liquid
        );
    }
}

/// `dropmpi check`: build the physics and the unrelaxed initial particles,
/// run the wall, box and barrier checks, but write nothing and run no step.
pub fn check_initial_state(setup: &Setup) -> Result<String, SceneError> {
    check_and_lay_out(setup, None)
}

/// `dropmpi check SCENE --cores C`: the check, and the layout it suggests
/// for C cores (`suggested_layout`) as a last line "layout for C cores: R
/// ranks x T threads ...", which the batch scripts read.
pub fn check_and_lay_out(setup: &Setup, cores: Option<usize>) -> Result<String, SceneError> {
    let mut unrelaxed = setup.clone();
    unrelaxed.scene.relax = None;
    let scene = &setup.scene;
    let axis = scene.decomposition.split_axis.index();
    let inputs = match scene.dimension {
        2 => layout_inputs_of::<2>(&unrelaxed, axis)?,
        _ => layout_inputs_of::<3>(&unrelaxed, axis)?,
    };
    let wall = setup
        .wall_attraction_summary()
        .map(|w| format!("; {w}"))
        .unwrap_or_default();
    let layout = cores
        .map(|c| {
            let l = suggested_layout(&inputs, c);
            let states: Vec<String> = inputs
                .states
                .iter()
                .zip(&l.predictions)
                .map(|((name, spread), p)| {
                    let [a, b] = spread.extents();
                    format!(
                        "{name} ({} fluid particles over {a:.1} x {b:.1}) {:.0} %",
                        spread.particles(),
                        100.0 * p.efficiency
                    )
                })
                .collect();
            let (split, second) = (
                Axis::name_of(axis),
                Axis::name_of(scene.decomposition.second_axis_index(scene.dimension)),
            );
            let grid = if l.slabs_per_column == 1 {
                format!("as {} slabs across {split}", l.ranks)
            } else if l.columns() == 1 {
                format!("as one column of {} slabs across {second}", l.ranks)
            } else {
                format!(
                    "as {} columns across {split} of {} slabs across {second}",
                    l.columns(),
                    l.slabs_per_column
                )
            };
            format!(
                "\nlayout for {c} cores: {} ranks x {} threads, {grid} (decomposition.slabs_per_column = {}; the split the scaling model predicts fastest with at most {} threads per rank and every grid of the ranks, halo {:.2}, {:.0} list entries per particle; efficiency {}; docs/cluster.md)",
                l.ranks,
                l.threads,
                l.slabs_per_column,
                MAX_THREADS_PER_RANK,
                inputs.halo,
                inputs.work_per_particle - 1.0,
                states.join(", "),
            )
        })
        .unwrap_or_default();
    Ok(format!(
        "{} particles, {}D{wall}{}{layout}",
        inputs.particles,
        scene.dimension,
        if scene.relax.is_some() {
            " (relaxation not run by check; overlap checked on the unrelaxed lattice)"
        } else {
            ""
        }
    ))
}

/// What the layout advice needs of a scene: its particle count, the states
/// of its fluid along the split axis, the halo width, the work per particle
/// and the traffic of its physics.
#[derive(Clone, Debug)]
pub struct LayoutInputs {
    /// Every initial particle, wall included.
    pub particles: usize,
    /// The unrelaxed initial fluid ("start") and, when the scene has a
    /// domain box, the same particles spread evenly across it as a film on
    /// the wall ("spread": an impact's film at its widest), named; each on
    /// the split axis and the second axis.
    pub states: Vec<(&'static str, Spread)>,
    pub halo: f64,
    /// 1 plus the list entries of a particle in the bulk liquid (the
    /// particles within the list radius at the liquid's density): an upper
    /// bound, surfaces have fewer.
    pub work_per_particle: f64,
    pub traffic: Traffic,
}

/// The unrelaxed initial state of `setup`, as the layout advice sees it.
fn layout_inputs_of<const D: usize>(setup: &Setup, axis: usize) -> Result<LayoutInputs, SceneError> {
    let scene = &setup.scene;
    let physics = Physics::<D>::from_scene(scene, setup.rho_liquid);
    let particles = initial_particles::<D>(setup, &physics, &Domain::serial())?;
    let skin = scene.decomposition.skin;
    let cutoffs = physics.cutoffs();
    let radius = cutoffs.widened(skin).fluid();
    let ball = match D {
        2 => std::f64::consts::PI * radius * radius,
        _ => 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3),
    };
    let work_per_particle = 1.0 + (ball * setup.rho_liquid / scene.material.mass - 1.0).max(0.0);
    let second = scene.decomposition.second_axis_index(D);
    let fluid: Vec<[f64; 2]> = (0..particles.len())
        .filter(|&i| particles.kind[i] == Kind::Fluid)
        .map(|i| [particles.position[i][axis], particles.position[i][second]])
        .collect();
    let neighbourhood = Neighbourhood::of_dimensions(D);
    let mut states = vec![(
        "start",
        Spread::of_coordinates(&fluid, work_per_particle, neighbourhood),
    )];
    if let Some(b) = &scene.domain {
        // Walls lie across y and gravity acts along -y (or in the x-y plane
        // of an incline): the film at its widest fills the box across every
        // other axis, and along y it is as thick as the liquid's volume over
        // that area.
        const WALL_NORMAL: usize = 1;
        let width = |a: usize| (b.max[a] - b.min[a]).max(0.0);
        let area: f64 = (0..D).filter(|&a| a != WALL_NORMAL).map(width).product();
        let volume = fluid.len() as f64 * scene.material.mass / setup.rho_liquid;
        let film = |a: usize| {
            if a == WALL_NORMAL {
                (volume / area).min(width(a))
            } else {
                width(a)
            }
        };
        states.push((
            "spread",
            Spread::even(
                fluid.len() as u64,
                [film(axis), film(second)],
                work_per_particle,
                neighbourhood,
            ),
        ));
    }
    let costs = measured_costs();
    Ok(LayoutInputs {
        particles: particles.len(),
        states,
        halo: cutoffs.max() + skin,
        work_per_particle,
        traffic: Traffic::of_solver(
            D,
            physics.declared_widths(),
            costs.rebuilds_per_step,
            scene.decomposition.rebalance_every,
        ),
    })
}

/// The wall particles one rank of the set-up holds.
#[derive(Default)]
struct WallPoints<const D: usize> {
    /// Its id block of them, in id order (the wall particles it adds).
    block: Vec<SVector<f64, D>>,
    /// Those within reach of its drops' particles (the overlap check's).
    near: Vec<SVector<f64, D>>,
}

/// This rank's id block of the particle wall `w` (the range of wall indices
/// and their positions) and the wall points the overlap check of its drops'
/// particles can meet: those in the box around its particles widened by
/// twice the core range (once is enough; twice leaves room for rounding).
/// No rank holds the whole wall.
fn wall_points_of_rank<const D: usize>(
    w: &WallSection,
    drops: &[Part<D>],
    domain: &Domain,
) -> (std::ops::Range<usize>, WallPoints<D>) {
    let mut n = 0;
    for_each_wall_particle::<D>(w, |_, _| n += 1);
    let block = part::block_of(domain, n);
    let (mut lo, mut hi) = (
        SVector::<f64, D>::repeat(f64::INFINITY),
        SVector::<f64, D>::repeat(f64::NEG_INFINITY),
    );
    for x in drops.iter().flat_map(|d| &d.points) {
        lo = lo.inf(x);
        hi = hi.sup(x);
    }
    let reach = 2.0 * w.range;
    let near_mine = |x: &SVector<f64, D>| (0..D).all(|d| x[d] >= lo[d] - reach && x[d] <= hi[d] + reach);
    let mut mine = WallPoints::default();
    for_each_wall_particle::<D>(w, |k, x| {
        if block.contains(&k) {
            mine.block.push(x);
        }
        if near_mine(&x) {
            mine.near.push(x);
        }
    });
    (block, mine)
}

/// Ranks x threads for `cores` cores: the split the scaling model
/// (`scaling::advice`) predicts fastest, as a mean over the scene's states
/// (`LayoutInputs::states`), with the costs `scripts/scaling.sh` measured.
pub fn suggested_layout(inputs: &LayoutInputs, cores: usize) -> Layout {
    let states: Vec<Spread> = inputs.states.iter().map(|(_, s)| s.clone()).collect();
    best_layout(&measured_costs(), &inputs.traffic, &states, inputs.halo, cores)
}
