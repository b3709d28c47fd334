//! TOML protocol files: the shipped example runs and matches its closed form; bad files give
//! errors naming the file, the line and the key.

use harness::protocol::file::{parse, read, run_file};
use models::Linear;
use std::path::Path;

const EXAMPLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/protocols/linear-load-slide-unload.toml"
);

#[test]
fn shipped_example_runs_and_slides_at_the_coulomb_limit() {
    let path = Path::new(EXAMPLE);
    let file = read(path).unwrap();
    assert_eq!(file.model, "linear");
    let report = run_file::<Linear>(path, &file, None).unwrap();
    assert_eq!(report.histories.len(), 2);
    // Deformability E* = 1e8, κ* = 2.5 on two 1.25 mm balls: kn = E*·π·r²/(2r); the 10 µm
    // overlap then carries kn·1e-5 and the slide plateaus at 0.5 of it.
    let r: f64 = 1.25e-3;
    let kn = 1e8 * std::f64::consts::PI * r * r / (2.0 * r);
    let h = &report.histories[0];
    let peak = h.records.iter().map(|r| r.normal_force).fold(0.0, f64::min);
    assert!((peak + kn * 1e-5).abs() <= 1e-9 * kn * 1e-5, "peak {peak}");
    let plateau = h
        .records
        .iter()
        .map(|r| r.shear_force_magnitude())
        .fold(0.0, f64::max);
    assert!(
        (plateau - 0.5 * kn * 1e-5).abs() <= 1e-9 * kn * 1e-5,
        "plateau {plateau}"
    );
    // Against a wall the deformability length is R, so the contact is twice as stiff.
    let wall = &report.histories[1];
    let peak_wall = wall
        .records
        .iter()
        .map(|r| r.normal_force)
        .fold(0.0, f64::min);
    assert!((peak_wall / peak - 2.0).abs() < 1e-12);
}

fn error_of(text: &str) -> String {
    let path = Path::new("bad.toml");
    match parse(path, text) {
        Err(e) => e.to_string(),
        Ok(file) => run_file::<Linear>(path, &file, None)
            .unwrap_err()
            .to_string(),
    }
}

#[test]
fn bad_files_name_the_line_and_key() {
    let e = error_of("model = \"linear\"\ndt = 1e-6\ncontacts = []\nbogus = 1\n");
    assert!(
        e.contains("bad.toml") && e.contains("line 4") && e.contains("bogus"),
        "{e}"
    );
    let e = error_of("model = \"linear\"\ndt = \"fast\"\ncontacts = []\n");
    assert!(e.contains("line 2") && e.contains("expected f64"), "{e}");
    let e = error_of(
        "model = \"linear\"\ndt = 1e-6\n[properties]\nkn = -3\n[[contacts]]\nlabel = \"a\"\ngeometry = { r = 1e-3 }\nsegments = [{ steps = 1 }]\n",
    );
    assert!(e.contains("kn") && e.contains("[0, inf)"), "{e}");
    let e = error_of("model = \"linear\"\ndt = 1e-6\ncontacts = []\n");
    assert!(e.contains("no [[contacts]]"), "{e}");
    let e = error_of(
        "model = \"linear\"\ndt = 1e-6\n[[contacts]]\nlabel = \"a\"\ngeometry = { r = -1 }\nsegments = [{ steps = 1 }]\n",
    );
    assert!(e.contains("positive"), "{e}");
    let e = error_of(
        "model = \"linear\"\ndt = 0\n[[contacts]]\nlabel = \"a\"\ngeometry = { r = 1 }\nsegments = [{ steps = 1 }]\n",
    );
    assert!(e.contains("dt"), "{e}");
}
