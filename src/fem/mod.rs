//! The nonlinear finite-element engine: hex8 Q1/P0 elements, sparse assembly, linear solves and
//! implicit time integration.

pub mod contributor;
pub use contributor::{ForceContributor, GradientSink};
pub mod hex8;
