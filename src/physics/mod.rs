//! The physics pipeline: one file per effect, each a small set of pure pair
//! functions, assembled once from the scene. An effect that is off is `None`
//! here: its pass, its fields and its exchange are never built.
//!
//! Physics never calls MPI. Every function below reads owned + ghost fields
//! and writes only into owned particle i (gather), visiting neighbours in the
//! canonical order of `neighbors.rs`.

pub mod anti_clumping;
pub mod artificial_viscosity;
pub mod attraction;
mod columns;
pub mod conduction;
pub mod core;
pub mod eos;
pub mod gravity;
pub mod pair_noise;
pub mod plane_wall;
pub mod pressure;
pub mod shifting;
pub mod thermostat;
pub mod viscosity;
pub mod wall;

use self::core::HooverCore;
use crate::kernel::Kernel;
use crate::neighbors::{Cutoffs, NeighborList, PairOncePlan};
use crate::particles::{Field, Kind, Particles};
use crate::scene::schema::{CaloricDensityChoice, Scene, WallShape};
use crate::threads::{write_chunks, RowBlocks};
use anti_clumping::AntiClumping;
use artificial_viscosity::ArtificialViscosity;
use attraction::Attraction;
use columns::{DensityColumns, ForceColumns};
use conduction::Conduction;
use eos::VdwEos;
use gravity::Gravity;
use nalgebra::{SMatrix, SVector};
use pair_noise::{NoiseClock, PairNoise};
use plane_wall::PlaneWall;
use shifting::Shifting;
use thermostat::Thermostat;
use viscosity::Viscosity;
use wall::{Adhesion, Wall};

/// Which density enters the caloric EOS u = c_v T - a rho* (docs/model.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaloricDensity {
    /// rho* = rho (short kernel): the paper and SPAC.
    Short,
    /// rho* = rhoL (long kernel): exact bookkeeping of the attraction's work.
    Long,
}

/// The assembled pipeline of one scene.
#[derive(Clone, Debug)]
pub struct Physics<const D: usize> {
    pub eos: VdwEos,
    /// Specific heat c_v = (d/2) k.
    pub heat_capacity: f64,
    pub short: Kernel<D>,
    /// The long kernel, present when the attraction or rho* = rhoL needs it.
    pub long: Option<Kernel<D>>,
    pub caloric_density: CaloricDensity,
    pub attraction: Option<Attraction>,
    pub viscosity: Option<Viscosity>,
    pub artificial_viscosity: Option<ArtificialViscosity>,
    pub anti_clumping: Option<AntiClumping>,
    pub wall: Option<Wall<D>>,
    pub gravity: Option<Gravity>,
    pub conduction: Option<Conduction>,
    pub thermostat: Option<Thermostat>,
    pub pair_noise: Option<PairNoise>,
    /// Particle shifting, applied by `Simulation::step` after the closing kick.
    pub shifting: Option<Shifting>,
}

impl<const D: usize> Physics<D> {
    /// Build the physics pipeline from the scene: `None` for every effect it
    /// does not name. `rho_liquid` turns a kinematic viscosity into a dynamic one.
    pub fn from_scene(scene: &Scene, rho_liquid: f64) -> Self {
        let m = &scene.material;
        let eos = VdwEos {
            a: m.a,
            b: m.b,
            k: m.k,
            continued_above: m.continued_above,
        };
        let caloric_density = match m.caloric_density {
            CaloricDensityChoice::Short => CaloricDensity::Short,
            CaloricDensityChoice::Long => CaloricDensity::Long,
        };
        let needs_long = scene.attraction.is_some() || caloric_density == CaloricDensity::Long;
        Self {
            eos,
            heat_capacity: eos::heat_capacity(D, m.k),
            short: Kernel::new(m.kernel, m.h),
            long: needs_long.then(|| Kernel::new(m.kernel, m.h_long())),
            caloric_density,
            attraction: scene.attraction.as_ref().map(|_| Attraction { a: m.a }),
            viscosity: scene.viscosity.as_ref().map(|v| Viscosity {
                shear: v.dynamic_shear(rho_liquid),
                bulk: v.bulk,
            }),
            artificial_viscosity: scene
                .artificial_viscosity
                .as_ref()
                .map(|a| ArtificialViscosity { beta: a.beta }),
            anti_clumping: scene.anti_clumping.as_ref().map(|a| AntiClumping {
                core: HooverCore {
                    strength: a.strength,
                    range: a.range,
                },
            }),
            wall: scene.wall.as_ref().map(|w| wall_of(scene, w)),
            gravity: scene.gravity.as_ref().map(|g| Gravity {
                g: g.g(),
                incline: g.incline.to_radians(),
            }),
            conduction: scene.conduction.as_ref().map(|c| Conduction { kappa: c.kappa }),
            thermostat: scene.thermostat.as_ref().map(|t| Thermostat {
                temperature: t.temperature.unwrap_or(m.temperature),
            }),
            pair_noise: scene.pair_noise.as_ref().map(|n| PairNoise {
                temperature: n.temperature,
                friction: n.friction,
                seed: n.seed,
            }),
            shifting: scene.shifting.as_ref().map(|s| Shifting {
                coefficient: s.coefficient,
                max_fraction: s.max_fraction,
                surface: s.surface,
            }),
        }
    }

    /// Names of the effects that are on, as the scene spells their sections.
    pub fn active_effects(&self) -> Vec<&'static str> {
        let mut names = vec!["pressure"];
        let flags = [
            (self.attraction.is_some(), Attraction::NAME),
            (self.viscosity.is_some(), Viscosity::NAME),
            (self.artificial_viscosity.is_some(), ArtificialViscosity::NAME),
            (self.anti_clumping.is_some(), AntiClumping::NAME),
            (self.wall.is_some(), Wall::<D>::NAME),
            (self.gravity.is_some(), Gravity::NAME),
            (self.conduction.is_some(), Conduction::NAME),
            (self.thermostat.is_some(), Thermostat::NAME),
            (self.pair_noise.is_some(), PairNoise::NAME),
            (self.shifting.is_some(), Shifting::NAME),
        ];
        names.extend(flags.iter().filter(|f| f.0).map(|f| f.1));
        names
    }

    /// Energy mode integrates u; isothermal mode holds T at the thermostat's T0.
    pub fn energy_mode(&self) -> bool {
        self.thermostat.is_none()
    }

    pub fn needs_long_density(&self) -> bool {
        self.caloric_density == CaloricDensity::Long
    }

    pub fn cutoffs(&self) -> Cutoffs {
        Cutoffs {
            short: self.short.h,
            long: if self.attraction.is_some() || self.needs_long_density() {
                self.long.map(|k| k.h)
            } else {
                None
            },
            wall: self.wall.as_ref().and_then(|w| w.particle_cutoff()),
        }
    }

    /// The fields pass 1 (`density_pass`) writes that passes 2 and 3 read
    /// from neighbours: the halo exchange copies them to ghosts after it.
    pub fn fields_after_density(&self) -> Vec<Field> {
        let mut fields = vec![Field::Density, Field::Temperature, Field::PressureOverRho2];
        if self.viscosity.is_some() {
            fields.push(Field::StressOverRho2);
        }
        fields
    }

    /// The fields pass 2 (`heat_flux_pass`) writes that pass 3 reads from
    /// neighbours: none without conduction.
    pub fn fields_after_heat_flux(&self) -> Vec<Field> {
        if self.conduction.is_some() {
            vec![Field::HeatFluxOverRho2]
        } else {
            Vec::new()
        }
    }

    /// The f64 values per ghost the halo exchange sends after pass 1 and
    /// after pass 2 (the widths of `fields_after_density` and
    /// `fields_after_heat_flux`): what the scaling model counts.
    pub fn declared_widths(&self) -> [usize; 2] {
        let width = |fields: Vec<Field>| fields.iter().map(|f| f.width(D)).sum::<usize>();
        [width(self.fields_after_density()), width(self.fields_after_heat_flux())]
    }

    /// The caloric density rho* of particle i.
    #[inline]
    pub fn caloric_density_of(&self, p: &Particles<D>, i: usize) -> f64 {
        match self.caloric_density {
            CaloricDensity::Short => p.density[i],
            CaloricDensity::Long => p.density_long[i],
        }
    }

    /// u = c_v T - a rho*, the internal energy of a particle at temperature T.
    pub fn internal_energy_at(&self, temperature: f64, rho_star: f64) -> f64 {
        self.heat_capacity * temperature - self.eos.a * rho_star
    }

    /// Pass 1 over owned fluid particles: densities, velocity gradient,
    /// temperature and the pressure (tensor) divided by rho^2.
    ///
    /// In isothermal mode T = T0 and u is derived from it; in energy mode
    /// T = (u + a rho*) / c_v from the evolved u. Rows run on the threads of
    /// `blocks` (`crate::threads`); each row is one thread's, in list order.
    pub fn density_pass(&self, p: &mut Particles<D>, nl: &NeighborList, blocks: &RowBlocks) {
        assert_eq!(blocks.rows(), p.n_owned, "row blocks of another neighbour list");
        let uniform_mass = p.uniform_mass();
        // Each chunk of rows is written in place by the thread that takes it
        // (columns.rs, `write_chunks` say why).
        let mut columns = DensityColumns::take_from(p);
        let read: &Particles<D> = p;
        write_chunks(blocks, columns.rows(read.n_owned), |rows, mut part| {
            for (k, i) in rows.enumerate() {
                if read.kind[i] == Kind::Fluid {
                    let row = self.density_row(read, nl, i, uniform_mass, part.internal_energy(k));
                    part.set(k, row);
                }
            }
        });
        columns.put_back(p);
    }

    /// Pass 1 for owned fluid particle i: reads positions, velocities and
    /// masses of its neighbours; `u_i` is its own u (the pass writes it).
    fn density_row(
        &self,
        p: &Particles<D>,
        nl: &NeighborList,
        i: usize,
        uniform_mass: Option<f64>,
        u_i: f64,
    ) -> DensityRow<D> {
        let xi = p.position[i];
        let vi = p.velocity[i];
        let mut rho = p.mass[i] * self.short.w0();
        // The velocity gradient (viscosity only) shares the loop; it is
        // divided by rho_i once rho_i is known.
        let mut grad_v = SMatrix::<f64, D, D>::zeros();
        let with_gradient = self.viscosity.is_some();
        for_each_within(p, xi, nl.short(i), &self.short, |j, x_ij, _, r, dwdr_over_r| {
            // The same number either way; the uniform one spares a load.
            let m_j = uniform_mass.unwrap_or_else(|| p.mass[j]);
            rho += m_j * self.short.w_inside(r);
            if with_gradient {
                let grad_w = x_ij * dwdr_over_r;
                grad_v += Viscosity::gradient_pair(m_j, &(p.velocity[j] - vi), &grad_w);
            }
        });
        let density_long = self.needs_long_density().then(|| {
            let long = self.long.expect("long kernel exists when rho* = rhoL");
            let long2 = long.h * long.h;
            let mut rho_long = p.mass[i] * long.w0();
            for &j in nl.all(i) {
                let j = j as usize;
                let r2 = (xi - p.position[j]).norm_squared();
                if r2 < long2 {
                    rho_long += p.mass[j] * long.w_inside(r2.sqrt());
                }
            }
            rho_long
        });
        let rho_star = match self.caloric_density {
            CaloricDensity::Short => rho,
            CaloricDensity::Long => density_long.expect("rho* = rhoL computes rhoL"),
        };
        let (temperature, internal_energy) = match self.thermostat {
            Some(t) => (t.temperature, self.internal_energy_at(t.temperature, rho_star)),
            None => ((u_i + self.eos.a * rho_star) / self.heat_capacity, u_i),
        };
        let pressure = self.eos.repulsive_pressure(rho, temperature);
        let inv_rho2 = 1.0 / (rho * rho);
        let stress_over_rho2 = self.viscosity.as_ref().map(|visc| {
            grad_v /= rho;
            visc.pressure_tensor(pressure, &grad_v) * inv_rho2
        });
        DensityRow {
            density: rho,
            density_long,
            internal_energy,
            temperature,
            pressure,
            pressure_over_rho2: pressure * inv_rho2,
            stress_over_rho2,
        }
    }

    /// Energy mode: temperature and repulsive pressure of owned fluid
    /// particles from the current u (after the closing half kick), so that
    /// output and the next step limit see the corrected state.
    pub fn refresh_temperature(&self, p: &mut Particles<D>) {
        for i in 0..p.n_owned {
            if p.kind[i] != Kind::Fluid {
                continue;
            }
            let rho_star = self.caloric_density_of(p, i);
            let temperature = (p.internal_energy[i] + self.eos.a * rho_star) / self.heat_capacity;
            p.temperature[i] = temperature;
            p.pressure[i] = self.eos.repulsive_pressure(p.density[i], temperature);
        }
    }

    /// C_i = sum_j (m_j/rho_j) W_ij(h) (self term included) and grad C_i =
    /// sum_j (m_j/rho_j) grad_i W_ij(h) of owned fluid particle i, over its
    /// short fluid neighbours in the canonical order (`physics::shifting`).
    /// Reads the densities of pass 1 (ghosts' after its exchange).
    pub fn concentration(&self, p: &Particles<D>, nl: &NeighborList, i: usize) -> (f64, SVector<f64, D>) {
        let h2 = self.short.h * self.short.h;
        let xi = p.position[i];
        let mut c = Shifting::concentration_pair(p.mass[i], p.density[i], self.short.w0());
        let mut grad_c = SVector::<f64, D>::zeros();
        for &j in nl.short(i) {
            let j = j as usize;
            let x_ij = xi - p.position[j];
            let r2 = x_ij.norm_squared();
            if r2 < h2 {
                let r = r2.sqrt();
                c += Shifting::concentration_pair(p.mass[j], p.density[j], self.short.w_inside(r));
                let grad_w = x_ij * self.short.dwdr_over_r_inside(r);
                grad_c += Shifting::gradient_pair(p.mass[j], p.density[j], &grad_w);
            }
        }
        (c, grad_c)
    }

    /// The shifting pass (only with `[shifting]`): the shift dr_i of every
    /// owned particle into `shift` (zero for wall and excluded particles and
    /// at the free surface), from the state of the last force evaluation.
    /// It writes nothing into the particles; `Simulation::step` applies it.
    pub fn shifting_pass(
        &self,
        p: &Particles<D>,
        nl: &NeighborList,
        blocks: &RowBlocks,
        shift: &mut Vec<SVector<f64, D>>,
    ) {
        shift.clear();
        shift.resize(p.n_owned, SVector::zeros());
        let Some(shifting) = &self.shifting else { return };
        assert_eq!(blocks.rows(), p.n_owned, "row blocks of another neighbour list");
        let h = self.short.h;
        // Into the buffer the run keeps, each chunk its own rows (columns.rs);
        // wall and excluded rows keep their zero.
        write_chunks(blocks, &mut shift[..], |rows, part| {
            for (k, i) in rows.enumerate() {
                if p.kind[i] == Kind::Fluid {
                    let (c, grad_c) = self.concentration(p, nl, i);
                    part[k] = shifting.shift(h, c, &grad_c);
                }
            }
        });
    }

    /// Pass 2 (only with conduction): the heat flux Q_i / rho_i^2.
    pub fn heat_flux_pass(&self, p: &mut Particles<D>, nl: &NeighborList, blocks: &RowBlocks) {
        assert_eq!(blocks.rows(), p.n_owned, "row blocks of another neighbour list");
        let Some(cond) = &self.conduction else { return };
        let h2 = self.short.h * self.short.h;
        // Each chunk of rows is written in place by the thread that takes it
        // (columns.rs, `write_chunks` say why).
        let mut column = std::mem::take(&mut p.heat_flux_over_rho2);
        let read: &Particles<D> = p;
        let row = |i: usize| {
            let xi = read.position[i];
            let mut q = SVector::<f64, D>::zeros();
            for &j in nl.short(i) {
                let j = j as usize;
                let x_ij = xi - read.position[j];
                let r2 = x_ij.norm_squared();
                if r2 >= h2 {
                    continue;
                }
                let grad_w = x_ij * self.short.dwdr_over_r_inside(r2.sqrt());
                q += Conduction::flux_pair(
                    read.mass[j],
                    read.density[i],
                    read.density[j],
                    read.temperature[i],
                    read.temperature[j],
                    &grad_w,
                );
            }
            let rho = read.density[i];
            q * (-cond.kappa / (rho * rho))
        };
        write_chunks(blocks, &mut column[..read.n_owned], |rows, part| {
            for (k, i) in rows.enumerate() {
                if read.kind[i] == Kind::Fluid {
                    part[k] = row(i);
                }
            }
        });
        p.heat_flux_over_rho2 = column;
    }

    /// The attraction's sums of every row (pass 3's first part), each pair
    /// once (`Attraction::row_sums` with `plan`, made for `nl` and `blocks`);
    /// empty without the attraction. Apart from `force_pass` so that a run
    /// can time it: the scaling model prices its pairs apart from the
    /// entries the other passes visit (docs/scaling.md). Into `sums`, whose
    /// memory a run reuses.
    pub fn attraction_sums(
        &self,
        p: &Particles<D>,
        nl: &NeighborList,
        blocks: &RowBlocks,
        plan: &PairOncePlan,
        sums: &mut Vec<(SVector<f64, D>, f64)>,
    ) {
        match (&self.attraction, &self.long) {
            (Some(_), Some(long)) => {
                assert_eq!(plan.blocks.len(), blocks.threads(), "a plan of other row blocks");
                if self.energy_mode() {
                    Attraction::row_sums::<D, true>(long, nl, plan, blocks, p, sums)
                } else {
                    Attraction::row_sums::<D, false>(long, nl, plan, blocks, p, sums)
                }
            }
            _ => sums.clear(),
        }
    }

    /// Pass 3: accelerations and du/dt of owned fluid particles from every
    /// active effect. Wall particles get none (they are fixed).
    ///
    /// The short part of a row is visited once for every effect (pressure,
    /// viscous stress, beta viscosity, conduction, anti-clumping); the
    /// attraction's sums come from `Physics::attraction_sums`, computed
    /// before over the whole row (empty without the attraction).
    /// `clock` keys the pair noise (unused without it).
    pub fn force_pass(
        &self,
        p: &mut Particles<D>,
        nl: &NeighborList,
        blocks: &RowBlocks,
        attraction_sums: &[(SVector<f64, D>, f64)],
        clock: NoiseClock,
    ) {
        assert_eq!(blocks.rows(), p.n_owned, "row blocks of another neighbour list");
        // Two monomorphised rows: isothermal runs skip every du/dt term.
        let uniform_mass = p.uniform_mass();
        if self.attraction.is_some() {
            assert_eq!(attraction_sums.len(), p.n_owned, "attraction sums of another list");
        }
        // Each chunk of rows is written in place by the thread that takes it
        // (columns.rs, `write_chunks` say why).
        let mut columns = ForceColumns::take_from(p);
        let read: &Particles<D> = p;
        let energy_mode = self.energy_mode();
        write_chunks(blocks, columns.rows(read.n_owned), |rows, (acc, du)| {
            for (k, i) in rows.enumerate() {
                (acc[k], du[k]) = if energy_mode {
                    self.force_row::<true>(read, nl, i, clock, uniform_mass, attraction_sums)
                } else {
                    self.force_row::<false>(read, nl, i, clock, uniform_mass, attraction_sums)
                };
            }
        });
        columns.put_back(p);
    }

    /// Pass 3 for owned particle i: (acceleration, du/dt); zero for a wall
    /// or excluded particle. `attraction_sums`: every row's attraction sums
    /// (`Attraction::row_sums`), empty without the attraction.
    fn force_row<const ENERGY: bool>(
        &self,
        p: &Particles<D>,
        nl: &NeighborList,
        i: usize,
        clock: NoiseClock,
        uniform_mass: Option<f64>,
        attraction_sums: &[(SVector<f64, D>, f64)],
    ) -> (SVector<f64, D>, f64) {
        if p.kind[i] != Kind::Fluid {
            return (SVector::zeros(), 0.0);
        }
        let h = self.short.h;
        let noise = self.pair_noise.map(|n| (n, n.random_scale(clock)));
        let xi = p.position[i];
        let vi = p.velocity[i];
        let mut acc = SVector::<f64, D>::zeros();
        let mut du = 0.0;
        // Core forces are per unit mass of i.
        let inv_mass_i = 1.0 / p.mass[i];
        for_each_within(p, xi, nl.short(i), &self.short, |j, x_ij, r2, r, dwdr_over_r| {
            let m_j = uniform_mass.unwrap_or_else(|| p.mass[j]);
            let v_ij = vi - p.velocity[j];
            let grad_w = x_ij * dwdr_over_r;
            let pi_ij = match &self.artificial_viscosity {
                Some(av) => av.pair(h, &v_ij, &x_ij, r2, p.density[i], p.density[j]),
                None => 0.0,
            };
            let (a_pair, du_pair) = if self.viscosity.is_some() {
                pressure::tensor_pair(&p.stress_over_rho2[i], &p.stress_over_rho2[j], pi_ij, &v_ij, &grad_w)
            } else {
                pressure::isotropic_pair(p.pressure_over_rho2[i], p.pressure_over_rho2[j], pi_ij, &v_ij, &grad_w)
            };
            acc += a_pair * m_j;
            if ENERGY {
                du += du_pair * m_j;
                if self.conduction.is_some() {
                    du += m_j * Conduction::heating_pair(&p.heat_flux_over_rho2[i], &p.heat_flux_over_rho2[j], &grad_w);
                }
            }
            if let Some(ac) = &self.anti_clumping {
                acc += ac.core.force(&x_ij, r2) * inv_mass_i;
            }
            if let Some((noise, scale)) = &noise {
                let xi = noise.pair_random(clock.step, p.id[i], p.id[j]);
                acc += noise.pair_force(h, *scale, xi, &x_ij, &v_ij, r) * inv_mass_i;
            }
        });
        // The attraction's sums, sum m_j grad W(H) and sum m_j v_ij . grad W(H),
        // scaled by 2a and -a once here (attraction.rs).
        if let (Some(attr), Some((attract, attract_work))) = (&self.attraction, attraction_sums.get(i)) {
            let (a_sum, du_sum) = attr.sums(attract, *attract_work);
            acc += a_sum;
            if ENERGY {
                du += du_sum;
            }
        }
        if let Some(wall) = &self.wall {
            wall_accelerate(wall, p, nl, i, inv_mass_i, &mut acc);
        }
        if let Some(g) = &self.gravity {
            g.accelerate(&mut acc);
        }
        (acc, du)
    }
}

/// What pass 1 computes for one owned fluid particle.
struct DensityRow<const D: usize> {
    density: f64,
    /// rhoL, when rho* = rhoL needs it.
    density_long: Option<f64>,
    internal_energy: f64,
    temperature: f64,
    pressure: f64,
    pressure_over_rho2: f64,
    /// The pressure tensor over rho^2, with viscosity.
    stress_over_rho2: Option<SMatrix<f64, D, D>>,
}

/// `each(j, x_ij, r^2, r, dW/dr / r)` for the entries j of `list` with
/// r^2 = |x_i - x_j|^2 < h^2 (h of `kernel`), in list order: the pairs of a
/// row's short part that are inside h, without the pairs in the skin. r is
/// `r2.sqrt()` and the last is `kernel.dwdr_over_r_inside(r)`.
///
/// Why in sweeps: a third of the short part in 3D (a fifth in 2D) lies
/// in the skin, at random places in the row, so a branch on r^2 < h^2 in
/// the pair loop is mispredicted for many pairs. The first sweep keeps the
/// indices inside without a branch (a store and a conditional count), the
/// second takes the square roots and kernel gradients of the kept r^2 (loops
/// the compiler turns into vector code, two or four pairs at a time, where
/// one per pair in the pair terms would be scalar), the third runs the pair terms
/// on those only, in the same order: the same terms and sums as testing
/// each pair (a square root is correctly rounded at any width).
#[inline]
fn for_each_within<const D: usize>(
    p: &Particles<D>,
    xi: SVector<f64, D>,
    list: &[u32],
    kernel: &Kernel<D>,
    mut each: impl FnMut(usize, SVector<f64, D>, f64, f64, f64),
) {
    use std::mem::MaybeUninit;
    const BLOCK: usize = 64;
    let radius2 = kernel.h * kernel.h;
    // Not zeroed: a row is often shorter than the scratch, and zeroing it
    // per row was a memset of 2 KB for every row of both passes (3.6 % of a
    // 2D step). Only the first n entries, all written, are read.
    let mut inside = [MaybeUninit::<u32>::uninit(); BLOCK];
    let mut x_inside = [MaybeUninit::<SVector<f64, D>>::uninit(); BLOCK];
    let mut r2_inside = [MaybeUninit::<f64>::uninit(); BLOCK];
    for block in list.chunks(BLOCK) {
        let mut n = 0;
        for &j in block {
            let x_ij = xi - p.position[j as usize];
            let r2 = x_ij.norm_squared();
            inside[n].write(j);
            x_inside[n].write(x_ij);
            r2_inside[n].write(r2);
            n += usize::from(r2 < radius2);
        }
        // SAFETY: entries 0..n were written in this block's first sweep (n
        // counts the writes that were kept, and each kept write was at index n).
        let r2_kept = unsafe { &*(&r2_inside[..n] as *const [MaybeUninit<f64>] as *const [f64]) };
        let (mut r_inside, mut dwdr_inside) = ([0.0f64; BLOCK], [0.0f64; BLOCK]);
        let (r_kept, dwdr_kept) = (&mut r_inside[..n], &mut dwdr_inside[..n]);
        for (r, r2) in r_kept.iter_mut().zip(r2_kept) {
            *r = r2.sqrt();
        }
        kernel.dwdr_over_r_of_slice(r_kept, dwdr_kept);
        for k in 0..n {
            // SAFETY: as for `r2_kept`.
            let (j, x_ij) = unsafe { (inside[k].assume_init(), x_inside[k].assume_init()) };
            each(j as usize, x_ij, r2_kept[k], r_kept[k], dwdr_kept[k]);
        }
    }
}

/// The wall of the scene: its core, its attraction (a_w, resolved from
/// `wall.contact_angle` by validation) and, for a plane wall, its sheets.
fn wall_of<const D: usize>(scene: &Scene, w: &crate::scene::schema::WallSection) -> Wall<D> {
    let m = &scene.material;
    let core = HooverCore {
        strength: w.strength,
        range: w.range,
    };
    let adhesion = w.a_w.filter(|&a_w| a_w != 0.0).map(|a_w| Adhesion {
        a_w,
        kernel: Kernel::new(m.kernel, m.h_long()),
    });
    let plane = (w.shape == WallShape::Plane)
        .then(|| PlaneWall::new(crate::scene::wall::row_heights(w), w.spacing, m.mass, core, adhesion));
    Wall { core, adhesion, plane }
}

/// Add the wall's acceleration of owned fluid particle i to `acc`: the core
/// of each listed wall particle plus 2 a_w times the summed attraction terms,
/// or the plane wall's normal force at the particle's height. The cores are
/// added one by one, as before the attraction existed, so a repelling-only
/// wall keeps its arithmetic.
#[inline]
fn wall_accelerate<const D: usize>(
    wall: &Wall<D>,
    p: &Particles<D>,
    nl: &NeighborList,
    i: usize,
    inv_mass_i: f64,
    acc: &mut SVector<f64, D>,
) {
    let xi = p.position[i];
    if let Some(plane) = &wall.plane {
        acc[1] += plane.at(xi[1], p.mass[i]).1;
        return;
    }
    let mut attract = SVector::<f64, D>::zeros();
    for &j in nl.walls(i) {
        let j = j as usize;
        let x_ij = xi - p.position[j];
        let r2 = x_ij.norm_squared();
        *acc += wall.core.force(&x_ij, r2) * inv_mass_i;
        if let Some(a) = &wall.adhesion {
            attract += a.gradient_term(p.mass[j], &x_ij, r2);
        }
    }
    if let Some(a) = &wall.adhesion {
        *acc += attract * a.scale();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `for_each_within` visits what a test of every pair visits, in list
    /// order, with the same x_ij and r^2 bits, across its block boundaries.
    #[test]
    fn for_each_within_is_the_tested_pair_loop() {
        let mut p = Particles::<3>::default();
        let mut uniform = crate::test_support::uniform(0x9e37_79b9_7f4a_7c15u64);
        for id in 0..300u64 {
            let x = SVector::<f64, 3>::from_fn(|_, _| uniform(-2.9, 2.9));
            p.push(id, Kind::Fluid, 0, 1.0, x, SVector::zeros(), 0.0);
        }
        let xi = SVector::<f64, 3>::new(0.1, -0.2, 0.05);
        // Every list length around the block size of 64, and one of 299.
        for len in (0..140).chain([299]) {
            let list: Vec<u32> = (1..=len as u32).collect();
            let kernel = Kernel::<3>::new(crate::kernel::KernelShape::Lucy, 2.5);
            let radius2 = 2.5 * 2.5;
            let mut expected = Vec::new();
            for &j in &list {
                let x_ij = xi - p.position[j as usize];
                let r2 = x_ij.norm_squared();
                if r2 < radius2 {
                    expected.push((j as usize, x_ij.map(f64::to_bits), r2.to_bits()));
                }
            }
            let mut seen = Vec::new();
            for_each_within(&p, xi, &list, &kernel, |j, x_ij, r2, r, dwdr_over_r| {
                assert_eq!(r.to_bits(), r2.sqrt().to_bits(), "list of {len}: r of entry {j}");
                let expected = kernel.dwdr_over_r_inside(r);
                assert_eq!(dwdr_over_r.to_bits(), expected.to_bits(), "list of {len}: entry {j}");
                seen.push((j, x_ij.map(f64::to_bits), r2.to_bits()))
            });
            assert_eq!(seen, expected, "list of {len}");
        }
    }
}
