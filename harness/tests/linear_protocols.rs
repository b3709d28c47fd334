//! The generic protocols on the PFC linear model: every closed-form check passes, files are
//! written, overrides win over the protocol defaults.

mod common;

use common::temp_dir;
use contact_api::PropertyValue;
use harness::run_protocol;
use harness::verify::text_table;
use models::Linear;

#[test]
fn pull_on_linear_passes_its_closed_form_checks() {
    let dir = temp_dir("linear-pull");
    let rep = run_protocol::<Linear>("pull", &[], Some(&dir)).unwrap();
    println!("{}", rep.render());
    assert!(rep.checks.len() >= 5);
    assert!(rep.passed(), "{}", text_table(&rep.checks));
    let h = &rep.histories[0];
    // 1000 steps closing, 2000 opening; peak compression kn·overlap = 1e6 · 1e-5 = 10 N.
    assert_eq!(h.steps, 3000);
    let peak = h.peaks.compression.unwrap();
    assert!((peak.force + 10.0).abs() < 1e-8, "{}", peak.force);
    assert!(h.peaks.tension.is_none());
    assert_eq!(rep.files.len(), 2);
    let csv = std::fs::read_to_string(&rep.files[0]).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3000 / 5 + 1);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn user_overrides_win_over_protocol_defaults() {
    let sets = vec![("kn".to_string(), PropertyValue::Scalar(2e6))];
    let rep = run_protocol::<Linear>("pull", &sets, None).unwrap();
    assert!(rep.passed(), "{}", text_table(&rep.checks));
    let peak = rep.histories[0].peaks.compression.unwrap();
    assert!((peak.force + 20.0).abs() < 1e-8, "{}", peak.force);
    assert!(rep.files.is_empty());
    let bad = vec![("kn".to_string(), PropertyValue::Scalar(-1.0))];
    let e = run_protocol::<Linear>("pull", &bad, None).unwrap_err();
    assert!(e.to_string().contains("kn"), "{e}");
}

#[test]
fn shear_on_linear_slides_at_the_coulomb_limit() {
    let rep = run_protocol::<Linear>("shear", &[], None).unwrap();
    println!("{}", rep.render());
    assert!(rep.passed(), "{}", text_table(&rep.checks));
    let last = rep.histories[0].records.last().unwrap();
    // |Fn| = kn·overlap = 10 N, fric 0.5 → |Fs| = 5 N.
    assert!((last.shear_force_magnitude() - 5.0).abs() < 1e-10);
    assert!(last.energies.slip > 0.0);
}
