//! `bondlab verify --extremes`: an output folder that cannot be written is refused with one
//! clear line and exit status 2 before any work starts; the map's own options conflict with
//! the rest of `verify`'s. (The map itself is checked on a few cells in
//! specimens/tests/extremes.rs; the whole map is `bondlab verify --extremes`.)

use std::process::Command;
use std::time::Instant;

#[test]
fn an_unwritable_output_folder_is_refused_before_any_work() {
    let dir = std::env::temp_dir().join(format!("bondlab-extremes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // A file where the output folder should be.
    let file = dir.join("not-a-folder");
    std::fs::write(&file, b"x").unwrap();
    let t = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_bondlab"))
        .args(["verify", "--extremes", "--out", file.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with("error: ") && err.contains("not-a-folder"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    // Refused at once: the first cell (a genesis) alone takes seconds.
    assert!(t.elapsed().as_secs_f64() < 2.0, "{:?}", t.elapsed());
    assert!(String::from_utf8_lossy(&out.stdout).is_empty());

    let out = Command::new(env!("CARGO_BIN_EXE_bondlab"))
        .args(["verify", "--extremes", "--quick"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--quick"));
    let _ = std::fs::remove_dir_all(&dir);
}
