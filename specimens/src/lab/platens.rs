//! The `ucs` platens of docs/protocols.md §1.4: two kinematic planar walls, top and bottom, 1.25×
//! larger than the specimen, moving toward each other at ½·ε̇·Lz0 each. Their ball–wall
//! contacts come from the ball–ball template (soft-bond, unbonded, the same E*, κ*, fric).
//!
//! ## Seating: specimen ends ground flat ([`Seating::GroundFlat`], the default)
//! After periodic → stop the ends of the brick are rough: the balls that held the periodic
//! contacts stick out by up to a diameter. A platen placed touching the outermost ball bears on
//! a few balls only, and the run measures the bedding of those balls instead of the specimen
//! (resolution 5: peak −2.7 MPa and E 4 GPa, against −27 MPa and 24 GPa for `ucs2`; the
//! post-peak stop fires on a local end failure). A lab grinds the ends flat; bondlab does the
//! same in one step:
//! * the platens are placed at the brick's **former periodic z faces**, `z = centre ± Lz/2` of
//!   the periodic cell at the switch, so Lz0 = the periodic cell height: the same surfaces the
//!   `tt` grips and the `ucs2` boundary balls represent;
//! * the ball–platen contacts are made **stress-free**: soft-bond unbonded in incremental
//!   normal mode (`sb_mode = 1`), so a ball that already overlaps the platen plane starts at
//!   zero force and carries load only as the platen advances (`Fn ← Fn + kn·A·Δun`, then
//!   `Fn ≤ 0`: compression only, friction-limited shear and moments).
//!
//! [`Seating::Touching`] (platens touching the outermost ball surfaces, absolute normal mode)
//! is the first attempt, kept as an option for comparison.
//!
//! ## Platen friction
//! The example (docs/protocols.md §1.4) gives the ball–platen contacts the bonds' fric (0.5): rough platens, whose
//! friction holds the specimen ends laterally (end restraint, as a dry steel platen in a lab).
//! [`install`] takes another coefficient μ ≥ 0 on request (`LabParams::platen_friction`, scene
//! key `platen_friction`): 0 is a lubricated platen (no shear force, the twisting limit
//! `λt·(2/3)·μ·|Fn|·R̄` vanishes with it; the bending limit `λb·|Fn|·R̄/4` does not depend on
//! μ and stays). `LabParams::platen_bmul` and `platen_tmul` (scene keys of the same names)
//! scale the two limits through the platen contacts' `sb_bmul` and `sb_tmul`: 0 and 0 leave
//! the platens no moment on a ball at all, which measures what the moment limits do at the
//! ends (docs/fidelity.md §1).
//!
//! ## Measures
//! Axial strain from the platens, `e_zz = (s − Lz0)/Lz0` with `s` the current platen
//! separation (negative in compression). The mean platen stress
//! `σ_p = ½(F_bottom,z − F_top,z)/A` (tension positive) with `A = Lx·Ly` of the periodic cell is
//! the force through every cross-section spread over the whole cell section; the sphere's
//! σ_zz (the core) is higher by about the area fraction the loose cut lateral faces do not
//! carry (resolution 5: σ_p ≈ 0.74 σ_sphere in the elastic stage, tested). `ucs` reports the
//! sphere's σ_zz, as every other test.

use super::setup::BrickSetup;
use crate::error::{Result, invalid};
use crate::solver::Solver;
use crate::wall::Wall;
use contact_api::{ContactGeometry, ContactModel, PropertyValue};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// How the `ucs` platens meet the specimen ends (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Seating {
    /// Ends ground flat: platens at the former periodic z faces, contacts stress-free
    /// (incremental normal mode). Lz0 = the periodic cell height.
    #[default]
    GroundFlat,
    /// Platens touching the rough cut ends (the plane through the highest ball top and the
    /// lowest ball bottom), contacts in absolute normal mode. Lz0 = that distance.
    Touching,
}

/// Lateral size of the platens relative to the specimen's cross-section (docs/protocols.md §1.4: 1.25×).
pub const PLATEN_SIZE: f64 = 1.25;

/// The two platens of a `ucs` run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Platens {
    /// Wall index of the top platen (normal −z, moving down).
    pub top: usize,
    /// Wall index of the bottom platen (normal +z, moving up).
    pub bottom: usize,
    /// Initial platen separation Lz0 (m).
    pub lz0: f64,
    /// Specimen cross-section `Lx·Ly` of the periodic cell (m²).
    pub area: f64,
    /// Friction coefficient μ of the ball–platen contacts (-).
    pub friction: f64,
}

impl Platens {
    /// Axial strain from the platens, `(s − Lz0)/Lz0` (-, extension positive).
    pub fn strain<M: ContactModel>(&self, s: &Solver<M>) -> f64 {
        let w = s.walls();
        let moved = w[self.top].translation().z - w[self.bottom].translation().z;
        moved / self.lz0
    }

    /// Mean axial stress on the platens `½(F_bottom,z − F_top,z)/A` (Pa, tension positive),
    /// from the forces the balls exert on them at the last step.
    pub fn stress<M: ContactModel>(&self, s: &Solver<M>) -> Result<f64> {
        let top = s.wall_force(self.top)?.z;
        let bottom = s.wall_force(self.bottom)?.z;
        Ok(0.5 * (bottom - top) / self.area)
    }
}

/// Adds the two platens of docs/protocols.md §1.4 `ucs` to a prepared free brick `s` and sets them
/// moving toward each other at `½·rate·Lz0` each (`rate` > 0, 1/s). Their contacts use the
/// solver's ball–ball template with `sb_mode` set by `seating` (an error naming the model when
/// it has no `sb_mode`, i.e. is not soft-bond) and, with `friction = Some(μ)` (finite, ≥ 0, an
/// error naming `platen_friction` otherwise), `fric = μ`; `None` keeps the template's `fric`.
/// `moment_mul = [λb, λt]` (each finite, ≥ 0, -) sets the platen contacts' `sb_bmul` and
/// `sb_tmul`, the multipliers of the unbonded bending limit `λb·|Fn|·R̄/4` and twisting limit
/// `λt·(2/3)·μ·|Fn|·R̄`; `None` keeps the template's (1).
pub fn install<M: ContactModel>(
    s: &mut Solver<M>,
    setup: &BrickSetup,
    rate: f64,
    seating: Seating,
    friction: Option<f64>,
    moment_mul: [Option<f64>; 2],
) -> Result<Platens> {
    crate::error::check_range("ucs strain rate (1/s)", rate, 1e-12, 1e6, "(0, 1e6]")?;
    if let Some(mu) = friction {
        crate::error::check_range("platen_friction", mu, 0.0, f64::MAX, "finite, >= 0")?;
    }
    for (key, m) in ["platen_bmul", "platen_tmul"].iter().zip(moment_mul) {
        if let Some(m) = m {
            crate::error::check_range(key, m, 0.0, f64::MAX, "finite, >= 0")?;
        }
    }
    let c = setup.sphere_centre;
    let l = setup.cell_lengths;
    let (z_bottom, z_top, mode) = match seating {
        Seating::GroundFlat => (c.z - 0.5 * l.z, c.z + 0.5 * l.z, 1.0),
        Seating::Touching => {
            let (pos, r) = (s.balls().pos(), s.balls().radius());
            let hi = pos
                .iter()
                .zip(r)
                .map(|(x, r)| x.z + r)
                .fold(f64::NEG_INFINITY, f64::max);
            let lo = pos
                .iter()
                .zip(r)
                .map(|(x, r)| x.z - r)
                .fold(f64::INFINITY, f64::min);
            (lo, hi, 0.0)
        }
    };
    let mut t = s.template().clone();
    t.model
        .set_property("sb_mode", &PropertyValue::Scalar(mode))
        .map_err(|e| {
            invalid(
                "ucs platen contact model",
                format!("`{}` ({e})", M::NAME),
                "a model with the `sb_mode` normal update (softbond)",
            )
        })?;
    if let Some(mu) = friction {
        t.model.set_property("fric", &PropertyValue::Scalar(mu))?;
    }
    // The unbonded bending and twisting limits scale with sb_bmul and sb_tmul; 0 turns the
    // platen's moment on a ball off (a study knob, lab keys platen_bmul, platen_tmul).
    for (key, m) in ["sb_bmul", "sb_tmul"].iter().zip(moment_mul) {
        if let Some(m) = m {
            t.model.set_property(key, &PropertyValue::Scalar(m))?;
        }
    }
    let probe = ContactGeometry::ball_facet(1.0);
    let friction = t
        .model
        .property(&M::State::default(), &probe, "fric")?
        .as_scalar()
        .ok_or_else(|| invalid("ucs platen `fric`", "not a number", "a scalar property"))?;
    let half = [0.5 * PLATEN_SIZE * l.x, 0.5 * PLATEN_SIZE * l.y];
    let at = |z: f64| Vector3::new(c.x, c.y, z);
    let bottom = s.add_wall(
        Wall::rectangle("platen-bottom", at(z_bottom), Vector3::z(), half)?,
        t.clone(),
    )?;
    let top = s.add_wall(
        Wall::rectangle("platen-top", at(z_top), -Vector3::z(), half)?,
        t,
    )?;
    let lz0 = z_top - z_bottom;
    let v = 0.5 * rate * lz0;
    s.set_wall_velocity(top, Vector3::new(0.0, 0.0, -v))?;
    s.set_wall_velocity(bottom, Vector3::new(0.0, 0.0, v))?;
    Ok(Platens {
        top,
        bottom,
        lz0,
        area: l.x * l.y,
        friction,
    })
}
