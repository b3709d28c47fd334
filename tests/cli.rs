//! The `bondlab` binary end to end: outputs exist, errors are one clear line with exit 2.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bondlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bondlab"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bondlab-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn models_lists_every_model_with_units() {
    let out = bondlab(&["models"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for name in models::ModelSet::names(&models::builtin()) {
        assert!(text.contains(name), "{name} missing from `bondlab models`");
    }
    assert!(text.contains("kn") && text.contains("N/m"));
}

#[test]
fn protocol_pull_writes_csv_and_svg_and_prints_peaks() {
    let dir = scratch("pull");
    let out = bondlab(&[
        "protocol",
        "pull",
        "--model",
        "linear",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("peak compressive force"));
    let csv = std::fs::read_to_string(dir.join("pull.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.contains("normal_displacement") && header.contains("normal_force"));
    assert!(csv.lines().count() > 10);
    let svg = std::fs::read_to_string(dir.join("pull.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("normal displacement"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn set_overrides_reach_the_model() {
    let dir = scratch("set");
    let out = bondlab(&[
        "protocol",
        "pull",
        "--set",
        "kn=2e6",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    // The peak force doubles with kn (1e-5 m overlap): 20 N.
    assert!(String::from_utf8_lossy(&out.stdout).contains("-2.000000e1 N"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    for (args, needle) in [
        (vec!["protocol", "pull", "--set", "kn=-1"], "kn"),
        (vec!["protocol", "pull", "--set", "kn_typo=1"], "kn_typo"),
        (vec!["protocol", "pull", "--set", "kn"], "name=value"),
        (vec!["protocol", "nope"], "unknown protocol"),
        (vec!["protocol", "pull", "--model", "nope"], "unknown model"),
        (vec!["models", "nope"], "unknown model"),
        (
            vec!["verify", "--quick", "--jobs", "0"],
            "--jobs: 0 (allowed: [1, 1024])",
        ),
    ] {
        let out = bondlab(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.starts_with("error:") && err.contains(needle),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn verify_passes_and_writes_a_report() {
    let dir = scratch("verify");
    // --quick: small specimens (the full brick set and block rows take many minutes).
    let out = bondlab(&["verify", "--quick", "--out", dir.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains(": 0 failed"), "{text}");
    assert!(text.contains("energy_balance"));
    assert!(dir.join("verify.md").exists());
    assert!(
        text.contains("cylinder-voronoi") && text.contains("plate-hole"),
        "{text}"
    );
    assert!(dir.join("blocks.md").exists());
    assert!(
        text.contains("tt vs tt2 peak (S0)")
            && text.contains("ucs vs ucs2 E (S0)")
            && text.contains("|ucs(mu=0)| <= |ucs2| <= |ucs(mu=0.5)| peak (S0)")
            && !text.contains("ucs vs ucs2 peak")
            && text.contains("ucs2-S10"),
        "{text}"
    );
    let md = std::fs::read_to_string(dir.join("verify.md")).unwrap();
    assert!(md.contains("Brick lab tests (resolution 6"), "{md}");
    for run in [
        "tt-S0", "tt2-S0", "ucs-S0", "ucs2-S0", "tt2-S10", "ucs2-S10",
    ] {
        assert!(
            dir.join("brick").join(run).join("summary.json").exists(),
            "{run}"
        );
    }
    assert!(dir.join("brick/lab-report.md").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn protocol_from_a_toml_file() {
    let dir = scratch("file");
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/harness/protocols/linear-load-slide-unload.toml"
    );
    let out = bondlab(&["protocol", "--file", file, "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.join("linear-load-slide-unload.csv").exists());
    assert!(dir.join("linear-load-slide-unload_wide.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
    let bad = std::env::temp_dir().join(format!("bondlab-bad-{}.toml", std::process::id()));
    std::fs::write(&bad, "model = \"nope\"\ndt = 1e-6\ncontacts = []\n").unwrap();
    let out = bondlab(&["protocol", "--file", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("model") && err.contains("nope"), "{err}");
    let _ = std::fs::remove_file(&bad);
}

#[test]
fn spring_network_decks_run_without_naming_the_model() {
    for deck in ["sn-tension", "sn-shear"] {
        let dir = scratch(deck);
        let out = bondlab(&["protocol", deck, "--out", dir.to_str().unwrap()]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{deck}: {text}");
        assert!(text.contains("on model `springnetwork`"), "{text}");
        assert!(!text.contains("FAIL"), "{text}");
        assert!(dir.join(format!("{deck}.csv")).is_file());
        assert!(dir.join(format!("{deck}.svg")).is_file());
        assert!(!dir.join(format!("{deck}_wide.csv")).exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn run_dispatches_a_block_scene_and_reports_its_rows() {
    let dir = scratch("blockscene");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("quick-tet.toml");
    std::fs::write(
        &scene,
        "kind = \"blocks\"\n[specimen]\ngeometry = \"cylinder-tet\"\nsize = \"quick\"\n\
         [[models]]\ngroup = 0\nkind = \"springnetwork\"\n[test]\nkind = \"squeeze\"\nsteps = 200\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = bondlab(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("block scene quick-tet"), "{text}");
    assert!(
        text.contains("| cylinder-tet | springnetwork ν=0.25 |"),
        "{text}"
    );
    assert!(out_dir.join("summary.md").is_file());
    // A bad key is one error line naming file, line and key.
    std::fs::write(&scene, "kind = \"blocks\"\nbogus = 1\n").unwrap();
    let out = bondlab(&["run", scene.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("quick-tet.toml") && err.contains("line 2") && err.contains("bogus"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
