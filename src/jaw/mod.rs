//! The mandible: a sagittal-plane rigid body on the TMJ path with occlusal stops (molars and
//! incisors) and line muscles.
//!
//! - [`path`]: the articular-eminence path of the condyle (a cubic; exact by construction).
//! - [`mandible`]: the rigid body, q = (s, θ), implementing [`crate::rigid::RigidBodyDofs`].
//! - [`muscle`]: the nine bilateral Hill-type line muscles and their attachments.
//! - [`integrator`]: a standalone backward-Euler integrator for the jaw alone (tests, tools).

pub mod integrator;
pub mod mandible;
pub mod muscle;
pub mod path;

pub use integrator::{BackwardEuler, IntegratorError, RigidState};
pub use mandible::{DOF_S, DOF_THETA, IncisalFace, JawParams, Mandible};
pub use muscle::{ATTACHMENTS, Attachment, HillParams, LineMuscle};
pub use path::EminencePath;
