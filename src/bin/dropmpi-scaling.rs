//! The scaling model's driver (docs/scaling.md; `scripts/scaling.sh` runs it).
//!
//!   dropmpi-scaling model RUN_DIR SNAPSHOT --costs COSTS.json [--factors 3,7,16]
//!       [--ranks 16,32,...] [--threads 1,2,4,8,16] [--exact] [--summary FILE.json]  > model.csv
//!   dropmpi-scaling work-check RUN_DIR SNAPSHOT [--factors 1,2] [--ranks 16,64]  > check.csv
//!   mpirun -n 2 dropmpi-scaling ping  > ping.json
//!
//! `model` and `work-check` never start MPI (the model is pure, `dropmpi::scaling`);
//! `ping` times the solver's own exchange (`Domain::exchange`) between two ranks.

use dropmpi::analysis::frame::Frame;
use dropmpi::domain::grid::grid_shape;
use dropmpi::domain::Domain;
use dropmpi::physics::Physics;
use dropmpi::scaling::cost::{predict, Costs, Traffic};
use dropmpi::scaling::counts::PointCells;
use dropmpi::scaling::decompose::{
    balanced_slabs, block_cross_share, loads, thread_imbalance, Loads, Neighbourhood, Partition, SlabGrid,
};
use dropmpi::scaling::lattice::{Parents, Scaling};
use dropmpi::scaling::{children_work, Counting, ListRadii, ScaledCloud};
use std::io::Write;
use std::path::Path;
use std::time::Instant;

const USAGE: &str = "usage: dropmpi-scaling model RUN_DIR SNAPSHOT --costs COSTS.json [--factors 3,7,16] [--ranks 16,32,...] [--threads 1,2,...] [--exact] [--summary FILE]\n       dropmpi-scaling work-check RUN_DIR SNAPSHOT [--factors 1,2] [--ranks 16,64]\n       mpirun -n 2 dropmpi-scaling ping";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("model") => model(&args[1..]),
        Some("work-check") => work_check(&args[1..]),
        Some("ping") => ping(),
        _ => Err(USAGE.to_string()),
    };
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

/// Positional arguments and `--key value` options.
struct Options {
    positional: Vec<String>,
    named: Vec<(String, String)>,
    flags: Vec<String>,
}

impl Options {
    fn parse(raw: &[String], flags: &[&str]) -> Result<Self, String> {
        let mut o = Self {
            positional: Vec::new(),
            named: Vec::new(),
            flags: Vec::new(),
        };
        let mut it = raw.iter();
        while let Some(a) = it.next() {
            if let Some(key) = a.strip_prefix("--") {
                if flags.contains(&key) {
                    o.flags.push(key.to_string());
                } else {
                    let value = it.next().ok_or(format!("--{key} needs a value\n{USAGE}"))?;
                    o.named.push((key.to_string(), value.clone()));
                }
            } else {
                o.positional.push(a.clone());
            }
        }
        Ok(o)
    }

    fn get(&self, key: &str) -> Option<&str> {
        self.named.iter().rev().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    fn list(&self, key: &str, default: &[usize]) -> Result<Vec<usize>, String> {
        match self.get(key) {
            None => Ok(default.to_vec()),
            Some(v) => v
                .split(',')
                .map(|s| {
                    s.trim()
                        .parse()
                        .map_err(|_| format!("--{key}: '{s}' is not a whole number"))
                })
                .collect(),
        }
    }
}

/// What the model needs of the run: its particles at the snapshot and the
/// solver's radii and traffic for its scene.
struct Run {
    parents: Parents,
    spacing: f64,
    wall_spacing: f64,
    halo_width: f64,
    radii: ListRadii,
    declared: [usize; 2],
    rebalance_every: u64,
    time: f64,
    step: u64,
}

fn read_run(dir: &str, snapshot: &str) -> Result<Run, String> {
    let scene_path = Path::new(dir).join("scene.toml");
    let setup = dropmpi::scene::load(&scene_path.display().to_string(), &[]).map_err(|e| e.to_string())?;
    let scene = &setup.scene;
    if scene.dimension != 3 {
        return Err(format!("{}: the model is for 3D runs", scene_path.display()));
    }
    let physics = Physics::<3>::from_scene(scene, setup.rho_liquid);
    let skin = scene.decomposition.skin;
    let cutoffs = physics.cutoffs();
    let listed = cutoffs.widened(skin);
    let frame = Frame::<3>::read(Path::new(snapshot))?;
    let mut parents = Parents::default();
    let mut density = Vec::new();
    for k in 0..frame.id.len() {
        let p = [frame.position[k][0], frame.position[k][1], frame.position[k][2]];
        match frame.kind[k] {
            0 => {
                parents.fluid.push(p);
                density.push(frame.density[k]);
            }
            1 => parents.wall.push(p),
            // Excluded particles are frozen: no work, and far away.
            _ => {}
        }
    }
    if density.is_empty() {
        return Err(format!("{snapshot}: no fluid particles"));
    }
    // The bulk density sets the spacing of the blocks (the median: the
    // surface's SPH densities are low, the bulk is most of the film).
    density.sort_by(f64::total_cmp);
    let median = density[density.len() / 2];
    Ok(Run {
        parents,
        spacing: (scene.material.mass / median).cbrt(),
        wall_spacing: scene.wall.as_ref().map_or(0.5, |w| w.spacing),
        halo_width: cutoffs.max() + skin,
        radii: ListRadii {
            fluid: listed.fluid(),
            wall: listed.wall,
        },
        declared: physics.declared_widths(),
        rebalance_every: scene.decomposition.rebalance_every,
        time: frame.time,
        step: frame.step,
    })
}

struct Summary<'a> {
    ranks: &'a [dropmpi::scaling::decompose::RankLoad],
}

impl Summary<'_> {
    fn max<T: Copy + PartialOrd + Default>(&self, f: impl Fn(&dropmpi::scaling::decompose::RankLoad) -> T) -> T {
        self.ranks
            .iter()
            .map(f)
            .fold(T::default(), |a, b| if b > a { b } else { a })
    }

    fn sum(&self, f: impl Fn(&dropmpi::scaling::decompose::RankLoad) -> u64) -> u64 {
        self.ranks.iter().map(f).sum()
    }
}

fn model(raw: &[String]) -> Result<(), String> {
    let o = Options::parse(raw, &["exact"])?;
    let [dir, snapshot] = o.positional.as_slice() else {
        return Err(USAGE.into());
    };
    let costs_path = o.get("costs").ok_or("model needs --costs COSTS.json")?;
    let costs: Costs =
        serde_json::from_str(&std::fs::read_to_string(costs_path).map_err(|e| format!("{costs_path}: {e}"))?)
            .map_err(|e| format!("{costs_path}: {e}"))?;
    let factors = o.list("factors", &[3, 7, 16])?;
    let rank_counts = o.list("ranks", &[16, 32, 64, 128, 256, 512, 1024])?;
    let thread_counts = o.list("threads", &[1, 2, 4, 8, 16])?;
    let counting = if o.flags.iter().any(|f| f == "exact") {
        Counting::Exact
    } else {
        Counting::Estimated(4)
    };
    let run = read_run(dir, snapshot)?;
    let traffic = Traffic::of_solver(3, run.declared, costs.rebuilds_per_step, run.rebalance_every);
    let variants = [
        costs,
        costs.bytes_times(10.0),
        costs.bytes_times(100.0),
        costs.latency_times(10.0),
        costs.threads_losing(0.05),
    ];
    let mut out = std::io::stdout().lock();
    let header = "decomposition,factor,n_fluid,n_wall,ranks,px,pz,threads,cores,owned_max,owned_mean,work_max,work_mean,work_total,imbalance,thread_imbalance,ghosts_max,ghost_ratio_max,ghost_ratio_mean,ghost_bytes_max,partners_max,partners_mean,terms_total,terms_busiest,ghost_pairs_total,block_cross,compute,communication,step,serial,efficiency,efficiency_bytes_x10,efficiency_bytes_x100,efficiency_latency_x10,efficiency_threads_loss5";
    writeln!(out, "{header}").map_err(|e| e.to_string())?;
    let mut summaries = Vec::new();
    for &m in &factors {
        let clock = Instant::now();
        let scaling = Scaling::about_the_drop(&run.parents, m, run.spacing, run.wall_spacing);
        let (n_fluid, n_wall) = (scaling.fluid_count(&run.parents), scaling.wall_count(&run.parents));
        eprintln!("factor {m}: {n_fluid} fluid and {n_wall} wall particles: counting the work");
        let work = children_work(&run.parents, &scaling, run.radii, counting);
        let work_seconds = clock.elapsed().as_secs_f64();
        let cloud = ScaledCloud {
            parents: &run.parents,
            scaling,
            work: &work,
        };
        let total_work: u64 = work.iter().map(|&w| u64::from(w)).sum();
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        scaling.for_each_fluid(&run.parents, |p| {
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        });
        let extent: Vec<f64> = (0..3).map(|d| hi[d] - lo[d]).collect();
        summaries.push(serde_json::json!({
            "factor": m, "n_fluid": n_fluid, "n_wall": n_wall, "work_total": total_work,
            "work_per_fluid": (total_work as f64 - n_wall as f64) / n_fluid.max(1) as f64,
            "work_seconds": work_seconds, "fluid_extent": extent,
        }));
        for &ranks in &rank_counts {
            // The solver's own choice for `decomposition.slabs_per_column = 0`.
            let shape = grid_shape(ranks, 0).expect("0 fits any rank count");
            let mut decompositions: Vec<(&str, [usize; 2], Box<dyn Partition>)> = Vec::new();
            let slabs = if ranks > 1 {
                balanced_slabs(&cloud, 0, ranks, run.halo_width)
            } else {
                dropmpi::domain::slabs::Slabs::single(0)
            };
            decompositions.push(("slabs", [ranks, 1], Box::new(slabs)));
            if shape[1] > 1 {
                let grid = SlabGrid::balanced(&cloud, [0, 2], shape, run.halo_width);
                decompositions.push(("grid", shape, Box::new(grid)));
            }
            for (name, shape, partition) in &decompositions {
                let t0 = Instant::now();
                let l: Loads = loads(&cloud, partition.as_ref(), run.halo_width, Neighbourhood::Ball);
                let s = Summary { ranks: &l.ranks };
                let owned = s.sum(|r| r.owned);
                let ghosts = s.sum(|r| r.ghosts_in);
                let n = l.ranks.len() as f64;
                // Ghosts over owned per rank would be huge for an end slab
                // that owns a few wall particles: the most ghosts any rank
                // holds over the owned particles of a mean rank instead.
                let ghosts_max = s.max(|r| r.ghosts_in);
                let ghost_ratio_max = ghosts_max as f64 * n / owned.max(1) as f64;
                let ghost_bytes_max = s.max(|r| r.ghosts_in.max(r.ghosts_out)) as f64 * traffic.bytes_per_ghost();
                let partners_max = s.max(|r| r.partners_in.max(r.partners_out));
                let partners_mean = l.ranks.iter().map(|r| f64::from(r.partners_in)).sum::<f64>() / n;
                let work_max = s.max(|r| r.work);
                let work_sum = s.sum(|r| r.work);
                let terms_total: f64 = l.ranks.iter().map(|r| r.attraction_terms()).sum();
                let ghost_pairs_total = s.sum(|r| r.ghost_pairs);
                for &threads in &thread_counts {
                    let lambda = thread_imbalance(&l.busiest_rows, threads);
                    let busiest_terms = l.ranks[l.busiest].attraction_terms();
                    let cross = block_cross_share(
                        &l.busiest_points,
                        &l.busiest_rows,
                        &partition.region(l.busiest),
                        threads,
                        run.halo_width,
                        busiest_terms,
                    );
                    let p: Vec<_> = variants
                        .iter()
                        .map(|c| predict(c, &traffic, &l.ranks, threads, lambda, cross))
                        .collect();
                    writeln!(
                        out,
                        "{name},{m},{n_fluid},{n_wall},{ranks},{},{},{threads},{},{},{:.1},{work_max},{:.1},{work_sum},{:.5},{lambda:.5},{ghosts_max},{ghost_ratio_max:.5},{:.5},{ghost_bytes_max:.0},{partners_max},{partners_mean:.3},{terms_total:.0},{busiest_terms:.0},{ghost_pairs_total},{cross:.5},{:.6e},{:.6e},{:.6e},{:.6e},{:.5},{:.5},{:.5},{:.5},{:.5}",
                        shape[0],
                        shape[1],
                        ranks * threads,
                        s.max(|r| r.owned),
                        owned as f64 / n,
                        work_sum as f64 / n,
                        work_max as f64 * n / work_sum.max(1) as f64,
                        ghosts as f64 / owned.max(1) as f64,
                        p[0].compute,
                        p[0].communication,
                        p[0].step,
                        p[0].serial,
                        p[0].efficiency,
                        p[1].efficiency,
                        p[2].efficiency,
                        p[3].efficiency,
                        p[4].efficiency,
                    )
                    .map_err(|e| e.to_string())?;
                }
                eprintln!(
                    "factor {m}, {name} {}x{}: ghosts/owned {:.3}, {:.1} s",
                    shape[0],
                    shape[1],
                    ghosts as f64 / owned.max(1) as f64,
                    t0.elapsed().as_secs_f64()
                );
            }
        }
    }
    if let Some(path) = o.get("summary") {
        let doc = serde_json::json!({
            "snapshot": snapshot, "time": run.time, "step": run.step,
            "fluid_parents": run.parents.fluid.len(), "wall_parents": run.parents.wall.len(),
            "spacing": run.spacing, "wall_spacing": run.wall_spacing, "halo_width": run.halo_width,
            "fluid_radius": run.radii.fluid, "wall_radius": run.radii.wall,
            "values_per_ghost": traffic.values_per_ghost, "exchanges": traffic.exchanges,
            "collectives": traffic.collectives, "declared": run.declared,
            "counting": format!("{counting:?}"), "factors": summaries,
        });
        std::fs::write(
            path,
            serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())? + "\n",
        )
        .map_err(|e| format!("{path}: {e}"))?;
    }
    Ok(())
}

/// Exact against estimated work at small factors: the total, and the
/// imbalance of the balanced slabs (faces from the exact work).
fn work_check(raw: &[String]) -> Result<(), String> {
    let o = Options::parse(raw, &[])?;
    let [dir, snapshot] = o.positional.as_slice() else {
        return Err(USAGE.into());
    };
    let factors = o.list("factors", &[1, 2])?;
    let rank_counts = o.list("ranks", &[16, 64])?;
    let run = read_run(dir, snapshot)?;
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "factor,n_fluid,ranks,work_exact,work_estimated,imbalance_exact,imbalance_estimated,ghost_pairs_exact,ghost_pairs_estimated,grid_ghost_pairs_exact,grid_ghost_pairs_estimated,block_cross_exact,block_cross_estimated"
    )
    .map_err(|e| e.to_string())?;
    for &m in &factors {
        let scaling = Scaling::about_the_drop(&run.parents, m, run.spacing, run.wall_spacing);
        let exact = children_work(&run.parents, &scaling, run.radii, Counting::Exact);
        let estimated = children_work(&run.parents, &scaling, run.radii, Counting::Estimated(4));
        let total = |w: &[u16]| w.iter().map(|&v| u64::from(v)).sum::<u64>();
        let mut fluid = Vec::with_capacity(scaling.fluid_count(&run.parents));
        scaling.for_each_fluid(&run.parents, |p| fluid.push(p));
        let cells = PointCells::new(fluid.clone(), run.radii.fluid);
        // Pairs whose two fluid particles `owner` puts apart (each pair
        // once per side: what the ghosts add to the ranks' attraction terms).
        let pairs_apart = |owner: &dyn Fn(&[f64; 3]) -> usize| -> u64 {
            fluid
                .iter()
                .map(|p| {
                    let mine = owner(p);
                    cells.count_within_where(*p, |q| owner(q) != mine) as u64
                })
                .sum()
        };
        let exact_cloud = ScaledCloud {
            parents: &run.parents,
            scaling,
            work: &exact,
        };
        for &ranks in &rank_counts {
            let imbalance = |w: &[u16]| {
                let cloud = ScaledCloud {
                    parents: &run.parents,
                    scaling,
                    work: w,
                };
                // Each work's own faces, as the solver would balance it.
                let slabs = balanced_slabs(&cloud, 0, ranks, run.halo_width);
                let l = loads(&cloud, &slabs, run.halo_width, Neighbourhood::Ball);
                let work: Vec<u64> = l.ranks.iter().map(|r| r.work).collect();
                dropmpi::domain::slabs::imbalance(&work)
            };
            // The attraction's pairs across ranks, from the exact work: the
            // model's estimate (`NeighbourShares`) against the count.
            let slabs = balanced_slabs(&exact_cloud, 0, ranks, run.halo_width);
            let l = loads(&exact_cloud, &slabs, run.halo_width, Neighbourhood::Ball);
            let slab_estimate: u64 = l.ranks.iter().map(|r| r.ghost_pairs).sum();
            let slab_exact = pairs_apart(&|q: &[f64; 3]| slabs.owner(q[0]));
            // The solver's own choice for `decomposition.slabs_per_column = 0`.
            let shape = grid_shape(ranks, 0).expect("0 fits any rank count");
            let grid = SlabGrid::balanced(&exact_cloud, [0, 2], shape, run.halo_width);
            let grid_estimate: u64 = loads(&exact_cloud, &grid, run.halo_width, Neighbourhood::Ball)
                .ranks
                .iter()
                .map(|r| r.ghost_pairs)
                .sum();
            let grid_exact = pairs_apart(&|q: &[f64; 3]| grid.owner(q));
            // Two thread blocks on the busiest slab (z slabs, as
            // `block_cross_share` takes them): the extra terms over the
            // rank's terms on one thread.
            let busiest = &l.ranks[l.busiest];
            let terms = busiest.attraction_terms();
            let region = slabs.region(l.busiest);
            let estimate = block_cross_share(&l.busiest_points, &l.busiest_rows, &region, 2, run.halo_width, terms);
            let cloud: Vec<([f64; 3], u64)> = l
                .busiest_points
                .iter()
                .copied()
                .zip(l.busiest_rows.iter().copied())
                .collect();
            let blocks = balanced_slabs(&cloud, 2, 2, run.halo_width);
            let mine = |q: &[f64; 3]| slabs.owner(q[0]) == l.busiest;
            // Pairs of the rank's particles in different blocks, once.
            // (Wall particles, work 1, have no attraction entries.)
            let across: u64 = cloud
                .iter()
                .filter(|(p, w)| *w > 1 && blocks.owner(p[2]) == 0)
                .map(|(p, _)| cells.count_within_where(*p, |q| mine(q) && blocks.owner(q[2]) == 1) as u64)
                .sum();
            writeln!(
                out,
                "{m},{},{ranks},{},{},{:.5},{:.5},{slab_exact},{slab_estimate},{grid_exact},{grid_estimate},{:.5},{estimate:.5}",
                scaling.fluid_count(&run.parents),
                total(&exact),
                total(&estimated),
                imbalance(&exact),
                imbalance(&estimated),
                across as f64 / terms.max(1.0),
            )
            .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// Median seconds per call of `f` over batches of calls (the machine is shared).
fn time_calls(mut f: impl FnMut(), calls: usize, batches: usize) -> f64 {
    for _ in 0..3 {
        f();
    }
    let mut per_call: Vec<f64> = (0..batches)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..calls {
                f();
            }
            t.elapsed().as_secs_f64() / calls as f64
        })
        .collect();
    per_call.sort_by(f64::total_cmp);
    per_call[per_call.len() / 2]
}

/// The solver's exchange between two ranks: `Domain::exchange` with known
/// counts (as every halo update after a rebuild), for messages of 1 to 2^21
/// values; the count exchange (`Domain::exchange` without counts) and the
/// end-of-step reduction (`global_max_array` of 9 values).
fn ping() -> Result<(), String> {
    let Some((universe, _)) = mpi::initialize_with_threading(mpi::Threading::Funneled) else {
        return Err("MPI could not be initialised".into());
    };
    let domain = Domain::new(universe.world());
    if domain.size != 2 {
        return Err("ping runs on 2 ranks: mpirun -n 2 dropmpi-scaling ping".into());
    }
    let me = domain.rank as usize;
    let other = 1 - me;
    let mut rows = Vec::new();
    for k in (0..=21).step_by(3) {
        let n = 1usize << k;
        let mut out = vec![Vec::new(); 2];
        out[other] = vec![1.0f64; n];
        let mut expected = vec![0usize; 2];
        expected[other] = n;
        // About 0.2 s per batch at the measured speeds, at least 5 calls.
        let calls = (200_000 / n).clamp(5, 20_000);
        let seconds = time_calls(
            || {
                let arrived = domain.exchange(&out, Some(&expected));
                assert_eq!(arrived.len(), n);
            },
            calls,
            7,
        );
        // Both ranks' view: the slower.
        rows.push(serde_json::json!({"values": n, "bytes": 8 * n, "seconds": domain.global_max(seconds)}));
    }
    let empty = vec![Vec::new(); 2];
    let counts = time_calls(
        || {
            domain.exchange(&empty, None);
        },
        2000,
        7,
    );
    let reduction = time_calls(
        || {
            domain.global_max_array([0.0f64; 9]);
        },
        5000,
        7,
    );
    let (counts, reduction) = (domain.global_max(counts), domain.global_max(reduction));
    if domain.is_root() {
        let doc =
            serde_json::json!({"exchange": rows, "count_exchange_seconds": counts, "reduction_seconds": reduction});
        println!("{}", serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?);
    }
    Ok(())
}
