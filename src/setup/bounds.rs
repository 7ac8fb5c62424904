//! The domain box and the boxes the set-up pads around particles.
//!
//! The box's lower corner also anchors the global cell grid
//! (`neighbors.rs`), and the grid fixes the order of every neighbour sum:
//! moving it changes the last bits of a run. That is why the two padding
//! rules below stay as they are, each where it has always been used:
//! unifying them would change every relaxed drop (and so every run) or
//! every scene without `[domain]`.

use nalgebra::SVector;

/// An axis-aligned box [min, max].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds<const D: usize> {
    pub min: SVector<f64, D>,
    pub max: SVector<f64, D>,
}

impl<const D: usize> Bounds<D> {
    pub fn new(min: SVector<f64, D>, max: SVector<f64, D>) -> Self {
        Self { min, max }
    }

    /// The smallest box holding every point (an empty set gives an inverted box).
    pub fn around(points: &[SVector<f64, D>]) -> Self {
        let mut min = SVector::<f64, D>::repeat(f64::INFINITY);
        let mut max = SVector::<f64, D>::repeat(f64::NEG_INFINITY);
        for p in points {
            min = min.inf(p);
            max = max.sup(p);
        }
        Self { min, max }
    }

    /// Is x outside the box on some axis? (NaN coordinates are not: the
    /// finiteness check reports them.)
    pub fn outside(&self, x: &SVector<f64, D>) -> bool {
        (0..D).any(|d| x[d] < self.min[d] || x[d] > self.max[d])
    }

    /// The largest side.
    pub fn largest_side(&self) -> f64 {
        (self.max - self.min).max()
    }

    fn padded(&self, pad: f64) -> Self {
        let pad = SVector::<f64, D>::repeat(pad);
        Self {
            min: self.min - pad,
            max: self.max + pad,
        }
    }

    /// The box of a drop relaxing alone: padded by ten cutoffs PLUS its own
    /// size, so that nothing the drop can do while relaxing reaches the edge.
    pub fn for_relaxation(&self, cutoff: f64) -> Self {
        self.padded(10.0 * cutoff + self.largest_side())
    }

    /// The box of a scene without `[domain]`: padded by ten cutoffs or the
    /// particles' size, whichever is larger.
    pub fn for_scene_without_domain(&self, cutoff: f64) -> Self {
        self.padded((10.0 * cutoff).max(self.largest_side()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn outside_is_false_on_the_faces_and_for_nan() {
        let b = Bounds::new(Vector2::new(0.0, 0.0), Vector2::new(1.0, 2.0));
        assert!(!b.outside(&Vector2::new(1.0, 2.0)));
        assert!(b.outside(&Vector2::new(1.0 + 1e-12, 1.0)));
        assert!(b.outside(&Vector2::new(0.5, -1e-12)));
        assert!(!b.outside(&Vector2::new(f64::NAN, 1.0)));
    }

    #[test]
    fn the_two_paddings_differ_as_documented() {
        let b = Bounds::around(&[Vector2::new(0.0, 0.0), Vector2::new(4.0, 1.0)]);
        assert_eq!(b.largest_side(), 4.0);
        assert_eq!(b.for_relaxation(5.0).min, Vector2::new(-54.0, -54.0));
        assert_eq!(b.for_scene_without_domain(5.0).min, Vector2::new(-50.0, -50.0));
        assert_eq!(b.for_scene_without_domain(0.1).max, Vector2::new(8.0, 5.0));
    }
}
