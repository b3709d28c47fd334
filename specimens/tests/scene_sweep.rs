//! The resolution sweep step: parsing (shipped scene, errors naming the line and key) and a
//! tiny sweep run end to end.

use specimens::lab::LabTest;
use specimens::scene::sweep::{SweepSpec, run_sweep};
use specimens::scene::{self, Step};
use std::path::Path;

fn err(text: &str) -> String {
    scene::parse(Path::new("bad.toml"), text)
        .expect_err("should be rejected")
        .to_string()
}

const SWEEP: &str = "[genesis]\nresolution = 5.0\n\n[[steps]]\nkind = \"sweep\"\nresolutions = [4.0, 5.0]\nseeds = [1, 2]\n";

#[test]
fn the_shipped_sweep_parses_and_bad_sweeps_are_rejected() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let sc = scene::load(&dir.join("brick-resolution.toml")).expect("brick-resolution");
    let Step::Sweep { spec } = &sc.steps[0] else {
        panic!("a sweep step");
    };
    assert_eq!(spec.resolutions, [6.0, 8.0, 10.0, 14.0, 20.0]);
    assert_eq!(spec.seeds.len(), 3);
    assert_eq!(spec.tests, [LabTest::Tt2, LabTest::Ucs2]);
    assert_eq!((spec.variant.tag.as_str(), spec.variant.ten), ("S0", 20e6));

    let ok = scene::parse(Path::new("ok.toml"), SWEEP).expect("minimal sweep");
    let Step::Sweep { spec } = &ok.steps[0] else {
        panic!("a sweep step");
    };
    assert_eq!((spec.name.as_str(), spec.rate), ("resolution", 1.0));

    let e = err(&SWEEP.replace("[4.0, 5.0]", "[4.0, 80.0]"));
    assert!(
        e.contains("bad.toml") && e.contains("`resolutions`") && e.contains("[3, 40]"),
        "{e}"
    );
    let e = err(&SWEEP.replace("seeds = [1, 2]\n", "seeds = []\n"));
    assert!(e.contains("`seeds`") && e.contains("at least one"), "{e}");
    let e = err(&format!("{SWEEP}tests = [\"ucs2\", \"tt2\"]\n"));
    assert!(
        e.contains("`tests`") && e.contains("tension test then"),
        "{e}"
    );
    let e = err(&format!("{SWEEP}tests = [\"tt2\", \"bend\"]\n"));
    assert!(e.contains("`tests`") && e.contains("\"bend\""), "{e}");
    let e = err(&format!("{SWEEP}confinement = -1e5\n"));
    assert!(
        e.contains("line 8") && e.contains("`confinement`") && e.contains("not a key"),
        "{e}"
    );
    let e = err(&SWEEP.replace("resolutions = [4.0, 5.0]\n", ""));
    assert!(e.contains("needs `resolutions`"), "{e}");
    let e = err(&format!(
        "{SWEEP}variants = [{{ tag = \"A\" }}, {{ tag = \"B\" }}]\n"
    ));
    assert!(e.contains("`variants`") && e.contains("exactly one"), "{e}");
}

#[test]
fn a_tiny_sweep_gives_one_row_per_resolution_and_the_same_numbers_on_any_job_count() {
    let dir = std::env::temp_dir().join(format!("bondlab-sweep-{}", std::process::id()));
    let spec = |jobs| SweepSpec {
        name: format!("sweep-{jobs}"),
        resolutions: vec![4.0],
        seeds: vec![1, 2],
        variant: Default::default(),
        tests: [LabTest::Tt2, LabTest::Ucs2],
        rate: 1.0,
        jobs,
    };
    let genesis = specimens::BrickParams::default();
    let (one, rows) = run_sweep(&genesis, &spec(1), &dir, &|_| {}).unwrap();
    let (two, _) = run_sweep(&genesis, &spec(2), &dir, &|_| {}).unwrap();
    assert_eq!(one.len(), 2);
    assert_eq!(rows.len(), 1);
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(
            (
                a.seed,
                a.balls,
                a.youngs_modulus_pa,
                a.tension_peak_pa,
                a.compression_peak_pa
            ),
            (
                b.seed,
                b.balls,
                b.youngs_modulus_pa,
                b.tension_peak_pa,
                b.compression_peak_pa
            )
        );
        // A bonded brick: tension and compression peaks of the soft-bond S0 order.
        assert!(a.reached, "{a:?}");
        assert!(a.tension_peak_pa > 1e6 && a.tension_peak_pa < 5e7, "{a:?}");
        assert!(a.compression_peak_pa < -2.0 * a.tension_peak_pa, "{a:?}");
        assert!(
            a.youngs_modulus_pa > 5e9 && a.youngs_modulus_pa < 1e11,
            "{a:?}"
        );
    }
    // Different seeds are different specimens.
    assert_ne!(one[0].tension_peak_pa, one[1].tension_peak_pa);
    let r = &rows[0];
    let mean = 0.5 * (one[0].tension_peak_pa + one[1].tension_peak_pa);
    assert!((r.tension_peak_pa.0 - mean).abs() <= 1e-9 * mean.abs());
    let spread = (one[0].tension_peak_pa - one[1].tension_peak_pa).abs() / 2f64.sqrt();
    assert!((r.tension_peak_pa.1 - spread).abs() <= 1e-9 * spread);
    let csv = std::fs::read_to_string(dir.join("sweep-1/samples.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    assert!(
        dir.join("sweep-1/resolution.md").exists() && dir.join("sweep-1/resolution.svg").exists()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
