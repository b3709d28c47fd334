//! A small scene end to end through the library: genesis, cycling, bonding variants (with and
//! without per-contact strength draws), history, VTK, and restore-and-continue bit for bit.

use specimens::bonding::{BondVariant, bond_variant};
use specimens::scene::{self, AnyState, Quiet, RunOptions};
use specimens::vtk::read_vtu;
use std::path::{Path, PathBuf};

const SCENE_A: &str = r#"
[genesis]
resolution = 4.0

[output]
history_every = 50

[[steps]]
kind = "genesis"

[[steps]]
kind = "cycle"
cycles = 300

[[steps]]
kind = "save"
state = "iso-300"

[[steps]]
kind = "bond"
from = "iso"
variants = [
  { tag = "S0" },
  { tag = "SD", soft = 10.0, cut = 0.0, ten_std = 5e6, coh_std = 20e6 },
]
"#;

const SCENE_B: &str = r#"
[output]
vtk = false

[[steps]]
kind = "restore"
state = "iso"

[[steps]]
kind = "cycle"
cycles = 300

[[steps]]
kind = "save"
state = "iso-300-restored"
"#;

fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn linear(path: &Path) -> specimens::Solver<models::Linear> {
    match scene::load_state(path).expect("load") {
        AnyState::Linear(s) => *s,
        other => panic!("expected a linear state, got {}", other.model()),
    }
}

fn bonded(path: &Path) -> specimens::Solver<models::SoftBond> {
    match scene::load_state(path).expect("load") {
        AnyState::SoftBond(s) => *s,
        other => panic!("expected a bonded state, got {}", other.model()),
    }
}

#[test]
fn small_scene_end_to_end() {
    let out = out_dir("scene-run");
    let sa = scene::parse(Path::new("a.toml"), SCENE_A).expect("scene A");
    let run = scene::run_scene(&sa, &RunOptions::new(&out), &mut Quiet).expect("run A");
    let names: Vec<_> = run.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["iso", "iso-300", "bonded-S0", "bonded-SD"]);
    let iso_r = &run.states[0];
    for k in 0..3 {
        assert!(
            (iso_r.stress[k] + 1e5).abs() <= 1e3,
            "iso stress {:?}",
            iso_r.stress
        );
    }
    assert_eq!(iso_r.stress_ok, Some(true));
    assert!(iso_r.cycles > 1000 && iso_r.bonds.is_none());

    // Bond counts: every iso contact with gap <= 0, and no force anywhere at the start.
    let iso = linear(&out.join("iso.ckpt"));
    let touching = iso
        .contacts()
        .outputs()
        .iter()
        .filter(|o| o.gap <= 0.0)
        .count();
    assert!(touching > 0);
    for name in ["bonded-S0", "bonded-SD"] {
        let b = bonded(&out.join(format!("{name}.ckpt")));
        let counts = b.bond_counts();
        assert_eq!(counts[1], touching, "{name}: bonds");
        let r = run.states.iter().find(|s| s.name == name).unwrap();
        assert_eq!(r.bonds, Some(touching));
        assert!(b.contacts().outputs().iter().all(|o| o.force.norm() == 0.0));
        assert!(b.balls().force().iter().all(|f| f.norm() == 0.0));
        assert!(b.balls().vel().iter().all(|v| v.norm() == 0.0));
        assert_eq!(b.cell_stress().norm(), 0.0);
    }
    // Per-contact draws: non-negative, spread, reproducible from the same iso state.
    let sd = bonded(&out.join("bonded-SD.ckpt"));
    let ten: Vec<f64> = sd.contacts().models().iter().map(|m| m.ten).collect();
    assert!(ten.iter().all(|&t| t >= 0.0));
    let mean = ten.iter().sum::<f64>() / ten.len() as f64;
    assert!((mean - 20e6).abs() < 2e6, "mean {mean}");
    assert!(ten.iter().any(|&t| (t - ten[0]).abs() > 1e5));
    let v = BondVariant {
        tag: "SD".into(),
        soft: 10.0,
        cut: 0.0,
        ten_std: 5e6,
        coh_std: 20e6,
        ..Default::default()
    };
    let (again, n) = bond_variant(iso.clone(), &v).expect("bond again");
    assert_eq!(n, touching);
    assert_eq!(
        again.to_checkpoint_bytes().unwrap(),
        sd.to_checkpoint_bytes().unwrap()
    );
    let s0 = bonded(&out.join("bonded-S0.ckpt"));
    assert!(
        s0.contacts()
            .models()
            .iter()
            .all(|m| m.ten == 20e6 && m.coh == 100e6)
    );

    // History and VTK.
    let hist = std::fs::read_to_string(out.join("history.csv")).unwrap();
    assert!(hist.starts_with(specimens::history::HEADER));
    assert_eq!(hist.lines().count() as u64, run.history_rows + 1);
    assert!(hist.lines().any(|l| l.ends_with(",servo")));
    let vtk = std::fs::read_to_string(out.join("vtk/0004-bonded-S0-contacts.vtu")).unwrap();
    let c = read_vtu(&vtk).expect("vtu");
    let status = c.array("bond_status").expect("bond_status");
    assert_eq!(status.len(), touching);
    assert!(status.iter().all(|&s| s == 1.0));
    let pvd = std::fs::read_to_string(out.join("scene.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), run.vtk_files);

    // Restore "iso" from the checkpoint written by the run and continue: bit-identical.
    let sb = scene::parse(Path::new("b.toml"), SCENE_B).expect("scene B");
    let mut o = RunOptions::new(&out);
    o.resume = true;
    scene::run_scene(&sb, &o, &mut Quiet).expect("run B");
    // The files differ in the history they carry (each scene's own rows), not in the state;
    // the cycle rows of both are the same, bit for bit.
    let (a, ha) = scene::load_state_with_history(&out.join("iso-300.ckpt")).unwrap();
    let (b, hb) = scene::load_state_with_history(&out.join("iso-300-restored.ckpt")).unwrap();
    let (AnyState::Linear(a), AnyState::Linear(b)) = (a, b) else {
        panic!("expected linear states")
    };
    assert!(
        a.to_checkpoint_bytes().unwrap() == b.to_checkpoint_bytes().unwrap(),
        "restored run differs"
    );
    let cycle_rows = |h: Option<Vec<specimens::history::HistoryRow>>| -> Vec<_> {
        h.expect("a history")
            .into_iter()
            .filter(|r| r.phase == "cycle-2")
            .collect()
    };
    // 300 cycles: a row every 50 in scene A, every 100 (the default) in B.
    let (ca, cb) = (cycle_rows(ha), cycle_rows(hb));
    assert_eq!((ca.len(), cb.len()), (6, 3));
    assert!(cb.iter().all(|r| ca.contains(r)), "{cb:?}");
    assert_eq!(
        linear(&out.join("iso-300.ckpt")).cycle_count(),
        iso.cycle_count() + 300
    );

    // Resume: genesis and bonded states are found, not recomputed.
    let again = scene::run_scene(&sa, &o, &mut Quiet).expect("resume A");
    assert!(again.states[0].resumed && again.states[2].resumed && again.states[3].resumed);
    // Scene B rewrote history.csv with its own rows; resuming A rebuilds A's from the states.
    assert_eq!(
        std::fs::read_to_string(out.join("history.csv")).unwrap(),
        hist
    );
}
