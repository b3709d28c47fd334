//! `bondlab protocol pull --model softbond --set sb_soft=10 --set sb_cut=0 --out DIR` writes
//! `DIR/pull.csv` with `normal_displacement` and `normal_stress` columns, and its plot.

use std::process::Command;

#[test]
fn softbond_pull_with_overrides_writes_csv_and_plot() {
    let dir = std::env::temp_dir().join(format!("bondlab-cli-sb-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_bondlab"))
        .args([
            "protocol",
            "pull",
            "--model",
            "softbond",
            "--set",
            "sb_soft=10",
            "--set",
            "sb_cut=0",
            "--out",
            dir.to_str().unwrap(),
        ])
        .output()
        .expect("the binary runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("pull.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert!(header.contains(&"normal_displacement") && header.contains(&"normal_stress"));
    assert!(dir.join("pull.svg").exists());
    assert!(text.contains("tension"), "{text}");
    assert!(!text.contains("FAIL"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
