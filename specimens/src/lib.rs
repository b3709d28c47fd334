//! # specimens — bondlab's assembly solver
//!
//! Balls in a box, contacts between them driven by any [`contact_api::ContactModel`], and the
//! machinery of a PFC-style cycle: broad phase with a Verlet skin, leapfrog integration with
//! local damping, automatic timestep, periodic strain-controlled domain, servo, measurements,
//! genesis of the brick specimen, checkpoints and VTK output.
//!
//! Conventions (docs/conventions.md): SI units; **tension positive** for contact forces and stresses;
//! contact normal from end 1 to end 2 (ball ids `i < j`); the force a contact reports acts on
//! end 1 (ball `i`), ball `j` gets the opposite.
//!
//! ## Layout
//! Two engines, each in its own room, and the application over them.
//!
//! **The ball engine**, [`balls`] (data flows down the table, once per cycle):
//!
//! | module | what |
//! |---|---|
//! | [`balls::body`] | [`Balls`] in struct-of-arrays storage, per-component [`Fixity`] |
//! | [`balls::domain`] | [`Domain`]: box, per-axis [`Boundary`], strain rate, minimum image |
//! | [`balls::broadphase`] | linked-cell list, deterministic pair order |
//! | [`balls::contact`] | [`ContactSet<M>`] (pairs, frames, models, states, outputs), [`ContactTemplate`], the force kernel specialised by the laws' requirements; [`balls::contact::wall`]: ball–facet contacts [`WallContactSet<M>`] |
//! | [`balls::wall`] | [`Wall`]: kinematic planar walls (triangular facets, prescribed velocity, closest point) |
//! | [`balls::cycle`] | law of motion, local damping, stable timestep |
//! | [`balls::solver`] | [`Solver<M>`]: cycle, run/solve with callbacks, calm, model replacement |
//! | [`balls::measure`] | cell and sphere stress, porosity, coordination, contact energies, [`Servo`] |
//! | [`balls::checkpoint`] | versioned, atomic save/restore (bit-identical continuation) |
//! | [`balls::history`] | cell histories to CSV |
//! | [`balls::vtk`] | VTU/PVD writers for ParaView and a minimal reader |
//!
//! Its modules are re-exported at the crate root under their own names (`specimens::solver`).
//!
//! **The rigid-block engine**: [`geometry`] (convex polyhedra, tet mesh, Laguerre cells,
//! cylinder trim, face contacts, polyhedral VTU) and [`blocks`] (quaternion bodies, face contacts
//! for any model, block stress, density scaling, cylinder squeeze, patch test, the hole).
//!
//! **Builders and the application**:
//!
//! | module | what |
//! |---|---|
//! | [`genesis`] | overlapping placement and the brick genesis |
//! | [`bonding`] | the bonding variants (soft-bond, per-contact strength draws) |
//! | [`packing`] | benchmark CSV packings |
//! | [`lab`] | the brick lab tests (`tt`, `tt2`, `ucs`, `ucs2`, `triax`), their files and reports |
//! | [`scene`] | scenes in TOML (genesis parameters and steps) and their runner |
//! | [`bench`](mod@bench) | timing of the stepping loop (ns per contact-step, peak memory) |
//!
//! ## Determinism
//! Per-contact work runs in parallel into per-contact slots; each ball then gathers its
//! contacts in increasing contact order; float sums are sequential (only `min`/`max` are
//! reduced in parallel). Results are bit-identical for any number of rayon threads.
//!
//! ## Example
//! Two overlapping balls with a linear law in a periodic box, cycled until they separate:
//!
//! ```
//! use models::Linear;
//! use nalgebra::Vector3;
//! use specimens::{Balls, ContactTemplate, Domain, Solver, SolverParams};
//!
//! let mut balls = Balls::new();
//! balls.add(Vector3::zeros(), 1e-3, 2000.0)?;
//! balls.add(Vector3::new(1.99e-3, 0.0, 0.0), 1e-3, 2000.0)?;
//! let domain = Domain::periodic(Vector3::repeat(-0.01), Vector3::repeat(0.01))?;
//! let law = ContactTemplate::new(Linear { kn: 1e5, ks: 4e4, fric: 0.5, ..Default::default() });
//! let mut s = Solver::new(balls, domain, law, SolverParams::default())?;
//! // 10 µm of overlap: 1 N of compression pushes ball 0 along −x.
//! assert!((s.balls().force()[0].x + 1.0).abs() < 1e-9);
//! assert!(s.cell_stress()[(0, 0)] < 0.0);
//! s.cycle(200)?;
//! assert!(s.balls().vel()[0].x < 0.0 && s.balls().vel()[1].x > 0.0);
//! # Ok::<(), specimens::SpecimenError>(())
//! ```

#![deny(missing_docs)]

pub mod balls;
pub mod error;

// The ball engine's modules at the crate root too, where scenes, lab tests and users have
// always named them (`specimens::solver::Solver`).
#[doc(no_inline)]
pub use balls::{
    body, broadphase, checkpoint, contact, cycle, domain, energy, guard, history, measure, solver,
    vtk, wall,
};

pub use body::{Balls, Fixity};
pub use broadphase::{BroadPhase, Pair};
pub use domain::{Boundary, Domain};
pub use error::{Result, SpecimenError};

pub use wall::{ClosestPoint, FacetRegion, Wall};

pub use contact::wall::{WallContactOutput, WallContactSet};
pub use contact::{ContactOutput, ContactSet, ContactTemplate};
pub use solver::{PhaseTimes, RunOptions, RunReport, Solver, SolverParams, StopReason, Timestep};
pub mod blocks;
pub mod genesis;
pub mod geometry;
pub mod packing;

pub use genesis::{
    BrickParams, GenesisPhase, GenesisReport, bond_all, brick_genesis, brick_genesis_observed,
    brick_genesis_until, brick_genesis_with, distribute,
};
pub mod bench;
pub mod bonding;
pub mod extremes;
pub mod lab;
pub mod scene;
#[cfg(test)]
mod test_packing;
pub use measure::{Servo, ServoStatus};

/// The environment variable that makes every wall time written to an output file 0
/// ([`wall_seconds`]): set it to `zero` so that two runs of a scene, on any number of
/// processes or threads, can be compared file by file, byte for byte.
pub const WALL_TIMES_ENV: &str = "BONDLAB_WALL_TIMES";

/// Seconds since `since` (wall clock), or 0 when [`WALL_TIMES_ENV`] is `zero`. Every wall
/// time that reaches a file goes through here; the numbers of a run never depend on it.
pub fn wall_seconds(since: std::time::Instant) -> f64 {
    static ZERO: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    if *ZERO.get_or_init(|| std::env::var(WALL_TIMES_ENV).is_ok_and(|v| v == "zero")) {
        0.0
    } else {
        since.elapsed().as_secs_f64()
    }
}
