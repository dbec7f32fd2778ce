//! Mesh quality: the scaled Jacobian of hexahedra.

use crate::Vec3;
use crate::mesh::HexMesh;

/// Corner neighbours of each hex node (edges along ξ, η, ζ in right-handed order).
const CORNER_EDGES: [[usize; 3]; 8] = [
    [1, 3, 4],
    [2, 0, 5],
    [3, 1, 6],
    [0, 2, 7],
    [7, 5, 0],
    [4, 6, 1],
    [5, 7, 2],
    [6, 4, 3],
];

/// Minimum over the eight corners of det[e1 e2 e3]/(|e1||e2||e3|) (1 for a cube, ≤ 0 inverted).
pub fn scaled_jacobian(x: &[Vec3; 8]) -> f64 {
    let mut m = f64::INFINITY;
    for (c, e) in CORNER_EDGES.iter().enumerate() {
        let a = x[e[0]] - x[c];
        let b = x[e[1]] - x[c];
        let d = x[e[2]] - x[c];
        let n = a.norm() * b.norm() * d.norm();
        let sj = if n > 0.0 {
            a.cross(&b).dot(&d) / n
        } else {
            -1.0
        };
        m = m.min(sj);
    }
    m
}

/// Element count, node count and quality of a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshReport {
    /// Hexahedra.
    pub elements: usize,
    /// Nodes used by elements.
    pub nodes: usize,
    /// Minimum scaled Jacobian over all elements.
    pub min_scaled_jacobian: f64,
    /// The element with that minimum.
    pub worst_element: usize,
    /// Median edge length (mm).
    pub median_edge_mm: f64,
    /// Deep nodes the generator moved off the teeth so that no deep face cuts them at rest by
    /// more than the penetration tolerance (`lift_faces_off_teeth` in the generator).
    pub lifted_nodes: usize,
    /// The largest of those moves (mm).
    pub max_lift_mm: f64,
}

impl MeshReport {
    /// Measures a mesh (positions in m).
    pub fn of(mesh: &HexMesh, face_nodes: usize) -> Self {
        let mut min_sj = f64::INFINITY;
        let mut worst_element = 0;
        let mut edges = Vec::with_capacity(mesh.elements.len() * 12);
        const EDGES: [(usize, usize); 12] = [
            (0, 1),
            (1, 2),
            (2, 3),
            (3, 0),
            (4, 5),
            (5, 6),
            (6, 7),
            (7, 4),
            (0, 4),
            (1, 5),
            (2, 6),
            (3, 7),
        ];
        for (i, e) in mesh.elements.iter().enumerate() {
            let x: [Vec3; 8] = std::array::from_fn(|k| mesh.nodes[e[k]]);
            let sj = scaled_jacobian(&x);
            // A NaN (a collapsed edge) counts as the worst.
            if sj.is_nan() || sj < min_sj {
                min_sj = if sj.is_nan() { f64::NEG_INFINITY } else { sj };
                worst_element = i;
            }
            for (a, b) in EDGES {
                edges.push((x[a] - x[b]).norm() * 1e3);
            }
        }
        edges.sort_by(|a, b| a.total_cmp(b));
        MeshReport {
            elements: mesh.elements.len(),
            nodes: face_nodes,
            min_scaled_jacobian: min_sj,
            worst_element,
            median_edge_mm: edges.get(edges.len() / 2).copied().unwrap_or(0.0),
            lifted_nodes: 0,
            max_lift_mm: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_cube_is_one_and_inverted_is_negative() {
        let m = HexMesh::structured_box(Vec3::new(1.0, 1.0, 1.0), [1, 1, 1]);
        let x: [Vec3; 8] = std::array::from_fn(|k| m.nodes[m.elements[0][k]]);
        assert!((scaled_jacobian(&x) - 1.0).abs() < 1e-12);
        let mut y = x;
        y.swap(0, 4);
        y.swap(1, 5);
        y.swap(2, 6);
        y.swap(3, 7);
        assert!(scaled_jacobian(&y) < 0.0);
    }
}
