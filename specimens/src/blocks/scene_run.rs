//! Running a [`BlockScene`]: build the specimen, run the test on every copy, report rows.
//!
//! ## Sizes
//! * `protocol`: docs/protocols.md §3 cylinders ([`CylinderSpecimenOptions::protocol`], tet edge 3)
//!   and the §4 plate ([`HoleOptions::protocol`], edge 10/3).
//! * `quick`: a cylinder of radius 3.2 and height 8 (32 facets) centred at the origin in the
//!   box ±3.6 × ±3.6 × ±4.6, replica +10 in x (tet edge 1.5 on a Kuhn lattice, 1.2 on a BCC
//!   one; Voronoi balls as in the protocol,
//!   a few hundred blocks per copy), and [`HoleOptions::quick`].
//!
//! ## Measures of a squeeze row
//! Each row carries two sets of measures ([`Measured`]):
//! * **the deck's** (docs/protocols.md §3): E from the platen force over the cap faces and the
//!   platen strain `2·Δz_platen/H`; ν from the outer blocks in `−1 < z − z_0 < 1`, each block's
//!   `u_r` over the radius of its seed (`nu_measured` of [`SqueezeResult`]), with the literal
//!   `u_r/R` beside it;
//! * **the bulk** (middle-half) ones, `e_interior` and `nu_lateral`: the least-squares slopes
//!   of `Δz` against `z` (and of `Δx`, `Δy` against `x`, `y`) over the free blocks with
//!   `|z − z_0| < H/4`, stress from the platen force over the section at mid-height.
//!
//! With `platens = "at-cap"` ([`Platens::AtCap`]) the row is judged on the deck's measures:
//! the cap pieces are kept and their springs span from the cap plane, so the deck's strain
//! divides by the length that deforms (docs/fidelity.md §2.2). With the platens as built it
//! is judged on the bulk ones, since there the deck's are biased by the specimen's ends:
//! * the platen pieces are rigid and held, and the load enters through the deepest of them, so
//!   the specimen deforms as if about one length unit shorter at each end (E high by 7 % on
//!   the edge-3 Delaunay mesh, 3.5 % on BCC);
//! * the sliver rule deletes thin pieces at the caps, so the cap faces miss part of the
//!   section that carries the load (2.5 % on Delaunay, 26 % on an unjittered BCC mesh, 11 %
//!   jittered).
//!
//! Pass rule: spring-network rows pass when both judged ratios are within 5 % of the inputs
//! (deck) or 3 % (bulk), 10 % for `quick` specimens, which are surface dominated; soft-bond
//! rows are reported, not judged (soft-bond needs calibration, docs/protocols.md §3). Hole rows
//! pass when the crown opening `u_top` is within 15 % of plane-strain Kirsch and the ν = 0 copy
//! opens more than every ν > 0 copy.

use std::path::Path;

use crate::geometry::tetmesh::TetLattice;
use std::time::Instant;

use contact_api::Method;
use nalgebra::{Matrix3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::error::{BlockError, BlockResult};
use super::hole::{HoleOptions, hole_test_until};
use super::lab::{PlatenSprings, SqueezeOptions, SqueezeResult, cylinder_squeeze_until};
use super::scene::{BlockScene, GeometryKind, ModelSpec, Platens, SpecimenSize, TestSpec};
use crate::geometry::packing::PackingOptions;
use crate::geometry::specimen::{
    CylinderSpecimenOptions, Specimen, cylinder_laguerre, cylinder_tet,
};
use crate::geometry::trim::Cylinder;
use crate::geometry::vtu::PolyhedraVtu;
use std::sync::atomic::{AtomicBool, Ordering};

/// An input and its measures: the middle-half (bulk) one and the deck's (docs/protocols.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    /// The model input.
    pub input: f64,
    /// Middle-half measure.
    pub bulk: f64,
    /// The deck's measure: E from the platen force over the cap faces and the platen strain
    /// `2·Δz/H`; ν from the outer blocks' `u_r/r` with `r` each block's seed radius.
    pub protocol: f64,
    /// The deck's ν rule read literally, `u_r/R` with `R` the cylinder radius (biased low by
    /// the outer blocks' mean radius over `R`); for E the same as [`Self::protocol`].
    #[serde(default)]
    pub literal: f64,
}

/// Which measure a squeeze row is judged on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Judged {
    /// The middle-half measures ([`Measured::bulk`]).
    #[default]
    Bulk,
    /// The deck's measures ([`Measured::protocol`]), with platens acting at the caps.
    Deck,
}

/// Hole measures of one copy (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HoleMeasured {
    /// Crown opening.
    pub u_top: f64,
    /// Plane-strain Kirsch crown opening at the same blocks.
    pub u_top_kirsch: f64,
    /// Side closure.
    pub u_side: f64,
    /// Plane-strain Kirsch side closure.
    pub u_side_kirsch: f64,
}

/// One result row of a block scene (one copy, one model).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockRow {
    /// Scene geometry label.
    pub geometry: String,
    /// Model name, with its key input.
    pub model: String,
    /// Group (copy).
    pub group: u32,
    /// Blocks of the copy.
    pub blocks: usize,
    /// Contacts of the copy.
    pub contacts: usize,
    /// Young's modulus (Pa), squeeze rows.
    pub e: Option<Measured>,
    /// Poisson's ratio, squeeze rows.
    pub nu: Option<Measured>,
    /// Hole rows.
    pub hole: Option<HoleMeasured>,
    /// Tolerance of the pass rule (relative).
    pub tolerance: f64,
    /// The measure the pass rule reads (squeeze rows).
    #[serde(default)]
    pub judged: Judged,
    /// `Some(pass)` when judged, `None` when only reported.
    pub pass: Option<bool>,
    /// Wall time of the test (s), geometry excluded (for hole rows: the whole two-copy run).
    pub wall_seconds: f64,
    /// Contact-steps per second: of the loading for squeeze rows; for hole rows, both solves
    /// of the whole two-copy assembly (contacts before excavation × steps / wall time, so a
    /// slight overestimate after the hole blocks are gone). 0 when not measured.
    pub contact_steps_per_second: f64,
}

/// The rows as a Markdown table (ratios measured/input; the judged measure first, the other in
/// parentheses, and for ν the literal `u_r/R` in brackets).
pub fn rows_table(rows: &[BlockRow]) -> String {
    let mut s = String::from(
        "| geometry | model | blocks | contacts | judged on | E/E_in judged (other) | ν/ν_in judged (other) [u_r/R] | hole u_top / Kirsch (u_side / Kirsch) | wall s | contact-steps/s | result |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let m = |m: &Option<Measured>, literal: bool| match m {
            Some(m) if m.input != 0.0 => {
                let (a, b) = match r.judged {
                    Judged::Bulk => (m.bulk, m.protocol),
                    Judged::Deck => (m.protocol, m.bulk),
                };
                let mut t = format!("{:.4} ({:.4})", a / m.input, b / m.input);
                if literal {
                    t.push_str(&format!(" [{:.4}]", m.literal / m.input));
                }
                t
            }
            _ => "-".into(),
        };
        let h = match &r.hole {
            Some(h) => format!(
                "{:.3e} m / {:.3} ({:.3})",
                h.u_top,
                h.u_top / h.u_top_kirsch,
                h.u_side / h.u_side_kirsch
            ),
            None => "-".into(),
        };
        let res = match r.pass {
            Some(true) => format!("pass (±{:.0} %)", 100.0 * r.tolerance),
            Some(false) => format!("FAIL (±{:.0} %)", 100.0 * r.tolerance),
            None => "reported".into(),
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {} | {} |\n",
            r.geometry,
            r.model,
            r.blocks,
            r.contacts,
            match (&r.e, r.judged) {
                (None, _) => "-",
                (Some(_), Judged::Bulk) => "bulk",
                (Some(_), Judged::Deck) => "deck",
            },
            m(&r.e, false),
            m(&r.nu, true),
            h,
            r.wall_seconds,
            if r.contact_steps_per_second > 0.0 {
                format!("{:.2e}", r.contact_steps_per_second)
            } else {
                "-".into()
            },
            res
        ));
    }
    s
}

fn quick_cylinder() -> CylinderSpecimenOptions {
    CylinderSpecimenOptions {
        min: Point3::new(-3.6, -3.6, -4.6),
        max: Point3::new(3.6, 3.6, 4.6),
        cylinder: Cylinder {
            facets: 32,
            ..Cylinder::along_z(Point3::origin(), 3.2, 8.0)
        },
        replica: Some((Vector3::new(10.0, 0.0, 0.0), 1)),
        ..CylinderSpecimenOptions::protocol()
    }
}

fn squeeze_row(
    scene: &BlockScene,
    group: u32,
    model: &ModelSpec,
    r: &SqueezeResult,
    quick: bool,
    judged: Judged,
) -> BlockRow {
    let (label, nu_in) = match model {
        ModelSpec::SpringNetwork { poisson, .. } => {
            (format!("springnetwork ν={poisson}"), *poisson)
        }
        ModelSpec::SoftBond { kratio, .. } => (format!("softbond κ*={kratio}"), 0.25),
    };
    let e_in = match model {
        ModelSpec::SpringNetwork { emod, .. } | ModelSpec::SoftBond { emod, .. } => *emod,
    };
    let e = Measured {
        input: e_in,
        bulk: r.e_interior,
        protocol: r.e_measured,
        literal: r.e_measured,
    };
    let nu = Measured {
        input: nu_in,
        bulk: r.nu_lateral,
        protocol: r.nu_measured,
        literal: r.nu_protocol,
    };
    let tolerance = match (quick, judged) {
        (true, _) => 0.10,
        (false, Judged::Bulk) => 0.03,
        (false, Judged::Deck) => 0.05,
    };
    let within = |m: &Measured| {
        let v = match judged {
            Judged::Bulk => m.bulk,
            Judged::Deck => m.protocol,
        };
        m.input > 0.0 && (v / m.input - 1.0).abs() <= tolerance
    };
    let pass = match model {
        ModelSpec::SpringNetwork { poisson, .. } => {
            Some(within(&e) && (*poisson == 0.0 || within(&nu)))
        }
        ModelSpec::SoftBond { .. } => None,
    };
    BlockRow {
        geometry: scene.specimen.geometry.label().to_string(),
        model: label,
        group,
        blocks: r.blocks,
        contacts: r.contacts,
        e: Some(e),
        nu: Some(nu),
        hole: None,
        tolerance,
        judged,
        pass,
        wall_seconds: r.wall_seconds,
        contact_steps_per_second: r.contact_steps_per_second,
    }
}

/// The copies' rows, and whether a stop cut the run short (then the rows are those of the
/// copies that finished, each with its history CSV written).
fn run_squeeze(
    scene: &BlockScene,
    out: &Path,
    stop: &AtomicBool,
) -> BlockResult<(Vec<BlockRow>, bool)> {
    let TestSpec::Squeeze {
        steps,
        platen_velocity,
        tension,
        smooth_platens,
        platens,
        history_every,
    } = scene.test
    else {
        unreachable!("run_squeeze is called for squeeze scenes");
    };
    let sp = &scene.specimen;
    let quick = sp.size == SpecimenSize::Quick;
    let mut opts = if quick {
        quick_cylinder()
    } else {
        CylinderSpecimenOptions::protocol()
    };
    if !scene.models.iter().any(|(g, _)| *g == 1) {
        opts.replica = None;
    }
    let at_cap = platens == Platens::AtCap;
    opts.slivers.keep_cap_pieces = at_cap;
    let spec: Specimen = match sp.geometry {
        GeometryKind::CylinderTet => {
            // Quick BCC: edge 1.2 gives a near-cubic spacing (1.2 × 1.2 × 1.15) in the quick
            // box; 1.5 gives 1.44 × 1.44 × 1.31, which breaks the lattice's mirror symmetry and
            // with ~2 cubes per radius lands at E 0.92, ν 0.87 (1.2: 0.98, 0.97).
            let edge = sp.edge.unwrap_or(match (quick, sp.lattice) {
                (true, TetLattice::Bcc) => 1.2,
                (true, TetLattice::Kuhn) => 1.5,
                (true, TetLattice::Delaunay) => 1.2,
                (false, _) => 3.0,
            });
            cylinder_tet(&opts, edge, sp.jitter, sp.lattice, sp.seed)?
        }
        GeometryKind::CylinderVoronoi => cylinder_laguerre(
            &opts,
            &PackingOptions::protocol(opts.min, opts.max, sp.seed),
        )?,
        GeometryKind::PlateHole => unreachable!("the parser pairs plate-hole with the hole test"),
    };
    PolyhedraVtu::from_blocks(&spec.blocks)?.write(&out.join("specimen.vtu"))?;
    let mut rows = Vec::new();
    for (group, model) in &scene.models {
        if stop.load(Ordering::Relaxed) {
            return Ok((rows, true));
        }
        let so = SqueezeOptions {
            cylinder: opts.cylinder,
            group: Some(*group),
            platen_velocity,
            tension,
            smooth_platens,
            platen_springs: if at_cap {
                PlatenSprings::FromCap
            } else {
                PlatenSprings::AsBuilt
            },
            steps,
            history_every,
            ..SqueezeOptions::protocol()
        };
        let r = match *model {
            ModelSpec::SpringNetwork { emod, poisson } => cylinder_squeeze_until(
                &spec,
                &models::SpringNetwork {
                    ten: 1e100,
                    coh: 1e100,
                    ..Default::default()
                },
                &Method::ComputeStiffness { emod, poisson },
                &so,
                scene.energies,
                stop,
            ),
            ModelSpec::SoftBond { emod, kratio } => cylinder_squeeze_until(
                &spec,
                &models::SoftBond {
                    ten: 1e100,
                    coh: 1e100,
                    ..Default::default()
                },
                &Method::Deformability { emod, kratio },
                &so,
                scene.energies,
                stop,
            ),
        };
        let r = match r {
            Err(BlockError::Stopped) => return Ok((rows, true)),
            r => r?,
        };
        r.write_history_csv(&out.join(format!("squeeze-g{group}-{}.csv", model.name())))?;
        if let Some(e) = &r.energy {
            let json = serde_json::to_string_pretty(e)
                .map_err(|e| super::error::invalid("energy balance", e, "serialisable"))?;
            let path = out.join(format!("energy-g{group}-{}.json", model.name()));
            crate::checkpoint::atomic_write(&path, json.as_bytes())?;
        }
        let judged = if at_cap { Judged::Deck } else { Judged::Bulk };
        rows.push(squeeze_row(scene, *group, model, &r, quick, judged));
    }
    Ok((rows, false))
}

/// The copies' rows, or none and `true` when a stop cut the run short (nothing written).
fn run_hole(
    scene: &BlockScene,
    out: &Path,
    stop: &AtomicBool,
) -> BlockResult<(Vec<BlockRow>, bool)> {
    let TestSpec::Hole {
        stress,
        ratio_limit,
        settle_tol,
        max_steps,
        check_every,
    } = scene.test
    else {
        unreachable!("run_hole is called for hole scenes");
    };
    let sp = &scene.specimen;
    let mut opts = if sp.size == SpecimenSize::Quick {
        HoleOptions::quick()
    } else {
        HoleOptions::protocol()
    };
    if let Some(e) = sp.edge {
        opts.plate.edge = e;
    }
    opts.plate.jitter = sp.jitter;
    opts.plate.lattice = sp.lattice;
    opts.plate.seed = sp.seed;
    opts.stress = Matrix3::from_diagonal(&Vector3::from(stress));
    opts.ratio_limit = ratio_limit;
    opts.settle_tol = settle_tol;
    opts.max_steps = max_steps;
    opts.check_every = check_every;
    for (g, m) in &scene.models {
        if let ModelSpec::SpringNetwork { emod, poisson } = *m {
            opts.emod = emod;
            opts.poisson[*g as usize] = poisson;
        }
    }
    if !scene.models.iter().any(|(g, _)| *g == 1) {
        opts.plate.replica = None;
    }
    let r = match hole_test_until(&opts, Some(out), stop) {
        Err(BlockError::Stopped) => return Ok((Vec::new(), true)),
        r => r?,
    };
    let max_nu_top = r
        .copies
        .iter()
        .filter(|c| c.poisson > 0.0)
        .map(|c| c.u_top)
        .fold(f64::NEG_INFINITY, f64::max);
    let contact_steps = r.contacts as f64 * (r.steps_initial + r.steps_excavated) as f64;
    let rate = if r.wall_seconds > 0.0 {
        contact_steps / r.wall_seconds
    } else {
        0.0
    };
    let rows = r
        .copies
        .iter()
        .map(|c| {
            let kirsch_ok = (c.u_top / c.u_top_kirsch - 1.0).abs() <= 0.15;
            let trend_ok = c.poisson > 0.0 || c.u_top > max_nu_top;
            BlockRow {
                geometry: scene.specimen.geometry.label().to_string(),
                model: format!("springnetwork ν={}", c.poisson),
                group: c.group,
                blocks: c.blocks,
                contacts: c.contacts,
                e: None,
                nu: None,
                hole: Some(HoleMeasured {
                    u_top: c.u_top,
                    u_top_kirsch: c.u_top_kirsch,
                    u_side: c.u_side,
                    u_side_kirsch: c.u_side_kirsch,
                }),
                tolerance: 0.15,
                judged: Judged::Bulk,
                pass: Some(kirsch_ok && trend_ok && r.converged),
                wall_seconds: r.wall_seconds,
                contact_steps_per_second: rate,
            }
        })
        .collect();
    Ok((rows, false))
}

/// What a block scene run did.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockSceneRun {
    /// One row per copy that finished.
    pub rows: Vec<BlockRow>,
    /// Whether a stop cut the run short: then the copy running at the stop wrote nothing and
    /// `summary.md` is not written (a rerun runs the whole scene again).
    pub stopped: bool,
}

/// Runs `scene`, writing its files under `out` (created): `specimen.vtu` and one history CSV
/// per copy for a squeeze; the hole's profile CSV, plots, VTU and summary for a hole; and
/// `summary.md` (the rows table) for both. Returns one row per copy.
pub fn run_block_scene(scene: &BlockScene, out: &Path) -> BlockResult<Vec<BlockRow>> {
    Ok(run_block_scene_until(scene, out, &AtomicBool::new(false))?.rows)
}

/// [`run_block_scene`] that stops once `stop` is set: between copies, and inside a copy's
/// loading or solve at its next history interval or equilibrium check (every 10 steps in the
/// decks). Python's Ctrl-C sets it.
pub fn run_block_scene_until(
    scene: &BlockScene,
    out: &Path,
    stop: &AtomicBool,
) -> BlockResult<BlockSceneRun> {
    std::fs::create_dir_all(out).map_err(|e| BlockError::InvalidInput {
        what: "output directory".into(),
        value: out.display().to_string(),
        allowed: format!("a creatable directory ({e})"),
    })?;
    let t = Instant::now();
    let (rows, stopped) = match scene.test {
        TestSpec::Squeeze { .. } => run_squeeze(scene, out, stop)?,
        TestSpec::Hole { .. } => run_hole(scene, out, stop)?,
    };
    if !stopped {
        let text = format!(
            "# {} ({:.1} s)\n\n{}",
            scene.name,
            t.elapsed().as_secs_f64(),
            rows_table(&rows)
        );
        crate::checkpoint::atomic_write(&out.join("summary.md"), text.as_bytes())?;
    }
    Ok(BlockSceneRun { rows, stopped })
}
