//! Relaxation: each drop alone in vacuum, isothermal and damped, from its
//! lattice scaled to the liquid's density. Drops of the same lattice relax
//! once per run; with `relax.cache_dir` a relaxed drop is also stored, keyed
//! by everything that enters the relaxation, and read back bit for bit by
//! later runs (parameter scans, the test suite).

use crate::domain::slabs::id_block;
use crate::domain::Domain;
use crate::io::checksum;
use crate::io::provenance::{COMMIT, VERSION};
use crate::particles::{Kind, Particles};
use crate::physics::thermostat::Thermostat;
use crate::physics::Physics;
use crate::run::health::shared_failure;
use crate::run::simulation::{Layout, Limits, Simulation, TimeControl};
use crate::scene::init::centroid;
use crate::scene::schema::{Drop, Relax, Scene};
use crate::scene::SceneError;
use crate::setup::bounds::Bounds;
use nalgebra::SVector;
use std::path::{Path, PathBuf};

/// A relaxed drop: positions (centred on the centroid) and densities, in id order.
#[derive(Clone, Debug)]
pub struct RelaxedDrop<const D: usize> {
    pub position: Vec<SVector<f64, D>>,
    pub density: Vec<f64>,
}

impl<const D: usize> RelaxedDrop<D> {
    /// Mean density within half the drop's largest centroid distance.
    pub fn centre_density(&self) -> f64 {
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

/// Scale lattice points about their centroid so that a lattice of spacing
/// `spacing` (density m / spacing^D) has the liquid's density instead.
pub fn scaled_to_density<const D: usize>(
    points: &[SVector<f64, D>],
    mass: f64,
    spacing: f64,
    rho_liquid: f64,
) -> Vec<SVector<f64, D>> {
    let factor = (mass / spacing.powi(D as i32) / rho_liquid).powf(1.0 / D as f64);
    let c = centroid(points);
    points.iter().map(|x| c + (x - c) * factor).collect()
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
    points: Vec<SVector<f64, D>>,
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
    // Every rank has the lattice; each passes its id block (a disjoint part).
    let block = id_block(points.len() as u64, domain.size as usize, domain.rank as usize);
    let mut p = Particles::<D>::default();
    for k in block {
        let x = points[k as usize];
        p.push(k, Kind::Fluid, 0, scene.material.mass, x, SVector::zeros(), 0.0);
    }
    let limits = Limits {
        bounds: Bounds::around(&points).for_relaxation(physics.cutoffs().max()),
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
        // Not the thread count or the exchange mode: a relaxed drop made
        // with any of them has the same bits (docs/parallel.md), so it
        // serves them all.
        let mut layout = v.clone();
        layout.remove("threads");
        layout.remove("exchange");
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

/// A relaxed drop read from the cache, if the file exists and holds this
/// key and `n` particles of dimension D; None otherwise (then relax).
pub fn read_cached<const D: usize>(file: &Path, key: &str, n: usize) -> Option<RelaxedDrop<D>> {
    let text = std::fs::read_to_string(file).ok()?;
    let (head, body) = text.split_once("\n---\n")?;
    let (format, stored_key) = head.split_once('\n')?;
    if format != CACHE_FORMAT || stored_key != key.trim_end() {
        return None;
    }
    let mut drop = RelaxedDrop {
        position: Vec::with_capacity(n),
        density: Vec::with_capacity(n),
    };
    for line in body.lines() {
        let bits: Vec<f64> = line
            .split(' ')
            .map(|w| u64::from_str_radix(w, 16).map(f64::from_bits))
            .collect::<Result<_, _>>()
            .ok()?;
        if bits.len() != D + 1 {
            return None;
        }
        drop.position.push(SVector::from_column_slice(&bits[..D]));
        drop.density.push(bits[D]);
    }
    (drop.position.len() == n).then_some(drop)
}

/// Store a relaxed drop (every value as its exact bits), written to a
/// temporary name and renamed, so a reader never sees half a file.
pub fn write_cached<const D: usize>(file: &Path, key: &str, drop: &RelaxedDrop<D>) -> std::io::Result<()> {
    let mut text = format!("{CACHE_FORMAT}\n{}\n---\n", key.trim_end());
    for (x, rho) in drop.position.iter().zip(&drop.density) {
        let words: Vec<String> = x
            .iter()
            .chain(std::iter::once(rho))
            .map(|v| format!("{:016x}", v.to_bits()))
            .collect();
        text.push_str(&words.join(" "));
        text.push('\n');
    }
    if let Some(dir) = file.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = file.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, file)
}
