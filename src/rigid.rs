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
    /// The penetrations (m, positive inside) of the body's contact-like penalty stops at `q`
    /// (the jaw's occlusal stops; its joint limits are not contacts and are left out), by name:
    /// the step acceptance bounds them like the contacts' (`SolverSettings::max_penetration`
    /// and `max_penetration_increase`), so a linearly implicit step that runs into a stop it did
    /// not see at its start is iterated or halved. Bodies without stops return none.
    fn stop_penetrations(&self, _q: &[f64]) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
}

/// Most generalised coordinates a body may have (the engine's limit, `fem::MAX_BODY_DOFS`).
pub const MAX_DOFS: usize = 8;

/// The inertia term's configuration derivative T = ∂M/∂q · v, T_ab = Σ_c ∂M_ac/∂q_b · v_c (n×n
/// row-major into `out`), by central differences of [`RigidBodyDofs::mass_matrix`] (n is tiny).
/// A backward-Euler tangent needs it with v the step's acceleration (or velocity change); it is
/// not symmetric. No allocation: `n` ≤ [`MAX_DOFS`].
pub fn mass_derivative_product(body: &dyn RigidBodyDofs, q: &[f64], v: &[f64], out: &mut [f64]) {
    let n = q.len();
    assert!(n <= MAX_DOFS && v.len() == n && out.len() >= n * n);
    let mut qp = [0.0; MAX_DOFS];
    let mut mp = [0.0; MAX_DOFS * MAX_DOFS];
    let mut mq = [0.0; MAX_DOFS * MAX_DOFS];
    for b in 0..n {
        let eps = 1e-7 * (1.0 + q[b].abs());
        qp[..n].copy_from_slice(q);
        qp[b] += eps;
        body.mass_matrix(&qp[..n], &mut mp[..n * n]);
        qp[b] -= 2.0 * eps;
        body.mass_matrix(&qp[..n], &mut mq[..n * n]);
        for a in 0..n {
            out[a * n + b] = (0..n)
                .map(|c| (mp[a * n + c] - mq[a * n + c]) / (2.0 * eps) * v[c])
                .sum::<f64>();
        }
    }
}

/// A body whose own inertia and applied forces are scaled by `scale` (kinematics unchanged).
///
/// The half model (a symmetry plane at x = 0) keeps the x ≥ 0 half of the face, which carries
/// half the face's generalised forces and tangent on a sagittal body; with `scale` = ½ the body's
/// mass matrix, gravity, muscle pair forces, joint and occlusal stops, frame damping and quadratic
/// velocity forces are all halved with it, so the half system's equations are exactly half the
/// symmetric full system's (×½ is exact in floating point).
pub struct ScaledBody {
    inner: Box<dyn RigidBodyDofs>,
    scale: f64,
}

impl ScaledBody {
    /// `inner` with its mass and applied forces times `scale`.
    pub fn new(inner: Box<dyn RigidBodyDofs>, scale: f64) -> Self {
        Self { inner, scale }
    }
}

impl RigidBodyDofs for ScaledBody {
    fn n_dofs(&self) -> usize {
        self.inner.n_dofs()
    }
    fn rest_coordinates(&self) -> Vec<f64> {
        self.inner.rest_coordinates()
    }
    fn map_point(&self, q: &[f64], x_rest: &Vec3, jac: &mut [Vec3], hess: &mut [Vec3]) -> Vec3 {
        self.inner.map_point(q, x_rest, jac, hess)
    }
    fn mass_matrix(&self, q: &[f64], out: &mut [f64]) {
        self.inner.mass_matrix(q, out);
        out.iter_mut().for_each(|v| *v *= self.scale);
    }
    fn applied_forces(
        &self,
        q: &[f64],
        qdot: &[f64],
        t: f64,
        force: &mut [f64],
        dq: &mut [f64],
        dqdot: &mut [f64],
    ) {
        self.inner.applied_forces(q, qdot, t, force, dq, dqdot);
        for v in force
            .iter_mut()
            .chain(dq.iter_mut())
            .chain(dqdot.iter_mut())
        {
            *v *= self.scale;
        }
    }
    fn stop_penetrations(&self, q: &[f64]) -> Vec<(&'static str, f64)> {
        self.inner.stop_penetrations(q)
    }
    fn set_inputs(&mut self, inputs: &[f64]) {
        self.inner.set_inputs(inputs);
    }
}
