//! Shared helpers of the contact tests: a dense gradient sink, a tiny RNG, plane grids and a
//! small Newton solver for node sets on springs (no finite-element engine needed).
#![allow(dead_code)]

use lipjaw::contact::ContactSurface;
use lipjaw::fem::{ForceContributor, GradientSink};
use lipjaw::nalgebra::{DMatrix, DVector};
use lipjaw::{Mat3, Vec3};
use std::collections::HashMap;

/// Dense gradient and Hessian over all nodes (3 DOF each).
pub struct DenseSink {
    pub grad: DVector<f64>,
    pub hess: DMatrix<f64>,
    pub gradient_writes: usize,
    pub hessian_writes: usize,
}

impl DenseSink {
    pub fn new(nodes: usize) -> Self {
        Self {
            grad: DVector::zeros(3 * nodes),
            hess: DMatrix::zeros(3 * nodes, 3 * nodes),
            gradient_writes: 0,
            hessian_writes: 0,
        }
    }
    pub fn node_grad(&self, n: usize) -> Vec3 {
        Vec3::new(self.grad[3 * n], self.grad[3 * n + 1], self.grad[3 * n + 2])
    }
}

impl GradientSink for DenseSink {
    fn add_gradient(&mut self, node: usize, g: Vec3) {
        self.gradient_writes += 1;
        for a in 0..3 {
            self.grad[3 * node + a] += g[a];
        }
    }
    fn add_hessian(&mut self, i: usize, j: usize, h: &Mat3) {
        self.hessian_writes += 1;
        for a in 0..3 {
            for b in 0..3 {
                self.hess[(3 * i + a, 3 * j + b)] += h[(a, b)];
            }
        }
    }
}

/// Energy, gradient and Hessian of a contributor at `x`.
pub fn evaluate(c: &mut dyn ForceContributor, x: &[Vec3]) -> (f64, DenseSink) {
    let mut sink = DenseSink::new(x.len());
    let e = c.add_contributions(x, &mut sink);
    (e, sink)
}

/// xorshift64*: deterministic, dependency-free.
pub struct Rng(u64);
impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    pub fn vec(&mut self, half: f64) -> Vec3 {
        Vec3::new(
            self.range(-half, half),
            self.range(-half, half),
            self.range(-half, half),
        )
    }
}

/// A (n+1)×(n+1) node grid of spacing h in the plane z = z0, starting at `origin`, appended to
/// `x`; returns its surface (quads counter-clockwise seen from +z when `up`, else from −z).
pub fn plane_grid(x: &mut Vec<Vec3>, origin: Vec3, n: usize, h: f64, up: bool) -> ContactSurface {
    let base = x.len();
    for j in 0..=n {
        for i in 0..=n {
            x.push(origin + Vec3::new(i as f64 * h, j as f64 * h, 0.0));
        }
    }
    let id = |i: usize, j: usize| base + j * (n + 1) + i;
    let mut quads = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let q = [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)];
            quads.push(if up { q } else { [q[0], q[3], q[2], q[1]] });
        }
    }
    ContactSurface::from_quads(&quads)
}

/// Nodes on linear springs to anchors, with external loads, plus one contributor.
pub struct SpringSystem {
    pub anchors: Vec<Vec3>,
    /// Spring stiffness per node and axis (N/m); 0 means no spring.
    pub springs: Vec<Vec3>,
    pub loads: Vec<Vec3>,
    /// Fixed nodes are not unknowns.
    pub fixed: Vec<bool>,
}

impl SpringSystem {
    /// Spring force on node n (N), acting on the node.
    pub fn spring_force(&self, x: &[Vec3], n: usize) -> Vec3 {
        -(x[n] - self.anchors[n]).component_mul(&self.springs[n])
    }

    /// Residual R = ∂Π/∂x (N) and tangent over all DOFs.
    fn residual(&self, c: &mut dyn ForceContributor, x: &[Vec3]) -> (DVector<f64>, DMatrix<f64>) {
        let (_, sink) = evaluate(c, x);
        let mut r = sink.grad.clone();
        let mut k = sink.hess.clone();
        for n in 0..x.len() {
            let f = (x[n] - self.anchors[n]).component_mul(&self.springs[n]) - self.loads[n];
            for a in 0..3 {
                r[3 * n + a] += f[a];
                k[(3 * n + a, 3 * n + a)] += self.springs[n][a];
            }
        }
        (r, k)
    }

    /// Total potential: contact + springs − loads·x (J).
    fn energy(&self, c: &mut dyn ForceContributor, x: &[Vec3]) -> f64 {
        let (e, _) = evaluate(c, x);
        e + (0..x.len())
            .map(|n| {
                let d = x[n] - self.anchors[n];
                0.5 * d.dot(&d.component_mul(&self.springs[n])) - self.loads[n].dot(&x[n])
            })
            .sum::<f64>()
    }

    fn free_residual(&self, c: &mut dyn ForceContributor, x: &[Vec3], free: &[usize]) -> f64 {
        let (r, _) = self.residual(c, x);
        free.iter().map(|&d| r[d].abs()).fold(0.0, f64::max)
    }

    /// Newton with a backtracking (Armijo) line search on the total potential, to ‖R‖∞ ≤ tol
    /// (N) on the free DOFs; returns the iteration count.
    pub fn solve(&self, c: &mut dyn ForceContributor, x: &mut [Vec3], tol: f64) -> usize {
        let free: Vec<usize> = (0..3 * x.len()).filter(|d| !self.fixed[d / 3]).collect();
        for it in 0..60 {
            let (r, k) = self.residual(c, x);
            let rf = DVector::from_iterator(free.len(), free.iter().map(|&d| r[d]));
            if std::env::var("TRACE").is_ok() {
                println!("it {it} |R| {:.3e} x0 {:?}", rf.amax(), x[0]);
            }
            if rf.amax() <= tol {
                return it;
            }
            let kf = DMatrix::from_fn(free.len(), free.len(), |a, b| k[(free[a], free[b])]);
            let du = kf.lu().solve(&(-&rf)).expect("tangent is singular");
            let e0 = self.energy(c, x);
            let slope = rf.dot(&du);
            let x0 = x.to_vec();
            let mut alpha = 1.0;
            for _ in 0..30 {
                for (a, &d) in free.iter().enumerate() {
                    x[d / 3][d % 3] = x0[d / 3][d % 3] + alpha * du[a];
                }
                // Energy (Armijo) or, once energy differences drown in round-off, the residual.
                if slope >= 0.0
                    || self.energy(c, x) <= e0 + 1e-4 * alpha * slope
                    || self.free_residual(c, x, &free) < 0.5 * rf.amax()
                {
                    break;
                }
                alpha *= 0.5;
            }
        }
        panic!("Newton did not converge in 60 iterations");
    }
}

/// Gradient and Hessian blocks written by a contributor, by node and node pair.
#[derive(Default)]
pub struct SparseSink {
    pub g: HashMap<usize, Vec3>,
    pub h: HashMap<(usize, usize), Mat3>,
}

impl GradientSink for SparseSink {
    fn add_gradient(&mut self, node: usize, g: Vec3) {
        *self.g.entry(node).or_insert_with(Vec3::zeros) += g;
    }
    fn add_hessian(&mut self, i: usize, j: usize, h: &Mat3) {
        *self.h.entry((i, j)).or_insert_with(Mat3::zeros) += h;
    }
}
