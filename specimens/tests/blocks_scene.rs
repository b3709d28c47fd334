//! Block scenes: the shipped files parse to the verify scenes; bad input names file, line, key;
//! a quick cylinder scene runs and writes its files.

use std::path::Path;

use specimens::blocks::scene::{self, SpecimenSize, is_block_scene, parse};
use specimens::blocks::verify::verify_scenes;

fn scenes_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

#[test]
fn the_shipped_block_scenes_are_the_verify_scenes() {
    for want in verify_scenes(SpecimenSize::Protocol) {
        let path = scenes_dir().join(format!("{}.toml", want.name));
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(is_block_scene(&text));
        let got = scene::load(&path).unwrap();
        assert_eq!(got.specimen, want.specimen, "{}", want.name);
        assert_eq!(got.models, want.models, "{}", want.name);
        assert_eq!(got.test, want.test, "{}", want.name);
        assert_eq!(got.name, want.name);
    }
    // Ball scenes are not block scenes.
    let ball = std::fs::read_to_string(scenes_dir().join("brick-quick.toml")).unwrap();
    assert!(!is_block_scene(&ball));
    assert!(!is_block_scene("not = [toml"));
}

const GOOD: &str = r#"kind = "blocks"

[specimen]
geometry = "cylinder-tet"
size = "quick"

[[models]]
group = 0
kind = "springnetwork"

[test]
kind = "squeeze"
steps = 100
"#;

fn err(text: &str) -> String {
    parse(Path::new("bad.toml"), text).unwrap_err().to_string()
}

#[test]
fn bad_block_scenes_name_the_file_the_line_and_the_key() {
    assert!(parse(Path::new("good.toml"), GOOD).is_ok());
    let e = err(&GOOD.replace("steps = 100", "steps = 100\nbogus = 1"));
    assert!(
        e.starts_with("bad.toml: ") && e.contains("bogus") && e.contains("line 14"),
        "{e}"
    );
    let e = err(&GOOD.replace("steps = 100", "steps = \"many\""));
    assert!(e.contains("line 13") && e.contains("expected u64"), "{e}");
    let e = err(&GOOD.replace("steps = 100", "steps = 0"));
    assert!(e.contains("line 13, `steps`") && e.contains(">= 1"), "{e}");
    let e = err(&GOOD.replace(
        "kind = \"springnetwork\"",
        "kind = \"springnetwork\"\npoisson = 0.5",
    ));
    assert!(
        e.contains("line 10, `poisson`") && e.contains("[0, 0.5)"),
        "{e}"
    );
    let e = err(&GOOD.replace(
        "kind = \"springnetwork\"",
        "kind = \"springnetwork\"\nkratio = 2",
    ));
    assert!(e.contains("`kratio`") && e.contains("poisson"), "{e}");
    let e = err(&GOOD.replace("group = 0", "group = 2"));
    assert!(
        e.contains("line 8, `group`") && e.contains("0 (original) or 1"),
        "{e}"
    );
    let e = err(&GOOD.replace("size = \"quick\"", "size = \"huge\""));
    assert!(e.contains("line 5") && e.contains("huge"), "{e}");
    let e = err(&GOOD.replace("size = \"quick\"", "size = \"quick\"\njitter = 0.3"));
    assert!(
        e.contains("line 6, `jitter`") && e.contains("[0, 0.25)"),
        "{e}"
    );
    let e = err(&GOOD.replace(
        "geometry = \"cylinder-tet\"",
        "geometry = \"cylinder-voronoi\"\nedge = 2",
    ));
    assert!(e.contains("`edge`") && e.contains("tetrahedral"), "{e}");
    let e = err(&GOOD.replace(
        "geometry = \"cylinder-tet\"",
        "geometry = \"cylinder-voronoi\"\nlattice = \"bcc\"",
    ));
    assert!(e.contains("`lattice`") && e.contains("tetrahedral"), "{e}");
    let e = err(&GOOD.replace("size = \"quick\"", "size = \"quick\"\nlattice = \"fcc\""));
    assert!(
        e.contains("line 6") && e.contains("fcc") && e.contains("bcc"),
        "{e}"
    );
    let e = err(&GOOD.replace("steps = 100", "steps = 100\nplatens = \"glued\""));
    assert!(
        e.contains("line 14") && e.contains("glued") && e.contains("at-cap"),
        "{e}"
    );
    let at_cap = parse(
        Path::new("good.toml"),
        &GOOD.replace("steps = 100", "steps = 100\nplatens = \"at-cap\""),
    )
    .unwrap();
    assert!(matches!(
        at_cap.test,
        specimens::blocks::scene::TestSpec::Squeeze {
            platens: specimens::blocks::scene::Platens::AtCap,
            ..
        }
    ));
    let e = err(&GOOD.replace("kind = \"squeeze\"", "kind = \"hole\""));
    assert!(e.contains("`kind`") && e.contains("plate-hole"), "{e}");
    let e = err(&GOOD.replace("steps = 100", "steps = 100\nstress = [1, 2, 3]"));
    assert!(
        e.contains("line 14, `stress`") && e.contains("hole test"),
        "{e}"
    );
    let e = err(&GOOD.replace("kind = \"blocks\"", "kind = \"balls\""));
    assert!(e.contains("`kind`"), "{e}");
    let e = err(&GOOD.replace("[[models]]\ngroup = 0\nkind = \"springnetwork\"\n", ""));
    assert!(e.contains("models"), "{e}");
    let hole = GOOD
        .replace("cylinder-tet", "plate-hole")
        .replace("kind = \"squeeze\"\nsteps = 100", "kind = \"hole\"")
        .replace("kind = \"springnetwork\"", "kind = \"softbond\"");
    let e = err(&hole);
    assert!(
        e.contains("`models`") && e.contains("spring-network"),
        "{e}"
    );
}

#[test]
fn a_quick_cylinder_scene_runs_and_reports_both_copies() {
    let text = GOOD.replace("steps = 100", "steps = 400").replace(
        "kind = \"springnetwork\"\n",
        "kind = \"springnetwork\"\n\n[[models]]\ngroup = 1\nkind = \"softbond\"\n",
    );
    let s = parse(Path::new("quick.toml"), &text).unwrap();
    let dir = std::env::temp_dir().join(format!("bondlab-bscene-{}", std::process::id()));
    let rows = scene::run_block_scene(&s, &dir).unwrap();
    eprintln!("{}", specimens::blocks::scene_run::rows_table(&rows));
    assert_eq!(rows.len(), 2);
    assert!(rows[0].blocks > 100 && rows[0].blocks == rows[1].blocks);
    assert!(rows[0].pass.is_some() && rows[1].pass.is_none());
    assert!(rows[0].e.unwrap().bulk > 0.0);
    for f in [
        "specimen.vtu",
        "squeeze-g0-springnetwork.csv",
        "squeeze-g1-softbond.csv",
        "summary.md",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `energies = true`: each copy's squeeze writes its energy balance, which closes within the
/// bound of docs/stability.md §4.2 (`2·|W|/N` plus what the contacts booked); springs without
/// the Poisson force (ν = 0), whose balance can close (the Poisson force has no potential).
/// A hole scene refuses the key.
#[test]
fn a_block_scene_with_energies_writes_each_copys_balance() {
    let text = format!("energies = true\n{GOOD}")
        .replace("steps = 100", "steps = 300")
        .replace(
            "kind = \"springnetwork\"\n",
            "kind = \"springnetwork\"\npoisson = 0.0\n\n[[models]]\ngroup = 1\nkind = \"softbond\"\n",
        );
    let s = parse(Path::new("energy.toml"), &text).unwrap();
    assert!(s.energies);
    let dir = std::env::temp_dir().join(format!("bondlab-benergy-{}", std::process::id()));
    scene::run_block_scene(&s, &dir).unwrap();
    for f in ["energy-g0-springnetwork.json", "energy-g1-softbond.json"] {
        let text = std::fs::read_to_string(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        let e: specimens::blocks::energy::BlockEnergyBalance = serde_json::from_str(&text).unwrap();
        assert!(e.boundary_work > 0.0 && e.strain_change > 0.0, "{f}: {e:?}");
        let allowed = 2.0 * e.boundary_work / 300.0 + e.contacts;
        assert!(
            e.residual.abs() <= allowed,
            "{f}: {e:?}, allowed {allowed:e}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
    let hole = format!("energies = true\n{GOOD}")
        .replace("cylinder-tet", "plate-hole")
        .replace("kind = \"squeeze\"\nsteps = 100", "kind = \"hole\"");
    let e = err(&hole);
    assert!(e.contains("`energies`") && e.contains("hole"), "{e}");
}

/// A stop request: set before the run, nothing runs and no summary is written; set once the
/// first copy's history is on disk, the run ends with that copy's row alone, inside the
/// second copy's loading (400 steps, read every 10), and again without a summary.
#[test]
fn a_stop_request_ends_a_block_scene_between_and_inside_copies() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let text = GOOD.replace("steps = 100", "steps = 400").replace(
        "kind = \"springnetwork\"\n",
        "kind = \"springnetwork\"\n\n[[models]]\ngroup = 1\nkind = \"softbond\"\n",
    );
    let s = parse(Path::new("quick.toml"), &text).unwrap();
    let dir = std::env::temp_dir().join(format!("bondlab-bstop-{}", std::process::id()));
    let stop = AtomicBool::new(true);
    let run = scene::run_block_scene_until(&s, &dir, &stop).unwrap();
    assert!(run.stopped && run.rows.is_empty());
    assert!(!dir.join("summary.md").exists());
    assert!(!dir.join("squeeze-g0-springnetwork.csv").exists());

    let stop = AtomicBool::new(false);
    let first = dir.join("squeeze-g0-springnetwork.csv");
    let run = std::thread::scope(|sc| {
        sc.spawn(|| {
            while !first.exists() {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            stop.store(true, Ordering::Relaxed);
        });
        scene::run_block_scene_until(&s, &dir, &stop).unwrap()
    });
    assert!(run.stopped);
    assert_eq!(run.rows.len(), 1, "the second copy was cut short");
    assert!(first.is_file() && !dir.join("squeeze-g1-softbond.csv").exists());
    assert!(!dir.join("summary.md").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
