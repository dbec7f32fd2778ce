//! LipJaw: a biomechanical model of the lips and jaw.
//!
//! A nonlinear finite-element face (8-node hexahedra, Q1/P0 mixed formulation, Mooney–Rivlin
//! tissue with a transversely isotropic muscle term for the orbicularis oris) coupled to a rigid,
//! muscle-driven mandible, with lip–teeth and lip–lip contact, integrated implicitly in time.
//! Everything is SI internally; lip metrics are reported in mm and mm².
//!
//! Layers, from the bottom up:
//! - [`mesh`]: hexahedral meshes, element/node sets, quality, VTU output.
//! - [`material`]: constitutive laws (energy, stress, tangent) with their parameters.
//! - [`fem`]: the hex8 Q1/P0 element, sparse assembly, linear solves, time integration.
//! - [`contact`]: deformable–rigid and deformable–deformable contact on `parry3d-f64`.
//! - [`rigid`]: the interface through which rigid bodies (the mandible) couple to the face.
//! - [`jaw`]: the mandible, its joint path, occlusal stops and line muscles.
//! - [`anatomy`], [`face`]: the procedural face–lip anatomy and its mesh, sets and fibres.
//! - [`metrics`]: lip protrusion and the frontal lip opening.
//! - [`scene`]: experiments as data; [`simulation`]: a scene built and stepped.
#![warn(missing_docs)]

pub mod anatomy;
pub mod config;
pub mod contact;
pub mod face;
pub mod fem;
pub mod findings;
pub mod jaw;
pub mod material;
pub mod mesh;
pub mod metrics;
pub mod paper;
pub mod rigid;
pub mod runner;
pub mod scene;
pub mod simulation;

/// The exact math crates LipJaw is built on.
pub use faer;
pub use nalgebra;
pub use parry3d_f64;

/// A 3-vector in metres (SI) unless a name says otherwise.
pub type Vec3 = nalgebra::Vector3<f64>;
/// A 3×3 matrix.
pub type Mat3 = nalgebra::Matrix3<f64>;

/// Coordinate convention used throughout: x lateral (subject's left is +x), y up, z anterior
/// (forward, the direction of protrusion). The frontal plane is x–y; the sagittal plane is y–z.
pub mod axes {
    /// Lateral axis index.
    pub const LATERAL: usize = 0;
    /// Vertical axis index.
    pub const VERTICAL: usize = 1;
    /// Anterior (protrusion) axis index.
    pub const ANTERIOR: usize = 2;
}
