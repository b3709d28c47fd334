//! The soft-bond protocols run, write their files, and every closed-form check passes.

use contact_api::PropertyValue;
use harness::run_protocol;
use models::SoftBond;

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("bondlab-sb-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn every_softbond_protocol_passes_its_checks() {
    for name in ["pull", "pull-unload", "shear-bond", "bend", "twist"] {
        let dir = scratch(name);
        let r = run_protocol::<SoftBond>(name, &[], Some(&dir)).unwrap();
        assert!(!r.checks.is_empty(), "{name}: no checks");
        assert!(r.passed(), "{name}:\n{}", r.render());
        assert!(dir.join(format!("{name}.csv")).exists());
        assert!(dir.join(format!("{name}.svg")).exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn pull_runs_three_variants_or_the_users_one() {
    let r = run_protocol::<SoftBond>("pull", &[], None).unwrap();
    let labels: Vec<_> = r.histories.iter().map(|h| h.label.as_str()).collect();
    assert_eq!(labels, ["zeta0_gamma1", "zeta10_gamma0", "zeta20_gamma0"]);
    let over = vec![
        ("sb_soft".to_string(), PropertyValue::Scalar(5.0)),
        ("sb_cut".to_string(), PropertyValue::Scalar(0.2)),
    ];
    let r = run_protocol::<SoftBond>("pull", &over, None).unwrap();
    assert_eq!(r.histories.len(), 1);
    assert!(r.passed(), "{}", r.render());
    // Summary reports the failure mode and the opening at breakage.
    assert!(r.summary.contains("tension"), "{}", r.summary);
}

#[test]
fn shear_bond_with_a_friction_angle_checks_mohr_coulomb() {
    let over = vec![("sb_fa".to_string(), PropertyValue::Scalar(30.0))];
    let r = run_protocol::<SoftBond>("shear-bond", &over, None).unwrap();
    assert!(r.passed(), "{}", r.render());
    // Three different strengths: compression raises it, tension lowers it.
    let peaks: Vec<f64> = r
        .histories
        .iter()
        .map(|h| h.peaks.shear.unwrap().0)
        .collect();
    assert!(peaks[0] > peaks[1] && peaks[1] > peaks[2], "{peaks:?}");
}

#[test]
fn softbond_protocols_on_linear_fail_cleanly_or_run() {
    // Linear has no area: the stress-controlled protocols report a clear error, no panic.
    for name in ["shear-bond", "bend", "twist"] {
        let err = run_protocol::<models::Linear>(name, &[], None).unwrap_err();
        assert!(!err.to_string().is_empty());
    }
}
