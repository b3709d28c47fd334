//! A scene is checked whole before any work starts: bad state names, missing current states,
//! lab steps on unbonded states and an output folder that cannot be written are refused at
//! once, before the genesis runs (the test would take seconds, not milliseconds, otherwise).

use specimens::scene::{self, Quiet, RunOptions};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bondlab-scene-check-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `text` as a scene in a fresh folder; returns the error and how long it took.
fn refused(text: &str, out: Option<&Path>) -> (String, Duration, PathBuf) {
    let d = dir("run");
    let path = d.join("bad.toml");
    let sc = scene::parse(&path, text).expect("parses");
    let out = out.map_or_else(|| d.join("out"), Path::to_path_buf);
    let t = Instant::now();
    let e = scene::run_scene(&sc, &RunOptions::new(&out), &mut Quiet)
        .expect_err("refused")
        .to_string();
    (e, t.elapsed(), out)
}

const GENESIS: &str =
    "[genesis]\nresolution = 5.0\n[[steps]]\nkind = \"genesis\"\nstate = \"iso\"\n";

#[test]
fn a_bad_from_in_a_later_step_is_refused_before_the_genesis_runs() {
    let text = format!(
        "{GENESIS}[[steps]]\nkind = \"bond\"\nfrom = \"isoo\"\nvariants = [{{ tag = \"S0\" }}]\n"
    );
    let (e, took, out) = refused(&text, None);
    assert!(
        e.contains("bad.toml: step 2 (bond) `from`")
            && e.contains("isoo")
            && e.contains("so far: iso"),
        "{e}"
    );
    // A resolution-5 genesis takes seconds; the check, none of it.
    assert!(took < Duration::from_millis(500), "{took:?}");
    assert!(!out.join("iso.ckpt").exists());
    // A lab step from a state no step saves, and one from the unbonded genesis state.
    let text = format!(
        "{GENESIS}[[steps]]\nkind = \"bond\"\nvariants = [{{ tag = \"S0\" }}]\n\
         [[steps]]\nkind = \"lab\"\ntest = \"tt\"\nfrom = \"bonded-S1\"\n"
    );
    let (e, _, _) = refused(&text, None);
    assert!(
        e.contains("step 3 (lab) `from`") && e.contains("so far: iso, bonded-S0"),
        "{e}"
    );
    let text = format!("{GENESIS}[[steps]]\nkind = \"lab\"\ntest = \"tt\"\nfrom = \"iso\"\n");
    let (e, _, _) = refused(&text, None);
    assert!(
        e.contains("step 2 (lab) `from`") && e.contains("bonded (softbond)"),
        "{e}"
    );
    // A save of the genesis state keeps its kind.
    let text = format!(
        "{GENESIS}[[steps]]\nkind = \"save\"\nstate = \"copy\"\n\
         [[steps]]\nkind = \"safety_sweep\"\nfrom = \"copy\"\n"
    );
    let (e, _, _) = refused(&text, None);
    assert!(e.contains("step 3 (safety_sweep) `from`"), "{e}");
}

#[test]
fn steps_without_a_current_state_and_missing_files_are_refused() {
    let (e, _, _) = refused("[[steps]]\nkind = \"cycle\"\ncycles = 10\n", None);
    assert!(
        e.contains("step 1 (cycle) `kind`") && e.contains("no current state"),
        "{e}"
    );
    let (e, _, _) = refused(
        "[[steps]]\nkind = \"restore\"\nfile = \"gone.ckpt\"\n",
        None,
    );
    assert!(
        e.contains("step 1 (restore) `file`") && e.contains("gone.ckpt"),
        "{e}"
    );
    let (e, _, _) = refused("[[steps]]\nkind = \"restore\"\nstate = \"nowhere\"\n", None);
    assert!(e.contains("nowhere.ckpt"), "{e}");
}

#[test]
fn a_state_left_by_an_earlier_run_in_the_folder_counts() {
    // `from` may name a checkpoint an earlier scene left in the output folder (as
    // doall-A10.toml reuses brick-A10.toml's states): the check accepts it, and the step
    // then fails only on what the file holds.
    let d = dir("earlier");
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("old.ckpt"), "not a checkpoint").unwrap();
    let (e, _, _) = refused(
        "[[steps]]\nkind = \"restore\"\nstate = \"old\"\n[[steps]]\nkind = \"cycle\"\ncycles = 1\n",
        Some(&out),
    );
    assert!(
        e.contains("old.ckpt") && e.contains("not a bondlab checkpoint"),
        "{e}"
    );
}

#[test]
fn an_output_folder_that_cannot_be_written_is_refused_first() {
    let d = dir("unwritable");
    // A path under a plain file cannot become a folder, for any user (root included).
    let file = d.join("plain");
    std::fs::write(&file, "x").unwrap();
    let (e, took, _) = refused(GENESIS, Some(&file.join("out")));
    assert!(
        e.contains("invalid output folder") && e.contains("plain/out"),
        "{e}"
    );
    assert!(took < Duration::from_millis(500), "{took:?}");
    // A read-only folder (root may write there anyway; then there is nothing to refuse).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let ro = d.join("ro");
        std::fs::create_dir_all(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        let writable = std::fs::write(ro.join("probe"), "").is_ok();
        if !writable {
            let (e, _, _) = refused(GENESIS, Some(&ro));
            assert!(
                e.contains("invalid output folder") && e.contains("denied"),
                "{e}"
            );
        }
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
}
