//! The particle columns a pass writes, taken out of the particles while the
//! pass's rows read the rest, and written in place by the row blocks
//! (`threads::write_blocks`).
//!
//! Why: a pass used to collect its rows into a vector on the threads and
//! then copy them into the particle arrays on the calling thread. That copy
//! (and the vector) was a serial part of every pass, which two ranks split
//! and two threads did not (docs/performance.md). A pass's rows never read
//! the columns the pass writes, so taking them out of `Particles` for the
//! pass (moving a `Vec` costs nothing) lets the threads read the particles
//! shared and write their own rows, with the borrow checker's proof that
//! no row reads what another thread writes.

use super::DensityRow;
use crate::particles::Particles;
use crate::threads::RowColumns;
use nalgebra::{SMatrix, SVector};

/// The columns pass 1 writes (`Physics::density_pass`), owned and ghost
/// rows; an optional field that is off is empty.
pub struct DensityColumns<const D: usize> {
    density: Vec<f64>,
    density_long: Vec<f64>,
    internal_energy: Vec<f64>,
    temperature: Vec<f64>,
    pressure: Vec<f64>,
    pressure_over_rho2: Vec<f64>,
    stress_over_rho2: Vec<SMatrix<f64, D, D>>,
}

impl<const D: usize> DensityColumns<D> {
    /// Take the columns out of `p` (left empty until `put_back`).
    pub fn take_from(p: &mut Particles<D>) -> Self {
        use std::mem::take;
        Self {
            density: take(&mut p.density),
            density_long: take(&mut p.density_long),
            internal_energy: take(&mut p.internal_energy),
            temperature: take(&mut p.temperature),
            pressure: take(&mut p.pressure),
            pressure_over_rho2: take(&mut p.pressure_over_rho2),
            stress_over_rho2: take(&mut p.stress_over_rho2),
        }
    }

    /// Give the columns back to `p`.
    pub fn put_back(self, p: &mut Particles<D>) {
        p.density = self.density;
        p.density_long = self.density_long;
        p.internal_energy = self.internal_energy;
        p.temperature = self.temperature;
        p.pressure = self.pressure;
        p.pressure_over_rho2 = self.pressure_over_rho2;
        p.stress_over_rho2 = self.stress_over_rho2;
    }

    /// The first `n` rows (the owned ones), for `write_blocks`.
    pub fn rows(&mut self, n: usize) -> DensityRows<'_, D> {
        // An optional column that is off stays empty.
        fn head<T>(v: &mut [T], n: usize) -> &mut [T] {
            let n = if v.is_empty() { 0 } else { n };
            &mut v[..n]
        }
        DensityRows {
            density: &mut self.density[..n],
            density_long: head(&mut self.density_long, n),
            internal_energy: &mut self.internal_energy[..n],
            temperature: &mut self.temperature[..n],
            pressure: &mut self.pressure[..n],
            pressure_over_rho2: &mut self.pressure_over_rho2[..n],
            stress_over_rho2: head(&mut self.stress_over_rho2, n),
        }
    }
}

/// Rows of `DensityColumns`, indexed from the first row of a block.
pub struct DensityRows<'a, const D: usize> {
    density: &'a mut [f64],
    density_long: &'a mut [f64],
    internal_energy: &'a mut [f64],
    temperature: &'a mut [f64],
    pressure: &'a mut [f64],
    pressure_over_rho2: &'a mut [f64],
    stress_over_rho2: &'a mut [SMatrix<f64, D, D>],
}

impl<const D: usize> DensityRows<'_, D> {
    /// Row k's u before the pass (energy mode evolves it; pass 1 reads it).
    pub fn internal_energy(&self, k: usize) -> f64 {
        self.internal_energy[k]
    }

    /// Write pass 1's row k.
    pub fn set(&mut self, k: usize, row: DensityRow<D>) {
        self.density[k] = row.density;
        if let Some(rho_long) = row.density_long {
            self.density_long[k] = rho_long;
        }
        self.internal_energy[k] = row.internal_energy;
        self.temperature[k] = row.temperature;
        self.pressure[k] = row.pressure;
        self.pressure_over_rho2[k] = row.pressure_over_rho2;
        if let Some(stress) = row.stress_over_rho2 {
            self.stress_over_rho2[k] = stress;
        }
    }
}

impl<const D: usize> RowColumns for DensityRows<'_, D> {
    fn split_rows(self, mid: usize) -> (Self, Self) {
        let (density, density_rest) = self.density.split_rows(mid);
        let (density_long, density_long_rest) = self.density_long.split_rows(mid);
        let (internal_energy, internal_energy_rest) = self.internal_energy.split_rows(mid);
        let (temperature, temperature_rest) = self.temperature.split_rows(mid);
        let (pressure, pressure_rest) = self.pressure.split_rows(mid);
        let (pressure_over_rho2, pressure_over_rho2_rest) = self.pressure_over_rho2.split_rows(mid);
        let (stress_over_rho2, stress_over_rho2_rest) = self.stress_over_rho2.split_rows(mid);
        (
            Self {
                density,
                density_long,
                internal_energy,
                temperature,
                pressure,
                pressure_over_rho2,
                stress_over_rho2,
            },
            Self {
                density: density_rest,
                density_long: density_long_rest,
                internal_energy: internal_energy_rest,
                temperature: temperature_rest,
                pressure: pressure_rest,
                pressure_over_rho2: pressure_over_rho2_rest,
                stress_over_rho2: stress_over_rho2_rest,
            },
        )
    }
}

/// The columns pass 3 writes (`Physics::force_pass`): accelerations and
/// du/dt, owned and ghost rows.
pub struct ForceColumns<const D: usize> {
    acceleration: Vec<SVector<f64, D>>,
    energy_rate: Vec<f64>,
}

impl<const D: usize> ForceColumns<D> {
    /// Take the columns out of `p` (left empty until `put_back`).
    pub fn take_from(p: &mut Particles<D>) -> Self {
        Self {
            acceleration: std::mem::take(&mut p.acceleration),
            energy_rate: std::mem::take(&mut p.energy_rate),
        }
    }

    /// Give the columns back to `p`.
    pub fn put_back(self, p: &mut Particles<D>) {
        p.acceleration = self.acceleration;
        p.energy_rate = self.energy_rate;
    }

    /// The first `n` rows (the owned ones), for `write_blocks`.
    pub fn rows(&mut self, n: usize) -> (&mut [SVector<f64, D>], &mut [f64]) {
        (&mut self.acceleration[..n], &mut self.energy_rate[..n])
    }
}
