//! Property-based fuzzing of every reader of user files: the scene TOML (ball and block
//! scenes, and the whole-scene check), the protocol TOML, the packing CSV and the checkpoint
//! loader (truncated, bit-flipped, wrong version, huge counts, foreign bytes).
//!
//! Each input is a valid seed file changed by a few random edits (deletions, insertions of
//! TOML/CSV tokens and extreme numbers, duplicated spans, flipped bits, huge varints), or
//! plain random text/bytes. Properties, for every input:
//! * no panic (a panic fails the test, with proptest's minimal input);
//! * no hang: every input takes under [`MAX_SECONDS`];
//! * no unbounded allocation: the peak heap growth of the reading thread stays under
//!   [`MAX_HEAP`] (a counting allocator);
//! * a rejection is a clear error: it names the file and says something after the name.
//!
//! Where a file is accepted and cheap to use, it is used too: a parsed protocol with few
//! steps is run, a parsed packing becomes a solver that cycles, a loaded checkpoint cycles
//! (an error is fine, a panic is not).
//!
//! Cases per strategy: [`DEFAULT_CASES`] in the default test run (a few seconds per parser in
//! release); `BONDLAB_FUZZ_CASES=N` sets another count, e.g. the long campaign of
//! docs/stability.md:
//! `BONDLAB_FUZZ_CASES=50000 cargo test --release --test fuzz -- --nocapture`.

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use specimens::contact::ContactTemplate;
use specimens::history::{HistoryRow, Sample};
use specimens::{Balls, Boundary, Domain, Solver, SolverParams, Timestep, Wall};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;
use std::time::{Duration, Instant};

/// Cases per strategy in the default run.
const DEFAULT_CASES: u32 = 1500;
/// The longest any one input may take (s); a parse takes microseconds, a cycled checkpoint
/// milliseconds, so this is far above any honest input and far below a hang.
const MAX_SECONDS: f64 = 2.0;
/// The largest heap growth of the reading thread for one input (bytes). The seed files are
/// under 20 kB; their states need well under 1 MiB.
const MAX_HEAP: usize = 64 << 20;

// --- A per-thread counting allocator -----------------------------------------------------

struct Counting;

thread_local! {
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn count(delta: isize) {
    let _ = LIVE.try_with(|l| {
        let now = l.get() + delta;
        l.set(now);
        let _ = PEAK.try_with(|p| p.set(p.get().max(now)));
    });
}

// SAFETY: every call is forwarded to the system allocator unchanged; the counters are
// thread-local cells with constant initialisers (no allocation, no destructor).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(layout.size() as isize);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        count(-(layout.size() as isize));
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new: usize) -> *mut u8 {
        count(new as isize - layout.size() as isize);
        unsafe { System.realloc(ptr, layout, new) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Runs `f`, returning its result, the wall time and the peak heap growth of this thread.
fn measured<T>(f: impl FnOnce() -> T) -> (T, Duration, usize) {
    let base = LIVE.with(Cell::get);
    PEAK.with(|p| p.set(base));
    let t = Instant::now();
    let out = f();
    let took = t.elapsed();
    let peak = PEAK.with(Cell::get) - base;
    (out, took, peak.max(0) as usize)
}

// --- The campaign bookkeeping ------------------------------------------------------------

fn cases() -> u32 {
    std::env::var("BONDLAB_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_CASES)
}

#[derive(Default)]
struct Tally {
    inputs: u64,
    accepted: u64,
    slowest: Duration,
    heap: usize,
}

impl Tally {
    fn check(&mut self, took: Duration, heap: usize, accepted: bool) -> Result<(), TestCaseError> {
        self.inputs += 1;
        self.accepted += u64::from(accepted);
        self.slowest = self.slowest.max(took);
        self.heap = self.heap.max(heap);
        prop_assert!(took.as_secs_f64() < MAX_SECONDS, "took {took:?}");
        prop_assert!(heap < MAX_HEAP, "heap grew by {heap} bytes");
        Ok(())
    }

    fn print(&self, what: &str) {
        println!(
            "fuzz {what}: {} inputs, {} accepted, {} rejected, 0 panics, slowest {:.2} ms, peak heap {} kB",
            self.inputs,
            self.accepted,
            self.inputs - self.accepted,
            self.slowest.as_secs_f64() * 1e3,
            self.heap / 1024
        );
    }
}

/// Runs `strategy` for [`cases`] inputs through `test`, which returns whether the input was
/// accepted; fails on the first failing input (proptest shrinks it).
fn campaign<S: Strategy>(
    what: &str,
    strategy: S,
    mut test: impl FnMut(S::Value) -> Result<bool, TestCaseError>,
) where
    S::Value: std::fmt::Debug,
{
    let mut runner = TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    });
    let tally = std::cell::RefCell::new(Tally::default());
    let test = std::cell::RefCell::new(&mut test);
    let result = runner.run(&strategy, |input| {
        let (accepted, took, heap) = measured(|| (test.borrow_mut())(input));
        tally.borrow_mut().check(took, heap, accepted?)
    });
    tally.borrow().print(what);
    if let Err(e) = result {
        panic!("{what}: {e}");
    }
}

/// A rejection must name the file and say what is wrong.
fn clear(message: &str, file: &str) -> Result<(), TestCaseError> {
    prop_assert!(message.contains(file), "no file name in {message:?}");
    let rest = message.split_once(file).map_or("", |(_, r)| r);
    prop_assert!(
        rest.trim_start_matches([':', ' ']).len() >= 3,
        "nothing said after the file name: {message:?}"
    );
    Ok(())
}

// --- Text mutations ----------------------------------------------------------------------

/// Tokens inserted into TOML and CSV text: syntax, keys and extreme numbers.
const TOKENS: &[&str] = &[
    "\n",
    "=",
    " = ",
    "\"",
    "'",
    "[",
    "]",
    "{",
    "}",
    ",",
    "#",
    ".",
    "\t",
    "\u{0}",
    "é",
    "\u{feff}",
    "\"\"\"",
    "'''",
    "0",
    "-0",
    "-1",
    "1e309",
    "-1e309",
    "1e-320",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967296",
    "0x7f",
    "1_000",
    "true",
    "1979-05-27",
    "[[steps]]\n",
    "[genesis]\n",
    "[output]\n",
    "[genesis.properties]\n",
    "kind = \"lab\"\n",
    "kind = \"bond\"\n",
    "kind = \"restore\"\n",
    "kind = \"cycle\"\n",
    "from = \"iso\"\n",
    "from = \"nowhere\"\n",
    "state = \"iso\"\n",
    "cycles = 0\n",
    "variants = []\n",
    "variants = [{ tag = \"S0\" }, { tag = \"S0\" }]\n",
    "jobs = 0\n",
    "resolution = 1e9\n",
    "test = \"triax\"\n",
    "confinement = 1\n",
    "[[contacts]]\n",
    "[[methods]]\n",
    "[properties]\n",
    "geometry = { r1 = 0, r2 = -1 }\n",
    "segments = [{ steps = 1 }]\n",
    "dt = 0\n",
    "model = \"softbond\"\n",
    "# periodic cube [0, 1e-300]^3\n",
    "# periodic cube [0, nan]^3\n",
    "x,y,z,radius,vx,vy,vz\n",
    "0,0,0,0,0,0,0\n",
    "1e308,1e308,1e308,1e308,0,0,0\n",
    "1,2,3\n",
];

#[derive(Debug, Clone)]
enum Edit {
    Delete(u32, u8),
    Insert(u32, usize),
    Replace(u32, char),
    Duplicate(u32, u16, u32),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<u32>(), 1u8..40).prop_map(|(p, n)| Edit::Delete(p, n)),
        (any::<u32>(), 0..TOKENS.len()).prop_map(|(p, t)| Edit::Insert(p, t)),
        (any::<u32>(), any::<char>()).prop_map(|(p, c)| Edit::Replace(p, c)),
        (any::<u32>(), 1u16..400, any::<u32>()).prop_map(|(a, n, b)| Edit::Duplicate(a, n, b)),
    ]
}

fn apply_text(seed: &str, edits: &[Edit]) -> String {
    let mut c: Vec<char> = seed.chars().collect();
    for e in edits {
        let at = |p: u32, len: usize| if len == 0 { 0 } else { p as usize % (len + 1) };
        match *e {
            Edit::Delete(p, n) => {
                let a = at(p, c.len());
                let b = (a + n as usize).min(c.len());
                c.drain(a..b);
            }
            Edit::Insert(p, t) => {
                let a = at(p, c.len());
                c.splice(a..a, TOKENS[t].chars());
            }
            Edit::Replace(p, ch) => {
                if !c.is_empty() {
                    let a = p as usize % c.len();
                    c[a] = ch;
                }
            }
            Edit::Duplicate(a, n, b) => {
                let a = at(a, c.len());
                let e = (a + n as usize).min(c.len());
                let span: Vec<char> = c[a..e].to_vec();
                let b = at(b, c.len());
                c.splice(b..b, span);
            }
        }
    }
    c.into_iter().collect()
}

/// Mutated seeds (one to three edits of one of `seeds`) and, one input in eight, random text.
fn text_inputs(seeds: &'static [&'static str]) -> impl Strategy<Value = String> {
    prop_oneof![
        7 => (0..seeds.len(), prop::collection::vec(edit(), 1..4))
            .prop_map(move |(s, e)| apply_text(seeds[s], &e)),
        1 => any::<String>(),
    ]
}

// --- Seeds -------------------------------------------------------------------------------

const SCENE_SEEDS: &[&str] = &[
    include_str!("../specimens/scenes/brick-quick.toml"),
    include_str!("../specimens/scenes/doall-A10.toml"),
    include_str!("../specimens/scenes/safety-A10.toml"),
    include_str!("../specimens/scenes/brick-resolution.toml"),
    r#"
name = "all"
jobs = 2
[genesis]
resolution = 4.0
model = "linear"
[genesis.properties]
fric = 0.1
[output]
history_every = 10
vtk = false
[[steps]]
kind = "genesis"
state = "iso"
[[steps]]
kind = "bond"
from = "iso"
variants = [ { tag = "S0", soft = 0.0, cut = 1.0 } ]
[[steps]]
kind = "restore"
state = "bonded-S0"
[[steps]]
kind = "cycle"
cycles = 10
[[steps]]
kind = "solve"
ratio = 1e-3
max_cycles = 100
[[steps]]
kind = "save"
state = "after"
[[steps]]
kind = "vtk"
name = "snap"
[[steps]]
kind = "lab"
test = "triax"
from = "bonded-S0"
confinement = -1e5
timestep_safety = 0.5
timestep_interval = 10
[[steps]]
kind = "safety_sweep"
from = "bonded-S0"
safeties = [0.5, 1.0]
intervals = [1, 10]
"#,
];

const BLOCK_SCENE_SEEDS: &[&str] = &[
    include_str!("../specimens/scenes/cylinder-tet.toml"),
    include_str!("../specimens/scenes/cylinder-voronoi.toml"),
    include_str!("../specimens/scenes/hole.toml"),
];

const PROTOCOL_SEEDS: &[&str] = &[
    include_str!("../harness/protocols/linear-load-slide-unload.toml"),
    r#"
model = "softbond"
dt = 1e-7
record_every = 5
stop = "after-bonds-broken"
stop_extra_steps = 10
inertial_mass = 1e-5
[properties]
ten = 1e6
coh = 1e6
[[methods]]
deformability = { emod = 1e9, kratio = 2.0 }
[[methods]]
bond = { gap = 0.0 }
[[contacts]]
label = "pull"
geometry = { r1 = 1e-3, r2 = 2e-3 }
gap = 0.0
properties = { soft = 10.0 }
segments = [ { steps = 200, velocity = [0.01, 0, 0], normal_stress = -1e5 }, { steps = 50, spin = [0, 0.1, 0] } ]
[[contacts]]
label = "faces"
geometry = { area = 1e-6, length = 1e-3 }
segments = [ { steps = 100, velocity = [0, 0.01, 0] } ]
"#,
];

fn tiny_packing_text() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| {
        let mut t = String::from(
            "# periodic cube [0, 8.0e-03]^3 m, 27 spheres\n# benchmark contact law\nx,y,z,radius,vx,vy,vz\n",
        );
        for i in 0..3 {
            for j in 0..3 {
                for k in 0..3 {
                    let c = |n: i32| 1e-3 + 2.5e-3 * n as f64;
                    t.push_str(&format!("{},{},{},1.3e-3,0.01,0,-0.02\n", c(i), c(j), c(k)));
                }
            }
        }
        t
    })
}

// --- Scene TOML ----------------------------------------------------------------------------

#[test]
fn fuzz_scene_toml() {
    let out = std::env::temp_dir().join(format!("bondlab-fuzz-scene-{}", std::process::id()));
    campaign("scene TOML", text_inputs(SCENE_SEEDS), |text| {
        match specimens::scene::parse(Path::new("fuzz.toml"), &text) {
            Ok(scene) => {
                // The whole-scene check runs no step: it may refuse, it may not panic.
                if let Err(e) = specimens::scene::check_steps(&scene, &out) {
                    clear(&e.to_string(), "fuzz.toml")?;
                }
                Ok(true)
            }
            Err(e) => clear(&e.to_string(), "fuzz.toml").map(|_| false),
        }
    });
}

#[test]
fn fuzz_block_scene_toml() {
    campaign("block scene TOML", text_inputs(BLOCK_SCENE_SEEDS), |text| {
        match specimens::blocks::scene::parse(Path::new("fuzz.toml"), &text) {
            Ok(_) => Ok(true),
            Err(e) => clear(&e.to_string(), "fuzz.toml").map(|_| false),
        }
    });
}

// --- Protocol TOML -------------------------------------------------------------------------

#[test]
fn fuzz_protocol_toml() {
    campaign("protocol TOML", text_inputs(PROTOCOL_SEEDS), |text| {
        let path = Path::new("fuzz.toml");
        match harness::protocol::file::parse(path, &text) {
            Ok(file) => {
                // Binding and running: only where it is cheap (the step count is the user's).
                let steps: u64 = file
                    .contacts
                    .iter()
                    .flat_map(|c| c.segments.iter().map(|s| s.steps))
                    .fold(0u64, u64::saturating_add);
                if steps <= 5_000 && file.record_every > 0 {
                    let r = if file.model == "softbond" {
                        harness::protocol::file::run_file::<models::SoftBond>(path, &file, None)
                            .map(|_| ())
                    } else {
                        harness::protocol::file::run_file::<models::Linear>(path, &file, None)
                            .map(|_| ())
                    };
                    if let Err(e) = r {
                        clear(&e.to_string(), "fuzz.toml")?;
                    }
                }
                Ok(true)
            }
            Err(e) => clear(&e.to_string(), "fuzz.toml").map(|_| false),
        }
    });
}

// --- Packing CSV ---------------------------------------------------------------------------

#[test]
fn fuzz_packing_csv() {
    static SEEDS: std::sync::OnceLock<[&'static str; 2]> = std::sync::OnceLock::new();
    let seeds: &'static [&'static str] = SEEDS.get_or_init(|| {
        [
            tiny_packing_text(),
            // The first 40 rows of the shipped benchmark packing.
            {
                let full = specimens::packing::BUILTIN_PACKINGS[0].1;
                let end = full
                    .match_indices('\n')
                    .nth(43)
                    .map_or(full.len(), |(k, _)| k);
                &full[..end]
            },
        ]
    });
    campaign("packing CSV", text_inputs(seeds), |text| {
        match specimens::packing::parse_packing(&text, 2000.0, "fuzz.csv") {
            Ok(p) => {
                // A small accepted packing must make a solver that cycles, or say why not.
                if p.balls.len() <= 100 {
                    let law = models::Linear {
                        kn: 1e4,
                        ks: 1e4,
                        fric: 0.5,
                        ..Default::default()
                    };
                    let params = SolverParams {
                        timestep: Timestep::Auto {
                            safety: 0.8,
                            interval: 1,
                        },
                        ..Default::default()
                    };
                    let r = Solver::new(p.balls, p.domain, ContactTemplate::new(law), params)
                        .and_then(|mut s| s.cycle(3));
                    if let Err(e) = r {
                        prop_assert!(!e.to_string().is_empty());
                    }
                }
                Ok(true)
            }
            Err(e) => clear(&e.to_string(), "fuzz.csv").map(|_| false),
        }
    });
}

// --- Checkpoints ---------------------------------------------------------------------------

/// A bonded soft-bond state with a wall in a box with stop faces on z, and history rows; and
/// a linear periodic state.
fn checkpoints() -> &'static [Vec<u8>; 2] {
    static CK: std::sync::OnceLock<[Vec<u8>; 2]> = std::sync::OnceLock::new();
    CK.get_or_init(|| {
        let r = 1e-3;
        let mut b = Balls::new();
        for (k, x) in [0.0, 1.9e-3, 3.8e-3, 5.7e-3].into_iter().enumerate() {
            b.add(
                nalgebra::Vector3::new(x, 1e-4 * k as f64, r * 0.99),
                r,
                2000.0,
            )
            .unwrap();
        }
        let domain = Domain::new(
            nalgebra::Vector3::new(-0.01, -0.01, -0.001),
            nalgebra::Vector3::new(0.01, 0.01, 0.02),
            [Boundary::Periodic, Boundary::Periodic, Boundary::Stop],
        )
        .unwrap();
        let tmpl = ContactTemplate::new(models::SoftBond {
            fric: 0.5,
            ten: 1e6,
            coh: 1e6,
            ..Default::default()
        })
        .with_method(contact_api::Method::Deformability {
            emod: 1e8,
            kratio: 2.5,
        });
        let params = SolverParams {
            damping: 0.7,
            proximity: 1e-4,
            ..Default::default()
        };
        let mut s = Solver::new(b, domain, tmpl.clone(), params).unwrap();
        let floor = Wall::rectangle(
            "floor",
            nalgebra::Vector3::zeros(),
            nalgebra::Vector3::z(),
            [0.01, 0.01],
        )
        .unwrap();
        s.add_wall(floor, tmpl).unwrap();
        let gap = contact_api::GapInterval::up_to(1e-4);
        let bonded = s
            .apply_method(&contact_api::Method::Bond { gap }, gap)
            .unwrap();
        assert!(bonded >= 3, "{bonded} bonds");
        s.cycle(10).unwrap();
        let rows: Vec<HistoryRow> = ["iso", "bonded-S0"]
            .iter()
            .map(|p| HistoryRow {
                sample: Sample::of(&s),
                phase: p.to_string(),
            })
            .collect();
        let soft = s.to_checkpoint_bytes_with_history(&rows).unwrap();

        let mut b = Balls::new();
        for (k, x) in [0.0, 1.9e-3, 3.8e-3].into_iter().enumerate() {
            b.add(nalgebra::Vector3::new(x, 1e-4 * k as f64, 0.0), r, 2000.0)
                .unwrap();
        }
        let domain = Domain::periodic(
            nalgebra::Vector3::repeat(-0.05),
            nalgebra::Vector3::repeat(0.05),
        )
        .unwrap();
        let law = models::Linear {
            kn: 1e5,
            ks: 4e4,
            fric: 0.5,
            ..Default::default()
        };
        let mut s = Solver::new(
            b,
            domain,
            ContactTemplate::new(law),
            SolverParams::default(),
        )
        .unwrap();
        s.cycle(10).unwrap();
        [soft, s.to_checkpoint_bytes_with_history(&[]).unwrap()]
    })
}

#[derive(Debug, Clone)]
enum ByteEdit {
    Truncate(u32),
    Flip(u32, u8),
    Set(u32, u8),
    /// A varint of a huge count: u32::MAX or u64::MAX.
    Huge(u32, bool),
    Version(u8),
    Duplicate(u32, u16, u32),
}

fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    prop_oneof![
        1 => any::<u32>().prop_map(ByteEdit::Truncate),
        3 => (any::<u32>(), 0u8..8).prop_map(|(p, b)| ByteEdit::Flip(p, b)),
        1 => (any::<u32>(), prop::sample::select(vec![0u8, 1, 0x7f, 0x80, 0xff]))
            .prop_map(|(p, v)| ByteEdit::Set(p, v)),
        1 => (any::<u32>(), any::<bool>()).prop_map(|(p, l)| ByteEdit::Huge(p, l)),
        1 => any::<u8>().prop_map(ByteEdit::Version),
        1 => (any::<u32>(), 1u16..200, any::<u32>())
            .prop_map(|(a, n, b)| ByteEdit::Duplicate(a, n, b)),
    ]
}

fn apply_bytes(seed: &[u8], edits: &[ByteEdit]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for e in edits {
        let at = |p: u32, len: usize| if len == 0 { 0 } else { p as usize % len };
        match *e {
            ByteEdit::Truncate(p) => b.truncate(p as usize % (b.len() + 1)),
            ByteEdit::Flip(p, bit) if !b.is_empty() => {
                let k = at(p, b.len());
                b[k] ^= 1 << bit;
            }
            ByteEdit::Set(p, v) if !b.is_empty() => {
                let k = at(p, b.len());
                b[k] = v;
            }
            ByteEdit::Huge(p, long) => {
                let k = at(p, b.len());
                let v: &[u8] = if long {
                    &[0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x01]
                } else {
                    &[0xff, 0xff, 0xff, 0xff, 0x0f]
                };
                let e = (k + v.len()).min(b.len());
                b.splice(k..e, v.iter().copied());
            }
            ByteEdit::Version(v) if b.len() > 8 => b[8] = v,
            ByteEdit::Duplicate(a, n, c) => {
                let a = at(a, b.len());
                let e = (a + n as usize).min(b.len());
                let span = b[a..e].to_vec();
                let c = at(c, b.len());
                b.splice(c..c, span);
            }
            _ => {}
        }
    }
    b
}

#[test]
fn fuzz_checkpoint_loader() {
    let seeds = checkpoints();
    // The seeds load and continue (so the edits start from files that work).
    let p = Path::new("seed.ckpt");
    let mut soft = Solver::<models::SoftBond>::from_checkpoint_bytes(&seeds[0], p).unwrap();
    soft.cycle(3).unwrap();
    assert_eq!(soft.walls().len(), 1);
    let mut lin = Solver::<models::Linear>::from_checkpoint_bytes(&seeds[1], p).unwrap();
    lin.cycle(3).unwrap();
    let inputs = prop_oneof![
        8 => (0..2usize, prop::collection::vec(byte_edit(), 1..5))
            .prop_map(|(s, e)| apply_bytes(&checkpoints()[s], &e)),
        1 => prop::collection::vec(any::<u8>(), 0..64),
        1 => prop::collection::vec(any::<u8>(), 0..64).prop_map(|mut v| {
            let mut b = b"BONDLAB\0".to_vec();
            b.append(&mut v);
            b
        }),
    ];
    let dir = std::env::temp_dir().join(format!("bondlab-fuzz-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fuzz.ckpt");
    campaign("checkpoint loader", inputs, |bytes| {
        // Through the file reader the scene runner uses: it dispatches on the header's model.
        std::fs::write(&path, &bytes).unwrap();
        match specimens::scene::load_state_with_history(&path) {
            Ok((state, _rows)) => {
                match state {
                    specimens::scene::AnyState::SoftBond(mut s) => {
                        let _ = s.cycle(3);
                    }
                    specimens::scene::AnyState::Linear(mut s) => {
                        let _ = s.cycle(3);
                    }
                    specimens::scene::AnyState::Other(_) => {}
                }
                Ok(true)
            }
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.starts_with("checkpoint "), "{e}");
                clear(&e, "fuzz.ckpt").map(|_| false)
            }
        }
    });
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn checkpoint_rejections_say_what_the_file_is() {
    let p = Path::new("some.ckpt");
    let load = |b: &[u8]| {
        Solver::<models::SoftBond>::from_checkpoint_bytes(b, p)
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    // Not a checkpoint at all: says so, with what it starts with (not a decoding error).
    for foreign in [
        &b""[..],
        b"x,y,z\n1,2,3",
        b"BONDLA",
        b"BONDBLK\0\x01\x0dspringnetwork",
    ] {
        let e = load(foreign);
        assert!(
            e.contains("some.ckpt: not a bondlab checkpoint (bad magic")
                && !e.contains("Hit the end"),
            "{e}"
        );
    }
    let good = &checkpoints()[0];
    // Cut right after the magic: it starts like one, and is cut short.
    let e = load(&good[..9]);
    assert!(
        e.contains("header:") && e.contains("cut short or corrupt"),
        "{e}"
    );
    // A version from the future.
    let mut v = good.clone();
    v[8] = 9;
    let e = load(&v);
    assert!(
        e.contains("format version 9") && e.contains("reads version 3"),
        "{e}"
    );
    // Bytes that decode but hold a non-finite position: named, with the ball.
    let s = Solver::<models::SoftBond>::from_checkpoint_bytes(good, p).unwrap();
    let mut bad = s.clone();
    bad.balls_mut().pos_mut()[2].y = f64::NAN;
    let e = load(&bad.to_checkpoint_bytes().unwrap());
    assert!(
        e.contains("corrupt state: ball 2: position is not finite"),
        "{e}"
    );
    let mut bad = s.clone();
    bad.balls_mut().mass_mut()[1] = 0.0;
    let e = load(&bad.to_checkpoint_bytes().unwrap());
    assert!(e.contains("ball 1: mass 0"), "{e}");
    // A block checkpoint read as a ball one and the other way round.
    let e = specimens::blocks::BlockAssembly::<models::SpringNetwork>::from_checkpoint_bytes(
        good,
        Path::new("b.ckpt"),
    )
    .map(|_| ())
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("not a bondlab block checkpoint (bad magic"),
        "{e}"
    );
}
