//! An audit of interpenetration that does not trust the contacts' own measures.
//!
//! Each contact reports the penetration of its own slave nodes by its own gap
//! ([`crate::fem::ForceContributor::max_penetration`]): the lip–lip contact pairs every upper
//! margin node with one lower partner, and the teeth contact sees only the deep nodes. A lip
//! could still pass through the other lip away from those pairs (a rolled vermilion, sheared
//! pairs), or a deep face could cut through the rounded incisal edge between its nodes.
//! [`PenetrationAudit`] looks for both in the deformed mesh itself:
//!
//! - **Lip against lip.** The face's elements are split by their rest centroid into the upper
//!   side (above the lip opening) and the lower side. Probe points on the exterior of each side
//!   (every node of its exterior quads and the quads' edge midpoints and centres, bilinear) are
//!   located in the other side's elements by inverting the trilinear map (Newton on x(ξ) = p,
//!   inside when |ξᵢ| ≤ 1, faces included, so that a probe on a face between two elements or on
//!   the half model's symmetry plane is found; a Newton that does not converge counts as
//!   outside). A probe on the other side's exterior (lips that touch) lies at depth zero. Only
//!   the elements that hold the probe itself are skipped: those with every node of nonzero
//!   weight in the probe (a node probe skips the elements on that node, an edge midpoint those
//!   on the edge), since the probe lies on their surface. The depth of a probe found inside is its distance to the other side's exterior (each quad as
//!   four triangles about its centre), searched within [`DEPTH_SEARCH`].
//! - **Lips against the teeth.** Probe points on the sliding deep surface (exterior quads whose
//!   four nodes are free deep nodes; a bilinear grid on each at half the spacing of the teeth
//!   contacts' own slave points, [`LatticeRule`]: 0.25 mm on the faces that can reach the
//!   incisal crest, 1 mm elsewhere, so that the midpoints between slave points are probed) are
//!   tested against every teeth surface of the scene by its analytic gap, the normal distance
//!   −g/|∇g| ([`TeethContact::point_penetration`]).
//!
//! The search uses a uniform grid of the deformed elements' bounding boxes, rebuilt at every
//! call: about a millisecond on the default mesh (`tests/penetration_audit.rs` prints it).

use super::geometry::closest_point_on_triangle;
use super::{LatticeRule, TeethContact};
use crate::Vec3;
use crate::face::FaceModel;
use crate::fem::hex8::{shape_functions, shape_gradients};
use crate::mesh::HEX_FACES;
use std::collections::{HashMap, HashSet};

/// Deepest lip–lip overlap searched for (m): a probe inside the other lip with no exterior face
/// within this distance is reported at this depth (far beyond any bound of interest).
pub const DEPTH_SEARCH: f64 = 2e-3;

/// Depths below this (m) are the round-off of surfaces that touch (a probe on the other side's
/// exterior counts as inside its element and lies at distance zero from its face), not overlap.
pub(super) const TOUCHING: f64 = 1e-12;

/// Edge of the search grid's cells (m), about one element of the default mesh.
const CELL: f64 = 4e-3;

/// Most cells of the search grid per axis.
const MAX_CELLS: usize = 256;

/// The largest interpenetrations found in one posture (mm).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Overlap {
    /// Depth of the deepest probe point of either lip inside the other lip (mm).
    pub lip_lip_mm: f64,
    /// Depth of the deepest probe point of the sliding deep surface inside the teeth (mm).
    pub lip_teeth_mm: f64,
    /// The largest increase of a deep-surface probe's depth in the teeth over the same probe's
    /// depth at rest (mm). A probe is a point of the lip, so this counts both a lip pressed into
    /// the teeth and a face that slid onto a part of the teeth its chord cuts deeper.
    pub lip_teeth_beyond_rest_mm: f64,
}

impl Overlap {
    /// The larger of each of the two audits' values (for the worst over a run).
    pub fn max(self, other: Overlap) -> Overlap {
        Overlap {
            lip_lip_mm: self.lip_lip_mm.max(other.lip_lip_mm),
            lip_teeth_mm: self.lip_teeth_mm.max(other.lip_teeth_mm),
            lip_teeth_beyond_rest_mm: self
                .lip_teeth_beyond_rest_mm
                .max(other.lip_teeth_beyond_rest_mm),
        }
    }
}

/// A point on an exterior quad: bilinear weights of its four nodes.
#[derive(Debug, Clone, Copy)]
struct Probe {
    quad: [usize; 4],
    w: [f64; 4],
}

impl Probe {
    fn at(quad: [usize; 4], s: f64, t: f64) -> Self {
        Self {
            quad,
            w: [(1.0 - s) * (1.0 - t), s * (1.0 - t), s * t, (1.0 - s) * t],
        }
    }
    fn position(&self, x: &[Vec3]) -> Vec3 {
        (0..4).map(|i| x[self.quad[i]] * self.w[i]).sum()
    }
}

/// The face's elements split into the upper side (rest centroid above the lip opening, y > 0)
/// and the lower side, with each side's exterior quads.
pub(crate) struct LipSides {
    /// Element indices of the upper (0) and lower (1) side.
    pub side: [Vec<usize>; 2],
    /// Each side's exterior quads (`FaceModel::boundary_quads`, by the element they bound).
    pub exterior: [Vec<[usize; 4]>; 2],
}

impl LipSides {
    pub(crate) fn of(face: &FaceModel) -> Self {
        let rest = &face.mesh.nodes;
        let elements = &face.mesh.elements;
        let centroid = |e: &[usize; 8]| e.iter().map(|&n| rest[n]).sum::<Vec3>() / 8.0;
        let upper: Vec<bool> = elements.iter().map(|e| centroid(e).y > 0.0).collect();
        let side = [
            (0..elements.len()).filter(|&e| upper[e]).collect(),
            (0..elements.len()).filter(|&e| !upper[e]).collect(),
        ];
        // The owner of each exterior quad, by its sorted node set.
        let mut owner: HashMap<[usize; 4], usize> = HashMap::new();
        for (ei, e) in elements.iter().enumerate() {
            for f in HEX_FACES {
                let mut key = f.map(|i| e[i]);
                key.sort_unstable();
                owner.insert(key, ei);
            }
        }
        let mut exterior: [Vec<[usize; 4]>; 2] = [Vec::new(), Vec::new()];
        for q in &face.boundary_quads {
            let mut key = *q;
            key.sort_unstable();
            let Some(&e) = owner.get(&key) else { continue };
            exterior[if upper[e] { 0 } else { 1 }].push(*q);
        }
        Self { side, exterior }
    }
}

/// See the module documentation.
pub struct PenetrationAudit {
    elements: Vec<[usize; 8]>,
    /// Element indices of the upper (0) and lower (1) side.
    side: [Vec<usize>; 2],
    /// Probe points on each side's exterior.
    probes: [Vec<Probe>; 2],
    /// Each side's exterior quads.
    exterior: [Vec<[usize; 4]>; 2],
    /// Probe points on the sliding deep surface.
    deep_probes: Vec<Probe>,
    /// Each deep probe's depth in the teeth at rest (m).
    deep_rest: Vec<f64>,
    teeth: Vec<TeethContact>,
}

impl PenetrationAudit {
    /// Builds the probes of `face`; `teeth` are the scene's teeth surfaces (empty without
    /// lip–teeth contact, which leaves that half of the audit at zero).
    pub fn new(face: &FaceModel, teeth: Vec<TeethContact>) -> Self {
        let rest = &face.mesh.nodes;
        let elements = face.mesh.elements.clone();
        let LipSides { side, exterior } = LipSides::of(face);
        let mut probes: [Vec<Probe>; 2] = [Vec::new(), Vec::new()];
        let mut seen: [HashSet<[i64; 3]>; 2] = [HashSet::new(), HashSet::new()];
        for (s, q) in (0..2).flat_map(|s| exterior[s].iter().map(move |q| (s, q))) {
            for a in [0.0, 0.5, 1.0] {
                for b in [0.0, 0.5, 1.0] {
                    // Corners and edge midpoints are shared with the neighbouring quads: keep
                    // one probe per rest position (to a nanometre).
                    let probe = Probe::at(*q, a, b);
                    let key = probe.position(rest).map(|v| (v * 1e9).round() as i64);
                    if seen[s].insert([key[0], key[1], key[2]]) {
                        probes[s].push(probe);
                    }
                }
            }
        }
        let mut deep_probes = Vec::new();
        let rule = LatticeRule::for_teeth(&[face.teeth, face.lower_teeth]);
        for q in face.sliding_deep_quads() {
            // Twice the contact's divisions: every midpoint between its slave points is probed.
            let (ns, nt) = rule.divisions(rest, q);
            let (ns, nt) = (2 * ns, 2 * nt);
            for i in 0..=ns {
                for j in 0..=nt {
                    deep_probes.push(Probe::at(*q, i as f64 / ns as f64, j as f64 / nt as f64));
                }
            }
        }
        let mut audit = Self {
            elements,
            side,
            probes,
            exterior,
            deep_probes,
            deep_rest: Vec::new(),
            teeth,
        };
        audit.deep_rest = audit.deep_depths(rest);
        audit
    }

    /// Depth (m) of every deep probe in the teeth in the posture `x`.
    fn deep_depths(&self, x: &[Vec3]) -> Vec<f64> {
        let points: Vec<Vec3> = self.deep_probes.iter().map(|p| p.position(x)).collect();
        let mut depth = vec![0.0; points.len()];
        for t in &self.teeth {
            for (d, e) in depth.iter_mut().zip(t.points_penetration(x, &points)) {
                *d = f64::max(*d, e);
            }
        }
        depth
    }

    /// The deepest overlaps in the posture `x` (all node positions, m).
    pub fn check(&self, x: &[Vec3]) -> Overlap {
        let lip_lip = (0..2)
            .map(|s| self.side_into(x, s, 1 - s))
            .fold(0.0, f64::max);
        let depths = self.deep_depths(x);
        let lip_teeth = depths.iter().copied().fold(0.0, f64::max);
        let beyond = depths
            .iter()
            .zip(&self.deep_rest)
            .map(|(d, r)| d - r)
            .fold(0.0, f64::max);
        Overlap {
            lip_lip_mm: lip_lip * 1e3,
            lip_teeth_mm: lip_teeth * 1e3,
            lip_teeth_beyond_rest_mm: beyond * 1e3,
        }
    }

    /// Deepest probe of side `a` inside side `b` (m).
    fn side_into(&self, x: &[Vec3], a: usize, b: usize) -> f64 {
        let boxes: Vec<(Vec3, Vec3)> = self.side[b]
            .iter()
            .map(|&e| bounds(self.elements[e].iter().map(|&n| x[n])))
            .collect();
        let grid = Grid::new(boxes.iter().copied());
        // The other side's exterior, for the depth: built only once a probe is found inside.
        let mut ext: Option<(Vec<(Vec3, Vec3)>, Grid)> = None;
        let mut deepest = 0.0f64;
        for probe in &self.probes[a] {
            let p = probe.position(x);
            let inside = grid.candidates(&p).any(|k| {
                let (lo, hi) = boxes[k];
                let e = &self.elements[self.side[b][k]];
                contains(&lo, &hi, &p) && !holds(e, probe) && inside_element(e, x, &p)
            });
            if !inside {
                continue;
            }
            let (ext_boxes, ext_grid) = ext.get_or_insert_with(|| {
                let boxes: Vec<(Vec3, Vec3)> = self.exterior[b]
                    .iter()
                    .map(|q| {
                        let (lo, hi) = bounds(q.iter().map(|&n| x[n]));
                        let pad = Vec3::repeat(DEPTH_SEARCH);
                        (lo - pad, hi + pad)
                    })
                    .collect();
                let grid = Grid::new(boxes.iter().copied());
                (boxes, grid)
            });
            let depth = ext_grid
                .candidates(&p)
                .filter(|&k| contains(&ext_boxes[k].0, &ext_boxes[k].1, &p))
                // A probe is at distance zero from a quad that holds it (the sides share nodes
                // at the mouth corners): the depth is to the rest of the other side's exterior,
                // as the interior contact measures it.
                .filter(|&k| !holds(&self.exterior[b][k], probe))
                .map(|k| quad_distance(&self.exterior[b][k], x, &p))
                .fold(DEPTH_SEARCH, f64::min);
            if depth > TOUCHING {
                deepest = deepest.max(depth);
            }
        }
        deepest
    }
}

pub(super) fn bounds(points: impl Iterator<Item = Vec3>) -> (Vec3, Vec3) {
    points.fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.inf(&p), hi.sup(&p)),
    )
}

pub(super) fn contains(lo: &Vec3, hi: &Vec3, p: &Vec3) -> bool {
    (0..3).all(|i| p[i] >= lo[i] && p[i] <= hi[i])
}

/// Whether `p` lies in the trilinear hexahedron `e`: Newton on x(ξ) = p from the centre.
pub(super) fn inside_element(e: &[usize; 8], x: &[Vec3], p: &Vec3) -> bool {
    let mut xi = [0.0f64; 3];
    let mut converged = false;
    for _ in 0..12 {
        let n = shape_functions(&xi);
        let dn = shape_gradients(&xi);
        let mut r = -p;
        let mut j = crate::Mat3::zeros();
        for a in 0..8 {
            let xa = x[e[a]];
            r += xa * n[a];
            for k in 0..3 {
                for i in 0..3 {
                    j[(i, k)] += xa[i] * dn[a][k];
                }
            }
        }
        let Some(d) = j.lu().solve(&r) else {
            return false;
        };
        for k in 0..3 {
            xi[k] -= d[k];
        }
        if xi.iter().any(|v| v.abs() > 3.0) {
            return false; // far outside: the map is not worth following
        }
        if d.amax() < 1e-10 {
            converged = true;
            break;
        }
    }
    // Inside or on the surface: a point on a face between two elements of the other side (or on
    // the half model's symmetry plane, where a midline node is held) lies in the other side as
    // much as one strictly inside; a point on the exterior (lips that touch) is at depth zero.
    converged && xi.iter().all(|v| v.abs() <= 1.0 + 1e-9)
}

/// Whether element or quad `e` holds the probe on its surface: it has every node the probe
/// weighs.
fn holds(e: &[usize], probe: &Probe) -> bool {
    (0..4).all(|k| probe.w[k] == 0.0 || e.contains(&probe.quad[k]))
}

/// Distance from `p` to the bilinear quad `q`, as four triangles about its centre.
fn quad_distance(q: &[usize; 4], x: &[Vec3], p: &Vec3) -> f64 {
    let c = q.iter().map(|&n| x[n]).sum::<Vec3>() / 4.0;
    (0..4)
        .map(|i| closest_point_on_triangle(p, &x[q[i]], &x[q[(i + 1) % 4]], &c).dist)
        .fold(f64::INFINITY, f64::min)
}

/// A uniform grid of boxes over their joint bounding box: each cell lists the boxes that
/// overlap it (compressed rows).
struct Grid {
    origin: Vec3,
    cell_size: f64,
    dims: [usize; 3],
    start: Vec<usize>,
    items: Vec<usize>,
}

impl Grid {
    fn new(boxes: impl Iterator<Item = (Vec3, Vec3)> + Clone) -> Self {
        let (lo, hi) = boxes.clone().fold(
            (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
            |(l, h), (a, b)| (l.inf(&a), h.sup(&b)),
        );
        let origin = if lo.x.is_finite() { lo } else { Vec3::zeros() };
        // Cells of about one element; larger when the boxes spread over more than
        // `MAX_CELLS` cells per axis (a posture far from the face's own size).
        let extent = (0..3)
            .map(|i| hi[i] - lo[i])
            .filter(|e| e.is_finite())
            .fold(0.0, f64::max);
        let cell = CELL.max(extent / MAX_CELLS as f64);
        let dims = [0, 1, 2].map(|i| {
            if hi[i] >= lo[i] && (hi[i] - lo[i]).is_finite() {
                (((hi[i] - lo[i]) / cell).floor() as usize + 1).min(MAX_CELLS)
            } else {
                1
            }
        });
        let mut grid = Self {
            origin,
            cell_size: cell,
            dims,
            start: vec![0; dims[0] * dims[1] * dims[2] + 1],
            items: Vec::new(),
        };
        // Two passes: count, then fill.
        for pass in 0..2 {
            let mut fill = grid.start.clone();
            for (k, (a, b)) in boxes.clone().enumerate() {
                let (ca, cb) = (grid.cell(&a), grid.cell(&b));
                for i in ca[0]..=cb[0] {
                    for j in ca[1]..=cb[1] {
                        for l in ca[2]..=cb[2] {
                            let c = grid.index([i, j, l]);
                            if pass == 0 {
                                grid.start[c + 1] += 1;
                            } else {
                                grid.items[fill[c]] = k;
                                fill[c] += 1;
                            }
                        }
                    }
                }
            }
            if pass == 0 {
                for c in 1..grid.start.len() {
                    grid.start[c] += grid.start[c - 1];
                }
                grid.items = vec![0; grid.start[grid.start.len() - 1]];
            }
        }
        grid
    }
    /// The cell of `p`, clamped to the grid.
    fn cell(&self, p: &Vec3) -> [usize; 3] {
        [0, 1, 2].map(|i| {
            let c = ((p[i] - self.origin[i]) / self.cell_size).floor();
            (c.max(0.0) as usize).min(self.dims[i] - 1)
        })
    }
    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }
    /// The boxes listed in the cell of `p` (callers test the box itself: a point outside the
    /// grid is clamped to a border cell).
    fn candidates(&self, p: &Vec3) -> impl Iterator<Item = usize> + '_ {
        let c = self.index(self.cell(p));
        self.items[self.start[c]..self.start[c + 1]].iter().copied()
    }
}
