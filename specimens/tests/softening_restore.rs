//! Save/restore of a bonded soft-bond assembly in the middle of failure: bonds softening and
//! broken, slip history, a moving periodic cell. The restored run must continue bit for bit
//! (issue 5, item 7), on any thread count (item 10), which checks that every piece of the
//! soft-bond contact state (softening elongations, bond status, slip flags, energies) and of
//! the solver (domain strain rate, timestep, skin bookkeeping) is in the checkpoint.

use nalgebra::Vector3;
use specimens::bench::in_pool;
use specimens::bonding::{BondVariant, bond_variant};
use specimens::{BrickParams, Solver, brick_genesis};

/// Index of the softening and the broken-in-tension counts in `Solver::bond_counts`.
const SOFTENING: usize = 2;
const BROKEN_TENSION: usize = 4;

#[test]
fn a_softening_brick_restores_and_continues_bit_for_bit_on_one_and_two_threads() {
    let (iso, _) = brick_genesis(&BrickParams {
        resolution: 5.0,
        ..Default::default()
    })
    .expect("genesis");
    // S10 of docs/protocols.md §1.2: softening bonds (ζ = 10) that break at zero strength.
    let variant = BondVariant {
        tag: "S10".into(),
        soft: 10.0,
        cut: 0.0,
        ..Default::default()
    };
    let (mut a, _) = bond_variant(iso, &variant).expect("bond");
    // Pull the periodic cell along z until bonds soften and some have broken.
    a.domain_mut()
        .set_strain_rate(Vector3::new(0.0, 0.0, 5.0))
        .expect("rate");
    let mut pulled = 0;
    while pulled < 60_000 {
        a.cycle(500).expect("cycle");
        pulled += 500;
        let n = a.bond_counts();
        if n[SOFTENING] >= 5 && n[BROKEN_TENSION] >= 5 {
            break;
        }
    }
    let n = a.bond_counts();
    assert!(
        n[SOFTENING] >= 5 && n[BROKEN_TENSION] >= 5,
        "after {pulled} cycles: {n:?}"
    );
    let bytes = a.to_checkpoint_bytes().expect("save");
    let path = std::path::Path::new("softening.ckpt");
    let b = Solver::<models::SoftBond>::from_checkpoint_bytes(&bytes, path).expect("load");
    // The restored state serialises to the same bytes.
    assert_eq!(b.to_checkpoint_bytes().expect("save again"), bytes);
    // Both continue through more softening and breakage: the original on one thread, the
    // restored copy on two.
    let a_end = in_pool(1, || {
        let mut a = a;
        a.cycle(2000).map(|_| a)
    })
    .expect("continue");
    let b_end = in_pool(2, || {
        let mut b = b;
        b.cycle(2000).map(|_| b)
    })
    .expect("continue restored");
    assert_ne!(
        a_end.bond_counts(),
        n,
        "the continuation must change bond states to test anything"
    );
    assert_eq!(a_end.cycle_count(), b_end.cycle_count());
    assert_eq!(
        a_end.to_checkpoint_bytes().expect("a"),
        b_end.to_checkpoint_bytes().expect("b")
    );
}
