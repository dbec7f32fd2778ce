//! The sagittal-plane mandible: generalised coordinates q = (s, θ).
//!
//! - s (m): the condyle's forward travel along the [`EminencePath`]; the condyle centre is at
//!   C(s) = C₀ + (0, y(s), s), on the path exactly by construction.
//! - θ (rad): pitch about the lateral (x) axis through the condyle, positive opening (chin down).
//!
//! A body-fixed point with rest position X maps to x(q) = C(s) + R(θ)(X − C₀), with R the rotation
//! about +x: (y, z) ↦ (y cos θ − z sin θ, y sin θ + z cos θ). The x coordinate of every point is
//! unchanged, so points off the midline (face nodes, teeth) map correctly in 3-D.
//!
//! Generalised mass (kinetic energy ½ m |ċ|² + ½ I θ̇², c the centre of mass):
//! M(q) = m J_cᵀ J_c + diag(0, I), with J_c = ∂c/∂q.
//!
//! Applied generalised force Q (all with analytic ∂Q/∂q and ∂Q/∂q̇):
//! - gravity m g⃗ · J_c, g⃗ = (0, −g, 0);
//! - the quadratic-velocity (Coriolis/centrifugal) force of the body's own inertia,
//!   −m J_cᵀ Σ_bc (∂²c/∂q_b∂q_c) q̇_b q̇_c, which the trait's balance M q̈ = Q + Q_face has no
//!   other slot for (M depends on s through the path slope and on θ through the lever arm);
//! - light frame damping: −d_t ċ at the centre of mass and −d_r θ̇;
//! - the occlusal stops, one-sided smooth penalties: the bite stop on the upward penetration of
//!   the lower occlusal stop point (first molar) above its occlusion height, and the incisal
//!   stop on the lower incisors' rounded edge's overlap with the upper incisors' section (their
//!   lingual face, which guides a protruding jaw down, their incisal edge and their labial
//!   face, the corners rounded); both are bounded by the step acceptance like the contacts
//!   ([`RigidBodyDofs::stop_penetrations`]);
//! - joint limits: one-sided penalties keeping s in [0, L] and, optionally, θ ≤ θ_max;
//! - the nine bilateral line muscles (see [`crate::jaw::muscle`]).

// Index loops mirror the component formulas (Q_a, ∂Q_a/∂q_b) in the docs.
#![allow(clippy::needless_range_loop)]

use super::muscle::{ATTACHMENTS, HillParams, LineMuscle, smooth_ramp};
use super::path::EminencePath;
use crate::Vec3;
use crate::anatomy::{AnatomyParams, LOWER_INCISAL_RADIUS_MM, UPPER_INCISAL_EDGE_THICKNESS_MM};
use crate::rigid::RigidBodyDofs;
use crate::scene::JawMuscle;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

/// Index of s in q.
pub const DOF_S: usize = 0;
/// Index of θ in q.
pub const DOF_THETA: usize = 1;

/// Mandible parameters (SI unless the name says mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawParams {
    /// Mass (kg). MODEL.md: 0.2.
    pub mass_kg: f64,
    /// Moment of inertia about the lateral axis through the centre of mass (kg·m²).
    ///
    /// Estimate: the sagittal projection of the mandible as an L of two slender bars, the ramus
    /// (condyle to gonion, 57 mm, 30 % of the mass) and the body (gonion to symphysis, 78 mm,
    /// 70 %), each 25–30 mm high. Own inertias m L²/12 + m h²/12 plus the parallel-axis terms about
    /// the L's centre of mass give ≈ 2.0·10⁻⁴ kg·m² (radius of gyration ≈ 32 mm). Lateral extent
    /// does not contribute to the pitch inertia.
    pub inertia_kgm2: f64,
    /// Gravitational acceleration along −y (m/s²); 0 disables gravity.
    pub gravity_m_s2: f64,
    /// Condyle centre behind the lower incisor tip (mm). MODEL.md: 90.
    pub condyle_behind_mm: f64,
    /// Condyle centre above the lower incisor tip (mm). MODEL.md: 40.
    pub condyle_above_mm: f64,
    /// Position of the centre of mass on the segment from the lower incisor tip (0) to the
    /// condyle (1). MODEL.md: roughly midway.
    pub com_fraction: f64,
    /// The condyle's path.
    pub path: EminencePath,
    /// Translational frame damping rate α_t (1/s): d_t = m α_t on the centre-of-mass velocity.
    pub frame_damping_per_s: f64,
    /// Rotational frame damping rate α_r (1/s): d_r = I α_r on θ̇.
    pub rotary_damping_per_s: f64,
    /// Whether the bite stop (at the molars) acts.
    pub bite_stop: bool,
    /// Bite-stop penalty stiffness (N/m), of the order of the periodontal ligament's.
    pub bite_stiffness_n_per_m: f64,
    /// Penetration over which the bite-stop force blends in smoothly (m).
    pub bite_onset_m: f64,
    /// Lower occlusal stop point relative to the lower incisor tip (mm): the first molar cusp.
    pub bite_point_mm: [f64; 3],
    /// Whether the incisal stop acts (same stiffness and onset as the bite stop): the lower
    /// incisors' edge cannot enter the upper incisors. Without it a jaw that protrudes while it
    /// closes pivots on the molar stop and carries its incisors through the upper ones (jaw alone,
    /// lateral pterygoids 0.3 and the forward-pulling elevators 0.1: 2.8 mm into them on the way
    /// forward; `tests/jaw_dynamics.rs`).
    pub incisal_stop: bool,
    /// Whether the joint limits on s act.
    pub path_limits: bool,
    /// Stiffness of the s limits (N/m).
    pub path_limit_stiffness_n_per_m: f64,
    /// Overshoot over which the s-limit force blends in (m).
    pub path_limit_onset_m: f64,
    /// Largest pitch θ_max (rad) before the capsule/ligament stop engages; `None` disables it.
    /// Default 0.5 rad: with the condyle at the crest of the eminence the lower incisor has then
    /// moved 47 mm (43 mm vertically), a normal adult maximal opening (40–55 mm); the openers at
    /// full activation with the face attached stop short of it (37 mm at the coarse level), the
    /// face and the s-limit holding them.
    pub max_rotation_rad: Option<f64>,
    /// Stiffness of the rotation stop (N·m/rad).
    pub rotation_limit_stiffness: f64,
    /// Overshoot over which the rotation stop blends in (rad).
    pub rotation_limit_onset_rad: f64,
    /// Whether the nine jaw muscles exist.
    pub muscles: bool,
    /// Hill-model constants.
    pub hill: HillParams,
}

impl Default for JawParams {
    fn default() -> Self {
        Self {
            mass_kg: 0.2,
            inertia_kgm2: 2.0e-4,
            gravity_m_s2: 9.81,
            condyle_behind_mm: 90.0,
            condyle_above_mm: 40.0,
            com_fraction: 0.5,
            path: EminencePath::default(),
            frame_damping_per_s: 2.0,
            rotary_damping_per_s: 2.0,
            bite_stop: true,
            bite_stiffness_n_per_m: 2.0e7,
            bite_onset_m: 2.0e-5,
            bite_point_mm: [0.0, -3.0, -35.0],
            incisal_stop: true,
            path_limits: true,
            path_limit_stiffness_n_per_m: 1.0e7,
            path_limit_onset_m: 1.0e-4,
            max_rotation_rad: Some(0.5),
            rotation_limit_stiffness: 50.0,
            rotation_limit_onset_rad: 0.01,
            muscles: true,
            hill: HillParams::default(),
        }
    }
}

/// Kinematics of one body-fixed point: position, ∂x/∂q, ∂²x/∂q² and ∂³x/∂q³ (only the
/// non-zero pure third derivatives ∂³/∂s³ and ∂³/∂θ³ exist).
#[derive(Debug, Clone, Copy)]
struct PointKin {
    x: Vec3,
    j: [Vec3; 2],
    h: [[Vec3; 2]; 2],
    t_sss: Vec3,
    t_ttt: Vec3,
}

/// The rigid mandible with its muscles and stops.
#[derive(Debug, Clone)]
pub struct Mandible {
    params: JawParams,
    condyle_rest: Vec3,
    com_rest: Vec3,
    upper_incisor: Vec3,
    lower_incisor_rest: Vec3,
    bite_point_rest: Vec3,
    incisal: IncisalStop,
    muscles: Vec<LineMuscle>,
    activation: [f64; 9],
}

/// The incisal stop's geometry in the sagittal plane (world, m).
///
/// The lower incisors' edge is the circle of radius r = [`LOWER_INCISAL_RADIUS_MM`] that rounds
/// the lips' lower-teeth plate (`contact::TeethProfile::lower_incisors`): centre c₀ = (e + overbite
/// − r, −overjet − r) at rest, moving with the mandible. The upper incisors' section S is the
/// region above their incisal edge (y ≥ e), behind their labial face (z ≤ 0, the lips' upper
/// teeth surface at the edge; the labial face's recession above the edge is left out, so a
/// lower incisor coming back over it meets the vertical face) and in front of their lingual face,
/// the line from the edge's lingual corner P = (e, −w), w = [`UPPER_INCISAL_EDGE_THICKNESS_MM`]
/// (at most half the overjet), tangent to the rest circle: in occlusion the lower incisors touch
/// the upper ones' lingual faces (a normal occlusion's incisal contact), so a protruding jaw
/// slides down that face at once. The stop's depth is δ = r − dist(c, S) for a centre c outside S
/// (the circle's overlap with the section, with rounded corners: C¹, its normal turning smoothly
/// round P and the labial corner F = (e, 0)) and r plus the depth inside S otherwise. Below the
/// edge the lower incisors pass forward freely (an open jaw), against it they slide edge to edge,
/// and in front of the labial face they are clear (a protrusion past edge to edge).
#[derive(Debug, Clone, Copy, PartialEq)]
struct IncisalStop {
    /// Rest centre c₀ of the lower incisors' rounded edge.
    centre_rest: Vec3,
    /// Radius r of the lower incisors' rounded edge.
    radius: f64,
    /// The upper incisal edge's lingual corner P.
    lingual_corner: Vec3,
    /// The upper incisal edge's labial corner F (on the labial face z = 0).
    labial_corner: Vec3,
    /// Unit normal n of the upper incisors' lingual face, into the tooth (forward and up).
    lingual_normal: Vec3,
}

/// The feature of the upper incisors' section nearest the lower incisors' edge
/// (`IncisalStop`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IncisalFace {
    /// The lingual face, which guides a protruding jaw down.
    Lingual,
    /// The incisal edge's lingual corner, between the lingual face and the edge.
    LingualCorner,
    /// The incisal edge (edge to edge).
    Edge,
    /// The incisal edge's labial corner, between the edge and the labial face.
    LabialCorner,
    /// The labial face (the lower incisors in front, coming back).
    Labial,
}

/// The incisal stop's depth at one position of the lower edge's centre.
#[derive(Debug, Clone, Copy, PartialEq)]
struct IncisalDepth {
    /// δ (m): positive when the circle overlaps the section.
    depth: f64,
    /// ∇δ with respect to the centre: the unit vector towards the nearest point of the section
    /// (outside it) or the nearest face's normal into it (inside).
    normal: Vec3,
    /// 1/dist when the nearest point is a corner (∇²δ = −(I − m mᵀ)/dist there), else 0.
    curvature: f64,
    face: IncisalFace,
}

impl IncisalStop {
    fn new(anatomy: &AnatomyParams) -> Self {
        let mm = 1e-3;
        let e = anatomy.upper_incisor_edge_mm * mm;
        let r = LOWER_INCISAL_RADIUS_MM * mm;
        let w = UPPER_INCISAL_EDGE_THICKNESS_MM.min(0.5 * anatomy.overjet_mm) * mm;
        let centre_rest = Vec3::new(
            0.0,
            e + anatomy.overbite_mm * mm - r,
            -anatomy.overjet_mm * mm - r,
        );
        let lingual_corner = Vec3::new(0.0, e, -w);
        // The tangent from P to the circle with the circle behind it: n·(c₀ − P) = −r, |n| = 1,
        // n = cos φ v̂ + sin φ v̂⊥ with cos φ = −r/|v| (v = c₀ − P, v̂⊥ v̂ turned by +90° in the
        // (y, z) plane). |v| > r because the horizontal offset is overjet + r − w ≥ overjet/2 + r.
        // The +sin root is the one whose tangent point lies behind P and not below the edge for
        // every admissible overbite (0–6 mm) and overjet (1–9 mm): its normal points forward and
        // up, flattening towards +y as the overbite goes to 0 (`incisal_stop_geometry…` below).
        let v = centre_rest - lingual_corner;
        let dist = v.norm();
        let vh = v / dist;
        let vp = Vec3::new(0.0, -vh.z, vh.y);
        let cos = -r / dist;
        let lingual_normal = vh * cos + vp * (1.0 - cos * cos).sqrt();
        Self {
            centre_rest,
            radius: r,
            lingual_corner,
            labial_corner: Vec3::new(0.0, e, 0.0),
            lingual_normal,
        }
    }

    /// The lingual face's direction away from P (up and back).
    fn lingual_tangent(&self) -> Vec3 {
        Vec3::new(0.0, self.lingual_normal.z, -self.lingual_normal.y)
    }

    /// The stop's depth for the lower edge's centre at `c` (see [`IncisalStop`]).
    fn depth(&self, c: &Vec3) -> IncisalDepth {
        let (p, f, n) = (self.lingual_corner, self.labial_corner, self.lingual_normal);
        let r = self.radius;
        let inside = [
            (n.dot(&(c - p)), n, IncisalFace::Lingual),
            (c.y - p.y, Vec3::y(), IncisalFace::Edge),
            (-c.z, -Vec3::z(), IncisalFace::Labial),
        ];
        // Inside S (and at round-off distance outside it): r plus the least face distance.
        let by_faces = || {
            let &(d, normal, face) = inside
                .iter()
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .expect("three faces");
            IncisalDepth {
                depth: r + d,
                normal,
                curvature: 0.0,
                face,
            }
        };
        if inside.iter().all(|x| x.0 >= 0.0) {
            return by_faces();
        }
        // Outside: the nearest point of the lingual ray from P, the edge P–F and the labial ray
        // from F (a clamped parameter is a corner).
        let t = self.lingual_tangent();
        let tl = t.dot(&(c - p));
        let te = c.z - p.z;
        let tf = c.y - f.y;
        let w = f.z - p.z;
        let candidates = [
            if tl > 0.0 {
                (p + t * tl, IncisalFace::Lingual)
            } else {
                (p, IncisalFace::LingualCorner)
            },
            if te <= 0.0 {
                (p, IncisalFace::LingualCorner)
            } else if te >= w {
                (f, IncisalFace::LabialCorner)
            } else {
                (Vec3::new(0.0, p.y, c.z), IncisalFace::Edge)
            },
            if tf > 0.0 {
                (Vec3::new(0.0, c.y, f.z), IncisalFace::Labial)
            } else {
                (f, IncisalFace::LabialCorner)
            },
        ];
        let (q, face) = candidates
            .iter()
            .map(|&(q, face)| ((q - c).norm(), q, face))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, q, face)| (q, face))
            .expect("three features");
        let to = q - c;
        // Outside S the distance is positive; at round-off distance from the boundary the
        // nearest face's normal stands in for the direction (depth r either way).
        let dist = to.norm();
        if dist < 1e-15 {
            return by_faces();
        }
        let corner = matches!(face, IncisalFace::LingualCorner | IncisalFace::LabialCorner);
        IncisalDepth {
            depth: r - dist,
            normal: to / dist,
            curvature: if corner { 1.0 / dist } else { 0.0 },
            face,
        }
    }
}

/// Adds an occlusal stop's penalty V = k ∫ r(δ) to the generalised force `f` and its
/// q-derivative `kq`: δ the stop's depth at the body point `p`, m = ∇δ with respect to the point
/// and κ the curvature of δ across m, so that ∂δ/∂q = m·J and ∂²δ/∂q² = m·H − κ Jᵀ(I − m mᵀ)J
/// (k and the onset are the bite stop's).
fn occlusal_penalty(
    pr: &JawParams,
    p: &PointKin,
    depth: f64,
    m: Vec3,
    curvature: f64,
    f: &mut [f64; 2],
    kq: &mut [[f64; 2]; 2],
) {
    let (r, drr) = smooth_ramp(depth, pr.bite_onset_m);
    if drr > 0.0 {
        let k = pr.bite_stiffness_n_per_m;
        let g = [m.dot(&p.j[0]), m.dot(&p.j[1])];
        for a in 0..2 {
            f[a] -= k * r * g[a];
            for e in 0..2 {
                let hab = m.dot(&p.h[a][e]) - curvature * (p.j[a].dot(&p.j[e]) - g[a] * g[e]);
                kq[a][e] -= k * (drr * g[a] * g[e] + r * hab);
            }
        }
    }
}

#[inline]
fn rot(c: f64, s: f64, d: &Vec3) -> Vec3 {
    Vec3::new(d.x, c * d.y - s * d.z, s * d.y + c * d.z)
}
#[inline]
fn drot(c: f64, s: f64, d: &Vec3) -> Vec3 {
    Vec3::new(0.0, -s * d.y - c * d.z, c * d.y - s * d.z)
}

/// The jaw opening (mm) from the lower mid-incisor point's travel `d` (m) from occlusion. At or
/// below its occlusion height it is the travel's length |d|; above it, the horizontal travel
/// less the rise, √(d_x² + d_z²) − d_y, which is negative when the point has risen more than it
/// has moved horizontally (teeth pressed together). Both branches give the horizontal travel at
/// the occlusion height, so the output is continuous (a plain sign flip of |d| would jump by
/// twice the horizontal travel there).
pub fn signed_opening_mm(d: Vec3) -> f64 {
    let horizontal = (d.x * d.x + d.z * d.z).sqrt();
    let mm = if d.y <= 0.0 {
        d.norm()
    } else {
        horizontal - d.y
    };
    mm * 1e3
}

impl Mandible {
    /// Builds the mandible for an anatomy.
    ///
    /// Geometry (world, m): upper mid-incisor point U = (0, e, 0) with e =
    /// `upper_incisor_edge_mm` (labial face at z = 0); the lower incisor tip sits above the upper
    /// edge by the overbite and behind it by the overjet, L₀ = (0, e + overbite, −overjet); the
    /// condyle rest centre C₀ = L₀ + (0, 40, −90) mm (see [`JawParams`]); the centre of mass on
    /// the segment L₀C₀ at `com_fraction`.
    pub fn new(anatomy: &AnatomyParams, params: JawParams) -> Self {
        let mm = 1e-3;
        let (upper_incisor, lower_incisor_rest) = anatomy.incisor_points_m();
        let condyle_rest = lower_incisor_rest
            + Vec3::new(0.0, params.condyle_above_mm, -params.condyle_behind_mm) * mm;
        let com_rest =
            lower_incisor_rest + (condyle_rest - lower_incisor_rest) * params.com_fraction;
        let bite_point_rest = lower_incisor_rest + Vec3::from(params.bite_point_mm) * mm;
        let muscles = if params.muscles {
            ATTACHMENTS
                .iter()
                .map(|a| {
                    let base = if a.relative_to_incisor {
                        lower_incisor_rest
                    } else {
                        condyle_rest
                    };
                    let origin = base + Vec3::from(a.origin_mm) * mm;
                    let insertion_rest = base + Vec3::from(a.insertion_mm) * mm;
                    LineMuscle {
                        muscle: a.muscle,
                        origin,
                        insertion_rest,
                        opt_length: (insertion_rest - origin).norm(),
                        max_force: a.muscle.max_force_n(),
                    }
                })
                .collect()
        } else {
            Vec::new()
        };
        Self {
            params,
            condyle_rest,
            com_rest,
            upper_incisor,
            lower_incisor_rest,
            bite_point_rest,
            incisal: IncisalStop::new(anatomy),
            muscles,
            activation: [0.0; 9],
        }
    }

    /// The parameters it was built with.
    pub fn params(&self) -> &JawParams {
        &self.params
    }

    /// Sets a muscle pair's activation, clamped to [0, 1] (non-finite values become 0).
    pub fn set_activation(&mut self, m: JawMuscle, a: f64) {
        self.activation[m.index()] = if a.is_finite() {
            a.clamp(0.0, 1.0)
        } else {
            0.0
        };
    }
    /// Sets all nine activations in [`JawMuscle::ALL`] order (clamped like
    /// [`Mandible::set_activation`]).
    pub fn set_activations(&mut self, a: &[f64; 9]) {
        for m in JawMuscle::ALL {
            self.set_activation(m, a[m.index()]);
        }
    }
    /// A muscle pair's activation.
    pub fn activation(&self, m: JawMuscle) -> f64 {
        self.activation[m.index()]
    }

    /// The muscles (empty when built with `muscles: false`).
    pub fn muscles(&self) -> &[LineMuscle] {
        &self.muscles
    }

    /// Rest condyle centre C₀ (m).
    pub fn condyle_rest(&self) -> Vec3 {
        self.condyle_rest
    }
    /// Condyle centre C(s) (m): on the path by construction.
    pub fn condyle(&self, q: &[f64]) -> Vec3 {
        let p = &self.params.path;
        self.condyle_rest + Vec3::new(0.0, p.y(q[DOF_S]), q[DOF_S])
    }
    /// Centre of mass at q (m).
    pub fn com(&self, q: &[f64]) -> Vec3 {
        self.kin(q, &self.com_rest).x
    }
    /// The fixed upper mid-incisor point U (m).
    pub fn upper_incisor_point(&self) -> Vec3 {
        self.upper_incisor
    }
    /// Rest position of the lower mid-incisor point L₀ (m); map it (or any lower-teeth point)
    /// with [`RigidBodyDofs::map_point`] or [`Mandible::pose`].
    pub fn lower_incisor_rest(&self) -> Vec3 {
        self.lower_incisor_rest
    }
    /// Lower mid-incisor point L(q) (m).
    pub fn lower_incisor_point(&self, q: &[f64]) -> Vec3 {
        self.kin(q, &self.lower_incisor_rest).x
    }
    /// Jaw opening (mm): |L(q) − L₀|, the change of the interincisal vector U − L from its rest
    /// (occlusion) value, i.e. how far the lower mid-incisor point has moved; zero in occlusion.
    /// For the openings of the study (lower incisor going down, condyle forward) it is the
    /// clinical vertical mouth opening (interincisal distance + overbite) within 0.1 mm at 10 mm
    /// and a few mm at 40 mm.
    ///
    /// Not the change of the distance |U − L(q)| − |U − L₀| (the measure before): with the lower
    /// incisor tip 3.4 mm above and 5 mm behind the upper one (overbite, overjet) the distance
    /// first shrinks as the jaw drops, so that measure read −1.0 mm at 2.4 mm of descent, 0 at
    /// 7 mm and "10 mm" only at 18.8 mm: experiment 3 lowered the jaw almost twice as far as
    /// its targets say.
    ///
    /// Signed and continuous ([`signed_opening_mm`]): above its occlusion height the incisor's
    /// rise counts against its horizontal travel, so that a clenched jaw does not read as open.
    pub fn opening_mm(&self, q: &[f64]) -> f64 {
        signed_opening_mm(self.lower_incisor_point(q) - self.lower_incisor_rest)
    }
    /// Upward penetration of the occlusal stop point past its occlusion height (m); positive
    /// means the teeth are pressed into each other.
    pub fn bite_penetration(&self, q: &[f64]) -> f64 {
        self.kin(q, &self.bite_point_rest).x.y - self.bite_point_rest.y
    }
    /// Depth (m) of the lower incisors' rounded edge inside the upper incisors' section (the
    /// incisal stop's penetration, `IncisalStop`); negative when clear of them, 0 at rest
    /// (the edge touches the lingual face in occlusion).
    pub fn incisal_penetration(&self, q: &[f64]) -> f64 {
        self.incisal_contact(q).0
    }
    /// The incisal stop's depth (m, as [`Mandible::incisal_penetration`]) and the face of the
    /// upper incisors it is measured from.
    pub fn incisal_contact(&self, q: &[f64]) -> (f64, IncisalFace) {
        let d = self
            .incisal
            .depth(&self.kin(q, &self.incisal.centre_rest).x);
        (d.depth, d.face)
    }
    /// The rigid motion at q as an isometry taking rest positions to world positions
    /// (x = R X + t with t = C(s) − R C₀), e.g. to move a lower-teeth contact mesh.
    pub fn pose(&self, q: &[f64]) -> Isometry3<f64> {
        let r = UnitQuaternion::from_axis_angle(&Vec3::x_axis(), q[DOF_THETA]);
        let t = self.condyle(q) - r * self.condyle_rest;
        Isometry3::from_parts(Translation3::from(t), r)
    }
    /// Length (m) of a muscle's line at q (`None` if the scene has no muscles).
    pub fn muscle_length(&self, q: &[f64], m: JawMuscle) -> Option<f64> {
        let mu = self.muscles.iter().find(|x| x.muscle == m)?;
        Some((self.kin(q, &mu.insertion_rest).x - mu.origin).norm())
    }
    /// Total tension of a bilateral pair (N, both sides) at (q, q̇) and its current activation.
    pub fn muscle_tension(&self, q: &[f64], qdot: &[f64], m: JawMuscle) -> Option<f64> {
        let mu = self.muscles.iter().find(|x| x.muscle == m)?;
        let k = self.kin(q, &mu.insertion_rest);
        let w = k.x - mu.origin;
        let l = w.norm();
        let u = w / l;
        let ldot = u.dot(&k.j[0]) * qdot[0] + u.dot(&k.j[1]) * qdot[1];
        let (t, _, _) = mu.tension(&self.params.hill, l, ldot, self.activation(m));
        Some(2.0 * t)
    }

    fn kin(&self, q: &[f64], x_rest: &Vec3) -> PointKin {
        let p = &self.params.path;
        let s = q[DOF_S];
        let (sn, cs) = q[DOF_THETA].sin_cos();
        let d = x_rest - self.condyle_rest;
        let rd = rot(cs, sn, &d);
        let drd = drot(cs, sn, &d);
        let c = self.condyle_rest + Vec3::new(0.0, p.y(s), s);
        PointKin {
            x: c + rd,
            j: [Vec3::new(0.0, p.dy(s), 1.0), drd],
            h: [
                [Vec3::new(0.0, p.d2y(s), 0.0), Vec3::zeros()],
                [Vec3::zeros(), Vec3::new(0.0, -rd.y, -rd.z)],
            ],
            t_sss: Vec3::new(0.0, p.d3y(), 0.0),
            t_ttt: -drd,
        }
    }
}

impl RigidBodyDofs for Mandible {
    fn n_dofs(&self) -> usize {
        2
    }

    fn rest_coordinates(&self) -> Vec<f64> {
        vec![0.0, 0.0]
    }

    fn map_point(&self, q: &[f64], x_rest: &Vec3, jac: &mut [Vec3], hess: &mut [Vec3]) -> Vec3 {
        let k = self.kin(q, x_rest);
        jac[..2].copy_from_slice(&k.j);
        for a in 0..2 {
            for b in 0..2 {
                hess[a * 2 + b] = k.h[a][b];
            }
        }
        k.x
    }

    fn mass_matrix(&self, q: &[f64], out: &mut [f64]) {
        let k = self.kin(q, &self.com_rest);
        let m = self.params.mass_kg;
        for a in 0..2 {
            for b in 0..2 {
                out[a * 2 + b] = m * k.j[a].dot(&k.j[b]);
            }
        }
        out[3] += self.params.inertia_kgm2;
    }

    fn applied_forces(
        &self,
        q: &[f64],
        qdot: &[f64],
        _t: f64,
        force: &mut [f64],
        dq: &mut [f64],
        dqdot: &mut [f64],
    ) {
        let pr = &self.params;
        let mut f = [0.0; 2];
        let mut kq = [[0.0; 2]; 2];
        let mut kv = [[0.0; 2]; 2];
        let m = pr.mass_kg;
        let v = [qdot[0], qdot[1]];

        // Centre of mass: gravity, quadratic-velocity inertia force, frame damping.
        let c = self.kin(q, &self.com_rest);
        let g = Vec3::new(0.0, -pr.gravity_m_s2, 0.0);
        let vc = c.j[0] * v[0] + c.j[1] * v[1];
        // hq = Σ_bc H_bc q̇_b q̇_c, and its q-derivative Σ_bc ∂H_bc/∂q_e q̇_b q̇_c.
        let hq = c.h[0][0] * v[0] * v[0] + c.h[1][1] * v[1] * v[1];
        let dhq = [c.t_sss * v[0] * v[0], c.t_ttt * v[1] * v[1]];
        // ∂hq/∂q̇_e = 2 Σ_b H_eb q̇_b.
        let hv = [c.h[0][0] * (2.0 * v[0]), c.h[1][1] * (2.0 * v[1])];
        let dt = m * pr.frame_damping_per_s;
        let dr = pr.inertia_kgm2 * pr.rotary_damping_per_s;
        for a in 0..2 {
            f[a] += m * g.dot(&c.j[a]) - m * c.j[a].dot(&hq) - dt * c.j[a].dot(&vc);
            for e in 0..2 {
                // ∂vc/∂q_e = Σ_b H_be q̇_b.
                let dvc = c.h[0][e] * v[0] + c.h[1][e] * v[1];
                kq[a][e] += m * g.dot(&c.h[a][e])
                    - m * (c.h[a][e].dot(&hq) + c.j[a].dot(&dhq[e]))
                    - dt * (c.h[a][e].dot(&vc) + c.j[a].dot(&dvc));
                kv[a][e] += -m * c.j[a].dot(&hv[e]) - dt * c.j[a].dot(&c.j[e]);
            }
        }
        f[1] -= dr * v[1];
        kv[1][1] -= dr;

        // Occlusal stops: V = k ∫ r(δ). The bite stop's δ = y_B(q) − y_B0 (m = +y, κ = 0); the
        // incisal stop's δ is the lower incisal edge's overlap with the upper incisors' section
        // (m its gradient, κ the distance's curvature round a corner, 0 on a face).
        if pr.bite_stop {
            let b = self.kin(q, &self.bite_point_rest);
            let d = b.x.y - self.bite_point_rest.y;
            occlusal_penalty(pr, &b, d, Vec3::y(), 0.0, &mut f, &mut kq);
        }
        if pr.incisal_stop {
            let c = self.kin(q, &self.incisal.centre_rest);
            let d = self.incisal.depth(&c.x);
            occlusal_penalty(pr, &c, d.depth, d.normal, d.curvature, &mut f, &mut kq);
        }

        // Joint limits on s (fossa behind, crest in front) and the optional rotation stop.
        if pr.path_limits {
            let k = pr.path_limit_stiffness_n_per_m;
            let (r0, d0) = smooth_ramp(-q[DOF_S], pr.path_limit_onset_m);
            let (r1, d1) = smooth_ramp(q[DOF_S] - pr.path.length, pr.path_limit_onset_m);
            f[0] += k * (r0 - r1);
            kq[0][0] -= k * (d0 + d1);
        }
        if let Some(tmax) = pr.max_rotation_rad {
            let k = pr.rotation_limit_stiffness;
            let (r, d) = smooth_ramp(q[DOF_THETA] - tmax, pr.rotation_limit_onset_rad);
            f[1] -= k * r;
            kq[1][1] -= k * d;
        }

        // Muscles: Q = −2T ∂l/∂q.
        for mu in &self.muscles {
            let p = self.kin(q, &mu.insertion_rest);
            let w = p.x - mu.origin;
            let l = w.norm();
            let u = w / l;
            let gl = [u.dot(&p.j[0]), u.dot(&p.j[1])];
            let mut dg = [[0.0; 2]; 2];
            for a in 0..2 {
                for b in 0..2 {
                    dg[a][b] = (p.j[a].dot(&p.j[b]) - gl[a] * gl[b]) / l + u.dot(&p.h[a][b]);
                }
            }
            let ldot = gl[0] * v[0] + gl[1] * v[1];
            let (t, tl, tv) = mu.tension(&pr.hill, l, ldot, self.activation(mu.muscle));
            for a in 0..2 {
                f[a] -= 2.0 * t * gl[a];
                for b in 0..2 {
                    let dldot = dg[0][b] * v[0] + dg[1][b] * v[1];
                    kq[a][b] -= 2.0 * ((tl * gl[b] + tv * dldot) * gl[a] + t * dg[a][b]);
                    kv[a][b] -= 2.0 * tv * gl[b] * gl[a];
                }
            }
        }

        force[..2].copy_from_slice(&f);
        for a in 0..2 {
            for b in 0..2 {
                dq[a * 2 + b] = kq[a][b];
                dqdot[a * 2 + b] = kv[a][b];
            }
        }
    }

    /// The molar stop's and the incisal stop's penetrations (those that act).
    fn stop_penetrations(&self, q: &[f64]) -> Vec<(&'static str, f64)> {
        let mut out = Vec::with_capacity(2);
        if self.params.bite_stop {
            out.push(("jaw-molar-stop", self.bite_penetration(q)));
        }
        if self.params.incisal_stop {
            out.push(("jaw-incisal-stop", self.incisal_penetration(q)));
        }
        out
    }

    fn set_inputs(&mut self, inputs: &[f64]) {
        if let Ok(a) = <&[f64; 9]>::try_from(inputs) {
            self.set_activations(a);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The depth against a brute-force distance: the section's boundary (the lingual face and
    /// the labial face 15 mm up, the edge between) sampled every 2.5 µm, on a grid of centres
    /// round the upper incisal edge, inside and outside the section, for the reference subject
    /// and a shallow, wide bite.
    #[test]
    fn incisal_depth_is_the_overlap_with_the_section() {
        for (ob, oj) in [(3.4, 5.0), (0.5, 8.0)] {
            let a = AnatomyParams {
                overbite_mm: ob,
                overjet_mm: oj,
                ..Default::default()
            };
            let s = IncisalStop::new(&a);
            let (p, f, t) = (s.lingual_corner, s.labial_corner, s.lingual_tangent());
            let step = 2.5e-6;
            let mut boundary = Vec::new();
            for k in 0..6000 {
                boundary.push(p + t * (k as f64 * step));
                boundary.push(f + Vec3::y() * (k as f64 * step));
            }
            let w = f.z - p.z;
            for k in 0..=(w / step) as usize {
                boundary.push(p + Vec3::z() * (k as f64 * step));
            }
            for i in 0..=28 {
                for j in 0..=36 {
                    let c = Vec3::new(
                        0.0,
                        p.y - 3e-3 + i as f64 * 0.25e-3,
                        -7e-3 + j as f64 * 0.25e-3,
                    );
                    let dist = boundary
                        .iter()
                        .map(|b| (b - c).norm())
                        .fold(f64::INFINITY, f64::min);
                    let n = s.lingual_normal;
                    let inside = n.dot(&(c - p)) >= 0.0 && c.y >= p.y && c.z <= 0.0;
                    let want = s.radius + if inside { dist } else { -dist };
                    let got = s.depth(&c).depth;
                    assert!(
                        (got - want).abs() < 2e-6,
                        "overbite {ob}, overjet {oj}, {c:?}: {got} against {want}"
                    );
                }
            }
        }
    }

    /// Over the corners of the admissible overbite (0–6 mm), overjet (1–9 mm) and edge height
    /// (−6–2 mm): the lingual face's normal points forward and up, its tangent point on the
    /// rest circle lies behind P and not below the edge, the rest circle touches it (δ = 0), a
    /// forward step of the lower incisors enters it, and the depth and its normal are
    /// continuous round the corners (sampled on circles about P and F).
    #[test]
    fn incisal_stop_geometry_holds_over_the_anatomy_ranges() {
        for ob in [0.0, 0.5, 1.0, 3.4, 6.0] {
            for oj in [1.0, 2.0, 5.0, 9.0] {
                for e in [-6.0, -2.4, 2.0] {
                    let a = AnatomyParams {
                        overbite_mm: ob,
                        overjet_mm: oj,
                        upper_incisor_edge_mm: e,
                        ..Default::default()
                    };
                    let s = IncisalStop::new(&a);
                    let n = s.lingual_normal;
                    let at = format!("overbite {ob}, overjet {oj}, edge {e}");
                    // n.z = 0 exactly when the overbite is 0 and the rest circle sits under
                    // the edge's height: a flat guidance.
                    assert!(
                        n.y >= 0.0 && n.z > -1e-12 && (n.norm() - 1.0).abs() < 1e-12,
                        "{at}: {n:?}"
                    );
                    let touch = s.centre_rest + n * s.radius;
                    assert!(
                        touch.z < s.lingual_corner.z,
                        "{at}: tangent point {touch:?}"
                    );
                    assert!(touch.y >= s.lingual_corner.y - 1e-15, "{at}: {touch:?}");
                    let rest = s.depth(&s.centre_rest);
                    assert!(
                        rest.depth.abs() < 1e-15 && rest.face == IncisalFace::Lingual,
                        "{at}"
                    );
                    let fwd = s.depth(&(s.centre_rest + Vec3::new(0.0, 0.0, 1e-5)));
                    if n.z > 1e-6 {
                        assert!(fwd.depth > 0.0 && fwd.normal.z > 0.0, "{at}: {fwd:?}");
                    }
                    for corner in [s.lingual_corner, s.labial_corner] {
                        let mut prev: Option<IncisalDepth> = None;
                        for k in 0..=720 {
                            let phi = k as f64 * std::f64::consts::TAU / 720.0;
                            let c = corner + Vec3::new(0.0, phi.sin(), phi.cos()) * 0.5e-3;
                            let d = s.depth(&c);
                            if let Some(p) = prev {
                                assert!(
                                    (d.depth - p.depth).abs() < 1e-5,
                                    "{at}: depth jumps at {c:?}"
                                );
                                if d.depth < s.radius && p.depth < s.radius {
                                    // Outside S the normal turns smoothly (≤ the 0.5° step
                                    // round a corner, a face's normal along a face).
                                    assert!(
                                        d.normal.dot(&p.normal) > 0.999,
                                        "{at}: normal jumps at {c:?}"
                                    );
                                }
                            }
                            prev = Some(d);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_opening_is_the_incisor_travel_signed_by_height() {
        // Down 10 mm and forward 1 mm: open by the travel.
        let down = signed_opening_mm(Vec3::new(0.0, -0.010, 0.001));
        assert!((down - 101f64.sqrt()).abs() < 1e-12);
        // Pressed 0.05 mm straight up (a clench): negative.
        let up = signed_opening_mm(Vec3::new(0.0, 0.000_05, 0.0));
        assert!((up + 0.05).abs() < 1e-12);
        // Continuous through the occlusion height with horizontal travel (0.07 mm back): just
        // below and just above read the same, the horizontal travel.
        let below = signed_opening_mm(Vec3::new(0.0, -1e-12, -0.000_07));
        let above = signed_opening_mm(Vec3::new(0.0, 1e-12, -0.000_07));
        assert!((below - 0.07).abs() < 1e-6 && (above - 0.07).abs() < 1e-6);
        // At rest exactly 0, not −0.
        assert_eq!(signed_opening_mm(Vec3::zeros()).to_bits(), 0.0f64.to_bits());
    }
}
