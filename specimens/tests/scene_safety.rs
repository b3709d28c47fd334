//! The automatic timestep's knobs in lab runs and sweeps.
//!
//! * Safety: the `timestep_safety` lab key (range, errors naming the file, line and key),
//!   Δt ∝ safety on one state, the refusal on a fixed timestep, and the `safety_sweep` step
//!   (parsing, and a tiny sweep end to end on 1 and 2 jobs).
//! * Recompute interval: `Solver::set_timestep_interval`, the `timestep_interval` lab key
//!   (range, errors naming the file, line and key; recorded in the summary; interval 1 bit
//!   for bit as no key), and the `intervals` key of the `safety_sweep` step (parsing, and a
//!   tiny sweep end to end).

use models::Linear;
use nalgebra::Vector3;
use specimens::bonding::{BondVariant, bond_variant};
use specimens::lab::{LabParams, LabSpec, LabTest, run_test};
use specimens::scene::safety::{DEFAULT_SAFETIES, SafetySpec, run_safety_sweep};
use specimens::scene::{self, Step};
use specimens::{
    Balls, BrickParams, ContactTemplate, Domain, Solver, SolverParams, Timestep, brick_genesis,
};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// A resolution-4 S0 brick (genesis safety 0.8), made once.
fn bonded() -> &'static Solver<models::SoftBond> {
    static S: OnceLock<Solver<models::SoftBond>> = OnceLock::new();
    S.get_or_init(|| {
        let p = BrickParams {
            resolution: 4.0,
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

fn err(text: &str) -> String {
    scene::parse(Path::new("bad.toml"), text)
        .expect_err("should be rejected")
        .to_string()
}

/// Row `reference` of a sweep's table is its reference (every difference 0), and every row
/// reached its stop with a tensile and a compressive peak and finite differences.
fn assert_reference_and_reached(rows: &[specimens::scene::safety::SafetyRow], reference: usize) {
    let r = &rows[reference];
    assert_eq!(
        [
            r.diff.youngs_modulus,
            r.diff.poisson_ratio,
            r.diff.tension_peak,
            r.diff.compression_peak
        ],
        [0.0; 4]
    );
    for x in rows {
        assert!(x.reached, "{x:?}");
        assert!(
            x.tension_peak_pa > 0.0 && x.compression_peak_pa < 0.0,
            "{x:?}"
        );
        assert!(x.diff.tension_peak.is_finite() && x.diff.compression_peak.is_finite());
    }
}

const LAB: &str = "[[steps]]\nkind = \"genesis\"\n\n[[steps]]\nkind = \"lab\"\ntest = \"tt2\"\n";

#[test]
fn timestep_safety_key_is_parsed_range_checked_and_named() {
    let ok = scene::parse(
        Path::new("ok.toml"),
        &format!("{LAB}timestep_safety = 0.5\n"),
    )
    .expect("key");
    let Some(Step::Lab { params, spec, .. }) = ok.steps.last() else {
        panic!("a lab step");
    };
    assert_eq!(params.timestep_safety, Some(0.5));
    assert_eq!(spec.name, "tt2-current-safety0.5");
    let ok = scene::parse(Path::new("ok.toml"), LAB).expect("default");
    let Some(Step::Lab { params, spec, .. }) = ok.steps.last() else {
        panic!("a lab step");
    };
    assert_eq!(
        (params.timestep_safety, spec.name.as_str()),
        (None, "tt2-current")
    );
    // 1 is allowed (the solver's upper end); 0, negative, above 1, NaN and inf are not.
    assert!(
        scene::parse(
            Path::new("ok.toml"),
            &format!("{LAB}timestep_safety = 1.0\n")
        )
        .is_ok()
    );
    for (bad, shown) in [
        ("0.0", "0 is out"),
        ("-0.5", "-0.5"),
        ("1.5", "1.5"),
        ("nan", "NaN"),
        ("inf", "inf"),
    ] {
        let e = err(&format!("{LAB}timestep_safety = {bad}\n"));
        assert!(
            e.starts_with("bad.toml: line 7, `timestep_safety`")
                && e.contains(shown)
                && e.contains("(allowed: (0, 1])"),
            "{e}"
        );
    }
    // Not a key of other steps.
    let e = err("[[steps]]\nkind = \"genesis\"\ntimestep_safety = 0.5\n");
    assert!(
        e.contains("line 3, `timestep_safety`") && e.contains("not a key of a `genesis` step"),
        "{e}"
    );
    // The library check names the field too.
    for bad in [0.0, 1.0 + 1e-9, f64::NAN] {
        let p = LabParams {
            timestep_safety: Some(bad),
            ..LabParams::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("timestep_safety") && e.contains("(0, 1]"), "{e}");
    }
}

#[test]
fn the_timestep_is_proportional_to_the_safety_and_recorded_in_the_summary() {
    let state = bonded();
    assert!(matches!(
        state.params().timestep,
        Timestep::Auto { safety: 0.8, .. }
    ));
    let spec = LabSpec::new(LabTest::Tt2, 1.0, None, "S0");
    let run = |f: Option<f64>, cycles: u64| {
        let p = LabParams {
            timestep_safety: f,
            max_cycles: cycles,
            vtk: false,
            ..LabParams::default()
        };
        run_test(state, &spec, &p, None).expect("run")
    };
    let half = run(Some(0.5), 5).summary;
    let one = run(Some(1.0), 5).summary;
    let own = run(None, 5).summary;
    assert_eq!(
        (
            half.timestep_safety,
            one.timestep_safety,
            own.timestep_safety
        ),
        (Some(0.5), Some(1.0), Some(0.8))
    );
    // Whether the safety was an override is recorded beside it (the report's checks use it).
    assert_eq!(
        (
            half.timestep_safety_overridden,
            one.timestep_safety_overridden,
            own.timestep_safety_overridden
        ),
        (true, true, false)
    );
    // Auto Δt = safety × the same estimate: the ratio is the safeties' to round-off.
    assert!(half.timestep_s > 0.0 && one.timestep_s.is_finite());
    assert!(
        (half.timestep_s / one.timestep_s - 0.5).abs() < 1e-15,
        "{} / {}",
        half.timestep_s,
        one.timestep_s
    );
    assert!((own.timestep_s / one.timestep_s - 0.8).abs() < 1e-15);
    // The state's own factor given explicitly is the same run, bit for bit.
    let a = run(None, 300);
    let b = run(Some(0.8), 300);
    assert_eq!(a.rows, b.rows);
    assert_eq!(a.summary.peak_stress_pa, b.summary.peak_stress_pa);
    // The solver's own setter: Δt follows at once; the state it was cloned from is untouched.
    let mut s = state.clone();
    s.set_timestep_safety(0.4).unwrap();
    let dt_a = s.timestep();
    s.set_timestep_safety(1.0).unwrap();
    let dt_b = s.timestep();
    assert!((dt_a / dt_b - 0.4).abs() < 1e-15, "{}", dt_a / dt_b);
    assert!(matches!(
        s.params().timestep,
        Timestep::Auto { safety: 1.0, .. }
    ));
    assert!(matches!(
        state.params().timestep,
        Timestep::Auto { safety: 0.8, .. }
    ));
    let e = s.set_timestep_safety(0.0).unwrap_err().to_string();
    assert!(e.contains("timestep_safety") && e.contains("(0, 1]"), "{e}");
}

#[test]
fn a_fixed_timestep_refuses_a_safety_factor_naming_the_key() {
    let mut balls = Balls::new();
    balls.add(Vector3::zeros(), 1e-3, 2000.0).unwrap();
    balls
        .add(Vector3::new(3e-3, 0.0, 0.0), 1e-3, 2000.0)
        .unwrap();
    let domain = Domain::periodic(Vector3::repeat(-0.05), Vector3::repeat(0.05)).unwrap();
    let params = SolverParams {
        timestep: Timestep::Fixed(1e-7),
        ..Default::default()
    };
    let mut s = Solver::new(
        balls,
        domain,
        ContactTemplate::new(Linear {
            kn: 1e5,
            ks: 4e4,
            ..Default::default()
        }),
        params,
    )
    .unwrap();
    let e = s.set_timestep_safety(0.5).unwrap_err().to_string();
    assert!(
        e.contains("timestep_safety") && e.contains("fixed timestep") && e.contains("automatic"),
        "{e}"
    );
    assert_eq!(s.timestep(), 1e-7);
    let p = LabParams {
        timestep_safety: Some(0.5),
        ..LabParams::default()
    };
    let spec = LabSpec::new(LabTest::Tt2, 1.0, None, "x");
    let e = run_test(&s, &spec, &p, None).unwrap_err().to_string();
    assert!(
        e.contains("timestep_safety") && e.contains("fixed timestep"),
        "{e}"
    );
}

const SWEEP: &str =
    "[[steps]]\nkind = \"genesis\"\n\n[[steps]]\nkind = \"safety_sweep\"\nfrom = \"bonded-S0\"\n";

#[test]
fn the_shipped_safety_sweep_parses_and_bad_ones_are_rejected() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let sc = scene::load(&dir.join("safety-A10.toml")).expect("safety-A10");
    assert_eq!(sc.genesis.resolution, 10.0);
    let Some(Step::SafetySweep { from, spec }) = sc.steps.last() else {
        panic!("a safety_sweep step");
    };
    assert_eq!(from.as_deref(), Some("bonded-S0"));
    assert_eq!(spec.safeties, [0.125, 0.25, 0.5, 0.8, 1.0]);
    assert_eq!(spec.tests, [LabTest::Tt2, LabTest::Ucs2]);
    assert_eq!((spec.variant.as_str(), spec.rate), ("S0", 1.0));

    let ok = scene::parse(Path::new("ok.toml"), SWEEP).expect("minimal");
    let Some(Step::SafetySweep { spec, .. }) = ok.steps.last() else {
        panic!("a safety_sweep step");
    };
    assert_eq!(spec.safeties, DEFAULT_SAFETIES);
    assert_eq!((spec.name.as_str(), spec.reference()), ("safety", 0.25));

    for (extra, key, says) in [
        ("safeties = []\n", "`safeties`", "at least one"),
        ("safeties = [0.5, 1.2]\n", "`safeties`", "(0, 1]"),
        ("safeties = [0.0]\n", "`safeties`", "(0, 1]"),
        ("safeties = [0.5, 0.5]\n", "`safeties`", "distinct"),
        ("tests = [\"tt2\", \"triax\"]\n", "`tests`", "unconfined"),
        ("tests = [\"ucs2\", \"tt2\"]\n", "`tests`", "tension test"),
        ("rate = 0.0\n", "`rate`", "[1e-9, 1e3]"),
        ("name = \"a/b\"\n", "`name`", "letters"),
    ] {
        let e = err(&format!("{SWEEP}{extra}"));
        assert!(
            e.starts_with("bad.toml: line ") && e.contains(key) && e.contains(says),
            "{extra}: {e}"
        );
    }
    let e = err(&format!("{SWEEP}resolutions = [4.0]\n"));
    assert!(
        e.contains("line 7, `resolutions`") && e.contains("not a key of a `safety_sweep` step"),
        "{e}"
    );
}

#[test]
fn a_tiny_safety_sweep_writes_its_files_and_the_same_numbers_on_one_and_two_jobs() {
    let out = out_dir("safety-sweep");
    let spec = |jobs: usize| SafetySpec {
        name: format!("safety-{jobs}"),
        safeties: vec![1.0, 0.5],
        jobs,
        ..SafetySpec::new("S0")
    };
    let mut seen = Vec::new();
    let one = run_safety_sweep(bonded(), &spec(1), &out, |s| seen.push(s.name.clone())).unwrap();
    let two = run_safety_sweep(bonded(), &spec(2), &out, |_| {}).unwrap();
    seen.sort();
    assert_eq!(
        seen,
        [
            "tt2-S0-safety0.5",
            "tt2-S0-safety1",
            "ucs2-S0-safety0.5",
            "ucs2-S0-safety1"
        ]
    );
    // Rows in the spec's order; the reference is the smallest safety, wherever it is listed.
    assert_eq!(one.iter().map(|r| r.safety).collect::<Vec<_>>(), [1.0, 0.5]);
    assert_reference_and_reached(&one, 1);
    assert!((one[0].timestep_s / one[1].timestep_s - 2.0).abs() < 1e-14);
    // Half the timestep, about twice the cycles to the same strains.
    for k in 0..2 {
        let ratio = one[1].cycles[k] as f64 / one[0].cycles[k] as f64;
        assert!((1.7..2.3).contains(&ratio), "cycles ratio {ratio}");
    }
    // Everything but the wall time is the same on 1 and 2 jobs.
    assert_eq!(one.len(), two.len());
    for (a, b) in one.iter().zip(&two) {
        let mut b = b.clone();
        b.wall_seconds = a.wall_seconds;
        assert_eq!(*a, b);
    }
    let dir = out.join("safety-1");
    let csv = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3, "{csv}");
    assert!(lines[0].starts_with("safety,timestep_s,tension_cycles,compression_cycles"));
    assert!(
        lines[2].starts_with("0.5,") && lines[2].ends_with(",0e0,0e0,0e0,0e0"),
        "{csv}"
    );
    let md = std::fs::read_to_string(dir.join("safety.md")).unwrap();
    assert!(
        md.starts_with("| safety | Δt (s) |") && md.lines().count() == 4,
        "{md}"
    );
    assert!(md.contains("| 0.5 |") && md.contains("+0.000 | +0.000 | +0.000 | +0.000 |"));
    let svg = std::fs::read_to_string(dir.join("safety.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.matches("<svg").count() == 3,
        "nested panels"
    );
    let summary = specimens::lab::output::read_summary(&dir.join("tt2-S0-safety0.5/summary.json"))
        .expect("summary");
    assert_eq!(summary.timestep_safety, Some(0.5));
    assert_eq!(summary.timestep_s, one[1].timestep_s);
    let _ = std::fs::remove_dir_all(&out);
}

const ALLOWED: &str = "(allowed: an integer from 1 to 4294967295 (cycles))";

fn lab_step(text: &str) -> (LabParams, String) {
    let sc = scene::parse(Path::new("ok.toml"), text).expect("valid");
    let Some(Step::Lab { params, spec, .. }) = sc.steps.last() else {
        panic!("a lab step");
    };
    (*params, spec.name.clone())
}

#[test]
fn timestep_interval_key_is_parsed_range_checked_and_named() {
    let (p, name) = lab_step(&format!("{LAB}timestep_interval = 10\n"));
    assert_eq!(
        (p.timestep_interval, name.as_str()),
        (Some(10), "tt2-current-interval10")
    );
    // With the safety as well: both in the default name, the safety first.
    let (p, name) = lab_step(&format!(
        "{LAB}timestep_interval = 50\ntimestep_safety = 0.5\n"
    ));
    assert_eq!(
        (p.timestep_safety, p.timestep_interval, name.as_str()),
        (Some(0.5), Some(50), "tt2-current-safety0.5-interval50")
    );
    // Absent: the state's own; 1 and u32::MAX are allowed.
    let (p, name) = lab_step(LAB);
    assert_eq!((p.timestep_interval, name.as_str()), (None, "tt2-current"));
    assert_eq!(
        lab_step(&format!("{LAB}timestep_interval = 1\n"))
            .0
            .timestep_interval,
        Some(1)
    );
    assert_eq!(
        lab_step(&format!("{LAB}timestep_interval = 4294967295\n"))
            .0
            .timestep_interval,
        Some(u32::MAX)
    );
    // 0, negatives, too large, non-integers (10.0 too) and other types: file, line, key, range.
    for (bad, shown) in [
        ("0", "0 is out of range"),
        ("-1", "-1 is out of range"),
        ("-400", "-400 is out of range"),
        ("4294967296", "4294967296 is out of range"),
        ("1.5", "1.5 is not an integer"),
        ("10.0", "10.0 is not an integer"),
        ("\"ten\"", "string \"ten\" is not an integer"),
        ("true", "boolean true is not an integer"),
    ] {
        let e = err(&format!("{LAB}timestep_interval = {bad}\n"));
        assert!(
            e.starts_with("bad.toml: line 7, `timestep_interval`: ")
                && e.contains(shown)
                && e.ends_with(ALLOWED),
            "{bad}: {e}"
        );
    }
    // Not a key of other steps (the sweep's key is `intervals`).
    let e = err("[[steps]]\nkind = \"genesis\"\ntimestep_interval = 10\n");
    assert!(
        e.contains("line 3, `timestep_interval`") && e.contains("not a key of a `genesis` step"),
        "{e}"
    );
    let e = err(&format!("{LAB}intervals = [1, 10]\n"));
    assert!(
        e.contains("line 7, `intervals`") && e.contains("not a key of a `lab` step"),
        "{e}"
    );
    // The library check names the field and the range too.
    let p = LabParams {
        timestep_interval: Some(0),
        ..LabParams::default()
    };
    let e = p.validate().unwrap_err().to_string();
    assert!(
        e.contains("timestep_interval") && e.contains("from 1 to"),
        "{e}"
    );
}

/// Two balls in contact with a fixed or an automatic timestep.
fn pair(timestep: Timestep) -> Solver<Linear> {
    let mut balls = Balls::new();
    balls.add(Vector3::zeros(), 1e-3, 2000.0).unwrap();
    balls
        .add(Vector3::new(1.9e-3, 0.0, 0.0), 1e-3, 2000.0)
        .unwrap();
    let domain = Domain::periodic(Vector3::repeat(-0.05), Vector3::repeat(0.05)).unwrap();
    let params = SolverParams {
        timestep,
        ..Default::default()
    };
    Solver::new(
        balls,
        domain,
        ContactTemplate::new(Linear {
            kn: 1e5,
            ks: 4e4,
            ..Default::default()
        }),
        params,
    )
    .unwrap()
}

#[test]
fn set_timestep_interval_refuses_zero_and_a_fixed_timestep_and_keeps_the_safety() {
    let mut s = pair(Timestep::Fixed(1e-7));
    let e = s.set_timestep_interval(10).unwrap_err().to_string();
    assert!(
        e.contains("timestep_interval") && e.contains("fixed timestep") && e.contains("automatic"),
        "{e}"
    );
    assert_eq!(s.timestep(), 1e-7);
    assert_eq!(s.params().timestep, Timestep::Fixed(1e-7));
    // The lab key on a fixed-timestep state: the run is refused, naming the key.
    let p = LabParams {
        timestep_interval: Some(10),
        ..LabParams::default()
    };
    let spec = LabSpec::new(LabTest::Tt2, 1.0, None, "x");
    let e = run_test(&s, &spec, &p, None).unwrap_err().to_string();
    assert!(
        e.contains("timestep_interval") && e.contains("fixed timestep"),
        "{e}"
    );

    let mut a = pair(Timestep::Auto {
        safety: 0.5,
        interval: 1,
    });
    a.step().unwrap();
    let dt = a.timestep();
    assert!(dt > 0.0 && dt.is_finite());
    let e = a.set_timestep_interval(0).unwrap_err().to_string();
    assert!(
        e.contains("timestep_interval") && e.contains("from 1 to 4294967295"),
        "{e}"
    );
    // The interval it already has: nothing changes.
    let before = a.clone();
    a.set_timestep_interval(1).unwrap();
    assert_eq!(a.params(), before.params());
    assert_eq!(a.timestep().to_bits(), dt.to_bits());
    // Another: the interval changes, the safety stays, Δt is a fresh estimate at that safety.
    a.set_timestep_interval(25).unwrap();
    assert_eq!(
        a.params().timestep,
        Timestep::Auto {
            safety: 0.5,
            interval: 25
        }
    );
    let mut fresh = a.clone();
    fresh.recompute_timestep().unwrap();
    assert_eq!(a.timestep().to_bits(), fresh.timestep().to_bits());
    // It keeps cycling; Δt is held between the recomputes (the cycle counts multiple of 25).
    for _ in 0..30 {
        a.step().unwrap();
    }
    assert!(a.timestep() > 0.0 && a.timestep().is_finite());
}

#[test]
fn interval_1_is_bit_identical_to_no_key_and_the_summary_records_the_interval() {
    let state = bonded();
    assert!(matches!(
        state.params().timestep,
        Timestep::Auto { interval: 1, .. }
    ));
    let spec = LabSpec::new(LabTest::Tt2, 1.0, None, "S0");
    let run = |n: Option<u32>| {
        let p = LabParams {
            timestep_interval: n,
            max_cycles: 400,
            vtk: false,
            ..LabParams::default()
        };
        run_test(state, &spec, &p, None).expect("run")
    };
    let own = run(None);
    let one = run(Some(1));
    let ten = run(Some(10));
    assert_eq!(
        [
            own.summary.timestep_interval,
            one.summary.timestep_interval,
            ten.summary.timestep_interval
        ],
        [Some(1), Some(1), Some(10)]
    );
    assert_eq!(
        [
            own.summary.timestep_interval_overridden,
            one.summary.timestep_interval_overridden,
            ten.summary.timestep_interval_overridden
        ],
        [false, true, true]
    );
    // The safety is the state's own in all three.
    assert!(
        [&own, &one, &ten].iter().all(
            |o| o.summary.timestep_safety == Some(0.8) && !o.summary.timestep_safety_overridden
        )
    );
    // The state's own interval given explicitly is the same run, bit for bit.
    assert_eq!(own.rows, one.rows);
    assert_eq!(
        own.summary.peak_stress_pa.to_bits(),
        one.summary.peak_stress_pa.to_bits()
    );
    assert_eq!(own.summary.cycles, one.summary.cycles);
    // Both start loading from one fresh estimate; the held Δt makes interval 10 another run.
    assert_eq!(
        own.summary.timestep_s.to_bits(),
        ten.summary.timestep_s.to_bits()
    );
    assert_ne!(own.rows, ten.rows);
    // The state it was cloned from is untouched.
    assert!(matches!(
        state.params().timestep,
        Timestep::Auto { interval: 1, .. }
    ));
}

const INTERVAL_SWEEP: &str =
    "[[steps]]\nkind = \"genesis\"\n\n[[steps]]\nkind = \"safety_sweep\"\nfrom = \"bonded-S0\"\n";

#[test]
fn the_shipped_interval_sweep_parses_and_bad_intervals_are_rejected() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let sc = scene::load(&dir.join("interval-A10.toml")).expect("interval-A10");
    assert_eq!((sc.genesis.resolution, sc.genesis.seed), (10.0, 10001));
    let Some(Step::SafetySweep { from, spec }) = sc.steps.last() else {
        panic!("a safety_sweep step");
    };
    assert_eq!(from.as_deref(), Some("bonded-S0"));
    assert_eq!(spec.name, "interval");
    assert_eq!(spec.safeties, [0.8]);
    assert_eq!(spec.intervals, [1, 10, 50, 200]);
    assert_eq!(spec.tests, [LabTest::Tt2, LabTest::Ucs2]);
    assert_eq!((spec.reference(), spec.reference_interval()), (0.8, 1));
    assert_eq!(spec.pairs().len(), 4);
    // The same genesis and bonding as the safety sweep's scene.
    let safety = scene::load(&dir.join("safety-A10.toml")).expect("safety-A10");
    assert_eq!(format!("{:?}", sc.genesis), format!("{:?}", safety.genesis));
    assert_eq!(
        format!("{:?}", &sc.steps[..2]),
        format!("{:?}", &safety.steps[..2])
    );
    let Some(Step::SafetySweep { spec, .. }) = safety.steps.last() else {
        panic!("a safety_sweep step");
    };
    assert_eq!(spec.intervals, [1], "the default");

    let ok = scene::parse(
        Path::new("ok.toml"),
        &format!("{INTERVAL_SWEEP}intervals = [200, 1]\n"),
    )
    .expect("intervals");
    let Some(Step::SafetySweep { spec, .. }) = ok.steps.last() else {
        panic!("a safety_sweep step");
    };
    assert_eq!(spec.intervals, [200, 1]);
    assert_eq!(spec.reference_interval(), 1);

    for (extra, says) in [
        ("intervals = []\n", "at least one"),
        (
            "intervals = [1, 0]\n",
            "0 is out of range (allowed: an integer from 1",
        ),
        (
            "intervals = [1, -5]\n",
            "-5 is out of range (allowed: an integer from 1",
        ),
        (
            "intervals = [2.5]\n",
            "2.5 is not an integer (allowed: an integer from 1",
        ),
        (
            "intervals = [\"10\"]\n",
            "is not an integer (allowed: an integer from 1",
        ),
        ("intervals = [10, 10]\n", "distinct"),
    ] {
        let e = err(&format!("{INTERVAL_SWEEP}{extra}"));
        assert!(
            e.starts_with("bad.toml: line 7, `intervals`: ") && e.contains(says),
            "{extra}: {e}"
        );
    }
    let e = err(&format!("{INTERVAL_SWEEP}timestep_interval = 10\n"));
    assert!(
        e.contains("line 7, `timestep_interval`")
            && e.contains("not a key of a `safety_sweep` step"),
        "{e}"
    );
}

#[test]
fn a_tiny_interval_sweep_records_the_interval_and_matches_a_plain_sweep_at_interval_1() {
    let out = out_dir("interval-sweep");
    let spec = SafetySpec {
        name: "interval".into(),
        safeties: vec![1.0],
        intervals: vec![5, 1],
        jobs: 2,
        ..SafetySpec::new("S0")
    };
    let mut seen = Vec::new();
    let rows = run_safety_sweep(bonded(), &spec, &out, |s| seen.push(s.name.clone())).unwrap();
    seen.sort();
    assert_eq!(
        seen,
        [
            "tt2-S0-safety1-interval1",
            "tt2-S0-safety1-interval5",
            "ucs2-S0-safety1-interval1",
            "ucs2-S0-safety1-interval5"
        ]
    );
    // Rows in the spec's order; the reference is the smallest interval, wherever it is listed.
    assert_eq!(
        rows.iter()
            .map(|r| (r.safety, r.interval))
            .collect::<Vec<_>>(),
        [(1.0, 5), (1.0, 1)]
    );
    assert_reference_and_reached(&rows, 1);
    // One fresh estimate at the start of loading; the cycles to the same strains are of the
    // same order (Δt held between recomputes, not scaled).
    assert_eq!(rows[0].timestep_s.to_bits(), rows[1].timestep_s.to_bits());
    for k in 0..2 {
        let ratio = rows[0].cycles[k] as f64 / rows[1].cycles[k] as f64;
        assert!((0.8..1.25).contains(&ratio), "cycles ratio {ratio}");
    }
    // Interval 1 is a plain safety sweep's row, bit for bit (but the wall time).
    let plain = SafetySpec {
        name: "plain".into(),
        safeties: vec![1.0],
        jobs: 2,
        ..SafetySpec::new("S0")
    };
    let base = run_safety_sweep(bonded(), &plain, &out, |_| {}).unwrap();
    assert_eq!(base.len(), 1);
    let mut b = base[0].clone();
    b.wall_seconds = rows[1].wall_seconds;
    assert_eq!(b, rows[1]);
    assert!(out.join("plain/tt2-S0-safety1/summary.json").is_file());

    let dir = out.join("interval");
    let summary =
        specimens::lab::output::read_summary(&dir.join("ucs2-S0-safety1-interval5/summary.json"))
            .expect("summary");
    assert_eq!(
        (
            summary.timestep_interval,
            summary.timestep_interval_overridden
        ),
        (Some(5), true)
    );
    assert_eq!(summary.timestep_safety, Some(1.0));
    let csv = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3, "{csv}");
    assert!(
        lines[0].starts_with("safety,timestep_s,tension_cycles,compression_cycles,interval,"),
        "{csv}"
    );
    let cols = |l: &str| l.split(',').nth(4).map(str::to_string);
    assert_eq!(cols(lines[1]).as_deref(), Some("5"));
    assert_eq!(cols(lines[2]).as_deref(), Some("1"));
    assert!(lines[2].ends_with(",0e0,0e0,0e0,0e0"), "{csv}");
    let md = std::fs::read_to_string(dir.join("safety.md")).unwrap();
    assert!(md.starts_with("| safety | Δt (s) | interval |"), "{md}");
    assert_eq!(md.lines().count(), 4, "{md}");
    let rows_md: Vec<&str> = md.lines().skip(2).collect();
    assert!(rows_md[0].starts_with("| 1 | ") && rows_md[0].split(" | ").nth(2) == Some("5"));
    assert!(rows_md[1].split(" | ").nth(2) == Some("1"), "{md}");
    let svg = std::fs::read_to_string(dir.join("safety.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.matches("<svg").count() == 3,
        "nested panels"
    );
    assert!(
        svg.contains("timestep recompute interval (cycles)")
            && svg.contains("timestep interval sweep (safety 1)"),
        "the interval on the x axis"
    );
    let _ = std::fs::remove_dir_all(&out);
}
