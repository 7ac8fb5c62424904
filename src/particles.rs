//! Structure-of-arrays particle storage with global ids.
//!
//! Owned particles come first (`0..n_owned`), ghosts (read-only copies of
//! other ranks' particles) after. Derived fields (densities, pressures, ...)
//! are sized for owned + ghosts so that pass-1 results of ghosts can be read.

use nalgebra::{SMatrix, SVector};

/// What a particle is: a fluid particle moves, a wall particle is fixed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    Fluid = 0,
    Wall = 1,
}

/// The evolving state plus the fields the passes derive from it.
#[derive(Clone, Debug, Default)]
pub struct Particles<const D: usize> {
    pub n_owned: usize,
    /// Global id: row of the particle in every snapshot.
    pub id: Vec<u64>,
    pub kind: Vec<Kind>,
    /// Index of the drop the particle came from (-1 for wall particles).
    pub origin: Vec<i32>,
    pub mass: Vec<f64>,
    pub position: Vec<SVector<f64, D>>,
    pub velocity: Vec<SVector<f64, D>>,
    /// Specific internal energy u (evolved in energy mode, derived otherwise).
    pub internal_energy: Vec<f64>,
    /// Acceleration and du/dt of the last force evaluation (owned only).
    pub acceleration: Vec<SVector<f64, D>>,
    pub energy_rate: Vec<f64>,
    // ---- derived in pass 1 (owned; ghosts receive copies) ----
    pub density: Vec<f64>,
    /// Long-kernel density rhoL; empty unless an effect or the output needs it.
    pub density_long: Vec<f64>,
    pub temperature: Vec<f64>,
    /// Short-range repulsive pressure p_s.
    pub pressure: Vec<f64>,
    /// p_s,i / rho_i^2 (isotropic pressure; used when viscosity is off).
    pub pressure_over_rho2: Vec<f64>,
    /// Full pressure tensor P_i / rho_i^2 (only with viscosity on).
    pub stress_over_rho2: Vec<SMatrix<f64, D, D>>,
    /// Heat flux Q_i / rho_i^2 (pass 2, only with conduction).
    pub heat_flux_over_rho2: Vec<SVector<f64, D>>,
}

impl<const D: usize> Particles<D> {
    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Append one owned particle (before any ghosts exist).
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        id: u64,
        kind: Kind,
        origin: i32,
        mass: f64,
        position: SVector<f64, D>,
        velocity: SVector<f64, D>,
        internal_energy: f64,
    ) {
        debug_assert_eq!(self.n_owned, self.id.len(), "push owned particles before ghosts");
        self.id.push(id);
        self.kind.push(kind);
        self.origin.push(origin);
        self.mass.push(mass);
        self.position.push(position);
        self.velocity.push(velocity);
        self.internal_energy.push(internal_energy);
        self.acceleration.push(SVector::zeros());
        self.energy_rate.push(0.0);
        self.n_owned += 1;
    }

    /// Resize the derived fields to owned + ghosts.
    pub fn resize_derived(&mut self, need_long_density: bool, need_stress_tensor: bool, need_heat_flux: bool) {
        let n = self.len();
        self.density.resize(n, 0.0);
        self.temperature.resize(n, 0.0);
        self.pressure.resize(n, 0.0);
        self.pressure_over_rho2.resize(n, 0.0);
        if need_stress_tensor {
            self.stress_over_rho2.resize(n, SMatrix::zeros());
        }
        if need_long_density {
            self.density_long.resize(n, 0.0);
        }
        if need_heat_flux {
            self.heat_flux_over_rho2.resize(n, SVector::zeros());
        }
    }

    pub fn is_fluid(&self, i: usize) -> bool {
        self.kind[i] == Kind::Fluid
    }

    /// Owned particles only, as a copy (used to keep the last good state).
    pub fn owned_state(&self) -> OwnedState<D> {
        let n = self.n_owned;
        OwnedState {
            position: self.position[..n].to_vec(),
            velocity: self.velocity[..n].to_vec(),
            internal_energy: self.internal_energy[..n].to_vec(),
        }
    }

    pub fn restore(&mut self, state: &OwnedState<D>) {
        let n = self.n_owned;
        self.position[..n].copy_from_slice(&state.position);
        self.velocity[..n].copy_from_slice(&state.velocity);
        self.internal_energy[..n].copy_from_slice(&state.internal_energy);
    }
}

/// The evolving state of the owned particles at one step.
#[derive(Clone, Debug)]
pub struct OwnedState<const D: usize> {
    pub position: Vec<SVector<f64, D>>,
    pub velocity: Vec<SVector<f64, D>>,
    pub internal_energy: Vec<f64>,
}
