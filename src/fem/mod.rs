//! The nonlinear finite-element engine: hex8 Q1/P0 elements, sparse assembly, linear solves and
//! implicit time integration.

pub mod contributor;
pub use contributor::{ForceContributor, GradientSink};
pub mod error;
pub mod hex8;
pub mod integrate;
pub mod linsolve;
pub mod model;
pub mod spectral;
pub use error::{ModelError, RejectionCause, StepError};
pub use model::{
    ElementMaterial, ElementMuscle, Model, ModelSpec, ModelState, NodeConstraint, Regime,
    SavedFactor, StepReport,
};
pub mod bench_cube;
