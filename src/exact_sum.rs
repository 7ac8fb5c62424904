//! Exact, order-independent summation of f64 values (a fixed-point
//! superaccumulator), for the determinism contract: diagnostics summed over
//! particles give the same bits whatever the order of the terms and however
//! they are split across ranks.
//!
//! Every finite f64 is m * 2^e with an integer |m| < 2^53 and e >= -1074, so it
//! is an integer multiple of 2^-1074. The accumulator holds that integer in
//! 66 limbs of 32 bits (2112 bits: the whole f64 range plus headroom), each
//! stored in an i64 so that many additions can be absorbed before carries are
//! propagated. Addition is exact; only the final conversion rounds.

const LIMB_BITS: u32 = 32;
const LIMBS: usize = 66;
/// Bit position of 2^0 in the fixed-point number.
const ZERO_EXPONENT: i32 = 1074;
/// Carries are propagated after this many additions (each adds < 2^32 per limb).
const ADDS_BEFORE_CARRY: u32 = 1 << 29;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExactSum {
    limbs: [i64; LIMBS],
    pending: u32,
    /// A NaN or an infinity was added: the sum is NaN.
    non_finite: bool,
}

impl Default for ExactSum {
    fn default() -> Self {
        Self {
            limbs: [0; LIMBS],
            pending: 0,
            non_finite: false,
        }
    }
}

impl ExactSum {
    pub fn new() -> Self {
        Self::default()
    }

    /// Add one value exactly.
    pub fn add(&mut self, value: f64) {
        if !value.is_finite() {
            self.non_finite = true;
            return;
        }
        if value == 0.0 {
            return;
        }
        let bits = value.to_bits();
        let negative = bits >> 63 == 1;
        let exponent_bits = ((bits >> 52) & 0x7ff) as i32;
        let fraction = bits & ((1u64 << 52) - 1);
        // value = mantissa * 2^(exponent - 1074) with an integer mantissa.
        let (mantissa, shift) = if exponent_bits == 0 {
            (fraction, 0) // subnormal: fraction * 2^-1074
        } else {
            (fraction | (1u64 << 52), exponent_bits - 1)
        };
        debug_assert!(shift >= 0 && shift + 53 <= (LIMBS as i32 - 2) * LIMB_BITS as i32);
        let limb = (shift as u32 / LIMB_BITS) as usize;
        let wide = (mantissa as u128) << (shift as u32 % LIMB_BITS);
        let parts = [
            (wide & 0xffff_ffff) as i64,
            ((wide >> 32) & 0xffff_ffff) as i64,
            (wide >> 64) as i64,
        ];
        for (k, part) in parts.iter().enumerate() {
            if negative {
                self.limbs[limb + k] -= part;
            } else {
                self.limbs[limb + k] += part;
            }
        }
        self.pending += 1;
        if self.pending >= ADDS_BEFORE_CARRY {
            self.normalize();
        }
    }

    /// Add another accumulator (exact; the order of merging does not matter).
    pub fn merge(&mut self, other: &ExactSum) {
        let mut other = other.clone();
        other.normalize();
        self.normalize();
        for (a, b) in self.limbs.iter_mut().zip(other.limbs.iter()) {
            *a += b;
        }
        self.non_finite |= other.non_finite;
        self.normalize();
    }

    /// Propagate carries so that every limb but the top one lies in [0, 2^32).
    /// The represented integer does not change; the limbs become canonical.
    pub fn normalize(&mut self) {
        for k in 0..LIMBS - 1 {
            let carry = self.limbs[k] >> LIMB_BITS; // arithmetic shift: floor division
            self.limbs[k] -= carry << LIMB_BITS;
            self.limbs[k + 1] += carry;
        }
        self.pending = 0;
    }

    /// The canonical limbs (after `normalize`) and the non-finite flag: what
    /// ranks exchange to combine partial sums.
    pub fn to_parts(&self) -> (Vec<i64>, bool) {
        let mut n = self.clone();
        n.normalize();
        (n.limbs.to_vec(), n.non_finite)
    }

    /// Rebuild from limbs that are sums of canonical limbs of several ranks.
    pub fn from_parts(limbs: &[i64], non_finite: bool) -> Self {
        let mut s = Self::default();
        s.limbs.copy_from_slice(&limbs[..LIMBS]);
        s.non_finite = non_finite;
        s.normalize();
        s
    }

    /// The sum as an f64: the top 96 bits of the exact integer, rounded once by
    /// the u128 -> f64 conversion. A function of the exact sum only, so equal
    /// sums give equal bits.
    pub fn value(&self) -> f64 {
        if self.non_finite {
            return f64::NAN;
        }
        let mut n = self.clone();
        n.normalize();
        let negative = n.limbs[LIMBS - 1] < 0;
        if negative {
            // Two's complement negation across the limbs, then re-normalize.
            for l in n.limbs.iter_mut() {
                *l = -*l;
            }
            n.normalize();
        }
        let Some(top) = (0..LIMBS).rev().find(|&k| n.limbs[k] != 0) else {
            return 0.0;
        };
        let low = top.saturating_sub(2);
        let mut integer: u128 = 0;
        for k in (low..=top).rev() {
            integer = (integer << LIMB_BITS) | n.limbs[k] as u128;
        }
        let scale = (low as i32) * LIMB_BITS as i32 - ZERO_EXPONENT;
        let magnitude = integer as f64 * two_pow(scale);
        if negative {
            -magnitude
        } else {
            magnitude
        }
    }
}

/// 2^k for any k in the f64 range, exactly (by repeated exact scaling).
fn two_pow(mut k: i32) -> f64 {
    let mut out = 1.0;
    while k > 1000 {
        out *= 2f64.powi(1000);
        k -= 1000;
    }
    while k < -1000 {
        out *= 2f64.powi(-1000);
        k += 1000;
    }
    out * 2f64.powi(k)
}

/// Sum an iterator of values exactly.
pub fn exact_sum(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut s = ExactSum::new();
    for v in values {
        s.add(v);
    }
    s.value()
}
