//! Progress off a terminal: `bondlab run` with stdout to a pipe prints each phase, one line per
//! lab run as it finishes and heartbeat lines for the runs still going, each as it happens
//! (not held in a buffer until the process ends).

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::Instant;

const SCENE: &str = r#"
name = "progress"
jobs = 2

[genesis]
resolution = 4.0

[[steps]]
kind = "genesis"
state = "iso"

[[steps]]
kind = "bond"
from = "iso"
variants = [ { tag = "S0" } ]

[[steps]]
kind = "lab"
test = "ucs2"
from = "bonded-S0"

[[steps]]
kind = "lab"
test = "tt2"
from = "bonded-S0"
"#;

#[test]
fn lab_runs_report_as_they_finish_and_beat_while_going() {
    let dir = std::env::temp_dir().join(format!("bondlab-progress-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("progress.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_bondlab"))
        .args(["run", scene.to_str().unwrap(), "--out"])
        .arg(dir.join("out"))
        .args(["--threads", "2", "--heartbeat", "0.1"])
        .env("CI", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the binary runs");
    let t0 = Instant::now();
    let reader = BufReader::new(child.stdout.take().unwrap());
    // (seconds since start, line, whether the process was still running when it arrived)
    let mut lines = Vec::new();
    for l in reader.lines() {
        let l = l.unwrap();
        let alive = child.try_wait().unwrap().is_none();
        lines.push((t0.elapsed().as_secs_f64(), l, alive));
    }
    let status = child.wait().unwrap();
    let text: Vec<&str> = lines.iter().map(|(_, l, _)| l.as_str()).collect();
    let all = text.join("\n");
    assert!(status.success(), "{all}");
    let at = |needle: &str| {
        text.iter()
            .position(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("no {needle:?} in\n{all}"))
    };
    let start = at("lab: 2 run(s), 2 at a time");
    let done_ucs2 = at("ucs2-S0 ");
    let done_tt2 = at("tt2-S0 ");
    let table = at("lab report ");
    assert!(
        start < done_ucs2.min(done_tt2) && done_ucs2.max(done_tt2) < table,
        "{all}"
    );
    // Heartbeats between the start of the batch and the last finished run, each naming a run,
    // its cycles, the elapsed time and how far it is from its stop.
    let beats: Vec<usize> = (start..done_ucs2.max(done_tt2))
        .filter(|&k| text[k].contains("still going"))
        .collect();
    assert!(!beats.is_empty(), "no heartbeat in\n{all}");
    for &k in &beats {
        let l = text[k];
        assert!(
            l.contains("-S0 still going: ") && l.contains(" cycles, "),
            "{l}"
        );
        assert!(
            l.contains("setting up") || (l.contains("e_zz ") && l.contains("stops when |szz| <")),
            "{l}"
        );
    }
    // Lines reach the pipe as they are printed: the first heartbeat and the first finished
    // run were read while the process was still running, and before its last line.
    let first = done_ucs2.min(done_tt2);
    for k in [beats[0], first] {
        assert!(
            lines[k].2,
            "line {k} arrived after the process ended:\n{all}"
        );
        assert!(lines[k].0 < lines[table].0, "{all}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
