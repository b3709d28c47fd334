//! Rigid-block geometry: convex polyhedra with tagged faces, block generators (a jittered Kuhn
//! tetrahedral mesh of a box, a random ball packing and its Laguerre tessellation), trimming to a
//! faceted cylinder, face-adjacency contacts, and a polyhedral VTU writer.
//!
//! Units are model units (m in SI runs). Face normals point out of their block; a contact normal
//! points from block `i` to block `j`. The contact length `h` follows decisions.md: the
//! seed-to-seed distance projected on the normal for blocks built from seeds (Laguerre), the
//! centroid-to-centroid distance projected on the normal otherwise.
//!
//! Every generator is deterministic given its seed.

#![deny(missing_docs)]
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "`!(x > 0.0)` is deliberate: it also rejects NaN"
)]

pub mod block;
pub mod contacts;
pub mod error;
pub mod laguerre;
pub mod mass;
pub mod packing;
pub mod plane;
pub mod polyhedron;
pub mod rng;
pub mod specimen;
pub mod tetmesh;
pub mod trim;
pub mod vtu;

pub use block::{Block, BlockSet};
pub use contacts::{BlockContact, ContactOptions, LengthRule, face_contacts};
pub use error::{GeoResult, GeometryError};
pub use mass::MassProperties;
pub use plane::Plane;
pub use polyhedron::{ClipOutcome, ConvexPolyhedron, Face, FaceTag};
