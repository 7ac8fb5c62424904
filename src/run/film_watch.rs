//! The film-resolution rule: a drop spreading on a wall thins into a film,
//! and once the film is about H (the attraction's range) thick the model's own
//! van der Waals thin-film instability ruptures it, whatever the real liquid
//! would do (docs/model.md, the film-resolution rule). The run log warns when
//! the film thins below `wall.film_warning` H, and the run's report names the
//! drop size that would have kept it above: at fixed Weber, Reynolds and Bond
//! numbers the film scales with the drop, and H does not.

use crate::diagnostics::Diagnostics;
use crate::scene::units::UnitMap;

/// The diameter a drop needs so that a film measured `film_over_h` H thick on
/// a drop of `diameter` would be `threshold` H thick, the film growing in
/// proportion to the drop. None for a ruptured film (0) or no threshold.
pub fn diameter_to_keep(diameter: f64, film_over_h: f64, threshold: f64) -> Option<f64> {
    (film_over_h > 0.0 && threshold > 0.0).then(|| diameter * (threshold / film_over_h).max(1.0))
}

/// The diameter of a disk (2D) or ball (3D) of this area or volume.
pub fn equivalent_diameter(dimension: usize, volume: f64) -> f64 {
    if dimension == 3 {
        (6.0 * volume / std::f64::consts::PI).cbrt()
    } else {
        2.0 * (volume / std::f64::consts::PI).sqrt()
    }
}

/// A film thickness (over H) at a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilmAt {
    pub over_h: f64,
    pub step: u64,
    pub time: f64,
}

/// The film seen so far by a run.
#[derive(Clone, Debug)]
pub struct FilmWatch {
    /// Warn below this many H.
    pub threshold: f64,
    pub h_long: f64,
    /// The fluid's equivalent diameter (reduced units).
    pub diameter: f64,
    pub units: Option<UnitMap>,
    pub dimension: usize,
    pub thinnest: Option<FilmAt>,
    /// The thinnest film that had not yet ruptured (above 0).
    pub thinnest_whole: Option<FilmAt>,
    warned: bool,
}

impl FilmWatch {
    /// None when the warning is off (threshold 0).
    pub fn new(threshold: f64, h_long: f64, diameter: f64, dimension: usize, units: Option<UnitMap>) -> Option<Self> {
        (threshold > 0.0).then_some(Self {
            threshold,
            h_long,
            diameter,
            units,
            dimension,
            thinnest: None,
            thinnest_whole: None,
            warned: false,
        })
    }

    fn when(&self, at: &FilmAt) -> String {
        match &self.units {
            Some(u) => format!("step {}, t {:.6} ({:.3} ms)", at.step, at.time, at.time * u.time * 1e3),
            None => format!("step {}, t {:.6}", at.step, at.time),
        }
    }

    /// Take one diagnostics row; the warning line the first time the film is
    /// below the threshold, else None.
    pub fn observe(&mut self, d: &Diagnostics, step: u64, time: f64) -> Option<String> {
        let over_h = d.thinnest_film? / self.h_long;
        let at = FilmAt { over_h, step, time };
        if self.thinnest.is_none_or(|t| over_h < t.over_h) {
            self.thinnest = Some(at);
        }
        if over_h > 0.0 && self.thinnest_whole.is_none_or(|t| over_h < t.over_h) {
            self.thinnest_whole = Some(at);
        }
        if self.warned || over_h >= self.threshold {
            return None;
        }
        self.warned = true;
        Some(format!(
            "film: the liquid's film on the wall is {over_h:.2} H thick at {}, below wall.film_warning = {} H: \
             near 1 H the model's thin-film instability ruptures it (resolution, not physics); the run's report \
             names the drop size that keeps it above",
            self.when(&at),
            self.threshold
        ))
    }

    /// The run's closing line on the film, when it went below the threshold.
    pub fn report(&self) -> Option<String> {
        let thinnest = self.thinnest?;
        if thinnest.over_h >= self.threshold {
            return None;
        }
        let whole = self.thinnest_whole?;
        let keep = diameter_to_keep(self.diameter, whole.over_h, self.threshold)?;
        let broke = if thinnest.over_h > 0.0 {
            String::new()
        } else {
            format!(
                " and ruptured (an empty column between the rims) at {}",
                self.when(&thinnest)
            )
        };
        let particles = (keep / self.diameter).powi(self.dimension as i32);
        let same_drop = if self.units.is_some() {
            ", the same physical drop at a finer resolution under [units]"
        } else {
            ""
        };
        Some(format!(
            "film: thinnest {:.2} H at {}{broke}; with the film growing in proportion to the drop, a drop of \
             D {keep:.0} instead of this one's D {:.1} ({particles:.1}x the fluid particles{same_drop}) keeps it \
             above {} H (wall.film_warning)",
            whole.over_h,
            self.when(&whole),
            self.diameter,
            self.threshold
        ))
    }
}
