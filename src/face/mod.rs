//! The procedural face–lip model: a hexahedral face patch wrapped around the dental arch, with
//! element rings running concentrically around the lip opening, three tissue layers, the
//! orbicularis-oris element sets, fibre directions, boundary conditions and the rigid teeth.

mod fibres;
mod generator;
mod quality;

pub use fibres::{canonical_oo_loop, fibre_directions};
pub use generator::{
    FaceModel, LevelSpec, MIN_SCALED_JACOBIAN, NodeRole, Surface, build_face, build_face_part,
};
pub use quality::{MeshReport, scaled_jacobian};
