//! The van der Waals equation of state (docs/model.md §4, §21, §22): the
//! critical point, the binodal and spinodal at T 0.4, exact pressures and
//! the sound speed.

use dropmpi::physics::eos::VdwEos;

#[test]
fn vdw_eos_numbers() {
    let eos = VdwEos {
        a: 2.0,
        b: 0.5,
        k: 1.0,
        continued_above: None,
    };
    let tc = eos.critical_temperature();
    println!("T_c = {tc:.7}");
    assert!((tc - 8.0 * 2.0 / (27.0 * 0.5 * 1.0)).abs() < 1e-15);
    assert!((tc - 1.18519).abs() < 1e-5, "T_c = {tc}, spec 1.18519");
    assert!((eos.critical_density() - 1.0 / 1.5).abs() < 1e-15);
    assert_eq!(eos.pole_density(), 2.0);

    let rho_l = eos.zero_pressure_liquid_density(0.4).expect("a liquid exists at T 0.4");
    let p_l = eos.pressure(rho_l, 0.4);
    println!("zero-pressure liquid density at T 0.4: {rho_l:.7}, p there = {p_l:.3e}");
    assert!((rho_l - 1.7746).abs() < 1e-3, "binodal density {rho_l}, spec 1.7746");
    assert!(p_l.abs() < 1e-9, "p(rho_l, 0.4) = {p_l:e}");

    let spin = eos.liquid_spinodal(0.4).expect("below T_c");
    let dpdrho = 0.4 / (1.0 - 0.5 * spin).powi(2) - 4.0 * spin;
    println!("liquid spinodal at T 0.4: {spin:.7} (dp/drho there {dpdrho:.3e})");
    assert!((spin - 1.480).abs() < 1e-3, "spinodal {spin}, spec 1.480");
    assert!(dpdrho.abs() < 1e-9, "dp/drho at the spinodal is {dpdrho}");
    assert!(eos.liquid_spinodal(1.2).is_none(), "no spinodal above T_c");

    // p_s = rho k T / (1 - b rho), p_L = -a rhoL^2: exact values.
    assert_eq!(eos.repulsive_pressure(1.0, 0.4), 0.8);
    assert_eq!(eos.repulsive_pressure(1.5, 0.5), 3.0);
    assert_eq!(eos.repulsive_pressure(0.0, 0.4), 0.0);
    assert!((eos.repulsive_pressure(1.75, 0.4) - 5.6).abs() < 1e-14);
    assert_eq!(eos.attractive_pressure(1.5), -4.5);
    assert_eq!(
        VdwEos {
            a: 2.0,
            b: 0.5,
            k: 2.0,
            continued_above: None
        }
        .repulsive_pressure(1.0, 0.4),
        1.6
    );

    // Sound speed (docs/model.md §21): c^2 = kT/(1-b rho)^2 - 2 a rho.
    let c2 = eos.sound_speed_sq(1.75, 0.4);
    let by_hand = 0.4 / (0.125 * 0.125) - 2.0 * 2.0 * 1.75; // 25.6 - 7 = 18.6
    println!(
        "c^2(1.75, 0.4) = {c2:.6} (by hand {by_hand}), c = {:.4} (spec: 'about 4.3')",
        c2.sqrt()
    );
    assert!((c2 - by_hand).abs() < 0.1, "c^2 = {c2}, formula {by_hand}");
    assert!((c2 - 18.6).abs() < 1e-12);
    // The spec's 4.3 is the sound speed c itself (c^2 = 18.6).
    assert!(
        (c2.sqrt() - 4.3).abs() < 0.05 * 4.3,
        "c = {}, spec about 4.3",
        c2.sqrt()
    );
    // Clipped at zero inside the spinodal region.
    assert_eq!(eos.sound_speed_sq(1.0, 0.4), 0.0);
}

#[test]
fn the_continued_eos_matches_below_rho_x_and_continues_value_and_slope_above() {
    let paper = VdwEos {
        a: 2.0,
        b: 0.5,
        k: 1.0,
        continued_above: None,
    };
    let continued = VdwEos {
        continued_above: Some(0.95),
        ..paper
    };
    let rho_x = 0.95 / 0.5;
    // Below rho_x the same bits: every equilibrium of the liquid is unchanged.
    for k in 0..190 {
        let rho = 0.01 * k as f64;
        assert_eq!(
            continued.repulsive_pressure(rho, 0.4).to_bits(),
            paper.repulsive_pressure(rho, 0.4).to_bits()
        );
        assert_eq!(
            continued.sound_speed_sq(rho, 0.4).to_bits(),
            paper.sound_speed_sq(rho, 0.4).to_bits()
        );
    }
    assert_eq!(
        continued.zero_pressure_liquid_density(0.4),
        paper.zero_pressure_liquid_density(0.4)
    );
    // At rho_x value and slope match; above it the factor is the tangent line.
    let e = 1e-7;
    let below = continued.repulsive_pressure(rho_x - e, 0.4);
    let above = continued.repulsive_pressure(rho_x + e, 0.4);
    let slope_below = (paper.repulsive_pressure(rho_x, 0.4) - paper.repulsive_pressure(rho_x - e, 0.4)) / e;
    let slope_above = (continued.repulsive_pressure(rho_x + e, 0.4) - continued.repulsive_pressure(rho_x, 0.4)) / e;
    println!(
        "continued EOS at rho_x {rho_x}: p_s {below:.6} | {above:.6}; slope {slope_below:.3} | {slope_above:.3}; p_s at the pole {:.3}, at 1.2/b {:.3}",
        continued.repulsive_pressure(2.0, 0.4),
        continued.repulsive_pressure(2.4, 0.4)
    );
    assert!((above - below).abs() < 1e-5 * below);
    assert!((slope_above / slope_below - 1.0).abs() < 1e-4);
    // No pole: finite and increasing through 1/b.
    let (mut last, mut rho) = (0.0, rho_x);
    while rho < 3.0 {
        let p = continued.repulsive_pressure(rho, 0.4);
        assert!(p.is_finite() && p > last, "p_s({rho}) = {p}");
        // The sound speed is the derivative of p_s + p_L.
        let numeric = (continued.pressure(rho + e, 0.4) - continued.pressure(rho - e, 0.4)) / (2.0 * e);
        assert!((continued.sound_speed_sq(rho + 2.0 * e, 0.4) - numeric).abs() < 1e-4 * numeric.abs().max(1.0));
        last = p;
        rho += 0.05;
    }
    assert_eq!(continued.density_stop(0.99), 2.0 * 0.99 / 0.5);
    assert_eq!(paper.density_stop(0.99), 0.99 / 0.5);
}
