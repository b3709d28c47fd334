//! Rigid-block dynamics: convex blocks from [`crate::geometry`] as rigid bodies, their fixed
//! face contacts driven by any [`BlockModel`] (a [`contact_api::ContactModel`] that can read
//! block stresses), block stress for the spring network's Poisson correction, and the
//! docs/protocols.md §3 cylinder squeeze and the lattice patch test.
//!
//! Conventions (docs/conventions.md): SI or consistent model units; **tension positive** for contact
//! forces and stresses; contact normal from end 1 (block `i`) to end 2 (block `j`); the
//! model's force acts on end 1 at the contact point, block `j` gets the opposite; `du` is the
//! motion of end 2 relative to end 1 at the contact point, in frame components.
//!
//! Layout (one concept per file):
//! * [`body`]: [`RigidBlocks`] (SoA: centroid, quaternion, velocity, spin, angular momentum,
//!   physical and inertial mass/inertia, fixity, applied loads, block stress);
//! * [`motion`]: the law of motion (leapfrog, angular-momentum rotation, local damping);
//! * [`scaling`]: [`BlockTimestep`] — fixed, automatic, density scaling (formulas there);
//! * [`context`]: [`BlockModel`], how a model builds its per-step context from block stresses;
//! * [`contacts`]: [`BlockContacts<M>`] (frames, kinematics, model step, gather, stress);
//! * [`assembly`]: [`BlockAssembly<M>`] and [`BlockParams`]: the cycle;
//! * [`lab`]: [`lab::cylinder_squeeze`] (docs/protocols.md §3) with its stress–strain history;
//! * [`patch`]: [`patch::patch_test`], the uniform-strain lattice check (issue 7 item 6);
//! * [`boundary`]: stress boundary conditions (facet tractions counted in the block stress,
//!   roller faces);
//! * [`hole`]: [`hole::hole_test`] (docs/protocols.md §4) and the plane-strain Kirsch reference;
//! * [`output`]: [`output::assembly_vtu`], blocks at their current pose with displacement;
//! * [`scene`], [`scene_run`]: block scenes in TOML ([`scene::load`],
//!   [`scene::run_block_scene`]) and their result rows;
//! * [`checkpoint`]: versioned, atomic save/restore of a [`BlockAssembly`];
//! * [`verify`]: the block rows of `bondlab verify` ([`verify::run`]);
//! * [`prestress`]: [`BlockAssembly::install_stress`], initial contact forces from a stress
//!   tensor (spring part = total − Poisson part).

#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "`!(x > 0.0)` is deliberate: it also rejects NaN"
)]
#![allow(
    clippy::needless_range_loop,
    reason = "struct-of-arrays loops index several parallel vectors by the same block index"
)]

pub mod assembly;
pub mod body;
pub mod boundary;
pub mod checkpoint;
pub mod contacts;
pub mod context;
pub mod energy;
pub mod error;
pub mod hole;
pub mod lab;
pub mod motion;
pub mod output;
pub mod patch;
pub mod prestress;
pub mod scaling;
pub mod scene;
pub mod scene_run;
pub mod verify;

pub use assembly::{BlockAssembly, BlockParams};
pub use body::RigidBlocks;
pub use contacts::{BlockContacts, ContactLoad};
pub use context::BlockModel;
pub use error::{BlockError, BlockResult};
pub use scaling::BlockTimestep;
