//! `Observer::stop_requested`: the runner stops at the next step boundary, keeps the
//! checkpoints it wrote, flushes `history.csv` and says so in `SceneRun::stopped`.

use specimens::scene::{self, Observer, RunOptions, StateReport};
use std::path::Path;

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
cycles = 100000000
"#;

/// Asks to stop once it has seen `after` saved states and `cycles` progress calls since.
struct StopAfter {
    after: usize,
    states: usize,
    progress_after: u64,
    progress: u64,
}

impl Observer for StopAfter {
    fn state(&mut self, _: &StateReport) {
        self.states += 1;
    }
    fn progress(&mut self, _: u64, _: f64, _: [f64; 3]) {
        if self.states >= self.after {
            self.progress += 1;
        }
    }
    fn stop_requested(&mut self) -> bool {
        self.states >= self.after && self.progress >= self.progress_after
    }
}

fn run(name: &str, after: usize, progress_after: u64) -> (scene::SceneRun, std::path::PathBuf) {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("scene-stop-{name}"));
    let _ = std::fs::remove_dir_all(&out);
    let s = scene::parse(Path::new("stop.toml"), SCENE).unwrap();
    let mut obs = StopAfter {
        after,
        states: 0,
        progress_after,
        progress: 0,
    };
    let r = scene::run_scene(&s, &RunOptions::new(&out), &mut obs).unwrap();
    (r, out)
}

#[test]
fn a_stop_after_genesis_keeps_its_checkpoint_and_runs_nothing_more() {
    let (r, out) = run("genesis", 1, 0);
    assert!(r.stopped);
    assert_eq!(r.states.len(), 1);
    assert!(out.join("iso.ckpt").exists());
    assert!(!out.join("bonded-S0.ckpt").exists());
    // The genesis rows are in history.csv (header + at least one row).
    let h = std::fs::read_to_string(out.join("history.csv")).unwrap();
    assert!(h.lines().count() > 1, "{h}");
}

#[test]
fn a_stop_inside_an_endless_cycle_step_ends_it_within_a_progress_interval() {
    // Three states (iso, two variants), then two progress intervals (50 cycles each) into
    // the 1e8-cycle step.
    let (r, out) = run("cycle", 3, 2);
    assert!(r.stopped);
    let names: Vec<&str> = r.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["iso", "bonded-S0", "bonded-S10"]);
    for n in &names {
        assert!(out.join(format!("{n}.ckpt")).exists(), "{n}");
    }
}
