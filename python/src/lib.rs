//! The native half of the Python package `bondlab`: thin calls into the bondlab library crates
//! (models, harness, specimens), never the command line. The Python half (`bondlab/`) turns
//! what these functions return into NumPy arrays, pandas DataFrames and result objects.
//!
//! Numbers cross as native-endian `f64` bytes (read with `numpy.frombuffer`) and dictionaries
//! as JSON text (`serde_json` with round-trip floats, read with `json.loads`), so every value
//! reaches Python bit for bit as the Rust code computed it. Long runs release the GIL.

use contact_api::{Access, ContactEnds, ContactGeometry, ContactModel, Method, PropertyValue};
use harness::HarnessError;
use harness::driver::{ContactHistory, Stepper};
use harness::protocol::file::{MethodEntry, ProtocolFile};
use harness::record::{COLUMNS, Record, event_text};
use harness::report::summary::ContactSummary;
use models::registry::{Builtins, ModelSet, ModelVisitor};
use nalgebra::Vector3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use serde_json::{Value, json};
use std::fmt::Display;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

fn value_error(e: impl Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn builtins() -> Builtins {
    Builtins::default()
}

/// A property value from Python: a number (or bool), `[x, y, z]`, or `[[m, d], ...]`.
fn property_value(name: &str, v: &Bound<'_, PyAny>) -> PyResult<PropertyValue> {
    if let Ok(x) = v.extract::<f64>() {
        return Ok(PropertyValue::Scalar(x));
    }
    if let Ok(rows) = v.extract::<Vec<[f64; 2]>>() {
        return Ok(PropertyValue::Table(rows));
    }
    if let Ok(c) = v.extract::<[f64; 3]>() {
        return Ok(PropertyValue::Vector(c));
    }
    Err(value_error(format!(
        "property `{name}` = {}: expected a number, a boolean, [x, y, z] or [[m, d], ...]",
        v.repr().map_or_else(|_| "?".into(), |r| r.to_string())
    )))
}

fn overrides(sets: &[(String, Bound<'_, PyAny>)]) -> PyResult<Vec<(String, PropertyValue)>> {
    sets.iter()
        .map(|(n, v)| Ok((n.clone(), property_value(n, v)?)))
        .collect()
}

/// A model's defaults with `overrides` applied in order, then validated; errors worded as the
/// command line words them for `--set name=value`.
fn build_model<M: ContactModel>(overrides: &[(String, PropertyValue)]) -> Result<M, HarnessError> {
    let mut model = M::default();
    for (name, value) in overrides {
        model
            .set_property(name, value)
            .map_err(|e| HarnessError::model(&format!("--set {name}={value}"), e))?;
    }
    model
        .validate()
        .map_err(|e| HarnessError::model(&format!("model `{}`", M::NAME), e))?;
    Ok(model)
}

fn value_json(v: &PropertyValue) -> Value {
    match v {
        PropertyValue::Scalar(x) => json!(x),
        PropertyValue::Vector(c) => json!(c),
        PropertyValue::Table(rows) => json!(rows),
    }
}

/// The catalogue of the built-in models as JSON: name, description, properties (name, unit,
/// default, range, access, description).
#[pyfunction]
fn catalog_json() -> String {
    let models: Vec<Value> = builtins()
        .catalog()
        .iter()
        .map(|m| {
            let props: Vec<Value> = m
                .properties
                .iter()
                .map(|p| {
                    json!({
                        "name": p.name,
                        "unit": p.unit,
                        "default": p.default,
                        "range": p.range,
                        "access": match p.access { Access::ReadWrite => "rw", Access::ReadOnly => "ro" },
                        "description": p.description,
                    })
                })
                .collect();
            json!({"name": m.name, "description": m.description, "properties": props})
        })
        .collect();
    Value::Array(models).to_string()
}

/// Checks a model name and property overrides (ValueError with the command line's message);
/// returns the read-write property values of the built model as JSON `{name: value}`.
#[pyfunction]
fn check_model(name: &str, sets: Vec<(String, Bound<'_, PyAny>)>) -> PyResult<String> {
    struct Check<'a>(&'a [(String, PropertyValue)]);
    impl ModelVisitor for Check<'_> {
        type Output = Result<String, HarnessError>;
        fn visit<M: ContactModel>(self) -> Self::Output {
            let m: M = build_model(self.0)?;
            let geometry = harness::protocol::defaults::model_defaults(M::NAME).geometry;
            let state = M::State::default();
            let mut out = serde_json::Map::new();
            for p in M::properties() {
                if p.access == Access::ReadWrite
                    && let Ok(v) = m.property(&state, &geometry, p.name)
                {
                    out.insert(p.name.to_string(), value_json(&v));
                }
            }
            Ok(Value::Object(out).to_string())
        }
    }
    let sets = overrides(&sets)?;
    builtins()
        .visit(name, Check(&sets))
        .map_err(value_error)?
        .map_err(value_error)
}

/// The named protocols: `[(name, description)]`.
#[pyfunction]
fn protocol_names() -> Vec<(&'static str, &'static str)> {
    harness::protocol_names().to_vec()
}

/// The model a named protocol runs on when none is given.
#[pyfunction]
fn default_model(protocol: &str) -> &'static str {
    harness::protocol::default_model(protocol)
}

fn extreme_json(e: &Option<harness::driver::Extreme>) -> Value {
    match e {
        None => Value::Null,
        Some(e) => json!({
            "force": e.force,
            "stress": e.stress,
            "step": e.step,
            "normal_displacement": e.normal_displacement,
        }),
    }
}

fn summary_json(h: &ContactHistory) -> Value {
    let Some(s) = ContactSummary::of(h) else {
        return json!({"label": h.label, "model": h.model, "steps": h.steps});
    };
    let dissipated: serde_json::Map<String, Value> = s
        .dissipated
        .iter()
        .map(|(n, e)| (n.to_string(), json!(e)))
        .collect();
    json!({
        "label": s.label,
        "model": s.model,
        "steps": s.steps,
        "peak_tension": extreme_json(&s.peak_tension),
        "peak_compression": extreme_json(&s.peak_compression),
        "peak_shear_force": s.peak_shear_force,
        "failure_mode": s.failure_mode,
        "opening_at_breakage": s.opening_at_breakage,
        "breakage_step": s.breakage_step,
        "dissipated": dissipated,
        "total_dissipated": s.total_dissipated(),
        "strain_energy": s.strain_energy,
        "work": s.work,
        "final_status": s.final_status.label(),
        "final_normal_force": s.final_forces.0,
        "final_shear_force": s.final_forces.1,
        "final_active": s.final_active,
    })
}

fn f64_bytes<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyBytes> {
    let mut b = Vec::with_capacity(v.len() * 8);
    for x in v {
        b.extend_from_slice(&x.to_ne_bytes());
    }
    PyBytes::new(py, &b)
}

/// The long-format table of `(label, record)` rows as a dict: every numeric column of the CSV
/// as `f64` bytes (NaN where the CSV cell is empty), `contact`, `bond_status` and `events` as
/// lists of strings.
fn table<'py>(py: Python<'py>, rows: &[(&str, &Record)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let labels: Vec<&str> = rows.iter().map(|(l, _)| *l).collect();
    d.set_item("contact", labels)?;
    let mut col = Vec::with_capacity(rows.len());
    for c in COLUMNS {
        col.clear();
        col.extend(rows.iter().map(|(_, r)| c.value(r).unwrap_or(f64::NAN)));
        d.set_item(c.name, f64_bytes(py, &col))?;
    }
    let status: Vec<&str> = rows.iter().map(|(_, r)| r.bond_status.label()).collect();
    d.set_item("bond_status", status)?;
    let events: Vec<String> = rows.iter().map(|(_, r)| event_text(r.events)).collect();
    d.set_item("events", events)?;
    Ok(d)
}

fn report_dict<'py>(py: Python<'py>, r: &harness::ProtocolReport) -> PyResult<Bound<'py, PyDict>> {
    let rows: Vec<(&str, &Record)> = r
        .histories
        .iter()
        .flat_map(|h| h.records.iter().map(move |rec| (h.label.as_str(), rec)))
        .collect();
    let d = PyDict::new(py);
    d.set_item("name", &r.name)?;
    d.set_item("model", r.model)?;
    d.set_item("table", table(py, &rows)?)?;
    let summaries: Vec<Value> = r.histories.iter().map(summary_json).collect();
    d.set_item("summaries", Value::Array(summaries).to_string())?;
    let checks: Vec<Value> = r
        .checks
        .iter()
        .map(|c| {
            json!({"name": c.name, "expected": c.expected, "measured": c.measured,
                   "deviation": c.deviation, "tolerance": c.tolerance, "passed": c.passed})
        })
        .collect();
    d.set_item("checks", Value::Array(checks).to_string())?;
    let files: Vec<String> = r.files.iter().map(|f| f.display().to_string()).collect();
    d.set_item("files", files)?;
    d.set_item("text", r.render())?;
    Ok(d)
}

/// `(name, unit)` of every long-format CSV column, in order.
#[pyfunction]
fn column_units() -> Vec<(&'static str, &'static str)> {
    harness::report::csv::column_units()
}

/// Runs the named protocol on `model` with `sets` applied after the protocol's defaults (as
/// `bondlab protocol NAME --model MODEL --set ...`), writing its files into `out` if given.
#[pyfunction]
#[pyo3(signature = (name, model, sets, out=None))]
fn run_protocol<'py>(
    py: Python<'py>,
    name: &str,
    model: &str,
    sets: Vec<(String, Bound<'py, PyAny>)>,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    struct Named<'a> {
        name: &'a str,
        sets: &'a [(String, PropertyValue)],
        out: Option<&'a Path>,
    }
    impl ModelVisitor for Named<'_> {
        type Output = Result<harness::ProtocolReport, HarnessError>;
        fn visit<M: ContactModel>(self) -> Self::Output {
            harness::run_protocol::<M>(self.name, self.sets, self.out)
        }
    }
    let sets = overrides(&sets)?;
    let report = py.detach(|| {
        builtins().visit(
            model,
            Named {
                name,
                sets: &sets,
                out: out.as_deref(),
            },
        )
    });
    let report = report.map_err(value_error)?.map_err(value_error)?;
    report_dict(py, &report)
}

/// Runs a protocol written in TOML: the file at `path`, or `text` (then `path` only names it
/// in messages and gives the output files their stem).
#[pyfunction]
#[pyo3(signature = (path, text=None, out=None))]
fn run_protocol_file<'py>(
    py: Python<'py>,
    path: PathBuf,
    text: Option<String>,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    struct FromFile<'a> {
        path: &'a Path,
        file: &'a ProtocolFile,
        out: Option<&'a Path>,
    }
    impl ModelVisitor for FromFile<'_> {
        type Output = Result<harness::ProtocolReport, HarnessError>;
        fn visit<M: ContactModel>(self) -> Self::Output {
            harness::protocol::file::run_file::<M>(self.path, self.file, self.out)
        }
    }
    let file = match &text {
        Some(t) => harness::protocol::file::parse(&path, t),
        None => harness::protocol::file::read(&path),
    }
    .map_err(value_error)?;
    let report = py.detach(|| {
        builtins()
            .visit(
                &file.model,
                FromFile {
                    path: &path,
                    file: &file,
                    out: out.as_deref(),
                },
            )
            .map_err(|e| format!("{}: key `model`: {e}", path.display()))
    });
    let report = report.map_err(value_error)?.map_err(value_error)?;
    report_dict(py, &report)
}

/// The harness driver's [`Stepper`] of any model, behind one virtual call per step.
trait AnyStepper: Send + Sync {
    fn step(&mut self, du: Vector3<f64>, dtheta: Vector3<f64>);
    fn take_record(&mut self) -> Record;
    fn model(&self) -> &'static str;
    fn dt(&self) -> f64;
    fn steps(&self) -> u64;
}

impl<M: ContactModel> AnyStepper for Stepper<M> {
    fn step(&mut self, du: Vector3<f64>, dtheta: Vector3<f64>) {
        Stepper::step(self, du, dtheta);
    }
    fn take_record(&mut self) -> Record {
        Stepper::take_record(self)
    }
    fn model(&self) -> &'static str {
        M::NAME
    }
    fn dt(&self) -> f64 {
        self.config().dt
    }
    fn steps(&self) -> u64 {
        Stepper::steps(self)
    }
}

struct Setup {
    sets: Vec<(String, PropertyValue)>,
    label: String,
    geometry: ContactGeometry,
    methods: Vec<Method>,
    config: harness::DriverConfig,
}

impl ModelVisitor for Setup {
    type Output = Result<Box<dyn AnyStepper>, HarnessError>;
    fn visit<M: ContactModel>(self) -> Self::Output {
        let model: M = build_model(&self.sets)?;
        let setup =
            harness::ContactSetup::new(self.label, model, self.geometry).with_methods(self.methods);
        // The table of records is all Python gets: no peaks to track.
        Ok(Box::new(Stepper::new(self.config, setup)?.without_peaks()))
    }
}

/// One contact of any built-in model, stepped under imposed relative motion (see the Python
/// class `bondlab.Contact`).
#[pyclass(module = "bondlab._native")]
struct NativeContact {
    live: Box<dyn AnyStepper>,
    label: String,
}

fn vec3(name: &str, v: [f64; 3]) -> PyResult<Vector3<f64>> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector3::from(v))
    } else {
        Err(value_error(format!(
            "{name}: {v:?} (allowed: finite components)"
        )))
    }
}

#[pymethods]
impl NativeContact {
    #[new]
    #[pyo3(signature = (model, sets, geometry, gap, methods_json, dt, inertial_mass, elastic_only, label))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &str,
        sets: Vec<(String, Bound<'_, PyAny>)>,
        geometry: Vec<f64>,
        gap: f64,
        methods_json: &str,
        dt: f64,
        inertial_mass: f64,
        elastic_only: bool,
        label: String,
    ) -> PyResult<Self> {
        let ends = match geometry.as_slice() {
            [r1, r2] => ContactEnds::BallBall { r1: *r1, r2: *r2 },
            [r] => ContactEnds::BallFacet { r: *r },
            [area, length, _] => ContactEnds::Faces {
                area: *area,
                length: *length,
            },
            _ => {
                return Err(value_error(
                    "geometry: expected r1, r2 or r or area, length",
                ));
            }
        };
        if !ends.is_valid() {
            return Err(value_error(format!(
                "geometry {ends:?}: needs finite, positive radii/area/length"
            )));
        }
        if !gap.is_finite() {
            return Err(value_error(format!("gap: {gap} (allowed: finite, m)")));
        }
        let config = harness::DriverConfig {
            dt,
            inertial_mass,
            elastic_only,
            ..Default::default()
        };
        let entries: Vec<MethodEntry> =
            serde_json::from_str(methods_json).map_err(|e| value_error(format!("methods: {e}")))?;
        let setup = Setup {
            sets: overrides(&sets)?,
            label: label.clone(),
            geometry: ContactGeometry { gap, ends },
            methods: entries.iter().map(MethodEntry::method).collect(),
            config,
        };
        let live = builtins()
            .visit(model, setup)
            .map_err(value_error)?
            .map_err(value_error)?;
        Ok(NativeContact { live, label })
    }

    /// Steps `steps` times with constant rates (contact frame, end 2 relative to end 1:
    /// velocity m/s, spin rad/s), recording every `record_every` steps and the last one;
    /// returns the recorded table (as `table`).
    #[pyo3(signature = (velocity, spin, steps, record_every))]
    fn drive<'py>(
        &mut self,
        py: Python<'py>,
        velocity: [f64; 3],
        spin: [f64; 3],
        steps: u64,
        record_every: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        if record_every == 0 {
            return Err(value_error("record_every: 0 (allowed: an integer >= 1)"));
        }
        let v = vec3("velocity", velocity)?;
        let w = vec3("spin", spin)?;
        let live = &mut self.live;
        let records = py.detach(|| {
            let mut out = Vec::new();
            let d = live.dt();
            let (du, dth) = (v * d, w * d);
            for k in 1..=steps {
                live.step(du, dth);
                if k == steps || k.is_multiple_of(record_every) {
                    out.push(live.take_record());
                }
            }
            out
        });
        let rows: Vec<(&str, &Record)> = records.iter().map(|r| (self.label.as_str(), r)).collect();
        table(py, &rows)
    }

    /// One step with the increments `du` (m) and `dtheta` (rad); returns nothing (read
    /// `record()` for the state after it).
    fn step(&mut self, du: [f64; 3], dtheta: [f64; 3]) -> PyResult<()> {
        let du = vec3("du", du)?;
        let dth = vec3("dtheta", dtheta)?;
        self.live.step(du, dth);
        Ok(())
    }

    /// The current record as a one-row table (events since the last record taken).
    fn record<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.live.take_record();
        table(py, &[(self.label.as_str(), &r)])
    }

    /// Model name.
    #[getter]
    fn model(&self) -> &'static str {
        self.live.model()
    }

    /// Steps taken.
    #[getter]
    fn steps(&self) -> u64 {
        self.live.steps()
    }
}

/// What a scene run tells Python while it goes.
enum Event {
    Phase(String, Option<u64>),
    Goal(Option<f64>),
    Progress(u64, f64, [f64; 3]),
    PhaseDone,
    State(String),
    Lab(String),
    Running(Vec<String>),
    Sweep(String),
}

struct Relay {
    tx: mpsc::Sender<Event>,
    stop: Arc<AtomicBool>,
}

impl Relay {
    fn send(&self, e: Event) {
        // The receiver outlives the run; a send error only means Python stopped listening.
        let _ = self.tx.send(e);
    }
}

fn state_json(r: &specimens::scene::StateReport) -> String {
    json!({
        "name": r.name,
        "path": r.path.display().to_string(),
        "model": r.model,
        "balls": r.balls,
        "porosity": r.porosity,
        "coordination": r.coordination,
        "stress": r.stress,
        "ratio": r.ratio,
        "bonds": r.bonds,
        "cycles": r.cycles,
        "total_cycles": r.total_cycles,
        "wall": r.wall,
        "resumed": r.resumed,
        "stress_ok": r.stress_ok,
    })
    .to_string()
}

impl specimens::scene::Observer for Relay {
    fn phase(&mut self, label: &str, total: Option<u64>) {
        self.send(Event::Phase(label.to_string(), total));
    }
    fn goal(&mut self, goal: &specimens::scene::Goal) {
        self.send(Event::Goal(goal.ratio));
    }
    fn progress(&mut self, cycles: u64, ratio: f64, stress: [f64; 3]) {
        self.send(Event::Progress(cycles, ratio, stress));
    }
    fn phase_done(&mut self) {
        self.send(Event::PhaseDone);
    }
    fn state(&mut self, r: &specimens::scene::StateReport) {
        self.send(Event::State(state_json(r)));
    }
    fn lab(&mut self, s: &specimens::lab::LabSummary) {
        self.send(Event::Lab(serde_json::to_string(s).unwrap_or_default()));
    }
    fn lab_running(&mut self, running: &[(&specimens::lab::LabJob, specimens::lab::LiveStatus)]) {
        let lines = running
            .iter()
            .map(|(j, s)| specimens::lab::heartbeat_line(j, s))
            .collect();
        self.send(Event::Running(lines));
    }
    fn sweep_sample(&mut self, x: &specimens::scene::sweep::SweepSample) {
        self.send(Event::Sweep(format!(
            "sweep resolution {} seed {}: {} balls, E {:.4e} Pa",
            x.resolution, x.seed, x.balls, x.youngs_modulus_pa
        )));
    }
    fn stop_requested(&mut self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

fn event_to_py<'py>(py: Python<'py>, e: Event) -> PyResult<(&'static str, Bound<'py, PyAny>)> {
    Ok(match e {
        Event::Phase(label, total) => ("phase", (label, total).into_pyobject(py)?.into_any()),
        Event::Goal(ratio) => ("goal", ratio.into_pyobject(py)?.into_any()),
        Event::Progress(c, r, s) => ("progress", (c, r, s).into_pyobject(py)?.into_any()),
        Event::PhaseDone => ("phase_done", py.None().into_bound(py)),
        Event::State(j) => ("state", j.into_pyobject(py)?.into_any()),
        Event::Lab(j) => ("lab", j.into_pyobject(py)?.into_any()),
        Event::Running(l) => ("running", l.into_pyobject(py)?.into_any()),
        Event::Sweep(l) => ("sweep", l.into_pyobject(py)?.into_any()),
    })
}

/// Runs a scene (the file at `path`, or `text` with `path` naming it) into `out` on
/// `threads` worker threads, the GIL released. `progress(kind, data)` is called on this
/// thread as the run goes. Ctrl-C (or an exception from `progress`) asks the runner to stop
/// at its next step boundary; the run then returns what it did with `stopped = True` and the
/// exception as `error`. Returns a dict: `result` (JSON of the run) and `error`.
#[pyfunction]
#[pyo3(signature = (path, text, out, threads, resume, progress, progress_every))]
#[allow(clippy::too_many_arguments)]
fn run_scene<'py>(
    py: Python<'py>,
    path: PathBuf,
    text: Option<String>,
    out: Option<PathBuf>,
    threads: Option<usize>,
    resume: bool,
    progress: Option<Bound<'py, PyAny>>,
    progress_every: u64,
) -> PyResult<Bound<'py, PyDict>> {
    use specimens::scene;
    let source = match &text {
        Some(t) => t.clone(),
        None => std::fs::read_to_string(&path)
            .map_err(|e| value_error(format!("{}: {e}", path.display())))?,
    };
    let threads = match threads {
        Some(0) => return Err(value_error("threads: 0 (allowed: >= 1)")),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if specimens::blocks::scene::is_block_scene(&source) {
        return run_block_scene(py, &path, &source, out, threads, progress);
    }
    let scene = scene::parse(&path, &source).map_err(value_error)?;
    let out = out.unwrap_or_else(|| Path::new("out").join(&scene.name));
    let mut opts = scene::RunOptions::new(&out);
    opts.resume = resume;
    opts.progress_every = progress_every.max(1);
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    // Behind a mutex so that the GIL-free wait may borrow it (a receiver is not Sync).
    let rx = std::sync::Mutex::new(rx);
    let mut pending_err: Option<PyErr> = None;
    let result = std::thread::scope(|sc| {
        let relay = Relay {
            tx,
            stop: stop.clone(),
        };
        let worker = sc.spawn(|| {
            let mut relay = relay;
            specimens::bench::in_pool(threads, || {
                scene::run_scene_with(&scene, &opts, &mut relay, &builtins())
            })
        });
        loop {
            let got = py.detach(|| match rx.lock() {
                Ok(rx) => rx.recv_timeout(Duration::from_millis(100)),
                Err(_) => Err(mpsc::RecvTimeoutError::Disconnected),
            });
            match got {
                Ok(e) => {
                    if let Some(cb) = &progress
                        && pending_err.is_none()
                    {
                        let r = event_to_py(py, e).and_then(|(k, d)| cb.call1((k, d)));
                        if let Err(err) = r {
                            stop.store(true, Ordering::Relaxed);
                            pending_err = Some(err);
                        }
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
            if let Err(err) = py.check_signals() {
                stop.store(true, Ordering::Relaxed);
                pending_err.get_or_insert(err);
            }
        }
        worker.join()
    });
    let run = match result {
        Ok(r) => r.map_err(value_error)?,
        Err(_) => {
            return Err(pyo3::exceptions::PyRuntimeError::new_err(
                "the scene runner panicked",
            ));
        }
    };
    let d = PyDict::new(py);
    let states: Vec<String> = run.states.iter().map(state_json).collect();
    let lab_checks: Vec<Value> = run
        .lab_checks
        .iter()
        .map(|c| json!({"name": c.name, "detail": c.detail, "passed": c.passed}))
        .collect();
    let sweeps: Vec<Value> = run
        .sweeps
        .iter()
        .map(|(s, rows)| json!({"name": s.name, "rows": rows}))
        .collect();
    let safety: Vec<Value> = run
        .safety_sweeps
        .iter()
        .map(|(s, rows)| json!({"name": s.name, "rows": rows}))
        .collect();
    let body = json!({
        "kind": "balls",
        "name": scene.name,
        "out": out.display().to_string(),
        "states": states.iter().map(|s| serde_json::from_str::<Value>(s).unwrap_or(Value::Null)).collect::<Vec<_>>(),
        "lab": run.lab,
        "lab_report": run.lab_report,
        "lab_checks": lab_checks,
        "sweeps": sweeps,
        "safety_sweeps": safety,
        "history_rows": run.history_rows,
        "vtk_files": run.vtk_files,
        "wall": run.wall,
        "threads": threads,
        "stopped": run.stopped,
    });
    d.set_item("result", body.to_string())?;
    d.set_item("error", pending_err.map(|e| e.into_value(py)))?;
    Ok(d)
}

/// A block scene (`kind = "blocks"`), as `bondlab run` runs one: its rows (one per copy and
/// model) and wall time as JSON in `result`. Ctrl-C (or an exception from `progress`) asks
/// the runner to stop at its next history interval or equilibrium check; the copies finished
/// are returned with `stopped = True` and the exception as `error`.
fn run_block_scene<'py>(
    py: Python<'py>,
    path: &Path,
    source: &str,
    out: Option<PathBuf>,
    threads: usize,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    use specimens::blocks::{scene as bscene, scene_run};
    let scene = bscene::parse(path, source).map_err(value_error)?;
    let out = out.unwrap_or_else(|| Path::new("out").join(&scene.name));
    let mut pending_err: Option<PyErr> = None;
    if let Some(cb) = &progress {
        let label = format!(
            "block scene {}: {} model(s)",
            scene.name,
            scene.models.len()
        );
        cb.call1(("phase", (label, None::<u64>)))?;
    }
    let t0 = std::time::Instant::now();
    let stop = AtomicBool::new(false);
    let result = std::thread::scope(|sc| {
        let worker = sc.spawn(|| {
            // The pool's own error wraps the runner's (another error type).
            specimens::bench::in_pool(threads, || {
                Ok(scene_run::run_block_scene_until(&scene, &out, &stop))
            })
        });
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(50)));
            if let Err(err) = py.check_signals() {
                stop.store(true, Ordering::Relaxed);
                pending_err.get_or_insert(err);
            }
        }
        worker.join()
    });
    let run = match result {
        Ok(r) => r.map_err(value_error)?.map_err(value_error)?,
        Err(_) => {
            return Err(pyo3::exceptions::PyRuntimeError::new_err(
                "the block scene runner panicked",
            ));
        }
    };
    if let Some(cb) = &progress
        && pending_err.is_none()
        && let Err(e) = cb.call1(("phase_done", py.None()))
    {
        pending_err = Some(e);
    }
    let body = json!({
        "kind": "blocks",
        "name": scene.name,
        "out": out.display().to_string(),
        "rows": run.rows,
        "table": scene_run::rows_table(&run.rows),
        "wall": t0.elapsed().as_secs_f64(),
        "threads": threads,
        "stopped": run.stopped,
    });
    let d = PyDict::new(py);
    d.set_item("result", body.to_string())?;
    d.set_item("error", pending_err.map(|e| e.into_value(py)))?;
    Ok(d)
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(catalog_json, m)?)?;
    m.add_function(wrap_pyfunction!(check_model, m)?)?;
    m.add_function(wrap_pyfunction!(protocol_names, m)?)?;
    m.add_function(wrap_pyfunction!(default_model, m)?)?;
    m.add_function(wrap_pyfunction!(column_units, m)?)?;
    m.add_function(wrap_pyfunction!(run_protocol, m)?)?;
    m.add_function(wrap_pyfunction!(run_protocol_file, m)?)?;
    m.add_function(wrap_pyfunction!(run_scene, m)?)?;
    m.add_class::<NativeContact>()?;
    Ok(())
}
