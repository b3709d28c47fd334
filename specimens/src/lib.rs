//! # specimens — bondlab's assembly solver
//!
//! Balls in a box, contacts between them driven by any [`contact_api::ContactModel`], and the
//! machinery of a PFC-style cycle: broad phase with a Verlet skin, leapfrog integration with
//! local damping, automatic timestep, periodic strain-controlled domain, servo, measurements,
//! genesis of the brick specimen, checkpoints and VTK output.
//!
//! Conventions (decisions.md): SI units; **tension positive** for contact forces and stresses;
//! contact normal from end 1 to end 2 (ball ids `i < j`); the force a contact reports acts on
//! end 1 (ball `i`), ball `j` gets the opposite.
//!
//! ## Layout
//! | module | what |
//! |---|---|
//! | [`body`] | [`Balls`] in struct-of-arrays storage, per-component [`Fixity`] |
//! | [`domain`] | [`Domain`]: box, per-axis [`Boundary`], strain rate, minimum image |
//! | [`broadphase`] | linked-cell list, deterministic pair order |
//! | [`contact`] | [`ContactSet<M>`] (pairs, frames, models, states, outputs), [`ContactTemplate`], kernel frame transport; [`contact::wall`]: ball–facet contacts [`WallContactSet<M>`] |
//! | [`wall`] | [`Wall`]: kinematic planar walls (triangular facets, prescribed velocity, closest point) |
//! | [`cycle`] | law of motion, local damping, stable timestep |
//! | [`solver`] | [`Solver<M>`]: cycle, run/solve with callbacks, calm, model replacement |
//! | [`measure`] | cell and sphere stress, porosity, coordination, [`Servo`] |
//! | [`genesis`] | overlapping placement and the §1.1 brick genesis |
//! | [`checkpoint`] | versioned, atomic save/restore (bit-identical continuation) |
//! | [`vtk`] | VTU/PVD writers for ParaView and a minimal reader |
//! | [`packing`] | the shared benchmark CSV packings |
//! | [`bench`](mod@bench) | timing of the stepping loop (ns per contact-step, peak memory) |
//! | [`bonding`] | the §1.2 bonding variants (soft-bond, per-contact strength draws) |
//! | [`history`] | cell histories to CSV |
//! | [`lab`] | the brick lab tests of protocols.md §1.3–1.4 (`tt`, `tt2`, `ucs`, `ucs2`, `triax`), their files and reports |
//! | [`scene`] | scenes in TOML (genesis parameters and steps) and their runner |
//! | [`geometry`] | rigid-block geometry: convex polyhedra, tet mesh, Laguerre cells, cylinder trim, face contacts, polyhedral VTU |
//! | [`blocks`] | rigid-block dynamics: quaternion bodies, face contacts for any model, block stress, density scaling, cylinder squeeze, patch test |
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

pub mod body;
pub mod broadphase;
pub mod checkpoint;
pub mod domain;
pub mod error;

pub use body::{Balls, Fixity};
pub use broadphase::{BroadPhase, Pair};
pub use domain::{Boundary, Domain};
pub use error::{Result, SpecimenError};
pub mod contact;
pub mod cycle;
pub mod solver;
pub mod vtk;
pub mod wall;

pub use wall::{ClosestPoint, FacetRegion, Wall};

pub use contact::wall::{WallContactOutput, WallContactSet};
pub use contact::{ContactOutput, ContactSet, ContactTemplate};
pub use solver::{PhaseTimes, RunOptions, RunReport, Solver, SolverParams, StopReason, Timestep};
pub mod blocks;
pub mod genesis;
pub mod geometry;
pub mod measure;
pub mod packing;

pub use genesis::{
    BrickParams, GenesisPhase, GenesisReport, bond_all, brick_genesis, brick_genesis_observed,
    brick_genesis_with, distribute,
};
pub mod bench;
pub mod bonding;
pub mod history;
pub mod lab;
pub mod scene;
#[cfg(test)]
mod test_packing;
pub use measure::{Servo, ServoStatus};
