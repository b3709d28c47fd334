//! The spring-network decks of docs/protocols.md §2 through the protocol framework.

mod common;

use common::temp_dir;
use contact_api::PropertyValue;
use harness::run_protocol;
use models::{Linear, SpringNetwork};

fn files(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn sn_tension_writes_one_wide_csv_and_one_svg_and_passes() {
    let dir = temp_dir("sn-tension");
    let report = run_protocol::<SpringNetwork>("sn-tension", &[], Some(&dir)).unwrap();
    assert!(report.passed(), "{}", report.render());
    assert!(report.checks.len() >= 15, "{}", report.render());
    assert_eq!(files(&dir), ["sn-tension.csv", "sn-tension.svg"]);
    let csv = std::fs::read_to_string(dir.join("sn-tension.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "step,normal_displacement,normal_stress_brittle,normal_stress_tendc,normal_stress_table"
    );
    // 3700 steps recorded every 10, plus step 0.
    assert_eq!(csv.lines().count(), 1 + 371);
    let svg = std::fs::read_to_string(dir.join("sn-tension.svg")).unwrap();
    for label in ["brittle", "tendc", "table"] {
        assert!(svg.contains(label));
    }
}

#[test]
fn sn_shear_writes_one_wide_csv_and_one_svg_and_passes() {
    let dir = temp_dir("sn-shear");
    let report = run_protocol::<SpringNetwork>("sn-shear", &[], Some(&dir)).unwrap();
    assert!(report.passed(), "{}", report.render());
    assert_eq!(files(&dir), ["sn-shear.csv", "sn-shear.svg"]);
    let csv = std::fs::read_to_string(dir.join("sn-shear.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "step,shear_displacement,shear_stress_c1,shear_stress_c2,shear_stress_c3,\
         shear_stress_c4,shear_stress_c5,shear_stress_c6"
    );
    assert_eq!(csv.lines().count(), 1 + 431);
    // Every closed-form expectation the issue lists is among the checks.
    let names: Vec<&str> = report.checks.iter().map(|c| c.name.as_str()).collect();
    for needle in [
        "c1: shear stress after breakage = 0",
        "c2: not healed",
        "c3: healed",
        "c6: end of slide 1 on the residual",
    ] {
        assert!(names.iter().any(|n| n.starts_with(needle)), "{needle}");
    }
}

#[test]
fn overrides_reach_every_contact_and_the_closed_forms_follow() {
    let sets = vec![
        ("sn_ten".to_string(), PropertyValue::Scalar(1.2e6)),
        ("kn".to_string(), PropertyValue::Scalar(1.1e11)),
    ];
    let report = run_protocol::<SpringNetwork>("sn-tension", &sets, None).unwrap();
    assert!(report.passed(), "{}", report.render());
    let peak = report
        .checks
        .iter()
        .find(|c| c.name.starts_with("brittle: peak"))
        .unwrap();
    assert_eq!(peak.expected, 1.2e6);
    let sets = vec![("sn_fa".to_string(), PropertyValue::Scalar(25.0))];
    let report = run_protocol::<SpringNetwork>("sn-shear", &sets, None).unwrap();
    assert!(report.passed(), "{}", report.render());
}

#[test]
fn the_decks_need_spring_network_properties() {
    let err = run_protocol::<Linear>("sn-tension", &[], None).unwrap_err();
    assert!(err.to_string().contains("sn_coh"), "{err}");
    assert_eq!(
        harness::protocol::default_model("sn-shear"),
        "springnetwork"
    );
    assert_eq!(harness::protocol::default_model("pull"), "linear");
}

#[test]
fn the_driver_feeds_the_poisson_context() {
    // A bonded compute-stiffness contact held still under a mean block stress σ̄ = −1e6·I:
    // the Poisson force is ν·A·(σ̄_t1t1 + σ̄_t2t2) = 0.25·0.25·(−2e6) = −1.25e5 N, only while
    // bonded.
    use contact_api::{ContactGeometry, GapInterval, Method};
    use harness::{ContactSetup, DriverConfig, Segment, run};
    use models::PoissonInput;
    use nalgebra::Matrix3;
    let g = ContactGeometry::faces(0.25, 0.5);
    let model = SpringNetwork {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    };
    let setup = ContactSetup::new("p", model, g)
        .with_methods([
            Method::ComputeStiffness {
                emod: 80e9,
                poisson: 0.25,
            },
            Method::Bond {
                gap: GapInterval::default(),
            },
        ])
        .with_motion([Segment::hold(5)])
        .with_context(PoissonInput::local(Matrix3::identity() * -1e6));
    let r = run(&DriverConfig::default(), vec![setup]).unwrap();
    let last = r.contacts[0].history.records.last().unwrap();
    assert!(
        (last.normal_force + 1.25e5).abs() < 1e-6,
        "{}",
        last.normal_force
    );
    assert_eq!(last.shear_force, [0.0, 0.0]);
}
