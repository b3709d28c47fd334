//! Driver bookkeeping: displacement accumulation, gap update, record cadence, stop rules,
//! normal-stress feedback, context, work integration, and setting errors.

mod common;

use common::TestSpring;
use contact_api::{BondStatus, ContactGeometry, Events, GapInterval, Method};
use harness::driver::{ContactSetup, DriverConfig, StopRule, run};
use harness::{HarnessError, Segment};
use nalgebra::Vector3;

const BOND: Method = Method::Bond {
    gap: GapInterval {
        low: f64::NEG_INFINITY,
        high: 0.0,
    },
};

fn geom() -> ContactGeometry {
    ContactGeometry::balls(1e-3, 1e-3)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

#[test]
fn displacements_rotations_and_gap_accumulate_over_segments() {
    let dt = 1e-3;
    let v = 1e-6; // m/s
    let w = 2e-3; // rad/s
    let setup = ContactSetup::new("a", TestSpring::default(), geom().with_gap(-1e-9))
        .with_methods([BOND])
        .with_motion([
            Segment::open(10, v),
            Segment::hold(5),
            Segment::slide(7, v, [3.0, 4.0]),
            Segment::close(4, v),
            Segment::twist(3, w),
            Segment::bend(2, w, [0.0, 1.0]),
        ]);
    let cfg = DriverConfig {
        dt,
        record_every: 3,
        ..DriverConfig::default()
    };
    let r = run(&cfg, vec![setup]).unwrap();
    let h = &r.contacts[0].history;
    assert_eq!(h.steps, 31);
    let last = h.records.last().unwrap();
    assert_eq!(last.step, 31);
    let un = (10.0 - 4.0) * v * dt;
    assert!(
        rel(last.normal_displacement, un) < 1e-12,
        "{}",
        last.normal_displacement
    );
    assert!(rel(last.gap, -1e-9 + un) < 1e-12);
    assert!(rel(r.contacts[0].geometry.gap, -1e-9 + un) < 1e-12);
    let s = 7.0 * v * dt;
    assert!(rel(last.shear_displacement[0], 0.6 * s) < 1e-12);
    assert!(rel(last.shear_displacement[1], 0.8 * s) < 1e-12);
    assert!(rel(last.shear_displacement_magnitude(), s) < 1e-12);
    assert!(rel(last.twist_rotation, 3.0 * w * dt) < 1e-12);
    assert_eq!(last.bending_rotation[0], 0.0);
    assert!(rel(last.bending_rotation[1], 2.0 * w * dt) < 1e-12);
    // Bonded incremental springs: F = k·u exactly (up to rounding).
    assert!(rel(last.normal_force, 1e6 * un) < 1e-9);
    assert!(rel(last.shear_force_magnitude(), 5e5 * s) < 1e-9);
    // Cadence: 0, 3, …, 30, then the last step 31.
    let steps: Vec<u64> = h.records.iter().map(|r| r.step).collect();
    let mut expected: Vec<u64> = (0..=30).step_by(3).collect();
    expected.push(31);
    assert_eq!(steps, expected);
    assert!(rel(h.records[1].time, 3.0 * dt) < 1e-15);
}

#[test]
fn work_equals_strain_energy_for_elastic_springs() {
    let setup = ContactSetup::new("a", TestSpring::default(), geom())
        .with_methods([BOND])
        .with_motion([
            Segment::open(100, 1e-6).with_velocity(Vector3::new(1e-6, 5e-7, -2e-7)),
            Segment::close(30, 1e-6).with_spin(Vector3::new(1e-3, 2e-3, 0.0)),
        ]);
    let cfg = DriverConfig {
        dt: 1e-2,
        ..DriverConfig::default()
    };
    let r = run(&cfg, vec![setup]).unwrap();
    for rec in &r.contacts[0].history.records[1..] {
        // Trapezoidal work of a linear spring is exact: relative 1e-9.
        assert!(
            rel(rec.work, rec.energies.strain) < 1e-9,
            "step {}: work {} strain {}",
            rec.step,
            rec.work,
            rec.energies.strain
        );
    }
}

#[test]
fn stop_rule_ends_the_run_a_fixed_number_of_steps_after_breakage() {
    // ften = 5 N, kn = 1e6 N/m, 1e-8 m per step: F crosses 5 N at step 501 (5.01 N > 5 N).
    let setup = ContactSetup::new("a", TestSpring::default(), geom())
        .with_methods([BOND])
        .with_motion([Segment::open(100_000, 1e-8 / 1e-6)]);
    let cfg = DriverConfig {
        dt: 1e-6,
        record_every: 1000,
        stop: StopRule::AfterBondsBroken { extra_steps: 20 },
        ..DriverConfig::default()
    };
    let r = run(&cfg, vec![setup]).unwrap();
    let h = &r.contacts[0].history;
    let b = h.peaks.breakage.expect("bond must break");
    assert_eq!(b.step, 501);
    assert_eq!(h.steps, 521);
    assert_eq!(r.steps, 521);
    assert_eq!(h.records.last().unwrap().step, 521);
    assert_eq!(
        h.records.last().unwrap().bond_status,
        BondStatus::BrokenTension
    );
    // Events since the previous record include the breakage.
    assert!(
        h.records
            .last()
            .unwrap()
            .events
            .contains(Events::BOND_BROKE_TENSION)
    );
    let peak = h.peaks.tension.unwrap();
    assert_eq!(peak.step, 500);
    assert!(rel(peak.force, 5.0) < 1e-9);
    assert!(rel(b.normal_displacement, 501.0 * 1e-8) < 1e-9);
}

#[test]
fn stop_rule_after_all_inactive_and_step_cap() {
    let mk = |label: &str| {
        ContactSetup::new(label, TestSpring::default(), geom())
            .with_motion([Segment::close(10, 1.0), Segment::open(1000, 1.0)])
    };
    let cfg = DriverConfig {
        dt: 1e-9,
        record_every: 100,
        stop: StopRule::AfterAllInactive { extra_steps: 3 },
        ..DriverConfig::default()
    };
    let r = run(&cfg, vec![mk("a"), mk("b")]).unwrap();
    // Gap returns to 0 (still touching) at step 20 and opens at step 21: stop at 24.
    assert_eq!(r.steps, 24);
    for c in &r.contacts {
        assert_eq!(c.history.records.last().unwrap().step, 24);
        assert!(!c.history.records.last().unwrap().active);
    }
    let capped = DriverConfig {
        max_steps: Some(15),
        stop: StopRule::Never,
        ..cfg
    };
    let r = run(&capped, vec![mk("a")]).unwrap();
    assert_eq!(r.steps, 15);
    assert_eq!(r.contacts[0].history.records.last().unwrap().step, 15);
}

#[test]
fn normal_stress_feedback_converges_to_the_target() {
    let model = TestSpring {
        user_area: 1e-6,
        ..TestSpring::default()
    };
    let target = -2e6; // Pa: 2 N of compression on 1 mm²
    let setup = ContactSetup::new("a", model, geom().with_gap(1e-7)).with_motion([
        Segment::normal_stress(60, target),
        Segment::normal_stress(40, target).with_velocity(Vector3::new(0.0, 1e-3, 0.0)),
    ]);
    let cfg = DriverConfig {
        dt: 1e-6,
        stress_relaxation: 0.5,
        ..DriverConfig::default()
    };
    let r = run(&cfg, vec![setup]).unwrap();
    let recs = &r.contacts[0].history.records;
    // Stated tolerance: relative error below 1e-9 after 60 steps with relaxation 0.5
    // (error x 0.5 per step once touching) and held there while sliding.
    for rec in recs.iter().filter(|r| r.step >= 60) {
        let s = rec.normal_stress().unwrap();
        assert!(rel(s, target) < 1e-9, "step {}: {s}", rec.step);
    }
    assert!(recs.last().unwrap().shear_displacement[0] > 0.0);
}

#[test]
fn normal_stress_feedback_with_full_relaxation_lands_in_one_step() {
    let model = TestSpring {
        user_area: 1e-6,
        ..TestSpring::default()
    };
    let setup = ContactSetup::new("a", model, geom())
        .with_methods([BOND])
        .with_motion([Segment::normal_stress(3, 3e6)]);
    let cfg = DriverConfig {
        stress_relaxation: 1.0,
        ..DriverConfig::default()
    };
    let r = run(&cfg, vec![setup]).unwrap();
    let s = r.contacts[0].history.records[1].normal_stress().unwrap();
    assert!(rel(s, 3e6) < 1e-12);
}

#[test]
fn normal_stress_without_area_is_a_clear_error() {
    let setup = ContactSetup::new("lin", TestSpring::default(), geom())
        .with_motion([Segment::hold(2), Segment::normal_stress(5, -1e6)]);
    let err = run(&DriverConfig::default(), vec![setup]).unwrap_err();
    assert!(
        matches!(err, HarnessError::NoArea { segment: 1, .. }),
        "{err}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("lin") && msg.contains("test_spring") && msg.contains("area"),
        "{msg}"
    );
}

#[test]
fn context_closure_runs_every_step() {
    let setup = ContactSetup::new("a", TestSpring::default(), geom())
        .with_methods([BOND])
        .with_motion([Segment::hold(4)])
        .with_context_fn(|input, ctx: &mut f64| *ctx = input.step as f64);
    let r = run(&DriverConfig::default(), vec![setup]).unwrap();
    let f: Vec<f64> = r.contacts[0]
        .history
        .records
        .iter()
        .map(|r| r.normal_force)
        .collect();
    assert_eq!(f, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
    let fixed = ContactSetup::new("b", TestSpring::default(), geom())
        .with_methods([BOND])
        .with_motion([Segment::hold(2)])
        .with_context(0.25);
    let r = run(&DriverConfig::default(), vec![fixed]).unwrap();
    assert_eq!(r.contacts[0].history.records[2].normal_force, 0.25);
}

#[test]
fn bad_settings_are_errors_naming_the_value() {
    let ok =
        || ContactSetup::new("a", TestSpring::default(), geom()).with_motion([Segment::hold(1)]);
    let e = run(
        &DriverConfig {
            dt: 0.0,
            ..DriverConfig::default()
        },
        vec![ok()],
    )
    .unwrap_err();
    assert!(e.to_string().contains("dt = 0"), "{e}");
    let e = run(
        &DriverConfig {
            stress_relaxation: 1.5,
            ..DriverConfig::default()
        },
        vec![ok()],
    )
    .unwrap_err();
    assert!(e.to_string().contains("(0, 1]"), "{e}");
    let e = run(&DriverConfig::default(), vec![ok(), ok()]).unwrap_err();
    assert!(e.to_string().contains("label"), "{e}");
    let e = run::<TestSpring>(&DriverConfig::default(), vec![]).unwrap_err();
    assert!(e.to_string().contains("at least one contact"), "{e}");
    let no_motion = ContactSetup::new("a", TestSpring::default(), geom());
    assert!(run(&DriverConfig::default(), vec![no_motion]).is_err());
    let bad_seg = ContactSetup::new("a", TestSpring::default(), geom())
        .with_motion([Segment::open(3, f64::NAN)]);
    let e = run(&DriverConfig::default(), vec![bad_seg]).unwrap_err();
    assert!(e.to_string().contains("segment 0 velocity"), "{e}");
    let bad_model = ContactSetup::new(
        "a",
        TestSpring {
            kn: 0.0,
            ..TestSpring::default()
        },
        geom(),
    )
    .with_motion([Segment::hold(1)]);
    let e = run(&DriverConfig::default(), vec![bad_model]).unwrap_err();
    assert!(e.to_string().contains("kn"), "{e}");
    let bad_geom = ContactSetup::new(
        "a",
        TestSpring::default(),
        ContactGeometry::balls(-1.0, 1.0),
    )
    .with_motion([Segment::hold(1)]);
    assert!(run(&DriverConfig::default(), vec![bad_geom]).is_err());
}

#[test]
fn a_stepper_given_the_increments_of_a_run_records_the_same_bits() {
    use harness::driver::Stepper;
    let dt = 1e-6;
    let segments = [
        Segment::close(40, 1e-2),
        Segment::slide(30, 1e-2, [0.6, 0.8]),
        Segment::open(50, 1e-2),
    ];
    let setup = || {
        ContactSetup::new(
            "s",
            models::Linear {
                fric: 0.5,
                ..Default::default()
            },
            geom(),
        )
        .with_methods([Method::Deformability {
            emod: 1e8,
            kratio: 2.5,
        }])
    };
    let config = DriverConfig {
        dt,
        record_every: 1,
        ..Default::default()
    };
    let r = run(&config, vec![setup().with_motion(segments)]).unwrap();
    let want = &r.contacts[0].history.records;
    let mut s = Stepper::new(config, setup()).unwrap();
    let mut got = vec![s.take_record()];
    for seg in segments {
        for _ in 0..seg.steps {
            s.step(seg.velocity * dt, seg.spin * dt);
            got.push(s.take_record());
        }
    }
    assert_eq!(s.steps(), 120);
    assert_eq!(&got, want);
    assert_eq!(s.peaks(), &r.contacts[0].history.peaks);
    assert!(s.peaks().compression.is_some());
    // Without the peaks: the same records, the peaks left empty.
    let mut s = Stepper::new(config, setup()).unwrap().without_peaks();
    let mut bare = vec![s.take_record()];
    for seg in segments {
        for _ in 0..seg.steps {
            s.step(seg.velocity * dt, seg.spin * dt);
            bare.push(s.take_record());
        }
    }
    assert_eq!(&bare, want);
    assert!(s.peaks().compression.is_none());
    // Bad settings are refused as `run` refuses them.
    let bad = DriverConfig { dt: 0.0, ..config };
    assert!(matches!(
        Stepper::new(bad, setup()),
        Err(HarnessError::InvalidSetting { .. })
    ));
}
