//! The stability map: each model on a small specimen, one knob at a time swept over decades,
//! each run (a *cell*) classified as stable, stopped by the divergence guard, or missed
//! (unstable and not caught: a defect).
//!
//! | model | specimen | test | result made dimensionless |
//! |---|---|---|---|
//! | `softbond` | resolution-5 brick, S0 bonds | `tt` (grips), ε̇ = 1 s⁻¹ | tensile peak / bond E* |
//! | `linear` | the same brick packing, unbonded, μ = 0.5 | isotropic compression, 5e-4 per axis | secant bulk modulus / E* |
//! | `springnetwork` | small Laguerre block cylinder (ν = 0 springs, elastic) | squeeze to 4e-3, physical masses | E (bulk) / E_in |
//!
//! Knobs ([`Knob`]): the timestep as a multiple of the stable estimate (a fixed Δt, so that
//! it can go past the estimate), the contact stiffness E*, the size ratio of the packing, the
//! strain rate, the local damping and the length unit. One knob changes per cell; every other
//! setting stays at the specimen's reference ([`Reference`]); the result's error is against
//! the specimen's reference cell (all settings at their reference). Strengths are scaled with
//! E* on the brick, so the stiffness knob changes the stiffness, not the brittleness.
//!
//! Classification of a run that ends without the guard stopping it ([`Outcome::Missed`] when
//! either fails): every result finite, and the energy balance closed within the bound of the
//! scheme, `|W − ΔU − ΔK − D| ≤ 2·|W|/N + bonds + friction` (docs/stability.md §4.2): an
//! unstable leapfrog mode creates energy that no term books, so an unstable run the guard let
//! through fails the balance. The length unit keeps the physics and changes only the numbers
//! (below), so its results are compared with the reference within the
//! round-off tolerance [`unit_tolerance`]. In a length unit of `ℓ` metres a quantity of
//! length dimension b has its number divided by ℓ^b: lengths / ℓ, densities × ℓ³, moduli and
//! stresses × ℓ, forces / ℓ; masses, times, rates and spring stiffnesses (N/m) unchanged.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::time::Instant;

use contact_api::Method;
use models::Linear;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::blocks::lab::{SqueezeOptions, cylinder_squeeze_with, select_group};
use crate::blocks::{BlockAssembly, BlockError, BlockParams, BlockTimestep};
use crate::bonding::{BondVariant, bond_variant};
use crate::contact::ContactTemplate;
use crate::error::{Result, SpecimenError, invalid};
use crate::geometry::packing::PackingOptions;
use crate::geometry::specimen::{CylinderSpecimenOptions, Specimen, cylinder_laguerre};
use crate::lab::{LabParams, LabSpec, LabTest, run_test};
use crate::{Balls, BrickParams, Domain, RunOptions, Solver, SolverParams, Timestep};

/// The specimens of the map (each with its model).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SpecimenKind {
    /// Resolution-5 soft-bond S0 brick, tension test `tt`.
    Brick,
    /// The brick's packing with linear contacts, isotropic compression.
    LinearPacking,
    /// Small Laguerre spring-network block cylinder, squeeze.
    BlockCylinder,
}

impl SpecimenKind {
    /// Every specimen, in the map's order.
    pub const ALL: [SpecimenKind; 3] = [
        SpecimenKind::Brick,
        SpecimenKind::LinearPacking,
        SpecimenKind::BlockCylinder,
    ];

    /// The model's registered name.
    pub fn model(self) -> &'static str {
        match self {
            SpecimenKind::Brick => "softbond",
            SpecimenKind::LinearPacking => "linear",
            SpecimenKind::BlockCylinder => "springnetwork",
        }
    }

    /// The specimen's name in the map.
    pub fn name(self) -> &'static str {
        match self {
            SpecimenKind::Brick => "brick-r5",
            SpecimenKind::LinearPacking => "packing-r5",
            SpecimenKind::BlockCylinder => "cylinder-small",
        }
    }

    /// What the result is (for the tables).
    pub fn result_name(self) -> &'static str {
        match self {
            SpecimenKind::Brick => "tt peak / E*",
            SpecimenKind::LinearPacking => "bulk modulus / E*",
            SpecimenKind::BlockCylinder => "E / E_in",
        }
    }

    /// The reference settings.
    pub fn reference(self) -> Reference {
        match self {
            SpecimenKind::Brick => Reference {
                stiffness: 50e9,
                size_ratio: 1.66,
                rate: 1.0,
                damping: 0.7,
            },
            SpecimenKind::LinearPacking => Reference {
                stiffness: 1e8,
                size_ratio: 1.66,
                rate: 1.0,
                damping: 0.7,
            },
            SpecimenKind::BlockCylinder => Reference {
                stiffness: 80e9,
                size_ratio: 1.2,
                rate: 0.1,
                damping: 0.7,
            },
        }
    }
}

/// A specimen's reference settings (the value of every knob not being swept).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// E* of the contacts (Pa): the bond deformability, the linear deformability, the blocks'
    /// E_in.
    pub stiffness: f64,
    /// d_max/d_min of the packing (-); the block cylinder's r_max/r_min of its Laguerre seeds.
    pub size_ratio: f64,
    /// Strain rate (1/s, magnitude).
    pub rate: f64,
    /// Local damping α (-).
    pub damping: f64,
}

/// The knob a cell sweeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Knob {
    /// Fixed Δt = value × the stable estimate at the start of loading (-).
    Timestep,
    /// E* (Pa).
    Stiffness,
    /// Size ratio (-).
    SizeRatio,
    /// Strain rate (1/s).
    Rate,
    /// Local damping α (-).
    Damping,
    /// Length unit (m): 1e-3 is the specimen built in mm, 1e3 in km.
    Unit,
}

impl Knob {
    /// Every knob, in the map's order.
    pub const ALL: [Knob; 6] = [
        Knob::Timestep,
        Knob::Stiffness,
        Knob::SizeRatio,
        Knob::Rate,
        Knob::Damping,
        Knob::Unit,
    ];

    /// The knob's name in the files.
    pub fn name(self) -> &'static str {
        match self {
            Knob::Timestep => "timestep_safety",
            Knob::Stiffness => "stiffness_pa",
            Knob::SizeRatio => "size_ratio",
            Knob::Rate => "strain_rate_per_s",
            Knob::Damping => "local_damping",
            Knob::Unit => "length_unit_m",
        }
    }
}

/// What a cell's run came to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// Ran to its end, results finite, energy balance within its bound.
    Stable,
    /// Stopped by the divergence guard.
    Stopped,
    /// Unstable (a non-finite result or an energy balance outside its bound) and not stopped:
    /// a defect.
    Missed,
}

impl Outcome {
    /// `stable`, `stopped` or `missed`.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Stable => "stable",
            Outcome::Stopped => "stopped",
            Outcome::Missed => "missed",
        }
    }
}

/// One cell of the map.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// The specimen (and its model).
    pub specimen: SpecimenKind,
    /// The knob swept.
    pub knob: Knob,
    /// Its value (unit of [`Knob`]).
    pub value: f64,
    /// What the run came to.
    pub outcome: Outcome,
    /// `|W − ΔU − ΔK − D| / max(|W|, |ΔU|, |ΔK|, |D|)` (-), `None` when stopped.
    pub energy_error: Option<f64>,
    /// Residual allowed by the scheme over the largest term (-), `None` when stopped.
    pub energy_allowed: Option<f64>,
    /// The dimensionless result ([`SpecimenKind::result_name`]), `None` when stopped.
    pub result: Option<f64>,
    /// `(result − reference)/|reference|` (-), `None` when stopped.
    pub result_error: Option<f64>,
    /// Tolerance on `result_error` where one is derived (the unit knob), else `None`.
    pub tolerance: Option<f64>,
    /// Cycles run (to the stop, when stopped).
    pub cycles: u64,
    /// Wall time of the run (s), specimen set-up included.
    pub wall_s: f64,
    /// The guard's message when stopped, else why the cell is what it is.
    pub note: String,
}

/// One cell as `extremes.json` has it.
#[derive(Serialize)]
struct JsonCell<'a> {
    model: &'a str,
    specimen: &'a str,
    knob: &'a str,
    value: f64,
    outcome: &'a str,
    energy_error: Option<f64>,
    result_error: Option<f64>,
    wall_s: f64,
}

#[derive(Serialize)]
struct JsonMap<'a> {
    cells: Vec<JsonCell<'a>>,
}

/// The text of `extremes.json`: `{"cells": [{"model", "specimen", "knob", "value",
/// "outcome", "energy_error", "result_error", "wall_s"}]}`, `null` where a number does not
/// apply (a stopped run has no energy balance or result) or is not finite, so the file never
/// holds NaN.
pub fn to_json(cells: &[Cell]) -> String {
    let finite = |x: Option<f64>| x.filter(|v| v.is_finite());
    let map = JsonMap {
        cells: cells
            .iter()
            .map(|c| JsonCell {
                model: c.specimen.model(),
                specimen: c.specimen.name(),
                knob: c.knob.name(),
                value: c.value,
                outcome: c.outcome.name(),
                energy_error: finite(c.energy_error),
                result_error: finite(c.result_error),
                wall_s: c.wall_s,
            })
            .collect(),
    };
    // Plain strings, finite numbers and options: serialising cannot fail.
    serde_json::to_string_pretty(&map).expect("plain data serialises") + "\n"
}

/// The cells to run: `(specimen, knob, value)`.
pub fn full_plan() -> Vec<(SpecimenKind, Knob, f64)> {
    let mut plan = Vec::new();
    for sp in SpecimenKind::ALL {
        for knob in Knob::ALL {
            for v in values(sp, knob) {
                plan.push((sp, knob, v));
            }
        }
    }
    plan
}

/// The values of `knob` on `sp`.
pub fn values(sp: SpecimenKind, knob: Knob) -> Vec<f64> {
    let decades = |lo: i32, hi: i32| (lo..=hi).map(|k| 10f64.powi(k)).collect::<Vec<_>>();
    match (sp, knob) {
        // A polydisperse Laguerre cylinder meshes slowly (seeds down to r_max/10 fill the box
        // with small cells): 2 is the widest the time budget allows.
        (SpecimenKind::BlockCylinder, Knob::SizeRatio) => vec![1.0, 1.2, 2.0],
        // Block cells stop at BLOCK_STEPS steps (Δt 2.6e-6 s at safety 0.5): fewer values,
        // and none below 0.1 s⁻¹, which the cap already loads at 0.78 s⁻¹.
        (SpecimenKind::BlockCylinder, Knob::Timestep) => vec![0.1, 0.5, 1.0, 1.5, 2.0],
        (SpecimenKind::BlockCylinder, Knob::Stiffness) => vec![1e6, 1e9, 1e12],
        (SpecimenKind::BlockCylinder, Knob::Rate) => decades(-1, 3),
        (SpecimenKind::BlockCylinder, Knob::Damping) => vec![0.0, 0.7, 0.9],
        (_, Knob::Timestep) => vec![0.1, 0.2, 0.5, 0.8, 1.0, 1.5, 2.0],
        (_, Knob::Stiffness) => decades(6, 12),
        (_, Knob::SizeRatio) => vec![1.0, 1.66, 3.0, 10.0],
        (_, Knob::Rate) => decades(-2, 3),
        (_, Knob::Damping) => vec![0.0, 0.3, 0.7, 0.9],
        (_, Knob::Unit) => vec![1e-3, 1.0, 1e3],
    }
}

/// Local damping of the unit cells (-): none. Local damping's force `−α·|F|·sign(v)` is
/// discontinuous at v = 0, and a degree of freedom that starts from rest takes its sign from
/// round-off: a ball's spin after the first cycle is the torque of normal forces through its
/// centre, zero in exact arithmetic and ±1e-14 in floating point, so whether the next
/// cycle's real torque is damped (by α·|t|) is decided by round-off, in a different way in
/// each unit. Measured on the linear packing at α = 0.7, m against mm: 1e-7 relative after 3
/// cycles, 7e-6 on the bulk modulus; at α = 0, 1e-14 after 100 cycles. That is a property of
/// the damping law starting from rest, not of the units, so the unit cells run undamped and
/// compare with the undamped cell in metres.
pub const UNIT_DAMPING: f64 = 0.0;

/// The settings of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Settings {
    /// `Some(f)`: fixed Δt = f × estimate; `None`: the specimen's automatic step.
    timestep: Option<f64>,
    stiffness: f64,
    size_ratio: f64,
    rate: f64,
    damping: f64,
    /// Length unit (m).
    unit: f64,
}

impl Settings {
    fn of(sp: SpecimenKind, knob: Knob, value: f64) -> Settings {
        let r = sp.reference();
        let mut s = Settings {
            timestep: None,
            stiffness: r.stiffness,
            size_ratio: r.size_ratio,
            rate: r.rate,
            damping: r.damping,
            unit: 1.0,
        };
        match knob {
            Knob::Timestep => s.timestep = Some(value),
            Knob::Stiffness => s.stiffness = value,
            Knob::SizeRatio => s.size_ratio = value,
            Knob::Rate => s.rate = value,
            Knob::Damping => s.damping = value,
            Knob::Unit => {
                s.unit = value;
                s.damping = UNIT_DAMPING;
            }
        }
        s
    }

    /// The reference cell's settings: every knob at the specimen's reference (the unit
    /// cells' reference is the cell built in metres, undamped as they are: [`UNIT_DAMPING`]).
    fn reference(sp: SpecimenKind, knob: Knob) -> Settings {
        let mut s = Settings::of(sp, Knob::Unit, 1.0);
        if knob != Knob::Unit {
            s.damping = sp.reference().damping;
        }
        s
    }

    fn key(&self) -> [u64; 6] {
        [
            self.timestep.map_or(0, f64::to_bits),
            self.stiffness.to_bits(),
            self.size_ratio.to_bits(),
            self.rate.to_bits(),
            self.damping.to_bits(),
            self.unit.to_bits(),
        ]
    }
}

/// What one run gave, before it is compared with the reference.
#[derive(Debug, Clone)]
struct Run {
    outcome: Outcome,
    energy_error: Option<f64>,
    energy_allowed: Option<f64>,
    result: Option<f64>,
    cycles: u64,
    /// Round-off tolerance of the run against the reference, relative (unit knob).
    roundoff: f64,
    wall_s: f64,
    note: String,
}

/// The relative round-off a quantity carries into the results of a run of `cycles` cycles
/// when its inputs are converted to another length unit (-).
///
/// Derivation: converting a length, a density or a modulus by a power of ten rounds it once,
/// relative error at most u = 2⁻⁵³. Every cycle then rounds each operation again, in both
/// units differently: a ball's update is a chain of about `k = 24 + Z` roundings (the branch
/// vector and its length, 9; the overlap and the force, 5; the sum over its Z contacts, Z;
/// damping and the leapfrog update, 10), and the overlap `r₁ + r₂ − d` loses the ratio
/// `d/δ` of the distance to the overlap (cancellation). The integration is stable and
/// damped, so a perturbation does not grow from cycle to cycle; it at most adds, giving
/// `N·k·u·(d/δ)` after N cycles (a bound: independent roundings add as √N). Discrete events
/// (a bond breaking, a contact made or starting to slip) happen at the same cycle in both
/// units unless a threshold falls within that perturbation of its value.
/// `cancellation` is d/δ (1 where forces are incremental, as for the bonded and the
/// block contacts, whose springs take the relative displacement, not a difference of
/// positions).
pub fn unit_tolerance(cycles: u64, coordination: f64, cancellation: f64) -> f64 {
    let u = f64::EPSILON / 2.0;
    (cycles.max(1) as f64) * (24.0 + coordination) * u * cancellation.max(1.0)
}

/// Ball packings at the iso state of the brick genesis, by size ratio: positions, radii,
/// density and the domain (m).
#[derive(Debug, Clone)]
struct Packing {
    pos: Vec<Vector3<f64>>,
    radius: Vec<f64>,
    density: f64,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
}

fn packing(size_ratio: f64) -> Result<Packing> {
    let p = BrickParams {
        resolution: 5.0,
        size_ratio,
        ..Default::default()
    };
    let (iso, _) = crate::brick_genesis(&p)?;
    Ok(Packing {
        pos: iso.balls().pos().to_vec(),
        radius: iso.balls().radius().to_vec(),
        density: p.density,
        lo: iso.domain().lo(),
        hi: iso.domain().hi(),
    })
}

/// The packing in the length unit `unit` (m): lengths / unit, densities × unit³.
fn scaled_balls(p: &Packing, unit: f64) -> Result<(Balls, Domain)> {
    let mut b = Balls::new();
    let rho = p.density * unit.powi(3);
    for (x, r) in p.pos.iter().zip(&p.radius) {
        b.add(x / unit, r / unit, rho)?;
    }
    Ok((b, Domain::periodic(p.lo / unit, p.hi / unit)?))
}

fn ball_params(damping: f64) -> SolverParams {
    SolverParams {
        damping,
        timestep: Timestep::Auto {
            safety: 0.8,
            interval: 1,
        },
        ..Default::default()
    }
}

/// The Δt of a fixed-timestep cell: `f` × the state's stable estimate (its automatic step
/// at safety 1).
fn set_fixed<M: contact_api::ContactModel>(s: &mut Solver<M>, f: f64) -> Result<f64> {
    let mut probe = s.clone();
    probe.set_timestep_safety(1.0)?;
    let dt = f * probe.timestep();
    s.set_fixed_timestep(dt)?;
    Ok(dt)
}

/// Runs `cells` (in order), writing nothing; `done` sees each cell as it finishes.
pub fn run_cells(
    cells: &[(SpecimenKind, Knob, f64)],
    mut done: impl FnMut(&Cell),
) -> Result<Vec<Cell>> {
    let mut packings: HashMap<u64, Packing> = HashMap::new();
    let mut cylinders: HashMap<[u64; 2], (Specimen, SqueezeOptions)> = HashMap::new();
    let mut runs: HashMap<(SpecimenKind, [u64; 6]), Run> = HashMap::new();
    let mut one = |sp: SpecimenKind, set: Settings| -> Result<Run> {
        if let Some(r) = runs.get(&(sp, set.key())) {
            return Ok(r.clone());
        }
        let t0 = Instant::now();
        let mut r = match sp {
            SpecimenKind::Brick | SpecimenKind::LinearPacking => {
                if let Entry::Vacant(e) = packings.entry(set.size_ratio.to_bits()) {
                    e.insert(packing(set.size_ratio)?);
                }
                let p = &packings[&set.size_ratio.to_bits()];
                if sp == SpecimenKind::Brick {
                    brick_run(p, &set)?
                } else {
                    linear_run(p, &set)?
                }
            }
            SpecimenKind::BlockCylinder => {
                let key = [set.size_ratio.to_bits(), set.unit.to_bits()];
                if let Entry::Vacant(e) = cylinders.entry(key) {
                    e.insert(cylinder(set.size_ratio, set.unit)?);
                }
                let (spec, so) = &cylinders[&key];
                block_run(spec, so, &set)?
            }
        };
        r.wall_s = t0.elapsed().as_secs_f64();
        runs.insert((sp, set.key()), r.clone());
        Ok(r)
    };
    let mut out = Vec::new();
    for &(sp, knob, value) in cells {
        let r = one(sp, Settings::of(sp, knob, value))?;
        let reference = one(sp, Settings::reference(sp, knob))?;
        let result_error = match (r.result, reference.result) {
            (Some(x), Some(x0)) if x0 != 0.0 => {
                Some(if x == x0 { 0.0 } else { (x - x0) / x0.abs() })
            }
            _ => None,
        };
        let tolerance = (knob == Knob::Unit).then_some(r.roundoff + reference.roundoff);
        let cell = Cell {
            specimen: sp,
            knob,
            value,
            outcome: r.outcome,
            energy_error: r.energy_error,
            energy_allowed: r.energy_allowed,
            result: r.result,
            result_error: result_error.filter(|e| e.is_finite()),
            tolerance,
            cycles: r.cycles,
            wall_s: r.wall_s,
            note: r.note.clone(),
        };
        done(&cell);
        out.push(cell);
    }
    Ok(out)
}

/// A finished run's outcome from its energy balance and result.
fn classify(
    result: f64,
    residual: f64,
    allowed: f64,
    scale: f64,
    finite: bool,
) -> (Outcome, String) {
    if !(finite && result.is_finite()) {
        (
            Outcome::Missed,
            "a result is not finite and the guard did not stop the run".into(),
        )
    } else if residual.abs() > allowed {
        (
            Outcome::Missed,
            format!(
                "energy residual {:.3e} of the largest term, above the scheme's bound {:.3e}, not stopped",
                residual.abs() / scale,
                allowed / scale
            ),
        )
    } else {
        (Outcome::Stable, String::new())
    }
}

fn stopped(cycles: u64, e: &dyn std::fmt::Display) -> Run {
    Run {
        outcome: Outcome::Stopped,
        energy_error: None,
        energy_allowed: None,
        result: None,
        cycles,
        roundoff: 0.0,
        wall_s: 0.0,
        note: e.to_string(),
    }
}

/// The brick: S0 bonds with E* = `stiffness` (σc and c scaled with it), `tt` at the rate.
fn brick_run(p: &Packing, set: &Settings) -> Result<Run> {
    let u = set.unit;
    let (balls, domain) = scaled_balls(p, u)?;
    let g = BrickParams::default();
    let genesis = crate::genesis::genesis_template(&BrickParams {
        emod: g.emod * u,
        ..g
    });
    let iso = Solver::new(balls, domain, genesis, ball_params(set.damping))?;
    let d = BondVariant::default();
    let k = set.stiffness / d.emod;
    let v = BondVariant {
        emod: set.stiffness * u,
        ten: d.ten * k * u,
        coh: d.coh * k * u,
        ..d
    };
    let (mut s, _) = bond_variant(iso, &v)?;
    s.set_damping(set.damping)?;
    if let Some(f) = set.timestep {
        set_fixed(&mut s, f)?;
    }
    let spec = LabSpec::new(LabTest::Tt, set.rate, None, "S0");
    let params = LabParams {
        energies: true,
        vtk: false,
        max_cycles: 2_000_000,
        ..Default::default()
    };
    match run_test(&s, &spec, &params, None) {
        Err(e @ SpecimenError::Diverged { cycle, .. }) => Ok(stopped(cycle, &e)),
        Err(e) => Err(e),
        Ok(o) => {
            let sm = &o.summary;
            let e = sm.energy.ok_or_else(|| invalid("energies", "off", "on"))?;
            let n = sm.cycles.max(1);
            let (allowed, scale) = (e.bound(n), e.term_scale());
            let result = sm.peak_stress_pa / v.emod;
            let finite = e.is_finite()
                && o.rows
                    .iter()
                    .all(|r| r.stress.iter().chain(&r.strain).all(|x| x.is_finite()));
            let (outcome, mut note) = classify(result, e.residual, allowed, scale, finite);
            if outcome == Outcome::Missed && sm.strain_at_peak.abs() > 0.0 {
                // Where the energy came from: the same run stopped at the peak's strain.
                let to_peak = LabParams {
                    max_strain: sm.strain_at_peak.abs(),
                    ..params
                };
                if let Ok(p) = run_test(&s, &spec, &to_peak, None)
                    && let Some(ep) = p.summary.energy
                {
                    let bound = ep.bound(p.summary.cycles);
                    let verdict = if ep.residual.abs() <= bound {
                        "within it: the energy appears after the peak"
                    } else {
                        "outside it already"
                    };
                    let _ = write!(
                        note,
                        "; the same run stopped at the peak ({} cycles): residual {:.2e} J, bound {bound:.2e} J, {verdict}",
                        p.summary.cycles, ep.residual
                    );
                }
            } else if !sm.reached {
                note = format!("stop condition not reached ({})", sm.stop_reason);
            }
            Ok(Run {
                outcome,
                energy_error: Some(e.relative_error),
                energy_allowed: Some(if scale > 0.0 { allowed / scale } else { 0.0 }),
                result: Some(result),
                cycles: sm.cycles,
                // Bonded springs are incremental: no cancellation; Z ≈ 6 at the iso state.
                roundoff: unit_tolerance(sm.cycles, 6.0, 1.0),
                wall_s: 0.0,
                note,
            })
        }
    }
}

/// Isotropic compression strain per axis of the linear packing (-).
pub const LINEAR_STRAIN: f64 = 5e-4;

/// The linear packing: the brick's iso positions with linear contacts (E*, κ* = 2.5, μ =
/// 0.5), the periodic cell compressed on all three axes at the rate to [`LINEAR_STRAIN`];
/// result the secant bulk modulus Δp/Δε_v over E*.
fn linear_run(p: &Packing, set: &Settings) -> Result<Run> {
    let u = set.unit;
    let (balls, domain) = scaled_balls(p, u)?;
    let law = ContactTemplate::new(Linear {
        fric: 0.5,
        ..Default::default()
    })
    .with_method(Method::Deformability {
        emod: set.stiffness * u,
        kratio: 2.5,
    });
    let mut s = Solver::new(balls, domain, law, ball_params(set.damping))?;
    if let Some(f) = set.timestep {
        set_fixed(&mut s, f)?;
    }
    // The overlaps' distance-to-overlap ratio, for the round-off tolerance (the linear
    // normal force is taken from the overlap, a difference of positions).
    let (mut overlap, mut count) = (0.0, 0usize);
    for c in 0..s.contacts().len() {
        let g = s.contacts().geometry(c, s.balls().radius());
        if g.gap < 0.0 {
            overlap -= g.gap;
            count += 1;
        }
    }
    let radii = s.balls().radius();
    let mean_r = radii.iter().sum::<f64>() / radii.len().max(1) as f64;
    let cancellation = if overlap > 0.0 {
        2.0 * mean_r * count as f64 / overlap
    } else {
        1.0
    };
    let coordination = 2.0 * count as f64 / s.balls().len() as f64;
    s.set_energies(true);
    let v0 = s.domain().volume();
    let p0 = s.cell_stress().trace() / 3.0;
    s.domain_mut().set_strain_rate(Vector3::repeat(-set.rate))?;
    let l0 = s.domain().lengths().x;
    let target = l0 * (1.0 - LINEAR_STRAIN);
    let opts = RunOptions {
        max_cycles: 2_000_000,
        ..Default::default()
    };
    let start = s.cycle_count();
    match s.run(&opts, |s| {
        if s.domain().lengths().x <= target {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }) {
        Err(e @ SpecimenError::Diverged { cycle, .. }) => Ok(stopped(cycle - start, &e)),
        Err(e) => Err(e),
        Ok(rep) => {
            let e = s
                .energy_balance()
                .ok_or_else(|| invalid("energies", "off", "on"))?;
            let ev = (v0 - s.domain().volume()) / v0;
            let p1 = s.cell_stress().trace() / 3.0;
            // Tension positive: compression lowers p, so the modulus is (p0 − p1)/ε_v.
            let result = (p0 - p1) / ev / (set.stiffness * u);
            let n = rep.cycles.max(1);
            let (allowed, scale) = (e.bound(n), e.term_scale());
            let (outcome, note) = classify(result, e.residual, allowed, scale, e.is_finite());
            Ok(Run {
                outcome,
                energy_error: Some(e.relative_error),
                energy_allowed: Some(if scale > 0.0 { allowed / scale } else { 0.0 }),
                result: Some(result),
                cycles: rep.cycles,
                roundoff: unit_tolerance(rep.cycles, coordination, cancellation),
                wall_s: 0.0,
                note,
            })
        }
    }
}

/// Axial strain of the block squeeze (-), the protocol's 1600 steps at 1e-5 per step per
/// platen on a height of 8.
pub const BLOCK_STRAIN: f64 = 4e-3;

/// Most steps of a block cell (its loading is faster when the rate would need more).
pub const BLOCK_STEPS: u64 = 2000;

/// The small Laguerre cylinder (the one of the block energy tests: box 7.2 × 7.2 × 9.2,
/// cylinder radius 3.2, height 8, 32 facets, seeds of mean radius 0.55) with seed radii of
/// ratio `size_ratio`, built in the length unit `unit` (m).
fn cylinder(size_ratio: f64, unit: f64) -> Result<(Specimen, SqueezeOptions)> {
    let l = 1.0 / unit;
    let mut opts = CylinderSpecimenOptions {
        min: Point3::new(-3.6 * l, -3.6 * l, -4.6 * l),
        max: Point3::new(3.6 * l, 3.6 * l, 4.6 * l),
        cylinder: crate::geometry::trim::Cylinder {
            facets: 32,
            ..crate::geometry::trim::Cylinder::along_z(Point3::origin(), 3.2 * l, 8.0 * l)
        },
        replica: None,
        ..CylinderSpecimenOptions::protocol()
    };
    // The sliver volume threshold is absolute (m³).
    opts.slivers.min_volume *= l.powi(3);
    let mut pk = PackingOptions::protocol(opts.min, opts.max, 3);
    let rmin = 2.0 * 0.55 / (1.0 + size_ratio);
    pk.r_min = rmin * l;
    pk.r_max = size_ratio * rmin * l;
    let spec = cylinder_laguerre(&opts, &pk).map_err(|e| invalid("block cylinder", e, "a mesh"))?;
    let so = SqueezeOptions {
        cylinder: opts.cylinder,
        group: None,
        ..SqueezeOptions::protocol()
    };
    Ok((spec, so))
}

/// The squeeze with physical masses (the rate knob needs real time): automatic Δt at safety
/// 0.5 unless the cell fixes it, platens at ε̇·H/2 each until the strain reaches
/// [`BLOCK_STRAIN`]; result E (bulk: middle-half stress over middle-half strain) over E_in.
fn block_run(spec: &Specimen, so: &SqueezeOptions, set: &Settings) -> Result<Run> {
    let u = set.unit;
    let m = models::SpringNetwork {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    };
    let emod = set.stiffness * u;
    let method = Method::ComputeStiffness { emod, poisson: 0.0 };
    let mut params = BlockParams {
        density: so.params.density * u.powi(3),
        damping: set.damping,
        timestep: BlockTimestep::Auto(0.5),
        ..so.params
    };
    let be = |e: BlockError| invalid("block cylinder", e, "a valid assembly");
    let (bset, list) = select_group(spec, None);
    if let Some(f) = set.timestep {
        let probe = BlockAssembly::new(
            &bset,
            &list,
            &m,
            Some(&method),
            true,
            BlockParams {
                timestep: BlockTimestep::Auto(1.0),
                ..params
            },
        )
        .map_err(be)?;
        params.timestep = BlockTimestep::Fixed(f * probe.dt);
    }
    let dt = BlockAssembly::new(&bset, &list, &m, Some(&method), true, params)
        .map_err(be)?
        .dt;
    let h = so.cylinder.height;
    let wanted = ((BLOCK_STRAIN / (set.rate * dt)).ceil() as u64).max(1);
    // At most BLOCK_STEPS steps: a longer run reaches the strain faster instead (noted).
    let steps = wanted.min(BLOCK_STEPS);
    let rate = BLOCK_STRAIN / (steps as f64 * dt);
    let opts = SqueezeOptions {
        platen_velocity: 0.5 * rate.max(set.rate) * h,
        steps,
        params,
        history_every: (steps / 100).max(1),
        ..*so
    };
    match cylinder_squeeze_with(spec, &m, &method, &opts, true) {
        Err(e @ (BlockError::Diverged { cycle, .. } | BlockError::NonFinite { cycle, .. })) => {
            Ok(stopped(cycle, &e))
        }
        Err(e) => Err(be(e)),
        Ok(r) => {
            let e = r.energy.ok_or_else(|| invalid("energies", "off", "on"))?;
            let allowed = 2.0 * e.boundary_work.abs() / steps as f64 + e.contacts;
            let scale = e
                .boundary_work
                .abs()
                .max(e.strain_change.abs())
                .max(e.kinetic_change.abs())
                .max((e.contacts + e.damping).abs());
            let result = r.e_interior / emod;
            let finite = [e.boundary_work, e.residual, r.stress, r.strain]
                .iter()
                .all(|x| x.is_finite());
            let (outcome, mut note) = classify(result, e.residual, allowed, scale, finite);
            if wanted > steps {
                let _ = write!(
                    note,
                    "loaded at {rate:.3e}/s in {steps} steps (the rate would need {wanted})"
                );
            }
            // Z: faces per block, about 2·contacts/blocks.
            let z = 2.0 * r.contacts as f64 / r.blocks.max(1) as f64;
            Ok(Run {
                outcome,
                energy_error: Some(e.relative_error),
                energy_allowed: Some(if scale > 0.0 { allowed / scale } else { 0.0 }),
                result: Some(result),
                cycles: steps,
                roundoff: unit_tolerance(steps, z, 1.0),
                wall_s: 0.0,
                note,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unit_tolerance_grows_with_the_cycles_and_the_cancellation() {
        let u = f64::EPSILON / 2.0;
        assert_eq!(unit_tolerance(1, 0.0, 1.0), 24.0 * u);
        assert_eq!(unit_tolerance(1000, 6.0, 1.0), 1000.0 * 30.0 * u);
        assert_eq!(unit_tolerance(10, 6.0, 100.0), 10.0 * 30.0 * u * 100.0);
        // No cycles still rounds the conversion once.
        assert_eq!(unit_tolerance(0, 0.0, 0.5), 24.0 * u);
    }

    #[test]
    fn the_plan_sweeps_every_knob_of_every_specimen_around_its_reference() {
        let plan = full_plan();
        for sp in SpecimenKind::ALL {
            for knob in Knob::ALL {
                let v = values(sp, knob);
                assert!(v.len() >= 3, "{sp:?} {knob:?}");
                assert!(plan.iter().filter(|c| c.0 == sp && c.1 == knob).count() == v.len());
            }
            let r = sp.reference();
            // Every sweep but the timestep's passes through the reference value.
            assert!(
                values(sp, Knob::Stiffness).contains(&r.stiffness)
                    || sp != SpecimenKind::LinearPacking
            );
            assert!(values(sp, Knob::SizeRatio).contains(&r.size_ratio));
            assert!(values(sp, Knob::Damping).contains(&r.damping));
            assert!(values(sp, Knob::Unit).contains(&1.0));
        }
        assert!(
            values(SpecimenKind::Brick, Knob::Timestep)
                .iter()
                .any(|&f| f > 1.0)
        );
    }
}
