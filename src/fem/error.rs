//! Typed errors of model construction and stepping. Every error names what is wrong: the element,
//! node, parameter or stage.

use super::linsolve::LinearSolveError;
use crate::material::MaterialError;

/// Why a [`super::Model`] could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelError {
    /// An element references a node that does not exist.
    NodeIndex {
        /// Element index.
        element: usize,
        /// The bad node index.
        node: usize,
    },
    /// An element is inverted, degenerate or not finite in the reference configuration.
    BadElement {
        /// Element index.
        element: usize,
        /// What is wrong.
        reason: String,
    },
    /// A material constant of an element is invalid.
    Material {
        /// Element index.
        element: usize,
        /// The parameter and its value.
        error: MaterialError,
    },
    /// A model-level parameter is invalid (density, damping, gravity, activation index…).
    Parameter {
        /// Name of the parameter.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A node's constraint is invalid (unknown body, non-finite position…).
    Constraint {
        /// Node index.
        node: usize,
        /// What is wrong.
        reason: String,
    },
    /// The sparse analysis failed.
    Linear(LinearSolveError),
}

impl std::fmt::Display for ModelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModelError::NodeIndex { element, node } => {
                write!(f, "element {element} references missing node {node}")
            }
            ModelError::BadElement { element, reason } => write!(f, "element {element}: {reason}"),
            ModelError::Material { element, error } => write!(f, "element {element}: {error}"),
            ModelError::Parameter { name, reason } => write!(f, "parameter {name}: {reason}"),
            ModelError::Constraint { node, reason } => write!(f, "node {node}: {reason}"),
            ModelError::Linear(e) => write!(f, "{e}"),
        }
    }
}
impl std::error::Error for ModelError {}

/// Why a time step or a static solve failed. The model is left at its state before the call.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    /// det F ≤ 0 at a Gauss point of this element (after the deepest sub-step).
    ElementInverted {
        /// Element index.
        element: usize,
        /// The offending det F.
        det_f: f64,
    },
    /// Newton did not reach the tolerance.
    NewtonFailed {
        /// Iterations taken.
        iterations: usize,
        /// Final relative residual ‖R‖/‖R₀‖.
        relative_residual: f64,
    },
    /// A non-finite value appeared (named stage).
    NonFinite {
        /// Where it appeared.
        what: String,
    },
    /// A linearly implicit step ended with a contact penetration beyond
    /// `SolverSettings::max_penetration`.
    Penetration {
        /// The contributor's name.
        contributor: String,
        /// Its penetration (m).
        depth: f64,
    },
    /// A linearly implicit step deepened a contact by more than
    /// `SolverSettings::max_penetration_increase`.
    PenetrationIncrease {
        /// The contributor's name.
        contributor: String,
        /// Its penetration at the step's start (m).
        from: f64,
        /// Its penetration at the step's end (m).
        to: f64,
    },
    /// A step ended with an element volume change |V/V₀ − 1| beyond
    /// `SolverSettings::max_volume_change`.
    VolumeChange {
        /// The element's index.
        element: usize,
        /// Its volume change.
        change: f64,
    },
    /// A step's local error estimate exceeded `SolverSettings::max_step_error`.
    StepErrorEstimate {
        /// The node with the largest estimate.
        node: usize,
        /// Its estimate (m).
        estimate: f64,
    },
    /// The linear system could not be solved.
    Linear(LinearSolveError),
    /// An input (step size, load, activation) is invalid.
    Input {
        /// What is wrong.
        what: String,
    },
}

/// The kind of a [`StepError`], for counting rejected attempts (halvings) by cause.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RejectionCause {
    /// An element inverted.
    Inversion,
    /// Newton did not converge.
    Newton,
    /// A non-finite value appeared.
    NonFinite,
    /// A contact (or a body's stop, e.g. the jaw's occlusal stops) went deeper than
    /// `solver.maxPenetration`.
    Penetration,
    /// A contact (or a body's stop) deepened by more than `solver.maxPenetrationIncrease` in one
    /// step.
    PenetrationIncrease,
    /// An element's volume changed by more than `solver.maxVolumeChange`.
    VolumeChange,
    /// The local error estimate exceeded `solver.maxStepError`.
    StepErrorEstimate,
    /// The linear solve failed.
    LinearSolve,
    /// An input was invalid.
    Input,
}

impl RejectionCause {
    /// Number of causes (the length of a count array indexed by `cause as usize`).
    pub const COUNT: usize = 9;
    /// Every cause, in index order.
    pub const ALL: [RejectionCause; Self::COUNT] = [
        Self::Inversion,
        Self::Newton,
        Self::NonFinite,
        Self::Penetration,
        Self::PenetrationIncrease,
        Self::VolumeChange,
        Self::StepErrorEstimate,
        Self::LinearSolve,
        Self::Input,
    ];

    /// Short name: the solver bound's FMU parameter where there is one.
    pub fn name(self) -> &'static str {
        match self {
            Self::Inversion => "inversion",
            Self::Newton => "Newton",
            Self::NonFinite => "non-finite",
            Self::Penetration => "maxPenetration",
            Self::PenetrationIncrease => "maxPenetrationIncrease",
            Self::VolumeChange => "maxVolumeChange",
            Self::StepErrorEstimate => "maxStepError",
            Self::LinearSolve => "linear solve",
            Self::Input => "input",
        }
    }

    /// The causes with a non-zero count, with their counts, in index order.
    pub fn nonzero(
        counts: &[usize; Self::COUNT],
    ) -> impl Iterator<Item = (RejectionCause, usize)> + '_ {
        Self::ALL
            .into_iter()
            .zip(counts.iter().copied())
            .filter(|&(_, n)| n > 0)
    }

    /// "n name, m name" over the non-zero counts (empty when all are zero).
    pub fn summary(counts: &[usize; Self::COUNT]) -> String {
        Self::nonzero(counts)
            .map(|(c, n)| format!("{n} {}", c.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl StepError {
    /// The kind of this error.
    pub fn cause(&self) -> RejectionCause {
        match self {
            StepError::ElementInverted { .. } => RejectionCause::Inversion,
            StepError::NewtonFailed { .. } => RejectionCause::Newton,
            StepError::NonFinite { .. } => RejectionCause::NonFinite,
            StepError::Penetration { .. } => RejectionCause::Penetration,
            StepError::PenetrationIncrease { .. } => RejectionCause::PenetrationIncrease,
            StepError::VolumeChange { .. } => RejectionCause::VolumeChange,
            StepError::StepErrorEstimate { .. } => RejectionCause::StepErrorEstimate,
            StepError::Linear(_) => RejectionCause::LinearSolve,
            StepError::Input { .. } => RejectionCause::Input,
        }
    }
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepError::ElementInverted { element, det_f } => {
                write!(f, "element {element} inverted (det F = {det_f:e})")
            }
            StepError::NewtonFailed {
                iterations,
                relative_residual,
            } => write!(
                f,
                "Newton did not converge in {iterations} iterations (relative residual {relative_residual:e})"
            ),
            StepError::NonFinite { what } => write!(f, "non-finite value in {what}"),
            StepError::Penetration { contributor, depth } => write!(
                f,
                "contact {contributor} penetrates {:.3} mm (solver.maxPenetration)",
                depth * 1e3
            ),
            StepError::PenetrationIncrease {
                contributor,
                from,
                to,
            } => write!(
                f,
                "contact {contributor} deepens from {:.3} to {:.3} mm in one step \
                 (solver.maxPenetrationIncrease)",
                from * 1e3,
                to * 1e3
            ),
            StepError::VolumeChange { element, change } => write!(
                f,
                "element {element} changes its volume by {:.1} % (solver.maxVolumeChange)",
                change * 1e2
            ),
            StepError::StepErrorEstimate { node, estimate } => write!(
                f,
                "local error estimate {:.3} mm at node {node} (solver.maxStepError)",
                estimate * 1e3
            ),
            StepError::Linear(e) => write!(f, "{e}"),
            StepError::Input { what } => write!(f, "invalid input: {what}"),
        }
    }
}
impl std::error::Error for StepError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cause_sits_at_its_own_index_and_the_summary_names_the_nonzero_ones() {
        for (i, c) in RejectionCause::ALL.iter().enumerate() {
            assert_eq!(*c as usize, i, "{c:?}");
        }
        let mut counts = [0; RejectionCause::COUNT];
        assert_eq!(RejectionCause::summary(&counts), "");
        counts[RejectionCause::PenetrationIncrease as usize] = 7;
        counts[RejectionCause::StepErrorEstimate as usize] = 1;
        assert_eq!(
            RejectionCause::summary(&counts),
            "7 maxPenetrationIncrease, 1 maxStepError"
        );
        let e = StepError::StepErrorEstimate {
            node: 3,
            estimate: 1e-3,
        };
        assert_eq!(e.cause(), RejectionCause::StepErrorEstimate);
    }
}
