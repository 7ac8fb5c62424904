//! The analysis as JSON (docs/analysis.md's shape) and as text.

use super::budget::Budget;
use super::checks::Checks;
use super::events::{self, Event, Sample};
use super::frame::UnitScales;
use super::{clusters, Context, Options};
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

#[derive(Clone, Debug, Serialize)]
pub struct ClusterReport {
    pub particles: usize,
    pub mass_fraction: f64,
    /// max - min along each axis.
    pub extent: Vec<f64>,
    /// Lowest particle's height above the wall top.
    pub bottom: f64,
    pub com: Vec<f64>,
    pub com_velocity: Vec<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct MainReport {
    pub mass_fraction: f64,
    pub spread: f64,
    pub contact_width: f64,
    pub bottom: f64,
    pub top: f64,
    pub com: Vec<f64>,
    pub com_velocity: Vec<f64>,
    /// About the centre of mass.
    pub rms_speed: f64,
    pub touching: bool,
    #[serde(rename = "thinnest_film_over_H")]
    pub thinnest_film_over_h: Option<f64>,
    pub psi6_median: Option<f64>,
    pub contact_angle_deg: Option<f64>,
    /// 2D: the angles at the left and right contact-line ends, each from its
    /// own half of the surface (the receding and advancing angles on a wall
    /// inclined towards +x).
    pub side_angles_deg: Option<[f64; 2]>,
}

#[derive(Clone, Debug, Serialize)]
pub struct ParticleMaps {
    /// Index into the snapshot's clusters; -1 for wall, excluded and lone particles.
    pub cluster: Vec<i64>,
    pub psi6: Vec<Option<f64>>,
}

#[derive(Clone, Debug, Serialize)]
pub struct FrameReport {
    pub step: u64,
    pub time: f64,
    pub time_ms: Option<f64>,
    pub n_fluid: usize,
    pub n_excluded: usize,
    pub fragments: usize,
    pub lone: usize,
    pub main: Option<MainReport>,
    pub clusters: Vec<ClusterReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particles: Option<ParticleMaps>,
}

#[derive(Clone, Debug, Serialize)]
pub struct WallReport {
    pub top: f64,
    pub bottom_row: f64,
    pub interaction_range: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct UnitsReport {
    pub length_m: f64,
    pub time_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct RunReport {
    pub dir: String,
    pub dimension: usize,
    pub snapshots: usize,
    /// Median reduced time between snapshots: the precision of event times.
    pub snapshot_interval: Option<f64>,
    pub units: Option<UnitsReport>,
    pub h: f64,
    #[serde(rename = "H")]
    pub h_long: f64,
    pub link_length: f64,
    pub fragment_min: usize,
    pub wall: Option<WallReport>,
    pub fluid_mass: f64,
    pub first_contact_time: Option<f64>,
    pub first_contact_ms: Option<f64>,
    pub end_time: f64,
    pub end_ms: Option<f64>,
}

/// The main drop's events: reduced times after first contact, reduced
/// lengths, and their ms / mm twins when the run has units.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MainDrop {
    pub max_spread: Option<f64>,
    pub max_spread_mm: Option<f64>,
    pub max_spread_time: Option<f64>,
    pub max_spread_ms: Option<f64>,
    pub lift_off_time: Option<f64>,
    pub lift_off_ms: Option<f64>,
    pub apex_time: Option<f64>,
    pub apex_ms: Option<f64>,
    pub apex_height: Option<f64>,
    pub apex_mm: Option<f64>,
    pub apex_com_time: Option<f64>,
    pub apex_com_ms: Option<f64>,
    pub apex_com_height: Option<f64>,
    pub apex_com_mm: Option<f64>,
    pub second_contact_time: Option<f64>,
    pub second_contact_ms: Option<f64>,
    pub second_max_spread: Option<f64>,
    pub second_max_spread_mm: Option<f64>,
    pub second_max_spread_time: Option<f64>,
    pub second_max_spread_ms: Option<f64>,
    /// The main drop's mass fraction at lift-off and at the apex: whether
    /// the whole drop or a piece of it left the wall.
    pub lift_off_mass_fraction: Option<f64>,
    pub apex_mass_fraction: Option<f64>,
    pub mass_fraction_last: Option<f64>,
    #[serde(rename = "thinnest_film_over_H")]
    pub thinnest_film_over_h: Option<f64>,
    pub thinnest_film_time: Option<f64>,
    pub thinnest_film_ms: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Fragments {
    /// Fragments in the last snapshot.
    pub count: usize,
    pub max_count: usize,
    /// The largest mass fraction outside the main drop at any snapshot.
    pub max_mass_fraction: f64,
    pub largest_fragment_fraction: f64,
    /// When the main drop first holds less than 99 % of the fluid.
    pub first_time: Option<f64>,
    pub first_ms: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Order {
    pub psi6_median_first: Option<f64>,
    pub psi6_median_last: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct RunAnalysis {
    pub run: RunReport,
    pub main_drop: MainDrop,
    pub fragments: Fragments,
    pub order: Order,
    pub contact_angle_deg: Option<f64>,
    pub checks: Checks,
    /// From diagnostics.csv; `null` without it.
    pub budget: Option<Budget>,
    pub snapshots: Vec<FrameReport>,
}

/// The main drop holding less than this fraction of the fluid has lost a fragment.
const WHOLE: f64 = 0.99;

/// What the snapshots and diagnostics.csv of a run gave, before the summary.
pub(super) struct Collected {
    pub units: Option<UnitScales>,
    pub frames: Vec<FrameReport>,
    pub checks: Checks,
    pub budget: Option<Budget>,
}

pub(super) fn summarise(
    dir: &Path,
    dimension: usize,
    context: &Context,
    options: &Options,
    collected: Collected,
) -> RunAnalysis {
    let Collected {
        units,
        frames,
        checks,
        budget,
    } = collected;
    let ms = |t: f64| units.map(|u| t * u.time_s * 1e3);
    let mm = |l: f64| units.map(|u| l * u.length_m * 1e3);
    let samples: Vec<Sample> = frames
        .iter()
        .filter_map(|f| {
            f.main.as_ref().map(|m| Sample {
                time: f.time,
                bottom: m.bottom,
                spread: m.spread,
                com_height: context.height(m.com[1]),
            })
        })
        .collect();
    let ev = match context.wall {
        Some(w) => events::events(&samples, w.range),
        None => events::Events::default(),
    };
    let t0 = ev.first_contact;
    let after = |t: Option<f64>| t.zip(t0).map(|(t, t0)| t - t0);
    let after_ms = |t: Option<f64>| after(t).and_then(ms);
    let value = |e: Option<Event>| e.map(|e| e.value);
    let when = |e: Option<Event>| e.map(|e| e.time);
    let thinnest = frames
        .iter()
        .filter_map(|f| f.main.as_ref()?.thinnest_film_over_h.map(|t| (t, f.time)))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let fraction_at = |t: Option<f64>| {
        let t = t?;
        frames
            .iter()
            .find(|f| f.time >= t)?
            .main
            .as_ref()
            .map(|m| m.mass_fraction)
    };
    let main_drop = MainDrop {
        max_spread: value(ev.max_spread),
        max_spread_mm: value(ev.max_spread).and_then(mm),
        max_spread_time: after(when(ev.max_spread)),
        max_spread_ms: after_ms(when(ev.max_spread)),
        lift_off_time: after(ev.lift_off),
        lift_off_ms: after_ms(ev.lift_off),
        apex_time: after(when(ev.apex)),
        apex_ms: after_ms(when(ev.apex)),
        apex_height: value(ev.apex),
        apex_mm: value(ev.apex).and_then(mm),
        apex_com_time: after(when(ev.apex_com)),
        apex_com_ms: after_ms(when(ev.apex_com)),
        apex_com_height: value(ev.apex_com),
        apex_com_mm: value(ev.apex_com).and_then(mm),
        second_contact_time: after(ev.second_contact),
        second_contact_ms: after_ms(ev.second_contact),
        second_max_spread: value(ev.second_max_spread),
        second_max_spread_mm: value(ev.second_max_spread).and_then(mm),
        second_max_spread_time: after(when(ev.second_max_spread)),
        second_max_spread_ms: after_ms(when(ev.second_max_spread)),
        lift_off_mass_fraction: fraction_at(ev.lift_off),
        apex_mass_fraction: fraction_at(when(ev.apex)),
        mass_fraction_last: frames.last().and_then(|f| f.main.as_ref()).map(|m| m.mass_fraction),
        thinnest_film_over_h: thinnest.map(|t| t.0),
        thinnest_film_time: after(thinnest.map(|t| t.1)),
        thinnest_film_ms: after_ms(thinnest.map(|t| t.1)),
    };
    let fragments = fragments_of(&frames, context, t0, units);
    let psi = |f: Option<&FrameReport>| f.and_then(|f| f.main.as_ref()?.psi6_median);
    let order = Order {
        psi6_median_first: psi(frames.first()),
        psi6_median_last: psi(frames.last()),
    };
    let contact_angle_deg = frames
        .last()
        .and_then(|f| f.main.as_ref())
        .filter(|m| m.touching && m.rms_speed < options.rest_speed)
        .and_then(|m| m.contact_angle_deg);
    let run = run_report(dir, dimension, context, &frames, t0, units);
    RunAnalysis {
        run,
        main_drop,
        fragments,
        order,
        contact_angle_deg,
        checks,
        budget,
        snapshots: frames,
    }
}

/// The fragments over the run: count, most at once, the mass outside the
/// main drop, and when the main drop first held less than `WHOLE` of the
/// fluid (after first contact when there is a wall).
fn fragments_of(frames: &[FrameReport], context: &Context, t0: Option<f64>, units: Option<UnitScales>) -> Fragments {
    let ms = |t: f64| units.map(|u| t * u.time_s * 1e3);
    let after = |t: Option<f64>| t.zip(t0).map(|(t, t0)| t - t0);
    let outside = |f: &FrameReport| 1.0 - f.main.as_ref().map_or(0.0, |m| m.mass_fraction);
    // Before first contact (with a wall) a drop cannot have lost a fragment to it.
    let counted = |f: &&FrameReport| context.wall.is_none() || t0.is_some_and(|t0| f.time >= t0);
    let first_loss = frames
        .iter()
        .filter(counted)
        .find(|f| outside(f) > 1.0 - WHOLE)
        .map(|f| f.time);
    Fragments {
        count: frames.last().map_or(0, |f| f.fragments),
        max_count: frames.iter().map(|f| f.fragments).max().unwrap_or(0),
        max_mass_fraction: frames.iter().map(outside).fold(0.0, f64::max),
        largest_fragment_fraction: frames
            .iter()
            .flat_map(|f| f.clusters.iter().skip(1).map(|c| c.mass_fraction))
            .fold(0.0, f64::max),
        first_time: if context.wall.is_some() {
            after(first_loss)
        } else {
            first_loss
        },
        first_ms: if context.wall.is_some() {
            after(first_loss).and_then(ms)
        } else {
            first_loss.and_then(ms)
        },
    }
}

/// What the analysis read: the directory, snapshots, units, lengths, wall
/// and the run's first contact and end.
fn run_report(
    dir: &Path,
    dimension: usize,
    context: &Context,
    frames: &[FrameReport],
    t0: Option<f64>,
    units: Option<UnitScales>,
) -> RunReport {
    let ms = |t: f64| units.map(|u| t * u.time_s * 1e3);
    let mut gaps: Vec<f64> = frames.windows(2).map(|w| w[1].time - w[0].time).collect();
    gaps.sort_unstable_by(f64::total_cmp);
    let end_time = frames.last().map_or(0.0, |f| f.time);
    RunReport {
        dir: dir.display().to_string(),
        dimension,
        snapshots: frames.len(),
        snapshot_interval: gaps.get(gaps.len() / 2).copied(),
        units: units.map(|u| UnitsReport {
            length_m: u.length_m,
            time_s: u.time_s,
        }),
        h: context.h,
        h_long: context.h_long,
        link_length: context.link,
        fragment_min: clusters::FRAGMENT_MIN,
        wall: context.wall.map(|w| WallReport {
            top: w.top,
            bottom_row: w.footprint.bottom,
            interaction_range: w.range,
        }),
        fluid_mass: frames
            .first()
            .map_or(0.0, |f| (f.n_fluid + f.n_excluded) as f64 * context.mass),
        first_contact_time: t0,
        first_contact_ms: t0.and_then(ms),
        end_time,
        end_ms: ms(end_time),
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

impl RunAnalysis {
    /// The analysis as a text report: a line per snapshot, then the events.
    pub fn text(&self) -> String {
        let r = &self.run;
        let units = r.units.is_some();
        let (t_unit, l_unit) = if units { ("ms", "mm") } else { ("t", "L") };
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{}: {}D, {} snapshots; clusters linked within {} (h/2), fragments of at least {} particles",
            r.dir, r.dimension, r.snapshots, r.link_length, r.fragment_min
        );
        let _ = writeln!(
            s,
            "{:>9} {:>9} {:>6} {:>5} {:>5} {:>6} {:>8} {:>8} {:>8} {:>7} {:>6} {:>6}",
            "step", "time", "fluid", "frag", "lone", "main%", "spread", "contact", "bottom", "film/H", "psi6", "angle"
        );
        for f in &self.snapshots {
            let m = f.main.as_ref();
            let _ = writeln!(
                s,
                "{:>9} {:>9.2} {:>6} {:>5} {:>5} {:>6} {:>8} {:>8} {:>8} {:>7} {:>6} {:>6}",
                f.step,
                f.time_ms.unwrap_or(f.time),
                f.n_fluid,
                f.fragments,
                f.lone,
                opt(m.map(|m| 100.0 * m.mass_fraction), 1),
                opt(m.map(|m| m.spread), 2),
                opt(m.map(|m| m.contact_width), 2),
                opt(m.map(|m| m.bottom), 2),
                opt(m.and_then(|m| m.thinnest_film_over_h), 2),
                opt(m.and_then(|m| m.psi6_median), 3),
                opt(m.and_then(|m| m.contact_angle_deg), 1),
            );
        }
        let _ = writeln!(
            s,
            "(time in {}; lengths reduced)",
            if units { "ms" } else { "reduced units" }
        );
        let d = &self.main_drop;
        let pick = |reduced: Option<f64>, scaled: Option<f64>| if units { scaled } else { reduced };
        let event = |name: &str, t: (Option<f64>, Option<f64>), l: Option<(Option<f64>, Option<f64>)>| {
            let time = pick(t.0, t.1);
            match time {
                None => format!("{name}: not within the run\n"),
                Some(t) => match l.and_then(|l| pick(l.0, l.1)) {
                    Some(l) => format!("{name}: {t:.2} {t_unit} after first contact, {l:.2} {l_unit}\n"),
                    None => format!("{name}: {t:.2} {t_unit} after first contact\n"),
                },
            }
        };
        if r.wall.is_some() {
            let _ = writeln!(
                s,
                "first contact: {}",
                pick(r.first_contact_time, r.first_contact_ms).map_or("none".into(), |t| format!("{t:.2} {t_unit}"))
            );
            s += &event(
                "first maximum spread",
                (d.max_spread_time, d.max_spread_ms),
                Some((d.max_spread, d.max_spread_mm)),
            );
            s += &event("lift-off", (d.lift_off_time, d.lift_off_ms), None);
            if let Some(f) = d.lift_off_mass_fraction {
                let _ = writeln!(s, "  (the main drop then holds {:.1} % of the fluid)", 100.0 * f);
            }
            s += &event(
                "apex (bottom above the wall)",
                (d.apex_time, d.apex_ms),
                Some((d.apex_height, d.apex_mm)),
            );
            s += &event(
                "apex of the centre of mass",
                (d.apex_com_time, d.apex_com_ms),
                Some((d.apex_com_height, d.apex_com_mm)),
            );
            s += &event("second contact", (d.second_contact_time, d.second_contact_ms), None);
            s += &event(
                "second maximum spread",
                (d.second_max_spread_time, d.second_max_spread_ms),
                Some((d.second_max_spread, d.second_max_spread_mm)),
            );
            let _ = writeln!(s, "thinnest film over the wall: {} H", opt(d.thinnest_film_over_h, 2));
        }
        let fr = &self.fragments;
        let _ = writeln!(
            s,
            "fragments: {} at the end, at most {}; largest mass fraction outside the main drop {:.3}, largest fragment {:.3}",
            fr.count, fr.max_count, fr.max_mass_fraction, fr.largest_fragment_fraction
        );
        let _ = writeln!(s, "main drop at the end: {} of the fluid", opt(d.mass_fraction_last, 3));
        let _ = writeln!(
            s,
            "bulk hexagonal order |psi6| (median): first {}, last {}",
            opt(self.order.psi6_median_first, 3),
            opt(self.order.psi6_median_last, 3)
        );
        let _ = writeln!(
            s,
            "contact angle at rest: {}",
            self.contact_angle_deg.map_or(
                "none (no drop at rest on a wall in the last snapshot)".into(),
                |a| format!("{a:.1} deg")
            )
        );
        let c = &self.checks;
        let _ = writeln!(
            s,
            "checks: behind the wall at most {}, ids once {}, rows constant {}, densest {:.4} (pole {}), finite {}",
            c.behind_wall_max, c.ids_once, c.rows_constant, c.max_density, c.pole, c.finite
        );
        s
    }
}
