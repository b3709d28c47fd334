//! Block scenes in TOML: a rigid-block specimen, the contact models of its copies and the test
//! run on it (docs/protocols.md §3 cylinder squeeze, §4 hole).
//!
//! ```toml
//! kind = "blocks"               # required: marks a block scene (ball scenes have no `kind`)
//! name = "cylinder-tet"         # optional, default the file stem
//! energies = false              # optional, squeeze only: book the energy balance of the
//!                               #   loading and write it to energy-g<group>-<model>.json
//!
//! [specimen]
//! geometry = "cylinder-tet"     # "cylinder-tet", "cylinder-voronoi" (Laguerre) or "plate-hole"
//! size = "protocol"             # "protocol" (docs/protocols.md §3, §4) or "quick" (small, for tests)
//! edge = 3.0                    # optional: tetrahedral edge (m), cylinder-tet and plate-hole
//! jitter = 0.2                  # optional: tet node jitter, [0, 0.25)
//! lattice = "bcc"               # optional: tet lattice, "kuhn" (default), "bcc" or, for
//!                               #   cylinder-tet only, "delaunay" (unstructured, mean edge about
//!                               #   `edge`, jitter unused: crate::geometry::delaunay)
//! seed = 1                      # optional: RNG seed of the mesh or the ball packing
//!
//! [[models]]                    # one per copy: group 0 the original, group 1 the replica
//! group = 0
//! kind = "springnetwork"        # compute-stiffness E, ν; strengths 1e100
//! emod = 80e9                   # Pa
//! poisson = 0.25                # [0, 0.5)
//!
//! [[models]]
//! group = 1
//! kind = "softbond"             # deformability E*, κ*; strengths 1e100
//! emod = 80e9                   # Pa
//! kratio = 2.0                  # > 0
//!
//! [test]
//! kind = "squeeze"              # cylinders: "squeeze"; plate-hole: "hole"
//! steps = 1600                  # squeeze: loading steps (≥ 1)
//! platen_velocity = 1e-5        # squeeze: each platen (m/step under density scaling), > 0
//! tension = false               # squeeze: pull instead
//! smooth_platens = false        # squeeze: fix only the axial velocity and the spin of platens
//! platens = "as-built"          # squeeze: or "at-cap": the platens act at the cap planes
//!                               #   (cap pieces kept whatever their shape, springs from the cap)
//! history_every = 10            # squeeze: history rows every this many steps (≥ 1)
//! # hole: stress = [-10e6, -10e6, 10e6] (σxx, σyy, σzz, Pa, tension positive),
//! #       ratio_limit = 1e-6, settle_tol = 1e-4, max_steps = 40000, check_every = 200
//! ```
//!
//! Every key except `kind`, `[specimen].geometry`, `[test].kind` and each model's `group` and
//! `kind` is optional (defaults: docs/protocols.md §3, §4). Unknown keys, wrong types and out-of-range
//! values are errors naming the file, the line and the key ([`BlockSceneError`]); so is a
//! hole test whose models are not both spring networks with the same E.

use std::ops::Range;
use std::path::{Path, PathBuf};

use contact_api::textspan;
use serde::Deserialize;
use toml::Spanned;

use crate::geometry::tetmesh::TetLattice;

/// A block scene that cannot be used: the file, and the line and key where known.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct BlockSceneError {
    /// The scene file.
    pub path: PathBuf,
    /// "line N, `key`: what is wrong".
    pub message: String,
}

/// The block geometry of a scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GeometryKind {
    /// docs/protocols.md §3, tetrahedral variant.
    CylinderTet,
    /// docs/protocols.md §3, Voronoi variant (Laguerre cells of a random ball packing).
    CylinderVoronoi,
    /// docs/protocols.md §4, the tetrahedral plate with its hole blocks.
    PlateHole,
}

impl GeometryKind {
    /// The scene spelling.
    pub fn label(self) -> &'static str {
        match self {
            GeometryKind::CylinderTet => "cylinder-tet",
            GeometryKind::CylinderVoronoi => "cylinder-voronoi",
            GeometryKind::PlateHole => "plate-hole",
        }
    }
}

/// Specimen size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpecimenSize {
    /// The sizes of docs/protocols.md §3 and §4.
    #[default]
    Protocol,
    /// Small specimens for tests and quick checks (see [`super::scene_run`]).
    Quick,
}

/// The `[specimen]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpecimenSpec {
    /// Geometry.
    pub geometry: GeometryKind,
    /// Size.
    pub size: SpecimenSize,
    /// Tetrahedral edge (m); `None`: the size's default.
    pub edge: Option<f64>,
    /// Tet node jitter (fraction of the spacing).
    pub jitter: f64,
    /// Tetrahedral lattice (`"kuhn"`, the default, or `"bcc"`).
    pub lattice: TetLattice,
    /// RNG seed.
    pub seed: u64,
}

/// Where a squeeze's platens act (`[test].platens`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Platens {
    /// The deck as written: the blocks with a face on a cap are the platens, cap pieces are
    /// sliver-tested like the rest, and their springs keep the specimen's length rule.
    #[default]
    AsBuilt,
    /// The platens act at the cap planes: every piece with a face on a cap is kept whatever
    /// its shape ([`SliverRule::keep_cap_pieces`]), and its springs to the specimen span from
    /// the cap plane ([`PlatenSprings::FromCap`]). The specimen between the caps is then the
    /// whole height the deck's strain divides by (docs/fidelity.md §2.2).
    ///
    /// [`SliverRule::keep_cap_pieces`]: crate::geometry::trim::SliverRule::keep_cap_pieces
    /// [`PlatenSprings::FromCap`]: crate::blocks::lab::PlatenSprings::FromCap
    AtCap,
}

/// One `[[models]]` entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelSpec {
    /// Spring network, `ComputeStiffness { emod, poisson }`.
    SpringNetwork {
        /// Young's modulus E (Pa).
        emod: f64,
        /// Poisson's ratio ν.
        poisson: f64,
    },
    /// Soft-bond, `Deformability { emod, kratio }`.
    SoftBond {
        /// Deformability modulus E* (Pa).
        emod: f64,
        /// Stiffness ratio κ*.
        kratio: f64,
    },
}

impl ModelSpec {
    /// The model's registry name.
    pub fn name(&self) -> &'static str {
        match self {
            ModelSpec::SpringNetwork { .. } => "springnetwork",
            ModelSpec::SoftBond { .. } => "softbond",
        }
    }
}

/// The `[test]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TestSpec {
    /// The cylinder squeeze (docs/protocols.md §3).
    Squeeze {
        /// Loading steps.
        steps: u64,
        /// Platen speed, each (m per step under density scaling).
        platen_velocity: f64,
        /// Pull instead of push.
        tension: bool,
        /// Smooth platens.
        smooth_platens: bool,
        /// Where the platens act.
        platens: Platens,
        /// History every this many steps.
        history_every: u64,
    },
    /// The hole (docs/protocols.md §4).
    Hole {
        /// σxx, σyy, σzz (Pa, tension positive).
        stress: [f64; 3],
        /// Equilibrium: largest mechanical ratio.
        ratio_limit: f64,
        /// Equilibrium: largest relative change of the largest displacement per check.
        settle_tol: f64,
        /// Bound on the steps of each solve.
        max_steps: u64,
        /// Steps between equilibrium checks.
        check_every: u64,
    },
}

/// A parsed block scene.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockScene {
    /// Name (output folder name by default).
    pub name: String,
    /// The file it came from.
    pub path: PathBuf,
    /// The specimen.
    pub specimen: SpecimenSpec,
    /// `(group, model)` per copy, in file order.
    pub models: Vec<(u32, ModelSpec)>,
    /// The test.
    pub test: TestSpec,
    /// Whether the squeeze books its energy balance (`energies`; off by default).
    pub energies: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    kind: String,
    name: Option<String>,
    energies: Option<bool>,
    specimen: Spanned<RawSpecimen>,
    models: Vec<Spanned<RawModel>>,
    test: Spanned<RawTest>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpecimen {
    geometry: GeometryKind,
    #[serde(default)]
    size: SpecimenSize,
    edge: Option<f64>,
    jitter: Option<f64>,
    lattice: Option<TetLattice>,
    seed: Option<u64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum ModelKind {
    SpringNetwork,
    SoftBond,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModel {
    group: u32,
    kind: ModelKind,
    emod: Option<f64>,
    poisson: Option<f64>,
    kratio: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum TestKind {
    Squeeze,
    Hole,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTest {
    kind: TestKind,
    steps: Option<u64>,
    platen_velocity: Option<f64>,
    tension: Option<bool>,
    smooth_platens: Option<bool>,
    platens: Option<Platens>,
    history_every: Option<u64>,
    stress: Option<[f64; 3]>,
    ratio_limit: Option<f64>,
    settle_tol: Option<f64>,
    max_steps: Option<u64>,
    check_every: Option<u64>,
}

/// True when `text` is a block scene (a top-level `kind = "blocks"`), so a runner can
/// dispatch on the file's content. Text that is not TOML is not a block scene.
pub fn is_block_scene(text: &str) -> bool {
    toml::from_str::<toml::Table>(text)
        .ok()
        .and_then(|t| {
            t.get("kind")
                .and_then(|k| k.as_str().map(|s| s == "blocks"))
        })
        .unwrap_or(false)
}

/// Reads and parses the block scene at `path`.
pub fn load(path: &Path) -> Result<BlockScene, BlockSceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| BlockSceneError {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    parse(path, &text)
}

struct Ctx<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Ctx<'_> {
    fn at(
        &self,
        span: Option<Range<usize>>,
        key: &str,
        message: impl std::fmt::Display,
    ) -> BlockSceneError {
        BlockSceneError {
            path: self.path.to_path_buf(),
            message: textspan::key_message(self.text, span, key, message),
        }
    }

    /// `value` if `ok(value)`, else an out-of-range error naming `key` and `allowed`.
    fn check<T: Copy + std::fmt::Display>(
        &self,
        span: &Range<usize>,
        key: &str,
        value: T,
        ok: impl Fn(T) -> bool,
        allowed: &str,
    ) -> Result<T, BlockSceneError> {
        if ok(value) {
            Ok(value)
        } else {
            Err(self.at(
                Some(span.clone()),
                key,
                format!("{value} is out of range (allowed: {allowed})"),
            ))
        }
    }
}

fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// Parses block-scene text; `path` names the file in errors.
pub fn parse(path: &Path, text: &str) -> Result<BlockScene, BlockSceneError> {
    let cx = Ctx { path, text };
    let raw: RawScene = toml::from_str(text).map_err(|e| BlockSceneError {
        path: path.to_path_buf(),
        message: textspan::describe(text, e.span(), e.message()),
    })?;
    if raw.kind != "blocks" {
        return Err(cx.at(
            None,
            "kind",
            format!("{:?}: a block scene has kind = \"blocks\"", raw.kind),
        ));
    }
    let span = raw.specimen.span();
    let s = raw.specimen.into_inner();
    let is_tet = s.geometry != GeometryKind::CylinderVoronoi;
    if let Some(e) = s.edge {
        if !is_tet {
            return Err(cx.at(
                Some(span),
                "edge",
                "only tetrahedral geometries have an edge",
            ));
        }
        cx.check(&span, "edge", e, positive, "finite, > 0")?;
    }
    if s.jitter.is_some() && !is_tet {
        return Err(cx.at(
            Some(span),
            "jitter",
            "only tetrahedral geometries have a jitter",
        ));
    }
    let jitter = cx.check(
        &span,
        "jitter",
        s.jitter.unwrap_or(0.2),
        |j| (0.0..0.25).contains(&j),
        "[0, 0.25)",
    )?;
    if s.lattice.is_some() && !is_tet {
        return Err(cx.at(
            Some(span),
            "lattice",
            "only tetrahedral geometries have a lattice",
        ));
    }
    if s.lattice == Some(TetLattice::Delaunay) && s.geometry != GeometryKind::CylinderTet {
        return Err(cx.at(
            Some(span),
            "lattice",
            "\"delaunay\" is a cylinder-tet lattice only (plate-hole: \"kuhn\" or \"bcc\")",
        ));
    }
    let specimen = SpecimenSpec {
        geometry: s.geometry,
        size: s.size,
        edge: s.edge,
        jitter,
        lattice: s.lattice.unwrap_or_default(),
        seed: s.seed.unwrap_or(1),
    };

    if raw.models.is_empty() {
        return Err(cx.at(
            None,
            "models",
            "a block scene needs at least one [[models]] entry",
        ));
    }
    let mut models = Vec::new();
    for m in raw.models {
        let span = m.span();
        let m = m.into_inner();
        let group = cx.check(
            &span,
            "group",
            m.group,
            |g| g <= 1,
            "0 (original) or 1 (copy)",
        )?;
        if models.iter().any(|(g, _)| *g == group) {
            return Err(cx.at(Some(span), "group", format!("{group} has a model already")));
        }
        let emod = cx.check(
            &span,
            "emod",
            m.emod.unwrap_or(80e9),
            positive,
            "finite, > 0",
        )?;
        let spec = match m.kind {
            ModelKind::SpringNetwork => {
                if m.kratio.is_some() {
                    return Err(cx.at(
                        Some(span),
                        "kratio",
                        "springnetwork takes `poisson`, not `kratio`",
                    ));
                }
                let poisson = cx.check(
                    &span,
                    "poisson",
                    m.poisson.unwrap_or(0.25),
                    |p| (0.0..0.5).contains(&p),
                    "[0, 0.5)",
                )?;
                ModelSpec::SpringNetwork { emod, poisson }
            }
            ModelKind::SoftBond => {
                if m.poisson.is_some() {
                    return Err(cx.at(
                        Some(span),
                        "poisson",
                        "softbond takes `kratio`, not `poisson`",
                    ));
                }
                let kratio = cx.check(
                    &span,
                    "kratio",
                    m.kratio.unwrap_or(2.0),
                    positive,
                    "finite, > 0",
                )?;
                ModelSpec::SoftBond { emod, kratio }
            }
        };
        models.push((group, spec));
    }

    let span = raw.test.span();
    let t = raw.test.into_inner();
    let squeeze_keys = [
        ("steps", t.steps.is_some()),
        ("platen_velocity", t.platen_velocity.is_some()),
        ("tension", t.tension.is_some()),
        ("smooth_platens", t.smooth_platens.is_some()),
        ("platens", t.platens.is_some()),
        ("history_every", t.history_every.is_some()),
    ];
    let hole_keys = [
        ("stress", t.stress.is_some()),
        ("ratio_limit", t.ratio_limit.is_some()),
        ("settle_tol", t.settle_tol.is_some()),
        ("max_steps", t.max_steps.is_some()),
        ("check_every", t.check_every.is_some()),
    ];
    let cylinder = specimen.geometry != GeometryKind::PlateHole;
    let test = match t.kind {
        TestKind::Squeeze => {
            if !cylinder {
                return Err(cx.at(
                    Some(span),
                    "kind",
                    "\"squeeze\" needs a cylinder geometry (plate-hole runs \"hole\")",
                ));
            }
            if let Some((k, _)) = hole_keys.iter().find(|(_, set)| *set) {
                return Err(cx.at(
                    Some(span),
                    k,
                    "is a key of the hole test, not of the squeeze",
                ));
            }
            TestSpec::Squeeze {
                steps: cx.check(&span, "steps", t.steps.unwrap_or(1600), |n| n >= 1, ">= 1")?,
                platen_velocity: cx.check(
                    &span,
                    "platen_velocity",
                    t.platen_velocity.unwrap_or(1e-5),
                    positive,
                    "finite, > 0",
                )?,
                tension: t.tension.unwrap_or(false),
                smooth_platens: t.smooth_platens.unwrap_or(false),
                platens: t.platens.unwrap_or_default(),
                history_every: cx.check(
                    &span,
                    "history_every",
                    t.history_every.unwrap_or(10),
                    |n| n >= 1,
                    ">= 1",
                )?,
            }
        }
        TestKind::Hole => {
            if cylinder {
                return Err(cx.at(
                    Some(span),
                    "kind",
                    "\"hole\" needs geometry = \"plate-hole\"",
                ));
            }
            if let Some((k, _)) = squeeze_keys.iter().find(|(_, set)| *set) {
                return Err(cx.at(
                    Some(span),
                    k,
                    "is a key of the squeeze, not of the hole test",
                ));
            }
            let stress = t.stress.unwrap_or([-10e6, -10e6, 10e6]);
            if stress.iter().any(|x| !x.is_finite()) {
                return Err(cx.at(
                    Some(span),
                    "stress",
                    format!("{stress:?} is out of range (allowed: finite)"),
                ));
            }
            let mut emods = models.iter().map(|(_, m)| match m {
                ModelSpec::SpringNetwork { emod, .. } => Some(*emod),
                ModelSpec::SoftBond { .. } => None,
            });
            let first = emods.next().flatten();
            if first.is_none() || emods.any(|e| e != first) {
                return Err(cx.at(
                    None,
                    "models",
                    "the hole test needs spring-network models with one `emod` for every group",
                ));
            }
            TestSpec::Hole {
                stress,
                ratio_limit: cx.check(
                    &span,
                    "ratio_limit",
                    t.ratio_limit.unwrap_or(1e-6),
                    positive,
                    "finite, > 0",
                )?,
                settle_tol: cx.check(
                    &span,
                    "settle_tol",
                    t.settle_tol.unwrap_or(1e-4),
                    positive,
                    "finite, > 0",
                )?,
                max_steps: cx.check(
                    &span,
                    "max_steps",
                    t.max_steps.unwrap_or(40_000),
                    |n| n >= 1,
                    ">= 1",
                )?,
                check_every: cx.check(
                    &span,
                    "check_every",
                    t.check_every.unwrap_or(200),
                    |n| n >= 1,
                    ">= 1",
                )?,
            }
        }
    };
    let energies = raw.energies.unwrap_or(false);
    if energies && matches!(test, TestSpec::Hole { .. }) {
        return Err(cx.at(
            None,
            "energies",
            "true: the hole test books no energy balance (the squeeze does)",
        ));
    }
    let name = raw.name.unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "blocks".into())
    });
    Ok(BlockScene {
        name,
        path: path.to_path_buf(),
        specimen,
        models,
        test,
        energies,
    })
}

pub use super::scene_run::{BlockRow, BlockSceneRun, run_block_scene, run_block_scene_until};
