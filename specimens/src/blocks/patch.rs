//! The lattice patch test (issue 7 item 6): a zero-Poisson spring network under a uniform
//! strain carries the continuum traction `E·ε·n` at every contact.
//!
//! ## Reference point
//! A uniform strain `ε` (symmetric) imposed on rigid blocks is the rigid translation of each
//! block by `ε·p_b`, with `p_b` its **reference point**, and no rotation. The relative motion at
//! any contact is then `ε·(p_j − p_i)`. For Laguerre (and Voronoi) blocks the reference point
//! is the **seed**: the shared face lies on the radical plane, which is perpendicular to the
//! seed line, so `p_j − p_i = h·n` with `h` the seed distance, and `kn = ks = E/h` gives the
//! traction `(E/h)·ε·h·n = E·ε·n` exactly, in normal and shear alike. With the centroid as
//! reference point `c_j − c_i` is not parallel to `n` and the traction is only approximate,
//! which is why bondlab takes `h` from the seeds (docs/models/springnetwork.md §1) for such blocks.
//!
//! ## Relaxed specimen
//! The uniform state is also an equilibrium: for every block whose faces are all contacts,
//! `Σ E·ε·n·A = E·ε·∮n dA = 0` and `Σ (x_c − x_b) × (E·ε·n·A) = 0` (ε symmetric), and its
//! block stress is exactly `E·ε`. So with only the boundary blocks (a face on the box) driven
//! to `ε·p_b` and every other block free, dynamic relaxation must land on it; the interior
//! blocks' mean stress over the strain gives E. Contacts must not be filtered by area here
//! (`min_area_fraction = 0`): a dropped face breaks `∮n dA = 0`.

use contact_api::{ContactEnds, Method};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::assembly::{BlockAssembly, BlockParams};
use super::context::BlockModel;
use super::error::{BlockResult, invalid};
use super::scaling::BlockTimestep;
use crate::body::Fixity;
use crate::geometry::{BlockContact, BlockSet, FaceTag};

/// Options of [`patch_test`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PatchOptions {
    /// The model's Young's modulus E (Pa), > 0.
    pub e: f64,
    /// Imposed strain (symmetrised; small, e.g. 1e-4).
    pub strain: Matrix3<f64>,
    /// Bound on the relaxation steps.
    pub relax_steps: u64,
    /// The relaxation stops once the mechanical ratio is below this.
    pub ratio_limit: f64,
}

/// What [`patch_test`] measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PatchReport {
    /// Blocks.
    pub blocks: usize,
    /// Contacts.
    pub contacts: usize,
    /// Imposed strain: the largest `|F/A − E·ε·n| / (E·|ε|)` over all contacts (|ε| the largest
    /// absolute component).
    pub max_traction_error: f64,
    /// Relaxed specimen: free (interior) blocks.
    pub free_blocks: usize,
    /// Relaxed specimen: steps run.
    pub relax_steps: u64,
    /// Relaxed specimen: the largest `|u_b − ε·p_b| / (|ε|·L)` over free blocks, L the box size.
    pub max_displacement_error: f64,
    /// Relaxed specimen: volume-weighted mean stress of the free blocks (Pa).
    pub mean_stress: Matrix3<f64>,
    /// Relaxed specimen: the largest `|σ_b − E·ε| / (E·|ε|)` over free blocks.
    pub max_stress_error: f64,
    /// Relaxed specimen: `mean σ_kk / ε_kk` for the largest strain component (Pa).
    pub e_measured: f64,
}

/// Runs the patch test on Laguerre blocks `set` with contacts `list` (unfiltered, `h` from
/// seeds), every contact a copy of `template` with `method` applied (a zero-Poisson spring
/// network, e.g. `ComputeStiffness { emod: E, poisson: 0 }`), with [`PatchOptions`].
pub fn patch_test<M: BlockModel>(
    set: &BlockSet,
    list: &[BlockContact],
    template: &M,
    method: &Method,
    opts: &PatchOptions,
) -> BlockResult<PatchReport> {
    let (e, strain) = (opts.e, &opts.strain);
    let eps = (strain + strain.transpose()) * 0.5;
    let scale = eps.amax();
    if !(scale > 0.0 && scale.is_finite() && e > 0.0) {
        return Err(invalid(
            "patch strain / modulus",
            scale,
            "non-zero strain, E > 0",
        ));
    }
    let seeds: Vec<Vector3<f64>> = set
        .blocks
        .iter()
        .map(|b| b.seed.map(|s| s.coords))
        .collect::<Option<_>>()
        .ok_or_else(|| invalid("patch blocks", "a block without seed", "Laguerre blocks"))?;

    // 1. Imposed strain: every block translated by ε·p in one fixed step.
    let params = BlockParams {
        timestep: BlockTimestep::Fixed(1.0),
        damping: 0.0,
        ..BlockParams::default()
    };
    let mut a = BlockAssembly::new(set, list, template, Some(method), true, params)?;
    for (k, p) in seeds.iter().enumerate() {
        a.blocks.set_velocity(k, eps * p, Vector3::zeros());
        a.blocks.fix(k, Fixity::ALL);
    }
    a.cycle(1)?;
    let mut max_traction_error: f64 = 0.0;
    for k in 0..a.contacts.len() {
        let area = match a.contacts.geometry[k].ends {
            ContactEnds::Faces { area, .. } => area,
            _ => unreachable!("block contacts have faces"),
        };
        let want = eps * a.contacts.normal0[k] * e;
        let got = a.contacts.load[k].force / area;
        max_traction_error = max_traction_error.max((got - want).norm() / (e * scale));
    }

    // 2. Relaxed: boundary blocks driven to ε·p over `ramp` steps, the others free.
    let mut a = BlockAssembly::new(
        set,
        list,
        template,
        Some(method),
        true,
        BlockParams::default(),
    )?;
    let ramp = 100u64;
    let boundary: Vec<bool> = set
        .blocks
        .iter()
        .map(|b| {
            b.shape
                .faces()
                .iter()
                .any(|f| matches!(f.tag, FaceTag::Boundary(_)))
        })
        .collect();
    for (k, p) in seeds.iter().enumerate() {
        if boundary[k] {
            a.blocks
                .set_velocity(k, eps * p / ramp as f64, Vector3::zeros());
            a.blocks.fix(k, Fixity::ALL);
        }
    }
    a.cycle(ramp)?;
    for k in 0..a.blocks.len() {
        if boundary[k] {
            a.blocks.set_velocity(k, Vector3::zeros(), Vector3::zeros());
        }
    }
    let mut steps = ramp;
    while steps < opts.relax_steps {
        a.cycle(100)?;
        steps += 100;
        if a.mechanical_ratio() < opts.ratio_limit {
            break;
        }
    }
    let (lo, hi) = seeds.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    let size = (hi - lo).amax();
    let (mut max_u, mut max_s, mut vol) = (0.0f64, 0.0f64, 0.0);
    let mut mean = Matrix3::zeros();
    let mut free = 0;
    for k in 0..a.blocks.len() {
        if boundary[k] {
            continue;
        }
        free += 1;
        let du = a.blocks.displacement(k) - eps * seeds[k];
        max_u = max_u.max(du.norm() / (scale * size));
        let s = a.blocks.stress[k];
        max_s = max_s.max((s - eps * e).amax() / (e * scale));
        mean += s * a.blocks.volume[k];
        vol += a.blocks.volume[k];
    }
    if vol > 0.0 {
        mean /= vol;
    }
    let (mut kk, mut best) = (0, 0.0);
    for d in 0..3 {
        if eps[(d, d)].abs() > best {
            best = eps[(d, d)].abs();
            kk = d;
        }
    }
    let e_measured = if best > 0.0 {
        mean[(kk, kk)] / eps[(kk, kk)]
    } else {
        0.0
    };
    Ok(PatchReport {
        blocks: a.blocks.len(),
        contacts: a.contacts.len(),
        max_traction_error,
        free_blocks: free,
        relax_steps: steps,
        max_displacement_error: max_u,
        mean_stress: mean,
        max_stress_error: max_s,
        e_measured,
    })
}
