//! The procedural face mesh.
//!
//! The face patch is built on a parametric grid (u, v, w): u is arc length along the dental arch
//! (mm, 0 at the midline), v height (mm, 0 at the lip opening), w ∈ [0, 1] the fraction of the
//! tissue thickness (0 deep, on bone and teeth; 1 superficial, the skin). The lip opening is a slit
//! along v = 0 for |u| < mouth width/2 whose nodes are duplicated (upper- and lower-lip copies) and
//! opened into a lens of height `rest_lip_gap_mm` and width `rest_opening_width_mm` (at most the
//! mouth width): between the lens's ends and the mouth corners the two copies coincide, the lips
//! touch and are held apart only by the lip–lip contact. Columns beyond the mouth corners and rows above
//! and below the slit are one OO ring width apart (subdivided per level), so that OO ring r is the
//! band of elements at ring distance r from the slit: the rings run concentrically around the
//! opening. Away from the rings the grid coarsens towards the rim.
//!
//! The grid is mapped to 3-D by wrapping it around the arch, a circle of radius
//! `arch_radius_mm` in the transverse plane, with the labial face of the upper incisors at z = 0.
//! The deep surface steps back by the overjet below the upper incisor edge (the lower incisors sit
//! behind the upper ones); the skin surface follows the lip thicknesses. Above the upper incisal
//! edge the labial face (the proclined incisors and the alveolar process) recedes by
//! `upper_alveolar_setback_mm` at the nose base and the upper lip's skin by
//! `upper_lip_setback_mm`, so that the upper lip leans forward and its vermilion is its most
//! anterior point; below the slit the skin recedes by `lower_lip_setback_mm` at the chin groove.

use super::fibres::fibre_directions;
use super::quality::MeshReport;
use crate::Vec3;
use crate::anatomy::{
    AnatomyError, AnatomyParams, LOWER_INCISAL_RADIUS_MM, TEETH_TRANSITION_MM, transition_ramp,
};
use crate::config::MeshLevel;
use crate::contact::{LatticeRule, SurfacePoint, TeethProfile};
use crate::mesh::HexMesh;
use crate::scene::{Layer, LipHalf, OoSet};
use std::collections::HashMap;

/// Resolution of one mesh level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelSpec {
    /// Element length along the lips (mm).
    pub lip_edge_mm: f64,
    /// Elements across one OO ring.
    pub per_ring: usize,
    /// Elements through each of the three tissue layers.
    pub per_layer: usize,
    /// Target element size away from the lips (mm).
    pub outer_edge_mm: f64,
}

impl LevelSpec {
    /// The resolution of a named level.
    pub fn of(level: MeshLevel) -> Self {
        match level {
            MeshLevel::Coarse => Self {
                lip_edge_mm: 4.0,
                per_ring: 1,
                per_layer: 1,
                outer_edge_mm: 8.0,
            },
            MeshLevel::Default => Self {
                lip_edge_mm: 2.0,
                per_ring: 1,
                per_layer: 1,
                outer_edge_mm: 5.0,
            },
            MeshLevel::Fine => Self {
                lip_edge_mm: 1.3,
                per_ring: 2,
                per_layer: 2,
                outer_edge_mm: 3.5,
            },
            MeshLevel::Reference => Self {
                lip_edge_mm: 1.0,
                per_ring: 3,
                per_layer: 2,
                outer_edge_mm: 2.5,
            },
        }
    }
}

/// How a node is held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeRole {
    /// Free tissue (lips, cheeks, interior).
    Free,
    /// Fixed to the skull or the maxilla (the upper rim, deep nodes under the nose).
    Skull,
    /// Attached to the mandible (deep chin nodes, the lower rim, the lower teeth).
    Mandible,
}

/// A triangulated surface over node indices; outward normal by the right-hand rule.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Surface {
    /// Triangles (node indices into the model's node array).
    pub triangles: Vec<[usize; 3]>,
}

/// The face–lip model: mesh, sets, fibres, boundary conditions and teeth.
#[derive(Debug, Clone)]
pub struct FaceModel {
    /// Mesh in metres. Nodes `0..face_nodes` belong to the face; the rest are the jaw frame nodes
    /// (in no element).
    pub mesh: HexMesh,
    /// Number of face (tissue) nodes.
    pub face_nodes: usize,
    /// How each node is held (face and teeth nodes).
    pub node_role: Vec<NodeRole>,
    /// Tissue layer of each element.
    pub element_layer: Vec<Layer>,
    /// OO set of each element, if it is OO muscle.
    pub element_oo: Vec<Option<OoSet>>,
    /// Unit fibre direction (reference configuration) of each OO element; zero elsewhere.
    pub fibre: Vec<Vec3>,
    /// The incisor and gum surface (upper part skull-fixed, lower part on the mandible).
    pub teeth: TeethProfile,
    /// The lower incisors alone, as they move with the mandible (in its rest frame): the
    /// labial face of `teeth` below the ramp, a plate closed by a rounded incisal edge at the
    /// lower incisor tip (upper edge + overbite).
    pub lower_teeth: TeethProfile,
    /// Two mandible-attached nodes in no element: the lower teeth's frame.
    pub jaw_frame_nodes: [usize; 2],
    /// Deep face nodes that are free and slide on the teeth.
    pub deep_free_nodes: Vec<usize>,
    /// Skin nodes on the midsagittal plane, top to bottom (the lateral lip profile).
    pub midline_skin: Vec<usize>,
    /// The skin node at the +x mouth corner (the commissure, where the slit ends): the flesh
    /// point of the lip-corner outputs ([`crate::metrics::LipMetrics::corner_forward_mm`]).
    pub corner_skin_node: usize,
    /// Upper-lip margin nodes (the upper side of the opening, all depths).
    pub upper_margin_nodes: Vec<usize>,
    /// Lower-lip margin nodes.
    pub lower_margin_nodes: Vec<usize>,
    /// Upper-lip margin faces (facing down, into the opening).
    pub upper_margin: Surface,
    /// Lower-lip margin faces (facing up).
    pub lower_margin: Surface,
    /// The upper margin's quads (each split into the two triangles of `upper_margin`), facing
    /// down: the master surface of a [`crate::contact::SlidingMarginContact`].
    pub upper_margin_quads: Vec<[usize; 4]>,
    /// The lower margin's quads, facing up.
    pub lower_margin_quads: Vec<[usize; 4]>,
    /// Tributary area (m²) of each node on the surfaces above (0 elsewhere), for contact penalties.
    pub node_area: Vec<f64>,
    /// Skin and margin nodes of the upper lip (for protrusion).
    pub upper_lip_nodes: Vec<usize>,
    /// Skin and margin nodes of the lower lip.
    pub lower_lip_nodes: Vec<usize>,
    /// Exterior quads of the face (for the frontal projection).
    pub boundary_quads: Vec<[usize; 4]>,
    /// Upper and lower mid-incisor points (m).
    pub incisor_points: (Vec3, Vec3),
    /// Mesh statistics.
    pub report: MeshReport,
    /// Anatomy the model was built from.
    pub anatomy: AnatomyParams,
}

/// The lowest scaled Jacobian a built element may have: below it an element corner's three
/// edges lie within about 1° of a plane, and the anatomy is refused. The defaults stay above
/// 0.2 at every level (`every_level_is_valid_and_reported`).
pub const MIN_SCALED_JACOBIAN: f64 = 0.02;

/// How far (mm) the deep surface's line below the upper incisal edge (the vestibule, see
/// [`vestibule_slope`]) may cut into the teeth: the bound on penetration. It bounds
/// that line in the section, not every face between nodes; with the deep surface standing off
/// the teeth by the arch's sag ([`Geometry::arch_sag`]) what the faces cut at rest is the
/// audit's measurement (`tests/penetration_audit.rs`: 0.086 / 0.095 / 0.095 mm on levels 1–3
/// of the default anatomy, 0.342 mm on level 0). Faces that still cut deeper are lifted off
/// the teeth ([`lift_faces_off_teeth`]; level 0 then reads 0.093 mm).
pub const DEEP_CHORD_TOLERANCE_MM: f64 = 0.1;

fn smoothstep(x: f64, a: f64, b: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Nodes from 0 to `end` (> 0): `n` uniform intervals.
fn uniform(start: f64, end: f64, n: usize) -> Vec<f64> {
    (1..=n)
        .map(|i| start + (end - start) * i as f64 / n as f64)
        .collect()
}

/// The positive half of a grid axis: 0, an inner uniform zone, the ring zone, the outer zone.
/// The outer zone has a node line at each of `lines` (a boundary condition's edge, so that it
/// lies at the same place on every mesh level) unless it falls within a quarter of an outer
/// element of the ring zone's end, the rim or another line; each stretch between lines is
/// meshed with elements of at most `h_out`.
fn half_axis(
    inner: f64,
    inner_n: usize,
    ring_w: f64,
    per_ring: usize,
    outer: f64,
    h_out: f64,
    lines: &[f64],
) -> (Vec<f64>, usize) {
    let mut v = vec![0.0];
    if inner > 0.0 {
        v.extend(uniform(0.0, inner, inner_n));
    }
    let ring_start = v.len() - 1;
    v.extend(uniform(inner, inner + 4.0 * ring_w, 4 * per_ring));
    let r_end = inner + 4.0 * ring_w;
    let tol = 0.25 * h_out;
    let mut stops: Vec<f64> = Vec::new();
    let mut sorted = lines.to_vec();
    sorted.sort_by(f64::total_cmp);
    for &l in &sorted {
        let last = stops.last().copied().unwrap_or(r_end);
        if l > last + tol && l < outer - tol {
            stops.push(l);
        }
    }
    stops.push(outer);
    let mut start = r_end;
    for end in stops {
        let n = ((end - start) / h_out).ceil().max(1.0) as usize;
        v.extend(uniform(start, end, n));
        start = end;
    }
    (v, ring_start)
}

/// The grid value of `axis` nearest to `x` (where a boundary line at `x` lies on the mesh).
fn nearest_line(axis: &[f64], x: f64) -> f64 {
    axis.iter()
        .copied()
        .min_by(|a, b| (a - x).abs().total_cmp(&(b - x).abs()))
        .unwrap_or(x)
}

/// The grid row to move to the upper incisal edge's height `e` (mm), and by how much.
///
/// The teeth profile bends round the edge (it steps back by the overjet over
/// [`TEETH_TRANSITION_MM`] below it). Where the deep surface lies on the teeth (lateral of the
/// margin's clearance), a face between a node row above the edge and one below it passes
/// behind the edge: with rows at 0 and −4.2 mm round an edge at −2.4 mm, 1.85 mm into the
/// teeth. So the row nearest the edge, other than the slit (`j0`) and the rim, is moved to it,
/// by at most half its distance to the neighbouring row it moves towards (a row is never
/// squeezed onto another). `None` when no row moves.
///
/// Known limitation (session 18's review): the moved row is exempt from the vestibule
/// ([`Geometry::mapped`]), so where it stops short of the edge (in the ramp of
/// [`Geometry::lateral`], or clamped when the edge lies within half a row of the slit) it
/// stays on the teeth below the edge and its faces cut in: at level 1, 0.35 mm for
/// `upperIncisorEdge` 0 and 0.80 mm for −1 (0.11 and 0.53 mm if it is lifted too), against
/// 0.066 mm on the default anatomy. Lifting it moves the default runs by up to 0.4 mm and
/// takes two threshold scenarios off their thresholds (`tests/cli.rs`, `tests/half_model.rs`).
/// Since session 23 [`lift_faces_off_teeth`] takes those faces off the teeth after the fact
/// (0.095 mm at rest for 0; 0.263 mm for −1, where its cap stops it), which leaves the default
/// anatomy's levels 1–3 unchanged.
fn edge_row(vs: &[f64], j0: usize, e: f64) -> Option<(usize, f64)> {
    let j = (1..vs.len() - 1)
        .filter(|&j| j != j0)
        .min_by(|&a, &b| (vs[a] - e).abs().total_cmp(&(vs[b] - e).abs()))?;
    let shift = e - vs[j];
    let room = if shift > 0.0 {
        vs[j + 1] - vs[j]
    } else {
        vs[j] - vs[j - 1]
    };
    let shift = shift.clamp(-0.5 * room, 0.5 * room);
    (shift != 0.0).then_some((j, shift))
}

/// The steepest backward slope (mm back per mm down) of a straight deep surface leaving the
/// upper incisal edge that stays within [`DEEP_CHORD_TOLERANCE_MM`] of the teeth.
///
/// Below the edge the profile bends back by the overjet over [`TEETH_TRANSITION_MM`]: convex
/// round the edge, concave into the lower incisors' face. A deep face from a node on the edge
/// to one lower down on the profile passes behind the bend (on levels 2 and 3, whose next row
/// lies 1.8 mm below the edge, 0.33 mm into the teeth at rest as the audit measured it). Lateral of the margin's
/// clearance the deep surface therefore spans the step on the line leaving the edge at this
/// slope until it meets the lower incisors (the tissue bridges the step instead of following
/// it into the corner; see [`Geometry::vestibule`]): 0.90 on the default anatomy, which meets
/// the lower incisors 5.6 mm below the edge, so that levels 0 and 1 (next row 6 mm below) have
/// no node off the teeth. Depth as the contact and the audit measure it: the radial gap over
/// the gap's gradient. Bisection to 1e-9.
fn vestibule_slope(teeth: &TeethProfile) -> f64 {
    let tolerance = DEEP_CHORD_TOLERANCE_MM * 1e-3;
    let cut = |m: f64| {
        (1..=300)
            .map(|i| {
                let s = teeth.transition * i as f64 / 300.0;
                let (d, dd, _) = teeth.setback(teeth.edge - s);
                ((d + m * s) / (1.0 + dd * dd).sqrt()).max(0.0)
            })
            .fold(0.0, f64::max)
    };
    let (mut lo, mut hi) = (0.0, 2.0 * teeth.overjet / teeth.transition);
    while hi - lo > 1e-9 {
        let mid = 0.5 * (lo + hi);
        if cut(mid) <= tolerance {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The geometry map (u, v, w) [mm] → 3-D position [mm].
struct Geometry {
    a: AnatomyParams,
    /// [`vestibule_slope`] of the anatomy's teeth.
    vestibule_slope: f64,
    /// The grid height of the row moved to the upper incisal edge and its shift there
    /// ([`edge_row`]), if any.
    edge_row: Option<(f64, f64)>,
    /// The grid's columns (u, mm, ascending), for [`Geometry::arch_sag`].
    columns: Vec<f64>,
}

impl Geometry {
    fn normal(&self, u: f64) -> Vec3 {
        let t = u / self.a.arch_radius_mm;
        Vec3::new(t.sin(), 0.0, t.cos())
    }
    fn arch(&self, u: f64, v: f64) -> Vec3 {
        let r = self.a.arch_radius_mm;
        let t = u / r;
        Vec3::new(r * t.sin(), v, r * t.cos() - r)
    }
    /// Setback of the teeth's labial face (the lower incisors behind the upper ones).
    fn deep_offset(&self, v: f64) -> f64 {
        let e = self.a.upper_incisor_edge_mm;
        -self.a.overjet_mm * (1.0 - smoothstep(v, e - TEETH_TRANSITION_MM, e))
    }
    /// How far the deep surface stands in front of the teeth below the upper incisal edge: on
    /// the line leaving the edge at [`vestibule_slope`] where that lies in front of the step,
    /// weighted by [`Geometry::lateral`] (between the mouth corners the margin's clearance
    /// keeps the faces off the edge).
    fn vestibule(&self, u: f64, v: f64) -> f64 {
        let e = self.a.upper_incisor_edge_mm;
        if v >= e {
            return 0.0;
        }
        self.lateral(u) * (-self.vestibule_slope * (e - v) - self.deep_offset(v)).max(0.0)
    }
    /// The lower lip's skin recession ramp, normalised to 1 at the chin groove (v =
    /// −`lower_lip_height_mm`): zero slope at the slit, full slope from one transition height
    /// below it.
    fn lower_ramp(&self, v: f64) -> f64 {
        transition_ramp(-v) / (self.a.lower_lip_height_mm - 0.5 * TEETH_TRANSITION_MM)
    }
    /// Backward slope of the upper labial face (setback per unit height), from
    /// `upper_alveolar_setback_mm` at the nose base.
    fn upper_slope(&self) -> f64 {
        let a = &self.a;
        a.upper_alveolar_setback_mm
            / (a.upper_lip_height_mm - a.upper_incisor_edge_mm - 0.5 * TEETH_TRANSITION_MM)
    }
    /// Distance from the arch to the skin along the normal.
    fn skin_offset(&self, u: f64, v: f64) -> f64 {
        let a = &self.a;
        let u0 = 0.5 * a.mouth_width_mm;
        let w = a.oo_ring_width_mm;
        let lip_u = 1.0 - smoothstep(u.abs(), u0, u0 + 4.0 * w);
        let lip_v = 1.0
            - smoothstep(v, a.upper_lip_height_mm, a.upper_lip_height_mm + 5.0)
            - (1.0 - smoothstep(v, -a.lower_lip_height_mm - 5.0, -a.lower_lip_height_mm));
        let lip_front = a.lower_lip_thickness_mm - a.overjet_mm
            + (a.upper_lip_thickness_mm - a.lower_lip_thickness_mm + a.overjet_mm)
                * smoothstep(v, -3.0, 3.0);
        let tissue_front = a.tissue_thickness_mm + self.deep_offset(v);
        let l = lip_u * lip_v.max(0.0);
        l * lip_front + (1.0 - l) * tissue_front
    }
    /// Frontal-plane bow of the grid rows (mm, away from the slit): `oo_ring_bow_mm` at the
    /// midline, falling as (1 − (u/u₀)²)² to zero at the mouth corners, reached over the first
    /// OO ring (zero on the slit itself, so the rest opening is unchanged). Rows above the slit
    /// arch upwards and rows below it downwards: the rings curve round the opening.
    fn bow(&self, u: f64, vg: f64) -> f64 {
        let b = self.a.oo_ring_bow_mm;
        if b == 0.0 {
            return 0.0;
        }
        let u0 = 0.5 * self.a.mouth_width_mm;
        let across = (1.0 - (u / u0).powi(2)).max(0.0).powi(2);
        let ramp = (vg.abs() / self.a.oo_ring_width_mm).min(1.0);
        vg.signum() * b * across * ramp
    }
    /// Weight of the lip margin (1 on the slit, falling linearly to 0 two OO rings away and
    /// smoothly to 0 over the last ring width before the mouth corners): where
    /// `margin_teeth_gap_mm` and `lip_margin_taper_mm` act.
    fn margin(&self, u: f64, vg: f64) -> f64 {
        let a = &self.a;
        if a.margin_teeth_gap_mm == 0.0 && a.lip_margin_taper_mm == 0.0 {
            return 0.0;
        }
        (1.0 - vg.abs() / a.margin_gap_extent_mm).max(0.0) * (1.0 - self.lateral(u))
    }
    /// 0 between the mouth corners less one OO ring, rising smoothly to 1 at the corners and
    /// beyond: where the margin's clearance from the teeth fades out and the deep surface
    /// lies on the teeth.
    fn lateral(&self, u: f64) -> f64 {
        let u0 = 0.5 * self.a.mouth_width_mm;
        smoothstep(u.abs(), u0 - self.a.oo_ring_width_mm, u0)
    }
    /// Position of grid point (u, `vg`, w), its height moved to `v` by the rest opening, onto
    /// the incisal edge on the edge row (weighted by [`Geometry::lateral`]) and bowed, with the
    /// margin's clearance and taper, and the deep surface standing off the teeth by the arch's
    /// sag between columns ([`Geometry::arch_sag`]) and below the incisal edge
    /// ([`Geometry::vestibule`]) except on the edge row, which stays on the edge.
    fn mapped(&self, u: f64, v: f64, vg: f64, w: f64) -> Vec3 {
        let (v, lift) = match self.edge_row {
            Some((row, shift)) if row == vg => (v + shift * self.lateral(u) + self.bow(u, vg), 0.0),
            _ => {
                let v = v + self.bow(u, vg);
                (v, self.vestibule(u, v))
            }
        };
        self.position(u, v, w, self.margin(u, vg), lift + self.arch_sag(u))
    }
    /// How far the deep surface in column `u` stands off the teeth: the sag of the arch
    /// between it and its farther neighbouring column, Δu²/(8R) (0.02–0.05 mm at level 1, up
    /// to 0.12 mm on level 0's widest columns). A deep face between two columns on the teeth
    /// chords the arch; from nodes that far out it touches the teeth instead of cutting in.
    /// Measured on the audit (session 20, `tests/penetration_audit.rs`): at rest the faces from
    /// the edge row down the vestibule line cut the crest by 0.123 mm at level 1 with the
    /// nodes on the teeth, where the line alone cuts 0.1 mm ([`DEEP_CHORD_TOLERANCE_MM`]) and
    /// 4.4 mm columns on the 57.5 mm arch sag 0.042 mm; 0.086 mm with the nodes off by the sag.
    /// In the runs the points of the upper lip's faces that slide down over the crest (jaw21)
    /// carried their rest depth there (0.044 mm; the contact measures each point from its rest
    /// depth) and reached 0.109 mm with the edge row alone lifted; with every row, 0.086 mm
    /// (the deepest of any run of experiments 1–3 then 0.095 mm, D2).
    /// Lowering the vestibule line's tolerance instead (0.05 mm: slope 0.61, 0.085 mm at rest)
    /// bridged a 1.4 mm vestibule on levels 0–1 too and lost a finding (deep ring 4's Pl fell
    /// below ring 3's).
    fn arch_sag(&self, u: f64) -> f64 {
        let c = &self.columns;
        let Ok(i) = c.binary_search_by(|x| x.total_cmp(&u)) else {
            debug_assert!(false, "u = {u} mm is not a grid column");
            return 0.0;
        };
        let du = [
            i.checked_sub(1).map(|k| u - c[k]),
            c.get(i + 1).map(|x| x - u),
        ]
        .into_iter()
        .flatten()
        .fold(0.0, f64::max);
        du * du / (8.0 * self.a.arch_radius_mm)
    }
    /// The smooth map the fibres follow: [`Geometry::mapped`] at (u, v, v, w) without the
    /// deep surface's adjustments to the teeth at rest (the edge row's move, the vestibule and
    /// the arch's sag), which only keep the deep faces out of the teeth.
    fn design(&self, u: f64, v: f64, w: f64) -> Vec3 {
        self.position(u, v + self.bow(u, v), w, self.margin(u, v), 0.0)
    }
    /// Position of grid point (u, v, w) with margin weight `m` (see [`Geometry::margin`]).
    fn position(&self, u: f64, v: f64, w: f64, m: f64, lift: f64) -> Vec3 {
        let n = self.normal(u);
        let deep = self.deep_offset(v) + lift + self.a.margin_teeth_gap_mm * m;
        let skin = (self.skin_offset(u, v) - self.a.lip_margin_taper_mm * m).max(deep + 2.0);
        let a = &self.a;
        let (deep, skin) = if a.upper_alveolar_setback_mm == 0.0
            && a.upper_lip_setback_mm == 0.0
            && a.lower_lip_setback_mm == 0.0
        {
            (deep, skin)
        } else {
            let r = self.a.upper_recession_ramp(v);
            let deep = deep - a.upper_alveolar_setback_mm * r;
            let skin =
                skin - a.upper_lip_setback_mm * r - a.lower_lip_setback_mm * self.lower_ramp(v);
            (deep, skin.max(deep + 2.0))
        };
        self.arch(u, v) + n * (deep + w * (skin - deep))
    }
}

/// Takes the deep faces of the rest mesh off the teeth where they cut in deeper than the
/// penetration tolerance: each of the `sliding` quads that cuts the jaw-at-rest `teeth` deeper
/// than [`DEEP_CHORD_TOLERANCE_MM`] anywhere on the penetration audit's probes (twice the
/// contact lattice's divisions, [`LatticeRule`]) asks its four nodes to move off by the depth
/// less 90 % of the tolerance; each node moves by the most any of its faces asks, radially off
/// the arch's axis, with its coincident copies, and by at most its `cap` (m; [`LIFT_CAP_MM`]
/// and a quarter of its deep element) in all. Up to ten passes, until no face cuts deeper.
/// Returns how far each node moved (m).
/// The profile is the jaw-at-rest one (the upper incisors and, below their ramp's foot, the
/// lower incisors' labial face as one surface), which at rest is where the dynamic jaw's two
/// surfaces lie too; `lower_teeth` only sets the lattice's spacing, as in the contact.
///
/// The analytic placement ([`Geometry::mapped`]) keeps the faces within the tolerance where the
/// columns are dense enough (levels 1–3 of the default anatomy: 0.086 / 0.095 / 0.095 mm, and
/// no node moves). On level 0's 3.7 mm columns the edge row rises onto the incisal edge
/// ([`Geometry::lateral`]) within one column interval at each mouth corner, and the face
/// there crosses the crest diagonally: 0.342 mm deep at rest before this lift, 0.093 mm after
/// (14 nodes, at most 0.27 mm; session 23).
fn lift_faces_off_teeth(
    nodes: &mut [Vec3],
    sliding: &[[usize; 4]],
    cap: &[f64],
    teeth: &TeethProfile,
    lower_teeth: &TeethProfile,
) -> HashMap<usize, f64> {
    let tolerance = DEEP_CHORD_TOLERANCE_MM * 1e-3;
    let target = 0.9 * tolerance;
    let rule = LatticeRule::for_teeth(&[*teeth, *lower_teeth]);
    // Coincident nodes (the slit's upper and lower copies) move together, so that the lips
    // neither part nor cross at rest.
    let mut group: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for n in sliding.iter().flatten() {
        let key = nodes[*n].map(|c| (c * 1e9).round() as i64);
        let members = group.entry([key[0], key[1], key[2]]).or_default();
        if !members.contains(n) {
            members.push(*n);
        }
    }
    let mut lifted: HashMap<usize, f64> = HashMap::new();
    for _ in 0..10 {
        // How far each node must come off: the most any of its faces asks for.
        let mut lift: HashMap<usize, f64> = HashMap::new();
        for q in sliding {
            let (ns, nt) = rule.divisions(nodes, q);
            let (ns, nt) = (2 * ns, 2 * nt);
            let mut depth = 0.0f64;
            for i in 0..=ns {
                for j in 0..=nt {
                    let p = SurfacePoint::bilinear(*q, i as f64 / ns as f64, j as f64 / nt as f64)
                        .position(nodes);
                    let (g, n, _) = teeth.gap(&p);
                    depth = depth.max(-g / n.norm().max(1e-12));
                }
            }
            if depth <= tolerance {
                continue;
            }
            for &n in q {
                let e = lift.entry(n).or_insert(0.0);
                *e = e.max(depth - target);
            }
        }
        if lift.is_empty() {
            break;
        }
        // Each node radially off the arch's axis, horizontally (so the mirror images of a
        // symmetric mesh move alike, and no row is pushed onto its neighbour across the
        // incisal crest, where the teeth's normal is nearly vertical), with its coincident
        // copies, and by at most its `cap` (m) in all.
        let mut moves: Vec<(usize, f64)> = Vec::new();
        for members in group.values() {
            let d = members
                .iter()
                .filter_map(|n| lift.get(n))
                .copied()
                .fold(0.0, f64::max);
            if d > 0.0 {
                moves.extend(members.iter().map(|&n| (n, d)));
            }
        }
        let mut any = false;
        for (n, d) in moves {
            let done = lifted.entry(n).or_insert(0.0);
            // Rounded to the nanometre: a face and its mirror image sample the teeth in a
            // different corner order, and their depths may differ in the last bit; rounded,
            // mirror nodes move alike to the bit (`tests/half_model.rs` pairs them by position).
            let d = ((d * 1e9).round() * 1e-9).min(cap[n] - *done);
            if d <= 0.0 {
                continue;
            }
            let p = nodes[n];
            let radial = Vec3::new(p.x, 0.0, p.z + teeth.arch_radius).normalize();
            nodes[n] += radial * d;
            *done += d;
            any = true;
        }
        if !any {
            break;
        }
    }
    lifted
}

/// The most [`lift_faces_off_teeth`] moves a node (mm); it moves none by more than a quarter of
/// the node's thinnest deep element through the thickness either (at most 0.83 mm on level 0's
/// 3.3 mm elements of the default anatomy, 0.41 mm on level 2's). Allowed 1 mm, the lift folded
/// elements of `overjet` 9 mm and of 73 of the anatomy fuzz test's random anatomies on levels
/// 0–1, which at 0.5 mm all build (session 23); the faces of anatomies that would need more
/// stay as deep as that leaves them.
const LIFT_CAP_MM: f64 = 0.5;

/// Builds the face model at a mesh level. Validates the anatomy first.
pub fn build_face(anatomy: &AnatomyParams, level: MeshLevel) -> Result<FaceModel, AnatomyError> {
    build_face_part(anatomy, level, false)
}

/// Builds the face model, or with `half` only its x ≥ 0 half (u ≥ 0): the grid is symmetric
/// about u = 0 and always has a node column there, so the half is the full model's columns
/// from the midline outwards, with the same nodes, elements, sets and fibres on that side. The
/// midline faces (the cut) are left out of `boundary_quads`.
pub fn build_face_part(
    anatomy: &AnatomyParams,
    level: MeshLevel,
    half: bool,
) -> Result<FaceModel, AnatomyError> {
    anatomy.validate()?;
    build_validated(anatomy, level, half, true)
}

/// [`build_face_part`] after the anatomy's own checks: refuses only a mesh below the quality
/// floor [`MIN_SCALED_JACOBIAN`]. Without `lift` the deep faces stay where the analytic
/// placement put them ([`lift_faces_off_teeth`] is skipped; the unit tests of that placement).
fn build_validated(
    anatomy: &AnatomyParams,
    level: MeshLevel,
    half: bool,
    lift: bool,
) -> Result<FaceModel, AnatomyError> {
    let a = *anatomy;
    let spec = LevelSpec::of(level);
    let mut geo = Geometry {
        a,
        vestibule_slope: 0.0,
        edge_row: None,
        columns: Vec::new(),
    };
    let e = a.upper_incisor_edge_mm;
    let teeth = TeethProfile {
        arch_radius: a.arch_radius_mm * 1e-3,
        overjet: a.overjet_mm * 1e-3,
        edge: e * 1e-3,
        transition: TEETH_TRANSITION_MM * 1e-3,
        incisal_tip: None,
        upper_slope: geo.upper_slope(),
    };
    geo.vestibule_slope = vestibule_slope(&teeth);
    let u0 = 0.5 * a.mouth_width_mm;
    let rw = a.oo_ring_width_mm;
    let gap = a.rest_lip_gap_mm;

    // Grid axes.
    let n_lip = (u0 / spec.lip_edge_mm).ceil().max(2.0) as usize;
    let (u_pos, _) = half_axis(
        u0,
        n_lip,
        rw,
        spec.per_ring,
        a.face_half_width_mm,
        spec.outer_edge_mm,
        &[],
    );
    let (v_up, _) = half_axis(
        0.0,
        0,
        rw,
        spec.per_ring,
        a.face_top_mm,
        spec.outer_edge_mm,
        &[a.maxilla_attachment_height_mm],
    );
    let (v_dn, _) = half_axis(
        0.0,
        0,
        rw,
        spec.per_ring,
        a.face_bottom_mm,
        spec.outer_edge_mm,
        &[a.mandible_attachment_depth_mm],
    );
    // The deep attachments' edges, on node lines of every level.
    let maxilla_line = nearest_line(&v_up, a.maxilla_attachment_height_mm);
    let mandible_line = nearest_line(&v_dn, a.mandible_attachment_depth_mm);
    let us: Vec<f64> = if half {
        u_pos.clone()
    } else {
        u_pos
            .iter()
            .rev()
            .map(|u| -u)
            .chain(u_pos.iter().skip(1).copied())
            .collect()
    };
    let vs: Vec<f64> = v_dn
        .iter()
        .rev()
        .map(|v| -v)
        .chain(v_up.iter().skip(1).copied())
        .collect();
    let nw = 3 * spec.per_layer;
    let ws: Vec<f64> = (0..=nw).map(|k| k as f64 / nw as f64).collect();
    let (ni, nj, nk) = (us.len(), vs.len(), ws.len());
    let j0 = v_dn.len() - 1; // row index of v = 0
    // Slit columns: strictly inside the mouth corners.
    let in_slit = |i: usize| us[i].abs() < u0 - 1e-9;

    // Ring distance of an element (column i..i+1, row j..j+1) from the slit, in ring units.
    let ring_of = |i: usize, j: usize| -> usize {
        let uc = 0.5 * (us[i] + us[i + 1]);
        let vc = 0.5 * (vs[j] + vs[j + 1]);
        let dv = vc.abs() / rw;
        let du = if uc.abs() > u0 {
            (uc.abs() - u0) / rw
        } else {
            0.0
        };
        dv.max(du).floor() as usize + 1
    };

    // Nodes.
    // The rest opening spans `rest_opening_width_mm`; beyond it the margins touch.
    let uo = 0.5 * a.rest_opening_width_mm;
    let lens = |u: f64| (1.0 - (u / uo).powi(2)).max(0.0).sqrt();
    let decay = 2.0 * rw;
    // The lens offset is carried unchanged over `hold`, then fades out over `decay`.
    let hold = a.rest_lens_hold_rings * rw;
    let mut nodes: Vec<Vec3> = Vec::with_capacity(ni * nj * nk + ni * nk);
    let mut id = vec![usize::MAX; ni * nj * nk];
    let mut id_lower = vec![usize::MAX; ni * nk];
    let gidx = |i: usize, j: usize, k: usize| (k * nj + j) * ni + i;
    let mut param: Vec<(f64, f64, f64)> = Vec::new(); // (u, v_grid, w) of each face node
    // The grid row nearest the upper incisal edge is moved to the edge's height where the deep
    // surface lies on the teeth (see `edge_row`, applied in `Geometry::mapped`).
    geo.edge_row = edge_row(&vs, j0, a.upper_incisor_edge_mm).map(|(j, shift)| (vs[j], shift));
    geo.columns = us.clone();
    let geo = geo;
    let place = |u: f64,
                 vg: f64,
                 sign: f64,
                 w: f64,
                 nodes: &mut Vec<Vec3>,
                 param: &mut Vec<(f64, f64, f64)>| {
        let s = if vg != 0.0 { vg.signum() } else { sign };
        let v = vg + s * 0.5 * gap * lens(u) * (1.0 - (vg.abs() - hold).max(0.0) / decay).max(0.0);
        nodes.push(geo.mapped(u, v, vg, w) * 1e-3);
        param.push((u, vg, w));
        nodes.len() - 1
    };
    for k in 0..nk {
        for j in 0..nj {
            for i in 0..ni {
                id[gidx(i, j, k)] = place(us[i], vs[j], 1.0, ws[k], &mut nodes, &mut param);
                if j == j0 && in_slit(i) {
                    id_lower[k * ni + i] = place(us[i], vs[j], -1.0, ws[k], &mut nodes, &mut param);
                }
            }
        }
    }
    let face_nodes = nodes.len();

    // Elements.
    let mut elements = Vec::new();
    let mut element_layer = Vec::new();
    let mut element_oo = Vec::new();
    let mut element_param = Vec::new();
    let node_at = |i: usize, j: usize, k: usize, lower_side: bool| {
        if lower_side && j == j0 && in_slit(i) {
            id_lower[k * ni + i]
        } else {
            id[gidx(i, j, k)]
        }
    };
    for k in 0..nk - 1 {
        let layer = Layer::ALL[k / spec.per_layer];
        for j in 0..nj - 1 {
            let lower_side = j < j0; // element below the slit
            for i in 0..ni - 1 {
                let n = |ii, jj, kk| node_at(ii, jj, kk, lower_side);
                elements.push([
                    n(i, j, k),
                    n(i + 1, j, k),
                    n(i + 1, j + 1, k),
                    n(i, j + 1, k),
                    n(i, j, k + 1),
                    n(i + 1, j, k + 1),
                    n(i + 1, j + 1, k + 1),
                    n(i, j + 1, k + 1),
                ]);
                element_layer.push(layer);
                let ring = ring_of(i, j);
                let half = if lower_side {
                    LipHalf::Lower
                } else {
                    LipHalf::Upper
                };
                element_oo.push((ring <= 4).then_some(OoSet {
                    half,
                    layer,
                    ring: ring as u8,
                }));
                element_param.push((
                    0.5 * (us[i] + us[i + 1]),
                    0.5 * (vs[j] + vs[j + 1]),
                    0.5 * (ws[k] + ws[k + 1]),
                ));
            }
        }
    }

    // Boundary conditions.
    let mut node_role = vec![NodeRole::Free; face_nodes];
    let umax = a.face_half_width_mm;
    for (n, &(u, vg, w)) in param.iter().enumerate() {
        // The rim is held where it meets bone: the upper rim (below the nose) and the lateral
        // rim above the upper lip on the skull, the lower rim and the lateral rim below the lower
        // lip on the mandible. Between them the lateral rim cuts through the cheek and is left
        // free, so that opening the jaw stretches the whole cheek rather than one element.
        let lateral = (u.abs() - umax).abs() < 1e-9;
        let rim = (vg - a.face_top_mm).abs() < 1e-9
            || (vg + a.face_bottom_mm).abs() < 1e-9
            || (lateral && (vg > a.upper_lip_height_mm || vg < -a.lower_lip_height_mm));
        let below = vg < 0.0 || (vg == 0.0 && u.abs() < u0 && nodes[n].y < 0.0);
        if rim {
            node_role[n] = if below {
                NodeRole::Mandible
            } else {
                NodeRole::Skull
            };
        } else if w == 0.0 {
            if vg >= maxilla_line - 1e-9 {
                node_role[n] = NodeRole::Skull;
            } else if vg <= -mandible_line + 1e-9 {
                node_role[n] = NodeRole::Mandible;
            }
        }
    }
    let deep_free_nodes: Vec<usize> = (0..face_nodes)
        .filter(|&n| param[n].2 == 0.0 && node_role[n] == NodeRole::Free)
        .collect();
    // The midsagittal skin profile, top to bottom (upper copy of the slit node first).
    let mut midline_skin: Vec<usize> = (0..face_nodes)
        .filter(|&n| param[n].2 == 1.0 && param[n].0.abs() < 1e-9)
        .collect();
    midline_skin.sort_by(|&a, &b| nodes[b].y.total_cmp(&nodes[a].y));
    // The commissure: the skin node at the end of the slit on the +x side (u = u₀, v = 0; a
    // single node, the slit's upper and lower copies end inside it), a flesh point like a
    // lip-corner marker.
    let corner_skin_node = (0..face_nodes)
        .find(|&n| {
            let (u, vg, w) = param[n];
            w == 1.0 && vg == 0.0 && (u - u0).abs() < 1e-9
        })
        .expect("the grid has a column at the mouth corner");

    // Margins: the slit rows, upper and lower copies.
    let mut upper_margin_nodes = Vec::new();
    let mut lower_margin_nodes = Vec::new();
    for k in 0..nk {
        for i in 0..ni {
            if in_slit(i) {
                upper_margin_nodes.push(id[gidx(i, j0, k)]);
                lower_margin_nodes.push(id_lower[k * ni + i]);
            }
        }
    }
    // Margin quads (columns touching the slit): upper faces face down (−v), lower faces face up.
    let mut upper_margin = Surface::default();
    let mut lower_margin = Surface::default();
    let mut upper_margin_quads = Vec::new();
    let mut lower_margin_quads = Vec::new();
    for k in 0..nk - 1 {
        for i in 0..ni - 1 {
            if !(in_slit(i) || in_slit(i + 1)) {
                continue;
            }
            let (a0, a1, a2, a3) = (
                node_at(i, j0, k, false),
                node_at(i + 1, j0, k, false),
                node_at(i + 1, j0, k + 1, false),
                node_at(i, j0, k + 1, false),
            );
            // Normal of (a0, a1, a2) is ξ × ζ = −η: down. Good for the upper lip.
            upper_margin.triangles.push([a0, a1, a2]);
            upper_margin.triangles.push([a0, a2, a3]);
            upper_margin_quads.push([a0, a1, a2, a3]);
            let (b0, b1, b2, b3) = (
                node_at(i, j0, k, true),
                node_at(i + 1, j0, k, true),
                node_at(i + 1, j0, k + 1, true),
                node_at(i, j0, k + 1, true),
            );
            lower_margin.triangles.push([b0, b2, b1]);
            lower_margin.triangles.push([b0, b3, b2]);
            lower_margin_quads.push([b0, b3, b2, b1]);
        }
    }

    // Exterior quads: faces used once.
    let mut face_count: HashMap<[usize; 4], ([usize; 4], u32)> = HashMap::new();
    for e in &elements {
        for f in crate::mesh::HEX_FACES {
            let q = [e[f[0]], e[f[1]], e[f[2]], e[f[3]]];
            let mut key = q;
            key.sort_unstable();
            face_count.entry(key).or_insert((q, 0)).1 += 1;
        }
    }
    let mut boundary_quads: Vec<[usize; 4]> = face_count
        .into_values()
        .filter(|&(q, c)| c == 1 && !q.iter().all(|&n| param[n].0 == 0.0))
        .map(|(q, _)| q)
        .collect();
    boundary_quads.sort_unstable();

    // Lip surface nodes for protrusion: skin and margin nodes within the lips.
    let in_lip_u = |u: f64| u.abs() <= u0 + 4.0 * rw;
    let mut upper_lip_nodes = Vec::new();
    let mut lower_lip_nodes = Vec::new();
    let mut is_lower_copy = vec![false; face_nodes];
    for &n in &lower_margin_nodes {
        is_lower_copy[n] = true;
    }
    for (n, &(u, vg, w)) in param.iter().enumerate() {
        let margin = vg == 0.0 && u.abs() < u0;
        if !(w == 1.0 || margin) || !in_lip_u(u) {
            continue;
        }
        let upper = vg > 0.0 || (margin && !is_lower_copy[n]);
        let lower = vg < 0.0 || (margin && is_lower_copy[n]);
        if upper && vg <= a.upper_lip_height_mm {
            upper_lip_nodes.push(n);
        } else if lower && vg >= -a.lower_lip_height_mm {
            lower_lip_nodes.push(n);
        }
    }

    // Teeth: the analytic incisor/gum surface the deep surface was built on, and two frame nodes
    // on the mandible (in no element) that carry the lower teeth's pose when the jaw moves.
    let lower_teeth =
        teeth.lower_incisors((e + a.overbite_mm) * 1e-3, LOWER_INCISAL_RADIUS_MM * 1e-3);
    let (upper_incisor, lower_incisor) = a.incisor_points_m();
    let jaw_frame_nodes = [nodes.len(), nodes.len() + 1];
    nodes.push(lower_incisor);
    nodes.push(lower_incisor + Vec3::new(0.0, 0.0, -0.04));
    node_role.extend([NodeRole::Mandible, NodeRole::Mandible]);

    // The deep faces that still cut the teeth at rest beyond the tolerance come off them.
    let lifts = if lift {
        let sliding: Vec<[usize; 4]> =
            sliding_quads(&boundary_quads, &deep_free_nodes, nodes.len())
                .copied()
                .collect();
        // Each deep node's cap: a quarter of its thinnest element through the thickness (the
        // element's edge from it to the node above it in the same grid column), at most
        // LIFT_CAP_MM.
        let mut cap = vec![LIFT_CAP_MM * 1e-3; nodes.len()];
        for el in &elements {
            for &a in el {
                if param[a].2 != 0.0 {
                    continue;
                }
                let (u, vg, _) = param[a];
                for &b in el {
                    let (ub, vb, wb) = param[b];
                    if ub == u && vb == vg && wb > 0.0 {
                        cap[a] = cap[a].min(0.25 * (nodes[b] - nodes[a]).norm());
                    }
                }
            }
        }
        lift_faces_off_teeth(&mut nodes, &sliding, &cap, &teeth, &lower_teeth)
    } else {
        HashMap::new()
    };

    // Tributary areas on contact surfaces.
    let mut node_area = vec![0.0; nodes.len()];
    for s in [&upper_margin, &lower_margin] {
        for t in &s.triangles {
            let ar = 0.5
                * (nodes[t[1]] - nodes[t[0]])
                    .cross(&(nodes[t[2]] - nodes[t[0]]))
                    .norm();
            for &n in t {
                node_area[n] += ar / 3.0;
            }
        }
    }
    for q in &boundary_quads {
        if q.iter().all(|&n| param[n].2 == 0.0) {
            let ar = 0.5
                * (nodes[q[2]] - nodes[q[0]])
                    .cross(&(nodes[q[3]] - nodes[q[1]]))
                    .norm();
            for &n in q {
                node_area[n] += ar / 4.0;
            }
        }
    }

    let mesh = HexMesh {
        nodes,
        elements,
        ..Default::default()
    };
    let report = MeshReport {
        lifted_nodes: lifts.values().filter(|&&d| d > 0.0).count(),
        max_lift_mm: lifts.values().copied().fold(0.0, f64::max) * 1e3,
        ..MeshReport::of(&mesh, face_nodes)
    };
    // The anatomy's checks name the parameter behind each known way to break the mesh; this
    // floor catches any combination they miss, so that no inverted or degenerate element is
    // ever handed to the solver.
    if report.min_scaled_jacobian < MIN_SCALED_JACOBIAN {
        let e = report.worst_element;
        let (u, v, _) = element_param[e];
        return Err(AnatomyError {
            parameter: "",
            value: report.min_scaled_jacobian,
            expected: format!(
                "a mesh without inverted or degenerate elements at {level:?}: element {e} ({} \
                 layer, {:.1} mm along the arch from the midline, {:.1} mm {} the lip line) has a \
                 scaled Jacobian of {:.3}, below {MIN_SCALED_JACOBIAN}; change the parameters \
                 that shape that region",
                format!("{:?}", element_layer[e]).to_lowercase(),
                u.abs(),
                v.abs(),
                if v >= 0.0 { "above" } else { "below" },
                report.min_scaled_jacobian
            ),
        });
    }
    let mut fibre = fibre_directions(&a, &element_oo, &element_param, |u, v, w| {
        geo.design(u, v, w)
    });
    // The marginal rings follow the lip line ([`AnatomyParams::oo_lip_line_rings`]): between
    // the mouth corners, the fibres of their elements run along the element's own rows as
    // built (the rest opening's lens, the bow, the arch), the mean of its four edges along the
    // lip.
    let lip_line_rings = a.oo_lip_line_rings as u8;
    let x = &mesh.nodes;
    for (e, el) in mesh.elements.iter().enumerate() {
        let Some(set) = element_oo[e] else { continue };
        if set.ring > lip_line_rings || element_param[e].0.abs() > u0 {
            continue;
        }
        let along = (x[el[1]] - x[el[0]])
            + (x[el[2]] - x[el[3]])
            + (x[el[5]] - x[el[4]])
            + (x[el[6]] - x[el[7]]);
        fibre[e] = along.normalize();
    }
    let mut model = FaceModel {
        mesh,
        face_nodes,
        node_role,
        element_layer,
        element_oo,
        fibre,
        teeth,
        lower_teeth,
        jaw_frame_nodes,
        deep_free_nodes,
        midline_skin,
        corner_skin_node,
        upper_margin_nodes,
        lower_margin_nodes,
        upper_margin,
        lower_margin,
        upper_margin_quads,
        lower_margin_quads,
        node_area,
        upper_lip_nodes,
        lower_lip_nodes,
        boundary_quads,
        incisor_points: (upper_incisor, lower_incisor),
        report,
        anatomy: a,
    };
    model.name_sets();
    Ok(model)
}

/// The `quads` whose four nodes are among `deep_free` (of `n_nodes`): the sliding deep surface
/// ([`FaceModel::sliding_deep_quads`]).
fn sliding_quads<'a>(
    quads: &'a [[usize; 4]],
    deep_free: &[usize],
    n_nodes: usize,
) -> impl Iterator<Item = &'a [usize; 4]> {
    let mut free = vec![false; n_nodes];
    for &n in deep_free {
        free[n] = true;
    }
    quads.iter().filter(move |q| q.iter().all(|&n| free[n]))
}

impl FaceModel {
    /// The quads of the sliding deep surface: exterior quads whose four nodes are free deep
    /// nodes (a quad with an attached node does not slide on the teeth). The teeth contact puts
    /// its slave lattice on these ([`crate::simulation::teeth_slave_points`]) and the
    /// penetration audit its probes ([`crate::contact::PenetrationAudit`]).
    pub fn sliding_deep_quads(&self) -> impl Iterator<Item = &[usize; 4]> {
        sliding_quads(
            &self.boundary_quads,
            &self.deep_free_nodes,
            self.mesh.nodes.len(),
        )
    }

    /// Element sets by the paper's names: `upper.S1` … and node sets `skull`, `mandible`,
    /// `deep_free`, `upper_lip`, `lower_lip`.
    fn name_sets(&mut self) {
        for (e, s) in self.element_oo.iter().enumerate() {
            if let Some(s) = s {
                self.mesh
                    .element_sets
                    .entry(s.to_string())
                    .or_default()
                    .push(e);
            }
        }
        let role = |r: NodeRole| -> Vec<usize> {
            (0..self.face_nodes)
                .filter(|&n| self.node_role[n] == r)
                .collect()
        };
        let skull = role(NodeRole::Skull);
        let mandible = role(NodeRole::Mandible);
        self.mesh.node_sets.insert("skull".into(), skull);
        self.mesh.node_sets.insert("mandible".into(), mandible);
        self.mesh
            .node_sets
            .insert("deep_free".into(), self.deep_free_nodes.clone());
        self.mesh
            .node_sets
            .insert("upper_lip".into(), self.upper_lip_nodes.clone());
        self.mesh
            .node_sets
            .insert("lower_lip".into(), self.lower_lip_nodes.clone());
    }

    /// Elements of a union of OO sets.
    pub fn elements_of(&self, sets: &[OoSet]) -> Vec<usize> {
        (0..self.element_oo.len())
            .filter(|&e| self.element_oo[e].is_some_and(|s| sets.contains(&s)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::OoSet;

    #[test]
    fn the_quality_floor_refuses_a_tangled_mesh_naming_its_region() {
        // An anatomy that the parameter check refuses (the upper face recedes behind the arch
        // axis at the top rim), built past that check: its mesh has inverted corners.
        let a = AnatomyParams {
            arch_radius_mm: 35.0,
            face_half_width_mm: 54.0,
            oo_ring_width_mm: 2.5,
            face_top_mm: 40.0,
            upper_lip_height_mm: 12.0,
            upper_incisor_edge_mm: 2.0,
            upper_alveolar_setback_mm: 8.0,
            ..Default::default()
        };
        assert_eq!(a.validate().unwrap_err().parameter, "upperAlveolarSetback");
        for half in [false, true] {
            let e = build_validated(&a, MeshLevel::Coarse, half, true).unwrap_err();
            assert_eq!(e.parameter, "");
            assert!(e.value < 0.0, "{e}");
            assert!(e.to_string().starts_with("the anatomy is invalid"), "{e}");
            assert!(e.to_string().contains("above the lip line"), "{e}");
        }
        // Just inside the check, the same anatomy builds above the floor.
        let ok = AnatomyParams {
            upper_alveolar_setback_mm: 3.6,
            ..a
        };
        ok.validate().unwrap();
        assert!(
            build_face(&ok, MeshLevel::Coarse)
                .unwrap()
                .report
                .min_scaled_jacobian
                > 0.2
        );
    }

    #[test]
    fn every_level_is_valid_and_reported() {
        for level in MeshLevel::ALL {
            let f = build_face(&AnatomyParams::default(), level).unwrap();
            let r = f.report;
            eprintln!(
                "{level:?}: {} elements, {} nodes, min scaled Jacobian {:.3}, median edge {:.2} mm",
                r.elements, r.nodes, r.min_scaled_jacobian, r.median_edge_mm
            );
            assert!(r.min_scaled_jacobian > 0.2, "{level:?} has a poor element");
            // Every OO set is non-empty; rings are disjoint by construction.
            for s in OoSet::all() {
                assert!(!f.elements_of(&[s]).is_empty(), "{level:?}: {s} is empty");
            }
            assert!(
                f.fibre
                    .iter()
                    .zip(&f.element_oo)
                    .all(|(a, s)| s.is_none() || (a.norm() - 1.0).abs() < 1e-9)
            );
            assert!(!f.deep_free_nodes.is_empty());
            assert_eq!(f.upper_margin_nodes.len(), f.lower_margin_nodes.len());
        }
    }

    #[test]
    fn default_level_loop_resembles_the_reference() {
        let f = build_face(&AnatomyParams::default(), MeshLevel::Default).unwrap();
        let up = f
            .elements_of(&[OoSet {
                half: LipHalf::Upper,
                layer: Layer::Superficial,
                ring: 1,
            }])
            .len();
        let lo = f
            .elements_of(&[OoSet {
                half: LipHalf::Lower,
                layer: Layer::Superficial,
                ring: 1,
            }])
            .len();
        eprintln!("ring-1 superficial loop: {up} upper + {lo} lower elements");
        assert!((20..=40).contains(&up) && (20..=40).contains(&lo));
    }

    #[test]
    fn the_lips_are_apart_at_rest_and_rest_on_the_teeth() {
        let a = AnatomyParams::default();
        let f = build_face(&a, MeshLevel::Default).unwrap();
        // Midline margin gap equals the rest gap.
        let mid_gap = f
            .upper_margin_nodes
            .iter()
            .zip(&f.lower_margin_nodes)
            .map(|(&u, &l)| f.mesh.nodes[u].y - f.mesh.nodes[l].y)
            .fold(0.0, f64::max);
        assert!(
            (mid_gap * 1e3 - a.rest_lip_gap_mm).abs() < 1e-6,
            "gap {mid_gap}"
        );
    }

    #[test]
    fn a_narrow_rest_opening_leaves_the_lips_touching_towards_the_corners() {
        let a = AnatomyParams {
            rest_opening_width_mm: 30.0,
            ..Default::default()
        };
        let f = build_face(&a, MeshLevel::Default).unwrap();
        let mut mid_gap: f64 = 0.0;
        for (&u, &l) in f.upper_margin_nodes.iter().zip(&f.lower_margin_nodes) {
            let (pu, pl) = (f.mesh.nodes[u], f.mesh.nodes[l]);
            assert_ne!(u, l);
            let gap = (pu.y - pl.y) * 1e3;
            assert!(gap >= 0.0);
            mid_gap = mid_gap.max(gap);
            // Beyond the rest opening the copies coincide: the lips touch. Arc length u along the
            // arch from the node's angle about the arch axis (z = −r).
            let r = a.arch_radius_mm * 1e-3;
            let u_mm = r * pu.x.atan2(pu.z + r) * 1e3;
            if u_mm.abs() >= 0.5 * a.rest_opening_width_mm {
                assert!(
                    (pu - pl).norm() < 1e-12,
                    "pair at x = {} mm is apart",
                    pu.x * 1e3
                );
            }
        }
        assert!((mid_gap - a.rest_lip_gap_mm).abs() < 1e-6, "gap {mid_gap}");
    }

    #[test]
    fn bowed_rings_arch_away_from_the_opening_and_the_margin_clears_the_teeth() {
        let straight = AnatomyParams {
            oo_ring_bow_mm: 0.0,
            margin_teeth_gap_mm: 0.0,
            ..Default::default()
        };
        let bowed = AnatomyParams {
            oo_ring_bow_mm: 2.0,
            margin_teeth_gap_mm: 3.0,
            ..straight
        };
        // The analytic placement alone: both anatomies' deep faces cut the teeth deeper than
        // the tolerance somewhere, and the lift would move their nodes ([`lift_faces_off_teeth`]).
        let (f0, f1) = (
            build_validated(&straight, MeshLevel::Coarse, false, false).unwrap(),
            build_validated(&bowed, MeshLevel::Coarse, false, false).unwrap(),
        );
        assert_eq!(f0.mesh.nodes.len(), f1.mesh.nodes.len());
        assert!(f1.report.min_scaled_jacobian > 0.2);
        // Skin nodes on the midline: those one ring or more from the slit are 2 mm further from
        // it; the margin itself stays (the rest opening is unchanged).
        let rw = straight.oo_ring_width_mm * 1e-3;
        for (&n0, &n1) in f0.midline_skin.iter().zip(&f1.midline_skin) {
            let (y0, y1) = (f0.mesh.nodes[n0].y, f1.mesh.nodes[n1].y);
            if y0.abs() >= rw + 0.5e-3 {
                assert!(((y1 - y0).abs() - 2e-3).abs() < 1e-9, "{y0} → {y1}");
                assert_eq!(y1.signum(), y0.signum());
            }
        }
        // The deep margin nodes at the midline stand the clearance in front of the teeth, on
        // top of the arch's sag between their columns (`Geometry::arch_sag`; the columns are
        // the same with and without the clearance).
        let midline_gaps = |f: &FaceModel| -> Vec<f64> {
            f.upper_margin_nodes
                .iter()
                .chain(&f.lower_margin_nodes)
                .filter(|&&n| f.mesh.nodes[n].x.abs() < 1e-9 && f.deep_free_nodes.contains(&n))
                .map(|&n| f.teeth.gap(&f.mesh.nodes[n]).0)
                .collect()
        };
        let sag = midline_gaps(&f0);
        // The midline column's neighbour: the nearest margin node off the midline, whose arc
        // length u₁ along the arch gives the sag u₁²/(8R).
        let r = straight.arch_radius_mm;
        let u1 = f0
            .upper_margin_nodes
            .iter()
            .map(|&n| f0.mesh.nodes[n] * 1e3)
            .filter(|p| p.x > 1e-6)
            .map(|p| r * p.x.atan2(p.z + r))
            .fold(f64::INFINITY, f64::min);
        let want_sag = u1 * u1 / (8.0 * r) * 1e-3;
        assert!(
            sag.iter().all(|g| (g - want_sag).abs() < 1e-9),
            "{sag:?} m, the sag of {u1} mm columns is {want_sag} m"
        );
        for (f, want) in [(&f0, 0.0), (&f1, 3e-3)] {
            let mut checked = 0;
            for &n in f.upper_margin_nodes.iter().chain(&f.lower_margin_nodes) {
                let p = f.mesh.nodes[n];
                if p.x.abs() < 1e-9 && f.deep_free_nodes.contains(&n) {
                    let (g, _, _) = f.teeth.gap(&p);
                    let want = want + sag[checked];
                    assert!((g - want).abs() < 1e-9, "gap {g}, expected {want}");
                    checked += 1;
                }
            }
            assert_eq!(
                checked, 2,
                "one upper and one lower deep margin node on the midline"
            );
        }
    }

    #[test]
    fn the_edge_row_is_the_row_nearest_the_edge_and_never_meets_its_neighbour() {
        let vs = [-8.4, -4.2, 0.0, 4.2, 8.4];
        let close = |r: Option<(usize, f64)>, j: usize, shift: f64| {
            let (rj, rs) = r.unwrap();
            assert!(rj == j && (rs - shift).abs() < 1e-12, "{r:?}");
        };
        close(edge_row(&vs, 2, -2.4), 1, 1.8);
        close(edge_row(&vs, 2, -6.0), 1, -1.8);
        // Near the slit the row stops half way to it; the slit and the rim never move.
        close(edge_row(&vs, 2, -0.5), 1, 2.1);
        close(edge_row(&vs, 2, 1.0), 3, -2.1);
        close(edge_row(&vs, 2, -9.0), 1, -2.1);
        assert_eq!(edge_row(&vs, 2, -4.2), None);
    }

    #[test]
    fn lateral_deep_nodes_meet_the_incisal_edge_and_bridge_the_step_below_it() {
        let a = AnatomyParams::default();
        let (u0, r) = (0.5 * a.mouth_width_mm, a.arch_radius_mm);
        let e = a.upper_incisor_edge_mm * 1e-3;
        // The line from the edge at the vestibule's slope stays within the tolerance of the
        // teeth; a steeper one does not.
        let f = build_face(&a, MeshLevel::Default).unwrap();
        let m = vestibule_slope(&f.teeth);
        let cut = |m: f64| {
            (1..=3000)
                .map(|i| {
                    let s = f.teeth.transition * i as f64 / 3000.0;
                    let p = Vec3::new(0.0, e - s, -m * s);
                    let (g, n, _) = f.teeth.gap(&p);
                    (-g / n.norm()).max(0.0)
                })
                .fold(0.0, f64::max)
        };
        let tol = DEEP_CHORD_TOLERANCE_MM * 1e-3;
        assert!(
            m > 0.5 && cut(m) <= tol * 1.001 && cut(1.05 * m) > tol,
            "slope {m}"
        );
        for level in MeshLevel::ALL {
            let f = build_face(&a, level).unwrap();
            let mut on_edge = 0;
            let mut columns = std::collections::BTreeSet::new();
            // (u mm, y m, gap mm) of the lateral deep nodes beyond the corner column.
            let mut gaps = Vec::new();
            for &n in &f.deep_free_nodes {
                let p = f.mesh.nodes[n];
                // No deep node lies inside the teeth.
                assert!(f.teeth.gap(&p).0 > -1e-12, "{level:?}: node {n} at {p:?}");
                let u = r * (p.x * 1e3).atan2(p.z * 1e3 + r);
                // (The corner column u = u₀ itself is lateral; 1e-6 mm absorbs the rounding of
                // the angle.)
                if u.abs() < u0 - 1e-6 {
                    continue;
                }
                columns.insert((u * 1e3).round() as i64);
                on_edge += usize::from((p.y - e).abs() < 1e-12);
                if u.abs() > u0 + 1e-6 {
                    gaps.push((u, p.y, f.teeth.gap(&p).0 * 1e3));
                }
            }
            // Every lateral column has its deep node on the edge's height.
            assert!(
                on_edge == columns.len() && on_edge >= 8,
                "{level:?}: {on_edge} nodes on the edge, {} lateral columns",
                columns.len()
            );
            // Each node stands off the teeth by the arch's sag to its farther neighbouring
            // column (`Geometry::arch_sag`; 0.02–0.05 mm at level 1, up to 0.12 mm at level
            // 0), on and above the edge exactly; below it the finer levels' nodes stand off the
            // step besides (the vestibule), the coarser levels' do not.
            let cols: Vec<f64> = columns.iter().map(|&c| c as f64 * 1e-3).collect();
            let mut vestibule = 0.0f64;
            for &(u, y, gap) in &gaps {
                let i = cols.iter().position(|c| (c - u).abs() < 1e-3).unwrap();
                let du = [
                    i.checked_sub(1).map(|k| u - cols[k]),
                    cols.get(i + 1).map(|c| c - u),
                ]
                .into_iter()
                .flatten()
                .fold(0.0, f64::max);
                let sag = du * du / (8.0 * r);
                if y > e - 1e-9 {
                    assert!(
                        (gap - sag).abs() < 0.02 * sag + 1e-5,
                        "{level:?}: u {u:.3}, y {y}: gap {gap:.5} mm, sag {sag:.5} mm"
                    );
                } else {
                    assert!(
                        gap > sag - 1e-5,
                        "{level:?}: u {u:.3}, y {y}: {gap} < {sag}"
                    );
                    vestibule = vestibule.max(gap - sag);
                }
            }
            match level {
                MeshLevel::Coarse | MeshLevel::Default => {
                    assert!(vestibule < 0.02 * 0.12, "{level:?}: {vestibule} mm")
                }
                _ => assert!(vestibule > 1.0, "{level:?}: {vestibule} mm"),
            }
        }
    }

    #[test]
    fn a_receding_upper_face_keeps_the_deep_surface_on_the_teeth() {
        // The incisal edge at −1.5 mm and the nose base at 17 mm, which the linear law below
        // is written for (y / 17 mm of the setback from 1.5 mm above the edge).
        let vertical = AnatomyParams {
            upper_alveolar_setback_mm: 0.0,
            upper_lip_setback_mm: 0.0,
            upper_incisor_edge_mm: -1.5,
            upper_lip_height_mm: 17.0,
            ..Default::default()
        };
        let leaning = AnatomyParams {
            upper_alveolar_setback_mm: 3.0,
            upper_lip_setback_mm: 2.0,
            ..vertical
        };
        let (f0, f1) = (
            build_face(&vertical, MeshLevel::Coarse).unwrap(),
            build_face(&leaning, MeshLevel::Coarse).unwrap(),
        );
        assert_eq!(f0.teeth.upper_slope, 0.0);
        assert!(f1.report.min_scaled_jacobian > 0.2);
        // Above the margin region every free deep node lies on the (receding) teeth surface,
        // off it by the arch's sag between its columns (`Geometry::arch_sag`, at most 0.12 mm
        // on the coarse level).
        for f in [&f0, &f1] {
            let mut checked = 0;
            for &n in &f.deep_free_nodes {
                let p = f.mesh.nodes[n];
                if p.y > 12e-3 {
                    let g = f.teeth.gap(&p).0;
                    assert!(g > -1e-9 && g < 0.12e-3, "gap {g}");
                    checked += 1;
                }
            }
            assert!(checked > 10);
        }
        // On the midline, from 1.5 mm above the incisal edge (−1.5 mm) the recession is linear,
        // y/17 mm of the setback (full at the nose base, y = 17 mm): 3 mm deep, 2 mm skin.
        let h = leaning.upper_lip_height_mm * 1e-3;
        let mut deep_checked = 0;
        for n in 0..f0.face_nodes {
            let (p0, p1) = (f0.mesh.nodes[n], f1.mesh.nodes[n]);
            if p0.x.abs() > 1e-9 || p0.y < 12e-3 {
                continue;
            }
            assert!((p0.y - p1.y).abs() < 1e-12);
            let r = p0.y / h;
            if f0.midline_skin.contains(&n) {
                assert!((p0.z - p1.z - 2e-3 * r).abs() < 1e-9, "skin at y {}", p0.y);
            } else if (-1e-9..0.12e-3).contains(&f0.teeth.gap(&p0).0) {
                // A deep node (off the teeth by the arch's sag).
                assert!((p0.z - p1.z - 3e-3 * r).abs() < 1e-9, "deep at y {}", p0.y);
                deep_checked += 1;
            }
        }
        assert!(deep_checked >= 2);
        let e = Vec3::new(0.0, leaning.upper_incisor_edge_mm * 1e-3, 0.0);
        assert!(f1.teeth.gap(&e).0.abs() < 1e-12);
    }

    /// With `ooLipLineRings` = 1 the ring-1 fibres between the mouth corners run along the
    /// element's rows (parallel to the margin, curving with the rest opening's lens), and every
    /// other OO element keeps the canonical loop's fibre; with 0 all are the loop's. Where the
    /// margin curves, the two differ.
    #[test]
    fn marginal_ring_fibres_follow_the_lip_line() {
        let line = build_face(&AnatomyParams::default(), MeshLevel::Default).unwrap();
        let lp = AnatomyParams {
            oo_lip_line_rings: 0.0,
            ..Default::default()
        };
        let loop_only = build_face(&lp, MeshLevel::Default).unwrap();
        let (u0, x) = (0.5e-3 * lp.mouth_width_mm, &line.mesh.nodes);
        let mut worst_angle = 0.0f64;
        for (e, set) in line.element_oo.iter().enumerate() {
            let Some(set) = set else { continue };
            let el = &line.mesh.elements[e];
            let centre = el.iter().map(|&n| x[n]).sum::<Vec3>() / 8.0;
            if set.ring == 1 && centre.x.abs() < 0.6 * u0 {
                // Across the rest opening and a little beyond (the corners' elements are
                // sheared by the arch and the margin's clearance from the teeth): parallel to
                // the element's edge on the margin side, one of its rows.
                let edge = if set.half == LipHalf::Upper {
                    x[el[1]] - x[el[0]]
                } else {
                    x[el[2]] - x[el[3]]
                };
                let c = line.fibre[e].dot(&edge.normalize()).abs();
                assert!(
                    c > 0.99,
                    "element {e} {set} at {centre:?}: fibre {:?} vs margin edge {edge:?}",
                    line.fibre[e]
                );
                let off = line.fibre[e].dot(&loop_only.fibre[e]).abs().min(1.0).acos();
                worst_angle = worst_angle.max(off.to_degrees());
            } else if set.ring > 1 {
                assert_eq!(
                    line.fibre[e], loop_only.fibre[e],
                    "element {e} of ring {}",
                    set.ring
                );
            }
        }
        eprintln!(
            "ring 1: largest angle between the lip-line and the loop fibre {worst_angle:.1}°"
        );
        assert!(
            worst_angle > 5.0,
            "the lip line and the loop agree everywhere ({worst_angle}°)"
        );
    }

    /// `restLensHoldRings`: at 0 the rest lens's offset fades out within rings 1–2, so ring 2
    /// is pinched at the midline where the lens is tallest; held over two rings, rings 1–2 are
    /// uniform bands around the opening (ring 2 as tall at the midline as far from it). (Out of
    /// [0, 4] it is refused by name: `bad_anatomy_is_refused_by_name`.)
    #[test]
    fn the_rest_lens_can_be_carried_through_the_inner_rings() {
        // Vertical extent of upper ring 2 at the midline and at 3/4 of the way to the corner.
        let extent = |a: &AnatomyParams, x_frac: f64| {
            let f = build_face(a, MeshLevel::Default).unwrap();
            let u0 = 0.5e-3 * a.mouth_width_mm;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for (e, set) in f.element_oo.iter().enumerate() {
                let Some(set) = set else { continue };
                if set.ring != 2 || set.half != LipHalf::Upper || set.layer != Layer::Superficial {
                    continue;
                }
                let el = &f.mesh.elements[e];
                let c = el.iter().map(|&n| f.mesh.nodes[n]).sum::<Vec3>() / 8.0;
                if (c.x.abs() - x_frac * u0).abs() < 2e-3 {
                    for &n in el {
                        lo = lo.min(f.mesh.nodes[n].y);
                        hi = hi.max(f.mesh.nodes[n].y);
                    }
                }
            }
            (hi - lo) * 1e3
        };
        let plain = AnatomyParams::default();
        let held = AnatomyParams {
            rest_lens_hold_rings: 2.0,
            ..Default::default()
        };
        let (p_mid, h_mid) = (extent(&plain, 0.0), extent(&held, 0.0));
        eprintln!("upper S2 height at the midline: {p_mid:.2} mm (hold 0), {h_mid:.2} mm (hold 2)");
        // Pinched by a quarter of the rest gap at 0 (the lens offset halves over ring 2),
        // one ring width tall when held.
        let rw = plain.oo_ring_width_mm;
        assert!(
            (p_mid - (rw - 0.25 * plain.rest_lip_gap_mm)).abs() < 0.3,
            "ring 2 at the midline, hold 0: {p_mid} mm"
        );
        assert!(
            (h_mid - rw).abs() < 0.3,
            "ring 2 at the midline, hold 2: {h_mid} mm"
        );
    }

    #[test]
    fn the_deep_attachments_begin_at_the_same_height_on_every_level() {
        // The deep surface is attached to the maxilla from `maxilla_attachment_height_mm` up
        // and to the mandible from `mandible_attachment_depth_mm` down, on a node line of
        // every level (before, the first grid row past the value: 20.9 mm above, 22.3 at
        // level 2, and 23.4 / 21.2 / 20.1 / 19.0 mm below on levels 0 / 1 / 2 / 3). Heights
        // are grid heights, which the rings' bow lifts near the midline, so the check runs
        // unbowed.
        for (up, down) in [(20.9, 21.2), (19.0, 23.5)] {
            let a = AnatomyParams {
                maxilla_attachment_height_mm: up,
                mandible_attachment_depth_mm: down,
                oo_ring_bow_mm: 0.0,
                ..Default::default()
            };
            for level in MeshLevel::ALL {
                let f = build_face(&a, level).unwrap();
                let y = |n: usize| f.mesh.nodes[n].y * 1e3;
                let highest_free = f.deep_free_nodes.iter().map(|&n| y(n)).fold(-1e9, f64::max);
                let lowest_free = f.deep_free_nodes.iter().map(|&n| y(n)).fold(1e9, f64::min);
                assert!(
                    highest_free < up - 1.0,
                    "{level:?}: free deep node at {highest_free}"
                );
                assert!(
                    lowest_free > -down + 1.0,
                    "{level:?}: free deep node at {lowest_free}"
                );
                let on_line = |h: f64, role: NodeRole| {
                    (0..f.face_nodes)
                        .filter(|&n| (y(n) - h).abs() < 1e-9 && f.node_role[n] == role)
                        .count()
                };
                assert!(
                    on_line(up, NodeRole::Skull) > 0,
                    "{level:?}: no maxilla line"
                );
                assert!(
                    on_line(-down, NodeRole::Mandible) > 0,
                    "{level:?}: no mandible line"
                );
            }
        }
        // Within a quarter of an outer element of the rings' end, the line is the rings' end.
        let a = AnatomyParams {
            maxilla_attachment_height_mm: 17.0,
            oo_ring_bow_mm: 0.0,
            ..Default::default()
        };
        let f = build_face(&a, MeshLevel::Default).unwrap();
        let rings = 4.0 * a.oo_ring_width_mm;
        assert!(
            (0..f.face_nodes).any(|n| (f.mesh.nodes[n].y * 1e3 - rings).abs() < 1e-9
                && f.node_role[n] == NodeRole::Skull)
        );
    }

    #[test]
    fn bad_anatomy_is_refused_by_name() {
        let d = AnatomyParams::default;
        let bad = [
            (
                AnatomyParams {
                    oo_ring_width_mm: 100.0,
                    ..d()
                },
                "ooRingWidth",
            ),
            // A whole number of lip-line rings only.
            (
                AnatomyParams {
                    oo_lip_line_rings: 1.5,
                    ..d()
                },
                "ooLipLineRings",
            ),
        ]
        .into_iter()
        // The lens hold is a number of ring widths in [0, 4].
        .chain([-0.5, 4.5, f64::NAN].map(|h| {
            (
                AnatomyParams {
                    rest_lens_hold_rings: h,
                    ..d()
                },
                "restLensHoldRings",
            )
        }));
        for (a, name) in bad {
            assert_eq!(
                build_face(&a, MeshLevel::Coarse).unwrap_err().parameter,
                name
            );
        }
    }
}
