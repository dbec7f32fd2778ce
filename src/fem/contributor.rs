//! The interface through which contact (and any other nodal potential) adds forces and stiffness
//! to the global system.
//!
//! Contributors work on *nodes* of the global node array. Rigid surfaces are represented by nodes
//! that belong to no element and are constrained (fixed to the skull, or attached to the mandible
//! as slave nodes): the engine maps what a contributor writes on them onto the unknowns that
//! drive them, so contact against a moving jaw couples to the jaw with no special code.

use super::error::StepError;
use crate::{Mat3, Vec3};

/// Receives the gradient and Hessian of a contributor's potential.
pub trait GradientSink {
    /// Adds ∂E/∂x_node (N) for one node.
    fn add_gradient(&mut self, node: usize, g: Vec3);
    /// Adds the 3×3 block ∂²E/∂x_i∂x_j (N/m). Blocks with i == j are always accepted; blocks with
    /// i ≠ j must belong to a pair declared in [`ForceContributor::coupling_pairs`], otherwise
    /// they are dropped (and counted by the engine).
    fn add_hessian(&mut self, i: usize, j: usize, h: &Mat3);
}

/// A potential E(x) on nodes (penalty contact, springs…) added to the internal energy.
pub trait ForceContributor: Send {
    /// Every node pair (i, j), i ≠ j, whose Hessian block this contributor may ever write. Called
    /// once, when the sparsity pattern is built; both (i, j) and (j, i) are implied.
    fn coupling_pairs(&self, out: &mut Vec<(usize, usize)>);
    /// Adds ∂E/∂x and ∂²E/∂x² at the current node positions `x` (world, m); returns E (J).
    fn add_contributions(&mut self, x: &[Vec3], sink: &mut dyn GradientSink) -> f64;
    /// Called once when a time step (or a static load step) is accepted, with the accepted
    /// positions: update multipliers, active sets, bounding-volume trees.
    fn accept_step(&mut self, x: &[Vec3]);
    /// Internal state that must be saved for rollback and FMU state (multipliers…).
    fn state(&self) -> Vec<f64>;
    /// Restores what [`ForceContributor::state`] returned.
    fn set_state(&mut self, state: &[f64]);
    /// Largest penetration (m, ≥ 0) at positions `x`.
    fn max_penetration(&self, x: &[Vec3]) -> f64;
    /// Penetration (m, ≥ 0) of each contact point at positions `x`, in a fixed order (the
    /// per-node increase bound compares two calls entry by entry). Default: the largest alone.
    fn penetrations(&self, x: &[Vec3]) -> Vec<f64> {
        vec![self.max_penetration(x)]
    }
    /// A short name for logs and counters.
    fn name(&self) -> &str;
}

/// The acceptance check of a step on contact: `Err` when a contributor's penetration at `x`
/// exceeds `bound` (m), or when one of its contact points is more than `increase` (m) deeper than
/// at the step's start (`start`: [`ForceContributor::penetrations`] at the start, one entry per
/// contributor; empty when not checked), so the step is rejected and halved.
pub(crate) fn check_penetration(
    contributors: &[Box<dyn ForceContributor>],
    x: &[Vec3],
    bound: f64,
    start: &[Vec<f64>],
    increase: f64,
) -> Result<(), StepError> {
    if bound == f64::INFINITY && start.is_empty() {
        return Ok(());
    }
    for (k, c) in contributors.iter().enumerate() {
        let now = c.penetrations(x);
        let depth = if now.iter().any(|d| d.is_nan()) {
            f64::NAN
        } else {
            now.iter().copied().fold(0.0, f64::max)
        };
        if depth > bound || depth.is_nan() {
            return Err(StepError::Penetration {
                contributor: c.name().to_string(),
                depth,
            });
        }
        if let Some(before) = start.get(k)
            && let Some((&from, &to)) = before
                .iter()
                .zip(&now)
                .filter(|&(&b, &a)| a - b > increase)
                .max_by(|p, q| (p.1 - p.0).total_cmp(&(q.1 - q.0)))
        {
            return Err(StepError::PenetrationIncrease {
                contributor: c.name().to_string(),
                from,
                to,
            });
        }
    }
    Ok(())
}

/// The same bounds on the rigid bodies' own stops ([`crate::rigid::RigidBodyDofs::stop_penetrations`]):
/// `now` and `start` the stops' penetrations at the trial and at the step's start, in the same
/// order.
pub(crate) fn check_stops(
    now: &[(&'static str, f64)],
    start: &[(&'static str, f64)],
    bound: f64,
    increase: f64,
) -> Result<(), StepError> {
    for (k, &(name, depth)) in now.iter().enumerate() {
        if depth > bound || depth.is_nan() {
            return Err(StepError::Penetration {
                contributor: name.to_string(),
                depth,
            });
        }
        if let Some(&(_, from)) = start.get(k)
            && depth - from.max(0.0) > increase
        {
            return Err(StepError::PenetrationIncrease {
                contributor: name.to_string(),
                from: from.max(0.0),
                to: depth,
            });
        }
    }
    Ok(())
}
