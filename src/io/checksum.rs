//! Content checksums of datasets. HDF5 checks neither raw data nor (in the
//! default file format) metadata, so a flipped byte in a data block would be
//! read back as a silently wrong number. Every dataset of a snapshot or a
//! checkpoint carries the attribute `checksum`: the wrapping sum over its
//! elements (row-major, all rows of the file) of a 64-bit mix of the
//! element's global index and its value's bits.
//!
//! A sum of per-element terms does not depend on who adds which elements:
//! each rank sums the rows it writes and the partial sums are added over
//! the ranks (an integer MPI sum, exact and order independent), so files
//! from any rank count carry the same checksums (`h5diff` compares
//! attributes too). The mix is a bijection of the value's bits for a given
//! index, so changing one element always changes the sum, and a change of
//! several elements goes unnoticed with a probability of about 2^-64.

/// Name of the checksum attribute on every dataset.
pub const ATTRIBUTE: &str = "checksum";

/// The bits of one element of a dataset.
pub trait Bits: Copy {
    fn bits(self) -> u64;
}

impl Bits for f64 {
    fn bits(self) -> u64 {
        self.to_bits()
    }
}

impl Bits for u64 {
    fn bits(self) -> u64 {
        self
    }
}

impl Bits for u8 {
    fn bits(self) -> u64 {
        u64::from(self)
    }
}

impl Bits for i32 {
    fn bits(self) -> u64 {
        u64::from(self as u32)
    }
}

/// The splitmix64 finaliser: a bijection of u64 with full avalanche.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The term of element `index` with value bits `bits`.
pub fn term(index: u64, bits: u64) -> u64 {
    mix(bits ^ mix(index.wrapping_add(0x9e37_79b9_7f4a_7c15)))
}

/// The partial checksum of `values`, the elements `first..first + len` of a
/// dataset in row-major order.
pub fn partial<T: Bits>(values: &[T], first: u64) -> u64 {
    values
        .iter()
        .enumerate()
        .fold(0u64, |sum, (k, v)| sum.wrapping_add(term(first + k as u64, v.bits())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_sums_add_up_to_the_whole_and_see_every_change() {
        let values: Vec<f64> = (0..100).map(|k| k as f64 * 0.37 - 5.0).collect();
        let whole = partial(&values, 0);
        for cut in [0, 1, 37, 99, 100] {
            let (a, b) = values.split_at(cut);
            assert_eq!(partial(a, 0).wrapping_add(partial(b, cut as u64)), whole);
        }
        // One flipped bit anywhere, or two elements swapped, change it.
        for k in 0..values.len() {
            for bit in [0, 17, 52, 63] {
                let mut v = values.clone();
                v[k] = f64::from_bits(v[k].to_bits() ^ (1 << bit));
                assert_ne!(partial(&v, 0), whole, "element {k} bit {bit}");
            }
        }
        let mut swapped = values.clone();
        swapped.swap(3, 4);
        assert_ne!(partial(&swapped, 0), whole);
        // Other element types.
        assert_ne!(partial(&[1u8, 0], 0), partial(&[0u8, 1], 0));
        assert_ne!(partial(&[-1i32], 0), partial(&[1i32], 0));
        assert_ne!(partial(&[5u64], 0), partial(&[5u64], 1));
    }
}
