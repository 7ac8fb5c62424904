//! The fast subset of the validation (scripts/validate.sh has the full one):
//! the Laplace law's slope is positive and linear at three radii. (The
//! formation checks and the impact's event order are in tests/cli.rs:
//! `formation_ends_round`, `slow_impact_spreads_recoils_lifts_off_and_lands_again`.)

use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_dropmpi");

/// Centre pressure and radius of the relaxed drop in the last snapshot, as
/// scripts/validate/laplace.py measures them: R = sqrt(N / (pi rho_c)) with
/// rho_c the mean density within R/2 of the centroid, p_c the mean vdW
/// pressure there.
fn centre_pressure(out: &Path) -> (f64, f64) {
    let mut snaps: Vec<_> = std::fs::read_dir(out.join("snapshots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "h5"))
        .collect();
    snaps.sort();
    let file = hdf5::File::open(snaps.last().unwrap()).unwrap();
    let x = file.dataset("particles/position").unwrap().read_2d::<f64>().unwrap();
    let rho = file.dataset("particles/density").unwrap().read_1d::<f64>().unwrap();
    let p = file.dataset("particles/pressure").unwrap().read_1d::<f64>().unwrap();
    let n = rho.len();
    let (cx, cy) = (x.column(0).sum() / n as f64, x.column(1).sum() / n as f64);
    let r: Vec<f64> = (0..n).map(|k| (x[(k, 0)] - cx).hypot(x[(k, 1)] - cy)).collect();
    let mut radius = 0.5 * r.iter().cloned().fold(0.0, f64::max);
    let mean_inside = |values: &ndarray::Array1<f64>, radius: f64| {
        let inside: Vec<f64> = (0..n).filter(|&k| r[k] < 0.5 * radius).map(|k| values[k]).collect();
        inside.iter().sum::<f64>() / inside.len() as f64
    };
    for _ in 0..3 {
        radius = (n as f64 / (std::f64::consts::PI * mean_inside(&rho, radius))).sqrt();
    }
    (radius, mean_inside(&p, radius))
}

#[test]
fn laplace_slope_is_positive_and_linear_at_three_radii() {
    let dir = std::env::temp_dir().join(format!("dropmpi-validation-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/input/validate/laplace.toml");
    let mut points = Vec::new();
    for diameter in ["18.05", "25.5", "36.1"] {
        let out = dir.join(diameter);
        let result = Command::new(BIN)
            .args([
                scene,
                "--set",
                &format!("drop.0.diameter={diameter}"),
                "--set",
                "relax.steps=2000",
                "--set",
                "run.steps=200",
                "--output",
                out.to_str().unwrap(),
            ])
            .env("RUST_LOG", "warn")
            .output()
            .unwrap();
        assert_eq!(
            result.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
        points.push(centre_pressure(&out));
    }
    // Least squares p = p0 + gamma / R.
    let xs: Vec<f64> = points.iter().map(|p| 1.0 / p.0).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.1).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    let gamma = sxy / sxx;
    let p0 = my - gamma * mx;
    let ss_res: f64 = xs.iter().zip(&ys).map(|(x, y)| (y - p0 - gamma * x).powi(2)).sum();
    let ss_tot: f64 = ys.iter().map(|y| (y - my).powi(2)).sum();
    let r2 = 1.0 - ss_res / ss_tot;
    println!("Laplace: points {points:?}, gamma {gamma:.3}, p0 {p0:.4}, R^2 {r2:.4}");
    // Pressure falls as the drop grows: a positive slope, on a straight line.
    assert!(
        ys[0] > ys[1] && ys[1] > ys[2],
        "centre pressures {ys:?} do not fall with R"
    );
    assert!(
        gamma > 1.0 && gamma < 4.0,
        "gamma {gamma} (the full validation measures 2.30)"
    );
    assert!(r2 > 0.95, "R^2 = {r2}");
}
