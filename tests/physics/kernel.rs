//! The kernel (docs/model.md §3): W integrates to 1 in 2D and 3D, dW/dr
//! matches a finite difference, and the self term and the support are exact.

use dropmpi::kernel::{lucy_dwdr, lucy_w, Lucy};
use std::f64::consts::PI;

/// Composite Simpson rule of f over [a, b] with `n` (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    assert!(n.is_multiple_of(2));
    let dx = (b - a) / n as f64;
    let mut odd = 0.0;
    let mut even = 0.0;
    for k in 1..n {
        let x = a + k as f64 * dx;
        if k % 2 == 1 {
            odd += f(x);
        } else {
            even += f(x);
        }
    }
    (f(a) + f(b) + 4.0 * odd + 2.0 * even) * dx / 3.0
}

#[test]
fn lucy_kernel_is_normalised_in_2d_and_3d() {
    let n = 100_000;
    for &h in &[1.0, 2.5, 5.0] {
        let i2 = simpson(|r| lucy_w::<2>(r, h) * 2.0 * PI * r, 0.0, h, n);
        let i3 = simpson(|r| lucy_w::<3>(r, h) * 4.0 * PI * r * r, 0.0, h, n);
        let k2 = Lucy::<2>::new(h);
        let k3 = Lucy::<3>::new(h);
        let j2 = simpson(|r| k2.w(r) * 2.0 * PI * r, 0.0, h, n);
        let j3 = simpson(|r| k3.w(r) * 4.0 * PI * r * r, 0.0, h, n);
        println!(
            "h = {h}: 2D integral - 1 = {:.3e}, 3D integral - 1 = {:.3e} (Lucy struct: {:.3e}, {:.3e})",
            i2 - 1.0,
            i3 - 1.0,
            j2 - 1.0,
            j3 - 1.0
        );
        for (what, v) in [
            ("2D lucy_w", i2),
            ("3D lucy_w", i3),
            ("2D Lucy::w", j2),
            ("3D Lucy::w", j3),
        ] {
            assert!(
                (v - 1.0).abs() < 1e-10,
                "{what}: integral of W at h = {h} is {v:.15}, expected 1 within 1e-10"
            );
        }
        // Compact support and the self term.
        assert_eq!(lucy_w::<2>(h, h), 0.0);
        assert_eq!(lucy_w::<3>(1.01 * h, h), 0.0);
        assert_eq!(k2.w0(), 5.0 / (PI * h * h));
        assert_eq!(k3.w0(), 105.0 / (16.0 * PI * h * h * h));
    }
}

#[test]
fn lucy_derivative_matches_finite_difference_and_dwdr_over_r() {
    let h = 2.5;
    let k2 = Lucy::<2>::new(h);
    let k3 = Lucy::<3>::new(h);
    let eps = 1e-5 * h;
    let mut worst_fd: f64 = 0.0;
    let mut worst_over_r: f64 = 0.0;
    let scale2 = lucy_dwdr::<2>(h / 3.0, h).abs(); // |dW/dr| is largest at q = 1/3
    let scale3 = lucy_dwdr::<3>(h / 3.0, h).abs();
    for k in 1..200 {
        let r = h * k as f64 / 200.0;
        // Central difference, fourth order (the kernel is a polynomial inside the support).
        let fd = |w: &dyn Fn(f64) -> f64| {
            (-w(r + 2.0 * eps) + 8.0 * w(r + eps) - 8.0 * w(r - eps) + w(r - 2.0 * eps)) / (12.0 * eps)
        };
        if r + 2.0 * eps < h {
            let fd2 = fd(&|x| lucy_w::<2>(x, h));
            let fd3 = fd(&|x| lucy_w::<3>(x, h));
            worst_fd = worst_fd.max((fd2 - lucy_dwdr::<2>(r, h)).abs() / scale2);
            worst_fd = worst_fd.max((fd3 - lucy_dwdr::<3>(r, h)).abs() / scale3);
        }
        for (a, b) in [
            (k2.dwdr_over_r(r) * r, lucy_dwdr::<2>(r, h)),
            (k3.dwdr_over_r(r) * r, lucy_dwdr::<3>(r, h)),
        ] {
            let rel = (a - b).abs() / b.abs();
            worst_over_r = worst_over_r.max(rel);
        }
    }
    println!("dW/dr vs finite difference: worst relative error {worst_fd:.3e}; dwdr_over_r*r vs lucy_dwdr: {worst_over_r:.3e}");
    assert!(
        worst_fd < 1e-8,
        "dW/dr differs from the finite difference of W by {worst_fd:.3e} (relative to max |dW/dr|)"
    );
    assert!(
        worst_over_r < 1e-12,
        "Lucy::dwdr_over_r(r)*r differs from lucy_dwdr(r) by {worst_over_r:.3e} relative"
    );
    // Outside the support, zero; at r -> 0 dwdr_over_r is finite (-12 a_d / h^2).
    assert_eq!(lucy_dwdr::<2>(h, h), 0.0);
    assert_eq!(k2.dwdr_over_r(h), 0.0);
    let at0 = k2.dwdr_over_r(0.0);
    let want = -12.0 * 5.0 / (PI * h * h) / (h * h);
    assert!(
        (at0 - want).abs() <= 1e-14 * want.abs(),
        "dwdr_over_r(0) = {at0}, expected {want}"
    );
}
