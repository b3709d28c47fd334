//! The energy balance of whole specimens (`energies = true`, crate::energy): on the quick
//! resolution-5 brick (tension `tt`, unconfined compression `ucs` by platens and `ucs2` by
//! the domain, confined compression `triax`), `W = ΔU + ΔK + D` within the tolerance that
//! docs/stability.md §4 derives, and the bookkeeping changes no result.

use specimens::bonding::{BondVariant, bond_variant};
use specimens::lab::{LabParams, LabSpec, LabTest, run_test};
use specimens::{BrickParams, Solver, brick_genesis};
use std::sync::OnceLock;

/// The residual a run may leave (J), docs/stability.md §4.2: the kinetic energy at half
/// steps against the trapezoid work leaves telescoping end terms of at most one step's work,
/// `2·|W|/N` over N cycles (the power at the end at most twice its mean), and a step in which
/// a contact changes branch (a bond breaks or softens, a contact starts to slip) is booked
/// with the force at one end of the step, an error below what that step booked: in all at
/// most the energy booked on those branches.
fn allowed(e: &specimens::energy::EnergyBalance, cycles: u64) -> f64 {
    2.0 * e.boundary_work.abs() / cycles as f64 + e.bonds + e.friction
}

fn bonded() -> &'static Solver<models::SoftBond> {
    static S: OnceLock<Solver<models::SoftBond>> = OnceLock::new();
    S.get_or_init(|| {
        let p = BrickParams {
            resolution: 5.0,
            ..Default::default()
        };
        let (iso, _) = brick_genesis(&p).expect("genesis");
        bond_variant(iso, &BondVariant::default()).expect("bond").0
    })
}

fn check(test: LabTest, confinement: Option<f64>, max_cycles: u64, elastic: bool) {
    let on = LabParams {
        energies: true,
        max_cycles,
        ..Default::default()
    };
    let off = LabParams {
        energies: false,
        ..on
    };
    let spec = LabSpec::new(test, 1.0, confinement, "S0");
    let a = run_test(bonded(), &spec, &on, None).expect("with energies");
    let b = run_test(bonded(), &spec, &off, None).expect("without");
    // Same motion, same rows, bit for bit.
    assert_eq!(a.rows, b.rows, "{}", spec.name);
    assert!(b.summary.energy.is_none());
    let e = a.summary.energy.expect("energy balance");
    println!(
        "{}: W {:.4e} J, dU {:.4e}, dK {:.4e}, D {:.4e} (friction {:.3e}, dashpot {:.3e}, \
         bonds {:.3e}, damping {:.3e}, removed {:.3e}), residual {:.3e}, relative {:.3e}, \
         cycles {}",
        spec.name,
        e.boundary_work,
        e.strain_change,
        e.kinetic_change,
        e.dissipation,
        e.friction,
        e.dashpot,
        e.bonds,
        e.damping,
        e.removed,
        e.residual,
        e.relative_error,
        a.summary.cycles
    );
    assert!(e.is_finite());
    // Loading puts energy in, the contacts store some and damping and breakage take some out.
    assert!(
        e.boundary_work > 0.0 && e.strain > 0.0 && e.dissipation > 0.0,
        "{e:?}"
    );
    let allowed = allowed(&e, a.summary.cycles);
    assert!(
        e.residual.abs() <= allowed,
        "{}: residual {:.3e} J > allowed {allowed:.3e} J",
        spec.name,
        e.residual
    );
    if elastic {
        // No bond broke: only the end terms are left.
        assert!(e.bonds < 1e-9 * e.boundary_work, "{e:?}");
        assert!(e.relative_error <= 2.0 / a.summary.cycles as f64, "{e:?}");
    }
    // The summary carries it.
    let json = serde_json::to_string(&a.summary).unwrap();
    assert!(json.contains("\"relative_error\""), "{json}");
}

#[test]
fn tension_balances() {
    check(LabTest::Tt, None, 2_000_000, false);
}

/// `ucs` up to the onset of failure (4000 cycles, e_zz ≈ −3e-4, no bond broken yet): only
/// the end terms are left.
#[test]
fn unconfined_compression_by_platens_balances_before_failure() {
    check(LabTest::Ucs, None, 4000, true);
}

/// `ucs` over the whole run, past its peak to the post-peak stop (about 21 600 cycles, some
/// 250 bonds broken), within the same bound as the other breaking runs. Before the lab
/// set-up rebuilt its contact list, this run gained 0.58 J against 0.064 J of platen work
/// (docs/stability.md §4.3).
#[test]
fn unconfined_compression_by_platens_balances_past_its_peak() {
    check(LabTest::Ucs, None, 2_000_000, false);
}

#[test]
fn unconfined_compression_by_the_domain_balances() {
    check(LabTest::Ucs2, None, 2_000_000, false);
}

#[test]
fn confined_compression_balances() {
    check(LabTest::Triax, Some(-1e6), 3000, false);
}

#[test]
fn the_energies_scene_key_is_parsed_and_checked() {
    use specimens::scene;
    use std::path::Path;
    let text = |v: &str| {
        format!(
            "energies = {v}\n[[steps]]\nkind = \"genesis\"\n[[steps]]\nkind = \"lab\"\ntest = \"tt\"\n"
        )
    };
    let on = scene::parse(Path::new("s.toml"), &text("true")).expect("energies = true");
    assert!(on.energies);
    let off = scene::parse(Path::new("s.toml"), "[[steps]]\nkind = \"genesis\"\n").unwrap();
    assert!(!off.energies, "default off");
    let e = scene::parse(Path::new("s.toml"), &text("3"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.toml") && e.contains("energies"), "{e}");
    assert!(e.contains("line 1"), "{e}");
}
