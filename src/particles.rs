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
    /// A fluid particle that left the domain box with `domain.escape =
    /// "exclude"`: frozen where it left, it interacts with nothing.
    Excluded = 2,
}

/// The kind's code table: the integer a kind is stored as in snapshots,
/// checkpoints and exchange records, and its name in the `unit` text of
/// the `kind` datasets and in messages. The one place that decodes it.
impl Kind {
    /// Every kind, in code order (`ALL[c].code() == c`).
    pub const ALL: [Kind; 3] = [Kind::Fluid, Kind::Wall, Kind::Excluded];

    /// The stored integer: 0 fluid, 1 wall, 2 excluded.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The kind stored as `code`; `None` for a code no kind has.
    pub const fn from_code(code: u8) -> Option<Kind> {
        match code {
            0 => Some(Kind::Fluid),
            1 => Some(Kind::Wall),
            2 => Some(Kind::Excluded),
            _ => None,
        }
    }

    /// The kind's name in texts: "fluid", "wall", "excluded".
    pub const fn name(self) -> &'static str {
        match self {
            Kind::Fluid => "fluid",
            Kind::Wall => "wall",
            Kind::Excluded => "excluded",
        }
    }

    /// The code table as text, "0 fluid, 1 wall, 2 excluded".
    pub fn code_list() -> String {
        let entries: Vec<String> = Self::ALL.iter().map(|k| format!("{} {}", k.code(), k.name())).collect();
        entries.join(", ")
    }
}

/// `$body` with `$v` bound to each derived column (those the passes write)
/// of `$p` in turn: part of `for_each_column!`, and what `clear_derived` resets.
macro_rules! for_each_derived {
    ($p:expr, $v:ident => $body:expr) => {{
        {
            let $v = &mut $p.density;
            $body;
        }
        {
            let $v = &mut $p.density_long;
            $body;
        }
        {
            let $v = &mut $p.temperature;
            $body;
        }
        {
            let $v = &mut $p.pressure;
            $body;
        }
        {
            let $v = &mut $p.pressure_over_rho2;
            $body;
        }
        {
            let $v = &mut $p.stress_over_rho2;
            $body;
        }
        {
            let $v = &mut $p.heat_flux_over_rho2;
            $body;
        }
    }};
}

/// Apply `$body` to every per-particle column (`$v` is `&mut Vec<_>` of
/// each in turn), so that adding a field cannot miss one of the operations
/// that reshape the storage.
macro_rules! for_each_column {
    ($p:expr, $v:ident => $body:expr) => {{
        {
            let $v = &mut $p.id;
            $body;
        }
        {
            let $v = &mut $p.kind;
            $body;
        }
        {
            let $v = &mut $p.origin;
            $body;
        }
        {
            let $v = &mut $p.mass;
            $body;
        }
        {
            let $v = &mut $p.position;
            $body;
        }
        {
            let $v = &mut $p.velocity;
            $body;
        }
        {
            let $v = &mut $p.internal_energy;
            $body;
        }
        {
            let $v = &mut $p.acceleration;
            $body;
        }
        {
            let $v = &mut $p.energy_rate;
            $body;
        }
        for_each_derived!($p, $v => $body);
    }};
}

/// Which optional derived fields exist (set once by `resize_derived`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DerivedFields {
    pub long_density: bool,
    pub stress_tensor: bool,
    pub heat_flux: bool,
}

/// A derived field that a pass writes for owned particles and that
/// neighbours read for ghosts: what the halo exchange can copy. Each pass
/// declares the fields it produces (`Physics::fields_after_density`,
/// `fields_after_heat_flux`); `domain/` sends them without knowing what
/// they mean.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    Density,
    Temperature,
    PressureOverRho2,
    StressOverRho2,
    HeatFluxOverRho2,
}

impl Field {
    /// Values per particle in dimension `d`.
    pub fn width(self, d: usize) -> usize {
        match self {
            Field::Density | Field::Temperature | Field::PressureOverRho2 => 1,
            Field::StressOverRho2 => d * d,
            Field::HeatFluxOverRho2 => d,
        }
    }
}

/// The evolving state plus the fields the passes derive from it.
#[derive(Clone, Debug, Default)]
pub struct Particles<const D: usize> {
    pub n_owned: usize,
    /// The optional derived fields this run allocates.
    pub fields: DerivedFields,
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

    /// Choose the optional derived fields and size all derived fields to owned + ghosts.
    pub fn resize_derived(&mut self, need_long_density: bool, need_stress_tensor: bool, need_heat_flux: bool) {
        self.fields = DerivedFields {
            long_density: need_long_density,
            stress_tensor: need_stress_tensor,
            heat_flux: need_heat_flux,
        };
        self.fit_derived();
    }

    /// Size the derived fields to owned + ghosts (after ghosts were added or dropped).
    pub fn fit_derived(&mut self) {
        let n = self.len();
        self.density.resize(n, 0.0);
        self.temperature.resize(n, 0.0);
        self.pressure.resize(n, 0.0);
        self.pressure_over_rho2.resize(n, 0.0);
        if self.fields.stress_tensor {
            self.stress_over_rho2.resize(n, SMatrix::zeros());
        }
        if self.fields.long_density {
            self.density_long.resize(n, 0.0);
        }
        if self.fields.heat_flux {
            self.heat_flux_over_rho2.resize(n, SVector::zeros());
        }
    }

    /// Set particle i's derived fields (`for_each_derived!`: density,
    /// temperature, pressure and the rest pass 1 and 2 write) to 0, the value
    /// a particle has when it arrives on a rank or is read from a checkpoint.
    /// For a particle no pass computes any more (an excluded one): its rows
    /// then read the same on every rank count and after a restart, whether or
    /// not it changed rank.
    pub fn clear_derived(&mut self, i: usize) {
        // An optional field that is off is empty: nothing to reset there.
        for_each_derived!(self, v => if let Some(x) = v.get_mut(i) {
            *x = nalgebra::zero()
        });
    }

    /// The mass of every particle, owned and ghosts, when they all have the
    /// same (the scenes' case: one material mass); None otherwise. O(N),
    /// once per pass: a pair loop then uses the number instead of loading
    /// it per pair.
    pub fn uniform_mass(&self) -> Option<f64> {
        let first = *self.mass.first()?;
        self.mass
            .iter()
            .all(|&m| m.to_bits() == first.to_bits())
            .then_some(first)
    }

    /// Drop every ghost: only the owned particles remain.
    pub fn drop_ghosts(&mut self) {
        let n = self.n_owned;
        for_each_column!(self, v => v.truncate(n));
    }

    /// Keep the owned particles whose flag is true, in their order (ghosts
    /// must have been dropped). Derived fields of the kept ones are kept too.
    pub fn retain_owned(&mut self, keep: &[bool]) {
        debug_assert_eq!(self.len(), self.n_owned, "drop ghosts before retain_owned");
        fn retain<T: Clone>(v: &mut Vec<T>, keep: &[bool]) {
            if v.is_empty() {
                return;
            }
            let mut k = keep.iter();
            v.retain(|_| *k.next().expect("one flag per particle"));
        }
        for_each_column!(self, v => retain(v, keep));
        self.n_owned = self.id.len();
    }

    /// Reorder the owned particles: new position k holds old particle
    /// `order[k]` (ghosts must have been dropped). Storage order never changes
    /// results (the neighbour order is canonical), only memory locality.
    pub fn permute_owned(&mut self, order: &[usize]) {
        debug_assert_eq!(self.len(), self.n_owned, "drop ghosts before permute_owned");
        debug_assert_eq!(order.len(), self.n_owned);
        fn permute<T: Clone>(v: &mut Vec<T>, order: &[usize]) {
            if v.len() == order.len() {
                *v = order.iter().map(|&k| v[k].clone()).collect();
            }
        }
        for_each_column!(self, v => permute(v, order));
    }

    /// Append a ghost: a read-only copy of another rank's particle. Its
    /// derived fields arrive later (`fit_derived` sizes them).
    pub fn push_ghost(&mut self, id: u64, kind: Kind, mass: f64, position: SVector<f64, D>, velocity: SVector<f64, D>) {
        self.id.push(id);
        self.kind.push(kind);
        self.origin.push(-1);
        self.mass.push(mass);
        self.position.push(position);
        self.velocity.push(velocity);
        self.internal_energy.push(0.0);
        self.acceleration.push(SVector::zeros());
        self.energy_rate.push(0.0);
    }

    /// Append field `f` of particle i to `out` (`Field::width` values).
    pub fn pack_field(&self, f: Field, i: usize, out: &mut Vec<f64>) {
        match f {
            Field::Density => out.push(self.density[i]),
            Field::Temperature => out.push(self.temperature[i]),
            Field::PressureOverRho2 => out.push(self.pressure_over_rho2[i]),
            Field::StressOverRho2 => out.extend_from_slice(self.stress_over_rho2[i].as_slice()),
            Field::HeatFluxOverRho2 => out.extend_from_slice(self.heat_flux_over_rho2[i].as_slice()),
        }
    }

    /// Set field `f` of particle i from `values` (`Field::width` of them).
    pub fn unpack_field(&mut self, f: Field, i: usize, values: &[f64]) {
        match f {
            Field::Density => self.density[i] = values[0],
            Field::Temperature => self.temperature[i] = values[0],
            Field::PressureOverRho2 => self.pressure_over_rho2[i] = values[0],
            Field::StressOverRho2 => self.stress_over_rho2[i].as_mut_slice().copy_from_slice(values),
            Field::HeatFluxOverRho2 => self.heat_flux_over_rho2[i].as_mut_slice().copy_from_slice(values),
        }
    }

    pub fn is_fluid(&self, i: usize) -> bool {
        self.kind[i] == Kind::Fluid
    }

    /// The owned particles' evolving state, as a copy (the last good state).
    /// It carries ids and kinds, so it stays valid when particles migrate.
    pub fn owned_state(&self) -> OwnedState<D> {
        let mut state = OwnedState::default();
        self.save_owned_state(&mut state);
        state
    }

    /// `owned_state` into an existing copy, reusing its memory (every step
    /// saves one: fresh allocations would cost page faults each time).
    pub fn save_owned_state(&self, state: &mut OwnedState<D>) {
        let n = self.n_owned;
        fn copy<T: Clone>(to: &mut Vec<T>, from: &[T]) {
            to.clear();
            to.extend_from_slice(from);
        }
        copy(&mut state.id, &self.id[..n]);
        copy(&mut state.kind, &self.kind[..n]);
        copy(&mut state.origin, &self.origin[..n]);
        copy(&mut state.mass, &self.mass[..n]);
        copy(&mut state.position, &self.position[..n]);
        copy(&mut state.velocity, &self.velocity[..n]);
        copy(&mut state.internal_energy, &self.internal_energy[..n]);
    }

    /// Replace the owned particles by a saved state (ghosts are dropped;
    /// accelerations are zero until the next force evaluation).
    pub fn restore(&mut self, state: &OwnedState<D>) {
        let fields = self.fields;
        *self = Self::default();
        for k in 0..state.id.len() {
            self.push(
                state.id[k],
                state.kind[k],
                state.origin[k],
                state.mass[k],
                state.position[k],
                state.velocity[k],
                state.internal_energy[k],
            );
        }
        self.fields = fields;
        self.fit_derived();
    }
}

/// The evolving state of the owned particles at one step.
#[derive(Clone, Debug, Default)]
pub struct OwnedState<const D: usize> {
    pub id: Vec<u64>,
    pub kind: Vec<Kind>,
    pub origin: Vec<i32>,
    pub mass: Vec<f64>,
    pub position: Vec<SVector<f64, D>>,
    pub velocity: Vec<SVector<f64, D>>,
    pub internal_energy: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_codes_round_trip_and_unknown_codes_are_none() {
        for (c, k) in Kind::ALL.iter().enumerate() {
            assert_eq!(k.code() as usize, c);
            assert_eq!(Kind::from_code(k.code()), Some(*k));
        }
        assert_eq!(Kind::from_code(Kind::ALL.len() as u8), None);
        assert_eq!(Kind::from_code(u8::MAX), None);
        assert_eq!(Kind::code_list(), "0 fluid, 1 wall, 2 excluded");
    }

    /// `clear_derived` zeroes every derived field of one particle, the
    /// optional ones too when they are on, and leaves the others' rows.
    #[test]
    fn clear_derived_zeroes_one_row_of_every_derived_field() {
        for optional in [false, true] {
            let mut p = Particles::<2>::default();
            for id in 0..2 {
                p.push(id, Kind::Fluid, 0, 1.0, SVector::zeros(), SVector::zeros(), 0.5);
            }
            p.resize_derived(optional, optional, optional);
            for v in [
                &mut p.density,
                &mut p.density_long,
                &mut p.temperature,
                &mut p.pressure,
                &mut p.pressure_over_rho2,
            ] {
                v.fill(1.0);
            }
            p.stress_over_rho2.fill(SMatrix::repeat(1.0));
            p.heat_flux_over_rho2.fill(SVector::repeat(1.0));
            p.clear_derived(0);
            assert_eq!(
                (p.density[0], p.temperature[0], p.pressure[0], p.pressure_over_rho2[0]),
                (0.0, 0.0, 0.0, 0.0)
            );
            assert_eq!(
                (p.density[1], p.internal_energy[0]),
                (1.0, 0.5),
                "another row or a state field changed"
            );
            if optional {
                assert_eq!(p.density_long[0], 0.0);
                assert_eq!(p.stress_over_rho2[0], SMatrix::<f64, 2, 2>::zeros());
                assert_eq!(p.heat_flux_over_rho2[0], SVector::<f64, 2>::zeros());
                assert_eq!(p.density_long[1], 1.0);
            }
        }
    }
}
