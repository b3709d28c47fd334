//! The common set-up of docs/protocols.md §1.3 (tension and UCS tests, not triaxial), as one step
//! on a bonded periodic state.

use crate::domain::Boundary;
use crate::error::{Result, invalid};
use crate::solver::Solver;
use contact_api::{ContactModel, GapInterval, Method};
use nalgebra::Vector3;

/// What the set-up found and made: the grips, the gauges and the measurement sphere.
#[derive(Debug, Clone, PartialEq)]
pub struct BrickSetup {
    /// Boundary balls above the centre (z > centre): a contact of theirs crossed the periodic
    /// z faces. Ball ids, increasing.
    pub top: Vec<usize>,
    /// Boundary balls below (z ≤ centre).
    pub bottom: Vec<usize>,
    /// Gauge balls nearest the centres of the faces −x, +x, −y, +y, −z, +z of the periodic
    /// cell.
    pub gauges: [usize; 6],
    /// Initial gauge lengths `(Lx0, Ly0, Lz0)` (m): the axial component of the distance
    /// between the two gauge balls of each axis.
    pub gauge_lengths: Vector3<f64>,
    /// Measurement sphere centre (m): the centre of the periodic cell.
    pub sphere_centre: Vector3<f64>,
    /// Measurement sphere radius (m): 0.9 × half the smallest cell dimension.
    pub sphere_radius: f64,
    /// Edge lengths `(Lx, Ly, Lz)` of the periodic cell at the switch to a free brick (m):
    /// the `ucs` platens sit at its former z faces, `centre.z ± Lz/2`.
    pub cell_lengths: Vector3<f64>,
    /// Contacts removed by the switch to a free brick (they crossed a periodic face).
    pub removed: usize,
    /// Contacts bonded again by the re-bonding (gap ≤ g, not bonded before).
    pub rebonded: usize,
    /// Intact bonds (bonded or softening) after the set-up.
    pub bonds: usize,
}

impl BrickSetup {
    /// Current gauge strains `(e_xx, e_yy, e_zz)` (-, extension positive):
    /// `(L − L0)/L0` with `L` the axial component of the current gauge-ball distance.
    pub fn strains(&self, pos: &[Vector3<f64>]) -> Vector3<f64> {
        let mut e = Vector3::zeros();
        for k in 0..3 {
            let l = pos[self.gauges[2 * k + 1]][k] - pos[self.gauges[2 * k]][k];
            e[k] = (l - self.gauge_lengths[k]) / self.gauge_lengths[k];
        }
        e
    }
}

/// Runs §1.3 on `s` (a bonded state, periodic on every axis):
/// 1. boundary balls: both ends of every contact whose branch crosses a periodic z face;
/// 2. gauge balls nearest the six face centres, and their initial distances;
/// 3. the measurement sphere at the cell centre, radius 0.9 × half the smallest cell edge;
/// 4. every axis switched to `stop` (contacts across a periodic face dropped: a free brick),
///    the domain enlarged 1.5× about its centre, contacts refreshed, every contact with gap
///    ≤ `gap` bonded (existing bonds are kept as they are), inactive contacts dropped, forces
///    and timestep recomputed.
///
/// Velocities and fixities are left to the test.
pub fn prepare<M: ContactModel>(s: &mut Solver<M>, gap: f64) -> Result<BrickSetup> {
    if s.domain().condition() != [Boundary::Periodic; 3] {
        return Err(invalid(
            "lab set-up boundary condition",
            format!("{:?}", s.domain().condition()),
            "a periodic state on all three axes (a bonded brick before the set-up)",
        ));
    }
    if s.balls().is_empty() {
        return Err(invalid("lab set-up ball count", 0, ">= 1"));
    }
    let (lo, hi, centre, len) = {
        let d = s.domain();
        (d.lo(), d.hi(), d.centre(), d.lengths())
    };
    // 1. Boundary balls: the raw vector differs from the minimum image by a box length on z.
    let pos = s.balls().pos();
    let mut boundary = vec![false; pos.len()];
    for (p, o) in s.contacts().pairs().iter().zip(s.contacts().outputs()) {
        let raw = pos[p[1] as usize] - pos[p[0] as usize];
        if (raw.z - o.branch.z).abs() > 0.5 * len.z {
            boundary[p[0] as usize] = true;
            boundary[p[1] as usize] = true;
        }
    }
    let (mut top, mut bottom) = (Vec::new(), Vec::new());
    for (b, _) in boundary.iter().enumerate().filter(|(_, f)| **f) {
        if pos[b].z > centre.z {
            top.push(b);
        } else {
            bottom.push(b);
        }
    }
    if top.is_empty() || bottom.is_empty() {
        return Err(invalid(
            "lab set-up boundary balls",
            format!("{} top, {} bottom", top.len(), bottom.len()),
            "contacts across the periodic z faces on both sides",
        ));
    }
    // 2. Gauge balls: nearest each face centre (ties: the lower id).
    let mut gauges = [0usize; 6];
    for k in 0..3 {
        for (side, face) in [lo[k], hi[k]].into_iter().enumerate() {
            let mut target = centre;
            target[k] = face;
            let mut best = (f64::INFINITY, 0usize);
            for (b, x) in pos.iter().enumerate() {
                let d2 = (x - target).norm_squared();
                if d2 < best.0 {
                    best = (d2, b);
                }
            }
            gauges[2 * k + side] = best.1;
        }
    }
    let mut gauge_lengths = Vector3::zeros();
    for k in 0..3 {
        let l = pos[gauges[2 * k + 1]][k] - pos[gauges[2 * k]][k];
        if l.is_nan() || l <= 0.0 {
            return Err(invalid(
                "lab set-up gauge length (m)",
                format!("axis {k}: {l}"),
                "> 0 (the specimen is too small for gauges)",
            ));
        }
        gauge_lengths[k] = l;
    }
    // 3. Measurement sphere.
    let sphere_radius = 0.9 * 0.5 * len.min();
    // 4. Free brick in a 1.5× box. The switch comes first: the contacts to drop are the ones
    // whose minimum image used the old box lengths.
    let removed = s.set_condition([Boundary::Stop; 3])?;
    let half = len * 0.75;
    s.set_extent(centre - half, centre + half)?;
    let gaps = GapInterval::up_to(gap);
    let rebonded = s
        .contacts()
        .models()
        .iter()
        .zip(s.contacts().states())
        .zip(s.contacts().outputs())
        .filter(|((m, st), o)| gaps.contains(o.gap) && !m.bond_status(st).is_bonded())
        .count();
    s.apply_method(&Method::Bond { gap: gaps }, gaps)?;
    s.refresh_forces(true);
    let n = s.balls().len();
    let active: Vec<bool> = s.contacts().outputs().iter().map(|o| o.active).collect();
    s.contacts.retain(n, |c| active[c]);
    // The Verlet list must again hold every pair within the search distance: a pair dropped
    // here would otherwise be found only at the next rebuild, which a slow loading stage may
    // not reach for 10⁴ cycles, while its balls come into contact and overlap unseen; the
    // rebuild then makes the contact at a deep overlap, with strain energy from nothing (the
    // `ucs` post-peak energy gain, docs/stability.md §4.3). The pairs found again start as
    // fresh, open unbonded contacts: what the dropped ones were.
    s.rebuild()?;
    s.recompute_timestep()?;
    let b = s.bond_counts();
    Ok(BrickSetup {
        top,
        bottom,
        gauges,
        gauge_lengths,
        sphere_centre: centre,
        sphere_radius,
        cell_lengths: len,
        removed,
        rebonded,
        bonds: b[1] + b[2],
    })
}
