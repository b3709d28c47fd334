//! `history.csv` after a crash and `--resume`: the rows of the interrupted step are dropped,
//! none are duplicated or lost, and the file equals that of an uninterrupted run, byte for
//! byte, in a scene that branches (two variants from one state, a restore, a later bond).

use specimens::history::{self, HEADER, HistoryRow};
use specimens::scene::{self, Quiet, RunOptions, SceneRun};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

const SCENE: &str = r#"
[genesis]
resolution = 4.0

[output]
history_every = 50
vtk = false

[[steps]]
kind = "genesis"

[[steps]]
kind = "bond"
variants = [ { tag = "S0" }, { tag = "S10", soft = 10.0, cut = 0.0 } ]

[[steps]]
kind = "cycle"
cycles = 100

[[steps]]
kind = "save"
state = "S10-100"

[[steps]]
kind = "restore"
state = "iso"

[[steps]]
kind = "cycle"
cycles = 100

[[steps]]
kind = "save"
state = "iso-100"

[[steps]]
kind = "bond"
from = "iso-100"
variants = [ { tag = "T" } ]
"#;

/// Every checkpoint the scene saves, in order.
const STATES: [&str; 6] = [
    "iso",
    "bonded-S0",
    "bonded-S10",
    "S10-100",
    "iso-100",
    "bonded-T",
];

fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("scene-resume-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(out: &Path, resume: bool) -> SceneRun {
    let sc = scene::parse(Path::new("resume.toml"), SCENE).expect("scene");
    let mut o = RunOptions::new(out);
    o.resume = resume;
    scene::run_scene(&sc, &o, &mut Quiet).expect("run")
}

/// A copy of the reference output folder (flat: no VTK).
fn copy_of(reference: &Path, name: &str) -> PathBuf {
    let d = dir(name);
    for e in std::fs::read_dir(reference).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, d.join(p.file_name().unwrap())).unwrap();
    }
    d
}

fn carried(path: &Path) -> Option<Vec<HistoryRow>> {
    scene::load_state_with_history(path).expect("load").1
}

fn text(out: &Path) -> String {
    std::fs::read_to_string(out.join("history.csv")).unwrap()
}

/// The first `n` lines of `t` (the header is line 1), with their line breaks.
fn head(t: &str, n: usize) -> String {
    t.split_inclusive('\n').take(n).collect()
}

/// Rewrites a checkpoint as version 2 wrote it: no history section.
fn downgrade(path: &Path) {
    let mut b = scene::load_state(path)
        .unwrap()
        .to_checkpoint_bytes()
        .unwrap();
    // The version is the varint after the 8 magic bytes; an empty history is one zero byte.
    b[8] = 2;
    assert_eq!(b.pop(), Some(0));
    std::fs::write(path, b).unwrap();
}

fn resumed(r: &SceneRun) -> Vec<&str> {
    r.states
        .iter()
        .filter(|s| s.resumed)
        .map(|s| s.name.as_str())
        .collect()
}

#[test]
fn resume_after_a_crash_rebuilds_the_history_of_an_uninterrupted_run() {
    let reference = dir("reference");
    let r = run(&reference, false);
    let names: Vec<_> = r.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, STATES);
    let want = text(&reference);
    assert!(want.starts_with(HEADER));
    let rows = history::read(&reference.join("history.csv")).unwrap();
    assert_eq!(r.history_rows as usize, rows.len());
    assert_eq!(want.lines().count(), rows.len() + 1);

    // The reference itself: every (cycle, phase) once, cycles non-decreasing in a phase.
    let check = |rows: &[HistoryRow]| {
        let mut seen = HashSet::new();
        let mut last: HashMap<&str, u64> = HashMap::new();
        for r in rows {
            assert!(
                seen.insert((r.sample.cycle, r.phase.as_str())),
                "{r:?} twice"
            );
            let c = last.entry(&r.phase).or_insert(0);
            assert!(r.sample.cycle >= *c, "{r:?} after cycle {c}");
            *c = r.sample.cycle;
        }
    };
    check(&rows);
    let count = |p: &str| rows.iter().filter(|r| r.phase == p).count();
    assert!(count("servo") > 0);
    assert_eq!((count("cycle-3"), count("cycle-6")), (2, 2));
    for s in ["bonded-S0", "bonded-S10", "bonded-T"] {
        assert_eq!(count(s), 1, "{s}");
    }
    // Each state carries the rows written up to its save, its own bonding row included.
    let mut prev = 0;
    for s in STATES {
        let h = carried(&reference.join(format!("{s}.ckpt"))).expect("a history");
        assert!(h.len() >= prev && rows.starts_with(&h), "{s}");
        prev = h.len();
        if s.starts_with("bonded-") {
            assert_eq!(h.last().unwrap().phase, s);
        }
    }
    assert_eq!(prev, rows.len(), "the last state carries every row");
    let s10_rows = carried(&reference.join("bonded-S10.ckpt")).unwrap().len();

    // 1. Killed in the last step: its checkpoint is missing and history.csv ends with bogus
    //    rows of it, the last one cut short.
    let out = copy_of(&reference, "last-step");
    std::fs::remove_file(out.join("bonded-T.ckpt")).unwrap();
    let last = want.lines().last().unwrap();
    let bogus = format!(
        "{}\n{}\n987654,1.0e-3,-1",
        last,
        last.replace("bonded-T", "cycle-6")
    );
    std::fs::write(out.join("history.csv"), format!("{want}{bogus}")).unwrap();
    let r = run(&out, true);
    assert_eq!(resumed(&r), ["iso", "bonded-S0", "bonded-S10"]);
    assert_eq!(text(&out), want);
    check(&history::read(&out.join("history.csv")).unwrap());
    assert_eq!(r.history_rows as usize, rows.len());

    // 2. Killed in the middle of the first cycle step: the states after it are missing and
    //    history.csv holds the rows up to bonded-S10, one row of the step and a cut one.
    let out = copy_of(&reference, "mid-cycle");
    for s in ["S10-100", "iso-100", "bonded-T"] {
        std::fs::remove_file(out.join(format!("{s}.ckpt"))).unwrap();
    }
    let t = format!("{}{}", head(&want, s10_rows + 2), "250,3.1e");
    std::fs::write(out.join("history.csv"), t).unwrap();
    let r = run(&out, true);
    assert_eq!(resumed(&r), ["iso", "bonded-S0", "bonded-S10"]);
    assert_eq!(text(&out), want);

    // 3. Killed in the genesis: no checkpoint yet, history.csv holds a few genesis rows.
    let out = dir("genesis");
    let t = format!("{}{}", head(&want, 4), "1234,1.");
    std::fs::write(out.join("history.csv"), t).unwrap();
    let r = run(&out, true);
    assert!(resumed(&r).is_empty());
    assert_eq!(text(&out), want);

    // 4. history.csv lost: rebuilt from the states.
    let out = copy_of(&reference, "lost");
    std::fs::remove_file(out.join("history.csv")).unwrap();
    let r = run(&out, true);
    assert_eq!(resumed(&r).len(), 4, "genesis and the three variants");
    assert_eq!(text(&out), want);

    // 5. Version-2 states (no history): the rows in history.csv are kept as they are (the tail
    //    of an interrupted write dropped) and appended to, and the reports say so.
    let out = copy_of(&reference, "v2");
    for s in ["S10-100", "iso-100", "bonded-T"] {
        std::fs::remove_file(out.join(format!("{s}.ckpt"))).unwrap();
    }
    for s in ["iso", "bonded-S0", "bonded-S10"] {
        downgrade(&out.join(format!("{s}.ckpt")));
        assert_eq!(carried(&out.join(format!("{s}.ckpt"))), None);
    }
    let t = format!("{}{}", head(&want, s10_rows + 1), "250,3.1e");
    std::fs::write(out.join("history.csv"), t).unwrap();
    let r = run(&out, true);
    assert_eq!(resumed(&r), ["iso", "bonded-S0", "bonded-S10"]);
    assert!(r.states.iter().all(|s| s.no_history == s.resumed));
    assert_eq!(text(&out), want);
    // The states saved by this run carry the kept rows too.
    assert_eq!(
        carried(&out.join("bonded-T.ckpt")).unwrap(),
        rows,
        "bonded-T"
    );

    // 6. A corrupt history section: an error naming the file, history.csv untouched.
    let out = copy_of(&reference, "corrupt");
    let p = out.join("iso.ckpt");
    let mut b = std::fs::read(&p).unwrap();
    b.truncate(b.len() - 5);
    std::fs::write(&p, b).unwrap();
    let sc = scene::parse(Path::new("resume.toml"), SCENE).unwrap();
    let mut o = RunOptions::new(&out);
    o.resume = true;
    let e = scene::run_scene(&sc, &o, &mut Quiet)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&p.display().to_string()) && e.contains("history: "),
        "{e}"
    );
    assert_eq!(text(&out), want);
}
