//! Crash and resume: a scene killed with SIGKILL at random points, several times, then
//! finished with `--resume`, ends with the same files as an uninterrupted run, bit for bit:
//! every checkpoint, `history.csv` (no row lost, none duplicated) and the lab run's
//! `history.csv` and `summary.json` (less its wall time).
//!
//! The kill times are drawn from a seed printed by the test (`BONDLAB_KILL_SEED=N` replays
//! one) as fractions of the uninterrupted run's wall time, so they land in the genesis, the
//! bonding, the cycling or the lab run alike.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

const SCENE: &str = r#"
[genesis]
resolution = 4.0

[output]
history_every = 50
vtk = false

[[steps]]
kind = "genesis"
state = "iso"

[[steps]]
kind = "bond"
from = "iso"
variants = [ { tag = "S0" }, { tag = "S10", soft = 10.0, cut = 0.0 } ]

[[steps]]
kind = "cycle"
cycles = 3000

[[steps]]
kind = "save"
state = "end"

[[steps]]
kind = "lab"
test = "tt2"
from = "bonded-S0"
"#;

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("bondlab-crash-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn command(scene: &Path, out: &Path, resume: bool) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_bondlab"));
    c.args([
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .args(["--threads", "2"])
    .env("CI", "1")
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    if resume {
        c.arg("--resume");
    }
    c
}

/// The result files of a run folder, by relative path: checkpoints and CSVs as they are,
/// `summary.json` without its `wall_seconds` line (a time, not a result). Temporary files
/// of interrupted atomic writes (`*.tmp`) are not results.
fn results(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let name = p.strip_prefix(dir).unwrap().display().to_string();
            let keep = name.ends_with(".ckpt")
                || name.ends_with("history.csv")
                || name.ends_with("summary.json");
            if !keep {
                continue;
            }
            let mut bytes = std::fs::read(&p).unwrap();
            if name.ends_with("summary.json") {
                let text = String::from_utf8(bytes).unwrap();
                bytes = text
                    .lines()
                    .filter(|l| !l.contains("\"wall_seconds\""))
                    .collect::<Vec<_>>()
                    .join("\n")
                    .into_bytes();
            }
            out.insert(name, bytes);
        }
    }
    out
}

/// A small deterministic generator (SplitMix64) for the kill times.
struct Mix(u64);

impl Mix {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn a_scene_killed_several_times_and_resumed_ends_bit_identical() {
    let dir = scratch();
    let scene = dir.join("crash.toml");
    std::fs::write(&scene, SCENE).unwrap();

    // The uninterrupted run.
    let reference = dir.join("reference");
    let t = Instant::now();
    let out = command(&scene, &reference, false).output().unwrap();
    let full = t.elapsed();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let want = results(&reference);
    for f in [
        "iso.ckpt",
        "bonded-S0.ckpt",
        "bonded-S10.ckpt",
        "end.ckpt",
        "history.csv",
    ] {
        assert!(want.contains_key(f), "{f} in {:?}", want.keys());
    }
    assert!(want.keys().any(|k| k.ends_with("summary.json")));

    let seed = std::env::var("BONDLAB_KILL_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .subsec_nanos() as u64
        });
    println!("kill seed {seed} (BONDLAB_KILL_SEED={seed} replays it); full run {full:?}");
    let mut rng = Mix(seed);
    let crashed = dir.join("crashed");
    let mut kills = 0;
    let mut scale = 1.0;
    for attempt in 0..16 {
        if kills == 3 {
            break;
        }
        // Somewhere in the first 90 % of a whole run (a resumed run skips what is done, so
        // later kills land further on). A run that ends before its kill leaves nothing to
        // resume: start the sequence again, with shorter times.
        let after = full.mul_f64(scale * (0.02 + 0.88 * rng.unit()));
        let mut child = command(&scene, &crashed, kills > 0).spawn().unwrap();
        std::thread::sleep(after);
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            child.wait().unwrap();
            kills += 1;
            let done: Vec<&str> = ["iso", "bonded-S10", "end"]
                .into_iter()
                .filter(|s| crashed.join(format!("{s}.ckpt")).exists())
                .collect();
            println!("kill {kills}: after {after:?}, states on disk: {done:?}");
        } else {
            let status = child.wait().unwrap();
            assert!(status.success(), "attempt {attempt} failed: {status:?}");
            println!("attempt {attempt}: finished within {after:?}; starting again");
            std::fs::remove_dir_all(&crashed).unwrap();
            kills = 0;
            scale *= 0.7;
        }
    }
    assert_eq!(kills, 3, "three kills in a row");
    let out = command(&scene, &crashed, true).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = results(&crashed);
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>(),
        "the same result files"
    );
    for (name, bytes) in &want {
        assert!(
            got[name] == *bytes,
            "{name} differs after {kills} kills (seed {seed})"
        );
    }
    // No row lost or duplicated: the same rows, and every (phase, cycle) once.
    let hist = String::from_utf8(got["history.csv"].clone()).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for line in hist.lines().skip(1) {
        let cols: Vec<&str> = line.split(',').collect();
        let key = (cols[0].to_string(), cols.last().unwrap().to_string());
        assert!(seen.insert(key), "duplicated row {line}");
    }
    println!(
        "{kills} kills, resumed to the end: {} result files identical, {} history rows, 0 lost, 0 duplicated",
        want.len(),
        seen.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
