//! The kernels (docs/model.md §1): W integrates to 1 in 2D and 3D, dW/dr
//! matches a finite difference, and the self term and the support are exact,
//! for both shapes (Lucy, the paper's, and Wendland C2).

use dropmpi::kernel::{lucy_dwdr, lucy_w, wendland_dwdr, wendland_w, Kernel, KernelShape};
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

type Free = fn(f64, f64) -> f64;

/// Each shape with its free functions W and dW/dr in 2D and 3D, and its
/// self term W(0) = norm and dW/dr / r at r -> 0 (times h^2 / norm).
struct Shape {
    shape: KernelShape,
    w2: Free,
    w3: Free,
    dw2: Free,
    dw3: Free,
    norm2: fn(f64) -> f64,
    norm3: fn(f64) -> f64,
    grad_at_0: f64,
}

const SHAPES: [Shape; 2] = [
    Shape {
        shape: KernelShape::Lucy,
        w2: lucy_w::<2>,
        w3: lucy_w::<3>,
        dw2: lucy_dwdr::<2>,
        dw3: lucy_dwdr::<3>,
        norm2: |h| 5.0 / (PI * h * h),
        norm3: |h| 105.0 / (16.0 * PI * h * h * h),
        grad_at_0: -12.0,
    },
    Shape {
        shape: KernelShape::Wendland,
        w2: wendland_w::<2>,
        w3: wendland_w::<3>,
        dw2: wendland_dwdr::<2>,
        dw3: wendland_dwdr::<3>,
        norm2: |h| 7.0 / (PI * h * h),
        norm3: |h| 21.0 / (2.0 * PI * h * h * h),
        grad_at_0: -20.0,
    },
];

#[test]
fn kernels_are_normalised_in_2d_and_3d() {
    let n = 100_000;
    for s in &SHAPES {
        for &h in &[1.0, 2.5, 5.0] {
            let i2 = simpson(|r| (s.w2)(r, h) * 2.0 * PI * r, 0.0, h, n);
            let i3 = simpson(|r| (s.w3)(r, h) * 4.0 * PI * r * r, 0.0, h, n);
            let k2 = Kernel::<2>::new(s.shape, h);
            let k3 = Kernel::<3>::new(s.shape, h);
            let j2 = simpson(|r| k2.w(r) * 2.0 * PI * r, 0.0, h, n);
            let j3 = simpson(|r| k3.w(r) * 4.0 * PI * r * r, 0.0, h, n);
            let name = s.shape.name();
            println!(
                "{name}, h = {h}: 2D integral - 1 = {:.3e}, 3D integral - 1 = {:.3e} (Kernel: {:.3e}, {:.3e})",
                i2 - 1.0,
                i3 - 1.0,
                j2 - 1.0,
                j3 - 1.0
            );
            for (what, v) in [
                ("2D free function", i2),
                ("3D free function", i3),
                ("2D Kernel::w", j2),
                ("3D Kernel::w", j3),
            ] {
                assert!(
                    (v - 1.0).abs() < 1e-10,
                    "{name} {what}: integral of W at h = {h} is {v:.15}, expected 1 within 1e-10"
                );
            }
            // Compact support and the self term.
            assert_eq!((s.w2)(h, h), 0.0);
            assert_eq!((s.w3)(1.01 * h, h), 0.0);
            assert_eq!(k2.w(h), 0.0);
            assert_eq!(k2.w0(), (s.norm2)(h));
            assert_eq!(k3.w0(), (s.norm3)(h));
            // The struct and the free function agree inside the support.
            for k in 0..50 {
                let r = h * k as f64 / 50.0;
                let (a, b) = (k2.w(r), (s.w2)(r, h));
                assert!(
                    (a - b).abs() <= 1e-14 * b.abs().max(1e-300),
                    "{name}: Kernel::w({r}) = {a}, free W = {b}"
                );
            }
        }
    }
}

#[test]
fn kernel_derivatives_match_finite_differences_and_dwdr_over_r() {
    let h = 2.5;
    for s in &SHAPES {
        let name = s.shape.name();
        let k2 = Kernel::<2>::new(s.shape, h);
        let k3 = Kernel::<3>::new(s.shape, h);
        let eps = 1e-5 * h;
        let mut worst_fd: f64 = 0.0;
        let mut worst_over_r: f64 = 0.0;
        // The scale of |dW/dr|: its largest value on a fine grid.
        let scale = |dw: Free| {
            (1..1000)
                .map(|k| dw(h * k as f64 / 1000.0, h).abs())
                .fold(0.0, f64::max)
        };
        let (scale2, scale3) = (scale(s.dw2), scale(s.dw3));
        for k in 1..200 {
            let r = h * k as f64 / 200.0;
            // Central difference, fourth order (the kernel is a polynomial inside the support).
            let fd = |w: &dyn Fn(f64) -> f64| {
                (-w(r + 2.0 * eps) + 8.0 * w(r + eps) - 8.0 * w(r - eps) + w(r - 2.0 * eps)) / (12.0 * eps)
            };
            if r + 2.0 * eps < h {
                let fd2 = fd(&|x| (s.w2)(x, h));
                let fd3 = fd(&|x| (s.w3)(x, h));
                worst_fd = worst_fd.max((fd2 - (s.dw2)(r, h)).abs() / scale2);
                worst_fd = worst_fd.max((fd3 - (s.dw3)(r, h)).abs() / scale3);
            }
            for (a, b) in [
                (k2.dwdr_over_r(r) * r, (s.dw2)(r, h)),
                (k3.dwdr_over_r(r) * r, (s.dw3)(r, h)),
                (k2.dwdr(r), (s.dw2)(r, h)),
            ] {
                let rel = (a - b).abs() / b.abs();
                worst_over_r = worst_over_r.max(rel);
            }
        }
        println!("{name}: dW/dr vs finite difference: worst relative error {worst_fd:.3e}; dwdr_over_r*r vs dW/dr: {worst_over_r:.3e}");
        assert!(
            worst_fd < 1e-8,
            "{name}: dW/dr differs from the finite difference of W by {worst_fd:.3e} (relative to max |dW/dr|)"
        );
        assert!(
            worst_over_r < 1e-12,
            "{name}: Kernel::dwdr_over_r(r)*r differs from dW/dr by {worst_over_r:.3e} relative"
        );
        // Outside the support, zero; at r -> 0 dwdr_over_r is finite (grad_at_0 norm / h^2).
        assert_eq!((s.dw2)(h, h), 0.0);
        assert_eq!(k2.dwdr_over_r(h), 0.0);
        let at0 = k2.dwdr_over_r(0.0);
        let want = s.grad_at_0 * (s.norm2)(h) / (h * h);
        assert!(
            (at0 - want).abs() <= 1e-14 * want.abs(),
            "{name}: dwdr_over_r(0) = {at0}, expected {want}"
        );
    }
}

/// The Wendland C2 kernel's point: its 2D Fourier transform is positive
/// (no pairing instability), Lucy's changes sign. W^(k) = 2 pi int W(r) J0(k r) r dr,
/// checked on a grid of k h up to 40 with J0 by its power series / asymptotics.
#[test]
fn wendland_is_positive_definite_in_2d_where_lucy_is_not() {
    let h = 1.0;
    let j0 = |x: f64| -> f64 {
        if x < 8.0 {
            // Power series, converges well below x = 8 in double precision.
            let (mut term, mut sum, q) = (1.0, 1.0, -x * x / 4.0);
            for m in 1..60 {
                term *= q / (m as f64 * m as f64);
                sum += term;
            }
            sum
        } else {
            // Hankel asymptotics with two correction terms (error below 1e-6 at x >= 8).
            let mu = 8.0 * x;
            let p = 1.0 - 9.0 / (2.0 * mu * mu);
            let q = -1.0 / mu;
            (2.0 / (PI * x)).sqrt() * (p * (x - PI / 4.0).cos() - q * (x - PI / 4.0).sin())
        }
    };
    let transform = |w: Free, k: f64| simpson(|r| w(r, h) * j0(k * r) * 2.0 * PI * r, 0.0, h, 4000);
    let mut lucy_min = f64::INFINITY;
    let mut wendland_min = f64::INFINITY;
    for step in 1..=400 {
        let k = step as f64 * 0.1;
        lucy_min = lucy_min.min(transform(SHAPES[0].w2, k));
        wendland_min = wendland_min.min(transform(SHAPES[1].w2, k));
    }
    println!("min over k h in (0, 40] of the 2D transform: Lucy {lucy_min:.3e}, Wendland C2 {wendland_min:.3e}");
    assert!(
        lucy_min < 0.0,
        "Lucy's 2D transform stays positive ({lucy_min:.3e}): it should not"
    );
    assert!(
        wendland_min > 0.0,
        "Wendland C2's 2D transform is {wendland_min:.3e} somewhere: it should be positive"
    );
}
