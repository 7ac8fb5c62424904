//! The TOML scene schema. Every struct denies unknown fields; every default is
//! a function here and is listed in docs/user-guide.md. `scene.toml` in the
//! output directory is this struct serialised after defaults are filled in.

use crate::domain::exchange::ExchangeMode;
use crate::kernel::KernelShape;
use serde::{Deserialize, Serialize};

fn default_snapshot_every() -> u64 {
    1000
}
fn default_diagnostics_every() -> u64 {
    10
}
fn default_a() -> f64 {
    2.0
}
fn default_b() -> f64 {
    0.5
}
fn default_one() -> f64 {
    1.0
}
fn default_h() -> f64 {
    2.5
}
fn default_temperature() -> f64 {
    0.4
}
fn default_dt() -> f64 {
    0.01
}
fn default_cfl() -> f64 {
    0.25
}
fn default_spacing() -> f64 {
    0.8
}
fn default_wall_strength() -> f64 {
    1.5
}
fn default_wall_spacing() -> f64 {
    0.4
}
fn default_rows() -> usize {
    2
}
fn default_anti_clumping_range() -> f64 {
    0.7
}
fn default_gravity() -> f64 {
    0.01
}
fn default_liquid() -> String {
    "water".into()
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// 2 or 3.
    pub dimension: usize,
    pub output: Output,
    pub run: Run,
    #[serde(default)]
    pub time: TimeStep,
    #[serde(default)]
    pub material: Material,
    pub domain: Option<DomainBox>,
    #[serde(default)]
    pub decomposition: Decomposition,
    #[serde(default)]
    pub checkpoint: CheckpointSection,
    pub relax: Option<Relax>,
    #[serde(rename = "drop", default)]
    pub drops: Vec<Drop>,
    pub attraction: Option<AttractionSection>,
    pub viscosity: Option<ViscositySection>,
    pub artificial_viscosity: Option<ArtificialViscositySection>,
    pub anti_clumping: Option<AntiClumpingSection>,
    pub wall: Option<WallSection>,
    pub gravity: Option<GravitySection>,
    pub conduction: Option<ConductionSection>,
    pub thermostat: Option<ThermostatSection>,
    pub pair_noise: Option<PairNoiseSection>,
    pub shifting: Option<ShiftingSection>,
    pub units: Option<Units>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Output directory (relative to the working directory).
    pub dir: String,
    /// Steps between snapshots (the first and the last step are always written).
    #[serde(default = "default_snapshot_every")]
    pub snapshot_every: u64,
    /// Steps between rows of diagnostics.csv.
    #[serde(default = "default_diagnostics_every")]
    pub diagnostics_every: u64,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Run {
    /// Number of steps; or give `end_time` (or `units.end`).
    pub steps: Option<u64>,
    /// End time in reduced units.
    pub end_time: Option<f64>,
    /// The run stops when a density reaches this fraction of the pole 1/b
    /// (default 0.99; docs/model.md §22 allows a scene policy).
    #[serde(default = "default_density_limit")]
    pub density_limit: f64,
    /// The most particles (drops and wall, as estimated before any is made)
    /// the scene may have: a guard against a typo such as a diameter of 1e6.
    #[serde(default = "default_max_particles")]
    pub max_particles: u64,
}

fn default_density_limit() -> f64 {
    0.99
}

/// Default of `run.max_particles`: a guard against a typo such as a
/// diameter of 1e6 (each rank builds only its id block of the initial state).
pub fn default_max_particles() -> u64 {
    10_000_000
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TimeStepMode {
    Fixed,
    Adaptive,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TimeStep {
    #[serde(default = "default_time_mode")]
    pub mode: TimeStepMode,
    /// The fixed step, or the first step in adaptive mode.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Cap of the adaptive step (default: no cap beyond the stability limits).
    pub dt_max: Option<f64>,
    /// Courant number C of dt <= C h_e / (c + |v|max).
    #[serde(default = "default_cfl")]
    pub cfl: f64,
}

fn default_time_mode() -> TimeStepMode {
    TimeStepMode::Adaptive
}

impl Default for TimeStep {
    fn default() -> Self {
        Self {
            mode: TimeStepMode::Adaptive,
            dt: default_dt(),
            dt_max: None,
            cfl: default_cfl(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CaloricDensityChoice {
    Short,
    Long,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    #[serde(default = "default_a")]
    pub a: f64,
    #[serde(default = "default_b")]
    pub b: f64,
    #[serde(default = "default_one")]
    pub k: f64,
    /// Particle mass m.
    #[serde(default = "default_one")]
    pub mass: f64,
    /// Short smoothing length h (kernel support).
    #[serde(default = "default_h")]
    pub h: f64,
    /// Long smoothing length H of the attraction (default 2h).
    pub h_long: Option<f64>,
    /// Initial (and thermostat) temperature T0.
    #[serde(default = "default_temperature")]
    pub temperature: f64,
    /// Density rho* of the caloric EOS u = c_v T - a rho*: "short" (paper) or "long".
    #[serde(default = "default_caloric")]
    pub caloric_density: CaloricDensityChoice,
    /// Kernel shape of both kernels: "lucy" (the paper) or "wendland" (C2).
    #[serde(default)]
    pub kernel: KernelShape,
    /// The continued EOS (docs/model.md §3): above this fraction of the pole
    /// 1/b the repulsive factor 1/(1 - b rho) continues linearly (value and
    /// slope matched), so the pole cannot be reached. Absent: the paper's EOS.
    pub continued_above: Option<f64>,
}

fn default_caloric() -> CaloricDensityChoice {
    CaloricDensityChoice::Short
}

impl Default for Material {
    fn default() -> Self {
        Self {
            a: default_a(),
            b: default_b(),
            k: default_one(),
            mass: default_one(),
            h: default_h(),
            h_long: None,
            temperature: default_temperature(),
            caloric_density: default_caloric(),
            kernel: KernelShape::Lucy,
            continued_above: None,
        }
    }
}

impl Material {
    pub fn h_long(&self) -> f64 {
        self.h_long.unwrap_or(2.0 * self.h)
    }
}

/// The axis the domain is cut along.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// The scene's name of the axis of index `index` (0, 1, 2), as the log writes it.
    pub fn name_of(index: usize) -> &'static str {
        ["x", "y", "z"][index]
    }
}

fn default_rebalance_every() -> u64 {
    100
}
fn default_skin() -> f64 {
    0.4
}
fn default_threads() -> usize {
    1
}

/// How the particles are shared among ranks and how often lists are rebuilt.
/// None of it changes the results (the determinism contract), only the speed.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Decomposition {
    /// Slabs are cut across this axis (default "x").
    #[serde(default = "default_split_axis")]
    pub split_axis: Axis,
    /// Slabs on two axes: the ranks are cut into columns across
    /// `split_axis`, and each column into this many slabs of its own across
    /// `second_axis` (default 1: plain slabs, one column per rank; 0: the
    /// most nearly square grid the rank count allows). It must divide the
    /// rank count.
    #[serde(default = "default_slabs_per_column")]
    pub slabs_per_column: usize,
    /// The axis a column's slabs are cut across (default: z in 3D, or x
    /// when the columns are cut across z; the other axis in 2D).
    #[serde(default)]
    pub second_axis: Option<Axis>,
    /// Move the slab faces every this many steps to even out the work
    /// (neighbour pairs per rank); 0 never moves them after the start.
    #[serde(default = "default_rebalance_every")]
    pub rebalance_every: u64,
    /// Neighbour-list skin: lists hold pairs within cutoff + skin and are
    /// rebuilt when a particle has moved skin/2 (0: rebuilt every step).
    #[serde(default = "default_skin")]
    pub skin: f64,
    /// Threads per rank for the neighbour build and the passes (default 1,
    /// one rank per core; `dropmpi --threads N` sets it). Every thread count
    /// gives the same bits.
    #[serde(default = "default_threads")]
    pub threads: usize,
    /// How ghosts and migrating particles travel: "partners" (default: point
    /// to point with the ranks whose slabs are within the halo width) or
    /// "all_to_all" (one all-to-all over every rank each time). The same
    /// bits either way.
    #[serde(default)]
    pub exchange: ExchangeMode,
}

/// `[checkpoint]`: when to write `checkpoint.h5` in the output directory
/// (also on SIGTERM, then stop, and on SIGUSR1, then go on).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointSection {
    /// Every this many steps (0: not by steps).
    #[serde(default)]
    pub every_steps: u64,
    /// Every this many minutes of wall-clock time (0: not by time).
    #[serde(default)]
    pub every_minutes: f64,
}

fn default_split_axis() -> Axis {
    Axis::X
}
fn default_slabs_per_column() -> usize {
    1
}

impl Decomposition {
    /// The axis a column's slabs are cut across in a `d`-dimensional scene.
    pub fn second_axis_index(&self, d: usize) -> usize {
        let split = self.split_axis.index();
        match self.second_axis {
            Some(a) => a.index(),
            None if d == 2 => 1 - split.min(1),
            None if split == 2 => 0,
            None => 2,
        }
    }
}

impl Default for Decomposition {
    fn default() -> Self {
        Self {
            split_axis: default_split_axis(),
            slabs_per_column: default_slabs_per_column(),
            second_axis: None,
            rebalance_every: default_rebalance_every(),
            skin: default_skin(),
            threads: default_threads(),
            exchange: ExchangeMode::default(),
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DomainBox {
    /// Lower corner (D values). A fluid particle outside the box stops the
    /// run, or is excluded from it (`escape`).
    pub min: Vec<f64>,
    /// Upper corner (D values).
    pub max: Vec<f64>,
    /// What a fluid particle leaving the box does: "stop" the run (exit 3),
    /// or "exclude" it (frozen where it left, kind 2, interacting with
    /// nothing; one warning line each).
    #[serde(default)]
    pub escape: Escape,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Escape {
    #[default]
    Stop,
    Exclude,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Relax {
    /// Steps of relaxation of each drop alone in vacuum (isothermal at T0).
    pub steps: u64,
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Fraction of the velocity removed every relaxation step (default 0.01):
    /// relaxation keeps only positions, and the damping stops a large block's
    /// collapse from building up inertia that focuses into the density pole.
    #[serde(default = "default_relax_damping")]
    pub damping: f64,
    /// A directory where relaxed drops are stored and read back (bit for
    /// bit), keyed by everything that enters the relaxation: scans and
    /// repeated runs of one drop relax it once. Not set: no cache.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cache_dir: Option<String>,
}

fn default_relax_damping() -> f64 {
    0.01
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// A lattice block of n[0] x n[1] (x n[2]) particles.
    Block,
    /// Lattice points inside a disk (2D) or ball (3D) of the given diameter.
    Disk,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// Centre of mass at `center`.
    Center,
    /// Left of nothing: right of the previous drop along x, `gap` between
    /// the facing particles; y (and z) of the centre of mass from `center`.
    TouchPrevious,
    /// Above the wall: lowest particle `gap` above the wall's top row; x (and z) from `center`.
    OnWall,
}

fn default_placement() -> Placement {
    Placement::Center
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Drop {
    pub shape: Shape,
    /// Particles per axis (block only).
    pub n: Option<Vec<usize>>,
    /// Diameter in reduced units (disk only).
    pub diameter: Option<f64>,
    /// Square (cubic) lattice spacing.
    #[serde(default = "default_spacing")]
    pub spacing: f64,
    /// Where the drop goes (D values); see `place`.
    pub center: Vec<f64>,
    /// Initial velocity (D values, default zero). With `[units]` the first
    /// drop's velocity comes from the Weber-number match and must not be set.
    pub velocity: Option<Vec<f64>>,
    #[serde(default = "default_placement")]
    pub place: Placement,
    /// Gap for `touch_previous` (default: spacing) and `on_wall` (default: the wall's range).
    pub gap: Option<f64>,
    /// After relaxation, stretch the drop by this factor along x and shrink
    /// it along the other axes so that its area (volume) is kept: a mode-2
    /// deformation for oscillation studies (default 1: unchanged).
    #[serde(default = "default_one")]
    pub stretch: f64,
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AttractionSection {}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ViscositySection {
    /// Shear viscosity eta; or give `kinematic`.
    pub shear: Option<f64>,
    /// Kinematic viscosity nu: eta = rho_liquid(T0) nu.
    pub kinematic: Option<f64>,
    /// Bulk viscosity eta_v (default 0).
    #[serde(default)]
    pub bulk: f64,
}

impl ViscositySection {
    /// The shear (dynamic) viscosity eta: `shear`, or `kinematic` times the
    /// liquid's density (0 with neither).
    pub fn dynamic_shear(&self, rho_liquid: f64) -> f64 {
        self.shear.unwrap_or_else(|| self.kinematic.unwrap_or(0.0) * rho_liquid)
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ArtificialViscositySection {
    #[serde(default = "default_one")]
    pub beta: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AntiClumpingSection {
    #[serde(default = "default_wall_strength")]
    pub strength: f64,
    #[serde(default = "default_anti_clumping_range")]
    pub range: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BarrierCheck {
    /// Refuse a scene whose wall barrier is below the largest kinetic energy per particle.
    Refuse,
    /// Only warn (the run still stops if a particle gets behind the wall).
    Warn,
}

fn default_barrier_check() -> BarrierCheck {
    BarrierCheck::Refuse
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WallSection {
    /// Core strength c_r.
    #[serde(default = "default_wall_strength")]
    pub strength: f64,
    /// Core range sigma.
    #[serde(default = "default_one")]
    pub range: f64,
    /// Spacing of the wall particles along a row (rows are half of it apart,
    /// see scene/wall.rs ROW_GAP_FRACTION).
    #[serde(default = "default_wall_spacing")]
    pub spacing: f64,
    /// Number of staggered rows.
    #[serde(default = "default_rows")]
    pub rows: usize,
    /// Height of the top row (the wall surface).
    #[serde(default)]
    pub y: f64,
    /// Extent along x: [min, max].
    pub x: Vec<f64>,
    /// Extent along z (3D only): [min, max].
    pub z: Option<Vec<f64>>,
    #[serde(default = "default_barrier_check")]
    pub barrier_check: BarrierCheck,
    /// "particles" (staggered rows of fixed particles, the paper's wall) or
    /// "plane" (the same rows smeared into uniform sheets: the force depends on
    /// the distance to the wall only, so the wall has no corrugation).
    #[serde(default)]
    pub shape: WallShape,
    /// Wall attraction (adhesion) a_w: dv_i/dt += 2 a_w sum_w m_w grad_i W(r_iw, H)
    /// (physics/wall.rs). Absent or 0: the wall only repels. With
    /// `contact_angle` it is derived and may be given only with the derived value.
    pub a_w: Option<f64>,
    /// Static contact angle (degrees) the wall should give: a_w is interpolated
    /// from the calibration table (src/scene/contact_angle.csv) of this model
    /// variant and wall.
    pub contact_angle: Option<f64>,
    /// The run log warns when the film of the liquid on the wall thins below
    /// this many H (the attraction's range): at about H it ruptures by the
    /// model's own van der Waals thin-film instability (docs/model.md). 0 turns
    /// the warning off.
    #[serde(default = "default_film_warning")]
    pub film_warning: f64,
}

fn default_film_warning() -> f64 {
    2.0
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum WallShape {
    #[default]
    Particles,
    Plane,
}

impl WallShape {
    pub fn name(self) -> &'static str {
        match self {
            WallShape::Particles => "particles",
            WallShape::Plane => "plane",
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GravitySection {
    /// Acceleration along -y. With `[units]` it comes from the Bond-number match.
    pub g: Option<f64>,
    /// Tilt of the wall in degrees (0 to 90): gravity acts along
    /// (sin, -cos) of this angle in the x-y plane, as on a wall inclined
    /// downhill towards +x. 90 leaves a pure body force along +x.
    #[serde(default)]
    pub incline: f64,
}

impl GravitySection {
    pub fn g(&self) -> f64 {
        self.g.unwrap_or_else(default_gravity)
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ConductionSection {
    #[serde(default = "default_one")]
    pub kappa: f64,
}

/// `[pair_noise]`: the kinetic thermostat of physics/pair_noise.rs.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PairNoiseSection {
    /// Kinetic temperature k T_n of the particles' own motion.
    pub temperature: f64,
    /// Friction gamma of the pair (sigma^2 = 2 gamma k T_n).
    #[serde(default = "default_noise_friction")]
    pub friction: f64,
    /// Seed of the counter-based generator.
    #[serde(default = "default_one_u64")]
    pub seed: u64,
}

fn default_noise_friction() -> f64 {
    0.1
}

fn default_one_u64() -> u64 {
    1
}

/// `[shifting]`: the Fickian particle shifting of physics/shifting.rs
/// (docs/model.md §27). Not conservative: it moves particles without a force.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ShiftingSection {
    /// A, dimensionless: every step each particle moves by -A h^2 grad C
    /// (0 < A <= 0.5; default 0.001).
    #[serde(default = "default_shifting_coefficient")]
    pub coefficient: f64,
    /// The largest shift per step as a fraction of h (0 < f <= 0.5; default 0.05).
    #[serde(default = "default_shifting_max_fraction")]
    pub max_fraction: f64,
    /// Particles whose concentration C is below this are at the free surface
    /// and not shifted (the bulk has C about 1; 0 < value <= 1; default 0.9).
    #[serde(default = "default_shifting_surface")]
    pub surface: f64,
}

fn default_shifting_coefficient() -> f64 {
    0.001
}

fn default_shifting_max_fraction() -> f64 {
    0.05
}

fn default_shifting_surface() -> f64 {
    0.9
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ThermostatSection {
    /// Held temperature (default: material.temperature).
    pub temperature: Option<f64>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Units {
    /// The physical liquid whose properties are the defaults: "water".
    #[serde(default = "default_liquid")]
    pub liquid: String,
    /// Physical quantities as "value unit" strings.
    pub density: Option<String>,
    pub surface_tension: Option<String>,
    pub kinematic_viscosity: Option<String>,
    pub gravity: Option<String>,
    /// Diameter of the first drop, e.g. "2.8 mm".
    pub diameter: String,
    /// Impact speed of the first drop, e.g. "0.8 m/s".
    pub speed: String,
    /// Simulated time, e.g. "56 ms" (sets run.end_time).
    pub end: Option<String>,
    /// The model's surface tension in reduced units; default from the shipped table.
    pub model_surface_tension: Option<f64>,
}
