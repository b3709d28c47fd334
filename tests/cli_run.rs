//! `bondlab run` and `bondlab bench` end to end: reports, checkpoints, clean CI logs, resume,
//! and one-line errors with exit status 2.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bondlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bondlab"))
        .args(args)
        .env("CI", "1")
        .output()
        .expect("the binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bondlab-cli-run-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn one_line_error(out: &Output) -> String {
    assert_eq!(out.status.code(), Some(2), "exit status");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    err
}

const SCENE: &str = r#"
[genesis]
resolution = 4.0

[[steps]]
kind = "genesis"

[[steps]]
kind = "bond"
variants = [ { tag = "S0" } ]

[[steps]]
kind = "vtk"
name = "final"
"#;

fn tiny_packing(dir: &Path) -> PathBuf {
    // 4 x 4 x 4 balls on a 2 mm grid, radius 1.01 mm: every neighbour overlaps by 20 um.
    let mut t = String::from(
        "# periodic cube [0, 8.0e-03]^3 m, 64 spheres\n# benchmark contact law\nx,y,z,radius,vx,vy,vz\n",
    );
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..4 {
                let c = |n: i32| 1e-3 + 2e-3 * n as f64;
                t.push_str(&format!("{},{},{},1.01e-3,0.01,0,0\n", c(i), c(j), c(k)));
            }
        }
    }
    let p = dir.join("tiny.csv");
    std::fs::write(&p, t).unwrap();
    p
}

#[test]
fn run_reports_states_writes_outputs_and_resumes() {
    let dir = scratch("scene");
    let scene = dir.join("small.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let out_dir = dir.join("out");
    let args = [
        "run",
        scene.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--threads",
        "2",
    ];
    let out = bondlab(&args);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // CI set: no progress bar, nothing on stderr.
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let iso = text
        .lines()
        .find(|l| l.starts_with("iso "))
        .expect("iso line");
    for word in [
        "balls",
        "porosity",
        "coordination",
        "stress [",
        "within tolerance",
        "cycles",
        "wall",
    ] {
        assert!(iso.contains(word), "{word} in {iso}");
    }
    let bonded = text
        .lines()
        .find(|l| l.starts_with("bonded-S0"))
        .expect("bonded line");
    assert!(
        bonded.contains("bonds ") && bonded.contains("stress [0.00000e0, 0.00000e0, 0.00000e0]"),
        "{bonded}"
    );
    for f in [
        "iso.ckpt",
        "bonded-S0.ckpt",
        "history.csv",
        "scene.pvd",
        "vtk/0003-final-contacts.vtu",
    ] {
        assert!(out_dir.join(f).exists(), "{f}");
    }
    let again = bondlab(&[&args[..], &["--resume"]].concat());
    assert!(again.status.success());
    let text = String::from_utf8_lossy(&again.stdout);
    assert_eq!(text.matches("resumed from").count(), 2, "{text}");

    // The bonded state benchmarks as it is.
    let ck = out_dir.join("bonded-S0.ckpt");
    let b = bondlab(&[
        "bench",
        "--checkpoint",
        ck.to_str().unwrap(),
        "--threads",
        "1",
        "--steps",
        "20",
    ]);
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    assert!(String::from_utf8_lossy(&b.stdout).contains("ns/contact-step"));
}

#[test]
fn run_errors_are_one_line_with_file_line_and_key() {
    let dir = scratch("errors");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[genesis]\nresolution = 4.0\nporosity = 2.0\n[[steps]]\nkind = \"genesis\"\n",
    )
    .unwrap();
    let e = one_line_error(&bondlab(&[
        "run",
        bad.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]));
    assert!(e.contains("bad.toml: line 3, `porosity`"), "{e}");
    std::fs::write(&bad, "[[steps]]\nkind = \"genesis\"\nstat = \"iso\"\n").unwrap();
    let e = one_line_error(&bondlab(&["run", bad.to_str().unwrap()]));
    assert!(e.contains("line 3, `stat`"), "{e}");
    let e = one_line_error(&bondlab(&[
        "run",
        dir.join("missing.toml").to_str().unwrap(),
    ]));
    assert!(e.contains("missing.toml"), "{e}");
    // A restore of a state that is not there.
    std::fs::write(&bad, "[[steps]]\nkind = \"restore\"\nstate = \"nowhere\"\n").unwrap();
    let e = one_line_error(&bondlab(&[
        "run",
        bad.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]));
    assert!(e.contains("nowhere.ckpt"), "{e}");
}

#[test]
fn bench_times_a_packing_and_rejects_bad_files() {
    let dir = scratch("bench");
    let p = tiny_packing(&dir);
    let out = bondlab(&[
        "bench",
        "--packing",
        p.to_str().unwrap(),
        "--threads",
        "1,2",
        "--steps",
        "50",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<_> = text
        .lines()
        .filter(|l| l.contains("ns/contact-step"))
        .collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert!(
        lines[0].contains("64 balls")
            && lines[0].contains("1 thread(s)")
            && lines[0].contains("speed-up 1.00x")
    );
    assert!(
        lines[1].contains("2 thread(s)")
            && lines[1].contains("steps/s")
            && lines[1].contains("peak memory")
    );
    // The same final state on 1 and 2 threads.
    let sum = |l: &str| l.split("checksum ").nth(1).map(str::to_owned);
    assert!(
        sum(lines[0]).is_some() && sum(lines[0]) == sum(lines[1]),
        "{text}"
    );
    // Interleaved in the default 5 rounds: the speed-up is the ratio of the printed medians
    // (each to 0.05 ns, the ratio to 0.005).
    let num = |l: &str, key: &str| -> f64 {
        let rest = l
            .split(key)
            .nth(1)
            .unwrap_or_else(|| panic!("{key} in {l}"));
        let end = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len());
        rest[..end]
            .parse()
            .unwrap_or_else(|_| panic!("{key} in {l}"))
    };
    assert!(
        lines.iter().all(|l| l.contains("50 steps in 5 rounds")),
        "{text}"
    );
    let (m1, m2) = (num(lines[0], "median "), num(lines[1], "median "));
    let (b1, b2) = (num(lines[0], "(best "), num(lines[1], "(best "));
    assert!(b1 <= m1 && b2 <= m2, "{text}");
    let tol = |a: f64, b: f64| 0.005 + (0.05 / a + 0.05 / b) * a / b;
    assert!(
        (num(lines[1], "speed-up ") - m1 / m2).abs() <= tol(m1, m2),
        "{text}"
    );
    assert!(
        (num(lines[1], "x (best ") - b1 / b2).abs() <= tol(b1, b2),
        "{text}"
    );
    // One round is the old back-to-back timing; the state is the same as with 5 rounds.
    let out = bondlab(&[
        "bench",
        "--packing",
        p.to_str().unwrap(),
        "--threads",
        "2",
        "--steps",
        "50",
        "--rounds",
        "1",
    ]);
    let one = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = one
        .lines()
        .find(|l| l.contains("50 steps in 1 round:"))
        .unwrap_or_else(|| panic!("{one}"));
    assert_eq!(sum(line), sum(lines[0]), "{one}");
    for r in ["0", "101"] {
        let e = one_line_error(&bondlab(&[
            "bench",
            "--packing",
            p.to_str().unwrap(),
            "--rounds",
            r,
        ]));
        assert!(
            e.contains(&format!("--rounds: {r}")) && e.contains("1 to 100"),
            "{e}"
        );
    }
    let e = one_line_error(&bondlab(&[
        "bench",
        "--packing",
        p.to_str().unwrap(),
        "--steps",
        "3",
        "--rounds",
        "4",
    ]));
    assert!(e.contains("--rounds") && e.contains("--steps 3"), "{e}");

    // Scaling rows: the packing and it tiled 2x along z, same law, cost per ball-step.
    let out = bondlab(&[
        "bench",
        "--packing",
        p.to_str().unwrap(),
        "--threads",
        "1",
        "--steps",
        "20",
        "--tile",
        "2",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("tiled 2x along z: 128 balls"), "{text}");
    assert!(text.contains("20 steps, single run:"), "{text}");
    let rows: Vec<_> = text
        .lines()
        .filter(|l| l.contains("scaling, 1 thread(s)"))
        .collect();
    assert_eq!(rows.len(), 2, "{text}");
    assert!(
        rows[0].contains("64 balls") && rows[1].contains("128 balls"),
        "{text}"
    );
    assert!(rows[1].contains("ns per ball-step"), "{text}");
    assert!(
        rows[0].contains("first count's 5 rounds") && rows[1].contains("(single run)"),
        "{text}"
    );
    // A tiny bonded soft-bond brick, built on the spot.
    let out = bondlab(&["bench", "--brick", "3", "--threads", "1", "--steps", "10"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let row = text
        .lines()
        .find(|l| l.contains("brick resolution 3 soft-bond S0"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        row.contains("ns/contact-step") && row.contains("10 steps"),
        "{row}"
    );
    let e = one_line_error(&bondlab(&["bench", "--brick", "0.5"]));
    assert!(e.contains("--brick") && e.contains("0.5"), "{e}");
    // The brick's timestep recomputed every 4 cycles while timed, named in its row.
    let out = bondlab(&[
        "bench",
        "--brick",
        "3",
        "--threads",
        "1",
        "--steps",
        "8",
        "--timestep-interval",
        "4",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.lines()
            .any(|l| l.contains("soft-bond S0, timestep every 4 cycles") && l.contains("8 steps")),
        "{text}"
    );
    let e = one_line_error(&bondlab(&[
        "bench",
        "--brick",
        "3",
        "--timestep-interval",
        "0",
    ]));
    assert!(e.contains("--timestep-interval") && e.contains("0"), "{e}");
    let e = one_line_error(&bondlab(&[
        "bench",
        "--packing",
        p.to_str().unwrap(),
        "--timestep-interval",
        "10",
    ]));
    assert!(
        e.contains("--timestep-interval") && e.contains("fixed timestep"),
        "{e}"
    );
    let e = one_line_error(&bondlab(&[
        "bench",
        "--packing",
        p.to_str().unwrap(),
        "--tile",
        "0",
    ]));
    assert!(e.contains("--tile"), "{e}");

    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "# periodic cube [0, 8.0e-03]^3 m\nx,y,z,radius,vx,vy,vz\n1e-3,1e-3,1e-3,1e-3,0,0,0\n1e-3,oops,1e-3,1e-3,0,0,0\n").unwrap();
    let e = one_line_error(&bondlab(&["bench", "--packing", bad.to_str().unwrap()]));
    assert!(e.contains("bad.csv:4"), "{e}");
    let e = one_line_error(&bondlab(&[
        "bench",
        "--packing",
        dir.join("none.csv").to_str().unwrap(),
    ]));
    assert!(e.contains("none.csv"), "{e}");
    let e = one_line_error(&bondlab(&[
        "bench",
        "--packing",
        p.to_str().unwrap(),
        "--threads",
        "0",
    ]));
    assert!(e.contains("--threads"), "{e}");
}

#[test]
fn bench_writes_its_rows_as_json_and_markdown() {
    let dir = scratch("bench-json");
    let p = tiny_packing(&dir);
    let json = dir.join("rows").join("bench.json");
    let md = dir.join("bench.md");
    let out = bondlab(&[
        "bench",
        "--packing",
        p.to_str().unwrap(),
        "--brick",
        "3",
        "--tile",
        "2",
        "--threads",
        "1,2",
        "--steps",
        "6",
        "--rounds",
        "2",
        "--json",
        json.to_str().unwrap(),
        "--markdown",
        md.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Every timing line is a row: 2 thread counts of the packing, its tiling (single run on
    // the first count), 2 of the brick. The scaling summary restates rows and is not one.
    let printed = text
        .lines()
        .filter(|l| l.contains("ns/contact-step") && !l.trim_start().starts_with("scaling"))
        .count();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let obj = doc.as_object().unwrap();
    assert_eq!(obj.keys().collect::<Vec<_>>(), ["rows"], "{doc}");
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 5, "{doc}");
    assert_eq!(rows.len(), printed, "{text}");
    let keys = [
        "input",
        "kind",
        "balls",
        "active_contacts",
        "threads",
        "median_ns_per_contact_step",
        "best_ns_per_contact_step",
        "speed_up",
        "peak_memory_bytes",
        "checksum",
    ];
    for r in rows {
        let mut got: Vec<&str> = r.as_object().unwrap().keys().map(String::as_str).collect();
        let mut want = keys.to_vec();
        got.sort_unstable();
        want.sort_unstable();
        assert_eq!(got, want, "{r}");
        let med = r["median_ns_per_contact_step"].as_f64().unwrap();
        let best = r["best_ns_per_contact_step"].as_f64().unwrap();
        assert!(best > 0.0 && best <= med, "{r}");
        assert!(r["active_contacts"].as_u64().unwrap() > 0, "{r}");
        let sum = r["checksum"].as_str().unwrap();
        assert!(
            sum.len() == 16 && sum.chars().all(|c| c.is_ascii_hexdigit()),
            "{r}"
        );
        // Linux reports VmHWM; a 64-ball run still holds more than 1 MiB.
        assert!(r["peak_memory_bytes"].as_u64().unwrap() > 1 << 20, "{r}");
        // The printed line carries the same checksum.
        assert!(text.contains(&format!("checksum {sum}")), "{text}");
    }
    let kinds: Vec<&str> = rows.iter().map(|r| r["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["packing", "packing", "tile", "brick", "brick"]);
    let threads: Vec<u64> = rows
        .iter()
        .map(|r| r["threads"].as_u64().unwrap())
        .collect();
    assert_eq!(threads, [1, 2, 1, 1, 2]);
    let balls: Vec<u64> = rows.iter().map(|r| r["balls"].as_u64().unwrap()).collect();
    assert_eq!(&balls[..3], [64, 64, 128]);
    assert_eq!(balls[3], balls[4]);
    assert_eq!(rows[0]["input"], p.to_str().unwrap());
    // A brick row names its input without the build time of the printed line.
    assert_eq!(rows[3]["input"], "brick resolution 3 soft-bond S0");
    // Speed-up: 1 on the reference count, the ratio of medians on the other, none for a
    // single run; one final state on both counts.
    assert_eq!(rows[0]["speed_up"].as_f64(), Some(1.0));
    let ratio = rows[0]["median_ns_per_contact_step"].as_f64().unwrap()
        / rows[1]["median_ns_per_contact_step"].as_f64().unwrap();
    assert!((rows[1]["speed_up"].as_f64().unwrap() - ratio).abs() < 1e-12 * ratio);
    assert!(rows[2]["speed_up"].is_null(), "{doc}");
    assert_eq!(rows[0]["checksum"], rows[1]["checksum"]);
    assert_eq!(rows[3]["checksum"], rows[4]["checksum"]);
    // No temporary file is left beside the outputs.
    let names: Vec<_> = std::fs::read_dir(json.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, ["bench.json"]);
    // The Markdown table: a header, its rule, one line per row, same checksums.
    let table = std::fs::read_to_string(&md).unwrap();
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 2 + rows.len(), "{table}");
    assert!(lines[0].starts_with("| input | kind |"), "{table}");
    for (l, r) in lines[2..].iter().zip(rows) {
        assert!(
            l.contains(&format!("`{}`", r["checksum"].as_str().unwrap())),
            "{l}"
        );
        assert!(
            l.contains(&format!("| {} |", r["kind"].as_str().unwrap())),
            "{l}"
        );
    }
    let e = one_line_error(&bondlab(&[
        "bench",
        "--packing",
        p.to_str().unwrap(),
        "--json",
        md.to_str().unwrap(),
        "--markdown",
        md.to_str().unwrap(),
    ]));
    assert!(e.contains("--json and --markdown"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
