//! Node-to-surface contact: slave nodes against a triangulated master surface, penalty with a
//! consistent tangent and augmented-Lagrangian multipliers.

use parry3d_f64::math::Vector as PVec;
use parry3d_f64::partitioning::BvhNode;
use parry3d_f64::shape::{TriMesh, TriMeshFlags};

use super::geometry::{
    Closest, Feature, GapDerivatives, closest_point_on_triangle, gap_face, gap_feature,
};
use super::surface::{ContactSurface, SurfaceTopology};
use super::{ContactError, ContactParams, ContactStats};
use crate::fem::{ForceContributor, GradientSink};
use crate::{Mat3, Vec3};

/// Conversion to parry's glam vector; the only place the contact module meets glam.
#[inline]
fn to_parry(v: &Vec3) -> PVec {
    PVec::new(v.x, v.y, v.z)
}

/// Lower bound of the distance from `p` to a BVH node's box, shrunk by `drift` (how far any
/// master vertex may have moved since the last refit), so pruning stays conservative.
#[inline]
fn box_distance(node: &BvhNode, p: &Vec3, drift: f64) -> f64 {
    let mins = node.mins();
    let maxs = node.maxs();
    let dx = (mins.x - p.x).max(p.x - maxs.x).max(0.0);
    let dy = (mins.y - p.y).max(p.y - maxs.y).max(0.0);
    let dz = (mins.z - p.z).max(p.z - maxs.z).max(0.0);
    ((dx * dx + dy * dy + dz * dz).sqrt() - drift).max(0.0)
}

/// Smoothed contact law: force magnitude k·φ(s) in the effective penetration s = λ/k − g.
/// φ = 0 for s ≤ −δ/2, (s + δ/2)²/(2δ) for |s| < δ/2, s beyond: C¹ in s, so the tangent has no
/// jump at the onset (no chatter of the active set) and the law is exactly linear once in
/// contact, which makes the augmented-Lagrangian fixed point g = 0 exact.
/// Returns (Φ, φ, φ′) with Φ = ∫φ.
#[inline]
pub(crate) fn contact_law(s: f64, delta: f64) -> Option<(f64, f64, f64)> {
    let h = 0.5 * delta;
    if s <= -h {
        None
    } else if s < h {
        let u = s + h;
        Some((u * u * u / (6.0 * delta), u * u / (2.0 * delta), u / delta))
    } else {
        Some((0.5 * s * s + delta * delta / 24.0, s, 1.0))
    }
}

/// Slave nodes against a master surface of triangles whose vertices are nodes of the global
/// array (deformable, or constrained nodes that stand for a rigid body).
///
/// **Gap.** For slave node s with closest point x_p on the master surface (searched within
/// [`ContactParams::search_distance`]), g = σ|x_s − x_p|, σ = −1 behind the outward normal
/// (see [`ContactSurface`] for the winding convention). Inside a face this is the plane distance
/// `n·(x_s − x_a)`; on edges and vertices the distance to the feature, signed by the
/// angle-weighted pseudo-normal.
///
/// **Potential.** With penalty k_s = ε_N·A_s (N/m; ε_N = [`ContactParams::penalty`] in N/m³,
/// A_s the slave's tributary area in m²) and multiplier λ_s (N), the effective penetration is
/// s = λ_s/k_s − g and E = Σ_s k_s Φ(s), Φ the integral of the smoothed ramp φ (onset width
/// δ = [`ContactParams::onset_width`]). Force on the slave: −∇E = k φ(s) ∇g, equal and opposite
/// to the forces on the master nodes (distributed by the barycentric weights), so momentum is
/// conserved. λ is constant within a step; [`ForceContributor::accept_step`] updates
/// λ ← k φ(s) (= max(0, λ + k·penetration) in contact), driving the penetration of a resting
/// contact to zero over steps (Uzawa / augmented Lagrangian, Laursen 2002 §5.3).
///
/// **Tangent.** ∇²E = k φ′ ∇g∇gᵀ − k φ ∇²g, with ∇²g exact in the face regime (normal
/// variation included) and on concave edges and vertices (σ < 0). On a convex edge or vertex
/// (σ > 0, reachable only through the AL offset or the onset band) the curvature term is
/// −kφ(I − r̂r̂ᵀ)/|r|-like: negative and unbounded as |r| → 0; it is left out there (Gauss–Newton),
/// which keeps the tangent positive semi-definite and changes only the convergence rate there,
/// never the equilibrium.
///
/// **Search.** One parry `TriMesh` (flag `DEFORMABLE`) is built at construction and refitted
/// with `set_vertices` whenever a master node moved; it is never rebuilt. The search is a
/// best-first BVH descent with this module's own point–triangle routine (so it can skip the
/// slave's own triangles and needs no pseudo-normal rebuild inside parry).
///
/// **Sparsity.** [`ForceContributor::coupling_pairs`] declares, for each slave, the nodes of every
/// master triangle within [`ContactParams::pair_radius`] of its rest position, and the edges of
/// those triangles. A contact found outside that set is still evaluated (the engine drops the
/// undeclared blocks) and counted in [`ContactStats::outside_pattern`].
pub struct NodeToSurfaceContact {
    name: String,
    params: ContactParams,
    slaves: Vec<usize>,
    /// k_s = ε_N A_s (N/m).
    stiffness: Vec<f64>,
    /// λ_s (N).
    multipliers: Vec<f64>,
    /// Local vertex of each slave on the master surface, or `u32::MAX`.
    slave_on_master: Vec<u32>,
    topo: SurfaceTopology,
    mesh: TriMesh,
    /// Master vertex positions at the last refit (local numbering).
    tree_x: Vec<Vec3>,
    /// Reused buffer for `set_vertices`.
    scratch: Vec<PVec>,
    /// Slave → candidate master nodes (sorted global indices), CSR.
    cand_offsets: Vec<usize>,
    cand_nodes: Vec<usize>,
    /// Master triangles within the pair radius of some slave.
    cand_triangle: Vec<bool>,
    stats: ContactStats,
}

impl NodeToSurfaceContact {
    /// Builds the contact.
    ///
    /// - `name`: for logs and counters.
    /// - `slaves`: global indices of the slave nodes.
    /// - `slave_areas`: tributary area of each slave (m², > 0), e.g. from
    ///   [`ContactSurface::tributary_areas`] of the slave side's own surface.
    /// - `master`: the master surface (outward normals by counter-clockwise winding).
    /// - `rest`: rest positions of all nodes (m): builds the tree and the coupling pattern.
    /// - `params`: see [`ContactParams`].
    pub fn new(
        name: impl Into<String>,
        slaves: Vec<usize>,
        slave_areas: &[f64],
        master: &ContactSurface,
        rest: &[Vec3],
        params: ContactParams,
    ) -> Result<Self, ContactError> {
        params.validate()?;
        if slave_areas.len() != slaves.len() {
            return Err(ContactError::AreaCount {
                slaves: slaves.len(),
                areas: slave_areas.len(),
            });
        }
        for (k, &s) in slaves.iter().enumerate() {
            if s >= rest.len() {
                return Err(ContactError::NodeOutOfRange {
                    what: "slave node",
                    index: k,
                });
            }
            let a = slave_areas[k];
            if !(a.is_finite() && a > 0.0) {
                return Err(ContactError::BadArea { slave: s, area: a });
            }
        }
        master.validate(rest.len(), rest)?;
        let topo = SurfaceTopology::new(master);
        let tree_x: Vec<Vec3> = topo.vertex_nodes.iter().map(|&n| rest[n]).collect();
        let scratch: Vec<PVec> = tree_x.iter().map(to_parry).collect();
        let indices = topo.triangles.clone();
        let mesh = TriMesh::with_flags(scratch.clone(), indices, TriMeshFlags::DEFORMABLE)
            .map_err(|e| ContactError::Tree(format!("{e:?}")))?;
        let slave_on_master: Vec<u32> = slaves
            .iter()
            .map(|s| {
                topo.vertex_nodes
                    .binary_search(s)
                    .map_or(u32::MAX, |v| v as u32)
            })
            .collect();
        let stiffness = slave_areas.iter().map(|a| params.penalty * a).collect();
        let multipliers = vec![0.0; slaves.len()];

        // Rest-state candidate sets for the fixed sparsity pattern.
        let mut cand_offsets = Vec::with_capacity(slaves.len() + 1);
        let mut cand_nodes = Vec::new();
        let mut cand_triangle = vec![false; topo.triangles.len()];
        cand_offsets.push(0);
        let radius = params.pair_radius;
        for (k, &s) in slaves.iter().enumerate() {
            let p = rest[s];
            let start = cand_nodes.len();
            for ti in mesh
                .bvh()
                .leaves(|node: &BvhNode| box_distance(node, &p, 0.0) <= radius)
            {
                let t = topo.triangles[ti as usize];
                if params.exclude_self && t.contains(&slave_on_master[k]) {
                    continue;
                }
                let [a, b, c] = t.map(|v| &tree_x[v as usize]);
                if closest_point_on_triangle(&p, a, b, c).dist <= radius {
                    cand_triangle[ti as usize] = true;
                    for v in t {
                        cand_nodes.push(topo.vertex_nodes[v as usize]);
                    }
                }
            }
            cand_nodes[start..].sort_unstable();
            let mut w = start;
            for r in start..cand_nodes.len() {
                if r == start || cand_nodes[r] != cand_nodes[w - 1] {
                    cand_nodes[w] = cand_nodes[r];
                    w += 1;
                }
            }
            cand_nodes.truncate(w);
            cand_offsets.push(cand_nodes.len());
        }
        let stats = ContactStats {
            tree_builds: 1,
            ..ContactStats::default()
        };
        Ok(Self {
            name: name.into(),
            params,
            slaves,
            stiffness,
            multipliers,
            slave_on_master,
            topo,
            mesh,
            tree_x,
            scratch,
            cand_offsets,
            cand_nodes,
            cand_triangle,
            stats,
        })
    }

    /// The slave nodes (global indices).
    pub fn slaves(&self) -> &[usize] {
        &self.slaves
    }

    /// Multipliers λ_s (N), one per slave, in the order of [`Self::slaves`].
    pub fn multipliers(&self) -> &[f64] {
        &self.multipliers
    }

    /// Penalty stiffness k_s = ε_N A_s (N/m) of each slave.
    pub fn stiffness(&self) -> &[f64] {
        &self.stiffness
    }

    /// The parameters.
    pub fn params(&self) -> &ContactParams {
        &self.params
    }

    /// Counters (tree builds and refits, queries, active contacts…).
    pub fn stats(&self) -> &ContactStats {
        &self.stats
    }

    /// Signed gap (m) of every slave at `x`, `None` where no master lies within the search
    /// distance. Allocates; meant for diagnostics and tests.
    pub fn gaps(&self, x: &[Vec3]) -> Vec<Option<f64>> {
        let drift = self.drift(x);
        (0..self.slaves.len())
            .map(|k| {
                self.evaluate(k, x, drift, false, f64::INFINITY)
                    .map(|(d, _)| d.g)
            })
            .collect()
    }

    /// Contact force magnitude k φ(s) (N) on every slave at `x`.
    pub fn normal_forces(&self, x: &[Vec3]) -> Vec<f64> {
        let drift = self.drift(x);
        (0..self.slaves.len())
            .map(|k| {
                self.evaluate(k, x, drift, false, f64::INFINITY)
                    .and_then(|(d, _)| self.law(k, d.g))
                    .map_or(0.0, |(_, phi, _)| self.stiffness[k] * phi)
            })
            .collect()
    }

    /// Largest distance any master vertex moved since the last refit (m).
    fn drift(&self, x: &[Vec3]) -> f64 {
        let mut d2: f64 = 0.0;
        for (v, &n) in self.topo.vertex_nodes.iter().enumerate() {
            d2 = d2.max((x[n] - self.tree_x[v]).norm_squared());
        }
        d2.sqrt()
    }

    /// Refits the tree to `x` if any master node moved; never rebuilds it.
    fn refit(&mut self, x: &[Vec3]) {
        if self.drift(x) == 0.0 {
            return;
        }
        for (v, &n) in self.topo.vertex_nodes.iter().enumerate() {
            self.tree_x[v] = x[n];
            self.scratch[v] = to_parry(&x[n]);
        }
        self.mesh.set_vertices(&self.scratch);
        self.stats.tree_refits += 1;
    }

    #[inline]
    fn law(&self, k: usize, g: f64) -> Option<(f64, f64, f64)> {
        let kk = self.stiffness[k];
        contact_law(self.multipliers[k] / kk - g, self.params.onset_width)
    }

    /// Closest master feature of slave `k` and the gap with its derivatives; node list (slave
    /// first) in the second value. `drift` bounds the master motion since the last refit.
    /// Returns `None` early, before any derivative, when the gap is ≥ `g_max`.
    fn evaluate(
        &self,
        k: usize,
        x: &[Vec3],
        drift: f64,
        with_hessian: bool,
        g_max: f64,
    ) -> Option<(GapDerivatives, [usize; 4])> {
        let p = x[self.slaves[k]];
        let exclude = if self.params.exclude_self {
            self.slave_on_master[k]
        } else {
            u32::MAX
        };
        let topo = &self.topo;
        let vx = |v: u32| &x[topo.vertex_nodes[v as usize]];
        let (ti, (_, cl)): (u32, (f64, Closest)) = self.mesh.bvh().find_best(
            self.params.search_distance,
            |node: &BvhNode, _| box_distance(node, &p, drift),
            |ti, _| {
                let t = topo.triangles[ti as usize];
                if t.contains(&exclude) {
                    return None;
                }
                let c = closest_point_on_triangle(&p, vx(t[0]), vx(t[1]), vx(t[2]));
                Some((c.dist, c))
            },
        )?;
        let t = topo.triangles[ti as usize];
        let gn = t.map(|v| topo.vertex_nodes[v as usize]);
        let s = self.slaves[k];
        match cl.feature {
            Feature::Face => {
                if self.unit_normal(ti, x).dot(&(p - x[gn[0]])) >= g_max {
                    return None;
                }
                let d = gap_face(&p, &x[gn[0]], &x[gn[1]], &x[gn[2]])?;
                Some((d, [s, gn[0], gn[1], gn[2]]))
            }
            Feature::Edge(i, j, tpar) => {
                let (i, j) = (i as usize, j as usize);
                let (xi, xj) = (&x[gn[i]], &x[gn[j]]);
                let e = xj - xi;
                let r = p - xi - e * tpar;
                let edge_k = match (i, j) {
                    (0, 1) => 0,
                    (1, 2) => 1,
                    _ => 2,
                };
                let pn = self.edge_pseudo_normal(ti, edge_k, x);
                if (if r.dot(&pn) <= 0.0 { -cl.dist } else { cl.dist }) >= g_max {
                    return None;
                }
                let d = gap_feature(
                    &r,
                    &[1.0, -(1.0 - tpar), -tpar],
                    Some(&e),
                    &pn,
                    with_hessian,
                );
                Some((d, [s, gn[i], gn[j], usize::MAX]))
            }
            Feature::Vertex(i) => {
                let v = t[i as usize];
                let r = p - vx(v);
                let pn = self.vertex_pseudo_normal(v, x);
                if (if r.dot(&pn) <= 0.0 { -cl.dist } else { cl.dist }) >= g_max {
                    return None;
                }
                let d = gap_feature(&r, &[1.0, -1.0], None, &pn, with_hessian);
                Some((d, [s, gn[i as usize], usize::MAX, usize::MAX]))
            }
        }
    }

    fn unit_normal(&self, ti: u32, x: &[Vec3]) -> Vec3 {
        let t = self.topo.triangles[ti as usize];
        let [a, b, c] = t.map(|v| x[self.topo.vertex_nodes[v as usize]]);
        (b - a)
            .cross(&(c - a))
            .try_normalize(0.0)
            .unwrap_or_else(Vec3::zeros)
    }

    /// Edge pseudo-normal: the sum of the unit normals of the (one or two) adjacent triangles.
    fn edge_pseudo_normal(&self, ti: u32, edge_k: usize, x: &[Vec3]) -> Vec3 {
        let mut n = self.unit_normal(ti, x);
        let nb = self.topo.neighbours[ti as usize][edge_k];
        if nb != u32::MAX {
            n += self.unit_normal(nb, x);
        }
        n
    }

    /// Vertex pseudo-normal: incident unit normals weighted by the incident angle.
    fn vertex_pseudo_normal(&self, v: u32, x: &[Vec3]) -> Vec3 {
        let topo = &self.topo;
        let (lo, hi) = (
            topo.vertex_tri_offsets[v as usize] as usize,
            topo.vertex_tri_offsets[v as usize + 1] as usize,
        );
        let mut n = Vec3::zeros();
        for &ti in &topo.vertex_tris[lo..hi] {
            let t = topo.triangles[ti as usize];
            let pos = t.iter().position(|&w| w == v).unwrap_or(0);
            let xv = x[topo.vertex_nodes[v as usize]];
            let x1 = x[topo.vertex_nodes[t[(pos + 1) % 3] as usize]];
            let x2 = x[topo.vertex_nodes[t[(pos + 2) % 3] as usize]];
            let angle = (x1 - xv).angle(&(x2 - xv));
            n += self.unit_normal(ti, x) * angle;
        }
        n
    }

    fn in_pattern(&self, k: usize, node: usize) -> bool {
        self.cand_nodes[self.cand_offsets[k]..self.cand_offsets[k + 1]]
            .binary_search(&node)
            .is_ok()
    }
}

impl ForceContributor for NodeToSurfaceContact {
    fn coupling_pairs(&self, out: &mut Vec<(usize, usize)>) {
        for (k, &s) in self.slaves.iter().enumerate() {
            for &m in &self.cand_nodes[self.cand_offsets[k]..self.cand_offsets[k + 1]] {
                if m != s {
                    out.push((s, m));
                }
            }
        }
        for (ti, t) in self.topo.triangles.iter().enumerate() {
            if self.cand_triangle[ti] {
                let g = t.map(|v| self.topo.vertex_nodes[v as usize]);
                out.push((g[0], g[1]));
                out.push((g[1], g[2]));
                out.push((g[0], g[2]));
            }
        }
    }

    /// Writes every block of the full symmetric Hessian: (i, j) and (j, i) both, i ≠ j.
    #[allow(clippy::needless_range_loop)] // block-index algebra reads clearer with indices
    fn add_contributions(&mut self, x: &[Vec3], sink: &mut dyn GradientSink) -> f64 {
        self.refit(x);
        self.stats.evaluations += 1;
        let mut energy = 0.0;
        let mut active = 0;
        let mut outside = 0;
        for k in 0..self.slaves.len() {
            self.stats.queries += 1;
            // Forces start at g = λ/k + δ/2; skip the derivatives of anything beyond.
            let g_max = self.multipliers[k] / self.stiffness[k] + 0.5 * self.params.onset_width;
            let Some((d, nodes)) = self.evaluate(k, x, 0.0, true, g_max) else {
                continue;
            };
            let Some((big_phi, phi, dphi)) = self.law(k, d.g) else {
                continue;
            };
            active += 1;
            let kk = self.stiffness[k];
            energy += kk * big_phi;
            // Curvature of g on convex edges/vertices is left out (see the type's docs).
            let curvature = d.has_curvature && (d.n == 4 || d.g < 0.0);
            let n = d.n;
            if (1..n).any(|a| !self.in_pattern(k, nodes[a])) {
                outside += 1;
            }
            for a in 0..n {
                sink.add_gradient(nodes[a], d.grad[a] * (-kk * phi));
            }
            for a in 0..n {
                for b in 0..n {
                    let mut h: Mat3 = d.grad[a] * d.grad[b].transpose() * (kk * dphi);
                    if curvature {
                        h -= d.hess[a][b] * (kk * phi);
                    }
                    sink.add_hessian(nodes[a], nodes[b], &h);
                }
            }
        }
        self.stats.active = active;
        self.stats.outside_pattern += outside;
        energy
    }

    fn accept_step(&mut self, x: &[Vec3]) {
        self.refit(x);
        if !self.params.augmented_lagrangian {
            return;
        }
        for k in 0..self.slaves.len() {
            let lambda = self
                .evaluate(k, x, 0.0, false, f64::INFINITY)
                .and_then(|(d, _)| self.law(k, d.g))
                .map_or(0.0, |(_, phi, _)| self.stiffness[k] * phi);
            self.multipliers[k] = lambda;
        }
        self.stats.multiplier_updates += 1;
    }

    fn state(&self) -> Vec<f64> {
        self.multipliers.clone()
    }

    fn set_state(&mut self, state: &[f64]) {
        // A wrong length is a caller bug; keep the multipliers rather than panic mid-run.
        if state.len() == self.multipliers.len() {
            self.multipliers.copy_from_slice(state);
        }
    }

    fn max_penetration(&self, x: &[Vec3]) -> f64 {
        let drift = self.drift(x);
        (0..self.slaves.len())
            .filter_map(|k| self.evaluate(k, x, drift, false, f64::INFINITY))
            .fold(0.0, |m: f64, (d, _)| m.max(-d.g))
    }

    /// One entry per slave (0 where it finds no segment), so the per-point increase bound
    /// compares each slave with itself.
    fn penetrations(&self, x: &[Vec3]) -> Vec<f64> {
        self.gaps(x)
            .into_iter()
            .map(|g| g.map_or(0.0, |g| (-g).max(0.0)))
            .collect()
    }

    fn name(&self) -> &str {
        &self.name
    }
}
