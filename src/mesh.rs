//! Hexahedral meshes: nodes, 8-node elements, named sets.
//!
//! Node order within an element follows VTK's hexahedron (cell type 12): nodes 0–3 go
//! counter-clockwise around the bottom face (seen from outside along −ζ... i.e. the face at ζ = −1),
//! nodes 4–7 likewise on the top face, node i+4 above node i. In the reference element node k sits
//! at (ξ, η, ζ) = `HEX_NODE_COORDS[k]`.

use crate::Vec3;
use std::collections::BTreeMap;

/// Reference coordinates of the hexahedron's nodes.
pub const HEX_NODE_COORDS: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

/// The six faces of a hexahedron in [`HEX_NODE_COORDS`] numbering, each counter-clockwise seen
/// from outside the element.
pub const HEX_FACES: [[usize; 4]; 6] = [
    [0, 3, 2, 1],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [2, 3, 7, 6],
    [0, 4, 7, 3],
    [1, 2, 6, 5],
];

/// A mesh of 8-node hexahedra. Positions in metres.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HexMesh {
    /// Reference (rest) node positions.
    pub nodes: Vec<Vec3>,
    /// Element connectivity (indices into `nodes`).
    pub elements: Vec<[usize; 8]>,
    /// Named element sets.
    pub element_sets: BTreeMap<String, Vec<usize>>,
    /// Named node sets.
    pub node_sets: BTreeMap<String, Vec<usize>>,
}

impl HexMesh {
    /// A structured box mesh of `n[0]×n[1]×n[2]` elements spanning `[0, size]` (metres).
    pub fn structured_box(size: Vec3, n: [usize; 3]) -> HexMesh {
        let idx = |i: usize, j: usize, k: usize| (k * (n[1] + 1) + j) * (n[0] + 1) + i;
        let mut nodes = Vec::with_capacity((n[0] + 1) * (n[1] + 1) * (n[2] + 1));
        for k in 0..=n[2] {
            for j in 0..=n[1] {
                for i in 0..=n[0] {
                    nodes.push(Vec3::new(
                        size.x * i as f64 / n[0] as f64,
                        size.y * j as f64 / n[1] as f64,
                        size.z * k as f64 / n[2] as f64,
                    ));
                }
            }
        }
        let mut elements = Vec::with_capacity(n[0] * n[1] * n[2]);
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    elements.push([
                        idx(i, j, k),
                        idx(i + 1, j, k),
                        idx(i + 1, j + 1, k),
                        idx(i, j + 1, k),
                        idx(i, j, k + 1),
                        idx(i + 1, j, k + 1),
                        idx(i + 1, j + 1, k + 1),
                        idx(i, j + 1, k + 1),
                    ]);
                }
            }
        }
        HexMesh {
            nodes,
            elements,
            ..Default::default()
        }
    }

    /// Nodes whose reference position satisfies `pred`.
    pub fn nodes_where(&self, pred: impl Fn(&Vec3) -> bool) -> Vec<usize> {
        (0..self.nodes.len())
            .filter(|&i| pred(&self.nodes[i]))
            .collect()
    }
}

/// Writes an `UnstructuredGrid` `.vtu` (ASCII) of hexahedra (cell type 12) with optional
/// per-point vectors and per-cell scalars, for ParaView.
pub fn write_vtu(
    path: &std::path::Path,
    points: &[Vec3],
    cells: &[[usize; 8]],
    point_vectors: &[(&str, &[Vec3])],
    cell_scalars: &[(&str, &[f64])],
) -> std::io::Result<()> {
    use quick_xml::Writer;
    use quick_xml::events::{BytesText, Event};
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut w = Writer::new_with_indent(file, b' ', 1);
    let text = |v: String| Event::Text(BytesText::new(&v).into_owned());
    let vec_text = |v: &[Vec3]| {
        v.iter()
            .map(|p| format!("{} {} {}", p.x, p.y, p.z))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let err = std::io::Error::other;
    w.create_element("VTKFile")
        .with_attributes([
            ("type", "UnstructuredGrid"),
            ("version", "0.1"),
            ("byte_order", "LittleEndian"),
        ])
        .write_inner_content(|w| {
            w.create_element("UnstructuredGrid")
                .write_inner_content(|w| {
                    let np = points.len().to_string();
                    let nc = cells.len().to_string();
                    w.create_element("Piece")
                        .with_attributes([
                            ("NumberOfPoints", np.as_str()),
                            ("NumberOfCells", nc.as_str()),
                        ])
                        .write_inner_content(|w| {
                            w.create_element("Points").write_inner_content(|w| {
                                w.create_element("DataArray")
                                    .with_attributes([
                                        ("type", "Float64"),
                                        ("NumberOfComponents", "3"),
                                        ("format", "ascii"),
                                    ])
                                    .write_inner_content(|w| {
                                        w.write_event(text(vec_text(points)))
                                    })?;
                                Ok(())
                            })?;
                            w.create_element("Cells").write_inner_content(|w| {
                                let conn = cells
                                    .iter()
                                    .flatten()
                                    .map(|i| i.to_string())
                                    .collect::<Vec<_>>()
                                    .join(" ");
                                let offs = (1..=cells.len())
                                    .map(|i| (8 * i).to_string())
                                    .collect::<Vec<_>>()
                                    .join(" ");
                                let types = vec!["12"; cells.len()].join(" ");
                                for (name, ty, data) in [
                                    ("connectivity", "Int64", conn),
                                    ("offsets", "Int64", offs),
                                    ("types", "UInt8", types),
                                ] {
                                    w.create_element("DataArray")
                                        .with_attributes([
                                            ("type", ty),
                                            ("Name", name),
                                            ("format", "ascii"),
                                        ])
                                        .write_inner_content(|w| w.write_event(text(data)))?;
                                }
                                Ok(())
                            })?;
                            w.create_element("PointData").write_inner_content(|w| {
                                for (name, data) in point_vectors {
                                    w.create_element("DataArray")
                                        .with_attributes([
                                            ("type", "Float64"),
                                            ("Name", *name),
                                            ("NumberOfComponents", "3"),
                                            ("format", "ascii"),
                                        ])
                                        .write_inner_content(|w| {
                                            w.write_event(text(vec_text(data)))
                                        })?;
                                }
                                Ok(())
                            })?;
                            w.create_element("CellData").write_inner_content(|w| {
                                for (name, data) in cell_scalars {
                                    let s = data
                                        .iter()
                                        .map(|v| v.to_string())
                                        .collect::<Vec<_>>()
                                        .join(" ");
                                    w.create_element("DataArray")
                                        .with_attributes([
                                            ("type", "Float64"),
                                            ("Name", *name),
                                            ("format", "ascii"),
                                        ])
                                        .write_inner_content(|w| w.write_event(text(s)))?;
                                }
                                Ok(())
                            })?;
                            Ok(())
                        })?;
                    Ok(())
                })?;
            Ok(())
        })
        .map_err(err)?;
    Ok(())
}
