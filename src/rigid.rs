//! How a rigid body with generalised coordinates couples to the finite-element system.
//!
//! Face nodes attached to a rigid body are slave nodes: their positions are x = φ(q, X) with q the
//! body's generalised coordinates and X the node's rest position. They are eliminated from the
//! system; q joins the unknowns. The integrator needs φ, its first and second derivatives (for the
//! coupled tangent Gᵀ K G + Σ f·∂²φ/∂q²), the body's generalised mass matrix, and the generalised
//! forces the body feels from everything that is not the face (gravity, muscles, joint stops,
//! damping) with their derivatives.

use crate::Vec3;

/// A rigid body described by `n_dofs()` generalised coordinates.
///
/// Sign convention: [`RigidBodyDofs::applied_forces`] returns the generalised *applied* force Q
/// (it enters the momentum balance as M q̈ = Q + Q_face), with `dq` = ∂Q/∂q and `dqdot` = ∂Q/∂q̇
/// (both n×n, row-major: entry (a, b) at a·n + b).
pub trait RigidBodyDofs: Send {
    /// Number of generalised coordinates.
    fn n_dofs(&self) -> usize;
    /// Generalised coordinates at rest (the reference configuration, where φ(q_rest, X) = X).
    fn rest_coordinates(&self) -> Vec<f64>;
    /// Maps a body-fixed point, given by its rest position `x_rest`, to its world position at `q`.
    /// Fills `jac[a]` = ∂x/∂q_a (length n) and `hess[a*n+b]` = ∂²x/∂q_a∂q_b (length n²).
    fn map_point(&self, q: &[f64], x_rest: &Vec3, jac: &mut [Vec3], hess: &mut [Vec3]) -> Vec3;
    /// Generalised mass matrix M(q), n×n row-major.
    fn mass_matrix(&self, q: &[f64], out: &mut [f64]);
    /// Generalised applied force Q(q, q̇, t) and its derivatives (see the trait docs).
    fn applied_forces(
        &self,
        q: &[f64],
        qdot: &[f64],
        t: f64,
        force: &mut [f64],
        dq: &mut [f64],
        dqdot: &mut [f64],
    );
    /// Sets the body's inputs (for the mandible: the nine jaw-muscle activations in
    /// [`crate::scene::JawMuscle::ALL`] order). Bodies without inputs ignore it.
    fn set_inputs(&mut self, _inputs: &[f64]) {}
}
