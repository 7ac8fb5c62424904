//! Property tests (issue 6, fuzzing), run in-process through the library with
//! a serial domain:
//!
//! - generated valid scenes (2D and 3D, a few hundred particles, random
//!   effects, fixed or adaptive time, placements) run 50 steps: a run may
//!   end in a `RunError`, never in a panic;
//! - mutated scenes (a value made negative, zero, NaN, infinite, huge, of
//!   the wrong type or length; a key removed or added; the text cut short or
//!   replaced by random bytes; odd `--set` paths) go through `scene::parse`,
//!   `validate` and `run::check_initial_state`: Err or Ok, never a panic,
//!   never an absurd value accepted; a small accepted scene is also run.
//!
//! Fixed seeds and case counts, no persistence files: every run of this
//! binary tries the same cases. Each test prints how its cases ended
//! (`cargo test --release --test scene fuzz:: -- --nocapture`).

// As in the library: `!(x > 0.0)` is also true for NaN, on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use dropmpi::domain::Domain;
use dropmpi::physics::eos::VdwEos;
use dropmpi::scene::schema::Scene;
use dropmpi::scene::{self, validate};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Mutex, Once};
use std::time::{Duration, Instant};

use crate::support;
use crate::support::solver::{self, RunError, RunSummary};

// ---------------------------------------------------------------------------
// harness: fixed seeds, outcome counts, a watchdog against hangs
// ---------------------------------------------------------------------------

/// The tests of this binary take turns: HDF5 is not thread-safe, and the
/// snapshot writer calls the C library directly (H5Dwrite), past the hdf5
/// crate's lock; two runs writing files at once crash it.
static SERIAL: Mutex<()> = Mutex::new(());

fn runner(cases: u32, seed: u64) -> TestRunner {
    TestRunner::new(Config {
        cases,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(seed),
        max_shrink_iters: 200,
        max_shrink_time: 60_000,
        ..Config::default()
    })
}

/// The case running now and since when: a case that takes longer than
/// WATCHDOG seconds is a hang (or an absurd amount of work): the watchdog
/// prints its scene and aborts the test binary rather than letting CI hang.
static CURRENT: Mutex<Option<(Instant, String)>> = Mutex::new(None);
const WATCHDOG: Duration = Duration::from_secs(60);

fn start_watchdog() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        std::thread::spawn(|| loop {
            std::thread::sleep(Duration::from_millis(500));
            let guard = CURRENT.lock().unwrap_or_else(|e| e.into_inner());
            if let Some((since, what)) = guard.as_ref() {
                if since.elapsed() > WATCHDOG {
                    eprintln!("fuzz watchdog: a case ran for more than {WATCHDOG:?}:\n{what}");
                    std::process::abort();
                }
            }
        });
    });
}

fn begin(what: &str) {
    *CURRENT.lock().unwrap_or_else(|e| e.into_inner()) = Some((Instant::now(), what.to_string()));
}

fn end() {
    *CURRENT.lock().unwrap_or_else(|e| e.into_inner()) = None;
}

/// Run `f`, turning a panic into a test failure that shows `context`.
fn no_panic<T>(context: &str, f: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    begin(context);
    let out = catch_unwind(AssertUnwindSafe(f));
    end();
    out.map_err(|e| {
        let what = e
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        TestCaseError::fail(format!("panicked: {what}\n--- case ---\n{context}"))
    })
}

#[derive(Default)]
struct Tally(Mutex<BTreeMap<String, usize>>);

impl Tally {
    fn add(&self, outcome: &str) {
        *self.0.lock().unwrap().entry(outcome.to_string()).or_default() += 1;
    }
    fn report(&self, label: &str, started: Instant) {
        let map = self.0.lock().unwrap();
        let total: usize = map.values().sum();
        println!("{label}: {total} cases in {:.1} s", started.elapsed().as_secs_f64());
        for (k, v) in map.iter() {
            println!("  {v:5}  {k}");
        }
    }
}

/// The first word of a run's outcome.
fn outcome_of(result: &Result<RunSummary, RunError>) -> String {
    match result {
        Ok(_) => "ran: finished".into(),
        Err(RunError::Unstable(m)) => {
            // "... at step S: particle P: QUANTITY ...": which check stopped it.
            let quantity = m
                .split("particle ")
                .nth(1)
                .and_then(|rest| rest.split(": ").nth(1))
                .and_then(|q| q.split_whitespace().next())
                .unwrap_or("?");
            format!("ran: unstable (exit 3), {quantity}")
        }
        Err(RunError::Scene(e)) => format!("ran: initial state refused ({})", e.key),
        Err(RunError::Io(_)) => "ran: output error".into(),
        Err(RunError::Stopped(_)) => "ran: stopped".into(),
    }
}

// ---------------------------------------------------------------------------
// valid scenes
// ---------------------------------------------------------------------------

const EOS: VdwEos = VdwEos {
    a: 2.0,
    b: 0.5,
    k: 1.0,
    continued_above: None,
};

#[derive(Clone, Debug)]
struct DropSpec {
    disk: bool,
    /// Block: particles per axis; disk: diameter in spacings (first entry).
    size: [f64; 3],
    velocity: Option<[f64; 3]>,
    /// 0 center, 1 touch_previous (not drop 0), 2 on_wall (needs a wall).
    place: u8,
    gap: Option<f64>,
}

#[derive(Clone, Debug)]
struct WallSpec {
    strength: f64,
    range: f64,
    spacing: f64,
    rows: u64,
    warn: bool,
}

#[derive(Clone, Debug)]
struct Effects {
    attraction: bool,
    /// (0 shear | 1 kinematic | 2 neither, value, bulk).
    viscosity: Option<(u8, f64, f64)>,
    beta: Option<f64>,
    /// (strength, range as a fraction of min(h, 1)).
    anti_clumping: Option<(f64, f64)>,
    wall: Option<WallSpec>,
    gravity: Option<Option<f64>>,
    conduction: Option<f64>,
    thermostat: Option<Option<f64>>,
}

#[derive(Clone, Debug)]
struct Spec {
    dimension: usize,
    temperature: f64,
    h: f64,
    h_long: Option<f64>,
    /// Where in the liquid spacing window the drops' spacing lies (0..1).
    spacing_at: f64,
    drops: Vec<DropSpec>,
    effects: Effects,
    fixed: bool,
    /// Fixed: fraction of the stability limit; adaptive: the first dt.
    dt: f64,
    dt_max: Option<f64>,
    cfl: f64,
    relax: Option<(u64, f64)>,
    skin: f64,
    split: u8,
    rebalance: u64,
    snapshot_every: u64,
    diagnostics_every: u64,
    checkpoint_every: u64,
    domain: Option<bool>,
}

fn drop_spec(dimension: usize) -> impl Strategy<Value = DropSpec> {
    let (lo, hi) = if dimension == 2 { (3.0, 14.0) } else { (3.0, 6.0) };
    (
        any::<bool>(),
        [lo..hi, lo..hi, lo..hi],
        proptest::option::of([-0.3..0.3f64, -0.3..0.3f64, -0.3..0.3f64]),
        0u8..3,
        proptest::option::of(0.0..2.0f64),
    )
        .prop_map(|(disk, size, velocity, place, gap)| DropSpec {
            disk,
            size,
            velocity,
            place,
            gap,
        })
}

fn effects() -> impl Strategy<Value = Effects> {
    let wall = (1.5..25.0f64, 0.6..1.2f64, 0.3..0.5f64, 1u64..4, any::<bool>()).prop_map(
        |(strength, range, spacing, rows, warn)| WallSpec {
            strength,
            range,
            spacing,
            rows,
            warn,
        },
    );
    use proptest::option::of;
    (
        any::<bool>(),
        of((0u8..3, 0.0..0.5f64, 0.0..0.3f64)),
        of(0.0..2.0f64),
        of((0.0..3.0f64, 0.3..1.0f64)),
        of(wall),
        of(of(0.0..0.05f64)),
        of(0.0..2.0f64),
        of(of(0.3..0.6f64)),
    )
        .prop_map(
            |(attraction, viscosity, beta, anti_clumping, wall, gravity, conduction, thermostat)| Effects {
                attraction,
                viscosity,
                beta,
                anti_clumping,
                wall,
                gravity,
                conduction: if thermostat.is_some() { None } else { conduction },
                thermostat,
            },
        )
}

fn spec() -> impl Strategy<Value = Spec> {
    // One case in five is 3D.
    prop_oneof![4 => Just(2usize), 1 => Just(3usize)].prop_flat_map(|dimension| {
        (
            (
                Just(dimension),
                0.3..0.6f64,
                2.0..3.5f64,
                proptest::option::of(1.5..2.5f64),
                0.1..0.9f64,
                proptest::collection::vec(drop_spec(dimension), 1..3),
                effects(),
            ),
            (
                any::<bool>(),
                0.3..1.0f64,
                proptest::option::of(0.005..0.05f64),
                0.1..1.0f64,
                proptest::option::of((0u64..15, 0.0..0.2f64)),
            ),
            (
                0.0..1.0f64,
                0u8..3,
                0u64..60,
                1u64..60,
                1u64..60,
                prop_oneof![Just(0u64), 5u64..40],
                proptest::option::of(any::<bool>()),
            ),
        )
            .prop_map(
                |(
                    (dimension, temperature, h, h_long, spacing_at, drops, effects),
                    (fixed, dt, dt_max, cfl, relax),
                    (skin, split, rebalance, snapshot_every, diagnostics_every, checkpoint_every, domain),
                )| Spec {
                    dimension,
                    temperature,
                    h,
                    h_long: h_long.map(|f| f * h),
                    spacing_at,
                    drops,
                    effects,
                    fixed,
                    dt,
                    dt_max,
                    cfl,
                    relax,
                    skin,
                    split,
                    rebalance,
                    snapshot_every,
                    diagnostics_every,
                    checkpoint_every,
                    domain,
                },
            )
    })
}

fn float(x: f64) -> toml::Value {
    toml::Value::Float(x)
}

fn floats(x: &[f64]) -> toml::Value {
    toml::Value::Array(x.iter().map(|&v| float(v)).collect())
}

fn int(x: u64) -> toml::Value {
    toml::Value::Integer(x as i64)
}

fn text(x: &str) -> toml::Value {
    toml::Value::String(x.into())
}

fn table(pairs: Vec<(&str, toml::Value)>) -> toml::Value {
    toml::Value::Table(pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
}

/// The scene of a spec, as a TOML table (valid by construction).
fn scene_table(spec: &Spec, steps: u64) -> toml::Table {
    let d = spec.dimension;
    let (lo, hi) = validate::liquid_spacing_window(
        d,
        &EOS,
        spec.temperature,
        spec.h,
        1.0,
        dropmpi::kernel::KernelShape::Lucy,
    )
    .expect("a liquid window");
    let spacing = lo + (hi - lo) * spec.spacing_at;
    let mut t = toml::Table::new();
    t.insert("dimension".into(), int(d as u64));
    t.insert(
        "output".into(),
        table(vec![
            ("dir", text("out/fuzz")),
            ("snapshot_every", int(spec.snapshot_every)),
            ("diagnostics_every", int(spec.diagnostics_every)),
        ]),
    );
    t.insert("run".into(), table(vec![("steps", int(steps))]));
    let mut material = vec![("h", float(spec.h)), ("temperature", float(spec.temperature))];
    if let Some(hl) = spec.h_long {
        material.push(("h_long", float(hl)));
    }
    t.insert("material".into(), table(material));
    // Half-sizes of the drops, for the wall's place and extent.
    let half = |dr: &DropSpec| -> f64 {
        if dr.disk {
            0.5 * dr.size[0] * spacing
        } else {
            0.5 * (dr.size[..d].iter().map(|n| n.floor()).fold(0.0, f64::max) - 1.0) * spacing
        }
    };
    let largest = spec.drops.iter().map(half).fold(0.0, f64::max);
    let width: f64 = spec.drops.iter().map(|dr| 2.0 * half(dr) + 3.0).sum();
    let wall = spec.effects.wall.as_ref();
    let mut drops = Vec::new();
    let mut x_next = 0.0;
    for (k, dr) in spec.drops.iter().enumerate() {
        let mut entry = toml::Table::new();
        if dr.disk {
            entry.insert("shape".into(), text("disk"));
            entry.insert("diameter".into(), float(dr.size[0] * spacing));
        } else {
            entry.insert("shape".into(), text("block"));
            let n: Vec<toml::Value> = dr.size[..d].iter().map(|&n| int(n.floor() as u64)).collect();
            entry.insert("n".into(), toml::Value::Array(n));
        }
        entry.insert("spacing".into(), float(spacing));
        let r = half(dr);
        let place = match dr.place {
            1 if k > 0 => "touch_previous",
            2 if wall.is_some() => "on_wall",
            _ => "center",
        };
        let mut center = vec![0.0; d];
        if k > 0 && place != "touch_previous" {
            // Beside the previous drops, apart.
            center[0] = x_next + r + 1.5;
        }
        x_next = center[0] + r + 1.5;
        entry.insert("center".into(), floats(&center));
        entry.insert("place".into(), text(place));
        if let (Some(g), "on_wall") = (dr.gap, place) {
            // At least the wall's range: closer fails the overlap check.
            entry.insert("gap".into(), float(wall.unwrap().range + g));
        }
        if let (Some(g), "touch_previous") = (dr.gap, place) {
            entry.insert("gap".into(), float(0.5 + g));
        }
        if let Some(v) = dr.velocity {
            entry.insert("velocity".into(), floats(&v[..d]));
        }
        drops.push(toml::Value::Table(entry));
    }
    t.insert("drop".into(), toml::Value::Array(drops));
    let e = &spec.effects;
    if e.attraction {
        t.insert("attraction".into(), table(vec![]));
    }
    if let Some((kind, value, bulk)) = e.viscosity {
        let mut v = vec![("bulk", float(bulk))];
        match kind {
            0 => v.push(("shear", float(value))),
            1 => v.push(("kinematic", float(value))),
            _ => {}
        }
        t.insert("viscosity".into(), table(v));
    }
    if let Some(beta) = e.beta {
        t.insert("artificial_viscosity".into(), table(vec![("beta", float(beta))]));
    }
    if let Some((strength, range)) = e.anti_clumping {
        t.insert(
            "anti_clumping".into(),
            table(vec![
                ("strength", float(strength)),
                ("range", float(range * spec.h.min(1.0))),
            ]),
        );
    }
    if let Some(w) = wall {
        let extent = width + 2.0 * largest + 4.0;
        let mut entries = vec![
            ("strength", float(w.strength)),
            ("range", float(w.range)),
            ("spacing", float(w.spacing)),
            ("rows", int(w.rows)),
            ("y", float(-largest - w.range - 1.5)),
            ("x", floats(&[-extent / 2.0 - 2.0, extent])),
            ("barrier_check", text(if w.warn { "warn" } else { "refuse" })),
        ];
        if d == 3 {
            entries.push(("z", floats(&[-largest - 3.0, largest + 3.0])));
        }
        t.insert("wall".into(), table(entries));
    }
    if let Some(g) = e.gravity {
        t.insert(
            "gravity".into(),
            table(g.map(|g| vec![("g", float(g))]).unwrap_or_default()),
        );
    }
    if let Some(kappa) = e.conduction {
        t.insert("conduction".into(), table(vec![("kappa", float(kappa))]));
    }
    if let Some(temp) = e.thermostat {
        t.insert(
            "thermostat".into(),
            table(temp.map(|x| vec![("temperature", float(x))]).unwrap_or_default()),
        );
    }
    let mut time = vec![
        ("mode", text(if spec.fixed { "fixed" } else { "adaptive" })),
        ("cfl", float(spec.cfl)),
        ("dt", float(if spec.fixed { 1e-3 } else { 0.05 * spec.dt })),
    ];
    if let Some(m) = spec.dt_max {
        time.push(("dt_max", float(m)));
    }
    t.insert("time".into(), table(time));
    if let Some((steps, damping)) = spec.relax {
        t.insert(
            "relax".into(),
            table(vec![
                ("steps", int(steps)),
                ("damping", float(damping)),
                ("dt", float(1e-3)),
            ]),
        );
    }
    let axes = ["x", "y", "z"];
    t.insert(
        "decomposition".into(),
        table(vec![
            ("skin", float(spec.skin * spec.h)),
            ("split_axis", text(axes[spec.split as usize % d])),
            ("rebalance_every", int(spec.rebalance)),
        ]),
    );
    if spec.checkpoint_every > 0 {
        t.insert(
            "checkpoint".into(),
            table(vec![("every_steps", int(spec.checkpoint_every))]),
        );
    }
    if let Some(exclude) = spec.domain {
        t.insert(
            "domain".into(),
            table(vec![
                ("min", floats(&vec![-200.0; d])),
                ("max", floats(&vec![200.0; d])),
                ("escape", text(if exclude { "exclude" } else { "stop" })),
            ]),
        );
    }
    // The time steps against the stability limits of the initial state.
    let scene: Scene = toml::Value::Table(t.clone())
        .try_into()
        .expect("the generated scene parses");
    let rho = EOS
        .zero_pressure_liquid_density(spec.temperature)
        .expect("a liquid at zero pressure");
    let limit = validate::initial_step_limit(&scene, &EOS, rho);
    if spec.fixed {
        if let Some(toml::Value::Table(time)) = t.get_mut("time") {
            time.insert("dt".into(), float(spec.dt * limit));
        }
    }
    if spec.relax.is_some() {
        let mut at_rest = scene.clone();
        for dr in &mut at_rest.drops {
            dr.velocity = None;
        }
        let rest_limit = validate::initial_step_limit(&at_rest, &EOS, rho);
        if let Some(toml::Value::Table(relax)) = t.get_mut("relax") {
            relax.insert("dt".into(), float((0.9 * rest_limit).min(0.01)));
        }
    }
    t
}

#[test]
fn valid_scenes_run_without_a_panic() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    start_watchdog();
    let tally = Tally::default();
    let dir = support::scratch("fuzz", "valid");
    let started = Instant::now();
    let mut runner = runner(128, 0x6675_7a7a_0001);
    let result = runner.run(&spec(), |spec| {
        let t = scene_table(&spec, 50);
        let text = toml::to_string(&t).unwrap();
        let context = format!("{spec:?}\n{text}");
        let setup = scene::parse(&text, &[])
            .and_then(validate::validate)
            .map_err(|e| TestCaseError::fail(format!("a generated scene is refused: {e}\n{context}")))?;
        let n = no_panic(&context, || solver::check_initial_state(&setup))?;
        let out = dir.join("run");
        let _ = std::fs::remove_dir_all(&out);
        let result = no_panic(&context, || solver::run_scene(&setup, &Domain::serial(), &out, None))?;
        let label = format!("{}D {}", spec.dimension, outcome_of(&result));
        if let (Err(RunError::Scene(e)), Ok(_)) = (&result, &n) {
            // The run's checks beyond `check` (initial density, domain box).
            prop_assert!(e.key == "drop" || e.key == "domain", "{e}\n{context}");
        }
        if let Err(RunError::Io(e)) = &result {
            return Err(TestCaseError::fail(format!("output error: {e}\n{context}")));
        }
        tally.add(&label);
        Ok(())
    });
    tally.report("valid scenes, 50 steps each", started);
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = result {
        panic!("{e}");
    }
}

// ---------------------------------------------------------------------------
// invalid scenes: mutations of valid ones
// ---------------------------------------------------------------------------

#[derive(Clone, Debug)]
enum Bad {
    Float(f64),
    Int(i64),
    Text(&'static str),
    Bool,
    Array(Vec<f64>),
    EmptyTable,
}

impl Bad {
    fn value(&self) -> toml::Value {
        match self {
            Bad::Float(x) => float(*x),
            Bad::Int(x) => toml::Value::Integer(*x),
            Bad::Text(s) => text(s),
            Bad::Bool => toml::Value::Boolean(true),
            Bad::Array(v) => floats(v),
            Bad::EmptyTable => table(vec![]),
        }
    }
}

fn bad_value() -> impl Strategy<Value = Bad> {
    prop_oneof![
        prop::sample::select(vec![
            -1.0,
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e300,
            -1e300,
            1e-300,
            1e6,
            1e9,
            1e12,
            -1e6,
            0.5,
            2.0,
            100.0,
        ])
        .prop_map(Bad::Float),
        prop::sample::select(vec![-1i64, 0, 1, 2, 3, 4, 1000, 1_000_000, 1 << 40, i64::MAX, i64::MIN])
            .prop_map(Bad::Int),
        prop::sample::select(vec![
            "",
            "abc",
            "nan",
            "1e3",
            "x",
            "z",
            "fixed",
            "disk",
            "on_wall",
            "2.8 mm",
            "1e400 m/s",
            "1e300 m/s",
            "1e-300 mm",
            "1e300 mm",
            "1e-300 ms",
            "1e300 s"
        ])
        .prop_map(Bad::Text),
        Just(Bad::Bool),
        prop::collection::vec(prop::sample::select(vec![0.0, 1.0, -1.0, f64::NAN, 1e300, 10.0]), 0..5)
            .prop_map(Bad::Array),
        Just(Bad::EmptyTable),
    ]
}

#[derive(Clone, Debug)]
enum Mutation {
    /// Replace the value at the k-th leaf (mod the number of leaves).
    Set(usize, Bad),
    /// Replace the k-th number (float or integer leaf) by this value.
    Number(usize, f64),
    /// Multiply the k-th number by this factor.
    Scale(usize, f64),
    /// Remove the k-th key (any depth).
    Remove(usize),
    /// Add an unknown key to the k-th table.
    Add(usize),
    /// Add a section, e.g. [units] or an effect, with a bad value in it.
    Section(usize, Bad),
    /// Cut the text at this fraction.
    Truncate(f64),
    /// Overwrite bytes of the text.
    Scribble(usize, Vec<u8>),
    /// Replace the whole text by these bytes.
    Bytes(Vec<u8>),
    /// A `--set` override with this path and value.
    Override(String, Bad),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let path = prop::collection::vec(
        prop::sample::select(vec![
            "drop",
            "0",
            "1",
            "7",
            "n",
            "center",
            "run",
            "steps",
            "wall",
            "x",
            "rows",
            "material",
            "h",
            "",
            "units",
            "speed",
            "diameter",
            "time",
            "dt",
            "-1",
            "99999999999999999999",
        ]),
        1..5,
    )
    .prop_map(|p| p.join("."));
    prop_oneof![
        4 => (any::<usize>(), bad_value()).prop_map(|(k, b)| Mutation::Set(k, b)),
        6 => (
            any::<usize>(),
            prop::sample::select(vec![
                -1.0,
                0.0,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                1e300,
                -1e300,
                1e-300,
                1e6,
                1e9,
                1e15,
                -1e6,
                1e-9,
            ])
        )
            .prop_map(|(k, x)| Mutation::Number(k, x)),
        4 => (
            any::<usize>(),
            prop::sample::select(vec![-1.0, 0.5, 2.0, 10.0, 1e3, 1e6, 1e-3, 1e-6])
        )
            .prop_map(|(k, x)| Mutation::Scale(k, x)),
        1 => any::<usize>().prop_map(Mutation::Remove),
        1 => any::<usize>().prop_map(Mutation::Add),
        2 => (any::<usize>(), bad_value()).prop_map(|(k, b)| Mutation::Section(k, b)),
        1 => (0.0..1.0f64).prop_map(Mutation::Truncate),
        1 => (any::<usize>(), prop::collection::vec(any::<u8>(), 1..8)).prop_map(|(k, b)| Mutation::Scribble(k, b)),
        1 => prop::collection::vec(any::<u8>(), 0..200).prop_map(Mutation::Bytes),
        1 => (path, bad_value()).prop_map(|(p, b)| Mutation::Override(p, b)),
    ]
}

/// Dotted paths of every leaf (numbers, strings, array elements and arrays).
fn leaves(value: &toml::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                path.push(k.clone());
                leaves(v, path, out);
                path.pop();
            }
        }
        toml::Value::Array(a) => {
            out.push(path.clone());
            for (i, v) in a.iter().enumerate() {
                path.push(i.to_string());
                leaves(v, path, out);
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

fn tables(value: &toml::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match value {
        toml::Value::Table(t) => {
            out.push(path.clone());
            for (k, v) in t {
                path.push(k.clone());
                tables(v, path, out);
                path.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                path.push(i.to_string());
                tables(v, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn at<'a>(value: &'a mut toml::Value, path: &[String]) -> &'a mut toml::Value {
    path.iter().fold(value, |v, seg| match v {
        toml::Value::Table(t) => t.get_mut(seg).unwrap(),
        toml::Value::Array(a) => &mut a[seg.parse::<usize>().unwrap()],
        _ => unreachable!(),
    })
}

fn remove(value: &mut toml::Value, path: &[String]) {
    let (last, parent) = path.split_last().unwrap();
    match at(value, parent) {
        toml::Value::Table(t) => {
            t.remove(last);
        }
        toml::Value::Array(a) => {
            a.remove(last.parse::<usize>().unwrap());
        }
        _ => {}
    }
}

/// Sections and keys a mutation may add (with a bad value in the key).
const SECTIONS: &[(&str, &str)] = &[
    ("units", "diameter"),
    ("units", "speed"),
    ("units", "model_surface_tension"),
    ("units", "end"),
    ("units", "density"),
    ("viscosity", "kinematic"),
    ("viscosity", "shear"),
    ("wall", "x"),
    ("wall", "range"),
    ("wall", "spacing"),
    ("wall", "rows"),
    ("wall", "strength"),
    ("wall", "z"),
    ("gravity", "g"),
    ("thermostat", "temperature"),
    ("conduction", "kappa"),
    ("domain", "min"),
    ("domain", "max"),
    ("relax", "steps"),
    ("relax", "dt"),
    ("time", "dt_max"),
    ("material", "h_long"),
    ("material", "mass"),
    ("material", "h"),
    ("material", "a"),
    ("material", "b"),
    ("material", "k"),
    ("checkpoint", "every_minutes"),
    ("run", "end_time"),
    ("run", "density_limit"),
    ("decomposition", "skin"),
    ("anti_clumping", "range"),
];

thread_local! {
    /// What the last mutation changed (path = value), for verbose output.
    static CHANGED: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

fn changed(what: String) {
    CHANGED.with(|c| *c.borrow_mut() = what);
}

/// The mutated scene text and the overrides.
fn mutate(base: &toml::Table, m: &Mutation) -> (Vec<u8>, Vec<String>) {
    let mut root = toml::Value::Table(base.clone());
    let mut overrides = Vec::new();
    let serialise = |v: &toml::Value| -> Vec<u8> {
        match v {
            toml::Value::Table(t) => toml::to_string(t).unwrap_or_default().into_bytes(),
            _ => Vec::new(),
        }
    };
    match m {
        Mutation::Set(k, bad) => {
            let mut all = Vec::new();
            leaves(&root, &mut Vec::new(), &mut all);
            let path = all[k % all.len()].clone();
            *at(&mut root, &path) = bad.value();
            changed(format!("{} = {}", path.join("."), bad.value()));
        }
        Mutation::Number(k, x) | Mutation::Scale(k, x) => {
            let mut all = Vec::new();
            leaves(&root, &mut Vec::new(), &mut all);
            all.retain(|p| {
                matches!(
                    at(&mut root.clone(), p),
                    toml::Value::Float(_) | toml::Value::Integer(_)
                )
            });
            if all.is_empty() {
                return (serialise(&root), overrides);
            }
            let path = all[k % all.len()].clone();
            let slot = at(&mut root, &path);
            let scale = matches!(m, Mutation::Scale(..));
            *slot = match (&*slot, scale) {
                (toml::Value::Float(v), true) => float(v * x),
                (toml::Value::Integer(v), true) => toml::Value::Integer((*v as f64 * x) as i64),
                (toml::Value::Integer(_), false) if x.is_finite() => toml::Value::Integer(*x as i64),
                _ => float(*x),
            };
            changed(format!("{} = {}", path.join("."), slot));
        }
        Mutation::Remove(k) => {
            let mut all = Vec::new();
            leaves(&root, &mut Vec::new(), &mut all);
            tables(&root, &mut Vec::new(), &mut all);
            all.retain(|p| !p.is_empty());
            let path = all[k % all.len()].clone();
            remove(&mut root, &path);
        }
        Mutation::Add(k) => {
            let mut all = Vec::new();
            tables(&root, &mut Vec::new(), &mut all);
            let path = all[k % all.len()].clone();
            if let toml::Value::Table(t) = at(&mut root, &path) {
                t.insert("unknown_key".into(), float(1.0));
            }
        }
        Mutation::Section(k, bad) => {
            let (section, key) = SECTIONS[k % SECTIONS.len()];
            if let toml::Value::Table(t) = &mut root {
                let entry = t.entry(section).or_insert_with(|| table(vec![]));
                if let toml::Value::Table(s) = entry {
                    if section == "units" {
                        s.entry("diameter").or_insert_with(|| text("2.8 mm"));
                        s.entry("speed").or_insert_with(|| text("0.8 m/s"));
                    }
                    if section == "wall" {
                        s.entry("x").or_insert_with(|| floats(&[-20.0, 20.0]));
                    }
                    if section == "domain" {
                        s.entry("min").or_insert_with(|| floats(&[-100.0, -100.0]));
                        s.entry("max").or_insert_with(|| floats(&[100.0, 100.0]));
                    }
                    if section == "relax" {
                        s.entry("steps").or_insert_with(|| int(5));
                    }
                    s.insert(key.into(), bad.value());
                }
            }
        }
        Mutation::Truncate(f) => {
            let bytes = serialise(&root);
            let cut = ((bytes.len() as f64) * f) as usize;
            return (bytes[..cut].to_vec(), overrides);
        }
        Mutation::Scribble(k, b) => {
            let mut bytes = serialise(&root);
            let start = k % bytes.len().max(1);
            for (i, byte) in b.iter().enumerate() {
                if let Some(slot) = bytes.get_mut(start + i) {
                    *slot = *byte;
                }
            }
            return (bytes, overrides);
        }
        Mutation::Bytes(b) => return (b.clone(), overrides),
        Mutation::Override(path, bad) => {
            overrides.push(format!("{path}={}", bad.value()));
        }
    }
    (serialise(&root), overrides)
}

/// Values an accepted scene must never hold: non-finite numbers anywhere,
/// non-positive lengths.
fn absurd(setup: &validate::Setup) -> Option<String> {
    let scene = &setup.scene;
    let value = toml::Value::try_from(scene).ok()?;
    let mut all = Vec::new();
    leaves(&value, &mut Vec::new(), &mut all);
    let mut root = value.clone();
    for path in &all {
        if let toml::Value::Float(x) = at(&mut root, path) {
            if !x.is_finite() {
                return Some(format!("{} = {x} accepted", path.join(".")));
            }
        }
    }
    let m = &scene.material;
    for (key, v) in [
        ("material.h", m.h),
        ("material.h_long", m.h_long()),
        ("rho_liquid", setup.rho_liquid),
    ] {
        if !(v > 0.0) {
            return Some(format!("{key} = {v} accepted"));
        }
    }
    for (k, d) in scene.drops.iter().enumerate() {
        if !(d.spacing > 0.0) || d.diameter.is_some_and(|x| !(x > 0.0)) {
            return Some(format!("drop {k}: a non-positive length accepted"));
        }
    }
    if let Some(w) = &scene.wall {
        if !(w.spacing > 0.0 && w.range > 0.0) {
            return Some("a non-positive wall length accepted".into());
        }
    }
    None
}

/// Particles in a scene, from `check`'s summary ("N particles, ...").
fn particle_count(summary: &str) -> usize {
    summary
        .split_whitespace()
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(usize::MAX)
}

#[test]
fn invalid_scenes_are_refused_without_a_panic() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    start_watchdog();
    let tally = Tally::default();
    let dir = support::scratch("fuzz", "invalid");
    let started = Instant::now();
    let mut runner = runner(2500, 0x6675_7a7a_0002);
    let result = runner.run(&(spec(), mutation()), |(spec, m)| {
        let base = scene_table(&spec, 50);
        changed(String::new());
        let (bytes, overrides) = mutate(&base, &m);
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let context = format!("{m:?}\noverrides {overrides:?}\n{text}");
        let parsed = no_panic(&context, || scene::parse(&text, &overrides))?;
        let scene = match parsed {
            Ok(s) => s,
            Err(e) => {
                prop_assert!(!e.to_string().contains('\n'), "one line: {e}");
                prop_assert!(!e.key.is_empty() && !e.message.is_empty(), "a key and a message: {e:?}");
                if std::env::var_os("FUZZ_VERBOSE").is_some() {
                    println!("parse: {e} <- {m:?}");
                }
                tally.add("refused by parse");
                return Ok(());
            }
        };
        let validated = no_panic(&context, || validate::validate(scene))?;
        let setup = match validated {
            Ok(s) => s,
            Err(e) => {
                prop_assert!(!e.key.is_empty() && !e.message.is_empty(), "{e:?}");
                prop_assert!(!e.to_string().contains('\n'), "one line: {e}");
                tally.add(&format!(
                    "refused by validate: {}",
                    e.key.split('.').next().unwrap_or("")
                ));
                return Ok(());
            }
        };
        if let Some(why) = absurd(&setup) {
            return Err(TestCaseError::fail(format!("absurd scene accepted: {why}\n{context}")));
        }
        // A big scene below run.max_particles is allowed, just slow: not built here.
        let d = setup.scene.dimension;
        let estimate: f64 = setup
            .scene
            .drops
            .iter()
            .map(|dr| validate::estimated_drop_particles(d, dr))
            .sum::<f64>()
            + setup
                .scene
                .wall
                .as_ref()
                .map_or(0.0, |w| validate::estimated_wall_particles(d, w));
        if estimate > 50_000.0 {
            tally.add("accepted by validate, large: not built");
            return Ok(());
        }
        let checked = no_panic(&context, || solver::check_initial_state(&setup))?;
        let summary = match checked {
            Ok(s) => s,
            Err(e) => {
                tally.add(&format!("refused by check: {}", e.key));
                return Ok(());
            }
        };
        if particle_count(&summary) > 3000 {
            if std::env::var_os("FUZZ_VERBOSE").is_some() {
                println!(
                    "accepted, large: {} ({m:?}): {summary}",
                    CHANGED.with(|c| c.borrow().clone())
                );
            }
            tally.add("accepted, large: not run");
            return Ok(());
        }
        // Run it briefly (few steps, short relaxation).
        let mut short = setup.clone();
        short.scene.run.steps = Some(20);
        short.scene.run.end_time = None;
        if let Some(r) = &mut short.scene.relax {
            r.steps = r.steps.min(20);
        }
        let out = dir.join("run");
        let _ = std::fs::remove_dir_all(&out);
        let result = no_panic(&context, || solver::run_scene(&short, &Domain::serial(), &out, None))?;
        if let Err(RunError::Io(e)) = &result {
            return Err(TestCaseError::fail(format!("output error: {e}\n{context}")));
        }
        if std::env::var_os("FUZZ_VERBOSE").is_some() {
            println!(
                "accepted: {} ({m:?}) -> {}",
                CHANGED.with(|c| c.borrow().clone()),
                outcome_of(&result)
            );
        }
        tally.add(&format!("accepted, {}", outcome_of(&result)));
        Ok(())
    });
    tally.report("mutated scenes", started);
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = result {
        panic!("{e}");
    }
}
