//! The exact sum behind the diagnostics: exact, and independent of the order
//! of the terms and of how they are split (as across ranks).

use dropmpi::exact_sum::{exact_sum, ExactSum};

use crate::support::Lcg;

/// Values over 40 decades, both signs, plus subnormals and exact cancellations.
fn nasty_values(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Lcg(seed);
    let mut v = Vec::with_capacity(n + 4);
    for _ in 0..n {
        let sign = if rng.next_53().is_multiple_of(2) { 1.0 } else { -1.0 };
        let decade = (rng.next_53() % 40) as i32 - 20;
        v.push(sign * rng.unit() * 10f64.powi(decade));
    }
    v.extend([1e300, -1e300, 5e-324, -2.5e-320]);
    v
}

#[test]
fn cancellation_is_exact() {
    // Naive summation gives 0 here.
    assert_eq!(exact_sum([1e16, 1.0, -1e16]), 1.0);
    assert_eq!(exact_sum([1e300, 1e-300, -1e300]), 1e-300);
    assert_eq!(exact_sum([0.1, 0.2, -0.1, -0.2]), 0.0);
    assert_eq!(exact_sum([5e-324, 5e-324]), 1e-323);
    assert_eq!(exact_sum(std::iter::empty()), 0.0);
    assert!(exact_sum([1.0, f64::NAN]).is_nan());
}

#[test]
fn integers_sum_exactly() {
    // Integer-valued terms: the exact sum is known in i128.
    let mut rng = Lcg(7);
    let terms: Vec<i64> = (0..20000)
        .map(|_| (rng.next_53() % (1 << 52)) as i64 - (1 << 51))
        .collect();
    let exact: i128 = terms.iter().map(|&t| t as i128).sum();
    let got = exact_sum(terms.iter().map(|&t| t as f64));
    assert_eq!(got, exact as f64, "exact {exact}");
}

#[test]
fn order_and_split_do_not_change_the_bits() {
    let values = nasty_values(20000, 42);
    let reference = exact_sum(values.iter().copied());
    // Reversed, and a pseudo-random permutation.
    let reversed = exact_sum(values.iter().rev().copied());
    let mut shuffled = values.clone();
    let mut rng = Lcg(3);
    for k in (1..shuffled.len()).rev() {
        let j = (rng.next_53() % (k as u64 + 1)) as usize;
        shuffled.swap(k, j);
    }
    let permuted = exact_sum(shuffled.iter().copied());
    assert_eq!(reference.to_bits(), reversed.to_bits());
    assert_eq!(reference.to_bits(), permuted.to_bits());
    // Split into 3 "ranks" and merged in two orders, and through the limb exchange.
    let chunks: Vec<ExactSum> = shuffled
        .chunks(shuffled.len() / 3 + 1)
        .map(|c| {
            let mut s = ExactSum::new();
            c.iter().for_each(|&v| s.add(v));
            s
        })
        .collect();
    let mut forward = ExactSum::new();
    chunks.iter().for_each(|c| forward.merge(c));
    let mut backward = ExactSum::new();
    chunks.iter().rev().for_each(|c| backward.merge(c));
    assert_eq!(reference.to_bits(), forward.value().to_bits());
    assert_eq!(reference.to_bits(), backward.value().to_bits());
    let mut limb_total = vec![0i64; chunks[0].to_parts().0.len()];
    for c in &chunks {
        for (t, l) in limb_total.iter_mut().zip(c.to_parts().0) {
            *t += l;
        }
    }
    assert_eq!(
        reference.to_bits(),
        ExactSum::from_parts(&limb_total, false).value().to_bits()
    );
    // The +-1e300 pair cancels exactly...
    let moderate: Vec<f64> = values.iter().copied().filter(|v| v.abs() < 1e250).collect();
    assert_eq!(reference.to_bits(), exact_sum(moderate.iter().copied()).to_bits());
    // ...and the rest is the right number: within two ulps of a compensated sum
    // of the values sorted by magnitude.
    let mut sorted = moderate;
    sorted.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let (mut s, mut c) = (0.0f64, 0.0f64);
    for v in sorted {
        let y = v - c;
        let t = s + y;
        c = (t - s) - y;
        s = t;
    }
    assert!(
        (reference - s).abs() <= 2.0 * f64::EPSILON * s.abs(),
        "{reference} vs {s}"
    );
}

#[test]
fn extremes_and_non_finite_terms() {
    // No intermediate overflow: MAX + MAX - MAX is MAX (naively, infinity).
    assert_eq!(exact_sum([f64::MAX, f64::MAX, -f64::MAX]), f64::MAX);
    // An exact sum beyond the range rounds to infinity, once, at the end.
    assert_eq!(exact_sum([f64::MAX, f64::MAX]), f64::INFINITY);
    // Three of the smallest subnormal: exactly 3 x 2^-1074.
    assert_eq!(exact_sum([5e-324; 3]), 1.5e-323);
    // A zero sum is +0, whatever the signs of the zeros.
    assert_eq!(exact_sum([-0.0, -0.0]).to_bits(), 0.0f64.to_bits());
    assert_eq!(exact_sum([-1.5, 1.5]).to_bits(), 0.0f64.to_bits());
    // An infinity makes the sum NaN (not +-inf), and merging carries that.
    assert!(exact_sum([f64::INFINITY, 1.0]).is_nan());
    assert!(exact_sum([f64::INFINITY, f64::NEG_INFINITY]).is_nan());
    let mut bad = ExactSum::new();
    bad.add(f64::NAN);
    let mut good = ExactSum::new();
    good.add(1.0);
    good.merge(&bad);
    assert!(good.value().is_nan());
    let (limbs, non_finite) = good.to_parts();
    assert!(non_finite);
    assert!(ExactSum::from_parts(&limbs, true).value().is_nan());
}
