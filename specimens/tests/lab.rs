//! The brick lab tests on a small bonded brick (resolution 5, ~280 balls; genesis ~25k cycles,
//! each test a few thousand): the set-up, `tt` end to end with its files and reproducibility,
//! `ucs2` against `tt`, and the `triax` servo with the safety cap.

use specimens::bonding::{BondVariant, bond_variant};
use specimens::domain::Boundary;
use specimens::lab::{LabParams, LabSpec, LabTest, prepare, run_test};
use specimens::{BrickParams, Solver, brick_genesis};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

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

fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn setup_makes_a_free_brick_with_grips_gauges_and_sphere() {
    let mut s = bonded().clone();
    let l = s.domain().lengths();
    let c = s.domain().centre();
    let bonds_before = s.bond_counts()[1];
    let st = prepare(&mut s, 0.0).expect("set-up");
    // Grips on both ends, and only near the z faces (within one ball diameter + skin).
    assert!(!st.top.is_empty() && !st.bottom.is_empty());
    let reach = 2.0 * s.balls().max_radius() + s.skin();
    for &b in &st.top {
        assert!(s.balls().pos()[b].z > c.z + 0.5 * l.z - reach, "ball {b}");
    }
    for &b in &st.bottom {
        assert!(s.balls().pos()[b].z < c.z - 0.5 * l.z + reach, "ball {b}");
    }
    // The dropped contacts are the periodic ones: what is left is a free brick.
    assert!(st.removed > 0);
    assert_eq!(s.domain().condition(), [Boundary::Stop; 3]);
    assert!((s.domain().lengths() - 1.5 * l).norm() < 1e-12 * l.norm());
    assert_eq!(
        st.rebonded, 0,
        "a fresh bonded state has every touching contact bonded"
    );
    assert!(st.bonds < bonds_before && bonds_before - st.bonds <= st.removed);
    assert!(s.contacts().outputs().iter().all(|o| o.active));
    // Gauges span the cell (within a ball diameter of each face) and give zero strain now.
    for k in 0..3 {
        assert!(st.gauge_lengths[k] > l[k] - 4.0 * s.balls().max_radius());
        assert!(st.gauge_lengths[k] <= l[k] + 2.0 * s.balls().max_radius());
    }
    assert_eq!(st.strains(s.balls().pos()), nalgebra::Vector3::zeros());
    assert!((st.sphere_radius - 0.45 * l.min()).abs() < 1e-15);
    // A second set-up on a stop domain is refused with a clear message.
    let e = prepare(&mut s, 0.0).unwrap_err().to_string();
    assert!(e.contains("periodic"), "{e}");
}

#[test]
fn tt_breaks_in_tension_writes_its_files_and_repeats_bit_for_bit() {
    let out = out_dir("lab-tt");
    let spec = LabSpec::new(LabTest::Tt, 1.0, None, "S0");
    let params = LabParams::default();
    let a = run_test(bonded(), &spec, &params, Some(&out)).expect("tt");
    let s = &a.summary;
    assert!(s.reached, "{}", s.stop_reason);
    assert_eq!(s.stop_reason, "post-peak");
    // Brittle bonds of σc = 20 MPa: the brick fails in tension at a fraction of σc (a few
    // MPa; the PFC example gives ~8 MPa), with E of the order of E* = 50 GPa (a few tenths).
    assert!(
        s.peak_stress_pa > 2e6 && s.peak_stress_pa < 20e6,
        "{}",
        s.peak_stress_pa
    );
    assert!(s.strain_at_peak > 0.0 && s.strain_at_peak < 1e-3);
    assert!(
        s.youngs_modulus_pa > 5e9 && s.youngs_modulus_pa < 50e9,
        "{}",
        s.youngs_modulus_pa
    );
    assert!(
        s.poisson_ratio > 0.0 && s.poisson_ratio < 0.5,
        "{}",
        s.poisson_ratio
    );
    // Peak/E is the strain at peak for a linear pre-peak branch, to within the curvature.
    let ratio = s.peak_stress_pa / s.youngs_modulus_pa / s.strain_at_peak;
    assert!(ratio > 0.7 && ratio <= 1.05, "{ratio}");
    assert!(s.bonds_broken_tension > 0 && s.bonds_broken_tension < s.bonds_total);
    assert_eq!(
        s.bonds_broken_shear, 0,
        "S0 in tension: no shear failure expected"
    );
    // The stop condition: the last sample is below half the running peak, no earlier armed
    // sample was.
    let mut max = 0.0f64;
    for (k, r) in a.rows.iter().enumerate() {
        max = max.max(r.stress[2]);
        let stops = r.strain[2] >= params.arm_strain && r.stress[2] < 0.5 * max;
        assert_eq!(stops, k + 1 == a.rows.len(), "row {k}");
    }
    // Files.
    let dir = out.join(&spec.name);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    for key in [
        "test",
        "variant",
        "strain_rate",
        "confinement_pa",
        "peak_stress_pa",
        "strain_at_peak",
        "youngs_modulus_pa",
        "poisson_ratio",
        "bonds_total",
        "bonds_broken_tension",
        "bonds_broken_shear",
        "cycles",
        "wall_seconds",
        "balls",
        "stop_reason",
    ] {
        assert!(json.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(json["test"], "tt");
    assert_eq!(json["peak_stress_pa"].as_f64(), Some(s.peak_stress_pa));
    let csv = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    assert_eq!(csv.lines().count(), a.rows.len() + 1);
    assert!(csv.starts_with("cycle,e_xx,e_yy,e_zz,sxx_pa,syy_pa,szz_pa,secant_modulus_pa"));
    assert!(
        std::fs::read_to_string(dir.join("stress_strain.svg"))
            .unwrap()
            .contains("<svg")
    );
    for snap in ["start", "peak", "end"] {
        let c = std::fs::read_to_string(dir.join(format!("vtk/{snap}-contacts.vtu"))).unwrap();
        assert!(c.contains("bond_status"), "{snap}");
    }
    // Reproducible: without files, and on 2 threads, the same rows bit for bit.
    let b = specimens::bench::in_pool(2, || run_test(bonded(), &spec, &params, None))
        .expect("tt again");
    assert_eq!(a.rows, b.rows);
    assert_eq!(a.summary.cycles, b.summary.cycles);
}

#[test]
fn ucs2_is_several_times_stronger_than_tt2_and_fails_post_peak() {
    let params = LabParams::default();
    let t = run_test(
        bonded(),
        &LabSpec::new(LabTest::Tt2, 1.0, None, "S0"),
        &params,
        None,
    )
    .expect("tt2");
    let c = run_test(
        bonded(),
        &LabSpec::new(LabTest::Ucs2, 1.0, None, "S0"),
        &params,
        None,
    )
    .expect("ucs2");
    assert!(t.summary.reached && c.summary.reached);
    assert!(t.summary.peak_stress_pa > 0.0 && c.summary.peak_stress_pa < 0.0);
    let ct = c.summary.peak_stress_pa.abs() / t.summary.peak_stress_pa;
    assert!(ct > 2.0 && ct < 20.0, "compression/tension ratio {ct}");
    // Same elastic brick both ways: secant moduli within 25 %.
    let (et, ec) = (t.summary.youngs_modulus_pa, c.summary.youngs_modulus_pa);
    assert!((et - ec).abs() < 0.25 * et, "{et} vs {ec}");
    // Post-peak: the last sample has risen above 0.8 × the minimum.
    let last = c.rows.last().unwrap().stress[2];
    assert!(last > 0.8 * c.summary.peak_stress_pa);
    assert!(c.summary.bonds_broken_tension > 0);
}

#[test]
fn triax_servo_reaches_confinement_and_the_cycle_cap_is_reported() {
    let p = -1e6;
    let params = LabParams {
        max_cycles: 3000,
        ..Default::default()
    };
    let spec = LabSpec::new(LabTest::Triax, 1.0, Some(p), "S0");
    assert_eq!(spec.name, "triax-S0-p1000kPa");
    let o = run_test(bonded(), &spec, &params, None).expect("triax");
    let s = &o.summary;
    // The isotropic stage met protocols.md's tolerance 1e-5 on every axis.
    let first = o.rows[0];
    for k in 0..3 {
        assert!(
            (first.stress[k] - p).abs() <= 1e-5 * p.abs(),
            "{:?}",
            first.stress
        );
    }
    assert!(s.servo_cycles.unwrap() < params.servo_max_cycles);
    // 3000 cycles is past 2e-4 of axial strain but far from the peak: E is there, the run
    // says it did not reach its stop condition.
    assert!(!s.reached);
    assert!(s.stop_reason.contains("did not reach"), "{}", s.stop_reason);
    assert!(
        s.youngs_modulus_pa > 5e9 && s.youngs_modulus_pa < 50e9,
        "{}",
        s.youngs_modulus_pa
    );
    assert!(s.poisson_ratio > 0.0 && s.poisson_ratio < 0.5);
    // The lateral servo holds sxx, syy near p while szz grows in compression.
    let last = o.rows.last().unwrap();
    assert!(last.stress[2] < p - 1e6);
    for k in 0..2 {
        assert!(
            (last.stress[k] - p).abs() < 0.05 * p.abs(),
            "{:?}",
            last.stress
        );
    }
    // Bad input is an error naming the value, not a panic.
    let bad = LabSpec::new(LabTest::Triax, 1.0, Some(1e5), "S0");
    let e = run_test(bonded(), &bad, &params, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("confinement") && e.contains("100000"), "{e}");
}
