//! LipJaw's FMI 2.0 co-simulation layer, built as the cdylib `LipJaw.so` of the FMU.
//!
//! Three layers, outside in:
//! - [`ffi`]: the 34 exported `fmi2*` functions, a thin shell (null checks, panics caught,
//!   status mapping) around
//! - [`sequence`]: the one table of legal calls per state, and
//! - [`instance`]: the safe [`Instance`] holding the variable values and, after initialisation,
//!   the [`lipjaw::simulation::Simulation`]. No C types below the shell, no process-global
//!   mutable state: instances are independent.
//!
//! The variables, GUID and start values come from `lipjaw-model-description`'s table, the same
//! one modelDescription.xml is written from.
// The crate must be called LipJaw: FMI requires the library to be named after the model.
#![allow(non_snake_case)]
#![warn(missing_docs)]

pub mod ffi;
pub mod instance;
pub mod sequence;

pub use instance::{Category, FmuState, Instance, Logger, Status, resource_path};
pub use sequence::{Call, State};
