//! The serial domain (src/domain/mod.rs, `Domain::serial`, used by the
//! relaxation inside tests and by `dropmpi check`): every reduction is the
//! identity, an exchange receives nothing, and the failure agreement
//! reports this rank's message.

use dropmpi::domain::Domain;
use dropmpi::exact_sum::ExactSum;

#[test]
fn serial_reductions_are_the_identity() {
    let d = Domain::serial();
    assert_eq!((d.rank, d.size, d.is_root()), (0, 1, true));
    assert!(d.communicator().is_none());
    assert_eq!(d.global_min(3.5), 3.5);
    assert_eq!(d.global_max(-2.0), -2.0);
    assert_eq!(d.global_max_array([1.0, -1.0, 0.5]), [1.0, -1.0, 0.5]);
    assert_eq!(d.global_sum_u64(7), 7);
    assert_eq!(d.global_sum_u64_vec(&[1, 2, 3]), [1, 2, 3]);
    assert_eq!(d.all_gather_u64(5), [5]);
    assert_eq!(d.all_gather_f64(&[1.5, 2.5]), [1.5, 2.5]);
    assert_eq!(d.row_offset(42), 0);
    assert!(d.any(true) && !d.any(false));
    // The exact sum's value, bit for bit: 1e16 + 1 - 1e16 = 1.
    let mut s = ExactSum::new();
    [1e16, 1.0, -1e16].iter().for_each(|&v| s.add(v));
    assert_eq!(d.global_exact_sum(&s), 1.0);
}

#[test]
fn serial_exchange_receives_nothing() {
    let d = Domain::serial();
    let (arrived, counts) = d.exchange_with_counts(&[Vec::new()], None);
    assert!(arrived.is_empty());
    assert_eq!(counts, [0]);
    assert!(d.exchange(&[Vec::new()], Some(&[0])).is_empty());
}

#[test]
fn serial_failures_are_this_ranks() {
    let d = Domain::serial();
    assert_eq!(d.first_message(None), None);
    assert_eq!(
        d.first_message(Some((3, "particle 3".into()))),
        Some("particle 3".into())
    );
    assert_eq!(d.agree(Ok(())), Ok(()));
    assert_eq!(d.agree(Err("cannot write".into())), Err("rank 0: cannot write".into()));
}
