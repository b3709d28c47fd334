//! The hole of docs/protocols.md §4: the Poisson effect around an opening in a pre-stressed plate.
//!
//! ## Set-up
//! * Plate [`PlateSpecimenOptions::protocol`]: tetrahedral blocks (edge 10/3) of
//!   x ∈ [−50 + x0, 50 + x0], y ∈ [−5, 5], z ∈ [−50, 50], x0 = −100/1.5, and a copy shifted to
//!   sit beside it; the hole blocks (centroid within radius 10 of the hole axis, along y) are
//!   present at first and tagged by id ([`plate_with_hole_tet`]).
//! * Spring network, `ComputeStiffness { E, ν }` with ν = `poisson[g]` for the blocks of group
//!   `g` (protocol: 0.25 for the original, 0 for the copy), strengths 1e100, all bonded.
//! * Initial stress σ (protocol σxx = σyy = −10e6, σzz = +10e6 Pa, tension positive) installed
//!   as contact forces ([`super::prestress`]: spring part = σ·n·A − Poisson part) and applied as
//!   facet tractions σ·n·A on the z faces. **Rollers** ([`super::boundary::fix_rollers`]) on
//!   the x and y faces; *decision*: those faces also get the facet traction of σ, so the
//!   roller reactions start at zero and the boundary blocks' stress is σ (the Poisson term
//!   of the outer layer is then right in the pre-stressed state; the change of the roller
//!   reaction after excavation is not in the block stress).
//! * Solve to equilibrium (immediate: the installed state is exact), delete the hole blocks
//!   ([`BlockAssembly::remove_blocks`]; the hole surface becomes traction free), **reset the
//!   displacements** (all reported displacements are measured from the positions at that
//!   moment), solve again.
//!
//! ## Equilibrium criterion
//! The mechanical ratio alone is a weak test here: its denominator holds the whole pre-stress
//! (every contact carries ~σ·A), so it is small from the first step after excavation. A solve
//! therefore stops when the ratio is below `ratio_limit` **and** the largest displacement
//! changed by less than `settle_tol` (relative) over the last `check_every` steps
//! (displacements below `1e-9·|σ|/E·L` count as zero: round-off of a specimen at rest).
//!
//! ## Measures (per copy, hole centre `c`, hole radius a, band half-width w = mesh edge)
//! * vertical profile: blocks with `|x − c_x| < w`, binned by `z − c_z` (bin width w), mean
//!   `u_z` per bin; horizontal profile: blocks with `|z − c_z| < w`, binned by `x − c_x`, mean
//!   `u_x` (by symmetry `u_z` vanishes on the horizontal axis, so its informative component
//!   is `u_x`);
//! * `u_top`: mean of `sign(z − c_z)·u_z` over the vertical band with `a ≤ |z − c_z| < a + 2w`
//!   (the opening of the hole along z, positive when the crown moves away from the centre);
//!   `u_side`: mean of `−sign(x − c_x)·u_x` over the horizontal band (closure positive);
//! * each with the **plane-strain Kirsch** value at the same block centroids
//!   ([`kirsch_displacement`]): the y faces are rollers, so the slab is in plane strain
//!   (`ε_yy = 0`) exactly. The plate is finite (half-width 5a; rollers on x, tractions on z,
//!   where Kirsch's perturbation is still ~a²/r² = 4 %), the hole is as jagged as the mesh,
//!   and the lattice is coarse (3 blocks per hole radius), so Kirsch is a reference for size
//!   and for the ν trend, not a tight check.
//!
//! With σxx + σzz = 0 Kirsch's induced field is purely deviatoric, and its size at the hole
//! wall is `(σzz − σxx)·a·(3 − 4ν)/(4G)` with `G = E/(2(1+ν))`: `∝ (1+ν)(3−4ν)`, 3 for ν = 0
//! against 2.5 for ν = 0.25. The ν = 0 copy therefore moves more (×1.2 at the wall), which is
//! the expectation of docs/protocols.md §4.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use contact_api::Method;
use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use super::assembly::{BlockAssembly, BlockParams};
use super::boundary::{apply_facet_traction, fix_rollers};
use super::error::{BlockResult, invalid};
use super::output::write_assembly_vtu;
use crate::geometry::FaceTag;
use crate::geometry::specimen::{PlateSpecimenOptions, plate_with_hole_tet};

/// Options of [`hole_test`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HoleOptions {
    /// The plate (and its copy, group 1).
    pub plate: PlateSpecimenOptions,
    /// Young's modulus E of the spring network (Pa), > 0.
    pub emod: f64,
    /// Poisson's ratio ν of group 0 and group 1, each in [0, 0.5).
    pub poisson: [f64; 2],
    /// Initial stress (Pa, tension positive, symmetric).
    pub stress: Matrix3<f64>,
    /// Assembly parameters (density, damping, timestep rule).
    pub params: BlockParams,
    /// Largest mechanical ratio at equilibrium.
    pub ratio_limit: f64,
    /// Largest relative change of the largest displacement over `check_every` steps at
    /// equilibrium.
    pub settle_tol: f64,
    /// Bound on the steps of each solve.
    pub max_steps: u64,
    /// Steps between equilibrium checks (≥ 1).
    pub check_every: u64,
}

impl HoleOptions {
    /// docs/protocols.md §4: the protocol plate and copy, E = 80e9, ν = 0.25 / 0, σxx = σyy = −10e6,
    /// σzz = +10e6, density scaling (ρ 2670, α 0.7), ratio 1e-6, settle 1e-4 per 200 steps,
    /// at most 40 000 steps per solve.
    pub fn protocol() -> Self {
        HoleOptions {
            plate: PlateSpecimenOptions::protocol(),
            emod: 80e9,
            poisson: [0.25, 0.0],
            stress: Matrix3::from_diagonal(&Vector3::new(-10e6, -10e6, 10e6)),
            params: BlockParams::default(),
            ratio_limit: 1e-6,
            settle_tol: 1e-4,
            max_steps: 40_000,
            check_every: 200,
        }
    }

    /// The protocol plate with a coarser mesh (edge 5) and one cell through a thickness of 5
    /// (y ∈ [−2.5, 2.5]; plane strain holds whatever the thickness, the y faces being rollers),
    /// settle tolerance 1e-3: ~7 times fewer blocks, for tests and `verify --quick`.
    pub fn quick() -> Self {
        let mut o = Self::protocol();
        o.plate.edge = 5.0;
        o.plate.min.y = -2.5;
        o.plate.max.y = 2.5;
        o.settle_tol = 1e-3;
        o
    }
}

/// Plane-strain Kirsch displacement (m) **induced by excavating** a circular hole of radius
/// `a` (m) in an infinite plate pre-stressed by `sx` = σxx and `sz` = σzz (Pa, tension
/// positive), at the point `(x, z)` relative to the hole centre (`r ≥ a`), for Young's modulus
/// `e` (Pa) and Poisson's ratio `nu`: the Kirsch solution minus the uniform pre-stress field.
/// With `G = E/(2(1+ν))`, `κ = 3 − 4ν`, θ from the x axis:
/// `u_r = [(sx+sz)·a²/r + (sx−sz)·((κ+1)a²/r − a⁴/r³)·cos 2θ]/(4G)`,
/// `u_θ = −(sx−sz)·((κ−1)a²/r + a⁴/r³)·sin 2θ/(4G)`. Returns `(u_x, u_z)`.
pub fn kirsch_displacement(
    sx: f64,
    sz: f64,
    a: f64,
    e: f64,
    nu: f64,
    x: f64,
    z: f64,
) -> Vector2<f64> {
    let r = x.hypot(z);
    let th = z.atan2(x);
    let g = e / (2.0 * (1.0 + nu));
    let kappa = 3.0 - 4.0 * nu;
    let (a2r, a4r3) = (a * a / r, a.powi(4) / r.powi(3));
    let ur =
        ((sx + sz) * a2r + (sx - sz) * ((kappa + 1.0) * a2r - a4r3) * (2.0 * th).cos()) / (4.0 * g);
    let ut = -(sx - sz) * ((kappa - 1.0) * a2r + a4r3) * (2.0 * th).sin() / (4.0 * g);
    Vector2::new(ur * th.cos() - ut * th.sin(), ur * th.sin() + ut * th.cos())
}

/// One bin of a displacement profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProfileBin {
    /// Bin centre: `z − c_z` (vertical profile) or `x − c_x` (horizontal) (m).
    pub coord: f64,
    /// Mean displacement component of the bin's blocks (m): `u_z` (vertical), `u_x`
    /// (horizontal).
    pub u: f64,
    /// Mean plane-strain Kirsch value at the same blocks' centroids (m).
    pub kirsch: f64,
    /// Blocks in the bin.
    pub blocks: usize,
}

/// What one copy (group) of the plate did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HoleCopy {
    /// Group tag.
    pub group: u32,
    /// Poisson's ratio of the copy.
    pub poisson: f64,
    /// Blocks after excavation.
    pub blocks: usize,
    /// Contacts after excavation.
    pub contacts: usize,
    /// Hole blocks deleted.
    pub hole_blocks: usize,
    /// Opening of the hole along z (m): see the module docs.
    pub u_top: f64,
    /// Kirsch's `u_top` at the same blocks (m).
    pub u_top_kirsch: f64,
    /// Closure of the hole along x (m).
    pub u_side: f64,
    /// Kirsch's `u_side` at the same blocks (m).
    pub u_side_kirsch: f64,
    /// Vertical profile (`u_z` along the vertical line through the hole centre).
    pub vertical: Vec<ProfileBin>,
    /// Horizontal profile (`u_x` along the horizontal line through the hole centre).
    pub horizontal: Vec<ProfileBin>,
}

/// What [`hole_test`] measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HoleResult {
    /// Blocks before excavation (both copies, hole blocks included).
    pub blocks: usize,
    /// Contacts before excavation.
    pub contacts: usize,
    /// Mechanical ratio right after installing the stress.
    pub initial_ratio: f64,
    /// Largest displacement (m) at the end of the first solve (0 for an exact installation).
    pub initial_max_displacement: f64,
    /// Steps of the first solve.
    pub steps_initial: u64,
    /// Steps of the second solve (after excavation).
    pub steps_excavated: u64,
    /// Mechanical ratio at the end.
    pub final_ratio: f64,
    /// True when both solves met the equilibrium criterion within `max_steps`.
    pub converged: bool,
    /// Per copy, by group.
    pub copies: Vec<HoleCopy>,
    /// Wall time of the two solves (s).
    pub wall_seconds: f64,
    /// Wall time of building the plate and the assembly (s).
    pub setup_seconds: f64,
}

impl HoleResult {
    /// A Markdown summary: one row per copy.
    pub fn summary(&self) -> String {
        let mut s = format!(
            "blocks {} contacts {}; initial ratio {:.2e}, initial max |u| {:.2e} m; steps {} + {}; final ratio {:.2e}; converged {}; wall {:.1} s (setup {:.1} s)\n\n",
            self.blocks,
            self.contacts,
            self.initial_ratio,
            self.initial_max_displacement,
            self.steps_initial,
            self.steps_excavated,
            self.final_ratio,
            self.converged,
            self.wall_seconds,
            self.setup_seconds
        );
        s.push_str("| group | ν | blocks | contacts | hole blocks | u_top (m) | Kirsch | ratio | u_side (m) | Kirsch | ratio |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
        for c in &self.copies {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {:.4e} | {:.4e} | {:.3} | {:.4e} | {:.4e} | {:.3} |\n",
                c.group,
                c.poisson,
                c.blocks,
                c.contacts,
                c.hole_blocks,
                c.u_top,
                c.u_top_kirsch,
                c.u_top / c.u_top_kirsch,
                c.u_side,
                c.u_side_kirsch,
                c.u_side / c.u_side_kirsch
            ));
        }
        s
    }

    /// The profiles as CSV: `group,poisson,axis,coord_m,u_m,u_kirsch_m,blocks`
    /// (`axis` = `vertical` (u_z against z − c_z) or `horizontal` (u_x against x − c_x)).
    pub fn profile_csv(&self) -> String {
        let mut s = String::from("group,poisson,axis,coord_m,u_m,u_kirsch_m,blocks\n");
        for c in &self.copies {
            for (axis, bins) in [("vertical", &c.vertical), ("horizontal", &c.horizontal)] {
                for b in bins {
                    s.push_str(&format!(
                        "{},{},{axis},{:.6e},{:.9e},{:.9e},{}\n",
                        c.group, c.poisson, b.coord, b.u, b.kirsch, b.blocks
                    ));
                }
            }
        }
        s
    }
}

fn max_displacement(a: &BlockAssembly<models::SpringNetwork>, reference: &[Vector3<f64>]) -> f64 {
    (0..a.blocks.len())
        .map(|k| (a.blocks.pos[k] - reference[k]).norm())
        .fold(0.0, f64::max)
}

/// Cycles until the equilibrium criterion of the module docs holds; returns (steps, met).
fn solve(
    a: &mut BlockAssembly<models::SpringNetwork>,
    reference: &[Vector3<f64>],
    opts: &HoleOptions,
    stop: &AtomicBool,
) -> BlockResult<(u64, bool)> {
    // Displacements below 1e-9 of the elastic scale |σ|/E·L are round-off (a preloaded
    // specimen at rest moves by ~1e-17 m).
    let extent = (opts.plate.max - opts.plate.min).amax();
    let floor = 1e-9 * opts.stress.amax() / opts.emod * extent;
    let mut steps = 0;
    let mut last = max_displacement(a, reference);
    while steps < opts.max_steps {
        if stop.load(Ordering::Relaxed) {
            return Err(super::error::BlockError::Stopped);
        }
        a.cycle(opts.check_every)?;
        steps += opts.check_every;
        let now = max_displacement(a, reference);
        let settled = (now - last).abs() <= opts.settle_tol * now.max(floor);
        if a.mechanical_ratio() < opts.ratio_limit && settled {
            return Ok((steps, true));
        }
        last = now;
    }
    Ok((steps, false))
}

/// Runs the hole test (see the module docs). With `out`, writes there `hole_profile.csv`,
/// `hole_uz_vertical.svg`, `hole_ux_horizontal.svg`, `hole.vtu` (blocks after excavation, with
/// the displacement since the reset as cell data) and `hole_summary.md`.
pub fn hole_test(opts: &HoleOptions, out: Option<&Path>) -> BlockResult<HoleResult> {
    hole_test_until(opts, out, &AtomicBool::new(false))
}

/// [`hole_test`] that returns [`BlockError::Stopped`] once `stop` is set (read every
/// `check_every` steps of either solve); nothing is written then.
///
/// [`BlockError::Stopped`]: super::error::BlockError::Stopped
pub fn hole_test_until(
    opts: &HoleOptions,
    out: Option<&Path>,
    stop: &AtomicBool,
) -> BlockResult<HoleResult> {
    for (g, &nu) in opts.poisson.iter().enumerate() {
        if !(nu.is_finite() && (0.0..0.5).contains(&nu)) {
            return Err(invalid(&format!("hole poisson[{g}]"), nu, "[0, 0.5)"));
        }
    }
    if !(opts.emod.is_finite() && opts.emod > 0.0) {
        return Err(invalid("hole emod", opts.emod, "finite, > 0"));
    }
    if opts.check_every == 0 || opts.max_steps == 0 {
        return Err(invalid(
            "hole check_every / max_steps",
            opts.check_every,
            "≥ 1",
        ));
    }
    if !(opts.ratio_limit > 0.0 && opts.settle_tol > 0.0) {
        return Err(invalid(
            "hole ratio_limit / settle_tol",
            opts.ratio_limit,
            "> 0",
        ));
    }
    let t_setup = Instant::now();
    let plate = plate_with_hole_tet(&opts.plate)?;
    let set = &plate.specimen.blocks;
    let template = models::SpringNetwork {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    };
    let method = Method::ComputeStiffness {
        emod: opts.emod,
        poisson: opts.poisson[0],
    };
    let mut a = BlockAssembly::new(
        set,
        &plate.specimen.contacts,
        &template,
        Some(&method),
        true,
        opts.params,
    )?;
    if let Some(g) = a.blocks.group.iter().find(|&&g| g > 1) {
        return Err(invalid("hole plate group", g, "0 or 1 (original and copy)"));
    }
    for k in 0..a.contacts.len() {
        // Copies share no contact, so end 1's group is the contact's group.
        let g = a.blocks.group[a.contacts.i[k]] as usize;
        a.contacts.model[k].pois = opts.poisson[g];
    }
    apply_facet_traction(set, &mut a.blocks, &opts.stress, |t| {
        matches!(t, FaceTag::Boundary(_))
    })?;
    fix_rollers(set, &mut a.blocks, &[0, 1, 2, 3])?;
    a.install_stress(&opts.stress)?;
    let initial_ratio = a.mechanical_ratio();
    let (blocks, contacts) = (a.blocks.len(), a.contacts.len());
    let setup_seconds = t_setup.elapsed().as_secs_f64();

    let t0 = Instant::now();
    let start = a.blocks.pos0.clone();
    let (steps_initial, ok1) = solve(&mut a, &start, opts, stop)?;
    let initial_max_displacement = max_displacement(&a, &start);
    let hole: std::collections::HashSet<usize> = plate.hole_ids.iter().copied().collect();
    let remove: Vec<bool> = a.blocks.id.iter().map(|id| hole.contains(id)).collect();
    let mut hole_per_group = [0usize; 2];
    for (k, &r) in remove.iter().enumerate() {
        if r {
            hole_per_group[a.blocks.group[k] as usize] += 1;
        }
    }
    a.remove_blocks(&remove)?;
    let reference = a.blocks.pos.clone();
    let (steps_excavated, ok2) = solve(&mut a, &reference, opts, stop)?;
    let wall_seconds = t0.elapsed().as_secs_f64();

    let disp: Vec<Vector3<f64>> = (0..a.blocks.len())
        .map(|k| a.blocks.pos[k] - reference[k])
        .collect();
    let (sx, sz) = (opts.stress[(0, 0)], opts.stress[(2, 2)]);
    let radius = opts.plate.hole.radius;
    let w = opts.plate.edge;
    let mut copies = Vec::new();
    for g in 0..2u32 {
        let members: Vec<usize> = (0..a.blocks.len())
            .filter(|&k| a.blocks.group[k] == g)
            .collect();
        if members.is_empty() {
            continue;
        }
        let nu = opts.poisson[g as usize];
        let offset = match (g, opts.plate.replica) {
            (1, Some((off, _))) => off,
            _ => Vector3::zeros(),
        };
        let c = opts.plate.hole.centre.coords + offset;
        let rel = |k: usize| reference[k] - c;
        let kirsch = |k: usize| {
            let p = rel(k);
            kirsch_displacement(sx, sz, radius, opts.emod, nu, p.x, p.z)
        };
        let profile = |vertical: bool| -> Vec<ProfileBin> {
            let (along, across, comp) = if vertical { (2, 0, 1) } else { (0, 2, 0) };
            let mut bins: std::collections::BTreeMap<i64, (f64, f64, usize)> = Default::default();
            for &k in &members {
                let p = rel(k);
                if p[across].abs() >= w {
                    continue;
                }
                let key = (p[along] / w).round() as i64;
                let e = bins.entry(key).or_insert((0.0, 0.0, 0));
                e.0 += disp[k][along];
                e.1 += kirsch(k)[comp];
                e.2 += 1;
            }
            bins.into_iter()
                .map(|(key, (u, kz, n))| ProfileBin {
                    coord: key as f64 * w,
                    u: u / n as f64,
                    kirsch: kz / n as f64,
                    blocks: n,
                })
                .collect()
        };
        let near = |vertical: bool| -> (f64, f64) {
            let (along, across, comp) = if vertical { (2, 0, 1) } else { (0, 2, 0) };
            let (mut u, mut kz, mut n) = (0.0, 0.0, 0.0);
            for &k in &members {
                let p = rel(k);
                let d = p[along].abs();
                if p[across].abs() >= w || d < radius || d >= radius + 2.0 * w {
                    continue;
                }
                let s = p[along].signum();
                u += s * disp[k][along];
                kz += s * kirsch(k)[comp];
                n += 1.0;
            }
            let sign = if vertical { 1.0 } else { -1.0 };
            if n > 0.0 {
                (sign * u / n, sign * kz / n)
            } else {
                (f64::NAN, f64::NAN)
            }
        };
        let (u_top, u_top_kirsch) = near(true);
        let (u_side, u_side_kirsch) = near(false);
        copies.push(HoleCopy {
            group: g,
            poisson: nu,
            blocks: members.len(),
            contacts: (0..a.contacts.len())
                .filter(|&k| a.blocks.group[a.contacts.i[k]] == g)
                .count(),
            hole_blocks: hole_per_group[g as usize],
            u_top,
            u_top_kirsch,
            u_side,
            u_side_kirsch,
            vertical: profile(true),
            horizontal: profile(false),
        });
    }
    let result = HoleResult {
        blocks,
        contacts,
        initial_ratio,
        initial_max_displacement,
        steps_initial,
        steps_excavated,
        final_ratio: a.mechanical_ratio(),
        converged: ok1 && ok2,
        copies,
        wall_seconds,
        setup_seconds,
    };
    if let Some(dir) = out {
        write_outputs(&result, dir)?;
        write_assembly_vtu(&dir.join("hole.vtu"), set, &a.blocks, &disp)?;
    }
    Ok(result)
}

fn write_outputs(r: &HoleResult, dir: &Path) -> BlockResult<()> {
    let err = |e: harness::HarnessError| invalid("hole output", e, "a writable directory");
    harness::report::ensure_dir(dir).map_err(err)?;
    crate::checkpoint::atomic_write(&dir.join("hole_profile.csv"), r.profile_csv().as_bytes())?;
    crate::checkpoint::atomic_write(&dir.join("hole_summary.md"), r.summary().as_bytes())?;
    for (vertical, file, title, xl, yl) in [
        (
            true,
            "hole_uz_vertical.svg",
            "Hole: vertical displacement on the vertical axis",
            "z − z_hole (m)",
            "u_z (m)",
        ),
        (
            false,
            "hole_ux_horizontal.svg",
            "Hole: horizontal displacement on the horizontal axis",
            "x − x_hole (m)",
            "u_x (m)",
        ),
    ] {
        let mut series = Vec::new();
        for c in &r.copies {
            let bins = if vertical { &c.vertical } else { &c.horizontal };
            // A NaN point at the centre breaks each line across the hole.
            let line = |f: &dyn Fn(&ProfileBin) -> f64| -> Vec<(f64, f64)> {
                let mut pts: Vec<(f64, f64)> = bins.iter().map(|b| (b.coord, f(b))).collect();
                let at = pts.partition_point(|p| p.0 < 0.0);
                pts.insert(at, (0.0, f64::NAN));
                pts
            };
            series.push((format!("ν = {}", c.poisson), line(&|b| b.u)));
            series.push((
                format!("Kirsch, plane strain, ν = {}", c.poisson),
                line(&|b| b.kirsch),
            ));
        }
        let svg = harness::report::plot::svg_xy(title, xl, yl, (900, 600), &series).map_err(err)?;
        harness::report::write_atomic(&dir.join(file), svg.as_bytes()).map_err(err)?;
    }
    Ok(())
}
