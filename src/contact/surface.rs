//! Master surfaces: triangles over nodes of the global node array, with the topology needed for
//! inside/outside classification at edges and vertices.

use super::ContactError;
use crate::Vec3;

/// A triangulated contact surface over global node indices.
///
/// **Normal convention**: the outward normal of triangle (a, b, c) is
/// `(x_b − x_a)×(x_c − x_a)`, i.e. the vertices run counter-clockwise seen from the side the
/// slave nodes approach from (outside the body). A slave node is penetrating when it lies on the
/// negative side. Quads (a, b, c, d) follow the same rule and are split along a→c.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSurface {
    triangles: Vec<[usize; 3]>,
}

impl ContactSurface {
    /// A surface from triangles over global node indices (outward by counter-clockwise winding).
    pub fn from_triangles(triangles: Vec<[usize; 3]>) -> Self {
        Self { triangles }
    }

    /// A surface from quads (e.g. boundary faces of a hexahedral mesh, counter-clockwise seen
    /// from outside), each split into (a, b, c) and (a, c, d).
    pub fn from_quads(quads: &[[usize; 4]]) -> Self {
        let mut triangles = Vec::with_capacity(2 * quads.len());
        for q in quads {
            triangles.push([q[0], q[1], q[2]]);
            triangles.push([q[0], q[2], q[3]]);
        }
        Self { triangles }
    }

    /// The triangles (global node indices).
    pub fn triangles(&self) -> &[[usize; 3]] {
        &self.triangles
    }

    /// Every node of the surface, sorted, without repetition.
    pub fn nodes(&self) -> Vec<usize> {
        let mut n: Vec<usize> = self.triangles.iter().flatten().copied().collect();
        n.sort_unstable();
        n.dedup();
        n
    }

    /// Tributary area (m²) of each node of `nodes` on this surface at positions `x`: one third of
    /// the area of every incident triangle. Nodes not on the surface get 0.
    pub fn tributary_areas(&self, nodes: &[usize], x: &[Vec3]) -> Vec<f64> {
        let mut lookup = std::collections::HashMap::with_capacity(nodes.len());
        for (k, &n) in nodes.iter().enumerate() {
            lookup.insert(n, k);
        }
        let mut areas = vec![0.0; nodes.len()];
        for t in &self.triangles {
            let area = 0.5 * (x[t[1]] - x[t[0]]).cross(&(x[t[2]] - x[t[0]])).norm();
            for v in t {
                if let Some(&k) = lookup.get(v) {
                    areas[k] += area / 3.0;
                }
            }
        }
        areas
    }

    /// Checks indices and rest-state triangle areas.
    pub(crate) fn validate(&self, node_count: usize, rest: &[Vec3]) -> Result<(), ContactError> {
        if self.triangles.is_empty() {
            return Err(ContactError::EmptyMaster);
        }
        for (k, t) in self.triangles.iter().enumerate() {
            if t.iter().any(|&v| v >= node_count) {
                return Err(ContactError::NodeOutOfRange {
                    what: "master triangle",
                    index: k,
                });
            }
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return Err(ContactError::DegenerateTriangle { triangle: k });
            }
            let c = (rest[t[1]] - rest[t[0]]).cross(&(rest[t[2]] - rest[t[0]]));
            let area2 = c.norm();
            if area2.is_nan() || area2 <= 0.0 {
                return Err(ContactError::DegenerateTriangle { triangle: k });
            }
        }
        Ok(())
    }
}

/// Local topology of a master surface: compact vertex numbering and adjacency, built once.
#[derive(Debug, Clone)]
pub(crate) struct SurfaceTopology {
    /// Global node of each local vertex.
    pub vertex_nodes: Vec<usize>,
    /// Triangles in local vertex numbers.
    pub triangles: Vec<[u32; 3]>,
    /// For each triangle and local edge k (vertices k, k+1 mod 3), the neighbouring triangle
    /// across it, or `u32::MAX` on a boundary (or non-manifold) edge.
    pub neighbours: Vec<[u32; 3]>,
    /// Vertex → incident triangles, CSR offsets and entries.
    pub vertex_tri_offsets: Vec<u32>,
    /// Vertex → incident triangles, CSR entries.
    pub vertex_tris: Vec<u32>,
}

impl SurfaceTopology {
    pub fn new(surface: &ContactSurface) -> Self {
        let vertex_nodes = surface.nodes();
        let local = |n: usize| vertex_nodes.binary_search(&n).expect("node of surface") as u32;
        let triangles: Vec<[u32; 3]> = surface
            .triangles
            .iter()
            .map(|t| [local(t[0]), local(t[1]), local(t[2])])
            .collect();
        let nv = vertex_nodes.len();
        let mut counts = vec![0u32; nv + 1];
        for t in &triangles {
            for &v in t {
                counts[v as usize + 1] += 1;
            }
        }
        for i in 0..nv {
            counts[i + 1] += counts[i];
        }
        let offsets = counts.clone();
        let mut fill = counts;
        let mut vertex_tris = vec![0u32; offsets[nv] as usize];
        for (ti, t) in triangles.iter().enumerate() {
            for &v in t {
                vertex_tris[fill[v as usize] as usize] = ti as u32;
                fill[v as usize] += 1;
            }
        }
        // Edge neighbours through the vertex → triangle lists (manifold edges only).
        let mut neighbours = vec![[u32::MAX; 3]; triangles.len()];
        for (ti, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (u, w) = (t[k], t[(k + 1) % 3]);
                let mut found = u32::MAX;
                let mut count = 0;
                let (lo, hi) = (
                    offsets[u as usize] as usize,
                    offsets[u as usize + 1] as usize,
                );
                for &other in &vertex_tris[lo..hi] {
                    if other as usize != ti && triangles[other as usize].contains(&w) {
                        found = other;
                        count += 1;
                    }
                }
                neighbours[ti][k] = if count == 1 { found } else { u32::MAX };
            }
        }
        Self {
            vertex_nodes,
            triangles,
            neighbours,
            vertex_tri_offsets: offsets,
            vertex_tris,
        }
    }
}
