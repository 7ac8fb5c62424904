//! Relaxation: each drop alone in vacuum, isothermal and damped, from its
//! lattice scaled to the liquid's density. Drops of the same lattice relax
//! once per run; with `relax.cache_dir` a relaxed drop is also stored, keyed
//! by everything that enters the relaxation, and read back bit for bit by
//! later runs (parameter scans, the test suite).

use super::part::{block_of, Part};
use crate::domain::slabs::id_block_owner;
use crate::domain::Domain;
use crate::io::checksum;
use crate::io::provenance::{COMMIT, VERSION};
use crate::particles::{Kind, Particles};
use crate::physics::thermostat::Thermostat;
use crate::physics::Physics;
use crate::run::health::shared_failure;
use crate::run::simulation::{Layout, Limits, Simulation, TimeControl};
use crate::scene::schema::{Drop, Relax, Scene};
use crate::scene::SceneError;
use nalgebra::SVector;
use std::path::{Path, PathBuf};

/// A relaxed drop: this rank's id block of its positions (centred on the
/// whole drop's centroid) and densities, in id order.
#[derive(Clone, Debug)]
pub struct RelaxedDrop<const D: usize> {
    pub position: Part<D>,
    pub density: Vec<f64>,
}

impl<const D: usize> RelaxedDrop<D> {
    /// Mean density within half the drop's largest centroid distance
    /// (collective: summed in id order through the ranks).
    pub fn centre_density(&self, domain: &Domain) -> f64 {
        let points = &self.position.points;
        let reach = domain.global_max(points.iter().map(|x| x.norm()).fold(0.0, f64::max));
        let inner = domain.in_rank_order(vec![0.0, 0.0], |sum| {
            for (x, rho) in points.iter().zip(&self.density) {
                if x.norm() < 0.5 * reach {
                    sum[0] += rho;
                    sum[1] += 1.0;
                }
            }
        });
        inner[0] / inner[1].max(1.0)
    }

    /// The largest density of the whole drop (collective).
    pub fn largest_density(&self, domain: &Domain) -> f64 {
        domain.global_max(self.density.iter().copied().fold(f64::MIN, f64::max))
    }
}

/// Scale lattice points about their centroid so that a lattice of spacing
/// `spacing` (density m / spacing^D) has the liquid's density instead.
/// Each rank scales its part (collective: the centroid).
pub fn scaled_to_density<const D: usize>(
    points: &Part<D>,
    mass: f64,
    spacing: f64,
    rho_liquid: f64,
    domain: &Domain,
) -> Part<D> {
    let factor = (mass / spacing.powi(D as i32) / rho_liquid).powf(1.0 / D as f64);
    let c = points.centroid(domain);
    points.map(|x| c + (x - c) * factor)
}

/// Relax one drop alone in vacuum (isothermal, damped). It starts from its
/// lattice scaled to the liquid's density: a lattice at the paper's spacing
/// 0.8 (density 1.56) is far below the liquid's (1.775 at T 0.4), and damped
/// steps contract only its surface in any affordable number: a D 112 disk
/// kept density 1.57 at its centre after 2,828 steps and imploded once placed.
/// Runs over all ranks of `domain` (each its slab of the drop) and returns,
/// on every rank, the whole relaxed drop.
pub fn relax_drop<const D: usize>(
    scene: &Scene,
    physics: &Physics<D>,
    points: &Part<D>,
    relax: &Relax,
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
    // Each rank hands in its id block (a disjoint part).
    let mut p = Particles::<D>::default();
    for (k, x) in points.points.iter().enumerate() {
        p.push(
            (points.first + k) as u64,
            Kind::Fluid,
            0,
            scene.material.mass,
            *x,
            SVector::zeros(),
            0.0,
        );
    }
    let limits = Limits {
        bounds: points.bounds(domain).for_relaxation(physics.cutoffs().max()),
        exclude_escaped: false,
        wall: None,
        density_limit: scene.run.density_limit,
    };
    let layout = Layout {
        rebalance_every: 0,
        ..Layout::from_scene(scene)
    };
    let mut sim = Simulation::new(vacuum, p, domain, limits, TimeControl::fixed(relax.dt), layout);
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
    // Back to id blocks: (id, x, rho) to the rank of each id's block.
    let p = &sim.particles;
    let ranks = domain.size as usize;
    let mut out = vec![Vec::new(); ranks];
    let mut local = Vec::new();
    for i in 0..p.n_owned {
        let owner = id_block_owner(points.n as u64, ranks, p.id[i]);
        let rec = if owner == domain.rank as usize {
            &mut local
        } else {
            &mut out[owner]
        };
        rec.push(f64::from_bits(p.id[i]));
        rec.extend_from_slice(p.position[i].as_slice());
        rec.push(p.density[i]);
    }
    let mut all = domain.exchange(&out, None);
    all.extend_from_slice(&local);
    let mut records: Vec<&[f64]> = all.chunks_exact(D + 2).collect();
    records.sort_unstable_by_key(|r| r[0].to_bits());
    debug_assert!(records
        .iter()
        .enumerate()
        .all(|(k, r)| r[0].to_bits() == (points.first + k) as u64));
    let relaxed = Part {
        first: points.first,
        n: points.n,
        points: records
            .iter()
            .map(|r| SVector::<f64, D>::from_column_slice(&r[1..=D]))
            .collect(),
    };
    let c = relaxed.centroid(domain);
    Ok(RelaxedDrop {
        position: relaxed.map(|x| x - c),
        density: records.iter().map(|r| r[D + 1]).collect(),
    })
}

/// Everything that enters the relaxation of `drop`, as text: the code's
/// version and commit, the dimension, the material, the lattice, the
/// relaxation's own keys, the density stop, the layout and the fluid
/// effects, shifting included (the wall, gravity, conduction and thermostat
/// are off while a drop relaxes). The layout changes no result, but costs
/// nothing to key.
pub fn relaxation_key(scene: &Scene, drop: &Drop, relax: &Relax, rho_liquid: f64) -> String {
    let table = match toml::Value::try_from(scene) {
        Ok(toml::Value::Table(t)) => t,
        _ => toml::Table::new(),
    };
    let mut key = toml::Table::new();
    key.insert("version".into(), VERSION.into());
    key.insert("commit".into(), COMMIT.into());
    key.insert("dimension".into(), (scene.dimension as i64).into());
    key.insert(
        "rho_liquid_bits".into(),
        format!("{:016x}", rho_liquid.to_bits()).into(),
    );
    key.insert("density_limit".into(), scene.run.density_limit.into());
    for section in [
        "material",
        "attraction",
        "viscosity",
        "artificial_viscosity",
        "anti_clumping",
        "pair_noise",
        "shifting",
    ] {
        if let Some(v) = table.get(section) {
            key.insert(section.into(), v.clone());
        }
    }
    if let Some(toml::Value::Table(v)) = table.get("decomposition") {
        // Not the thread count, the exchange mode or the slabs per column: a
        // relaxed drop made with any of them has the same bits
        // (docs/parallel.md), so it serves them all.
        let mut layout = v.clone();
        for key in ["threads", "exchange", "slabs_per_column", "second_axis"] {
            layout.remove(key);
        }
        key.insert("decomposition".into(), layout.into());
    }
    let mut lattice = toml::Table::new();
    lattice.insert("shape".into(), format!("{:?}", drop.shape).into());
    lattice.insert("n".into(), format!("{:?}", drop.n).into());
    lattice.insert("diameter".into(), format!("{:?}", drop.diameter).into());
    lattice.insert("spacing".into(), drop.spacing.into());
    key.insert("lattice".into(), lattice.into());
    let mut own = toml::Table::new();
    own.insert("steps".into(), (relax.steps as i64).into());
    own.insert("dt".into(), relax.dt.into());
    own.insert("damping".into(), relax.damping.into());
    key.insert("relax".into(), own.into());
    toml::to_string(&key).unwrap_or_default()
}

const CACHE_FORMAT: &str = "dropmpi relaxed drop 1";

/// The cache file of a key: its checksum in the name, the key inside.
pub fn cache_file(dir: &Path, key: &str) -> PathBuf {
    let words: Vec<u64> = key.bytes().map(u64::from).collect();
    dir.join(format!("relaxed-{:016x}.txt", checksum::partial(&words, 0)))
}

/// This rank's block of a relaxed drop read from the cache, if the file
/// exists and holds this key and `n` particles of dimension D; None
/// otherwise (then relax). Every rank reads the same file, line by line,
/// and keeps its block; the verdict is made the same on every rank.
pub fn read_cached<const D: usize>(file: &Path, key: &str, n: usize, domain: &Domain) -> Option<RelaxedDrop<D>> {
    let local = read_cached_block::<D>(file, key, n, &block_of(domain, n));
    // Every rank read the same file; one that could not (a race with a
    // writer, a read error) makes every rank relax.
    if domain.any(local.is_none()) {
        return None;
    }
    local
}

fn read_cached_block<const D: usize>(
    file: &Path,
    key: &str,
    n: usize,
    block: &std::ops::Range<usize>,
) -> Option<RelaxedDrop<D>> {
    use std::io::BufRead;
    let mut lines = std::io::BufReader::new(std::fs::File::open(file).ok()?).lines();
    let format = lines.next()?.ok()?;
    if format != CACHE_FORMAT {
        return None;
    }
    // The key's lines up to the separator.
    let mut stored_key = Vec::new();
    loop {
        let line = lines.next()?.ok()?;
        if line == "---" {
            break;
        }
        stored_key.push(line);
    }
    if stored_key.join("\n") != key.trim_end() {
        return None;
    }
    let mut drop = RelaxedDrop {
        position: Part {
            first: block.start,
            n,
            points: Vec::with_capacity(block.len()),
        },
        density: Vec::with_capacity(block.len()),
    };
    let mut count = 0;
    for line in lines {
        let line = line.ok()?;
        if block.contains(&count) {
            let bits: Vec<f64> = line
                .split(' ')
                .map(|w| u64::from_str_radix(w, 16).map(f64::from_bits))
                .collect::<Result<_, _>>()
                .ok()?;
            if bits.len() != D + 1 {
                return None;
            }
            drop.position.points.push(SVector::from_column_slice(&bits[..D]));
            drop.density.push(bits[D]);
        }
        count += 1;
    }
    (count == n).then_some(drop)
}

/// Store a relaxed drop (every value as its exact bits): each rank appends
/// its block to a temporary file in rank order, and the last renames it, so
/// a reader never sees half a file and no rank holds the whole drop.
/// Collective; every rank gets the same outcome.
pub fn write_cached<const D: usize>(
    file: &Path,
    key: &str,
    drop: &RelaxedDrop<D>,
    domain: &Domain,
) -> Result<(), String> {
    use std::io::Write;
    // The carry: still fine (1 or 0), and rank 0's process id, which names
    // the temporary file for all.
    let last = domain.size - 1;
    let outcome = domain.in_rank_order(vec![1.0, std::process::id() as f64], |carry| {
        let tmp = file.with_extension(format!("tmp{}", carry[1] as u64));
        let write = || -> std::io::Result<()> {
            let mut out = if domain.rank == 0 {
                if let Some(dir) = file.parent() {
                    std::fs::create_dir_all(dir)?;
                }
                let mut f = std::fs::File::create(&tmp)?;
                write!(f, "{CACHE_FORMAT}\n{}\n---\n", key.trim_end())?;
                f
            } else {
                std::fs::OpenOptions::new().append(true).open(&tmp)?
            };
            let mut text = String::new();
            for (x, rho) in drop.position.points.iter().zip(&drop.density) {
                let words: Vec<String> = x
                    .iter()
                    .chain(std::iter::once(rho))
                    .map(|v| format!("{:016x}", v.to_bits()))
                    .collect();
                text.push_str(&words.join(" "));
                text.push('\n');
            }
            out.write_all(text.as_bytes())?;
            if domain.rank == last {
                std::fs::rename(&tmp, file)?;
            }
            Ok(())
        };
        if carry[0] == 1.0 {
            if let Err(e) = write() {
                log::warn!("rank {}: {}: {e}", domain.rank, tmp.display());
                carry[0] = 0.0;
                let _ = std::fs::remove_file(&tmp);
            }
        }
    });
    if outcome[0] == 1.0 {
        Ok(())
    } else {
        Err(format!(
            "{}: not written (see the warning of the rank that failed)",
            file.display()
        ))
    }
}
