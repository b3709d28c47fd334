//! The cylinder squeeze of docs/protocols.md §3 (and the same in tension).
//!
//! * **Platens**: blocks with a face on the cylinder's bottom or top cap (tags
//!   `Clip(facets)`, `Clip(facets + 1)` of [`Cylinder::planes`]); velocity and spin fixed, moving
//!   toward each other at `platen_velocity` each (apart in tension).
//! * **Initial velocity field** linear in z: every free block starts with
//!   `v_z = −s·v_p·(z_b − z_0)/(H/2)` (`s = +1` compression, `−1` tension), so the loading starts
//!   in the quasi-static state it would reach anyway.
//! * **Axial strain** `ε = (Δz_top − Δz_bottom)/H` (the platen displacement ×2/height; negative
//!   in compression); **axial stress** `σ = ½(−F_top,z/A_top + F_bottom,z/A_bottom)`, the platen
//!   reactions over the areas of the faces on the caps (tension positive).
//! * **E** = σ/ε, the secant at the end of loading.
//! * **ν**: over the outer-surface blocks (a face on a side facet) with centroid
//!   `−1 < z − z_0 < 1`, the radial displacement `u_r = Δx·e_r` (e_r from the axis to the initial
//!   centroid). `nu_measured = −mean(u_r/r_b)/ε` with `r_b` the initial radial distance of each
//!   block's seed (its centroid when it has none): the radial strain at the block, since a
//!   uniform strain moves the seeds, not the centroids, affinely; the example's literal `−mean(u_r)/(R·ε)` (docs/protocols.md §3) (R the cylinder
//!   radius) is reported as `nu_protocol`: it is biased low by the ratio of the blocks'
//!   centroid radius to R (about −8 % for edge-3 tetrahedra).
//!
//! ## Platens at the caps
//! [`PlatenSprings::FromCap`] (with the cap pieces kept, `SliverRule::keep_cap_pieces`) makes
//! the platens act at the cap planes; the held platen pieces then borrow their neighbours'
//! stress ([`BlockAssembly::borrow_stress`]). docs/fidelity.md §2.2 measures it.
//!
//! ## Measures
//! Besides the example's literal ones (docs/protocols.md §3) (`e_measured`, `nu_protocol`) the result carries the
//! **bulk** measures judged by `bondlab verify` (see `blocks::scene_run`): axial strain
//! `strain_interior` and lateral strain `lateral_interior`, least-squares slopes over the free
//! blocks of the middle half of the height; stress `stress_interior`, the platen force over the
//! mid-height section `section_area`; `e_interior` and `nu_lateral` from them.
//!
//! ## Measured (protocol size, 1600 scaled steps, density scaling s = 0.5, α = 0.7, ν_in 0.25)
//! E/E_in and ν/ν_in, bulk measures; rough = the example's platens, smooth = lateral motion of
//! the platen blocks free. The lattices: Kuhn (6 tetrahedra per cube) and BCC (12 disphenoids
//! per cube, [`crate::geometry::bcc`]), jitter J as a fraction of the spacing.
//!
//! | specimen | blocks / contacts | E rough | ν rough | E smooth | ν smooth |
//! |---|---|---|---|---|---|
//! | tet BCC J = 0 (exact lattice) | 4192 / 7744 | 1.0021 | 1.0352 | 1.0020 | 1.0166 |
//! | **tet BCC J = 0.05** (cylinder-tet.toml) | 4268 / 7959 | **1.0033** | **1.0176** | 1.0032 | 0.9995 |
//! | tet BCC J = 0.1 | | 1.0065 | 1.0341 | 1.0057 | 1.0169 |
//! | tet BCC J = 0.2 | 4543 / 8423 | 1.0221 | 1.0580 | 1.0194 | 1.0538 |
//! | tet Kuhn J = 0.2 (last session's) | 2520 / 4594 | 1.0659 | 1.1031 | 1.0496 | 1.0440 |
//! | **Laguerre** (cylinder-voronoi.toml) | 4828 / 26717 | **0.9918** | **1.0231** | 0.9911 | 1.0065 |
//! | tet BCC J = 0.05, soft-bond κ* = 2 | 4268 / 7959 | 0.670 | 0.681 | | |
//! | Laguerre, soft-bond κ* = 2 | 4828 / 26717 | 0.761 | 0.481 | | |
//!
//! With ν = 0 the unjittered BCC cylinder gives E 1.0005: the uniform strain is an exact
//! equilibrium of every block (unbalanced force and moment at round-off, checked), so what is
//! left at ν = 0.25 with rough platens (+3.5 % in ν) is end restraint (barrelling), which
//! smooth platens halve. The protocol's literal measures on the same BCC J = 0.05 run: E 1.146
//! (cap faces miss the sections of the slivers deleted at the cut ends, and the rigid platen
//! layer), ν 1.014.
//!
//! ## Why the Kuhn lattice misses (the centroid rule, docs/models/springnetwork.md §1)
//! * Its neighbour centroid lines are oblique to their faces: the patch test's imposed strain
//!   gives tractions off by 60 % and the relaxed box is 20 % too stiff
//!   (`tests/blocks_patch.rs`); jittered, `h = (c_j − c_i)·n` gets as small as 0.02 m for edge 3.
//! * `h = |c_j − c_i|` (`LengthRule::CentroidDistance`) under-stiffens by cos θ instead (E bulk
//!   0.930 last session), so no length rule on those nodes is exact. The BCC lattice keeps
//!   the centroid rule (its interior nodes are the centroids) and makes it exact.

//! ## Speed (tests/blocks_lab.rs `squeeze_speed_and_poisson_cost`, 2 shared cores, load ~10)
//! Protocol tet cylinder, 2520 blocks / 4594 contacts, 3 × 800 steps interleaved in one run:
//! spring network ν = 0.25 7.0e5 contact-steps/s, ν = 0 8.8e5 (the Poisson force costs
//! ×1.25 here; the stress rotation into the frame is paid by both), soft-bond 1.0e6.
//!
//! The axis position `(x_0, y_0)` and `z_0` are the volume-weighted centroid of the selected
//! blocks, so a replica (shifted copy) needs no separate cylinder.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use contact_api::Method;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::assembly::{BlockAssembly, BlockParams};
use super::context::BlockModel;
use super::error::{BlockResult, invalid};
use crate::body::Fixity;
use crate::geometry::plane::Plane;
use crate::geometry::specimen::Specimen;
use crate::geometry::trim::Cylinder;
use crate::geometry::{BlockContact, BlockSet, FaceTag};

/// Options of [`cylinder_squeeze`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SqueezeOptions {
    /// The trimming cylinder the specimen was cut with (its facet count gives the cap tags; its
    /// height H and radius are used for strain and for `nu_protocol`).
    pub cylinder: Cylinder,
    /// Only blocks of this group (e.g. one copy of a replicated specimen); `None`: all.
    pub group: Option<u32>,
    /// Platen speed, each (m per step under density scaling, m/s otherwise), > 0.
    pub platen_velocity: f64,
    /// Pull the platens apart instead (tension test).
    pub tension: bool,
    /// Smooth (lubricated) platens: only the axial velocity and the spin of the platen blocks
    /// are fixed, their lateral motion is free (no end friction, no barrelling). The example
    /// fixes the whole velocity (`false`, rough platens).
    pub smooth_platens: bool,
    /// How the springs that join a platen block to a free block get their length `h`
    /// (default [`PlatenSprings::AsBuilt`], the specimen's own rule).
    #[serde(default)]
    pub platen_springs: PlatenSprings,
    /// Loading steps.
    pub steps: u64,
    /// Assembly parameters (density, damping, timestep rule).
    pub params: BlockParams,
    /// Record the history every this many steps (≥ 1).
    pub history_every: u64,
}

impl SqueezeOptions {
    /// docs/protocols.md §3: the protocol cylinder (radius 8, height 32, 64 facets, centre
    /// (−20, 0, 0)), group 0, platens at 1e-5 each, 1600 scaled steps, ρ = 2670, α = 0.7,
    /// density scaling (safety 0.5), history every 10 steps.
    pub fn protocol() -> Self {
        SqueezeOptions {
            cylinder: crate::geometry::specimen::CylinderSpecimenOptions::protocol().cylinder,
            group: Some(0),
            platen_velocity: 1e-5,
            tension: false,
            smooth_platens: false,
            platen_springs: PlatenSprings::AsBuilt,
            steps: 1600,
            params: BlockParams::default(),
            history_every: 10,
        }
    }
}

/// The length `h` of a spring between a platen block and a free block.
///
/// The platen blocks (the pieces cut at the caps) are rigid and held, so the deck's strain
/// `2·Δz_platen/H` is right only if the material the springs represent spans the whole height
/// `H`. With the specimen's own rule the platen side of such a spring is the platen piece's seed
/// (or centroid), which lies inside the cap; the load goes through the deepest pieces (their
/// springs are the shortest and stiffest), and on an edge-3 tetrahedral mesh the specimen then
/// behaves as if it were about one length unit shorter at each end (docs/fidelity.md §2.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlatenSprings {
    /// `h` as the specimen was built (seed or centroid rule of its contacts).
    #[default]
    AsBuilt,
    /// `h` from the cap plane: the distance from the free block's seed (its centroid when it
    /// has none) back along the contact normal to the cap plane, `t = (p_z − z_cap)/n_z` with
    /// `n` pointing from the platen into the free block. Under a uniform strain with the platen
    /// moving as the cap plane does, every such spring then carries the exact traction `σ·n`
    /// (the node line is the normal line, as for the seed rule inside), so the deformable length
    /// is `H`. A contact where the line does not reach the cap (`t ≤ 0` or not finite: a free
    /// seed beyond the cap, or a normal pointing away from it) keeps its built `h` and is
    /// counted in [`SqueezeResult::platen_fallbacks`].
    FromCap,
}

/// The platen blocks of a specimen cut with `cylinder` (axis z): the blocks with a face on its
/// bottom cap and those with a face on its top cap (tags `Clip(facets)`, `Clip(facets + 1)`).
pub fn platen_blocks(set: &BlockSet, cylinder: &Cylinder) -> (Vec<usize>, Vec<usize>) {
    let on = |tag: FaceTag| -> Vec<usize> {
        (0..set.len())
            .filter(|&k| set.blocks[k].shape.faces().iter().any(|f| f.tag == tag))
            .collect()
    };
    let nf = cylinder.facets;
    (on(FaceTag::Clip(nf)), on(FaceTag::Clip(nf + 1)))
}

/// Rewrites `h` of the contacts of `list` between a platen block (`bottom`, `top`) and a free
/// block per [`PlatenSprings::FromCap`], the caps of `cylinder` (axis z) being the planes
/// `z = centre_z ∓ height/2`; returns how many kept their built `h`.
pub fn springs_from_cap(
    set: &BlockSet,
    list: &mut [BlockContact],
    bottom: &[usize],
    top: &[usize],
    cylinder: &Cylinder,
) -> usize {
    let half = 0.5 * cylinder.height;
    let caps = (cylinder.centre.z - half, cylinder.centre.z + half);
    let mut side = vec![0i8; set.len()];
    for &k in bottom {
        side[k] = -1;
    }
    for &k in top {
        side[k] = 1;
    }
    let mut fallbacks = 0;
    for c in list.iter_mut() {
        let (platen, free, n) = match (side[c.i], side[c.j]) {
            (0, 0) => continue,
            (p, 0) => (p, c.j, c.normal),
            (0, p) => (p, c.i, -c.normal),
            _ => continue,
        };
        let z_cap = if platen < 0 { caps.0 } else { caps.1 };
        let b = &set.blocks[free];
        let p = b.seed.unwrap_or_else(|| b.shape.centroid());
        let t = (p.z - z_cap) / n.z;
        if t.is_finite() && t > 0.0 {
            c.h = t;
        } else {
            fallbacks += 1;
        }
    }
    fallbacks
}

/// One row of the stress–strain history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SqueezeSample {
    /// Step count.
    pub step: u64,
    /// Axial strain (tension positive).
    pub strain: f64,
    /// Axial stress (Pa, tension positive).
    pub stress: f64,
    /// Secant modulus σ/ε (Pa).
    pub secant: f64,
    /// Poisson's ratio from the outer blocks' radial strain.
    pub nu: f64,
    /// Mechanical ratio (average).
    pub ratio: f64,
}

/// What [`cylinder_squeeze`] measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SqueezeResult {
    /// Blocks in the test.
    pub blocks: usize,
    /// Contacts in the test.
    pub contacts: usize,
    /// Platen blocks (bottom + top).
    pub platens: usize,
    /// Outer-surface blocks used for ν.
    pub nu_blocks: usize,
    /// Cross-section area (m²): mean of the bottom and top cap face areas.
    pub area: f64,
    /// Secant Young's modulus at the end (Pa).
    pub e_measured: f64,
    /// Poisson's ratio at the end, from `u_r/r_b` with `r_b` the radius of each outer block's
    /// seed (see the module docs): the deck's rule read with each block's own radius.
    pub nu_measured: f64,
    /// Poisson's ratio at the end, from `u_r/R` (the example's literal rule, docs/protocols.md §3).
    pub nu_protocol: f64,
    /// Bulk axial strain: the least-squares slope of `Δz` against `z` over the free blocks in
    /// the middle half of the height (`|z − z_0| < H/4`), free of the rigid platen layers.
    pub strain_interior: f64,
    /// Cross-section area (m²) of the blocks at mid-height `z_0`: the sum of the sections of
    /// every block the plane `z = z_0` cuts. Unlike [`Self::area`] it does not miss the slivers
    /// deleted at the cut ends.
    pub section_area: f64,
    /// Bulk axial stress (Pa, tension positive): the mean platen force over
    /// [`Self::section_area`] (in equilibrium every section carries the same force).
    pub stress_interior: f64,
    /// `stress_interior / strain_interior` (Pa): the modulus of the bulk, without the end
    /// effects of the cut ends: the rigid platen layers (their centroid-to-cap layer does not
    /// deform, so the protocol's platen strain over-counts the deforming length by about one
    /// block layer) and the cap area lost to deleted slivers (the protocol's stress over-counts
    /// by the missing fraction: 26 % on an unjittered BCC mesh).
    pub e_interior: f64,
    /// Poisson's ratio from the outer blocks' radial strain over `strain_interior` (both
    /// strains of the bulk): `−mean(u_r/r_b)/strain_interior`.
    pub nu_interior: f64,
    /// Bulk lateral strain: the mean of the least-squares slopes of `Δx` against `x` and `Δy`
    /// against `y` over the free blocks of the middle half of the height.
    pub lateral_interior: f64,
    /// Poisson's ratio of the bulk, `−lateral_interior / strain_interior`: from every block of
    /// the middle half, not only the outer surface (where the trimmed blocks and the holes left
    /// by deleted slivers perturb the field).
    pub nu_lateral: f64,
    /// `stress` over the platen displacement divided by the distance between the platens'
    /// mean centroids (the length the springs span) instead of H (Pa).
    pub e_platen_centroids: f64,
    /// Relative change of the secant modulus over the last 25 % of the steps (settling).
    pub e_drift: f64,
    /// Platen–free contacts that kept their built `h` under [`PlatenSprings::FromCap`].
    #[serde(default)]
    pub platen_fallbacks: usize,
    /// Axial strain and stress at the end.
    pub strain: f64,
    /// Axial stress at the end (Pa).
    pub stress: f64,
    /// Wall time of the loading (s), set-up excluded.
    pub wall_seconds: f64,
    /// Wall time of building the assembly (s).
    pub setup_seconds: f64,
    /// Contact-steps per second of the loading.
    pub contact_steps_per_second: f64,
    /// History, every `history_every` steps.
    pub history: Vec<SqueezeSample>,
    /// The energy balance of the loading ([`cylinder_squeeze_with`] with `energies`), J.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<super::energy::BlockEnergyBalance>,
}

impl SqueezeResult {
    /// The history as CSV: `step,strain,stress_pa,secant_pa,nu,mech_ratio`.
    pub fn history_csv(&self) -> String {
        let mut s = String::from("step,strain,stress_pa,secant_pa,nu,mech_ratio\n");
        for h in &self.history {
            s.push_str(&format!(
                "{},{:.9e},{:.9e},{:.9e},{:.9e},{:.6e}\n",
                h.step, h.strain, h.stress, h.secant, h.nu, h.ratio
            ));
        }
        s
    }

    /// Writes [`Self::history_csv`] atomically.
    pub fn write_history_csv(&self, path: &Path) -> BlockResult<()> {
        crate::checkpoint::atomic_write(path, self.history_csv().as_bytes())?;
        Ok(())
    }
}

/// The blocks of `spec` in `group` (all when `None`) with their contacts, re-indexed.
pub fn select_group(spec: &Specimen, group: Option<u32>) -> (BlockSet, Vec<BlockContact>) {
    let Some(g) = group else {
        return (spec.blocks.clone(), spec.contacts.clone());
    };
    let mut map = vec![usize::MAX; spec.blocks.len()];
    let mut set = BlockSet::default();
    for (k, b) in spec.blocks.blocks.iter().enumerate() {
        if b.group == g {
            map[k] = set.blocks.len();
            set.blocks.push(b.clone());
        }
    }
    let contacts = spec
        .contacts
        .iter()
        .filter(|c| map[c.i] != usize::MAX && map[c.j] != usize::MAX)
        .map(|c| BlockContact {
            i: map[c.i],
            j: map[c.j],
            ..*c
        })
        .collect();
    (set, contacts)
}

struct Probe {
    bottom: Vec<usize>,
    top: Vec<usize>,
    outer: Vec<(usize, Vector3<f64>, f64)>,
    area_bottom: f64,
    area_top: f64,
    z0: f64,
    centre: Vector3<f64>,
}

/// Area (m²) of the section of `set` by the plane `z = z0` (each cut block's new face).
fn section_at(set: &BlockSet, z0: f64) -> f64 {
    let plane = Plane::new(Vector3::z(), z0).expect("unit normal");
    let tag = FaceTag::Clip(usize::MAX);
    set.blocks
        .iter()
        .filter_map(|b| b.shape.clipped(&plane, tag))
        .map(|p| {
            (0..p.faces().len())
                .filter(|&k| p.faces()[k].tag == tag)
                .map(|k| p.face_area(k))
                .sum::<f64>()
        })
        .sum()
}

impl Probe {
    /// Mean of the bottom and top cap areas (m²): the area the platen stress is taken over.
    fn mean_cap_area(&self) -> f64 {
        0.5 * (self.area_bottom + self.area_top)
    }

    /// Least-squares slope of `Δx_axis` against `x_axis − centre` over the free blocks of the
    /// middle half of the height (`|z − z_0| < H/4`): the bulk strain along `axis`.
    fn bulk_slope<M: BlockModel>(&self, a: &BlockAssembly<M>, half: f64, axis: usize) -> f64 {
        let b = &a.blocks;
        let (mut n, mut sz, mut su, mut szz, mut szu) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for k in 0..b.len() {
            if b.fixity[k].0 != 0 || (b.pos0[k].z - self.z0).abs() >= 0.5 * half {
                continue;
            }
            let z = b.pos0[k][axis] - self.centre[axis];
            let u = b.displacement(k)[axis];
            n += 1.0;
            sz += z;
            su += u;
            szz += z * z;
            szu += z * u;
        }
        let den = n * szz - sz * sz;
        if den > 0.0 {
            (n * szu - sz * su) / den
        } else {
            0.0
        }
    }

    fn bulk_strain<M: BlockModel>(&self, a: &BlockAssembly<M>, half: f64) -> f64 {
        self.bulk_slope(a, half, 2)
    }

    fn sample<M: BlockModel>(
        &self,
        a: &BlockAssembly<M>,
        opts: &SqueezeOptions,
    ) -> (f64, f64, f64, f64) {
        let b = &a.blocks;
        let mean_dz = |ids: &[usize]| {
            ids.iter().map(|&k| b.displacement(k).z).sum::<f64>() / ids.len() as f64
        };
        let strain = (mean_dz(&self.top) - mean_dz(&self.bottom)) / opts.cylinder.height;
        let f_top: f64 = self.top.iter().map(|&k| b.force[k].z).sum();
        let f_bot: f64 = self.bottom.iter().map(|&k| b.force[k].z).sum();
        let stress = 0.5 * (-f_top / self.area_top + f_bot / self.area_bottom);
        let (mut sum_r, mut sum_rr) = (0.0, 0.0);
        for (k, er, r) in &self.outer {
            let ur = b.displacement(*k).dot(er);
            sum_r += ur / r;
            sum_rr += ur;
        }
        let n = self.outer.len().max(1) as f64;
        let (nu, nu_p) = if strain != 0.0 {
            (
                -sum_r / n / strain,
                -sum_rr / n / opts.cylinder.radius / strain,
            )
        } else {
            (0.0, 0.0)
        };
        (strain, stress, nu, nu_p)
    }
}

/// Runs the cylinder squeeze on the blocks of `spec` (one group), every contact a copy of
/// `template` with `method` applied (e.g. `ComputeStiffness { emod: 80e9, poisson: 0.25 }` for
/// the spring network, `Deformability { emod: 80e9, kratio: 2 }` for soft-bond), all bonded.
pub fn cylinder_squeeze<M: BlockModel>(
    spec: &Specimen,
    template: &M,
    method: &Method,
    opts: &SqueezeOptions,
) -> BlockResult<SqueezeResult> {
    cylinder_squeeze_with(spec, template, method, opts, false)
}

/// [`cylinder_squeeze`], with the energy balance of the loading
/// ([`SqueezeResult::energy`], [`super::energy`]) when `energies`; the results are the same
/// bits either way.
pub fn cylinder_squeeze_with<M: BlockModel>(
    spec: &Specimen,
    template: &M,
    method: &Method,
    opts: &SqueezeOptions,
    energies: bool,
) -> BlockResult<SqueezeResult> {
    cylinder_squeeze_until(
        spec,
        template,
        method,
        opts,
        energies,
        &AtomicBool::new(false),
    )
}

/// [`cylinder_squeeze_with`] that returns [`BlockError::Stopped`] once `stop` is set: it is
/// read before each history interval of the loading (every `history_every` steps).
///
/// [`BlockError::Stopped`]: super::error::BlockError::Stopped
pub fn cylinder_squeeze_until<M: BlockModel>(
    spec: &Specimen,
    template: &M,
    method: &Method,
    opts: &SqueezeOptions,
    energies: bool,
    stop: &AtomicBool,
) -> BlockResult<SqueezeResult> {
    if !(opts.platen_velocity.is_finite() && opts.platen_velocity > 0.0) {
        return Err(invalid(
            "platen velocity",
            opts.platen_velocity,
            "finite, > 0",
        ));
    }
    if opts.steps == 0 || opts.history_every == 0 {
        return Err(invalid("steps / history_every", opts.steps, "≥ 1"));
    }
    let t_setup = Instant::now();
    let (set, mut list) = select_group(spec, opts.group);
    if set.is_empty() {
        return Err(invalid(
            "specimen group",
            format!("{:?}", opts.group),
            "a group with blocks",
        ));
    }
    let (bottom, top) = platen_blocks(&set, &opts.cylinder);
    if bottom.is_empty() || top.is_empty() {
        return Err(invalid(
            "platens",
            format!("{} bottom, {} top blocks", bottom.len(), top.len()),
            "blocks on both caps (is the cylinder the one the specimen was cut with?)",
        ));
    }
    let nf = opts.cylinder.facets;
    let (bottom_tag, top_tag) = (FaceTag::Clip(nf), FaceTag::Clip(nf + 1));
    let has = |k: usize, pred: &dyn Fn(FaceTag) -> bool| {
        set.blocks[k].shape.faces().iter().any(|f| pred(f.tag))
    };
    let platen_fallbacks = match opts.platen_springs {
        PlatenSprings::AsBuilt => 0,
        PlatenSprings::FromCap => springs_from_cap(&set, &mut list, &bottom, &top, &opts.cylinder),
    };
    let mut a = BlockAssembly::new(&set, &list, template, Some(method), true, opts.params)?;
    if opts.platen_springs == PlatenSprings::FromCap {
        // The platens are loading blocks at the caps, not material (see `borrow_stress`).
        let platens: Vec<usize> = bottom.iter().chain(&top).copied().collect();
        a.borrow_stress(&platens);
    }
    let vol: f64 = a.blocks.volume.iter().sum();
    let centre: Vector3<f64> = (0..a.blocks.len())
        .map(|k| a.blocks.pos0[k] * a.blocks.volume[k])
        .sum::<Vector3<f64>>()
        / vol;
    let z0 = centre.z;
    let half = 0.5 * opts.cylinder.height;
    let mut outer = Vec::new();
    for k in 0..set.len() {
        let side = has(k, &|t| matches!(t, FaceTag::Clip(c) if c < nf));
        let p = a.blocks.pos0[k];
        let d = Vector3::new(p.x - centre.x, p.y - centre.y, 0.0);
        if side && (p.z - z0).abs() < 1.0 && d.norm() > 0.0 {
            // The radius of the point whose displacement the block carries: its seed where it
            // has one (a uniform strain moves the seeds affinely), else its centroid.
            let q = set.blocks[k].seed.map_or(p, |q| q.coords);
            let r = Vector3::new(q.x - centre.x, q.y - centre.y, 0.0).norm();
            outer.push((k, d.normalize(), if r > 0.0 { r } else { d.norm() }));
        }
    }
    let probe = Probe {
        area_bottom: set.tagged_area(bottom_tag),
        area_top: set.tagged_area(top_tag),
        bottom,
        top,
        outer,
        z0,
        centre,
    };
    let s = if opts.tension { -1.0 } else { 1.0 };
    let vp = opts.platen_velocity;
    for k in 0..a.blocks.len() {
        let vz = -s * vp * (a.blocks.pos0[k].z - probe.z0) / half;
        a.blocks
            .set_velocity(k, Vector3::new(0.0, 0.0, vz), Vector3::zeros());
    }
    let platen_fix = if opts.smooth_platens {
        Fixity::velocity_axis(2).union(Fixity::SPIN)
    } else {
        Fixity::ALL
    };
    for (ids, v) in [(&probe.bottom, s * vp), (&probe.top, -s * vp)] {
        for &k in ids {
            a.blocks
                .set_velocity(k, Vector3::new(0.0, 0.0, v), Vector3::zeros());
            a.blocks.fix(k, platen_fix);
        }
    }
    let mean_z0 =
        |ids: &[usize]| ids.iter().map(|&k| a.blocks.pos0[k].z).sum::<f64>() / ids.len() as f64;
    let platen_span = mean_z0(&probe.top) - mean_z0(&probe.bottom);
    let setup_seconds = t_setup.elapsed().as_secs_f64();
    a.set_energies(energies);
    let t0 = Instant::now();
    let mut history = Vec::new();
    let mut done = 0;
    while done < opts.steps {
        if stop.load(Ordering::Relaxed) {
            return Err(super::error::BlockError::Stopped);
        }
        let n = opts.history_every.min(opts.steps - done);
        a.cycle(n)?;
        done += n;
        let (strain, stress, nu, _) = probe.sample(&a, opts);
        history.push(SqueezeSample {
            step: done,
            strain,
            stress,
            secant: if strain != 0.0 { stress / strain } else { 0.0 },
            nu,
            ratio: a.mechanical_ratio(),
        });
    }
    let wall_seconds = t0.elapsed().as_secs_f64();
    let (strain, stress, nu, nu_p) = probe.sample(&a, opts);
    let e = stress / strain;
    let strain_interior = probe.bulk_strain(&a, half);
    let section_area = section_at(&set, z0);
    let lateral_interior = 0.5 * (probe.bulk_slope(&a, half, 0) + probe.bulk_slope(&a, half, 1));
    let stress_interior = stress * probe.mean_cap_area() / section_area;
    let back = history
        .iter()
        .rev()
        .find(|h| h.step * 4 <= opts.steps * 3)
        .map(|h| h.secant)
        .unwrap_or(e);
    Ok(SqueezeResult {
        blocks: a.blocks.len(),
        contacts: a.contacts.len(),
        platens: probe.bottom.len() + probe.top.len(),
        nu_blocks: probe.outer.len(),
        area: 0.5 * (probe.area_bottom + probe.area_top),
        e_measured: e,
        nu_measured: nu,
        nu_protocol: nu_p,
        e_drift: (e - back) / e,
        platen_fallbacks,
        strain_interior,
        section_area,
        stress_interior,
        e_interior: stress_interior / strain_interior,
        nu_interior: nu * strain / strain_interior,
        lateral_interior,
        nu_lateral: -lateral_interior / strain_interior,
        e_platen_centroids: e * platen_span / opts.cylinder.height,
        strain,
        stress,
        wall_seconds,
        setup_seconds,
        contact_steps_per_second: (a.contacts.len() as f64 * opts.steps as f64)
            / wall_seconds.max(1e-12),
        history,
        energy: a.energy_balance(),
    })
}
