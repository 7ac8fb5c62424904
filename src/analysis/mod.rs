//! `dropmpi analyse OUT_DIR`: what a run did, read from its snapshots and
//! scene.toml (docs/analysis.md has every definition). The one home of the
//! criteria the tests, `scripts/validate` and `scripts/stability` apply:
//! clusters and fragments, the main drop's events, film thickness, hexagonal
//! order, the contact angle and the run checks.

pub mod budget;
pub mod checks;
pub mod clusters;
pub mod contact_angle;
pub mod events;
pub mod film;
pub mod frame;
mod grid;
pub mod order;
pub mod report;

use crate::particles::Kind;
use crate::scene::schema::Scene;
use crate::scene::wall::WallFootprint;
use frame::Frame;
use nalgebra::SVector;
use report::{ClusterReport, FrameReport, MainReport, ParticleMaps};
use std::path::Path;

pub use report::RunAnalysis;

/// The r.m.s. speed (reduced, about the centre of mass) below which a drop
/// on the wall is at rest and its contact angle is the static one.
pub const REST_SPEED: f64 = 0.01;

#[derive(Clone, Debug)]
pub struct Options {
    /// Per particle cluster and |psi6| in every snapshot's report.
    pub particles: bool,
    pub rest_speed: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            particles: false,
            rest_speed: REST_SPEED,
        }
    }
}

/// What the analysis needs of the scene.
#[derive(Clone, Debug)]
pub struct Context {
    pub mass: f64,
    pub h: f64,
    pub h_long: f64,
    pub link: f64,
    /// Wall top, the range within which fluid feels it, and its footprint.
    pub wall: Option<WallGeometry>,
    pub pole: f64,
}

#[derive(Clone, Copy, Debug)]
pub struct WallGeometry {
    pub top: f64,
    pub range: f64,
    pub footprint: WallFootprint,
}

impl Context {
    pub fn from_scene(scene: &Scene) -> Self {
        let m = &scene.material;
        Self {
            mass: m.mass,
            h: m.h,
            h_long: m.h_long(),
            link: clusters::link_length(m.h),
            wall: scene.wall.as_ref().map(|w| WallGeometry {
                top: w.y,
                range: w.range,
                footprint: WallFootprint::from_scene(w),
            }),
            pole: 1.0 / m.b,
        }
    }

    /// Height above the wall top (above y = 0 without a wall).
    fn height(&self, y: f64) -> f64 {
        y - self.wall.map_or(0.0, |w| w.top)
    }
}

/// Read the scene a run resolved (`OUT_DIR/scene.toml`).
pub fn read_scene(dir: &Path) -> Result<Scene, String> {
    let path = dir.join("scene.toml");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        format!(
            "{}: cannot be read ({e}): not a dropmpi output directory?",
            path.display()
        )
    })?;
    crate::scene::parse(&text, &[]).map_err(|e| e.in_file(&path.display().to_string()).to_string())
}

/// Analyse a run's output directory.
pub fn analyse_dir(dir: &Path, options: &Options) -> Result<RunAnalysis, String> {
    let scene = read_scene(dir)?;
    let paths = frame::snapshot_paths(dir)?;
    match scene.dimension {
        2 => analyse_frames::<2>(dir, &scene, &paths, options),
        3 => analyse_frames::<3>(dir, &scene, &paths, options),
        d => Err(format!(
            "{}: dimension {d} is not 2 or 3",
            dir.join("scene.toml").display()
        )),
    }
}

fn analyse_frames<const D: usize>(
    dir: &Path,
    scene: &Scene,
    paths: &[std::path::PathBuf],
    options: &Options,
) -> Result<RunAnalysis, String> {
    let context = Context::from_scene(scene);
    let mut reports = Vec::with_capacity(paths.len());
    let mut checks = checks::Checks::new(context.pole);
    let mut units = None;
    for path in paths {
        let frame = Frame::<D>::read(path)?;
        units = units.or(frame.units);
        checks.add(&frame, context.wall.map(|w| w.footprint));
        reports.push(analyse_frame(&frame, &context, options));
    }
    let collected = report::Collected {
        units,
        frames: reports,
        checks,
        budget: budget::budget(dir, scene)?,
    };
    Ok(report::summarise(dir, D, &context, options, collected))
}

/// Centre of mass and its velocity of some points (uniform mass).
fn centre<const D: usize>(x: &[SVector<f64, D>], idx: &[usize]) -> SVector<f64, D> {
    idx.iter().map(|&i| x[i]).sum::<SVector<f64, D>>() / idx.len().max(1) as f64
}

/// One snapshot: clusters, the main drop's shape, order and contact angle.
pub fn analyse_frame<const D: usize>(frame: &Frame<D>, context: &Context, options: &Options) -> FrameReport {
    let fluid: Vec<usize> = (0..frame.kind.len())
        .filter(|&i| frame.kind[i] == Kind::Fluid.code())
        .collect();
    let n_excluded = frame.kind.iter().filter(|&&k| k == Kind::Excluded.code()).count();
    let x: Vec<SVector<f64, D>> = fluid.iter().map(|&i| frame.position[i]).collect();
    let v: Vec<SVector<f64, D>> = fluid.iter().map(|&i| frame.velocity[i]).collect();
    let rho: Vec<f64> = fluid.iter().map(|&i| frame.density[i]).collect();
    let clustering = clusters::clusters(&x, context.link);
    let total = (fluid.len() + n_excluded).max(1) as f64;
    let kept: Vec<&Vec<usize>> = clustering
        .members
        .iter()
        .filter(|m| m.len() >= clusters::FRAGMENT_MIN)
        .collect();
    let lone = fluid.len() - kept.iter().map(|m| m.len()).sum::<usize>();
    let cluster_reports: Vec<ClusterReport> = kept
        .iter()
        .map(|m| {
            let pts: Vec<SVector<f64, D>> = m.iter().map(|&i| x[i]).collect();
            let lo = pts
                .iter()
                .fold(SVector::<f64, D>::repeat(f64::INFINITY), |a, p| a.inf(p));
            let hi = pts
                .iter()
                .fold(SVector::<f64, D>::repeat(f64::NEG_INFINITY), |a, p| a.sup(p));
            ClusterReport {
                particles: m.len(),
                mass_fraction: m.len() as f64 / total,
                extent: (hi - lo).iter().copied().collect(),
                bottom: context.height(lo[1]),
                com: centre(&x, m).iter().copied().collect(),
                com_velocity: centre(&v, m).iter().copied().collect(),
            }
        })
        .collect();
    let mut psi_all = vec![f64::NAN; fluid.len()];
    let main = kept.first().map(|m| {
        let pts: Vec<SVector<f64, D>> = m.iter().map(|&i| x[i]).collect();
        let com = centre(&x, m);
        let com_v = centre(&v, m);
        let rms = (m.iter().map(|&i| (v[i] - com_v).norm_squared()).sum::<f64>() / m.len() as f64).sqrt();
        let bottom = context.height(pts.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min));
        let top = context.height(pts.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max));
        let touching = context.wall.is_some_and(|w| bottom < w.range);
        let contact_width = match context.wall {
            Some(w) if touching => film::lateral_extent(pts.iter().filter(|p| p[1] - w.top < w.range)),
            _ => 0.0,
        };
        let film = if touching {
            let volume: Vec<f64> = m.iter().map(|&i| context.mass / rho[i]).collect();
            film::thinnest_film(&pts, &volume, 0.5 * context.h, &com).map(|t| t / context.h_long)
        } else {
            None
        };
        let psi6_median = (D == 2).then(|| {
            let psi = psi6_of(&pts, &m.iter().map(|&i| rho[i]).collect::<Vec<_>>(), context);
            for (k, &i) in m.iter().enumerate() {
                psi_all[i] = psi[k];
            }
            order::bulk_median(&psi, &order::bulk(&pts, context.h))
        });
        let angle = if touching {
            contact_angle::contact_angle(&pts).map(|f| f.angle_deg)
        } else {
            None
        };
        let side_angles = if touching {
            contact_angle::side_angles(&pts)
        } else {
            None
        };
        MainReport {
            mass_fraction: m.len() as f64 / total,
            spread: film::lateral_extent(&pts),
            contact_width,
            bottom,
            top,
            com: com.iter().copied().collect(),
            com_velocity: com_v.iter().copied().collect(),
            rms_speed: rms,
            touching,
            thinnest_film_over_h: film,
            psi6_median: psi6_median.flatten(),
            contact_angle_deg: angle,
            side_angles_deg: side_angles,
        }
    });
    let particles = options.particles.then(|| {
        if D == 2 {
            for m in kept.iter().skip(1) {
                let pts: Vec<SVector<f64, D>> = m.iter().map(|&i| x[i]).collect();
                let psi = psi6_of(&pts, &m.iter().map(|&i| rho[i]).collect::<Vec<_>>(), context);
                for (k, &i) in m.iter().enumerate() {
                    psi_all[i] = psi[k];
                }
            }
        }
        let mut cluster = vec![-1i64; frame.kind.len()];
        let mut psi6 = vec![None; frame.kind.len()];
        for (k, &i) in fluid.iter().enumerate() {
            let c = clustering.label[k];
            if clustering.members[c].len() >= clusters::FRAGMENT_MIN {
                cluster[i] = c as i64;
            }
            psi6[i] = psi_all[k].is_finite().then_some(psi_all[k]);
        }
        ParticleMaps { cluster, psi6 }
    });
    FrameReport {
        step: frame.step,
        time: frame.time,
        time_ms: frame.units.map(|u| frame.time * u.time_s * 1e3),
        n_fluid: fluid.len(),
        n_excluded,
        fragments: kept.len().saturating_sub(1),
        lone,
        main,
        clusters: cluster_reports,
        particles,
    }
}

/// |psi6| of a 2D cluster (`order.rs`); an empty vector in 3D.
fn psi6_of<const D: usize>(pts: &[SVector<f64, D>], rho: &[f64], context: &Context) -> Vec<f64> {
    if D != 2 {
        return Vec::new();
    }
    let flat: Vec<SVector<f64, 2>> = pts.iter().map(|p| SVector::<f64, 2>::new(p[0], p[1])).collect();
    // A lone surface particle's density is low and its shell wide: at most h.
    let shell: Vec<f64> = rho
        .iter()
        .map(|&r| order::first_shell_radius(r.max(1e-12), context.mass).min(context.h))
        .collect();
    let max_shell = shell.iter().copied().fold(0.0, f64::max).max(1e-9);
    order::psi6(&flat, &shell, max_shell)
}
