//! The assembled finite-element model: mesh, per-element materials, node constraints, rigid
//! bodies, force contributors, and the global sparse system.
//!
//! # Unknowns
//! Every free node component is an unknown; per-component Dirichlet nodes contribute only their
//! free components; fixed nodes none. Nodes attached to a rigid body are slave nodes,
//! x = φ(q, X_rest); they are eliminated and the body's generalised coordinates q join the
//! unknowns (after all node unknowns, body by body). Writing G = ∂x/∂u for the map from unknowns to
//! node positions, the reduced residual and tangent are
//!   R = Gᵀ F,   A = Gᵀ K G + Σ_attached F_i · ∂²φ_i/∂q∂q (+ body terms),
//! with F the total nodal force (internal, damping, inertia, contributors, minus external) and K
//! its derivative. Only the lower triangle of A is stored (CSC); its pattern is built once, with an
//! element-entry → value-slot table, and each assembly only refills values.

// Index loops over nodes, Gauss points and components read like the formulas they implement;
// `!(d > 0.0)` deliberately treats NaN as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use super::error::{ModelError, StepError};
use super::hex8::{self, ElementError, ElementGeometry, ElementOutput};
use super::linsolve::{Reuse, SymmetricSolver};
use crate::config::{MassKind, SolverSettings};
use crate::fem::contributor::{ForceContributor, GradientSink};
use crate::material::{FibreState, MuscleMaterial, TissueMaterial};
use crate::mesh::HexMesh;
use crate::rigid::RigidBodyDofs;
use crate::simulation::StageCounters;
use crate::{Mat3, Vec3};
use std::sync::Arc;
use std::time::Instant;

/// Sentinel for "no unknown / no slot".
pub(crate) const NONE: u32 = u32::MAX;
/// Largest number of generalised coordinates of one rigid body.
pub const MAX_BODY_DOFS: usize = crate::rigid::MAX_DOFS;

/// How one node is held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NodeConstraint {
    /// All three components are unknowns.
    Free,
    /// All three components held at the node's prescribed position (initially its rest position;
    /// change it with [`Model::set_prescribed_position`]).
    Fixed,
    /// Components with `true` are held at the prescribed position's components; the others are
    /// free (e.g. a face moved in x only, sliding in y and z).
    Dirichlet([bool; 3]),
    /// Slave of rigid body `body`: x = φ(q, rest). `rest` is the body-fixed point's position in
    /// the body's rest configuration (usually the node's rest position).
    Attached {
        /// Index into [`ModelSpec::bodies`].
        body: usize,
        /// Rest position of the attachment point (m).
        rest: Vec3,
    },
}

/// The muscle term of one element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementMuscle {
    /// Muscle law.
    pub law: MuscleMaterial,
    /// Reference fibre direction (normalised by the model; must be non-zero).
    pub fibre: Vec3,
    /// Index into the model's activation vector.
    pub activation_index: usize,
}

/// Material of one element.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ElementMaterial {
    /// Passive tissue.
    pub tissue: TissueMaterial,
    /// Optional muscle term.
    pub muscle: Option<ElementMuscle>,
}

/// Everything needed to build a [`Model`].
pub struct ModelSpec {
    /// Mesh (reference positions in m).
    pub mesh: HexMesh,
    /// One material per element.
    pub materials: Vec<ElementMaterial>,
    /// Density ρ (kg/m³).
    pub density: f64,
    /// Rayleigh mass-proportional damping α (1/s).
    pub rayleigh_alpha: f64,
    /// Rayleigh stiffness-proportional damping β (s).
    pub rayleigh_beta: f64,
    /// Whether the β term takes each element tangent's positive semi-definite part instead of
    /// the full tangent (see `MaterialParams::damping_positive_part`).
    pub damping_positive_part: bool,
    /// Gravity (m/s²), acting on the lumped nodal masses.
    pub gravity: Vec3,
    /// One constraint per node.
    pub constraints: Vec<NodeConstraint>,
    /// Rigid bodies that nodes may attach to.
    pub bodies: Vec<Box<dyn RigidBodyDofs>>,
    /// Nodal potentials (contact…).
    pub contributors: Vec<Box<dyn ForceContributor>>,
    /// Length of the activation vector (muscle elements index into it).
    pub n_activations: usize,
    /// Solver settings (step size, mode, tolerances, mass form).
    pub settings: SolverSettings,
}

impl ModelSpec {
    /// A spec with one material for every element, all nodes free, no bodies or contributors,
    /// no damping, no gravity, density 1040 kg/m³ and default solver settings.
    pub fn new(mesh: HexMesh, material: ElementMaterial) -> Self {
        let ne = mesh.elements.len();
        let nn = mesh.nodes.len();
        Self {
            mesh,
            materials: vec![material; ne],
            density: 1040.0,
            rayleigh_alpha: 0.0,
            rayleigh_beta: 0.0,
            damping_positive_part: false,
            gravity: Vec3::zeros(),
            constraints: vec![NodeConstraint::Free; nn],
            bodies: Vec::new(),
            contributors: Vec::new(),
            n_activations: 0,
            settings: SolverSettings::default(),
        }
    }
}

/// Per-node map from unknowns to position increments: δx = Σ_k w_k δu_k.
#[derive(Clone, Copy)]
pub(crate) struct Weights {
    pub(crate) len: usize,
    pub(crate) dof: [u32; MAX_BODY_DOFS],
    pub(crate) w: [Vec3; MAX_BODY_DOFS],
}

/// Reduced-system structure: unknown numbering and the lower-triangle CSC pattern.
pub(crate) struct DofMap {
    pub(crate) node_dof: Vec<[u32; 3]>,
    /// For attached nodes: (body, index into the attachment arrays).
    pub(crate) attach: Vec<Option<(usize, usize)>>,
    pub(crate) body_start: Vec<usize>,
    pub(crate) body_n: Vec<usize>,
    pub(crate) n_dofs: usize,
    pub(crate) col_ptr: Vec<usize>,
    pub(crate) row_idx: Vec<usize>,
    /// ∂x/∂q_a of each attachment at the current q: `jac[att * MAX + a]`.
    pub(crate) jac: Vec<Vec3>,
    /// ∂²x/∂q_a∂q_b: `hess[att * MAX² + a * n + b]`.
    pub(crate) hess: Vec<Vec3>,
}

impl DofMap {
    pub(crate) fn weights(&self, node: usize) -> Weights {
        let mut w = Weights {
            len: 0,
            dof: [NONE; MAX_BODY_DOFS],
            w: [Vec3::zeros(); MAX_BODY_DOFS],
        };
        if let Some((b, att)) = self.attach[node] {
            for a in 0..self.body_n[b] {
                w.dof[a] = (self.body_start[b] + a) as u32;
                w.w[a] = self.jac[att * MAX_BODY_DOFS + a];
            }
            w.len = self.body_n[b];
        } else {
            for c in 0..3 {
                if self.node_dof[node][c] != NONE {
                    w.dof[w.len] = self.node_dof[node][c];
                    w.w[w.len] = Vec3::ith(c, 1.0);
                    w.len += 1;
                }
            }
        }
        w
    }

    /// Value slot of entry (r, c) of the lower triangle (swapped if r < c); NONE if absent.
    #[inline]
    pub(crate) fn slot(&self, r: usize, c: usize) -> u32 {
        let (r, c) = if r >= c { (r, c) } else { (c, r) };
        let (s, e) = (self.col_ptr[c], self.col_ptr[c + 1]);
        match self.row_idx[s..e].binary_search(&r) {
            Ok(k) => (s + k) as u32,
            Err(_) => NONE,
        }
    }

    /// Adds the nodal block H = ∂F_i/∂x_j into the reduced lower triangle. Returns false if an
    /// entry was missing from the pattern.
    pub(crate) fn scatter_block(&self, values: &mut [f64], i: usize, j: usize, h: &Mat3) -> bool {
        let wi = self.weights(i);
        let wj = self.weights(j);
        let mut ok = true;
        for k in 0..wi.len {
            let hk = h.transpose() * wi.w[k];
            for l in 0..wj.len {
                let (dk, dl) = (wi.dof[k] as usize, wj.dof[l] as usize);
                if dk < dl {
                    continue;
                }
                let s = self.slot(dk, dl);
                if s == NONE {
                    ok = false;
                    continue;
                }
                values[s as usize] += hk.dot(&wj.w[l]);
            }
        }
        ok
    }
}

/// A restorable copy of the model's state (bit-exact round trip).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelState {
    /// Time (s).
    pub time: f64,
    /// Node positions (m).
    pub positions: Vec<Vec3>,
    /// Node velocities (m/s).
    pub velocities: Vec<Vec3>,
    /// Rigid-body coordinates, bodies concatenated.
    pub body_q: Vec<f64>,
    /// Rigid-body velocities, bodies concatenated.
    pub body_qdot: Vec<f64>,
    /// Prescribed positions of constrained nodes (m).
    pub prescribed: Vec<Vec3>,
    /// Activations.
    pub activations: Vec<f64>,
    /// Each contributor's [`ForceContributor::state`].
    pub contributors: Vec<Vec<f64>>,
    /// Per-element pressure multipliers of the augmented-Lagrangian volume constraint (Pa; all
    /// zero unless `SolverSettings::volume_augmentations` > 0).
    pub volume_multipliers: Vec<f64>,
    /// With `SolverSettings::reuse_iterations` > 0, the factorisation the next solve would
    /// reuse ([`SavedFactor`]), so that a run continued from the restored state repeats the run
    /// continued from the saved one and saving changes nothing. `None` without reuse (decided
    /// by the settings when the state is saved: a state saved with reuse off and restored after
    /// it was switched on makes the next solve factorise), or when the next solve factorises
    /// anyway. Shared (`Arc`): a restore copies the values into the solver once.
    pub factor: Option<Arc<SavedFactor>>,
}

/// A Cholesky factorisation kept with a state ([`ModelState::factor`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SavedFactor {
    /// The factor's values (the pattern's symbolic structure gives the rest).
    pub l_values: Vec<f64>,
    /// The step size (s) the factorised matrix was assembled for: a solve of another step size
    /// factorises.
    pub step: f64,
}

/// What one step or static solve did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// Accepted (sub-)steps.
    pub steps: usize,
    /// Rejected attempts (each followed by halving).
    pub rejected: usize,
    /// `rejected` by cause, indexed by [`super::RejectionCause`] `as usize`.
    pub rejected_by: [usize; super::RejectionCause::COUNT],
    /// Newton iterations (linear solves) in total.
    pub newton_iterations: usize,
    /// Relative residual at the end of the last (sub-)step (Newton modes; 0 when linearly
    /// implicit).
    pub relative_residual: f64,
    /// Largest |Θ − 1| over the elements at the end.
    pub max_volume_change: f64,
    /// Smallest det F over all Gauss points at the end.
    pub min_det_f: f64,
    /// Contributor Hessian blocks dropped because their node pair was not declared.
    pub dropped_hessian_blocks: usize,
    /// Largest local error estimate of an accepted (sub-)step (m; see
    /// `SolverSettings::max_step_error`).
    pub max_step_error: f64,
}

impl StepReport {
    /// Counts a rejected attempt and its cause.
    pub(crate) fn reject(&mut self, e: &StepError) {
        self.rejected += 1;
        self.rejected_by[e.cause() as usize] += 1;
    }
}

/// How the residual is formed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Regime {
    /// Equilibrium: R = f_int + ∇E − f_ext.
    Static,
    /// Backward Euler with step h.
    Dynamic {
        /// Step size (s).
        h: f64,
    },
}

/// The finite-element model and its solver workspace. See the module docs for the formulation
/// and [`Model::step`] / [`Model::solve_static`] for the solution procedures.
pub struct Model {
    pub(crate) x0: Vec<Vec3>,
    pub(crate) elements: Vec<[usize; 8]>,
    pub(crate) geometry: Vec<ElementGeometry>,
    pub(crate) materials: Vec<ElementMaterial>,
    pub(crate) constraints: Vec<NodeConstraint>,
    pub(crate) bodies: Vec<Box<dyn RigidBodyDofs>>,
    pub(crate) contributors: Vec<Box<dyn ForceContributor>>,
    pub(crate) density: f64,
    pub(crate) alpha: f64,
    pub(crate) beta: f64,
    pub(crate) damping_positive_part: bool,
    pub(crate) gravity: Vec3,
    pub(crate) settings: SolverSettings,
    pub(crate) map: DofMap,
    /// Element-entry → slot, 300 entries per element (node-dof pairs p ≤ q), for elements with
    /// no attached node; empty otherwise.
    pub(crate) elem_slots: Vec<u32>,
    pub(crate) elem_fast: Vec<bool>,
    pub(crate) elem_slot_start: Vec<usize>,
    /// Slots of the diagonal entries of free node components.
    pub(crate) diag_slot: Vec<[u32; 3]>,
    pub(crate) lumped_mass: Vec<f64>,
    pub(crate) consistent_mass: Vec<[f64; 64]>,
    pub(crate) values: Vec<f64>,
    /// Reduced tissue stiffness K(x⁰) at the first iterate of the current step (Rayleigh β term).
    pub(crate) kvals: Vec<f64>,
    /// Reduced unknowns at the start of the step, and scratch.
    pub(crate) u_n: Vec<f64>,
    pub(crate) u_tmp: Vec<f64>,
    pub(crate) solver: SymmetricSolver,
    /// Step size of the last assembly and of the last factorisation (0: static).
    pub(crate) assembled_h: f64,
    pub(crate) factor_h: f64,
    pub(crate) residual: Vec<f64>,
    pub(crate) delta: Vec<f64>,
    pub(crate) node_force: Vec<Vec3>,
    // State.
    pub(crate) time: f64,
    pub(crate) x: Vec<Vec3>,
    pub(crate) x_n: Vec<Vec3>,
    pub(crate) v_n: Vec<Vec3>,
    pub(crate) x_iter: Vec<Vec3>,
    pub(crate) q: Vec<f64>,
    pub(crate) q_n: Vec<f64>,
    pub(crate) qd_n: Vec<f64>,
    pub(crate) q_iter: Vec<f64>,
    pub(crate) prescribed: Vec<Vec3>,
    pub(crate) external: Vec<Vec3>,
    pub(crate) activations: Vec<f64>,
    /// Per-element pressure multipliers λ_e (Pa) of the augmented-Lagrangian volume constraint.
    pub(crate) volume_multipliers: Vec<f64>,
    // Diagnostics of the last assembly.
    pub(crate) energy: f64,
    pub(crate) max_volume_change: f64,
    pub(crate) min_det_f: f64,
    pub(crate) dropped: usize,
    pub(crate) counters: StageCounters,
    pub(crate) body_scratch: Vec<f64>,
    /// Start of the current step (prescribed motion interpolates from it; rollback target).
    pub(crate) x_start: Vec<Vec3>,
    pub(crate) v_start: Vec<Vec3>,
    pub(crate) q_start: Vec<f64>,
    pub(crate) qd_start: Vec<f64>,
    /// Force scale μ_max · V^(2/3) (N) for the absolute residual floor.
    pub(crate) force_scale: f64,
    pub(crate) assemblies: usize,
    /// Positions at the previous accepted static load level (secant predictor).
    pub(crate) x_prev: Vec<Vec3>,
    /// (min det F, max |Θ − 1|) of the last accepted linearly implicit attempt's positions.
    pub(crate) last_inversion_check: Option<(f64, f64)>,
}

fn finite3(v: &Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}

impl Model {
    /// Builds and validates the model: reference elements must have det J0 > 0 at every Gauss
    /// point and not be degenerate; materials valid; constraints consistent; the sparsity pattern
    /// and its symbolic factorisation are computed here, once.
    pub fn new(spec: ModelSpec) -> Result<Model, ModelError> {
        let ModelSpec {
            mesh,
            materials,
            density,
            rayleigh_alpha,
            rayleigh_beta,
            damping_positive_part,
            gravity,
            constraints,
            bodies,
            contributors,
            n_activations,
            settings,
        } = spec;
        let nn = mesh.nodes.len();
        let ne = mesh.elements.len();
        let param = |name: &str, reason: String| ModelError::Parameter {
            name: name.into(),
            reason,
        };
        for (name, v, ok) in [
            ("density", density, density > 0.0),
            ("rayleigh_alpha", rayleigh_alpha, rayleigh_alpha >= 0.0),
            ("rayleigh_beta", rayleigh_beta, rayleigh_beta >= 0.0),
            (
                "settings.step_size",
                settings.step_size,
                settings.step_size > 0.0,
            ),
            (
                "settings.tolerance",
                settings.tolerance,
                settings.tolerance > 0.0,
            ),
        ] {
            if !(v.is_finite() && ok) {
                return Err(param(name, format!("value {v} out of range")));
            }
        }
        if let Some((name, why)) = settings.reuse_problem() {
            return Err(param(name, why));
        }
        if !(settings.max_penetration > 0.0) {
            let v = settings.max_penetration;
            return Err(param(
                "settings.max_penetration",
                format!("value {v} must be > 0"),
            ));
        }
        if !finite3(&gravity) {
            return Err(param("gravity", "not finite".into()));
        }
        if materials.len() != ne {
            return Err(param(
                "materials",
                format!("{} materials for {ne} elements", materials.len()),
            ));
        }
        if constraints.len() != nn {
            return Err(param(
                "constraints",
                format!("{} constraints for {nn} nodes", constraints.len()),
            ));
        }
        for (i, p) in mesh.nodes.iter().enumerate() {
            if !finite3(p) {
                return Err(ModelError::Constraint {
                    node: i,
                    reason: "reference position not finite".into(),
                });
            }
        }
        let mut geometry = Vec::with_capacity(ne);
        let mut materials = materials;
        for (e, el) in mesh.elements.iter().enumerate() {
            for &n in el {
                if n >= nn {
                    return Err(ModelError::NodeIndex {
                        element: e,
                        node: n,
                    });
                }
            }
            let xr: [Vec3; 8] = std::array::from_fn(|a| mesh.nodes[el[a]]);
            let g = ElementGeometry::new(&xr).map_err(|err| ModelError::BadElement {
                element: e,
                reason: match err {
                    ElementError::BadReference { gauss, det_j0 } => format!(
                        "inverted or degenerate reference element (det J0 = {det_j0:e} at Gauss point {gauss})"
                    ),
                    ElementError::Inverted { .. } => "inverted".into(),
                },
            })?;
            // Degenerate: some Gauss point's Jacobian is tiny relative to the mean.
            let mean = g.volume / 8.0;
            let minj = g.wdet.iter().cloned().fold(f64::INFINITY, f64::min);
            if minj < 1e-6 * mean {
                return Err(ModelError::BadElement {
                    element: e,
                    reason: format!("degenerate element (min/mean Jacobian {:e})", minj / mean),
                });
            }
            geometry.push(g);
            let m = &mut materials[e];
            m.tissue
                .validate()
                .map_err(|error| ModelError::Material { element: e, error })?;
            if let Some(mu) = &mut m.muscle {
                mu.law
                    .validate()
                    .map_err(|error| ModelError::Material { element: e, error })?;
                let nrm = mu.fibre.norm();
                if !(nrm > 0.0 && nrm.is_finite()) {
                    return Err(ModelError::BadElement {
                        element: e,
                        reason: "fibre direction is zero or not finite".into(),
                    });
                }
                mu.fibre /= nrm;
                if mu.activation_index >= n_activations {
                    return Err(ModelError::BadElement {
                        element: e,
                        reason: format!(
                            "activation index {} >= n_activations {n_activations}",
                            mu.activation_index
                        ),
                    });
                }
            }
        }

        // Unknown numbering.
        let mut node_dof = vec![[NONE; 3]; nn];
        let mut attach = vec![None; nn];
        let mut n_dofs = 0usize;
        let mut n_att = 0usize;
        for (i, c) in constraints.iter().enumerate() {
            match c {
                NodeConstraint::Free => {
                    for d in node_dof[i].iter_mut() {
                        *d = n_dofs as u32;
                        n_dofs += 1;
                    }
                }
                NodeConstraint::Fixed => {}
                NodeConstraint::Dirichlet(mask) => {
                    for k in 0..3 {
                        if !mask[k] {
                            node_dof[i][k] = n_dofs as u32;
                            n_dofs += 1;
                        }
                    }
                }
                NodeConstraint::Attached { body, rest } => {
                    if *body >= bodies.len() {
                        return Err(ModelError::Constraint {
                            node: i,
                            reason: format!("attached to missing body {body}"),
                        });
                    }
                    if !finite3(rest) {
                        return Err(ModelError::Constraint {
                            node: i,
                            reason: "attachment rest position not finite".into(),
                        });
                    }
                    attach[i] = Some((*body, n_att));
                    n_att += 1;
                }
            }
        }
        let mut body_start = Vec::new();
        let mut body_n = Vec::new();
        let mut q = Vec::new();
        for (b, body) in bodies.iter().enumerate() {
            let n = body.n_dofs();
            if n == 0 || n > MAX_BODY_DOFS {
                return Err(param(
                    &format!("bodies[{b}]"),
                    format!("{n} coordinates (1..={MAX_BODY_DOFS} supported)"),
                ));
            }
            let rest = body.rest_coordinates();
            if rest.len() != n || rest.iter().any(|v| !v.is_finite()) {
                return Err(param(
                    &format!("bodies[{b}]"),
                    "rest coordinates have the wrong length or are not finite".into(),
                ));
            }
            body_start.push(n_dofs);
            body_n.push(n);
            n_dofs += n;
            q.extend(rest);
        }

        let mut map = DofMap {
            node_dof,
            attach,
            body_start,
            body_n,
            n_dofs,
            col_ptr: vec![],
            row_idx: vec![],
            jac: vec![Vec3::zeros(); n_att * MAX_BODY_DOFS],
            hess: vec![Vec3::zeros(); n_att * MAX_BODY_DOFS * MAX_BODY_DOFS],
        };

        // Pattern: collect rows per column (lower triangle).
        let mut cols: Vec<Vec<u32>> = vec![Vec::new(); n_dofs];
        let push_pair_set = |cols: &mut Vec<Vec<u32>>, dofs: &[u32]| {
            for &a in dofs {
                for &b in dofs {
                    if a >= b {
                        cols[b as usize].push(a);
                    }
                }
            }
        };
        let node_dofs = |map: &DofMap, i: usize, out: &mut Vec<u32>| {
            if let Some((b, _)) = map.attach[i] {
                for a in 0..map.body_n[b] {
                    out.push((map.body_start[b] + a) as u32);
                }
            } else {
                out.extend(map.node_dof[i].iter().filter(|&&d| d != NONE));
            }
        };
        let mut buf = Vec::new();
        for el in &mesh.elements {
            buf.clear();
            for &n in el {
                node_dofs(&map, n, &mut buf);
            }
            buf.sort_unstable();
            buf.dedup();
            push_pair_set(&mut cols, &buf);
        }
        for i in 0..nn {
            buf.clear();
            node_dofs(&map, i, &mut buf);
            push_pair_set(&mut cols, &buf);
        }
        for b in 0..map.body_n.len() {
            buf.clear();
            buf.extend((0..map.body_n[b]).map(|a| (map.body_start[b] + a) as u32));
            push_pair_set(&mut cols, &buf);
        }
        let mut pairs = Vec::new();
        for c in &contributors {
            c.coupling_pairs(&mut pairs);
        }
        for &(i, j) in &pairs {
            if i >= nn || j >= nn {
                return Err(param(
                    "contributors",
                    format!("coupling pair ({i}, {j}) names a missing node"),
                ));
            }
            let mut di = Vec::new();
            let mut dj = Vec::new();
            node_dofs(&map, i, &mut di);
            node_dofs(&map, j, &mut dj);
            for &a in &di {
                for &b in &dj {
                    let (r, c) = if a >= b { (a, b) } else { (b, a) };
                    cols[c as usize].push(r);
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n_dofs + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for col in cols.iter_mut() {
            col.sort_unstable();
            col.dedup();
            row_idx.extend(col.iter().map(|&r| r as usize));
            col_ptr.push(row_idx.len());
        }
        drop(cols);
        map.col_ptr = col_ptr;
        map.row_idx = row_idx;

        // Element slot tables for elements without attached nodes.
        let mut elem_fast = vec![false; ne];
        let mut elem_slot_start = vec![usize::MAX; ne];
        let mut elem_slots = Vec::new();
        for (e, el) in mesh.elements.iter().enumerate() {
            if el.iter().any(|&n| map.attach[n].is_some()) {
                continue;
            }
            elem_fast[e] = true;
            elem_slot_start[e] = elem_slots.len();
            for p in 0..24 {
                let dp = map.node_dof[el[p / 3]][p % 3];
                for qq in p..24 {
                    let dq = map.node_dof[el[qq / 3]][qq % 3];
                    elem_slots.push(if dp == NONE || dq == NONE {
                        NONE
                    } else {
                        map.slot(dp as usize, dq as usize)
                    });
                }
            }
        }
        let diag_slot = (0..nn)
            .map(|i| {
                std::array::from_fn(|c| {
                    let d = map.node_dof[i][c];
                    if d == NONE || map.attach[i].is_some() {
                        NONE
                    } else {
                        map.slot(d as usize, d as usize)
                    }
                })
            })
            .collect();

        // Masses: lumped (row sums of the consistent mass) always, consistent when asked.
        let mut lumped_mass = vec![0.0; nn];
        let mut consistent_mass = Vec::new();
        for (e, el) in mesh.elements.iter().enumerate() {
            let m = hex8::consistent_mass(&geometry[e], density);
            for a in 0..8 {
                lumped_mass[el[a]] += (0..8).map(|b| m[a * 8 + b]).sum::<f64>();
            }
            if settings.mass == MassKind::Consistent {
                consistent_mass.push(m);
            }
        }

        let solver = SymmetricSolver::new(n_dofs, map.col_ptr.clone(), map.row_idx.clone())
            .map_err(ModelError::Linear)?;
        let nnz = map.row_idx.len();
        let x0 = mesh.nodes.clone();
        let nq = q.len();
        let mut model = Model {
            x0: x0.clone(),
            elements: mesh.elements,
            geometry,
            materials,
            constraints,
            bodies,
            contributors,
            density,
            alpha: rayleigh_alpha,
            beta: rayleigh_beta,
            damping_positive_part,
            gravity,
            settings,
            map,
            elem_slots,
            elem_fast,
            elem_slot_start,
            diag_slot,
            lumped_mass,
            consistent_mass,
            values: vec![0.0; nnz],
            kvals: vec![0.0; nnz],
            u_n: vec![0.0; n_dofs],
            u_tmp: vec![0.0; n_dofs],
            solver,
            residual: vec![0.0; n_dofs],
            delta: vec![0.0; n_dofs],
            node_force: vec![Vec3::zeros(); nn],
            time: 0.0,
            x: x0.clone(),
            x_n: x0.clone(),
            v_n: vec![Vec3::zeros(); nn],
            x_iter: x0.clone(),
            q: q.clone(),
            q_n: q.clone(),
            qd_n: vec![0.0; nq],
            q_iter: q,
            prescribed: x0,
            external: vec![Vec3::zeros(); nn],
            activations: vec![0.0; n_activations],
            volume_multipliers: vec![0.0; ne],
            energy: 0.0,
            max_volume_change: 0.0,
            min_det_f: 1.0,
            dropped: 0,
            counters: StageCounters {
                dofs: n_dofs,
                ..Default::default()
            },
            body_scratch: vec![0.0; 3 * MAX_BODY_DOFS * MAX_BODY_DOFS + MAX_BODY_DOFS],
            assembled_h: 0.0,
            factor_h: f64::NAN,
            x_start: Vec::new(),
            v_start: Vec::new(),
            q_start: Vec::new(),
            qd_start: Vec::new(),
            force_scale: 0.0,
            assemblies: 0,
            x_prev: Vec::new(),
            last_inversion_check: None,
        };
        let vol: f64 = model.geometry.iter().map(|g| g.volume).sum();
        let mu = model
            .materials
            .iter()
            .map(|m| m.tissue.shear_modulus())
            .fold(0.0, f64::max);
        model.force_scale = mu * vol.powf(2.0 / 3.0);
        model.x_start = model.x.clone();
        model.v_start = model.v_n.clone();
        model.q_start = model.q.clone();
        model.qd_start = model.qd_n.clone();
        model.update_attached();
        model.x_n.clone_from(&model.x);
        model.x_iter.clone_from(&model.x);
        Ok(model)
    }

    // ----- accessors ---------------------------------------------------------------------------

    /// Number of unknowns of the reduced system.
    pub fn dofs(&self) -> usize {
        self.map.n_dofs
    }
    /// Stored entries of the lower triangle of the system matrix.
    pub fn nnz(&self) -> usize {
        self.map.row_idx.len()
    }
    /// Stored entries of the Cholesky factor (after the fill-reducing ordering): what a
    /// factorisation costs grows with it.
    pub fn factor_nnz(&self) -> usize {
        self.solver.factor_nnz()
    }
    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.x0.len()
    }
    /// Number of elements.
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }
    /// Element connectivity.
    pub fn elements(&self) -> &[[usize; 8]] {
        &self.elements
    }
    /// Reference node positions (m).
    pub fn rest_positions(&self) -> &[Vec3] {
        &self.x0
    }
    /// Current node positions (m), including constrained and attached nodes.
    pub fn positions(&self) -> &[Vec3] {
        &self.x
    }
    /// Current node velocities (m/s).
    pub fn velocities(&self) -> &[Vec3] {
        &self.v_n
    }
    /// Generalised coordinates of body `b`.
    pub fn body_coordinates(&self, b: usize) -> &[f64] {
        let s = self.q_offset(b);
        &self.q[s..s + self.map.body_n[b]]
    }
    /// Generalised velocities of body `b`.
    pub fn body_velocities(&self, b: usize) -> &[f64] {
        let s = self.q_offset(b);
        &self.qd_n[s..s + self.map.body_n[b]]
    }
    /// The rigid bodies (e.g. to read a jaw's state).
    pub fn bodies(&self) -> &[Box<dyn RigidBodyDofs>] {
        &self.bodies
    }
    /// Mutable access to the bodies (to set jaw muscle activations between steps).
    pub fn bodies_mut(&mut self) -> &mut [Box<dyn RigidBodyDofs>] {
        &mut self.bodies
    }
    /// The force contributors.
    pub fn contributors(&self) -> &[Box<dyn ForceContributor>] {
        &self.contributors
    }
    /// Mutable access to the contributors (to change their parameters between steps).
    pub fn contributors_mut(&mut self) -> &mut [Box<dyn ForceContributor>] {
        &mut self.contributors
    }
    /// Time (s).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Solver settings.
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }
    /// Changes step size, mode or tolerances (the mass form is fixed at construction).
    pub fn set_settings(&mut self, s: SolverSettings) -> Result<(), StepError> {
        if !(s.step_size > 0.0
            && s.step_size.is_finite()
            && s.tolerance > 0.0
            && s.max_penetration > 0.0)
        {
            return Err(StepError::Input {
                what: "settings: step_size, tolerance and max_penetration must be positive".into(),
            });
        }
        if let Some((name, why)) = s.reuse_problem() {
            return Err(StepError::Input {
                what: format!("settings: {name} {why}"),
            });
        }
        let mass = self.settings.mass;
        self.settings = SolverSettings { mass, ..s };
        Ok(())
    }
    /// Cumulative stage counters (assemble, factorise, solve, contact; factorisations; DOFs).
    pub fn counters(&self) -> StageCounters {
        self.counters
    }
    /// Number of system evaluations (assemblies) so far, line-search trials included.
    pub fn assemblies(&self) -> usize {
        self.assemblies
    }
    /// Resets the counters (keeps the DOF count).
    pub fn reset_counters(&mut self) {
        self.counters = StageCounters {
            dofs: self.map.n_dofs,
            ..Default::default()
        };
    }
    /// Density ρ (kg/m³).
    pub fn density(&self) -> f64 {
        self.density
    }
    /// Lumped nodal masses (kg).
    pub fn nodal_masses(&self) -> &[f64] {
        &self.lumped_mass
    }
    /// The activation vector.
    pub fn activations(&self) -> &[f64] {
        &self.activations
    }
    /// Sets activation `i` (takes effect from the next step). Must be finite; values outside
    /// [0, 1] are accepted as given (the caller's policy).
    pub fn set_activation(&mut self, i: usize, a: f64) -> Result<(), StepError> {
        if i >= self.activations.len() || !a.is_finite() {
            return Err(StepError::Input {
                what: format!("activation[{i}] = {a}"),
            });
        }
        self.activations[i] = a;
        Ok(())
    }
    /// Sets the prescribed position of a `Fixed` or `Dirichlet` node (only the held components
    /// matter). In a dynamic step the node moves linearly to it over the step.
    pub fn set_prescribed_position(&mut self, node: usize, x: Vec3) -> Result<(), StepError> {
        if node >= self.x0.len() || !finite3(&x) {
            return Err(StepError::Input {
                what: format!("prescribed position of node {node}"),
            });
        }
        self.prescribed[node] = x;
        Ok(())
    }
    /// Prescribed position of a node.
    pub fn prescribed_position(&self, node: usize) -> Vec3 {
        self.prescribed[node]
    }
    /// Sets the external force on a node (N); on attached nodes it acts on the body.
    pub fn set_nodal_force(&mut self, node: usize, f: Vec3) -> Result<(), StepError> {
        if node >= self.x0.len() || !finite3(&f) {
            return Err(StepError::Input {
                what: format!("load on node {node} is not finite ({f:?})"),
            });
        }
        self.external[node] = f;
        Ok(())
    }
    /// Gravity (m/s²) on the lumped nodal masses.
    pub fn set_gravity(&mut self, g: Vec3) -> Result<(), StepError> {
        if !finite3(&g) {
            return Err(StepError::Input {
                what: "gravity is not finite".into(),
            });
        }
        self.gravity = g;
        Ok(())
    }
    /// Node constraints.
    pub fn constraints(&self) -> &[NodeConstraint] {
        &self.constraints
    }

    /// Sum of the nodal forces the supports exert on the body at these nodes (N), i.e. the
    /// residual force F = f_int + ∇E − f_ext (+ inertia and damping in dynamics) from the last
    /// evaluation. For equilibrium with fixed nodes this is the reaction force.
    pub fn reaction_force(&self, nodes: &[usize]) -> Vec3 {
        nodes.iter().map(|&n| self.node_force[n]).sum()
    }

    /// Total strain energy (elastic + muscle potential + contributors) at the last evaluation (J).
    pub fn last_energy(&self) -> f64 {
        self.energy
    }

    /// Kinetic energy ½ vᵀ M v (J) of the nodes (lumped or consistent mass) plus the bodies'
    /// ½ q̇ᵀ M(q) q̇.
    pub fn kinetic_energy(&mut self) -> f64 {
        let mut k = 0.0;
        if self.settings.mass == MassKind::Consistent {
            for (e, el) in self.elements.iter().enumerate() {
                let m = &self.consistent_mass[e];
                for a in 0..8 {
                    for b in 0..8 {
                        k += 0.5 * m[a * 8 + b] * self.v_n[el[a]].dot(&self.v_n[el[b]]);
                    }
                }
            }
        } else {
            for (m, v) in self.lumped_mass.iter().zip(&self.v_n) {
                k += 0.5 * m * v.norm_squared();
            }
        }
        for b in 0..self.bodies.len() {
            let n = self.map.body_n[b];
            let s = self.q_offset(b);
            let mut mm = vec![0.0; n * n];
            self.bodies[b].mass_matrix(&self.q[s..s + n], &mut mm);
            for i in 0..n {
                for j in 0..n {
                    k += 0.5 * self.qd_n[s + i] * mm[i * n + j] * self.qd_n[s + j];
                }
            }
        }
        k
    }

    /// Elastic + muscle potential energy of the elements at the current positions (J), and
    /// the mean dilatation Θ of each element written into `theta` (resized).
    pub fn potential_energy(&self, theta: &mut Vec<f64>) -> Result<f64, StepError> {
        theta.resize(self.elements.len(), 1.0);
        let mut out = ElementOutput::default();
        let mut e_tot = 0.0;
        for e in 0..self.elements.len() {
            self.eval_element(e, false, &mut out)?;
            theta[e] = out.theta;
            e_tot += out.energy;
        }
        Ok(e_tot)
    }

    /// Current and reference volume of the mesh (m³): Σ_e Σ_g w det J0 det F and Σ_e V_e.
    pub fn volumes(&self) -> (f64, f64) {
        let (mut v, mut v0) = (0.0, 0.0);
        for (e, el) in self.elements.iter().enumerate() {
            let g = &self.geometry[e];
            v0 += g.volume;
            for gp in 0..8 {
                let mut f = Mat3::zeros();
                for a in 0..8 {
                    f += self.x[el[a]] * g.grad[gp][a].transpose();
                }
                v += g.wdet[gp] * f.determinant();
            }
        }
        (v, v0)
    }

    /// A restorable copy of the state (allocates; use between steps, not inside them), with the
    /// factorisation the next solve would reuse ([`ModelState::factor`]).
    pub fn save_state(&self) -> ModelState {
        self.state_copy(true)
    }

    /// [`Model::save_state`] without the factorisation: a rollback point, after whose restore
    /// the next solve factorises (a clone of the factor at every communication step would cost
    /// 8 bytes per factor entry, 5 MB at level 1, for the rare rollback).
    pub fn save_rollback_state(&self) -> ModelState {
        self.state_copy(false)
    }

    fn state_copy(&self, with_factor: bool) -> ModelState {
        ModelState {
            time: self.time,
            positions: self.x.clone(),
            velocities: self.v_n.clone(),
            body_q: self.q.clone(),
            body_qdot: self.qd_n.clone(),
            prescribed: self.prescribed.clone(),
            activations: self.activations.clone(),
            contributors: self.contributors.iter().map(|c| c.state()).collect(),
            volume_multipliers: self.volume_multipliers.clone(),
            factor: if with_factor && self.settings.reuse_iterations > 0 {
                self.solver.reusable_factor().map(|l_values| {
                    Arc::new(SavedFactor {
                        l_values,
                        step: self.factor_h,
                    })
                })
            } else {
                None
            },
        }
    }

    /// Restores a state saved from this model (bit-exact).
    pub fn restore_state(&mut self, s: &ModelState) -> Result<(), String> {
        if s.positions.len() != self.x.len()
            || s.velocities.len() != self.x.len()
            || s.body_q.len() != self.q.len()
            || s.body_qdot.len() != self.q.len()
            || s.prescribed.len() != self.x.len()
            || s.activations.len() != self.activations.len()
            || s.contributors.len() != self.contributors.len()
            || s.volume_multipliers.len() != self.volume_multipliers.len()
        {
            return Err("state does not match this model's dimensions".into());
        }
        if let Some(f) = &s.factor
            && f.l_values.len() != self.solver.factor_len()
        {
            return Err("the state's factorisation does not match this model's pattern".into());
        }
        self.time = s.time;
        self.x.copy_from_slice(&s.positions);
        self.x_n.copy_from_slice(&s.positions);
        self.v_n.copy_from_slice(&s.velocities);
        self.q.copy_from_slice(&s.body_q);
        self.q_n.copy_from_slice(&s.body_q);
        self.qd_n.copy_from_slice(&s.body_qdot);
        self.prescribed.copy_from_slice(&s.prescribed);
        self.activations.copy_from_slice(&s.activations);
        self.volume_multipliers
            .copy_from_slice(&s.volume_multipliers);
        for (c, st) in self.contributors.iter_mut().zip(&s.contributors) {
            c.set_state(st);
        }
        self.update_attached();
        // The next solve must not depend on a factorisation from before the restore: it reuses
        // the state's own, or factorises.
        self.solver.invalidate_reuse();
        if let Some(f) = &s.factor {
            self.solver
                .restore_factor(&f.l_values)
                .map_err(|e| e.to_string())?;
            self.factor_h = f.step;
        }
        Ok(())
    }

    /// Sets positions and velocities directly (e.g. an initial deformed state); constrained and
    /// attached nodes are reset from their prescriptions / bodies.
    pub fn set_positions_velocities(&mut self, x: &[Vec3], v: &[Vec3]) -> Result<(), StepError> {
        if x.len() != self.x.len() || v.len() != self.x.len() {
            return Err(StepError::Input {
                what: "positions/velocities length".into(),
            });
        }
        if x.iter().chain(v).any(|p| !finite3(p)) {
            return Err(StepError::NonFinite {
                what: "set_positions_velocities".into(),
            });
        }
        self.x.copy_from_slice(x);
        self.v_n.copy_from_slice(v);
        self.apply_prescribed(1.0, None);
        self.update_attached();
        self.x_n.copy_from_slice(&self.x);
        Ok(())
    }

    // ----- system access (verification, custom solvers) ---------------------------------------

    /// The current unknowns u (free node components in node order, then body coordinates).
    pub fn unknowns(&self, out: &mut Vec<f64>) {
        out.clear();
        out.resize(self.map.n_dofs, 0.0);
        gather(&self.map, &self.x, &self.q, out);
    }

    /// Sets the current unknowns (attached nodes follow their bodies; held components are left
    /// as they are). This changes the trial state only: the step start (xₙ, vₙ) is untouched.
    pub fn set_unknowns(&mut self, u: &[f64]) -> Result<(), StepError> {
        if u.len() != self.map.n_dofs || u.iter().any(|v| !v.is_finite()) {
            return Err(StepError::Input {
                what: "set_unknowns: wrong length or non-finite".into(),
            });
        }
        self.delta.copy_from_slice(u);
        self.x_iter.iter_mut().for_each(|v| *v = Vec3::zeros());
        self.q_iter.iter_mut().for_each(|v| *v = 0.0);
        self.set_trial(1.0);
        Ok(())
    }

    /// Evaluates the reduced residual (and, when `want_matrix`, the reduced matrix) at the current
    /// unknowns: `Regime::Static` gives R = Gᵀ(f_int + ∇E − f_ext) − Q, `Regime::Dynamic { h }`
    /// the backward-Euler residual from the last accepted state. With `want_matrix` in the
    /// dynamic regime the Rayleigh stiffness K used by the damping force is (re)captured at the
    /// current unknowns, as at the first iterate of a step. Returns R.
    pub fn evaluate(&mut self, regime: Regime, want_matrix: bool) -> Result<&[f64], StepError> {
        self.assemble(regime, want_matrix, want_matrix)?;
        Ok(&self.residual)
    }

    /// The reduced matrix's lower triangle in CSC form: (column pointers, row indices, values)
    /// from the last evaluation with `want_matrix`.
    pub fn matrix_lower(&self) -> (&[usize], &[usize], &[f64]) {
        (&self.map.col_ptr, &self.map.row_idx, &self.values)
    }

    /// Matrix entry (r, c) of the last evaluation (0 outside the pattern).
    pub fn matrix_entry(&self, r: usize, c: usize) -> f64 {
        let s = self.map.slot(r, c);
        if s == NONE {
            0.0
        } else {
            self.values[s as usize]
        }
    }

    /// Index of the first unknown of body `b`.
    pub fn body_dof_start(&self, b: usize) -> usize {
        self.map.body_start[b]
    }

    /// The unknown of component `c` of node `n`, if it is one.
    pub fn node_dof(&self, n: usize, c: usize) -> Option<usize> {
        let d = self.map.node_dof[n][c];
        (d != NONE && self.map.attach[n].is_none()).then_some(d as usize)
    }

    // ----- internals ---------------------------------------------------------------------------

    pub(crate) fn q_offset(&self, b: usize) -> usize {
        self.map.body_start[b] - self.map.body_start[0]
    }

    /// The bodies' own stops' penetrations (m) in the current state, by name (the jaw's
    /// occlusal stops; [`RigidBodyDofs::stop_penetrations`]).
    pub fn stop_penetrations(&self) -> Vec<(&'static str, f64)> {
        self.body_stop_penetrations(&self.q)
    }

    /// The bodies' own stops' penetrations (m) at the body coordinates `q` (laid out like
    /// `self.q`), by name, body after body ([`RigidBodyDofs::stop_penetrations`]).
    pub(crate) fn body_stop_penetrations(&self, q: &[f64]) -> Vec<(&'static str, f64)> {
        let mut out = Vec::new();
        for (b, body) in self.bodies.iter().enumerate() {
            let s = self.q_offset(b);
            out.extend(body.stop_penetrations(&q[s..s + self.map.body_n[b]]));
        }
        out
    }

    /// Writes held components: x_c = start + θ (target − start) (start = `from` or target).
    pub(crate) fn apply_prescribed(&mut self, theta: f64, from: Option<&[Vec3]>) {
        for i in 0..self.x.len() {
            let mask = match self.constraints[i] {
                NodeConstraint::Fixed => [true; 3],
                NodeConstraint::Dirichlet(m) => m,
                _ => continue,
            };
            for c in 0..3 {
                if mask[c] {
                    let t = self.prescribed[i][c];
                    self.x[i][c] = match from {
                        Some(s) => s[i][c] + theta * (t - s[i][c]),
                        None => t,
                    };
                }
            }
        }
    }

    /// Recomputes attached node positions, Jacobians and Hessians from q.
    pub(crate) fn update_attached(&mut self) {
        if self.bodies.is_empty() {
            return;
        }
        for i in 0..self.x.len() {
            if let (Some((b, att)), NodeConstraint::Attached { rest, .. }) =
                (self.map.attach[i], self.constraints[i])
            {
                let n = self.map.body_n[b];
                let s = self.map.body_start[b] - self.map.body_start[0];
                let jac = &mut self.map.jac[att * MAX_BODY_DOFS..att * MAX_BODY_DOFS + n];
                let h0 = att * MAX_BODY_DOFS * MAX_BODY_DOFS;
                let hess = &mut self.map.hess[h0..h0 + n * n];
                self.x[i] = self.bodies[b].map_point(&self.q[s..s + n], &rest, jac, hess);
            }
        }
    }

    pub(crate) fn eval_element(
        &self,
        e: usize,
        want_tangent: bool,
        out: &mut ElementOutput,
    ) -> Result<(), StepError> {
        let el = &self.elements[e];
        let xe: [Vec3; 8] = std::array::from_fn(|a| self.x[el[a]]);
        let m = &self.materials[e];
        let fibre = m.muscle.as_ref().map(|mu| FibreState {
            law: &mu.law,
            a0: mu.fibre,
            activation: self.activations[mu.activation_index],
        });
        hex8::evaluate(
            &self.geometry[e],
            &xe,
            &m.tissue,
            fibre.as_ref(),
            self.volume_multipliers[e],
            want_tangent,
            out,
        )
        .map_err(|err| match err {
            ElementError::Inverted { det_f, .. } => {
                StepError::ElementInverted { element: e, det_f }
            }
            ElementError::BadReference { .. } => StepError::ElementInverted {
                element: e,
                det_f: f64::NAN,
            },
        })
    }

    /// Adds element `e`'s 24×24 tangent to the damping's K⁰ (`damping`) or to the system matrix.
    fn scatter_tangent(&mut self, e: usize, tangent: &[f64; 576], damping: bool) {
        self.scatter_element(e, damping, |p, q| Some(tangent[p * 24 + q]));
    }

    /// Adds the 24×24 element matrix whose entry (p, q) is `entry(p, q)` (None: a structural
    /// zero, skipped) to the damping's K⁰ (`damping`) or to the system matrix.
    fn scatter_element(
        &mut self,
        e: usize,
        damping: bool,
        entry: impl Fn(usize, usize) -> Option<f64>,
    ) {
        let target: &mut [f64] = if damping {
            &mut self.kvals
        } else {
            &mut self.values
        };
        if self.elem_fast[e] {
            let slots = &self.elem_slots[self.elem_slot_start[e]..];
            let mut k = 0;
            for p in 0..24 {
                for qq in p..24 {
                    let s = slots[k];
                    k += 1;
                    if s != NONE
                        && let Some(v) = entry(p, qq)
                    {
                        target[s as usize] += v;
                    }
                }
            }
        } else {
            let el = self.elements[e];
            for a in 0..8 {
                for b in 0..8 {
                    let h = Mat3::from_fn(|i, j| entry(3 * a + i, 3 * b + j).unwrap_or(0.0));
                    self.map.scatter_block(target, el[a], el[b], &h);
                }
            }
        }
    }

    /// Assembles the nodal forces, the reduced residual and (when `want_matrix`) the reduced
    /// matrix at the current positions `x` and coordinates `q`.
    ///
    /// Rayleigh stiffness damping is β K⁰ (u − uₙ)/h with K⁰ the reduced tissue stiffness at the
    /// first iterate of the step (`capture`), so the backward-Euler Jacobian stays exact; in the
    /// linearly implicit step this is the classical β K(xₙ) term.
    pub(crate) fn assemble(
        &mut self,
        regime: Regime,
        want_matrix: bool,
        capture: bool,
    ) -> Result<(), StepError> {
        let t0 = Instant::now();
        self.assemblies += 1;
        if want_matrix {
            self.values.iter_mut().for_each(|v| *v = 0.0);
        }
        let capture =
            capture && want_matrix && self.beta > 0.0 && matches!(regime, Regime::Dynamic { .. });
        if capture {
            self.kvals.iter_mut().for_each(|v| *v = 0.0);
        }
        self.node_force.iter_mut().for_each(|f| *f = Vec3::zeros());
        let (mf, inv_h) = match regime {
            Regime::Static => (0.0, 0.0),
            Regime::Dynamic { h } => (1.0 / (h * h) + self.alpha / h, 1.0 / h),
        };
        self.assembled_h = match regime {
            Regime::Static => 0.0,
            Regime::Dynamic { h } => h,
        };
        let dynamic = matches!(regime, Regime::Dynamic { .. });
        let mut out = ElementOutput::default();
        let mut energy = 0.0;
        let mut max_dv = 0.0f64;
        let mut min_det = f64::INFINITY;
        for e in 0..self.elements.len() {
            self.eval_element(e, want_matrix, &mut out)?;
            energy += out.energy;
            max_dv = max_dv.max((out.theta - 1.0).abs());
            min_det = min_det.min(out.min_det_f);
            let el = self.elements[e];
            let mut fe = out.force;
            if dynamic && self.settings.mass == MassKind::Consistent {
                {
                    let m = &self.consistent_mass[e];
                    let h = 1.0 / inv_h;
                    for a in 0..8 {
                        let mut acc = Vec3::zeros();
                        for b in 0..8 {
                            let nb = el[b];
                            let inertia = (self.x[nb] - self.x_n[nb] - self.v_n[nb] * h)
                                * (inv_h * inv_h)
                                + (self.x[nb] - self.x_n[nb]) * (self.alpha * inv_h);
                            acc += inertia * m[a * 8 + b];
                        }
                        fe[3 * a] += acc.x;
                        fe[3 * a + 1] += acc.y;
                        fe[3 * a + 2] += acc.z;
                    }
                }
            }
            for a in 0..8 {
                self.node_force[el[a]] += Vec3::new(fe[3 * a], fe[3 * a + 1], fe[3 * a + 2]);
            }
            if want_matrix {
                let cm = if dynamic && self.settings.mass == MassKind::Consistent {
                    mf
                } else {
                    0.0
                };
                let positive = if capture && self.damping_positive_part {
                    super::spectral::positive_part(&out.tangent)
                } else {
                    None
                };
                if let Some(positive) = positive {
                    // The damping's K⁰ takes the tangent's positive semi-definite part. The
                    // system matrix still takes the full tangent: K⁰ enters it as (1 + β/h) K⁰
                    // below, so the negative part goes in directly.
                    let mut negative = out.tangent;
                    for (n, p) in negative.iter_mut().zip(positive.iter()) {
                        *n -= p;
                    }
                    self.scatter_tangent(e, &positive, true);
                    self.scatter_tangent(e, &negative, false);
                } else {
                    self.scatter_tangent(e, &out.tangent, capture);
                }
                if cm != 0.0 {
                    // The consistent mass: cm·m_ab on the diagonal of each 3×3 node block.
                    let m = self.consistent_mass[e];
                    self.scatter_element(e, false, |p, q| {
                        (p % 3 == q % 3).then(|| cm * m[(p / 3) * 8 + q / 3])
                    });
                }
            }
        }
        // Lumped inertia, gravity and external loads.
        let lumped_dyn = dynamic && self.settings.mass == MassKind::Lumped;
        let h = if dynamic { 1.0 / inv_h } else { 0.0 };
        for i in 0..self.x.len() {
            let m = self.lumped_mass[i];
            let mut f = -self.external[i] - self.gravity * m;
            if lumped_dyn && m > 0.0 {
                f += (self.x[i] - self.x_n[i] - self.v_n[i] * h) * (m * inv_h * inv_h)
                    + (self.x[i] - self.x_n[i]) * (self.alpha * m * inv_h);
                if want_matrix {
                    if self.map.attach[i].is_some() {
                        let blk = Mat3::identity() * (m * mf);
                        self.map.scatter_block(&mut self.values, i, i, &blk);
                    } else {
                        for c in 0..3 {
                            let s = self.diag_slot[i][c];
                            if s != NONE {
                                self.values[s as usize] += m * mf;
                            }
                        }
                    }
                }
            }
            self.node_force[i] += f;
        }
        self.counters.assemble_s += t0.elapsed().as_secs_f64();

        // Contributors.
        if !self.contributors.is_empty() {
            let tc = Instant::now();
            let mut sink = Sink {
                map: &self.map,
                values: &mut self.values,
                node_force: &mut self.node_force,
                want_matrix,
                dropped: 0,
            };
            for c in self.contributors.iter_mut() {
                energy += c.add_contributions(&self.x, &mut sink);
            }
            self.dropped = sink.dropped;
            self.counters.contact_s += tc.elapsed().as_secs_f64();
        }

        let t1 = Instant::now();
        // Reduced residual R = Gᵀ F, and the Σ F·∂²φ/∂q² term.
        self.residual.iter_mut().for_each(|r| *r = 0.0);
        for i in 0..self.x.len() {
            let f = self.node_force[i];
            if let Some((b, att)) = self.map.attach[i] {
                let n = self.map.body_n[b];
                let s0 = self.map.body_start[b];
                for a in 0..n {
                    self.residual[s0 + a] += self.map.jac[att * MAX_BODY_DOFS + a].dot(&f);
                }
                if want_matrix {
                    let h0 = att * MAX_BODY_DOFS * MAX_BODY_DOFS;
                    for a in 0..n {
                        for bb in 0..=a {
                            let s = self.map.slot(s0 + a, s0 + bb);
                            self.values[s as usize] += self.map.hess[h0 + a * n + bb].dot(&f);
                        }
                    }
                }
            } else {
                for c in 0..3 {
                    let d = self.map.node_dof[i][c];
                    if d != NONE {
                        self.residual[d as usize] += f[c];
                    }
                }
            }
        }
        // Rigid bodies: inertia and applied forces.
        for b in 0..self.bodies.len() {
            let n = self.map.body_n[b];
            let s0 = self.map.body_start[b];
            let qo = self.q_offset(b);
            let (mm, rest) = self.body_scratch.split_at_mut(n * n);
            let (dq, rest) = rest.split_at_mut(n * n);
            let (dqd, force) = rest.split_at_mut(n * n);
            let force = &mut force[..n];
            let q = &self.q[qo..qo + n];
            let mut qdot = [0.0; MAX_BODY_DOFS];
            if dynamic {
                for a in 0..n {
                    qdot[a] = (q[a] - self.q_n[qo + a]) * inv_h;
                }
            }
            self.bodies[b].applied_forces(q, &qdot[..n], self.time + h, force, dq, dqd);
            for a in 0..n {
                self.residual[s0 + a] -= force[a];
            }
            if dynamic {
                self.bodies[b].mass_matrix(q, mm);
                for a in 0..n {
                    let mut r = 0.0;
                    for bb in 0..n {
                        r += mm[a * n + bb]
                            * (q[bb] - self.q_n[qo + bb] - self.qd_n[qo + bb] * h)
                            * inv_h
                            * inv_h;
                    }
                    self.residual[s0 + a] += r;
                }
            }
            if want_matrix {
                // The inertia residual M(q)·acc depends on q through M as well: its derivative
                // T = ∂M/∂q · acc is not symmetric, and the symmetric solver gets its symmetric
                // part.
                let mut t = [0.0; MAX_BODY_DOFS * MAX_BODY_DOFS];
                if dynamic {
                    let mut acc = [0.0; MAX_BODY_DOFS];
                    for c in 0..n {
                        acc[c] = (q[c] - self.q_n[qo + c] - self.qd_n[qo + c] * h) * inv_h * inv_h;
                    }
                    crate::rigid::mass_derivative_product(
                        self.bodies[b].as_ref(),
                        q,
                        &acc[..n],
                        &mut t,
                    );
                }
                for a in 0..n {
                    for bb in 0..=a {
                        let mut v = -dq[a * n + bb];
                        if dynamic {
                            v += mm[a * n + bb] * inv_h * inv_h - dqd[a * n + bb] * inv_h
                                + 0.5 * (t[a * n + bb] + t[bb * n + a]);
                        }
                        let s = self.map.slot(s0 + a, s0 + bb);
                        self.values[s as usize] += v;
                    }
                }
            }
        }
        // Rayleigh stiffness damping with the captured K⁰.
        if dynamic && self.beta > 0.0 {
            if capture {
                gather(&self.map, &self.x_n, &self.q_n, &mut self.u_n);
                let c = 1.0 + self.beta * inv_h;
                for (v, k) in self.values.iter_mut().zip(&self.kvals) {
                    *v += c * k;
                }
            } else if want_matrix {
                let c = self.beta * inv_h;
                for (v, k) in self.values.iter_mut().zip(&self.kvals) {
                    *v += c * k;
                }
            }
            gather(&self.map, &self.x, &self.q, &mut self.u_tmp);
            for (t, n) in self.u_tmp.iter_mut().zip(&self.u_n) {
                *t = (*t - n) * self.beta * inv_h;
            }
            let (cp, ri) = (&self.map.col_ptr, &self.map.row_idx);
            for c in 0..self.map.n_dofs {
                let uc = self.u_tmp[c];
                for k in cp[c]..cp[c + 1] {
                    let r = ri[k];
                    let kv = self.kvals[k];
                    self.residual[r] += kv * uc;
                    if r != c {
                        self.residual[c] += kv * self.u_tmp[r];
                    }
                }
            }
        }
        self.energy = energy;
        self.max_volume_change = max_dv;
        self.min_det_f = min_det;
        self.counters.assemble_s += t1.elapsed().as_secs_f64();
        if !self.residual.iter().all(|r| r.is_finite()) {
            return Err(StepError::NonFinite {
                what: "residual".into(),
            });
        }
        if want_matrix && !self.values.iter().all(|r| r.is_finite()) {
            return Err(StepError::NonFinite {
                what: "system matrix".into(),
            });
        }
        Ok(())
    }

    /// Euclidean norm of the reduced residual.
    pub(crate) fn residual_norm(&self) -> f64 {
        self.residual.iter().map(|r| r * r).sum::<f64>().sqrt()
    }

    /// Factorises the assembled matrix and solves A Δ = −R into `delta`.
    pub(crate) fn solve_newton_direction(&mut self) -> Result<(), StepError> {
        let t0 = Instant::now();
        for (d, r) in self.delta.iter_mut().zip(&self.residual) {
            *d = -r;
        }
        if self.assembled_h != self.factor_h {
            self.solver.invalidate_reuse();
        }
        if self.settings.reuse_iterations > 0 {
            let reuse = Reuse {
                max_iterations: self.settings.reuse_iterations,
                tolerance: self.settings.reuse_tolerance,
            };
            if let Some(iterations) = self
                .solver
                .solve_reused(&self.values, &mut self.delta, reuse)
            {
                self.counters.reused_solves += 1;
                self.counters.reuse_iterations += iterations;
                self.counters.solve_s += t0.elapsed().as_secs_f64();
                return Ok(());
            }
        }
        let t1 = Instant::now();
        self.solver
            .factorize(&self.values)
            .map_err(StepError::Linear)?;
        self.counters.factorizations += 1;
        self.factor_h = self.assembled_h;
        let t2 = Instant::now();
        self.counters.factorize_s += (t2 - t1).as_secs_f64();
        let res = self.solver.solve_in_place(&mut self.delta);
        // A declined reuse's attempt (if any) counts as solving.
        self.counters.solve_s += (t1 - t0).as_secs_f64() + t2.elapsed().as_secs_f64();
        res.map_err(StepError::Linear)
    }

    /// Makes the next solve factorise (a restored or saved state must not depend on an older
    /// factorisation).
    pub(crate) fn invalidate_factorization(&mut self) {
        self.solver.invalidate_reuse();
    }

    /// x = x_iter + s Δ, q = q_iter + s Δ_q; attached nodes follow.
    pub(crate) fn set_trial(&mut self, s: f64) {
        for i in 0..self.x.len() {
            if self.map.attach[i].is_some() {
                continue;
            }
            for c in 0..3 {
                let d = self.map.node_dof[i][c];
                if d != NONE {
                    self.x[i][c] = self.x_iter[i][c] + s * self.delta[d as usize];
                }
            }
        }
        if !self.q.is_empty() {
            let s0 = self.map.body_start[0];
            for k in 0..self.q.len() {
                self.q[k] = self.q_iter[k] + s * self.delta[s0 + k];
            }
            self.update_attached();
        }
    }

    /// Checks det F > 0 at every Gauss point (cheap pass without material evaluation).
    pub(crate) fn check_inversion(&self) -> Result<(f64, f64), StepError> {
        let mut min_det = f64::INFINITY;
        let mut max_dv = 0.0f64;
        for e in 0..self.elements.len() {
            let (d, dv) = self.element_det_and_volume_change(e);
            if !(d > 0.0) || !d.is_finite() {
                return Err(StepError::ElementInverted {
                    element: e,
                    det_f: d,
                });
            }
            min_det = min_det.min(d);
            max_dv = max_dv.max(dv);
        }
        Ok((min_det, max_dv))
    }

    /// Element `e`'s smallest det F over its Gauss points (the first non-positive or non-finite
    /// one if any) and its volume change |V/V₀ − 1|.
    pub(crate) fn element_det_and_volume_change(&self, e: usize) -> (f64, f64) {
        let (min_det, theta) = self.element_det_and_dilatation(e);
        (min_det, (theta - 1.0).abs())
    }

    /// Element `e`'s smallest det F over its Gauss points (the first non-positive or non-finite
    /// one if any, with Θ NaN) and its mean dilatation Θ = V/V₀.
    pub(crate) fn element_det_and_dilatation(&self, e: usize) -> (f64, f64) {
        let (el, g) = (&self.elements[e], &self.geometry[e]);
        let mut min_det = f64::INFINITY;
        let mut v = 0.0;
        for gp in 0..8 {
            let mut f = Mat3::zeros();
            for a in 0..8 {
                f += self.x[el[a]] * g.grad[gp][a].transpose();
            }
            let d = f.determinant();
            if !(d > 0.0) || !d.is_finite() {
                return (d, f64::NAN);
            }
            min_det = min_det.min(d);
            v += g.wdet[gp] * d;
        }
        (min_det, v / g.volume)
    }
}

impl Model {
    /// The per-element pressure multipliers λ_e (Pa) of the augmented-Lagrangian volume
    /// constraint.
    pub fn volume_multipliers(&self) -> &[f64] {
        &self.volume_multipliers
    }

    /// One Uzawa update of the volume constraint at the current positions: λ_e ← λ_e + U'(Θ_e),
    /// the element's whole pressure. Elements whose Θ is not finite keep their multiplier (the
    /// step is rejected anyway).
    pub(crate) fn augment_volume_multipliers(&mut self) {
        for e in 0..self.elements.len() {
            let theta = self.element_det_and_dilatation(e).1;
            if theta > 0.0 && theta.is_finite() {
                self.volume_multipliers[e] += self.materials[e].tissue.volumetric(theta).1;
            }
        }
    }
}

/// Writes the reduced unknowns of (x, q) into `out`.
fn gather(map: &DofMap, x: &[Vec3], q: &[f64], out: &mut [f64]) {
    for i in 0..x.len() {
        if map.attach[i].is_some() {
            continue;
        }
        for c in 0..3 {
            let d = map.node_dof[i][c];
            if d != NONE {
                out[d as usize] = x[i][c];
            }
        }
    }
    if !q.is_empty() {
        let s0 = map.body_start[0];
        out[s0..].copy_from_slice(q);
    }
}

struct Sink<'a> {
    map: &'a DofMap,
    values: &'a mut [f64],
    node_force: &'a mut [Vec3],
    want_matrix: bool,
    dropped: usize,
}

impl GradientSink for Sink<'_> {
    fn add_gradient(&mut self, node: usize, g: Vec3) {
        if let Some(f) = self.node_force.get_mut(node) {
            *f += g;
        }
    }
    fn add_hessian(&mut self, i: usize, j: usize, h: &Mat3) {
        if !self.want_matrix {
            return;
        }
        if i >= self.node_force.len() || j >= self.node_force.len() {
            self.dropped += 1;
            return;
        }
        if !self.map.scatter_block(self.values, i, j, h) {
            self.dropped += 1;
        }
    }
}
