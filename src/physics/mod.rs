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
use crate::neighbors::{Cutoffs, NeighborList};
use crate::particles::{Field, Kind, Particles};
use crate::scene::schema::{CaloricDensityChoice, Scene, WallShape};
use anti_clumping::AntiClumping;
use artificial_viscosity::ArtificialViscosity;
use attraction::Attraction;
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
    /// T = (u + a rho*) / c_v from the evolved u.
    pub fn density_pass(&self, p: &mut Particles<D>, nl: &NeighborList) {
        let need_long = self.needs_long_density();
        let h2 = self.short.h * self.short.h;
        for i in 0..p.n_owned {
            if p.kind[i] != Kind::Fluid {
                continue;
            }
            let xi = p.position[i];
            let vi = p.velocity[i];
            let mut rho = p.mass[i] * self.short.w0();
            // The velocity gradient (viscosity only) shares the loop; it is
            // divided by rho_i once rho_i is known.
            let mut grad_v = SMatrix::<f64, D, D>::zeros();
            let with_gradient = self.viscosity.is_some();
            for &j in nl.short(i) {
                let j = j as usize;
                let x_ij = xi - p.position[j];
                let r2 = x_ij.norm_squared();
                if r2 < h2 {
                    let r = r2.sqrt();
                    rho += p.mass[j] * self.short.w_inside(r);
                    if with_gradient {
                        let grad_w = x_ij * self.short.dwdr_over_r_inside(r);
                        grad_v += Viscosity::gradient_pair(p.mass[j], &(p.velocity[j] - vi), &grad_w);
                    }
                }
            }
            p.density[i] = rho;
            if need_long {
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
                p.density_long[i] = rho_long;
            }
            let rho_star = self.caloric_density_of(p, i);
            let temperature = match self.thermostat {
                Some(t) => {
                    p.internal_energy[i] = self.internal_energy_at(t.temperature, rho_star);
                    t.temperature
                }
                None => (p.internal_energy[i] + self.eos.a * rho_star) / self.heat_capacity,
            };
            p.temperature[i] = temperature;
            let p_s = self.eos.repulsive_pressure(rho, temperature);
            p.pressure[i] = p_s;
            let inv_rho2 = 1.0 / (rho * rho);
            p.pressure_over_rho2[i] = p_s * inv_rho2;
            if let Some(visc) = &self.viscosity {
                grad_v /= rho;
                p.stress_over_rho2[i] = visc.pressure_tensor(p_s, &grad_v) * inv_rho2;
            }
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
    pub fn shifting_pass(&self, p: &Particles<D>, nl: &NeighborList, shift: &mut Vec<SVector<f64, D>>) {
        shift.clear();
        shift.resize(p.n_owned, SVector::zeros());
        let Some(shifting) = &self.shifting else { return };
        let h = self.short.h;
        for (i, dr) in shift.iter_mut().enumerate() {
            if p.kind[i] != Kind::Fluid {
                continue;
            }
            let (c, grad_c) = self.concentration(p, nl, i);
            *dr = shifting.shift(h, c, &grad_c);
        }
    }

    /// Pass 2 (only with conduction): the heat flux Q_i / rho_i^2.
    pub fn heat_flux_pass(&self, p: &mut Particles<D>, nl: &NeighborList) {
        let Some(cond) = &self.conduction else { return };
        let h2 = self.short.h * self.short.h;
        for i in 0..p.n_owned {
            if p.kind[i] != Kind::Fluid {
                continue;
            }
            let xi = p.position[i];
            let mut q = SVector::<f64, D>::zeros();
            for &j in nl.short(i) {
                let j = j as usize;
                let x_ij = xi - p.position[j];
                let r2 = x_ij.norm_squared();
                if r2 >= h2 {
                    continue;
                }
                let grad_w = x_ij * self.short.dwdr_over_r_inside(r2.sqrt());
                q += Conduction::flux_pair(
                    p.mass[j],
                    p.density[i],
                    p.density[j],
                    p.temperature[i],
                    p.temperature[j],
                    &grad_w,
                );
            }
            let rho = p.density[i];
            p.heat_flux_over_rho2[i] = q * (-cond.kappa / (rho * rho));
        }
    }

    /// Pass 3: accelerations and du/dt of owned fluid particles from every
    /// active effect. Wall particles get none (they are fixed).
    ///
    /// The short part of a row is visited once for every effect (pressure,
    /// viscous stress, beta viscosity, conduction, anti-clumping and the
    /// attraction); the attraction alone then visits the long part.
    /// `clock` keys the pair noise (unused without it).
    pub fn force_pass(&self, p: &mut Particles<D>, nl: &NeighborList, clock: NoiseClock) {
        // Two monomorphised loops: isothermal runs skip every du/dt term.
        if self.energy_mode() {
            self.force_loop::<true>(p, nl, clock);
        } else {
            self.force_loop::<false>(p, nl, clock);
        }
    }

    fn force_loop<const ENERGY: bool>(&self, p: &mut Particles<D>, nl: &NeighborList, clock: NoiseClock) {
        let h = self.short.h;
        let h2 = h * h;
        let noise = self.pair_noise.map(|n| (n, n.random_scale(clock)));
        let attraction = match (&self.attraction, &self.long) {
            (Some(a), Some(long)) => Some((a, long, long.h * long.h)),
            _ => None,
        };
        for i in 0..p.n_owned {
            if p.kind[i] != Kind::Fluid {
                p.acceleration[i] = SVector::zeros();
                p.energy_rate[i] = 0.0;
                continue;
            }
            let xi = p.position[i];
            let vi = p.velocity[i];
            let mut acc = SVector::<f64, D>::zeros();
            let mut du = 0.0;
            // The attraction's sums: sum m_j grad W(H) and sum m_j v_ij . grad W(H),
            // scaled by 2a and -a once at the end (attraction.rs).
            let mut attract = SVector::<f64, D>::zeros();
            let mut attract_work = 0.0;
            // Core forces are per unit mass of i.
            let inv_mass_i = 1.0 / p.mass[i];
            for &j in nl.short(i) {
                let j = j as usize;
                let x_ij = xi - p.position[j];
                let r2 = x_ij.norm_squared();
                let m_j = p.mass[j];
                let v_ij = vi - p.velocity[j];
                let r = r2.sqrt();
                if r2 < h2 {
                    let grad_w = x_ij * self.short.dwdr_over_r_inside(r);
                    let pi_ij = match &self.artificial_viscosity {
                        Some(av) => av.pair(h, &v_ij, &x_ij, r2, p.density[i], p.density[j]),
                        None => 0.0,
                    };
                    let (a_pair, du_pair) = if self.viscosity.is_some() {
                        pressure::tensor_pair(&p.stress_over_rho2[i], &p.stress_over_rho2[j], pi_ij, &v_ij, &grad_w)
                    } else {
                        pressure::isotropic_pair(
                            p.pressure_over_rho2[i],
                            p.pressure_over_rho2[j],
                            pi_ij,
                            &v_ij,
                            &grad_w,
                        )
                    };
                    acc += a_pair * m_j;
                    if ENERGY {
                        du += du_pair * m_j;
                        if self.conduction.is_some() {
                            du += m_j
                                * Conduction::heating_pair(
                                    &p.heat_flux_over_rho2[i],
                                    &p.heat_flux_over_rho2[j],
                                    &grad_w,
                                );
                        }
                    }
                    if let Some(ac) = &self.anti_clumping {
                        acc += ac.core.force(&x_ij, r2) * inv_mass_i;
                    }
                    if let Some((noise, scale)) = &noise {
                        let xi = noise.pair_random(clock.step, p.id[i], p.id[j]);
                        acc += noise.pair_force(h, *scale, xi, &x_ij, &v_ij, r) * inv_mass_i;
                    }
                }
                if let Some((_, long, long2)) = attraction {
                    if r2 < long2 {
                        let grad_w = Attraction::gradient_term(long, m_j, &x_ij, r);
                        attract += grad_w;
                        if ENERGY {
                            attract_work += Attraction::work_term(&v_ij, &grad_w);
                        }
                    }
                }
            }
            // Long range: the attraction over the rest of the row.
            if let Some((attr, long, long2)) = attraction {
                for &j in nl.long_only(i) {
                    let j = j as usize;
                    let x_ij = xi - p.position[j];
                    let r2 = x_ij.norm_squared();
                    if r2 >= long2 {
                        continue;
                    }
                    let grad_w = Attraction::gradient_term(long, p.mass[j], &x_ij, r2.sqrt());
                    attract += grad_w;
                    if ENERGY {
                        attract_work += Attraction::work_term(&(vi - p.velocity[j]), &grad_w);
                    }
                }
                let (a_sum, du_sum) = attr.sums(&attract, attract_work);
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
            p.acceleration[i] = acc;
            p.energy_rate[i] = du;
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
