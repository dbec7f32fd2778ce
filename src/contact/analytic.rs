//! Contacts whose geometry is known in closed form, for the face scene:
//!
//! - [`TeethContact`]: deep lip and cheek points (nodes, and a lattice of points on the faces
//!   between them, [`super::LatticeRule`]) against the incisors and gums, a smooth surface
//!   of revolution about a vertical axis (the dental arch, set back by the overjet below the upper
//!   incisor edge). The gap is g(p) = ρ(p) − r(y), ρ the distance to the arch axis, r(y) the arch
//!   radius at height y. It is C¹ with a continuous, analytic Hessian almost everywhere, which
//!   keeps Newton quadratic where a triangulated sheet makes the closest feature jump between
//!   faces and edges at every iterate. The lower teeth may move with the mandible: their frame is
//!   read from two mandible-attached frame nodes, so the contact couples to the jaw through the
//!   engine's slave-node elimination.
//! - [`PairedNodeContact`]: the upper and lower lip margins, node against node. The mesh opens the
//!   lips from one slit, so every upper margin node has a lower partner at the same (u, depth);
//!   the gap is their vertical distance. Where the lips slide past each other beyond the rest
//!   lens (S2: 2.5 mm) the pairs shear, and [`super::InteriorContact`] keeps each lip's nodes out
//!   of the other lip; the triangulated [`super::TwoPassContact`] remains for general use.
//!
//! Both use the same law as [`super::NodeToSurfaceContact`]: stiffness k = ε·A per node, a
//! quadratic onset of width δ, and an augmented-Lagrangian multiplier updated when a step is
//! accepted, so a resting contact's penetration goes to zero.

use super::ContactParams;
use crate::fem::{ForceContributor, GradientSink};
use crate::{Mat3, Vec3};

/// Force magnitude f(s) and df/ds of the smoothed penalty law, s = λ/k − g: k times
/// `node_to_surface::contact_law`'s φ and φ′, written out here with its own order of operations
/// (the paper runs are bit-for-bit this arithmetic); `the_two_copies_of_the_law_agree` checks them.
pub(crate) fn law(k: f64, delta: f64, s: f64) -> (f64, f64) {
    let h = 0.5 * delta;
    if s <= -h {
        (0.0, 0.0)
    } else if s < h && delta > 0.0 {
        (k * (s + h) * (s + h) / (2.0 * delta), k * (s + h) / delta)
    } else {
        (k * s, k)
    }
}

/// Energy of the law: ∫ f ds from −δ/2.
pub(crate) fn law_energy(k: f64, delta: f64, s: f64) -> f64 {
    let h = 0.5 * delta;
    if s <= -h {
        0.0
    } else if s < h && delta > 0.0 {
        k * (s + h).powi(3) / (6.0 * delta)
    } else {
        k * delta * delta / 6.0 + 0.5 * k * (s * s - h * h)
    }
}

/// The incisor and gum surface: radius r(y) = R + d(y) about the vertical axis through
/// (0, ·, −R), with d(y) = −overjet·(1 − smoothstep(y; e − 3 mm, e)) below the upper incisal edge
/// e and, above it, minus the recession of the proclined labial face
/// ([`TeethProfile::upper_recession`]). Lengths in m.
///
/// With an [`IncisalTip`] the surface is instead one tooth row alone, the lower incisors: a plate
/// of radius R − overjet (labial face), 2·r thick, closed at its tip by a half-round incisal edge
/// of radius r (see [`TeethProfile::gap`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeethProfile {
    /// Arch radius R (m).
    pub arch_radius: f64,
    /// Overjet (m).
    pub overjet: f64,
    /// Height of the upper incisor edge e (m).
    pub edge: f64,
    /// Height of the transition below the edge (m).
    pub transition: f64,
    /// `Some`: the lower incisors alone, a plate ending in a rounded incisal edge.
    pub incisal_tip: Option<IncisalTip>,
    /// Backward slope of the labial face above the upper incisal edge (setback per unit
    /// height, dimensionless): the proclined upper incisors and the alveolar process above
    /// them recede as they rise. The setback −slope·ramp(y − e) starts with zero slope at the
    /// edge and reaches its full slope over `transition` (C¹). 0: a vertical face.
    pub upper_slope: f64,
}

/// The incisal edge of the lower incisors modelled as a plate (lengths in m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IncisalTip {
    /// Height of the incisal edge (top of the rounding) in the teeth's rest frame.
    pub height: f64,
    /// Radius r of the rounding, half the plate's thickness.
    pub radius: f64,
}

impl TeethProfile {
    /// Setback d(y) and its first two derivatives.
    pub fn setback(&self, y: f64) -> (f64, f64, f64) {
        let (r, dr, ddr) = self.upper_recession(y);
        let (d, dd, ddd) = self.overjet_setback(y);
        (d - r, dd - dr, ddd - ddr)
    }

    /// The recession of the proclined upper labial face above the incisal edge (see
    /// [`TeethProfile::upper_slope`]) and its first two derivatives: slope·x²/(2t) over the
    /// first `transition` t above the edge, slope·(x − t/2) beyond, x = y − edge.
    pub fn upper_recession(&self, y: f64) -> (f64, f64, f64) {
        let (s, t) = (self.upper_slope, self.transition);
        let x = y - self.edge;
        if s == 0.0 || x <= 0.0 {
            (0.0, 0.0, 0.0)
        } else if x < t {
            (s * x * x / (2.0 * t), s * x / t, s / t)
        } else {
            (s * (x - 0.5 * t), s, 0.0)
        }
    }

    /// The step from the upper to the lower incisors' radius below the upper edge.
    fn overjet_setback(&self, y: f64) -> (f64, f64, f64) {
        let a = self.edge - self.transition;
        let t = ((y - a) / self.transition).clamp(0.0, 1.0);
        if t <= 0.0 {
            return (-self.overjet, 0.0, 0.0);
        }
        if t >= 1.0 {
            return (0.0, 0.0, 0.0);
        }
        let s = t * t * (3.0 - 2.0 * t);
        let ds = 6.0 * t * (1.0 - t) / self.transition;
        let dds = (6.0 - 12.0 * t) / (self.transition * self.transition);
        (
            -self.overjet * (1.0 - s),
            self.overjet * ds,
            self.overjet * dds,
        )
    }

    /// The largest curvature (1/m) of the profile's vertical section: the overjet setback's
    /// ends, 6·overjet/transition², or the recession's onset above the edge, slope/transition;
    /// with an [`IncisalTip`] (a plate) its rounding, 1/radius.
    pub fn max_curvature(&self) -> f64 {
        if let Some(tip) = self.incisal_tip {
            return 1.0 / tip.radius;
        }
        let t = self.transition;
        (6.0 * self.overjet / (t * t)).max(self.upper_slope / t)
    }

    /// The lower incisors alone (the row that moves with the mandible): this profile's lower
    /// labial face, radius R − overjet, as a plate ending at height `tip` in an incisal edge
    /// rounded with `radius` (m). Carrying the full profile on the jaw frame instead would put a
    /// phantom copy of the upper incisors' face, `overjet` in front of the lower incisors, on the
    /// mandible; and cutting a surface off at the tip makes the gap jump for a node that comes
    /// back over it. The plate's gap is continuous everywhere.
    pub fn lower_incisors(&self, tip: f64, radius: f64) -> Self {
        Self {
            incisal_tip: Some(IncisalTip {
                height: tip,
                radius,
            }),
            ..*self
        }
    }

    /// Gap g, gradient and Hessian at a point given in the teeth's own (rest) frame.
    ///
    /// Profile: g = ρ − R − d(y). Plate (with an [`IncisalTip`] of height h and radius r): with
    /// ρ_c = R − overjet − r the plate's mid-surface and y_c = h − r the centre of the rounding,
    /// g is the distance in the (ρ, y) half-plane to the half-line {ρ = ρ_c, y ≤ y_c}, minus r:
    /// |ρ − ρ_c| − r below y_c (labial and lingual faces), |(ρ − ρ_c, y − y_c)| − r above.
    pub fn gap(&self, p: &Vec3) -> (f64, Vec3, Mat3) {
        let (x, zc) = (p.x, p.z + self.arch_radius);
        let rho = (x * x + zc * zc).sqrt().max(1e-12);
        let (drho, mut h) = Self::radial(x, zc, rho);
        if let Some(tip) = self.incisal_tip {
            return Self::plate_gap(
                rho - (self.arch_radius - self.overjet - tip.radius),
                p.y - (tip.height - tip.radius),
                tip.radius,
                drho,
                h,
            );
        }
        let (d, dd, ddd) = self.setback(p.y);
        let g = rho - self.arch_radius - d;
        let n = Vec3::new(drho.x, -dd, drho.z);
        h[(1, 1)] = -ddd;
        (g, n, h)
    }

    /// ∇ρ and ∇²ρ of the distance to the arch axis.
    fn radial(x: f64, zc: f64, rho: f64) -> (Vec3, Mat3) {
        let mut h = Mat3::zeros();
        h[(0, 0)] = (1.0 - x * x / (rho * rho)) / rho;
        h[(2, 2)] = (1.0 - zc * zc / (rho * rho)) / rho;
        h[(0, 2)] = -x * zc / (rho * rho * rho);
        h[(2, 0)] = h[(0, 2)];
        (Vec3::new(x / rho, 0.0, zc / rho), h)
    }

    /// The plate's gap from u = ρ − ρ_c, w = y − y_c, the rounding radius r and ∇ρ, ∇²ρ (see
    /// [`TeethProfile::gap`]).
    fn plate_gap(u: f64, w: f64, r: f64, drho: Vec3, hrho: Mat3) -> (f64, Vec3, Mat3) {
        if w <= 0.0 {
            let sg = if u >= 0.0 { 1.0 } else { -1.0 };
            return (u.abs() - r, drho * sg, hrho * sg);
        }
        let dist = (u * u + w * w).sqrt().max(1e-12);
        let ey = Vec3::new(0.0, 1.0, 0.0);
        let n = drho * (u / dist) + ey * (w / dist);
        let h = (drho * drho.transpose() + ey * ey.transpose() - n * n.transpose()) / dist
            + hrho * (u / dist);
        (dist - r, n, h)
    }
}

/// Which part of the teeth a node may touch: heights in m in the teeth's own frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeethRange {
    /// Lowest height.
    pub y_min: f64,
    /// Highest height.
    pub y_max: f64,
}

/// A slave point of a contact: a node, or a point of an exterior quad interpolated from its
/// corner nodes with bilinear weights (nodes of zero weight left out).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    nodes: [usize; 4],
    weights: [f64; 4],
    len: usize,
}

impl SurfacePoint {
    /// The node `n` itself.
    pub fn node(n: usize) -> Self {
        Self {
            nodes: [n; 4],
            weights: [1.0, 0.0, 0.0, 0.0],
            len: 1,
        }
    }

    /// The point at parameters (s, t) ∈ [0, 1]² of the quad `quad` (corners in cyclic order:
    /// weights (1 − s)(1 − t), s(1 − t), st, (1 − s)t).
    pub fn bilinear(quad: [usize; 4], s: f64, t: f64) -> Self {
        let w = [(1.0 - s) * (1.0 - t), s * (1.0 - t), s * t, (1.0 - s) * t];
        let mut p = Self {
            nodes: [quad[0]; 4],
            weights: [0.0; 4],
            len: 0,
        };
        for (&n, &wi) in quad.iter().zip(&w) {
            if wi != 0.0 {
                p.nodes[p.len] = n;
                p.weights[p.len] = wi;
                p.len += 1;
            }
        }
        p
    }

    /// The nodes of nonzero weight and their weights.
    pub fn terms(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.nodes[..self.len]
            .iter()
            .copied()
            .zip(self.weights[..self.len].iter().copied())
    }

    /// The point's position in the posture `x`.
    pub fn position(&self, x: &[Vec3]) -> Vec3 {
        self.terms().map(|(n, w)| x[n] * w).sum()
    }
}

/// Deep face points against the upper or lower teeth (see the module docs).
pub struct TeethContact {
    name: String,
    slaves: Vec<SurfacePoint>,
    k: Vec<f64>,
    lambda: Vec<f64>,
    /// Each slave's gap at rest where it starts inside the teeth (≤ 0), else 0: the zero of its
    /// gap ([`TeethContact::with_rest_offsets`]).
    rest_gap: Vec<f64>,
    profile: TeethProfile,
    range: TeethRange,
    /// Two mandible-attached nodes (a, b) and their rest positions, when the teeth move.
    frame: Option<([usize; 2], [Vec3; 2])>,
    delta: f64,
    augmented: bool,
}

/// The pose of the teeth moving with the frame nodes: current `a`, rest `a0`, the rotation's
/// transpose Rᵀ(θ), dRᵀ/dθ and ∂θ/∂a = −∂θ/∂b.
struct MovingPose {
    a: Vec3,
    a0: Vec3,
    rt: Mat3,
    drt: Mat3,
    dtheta: Vec3,
}

/// The pose of the teeth: `None` when they are fixed.
type Pose = Option<MovingPose>;

/// A point in the teeth frame with the derivatives of the map from world to frame.
struct FramePoint {
    local: Vec3,
    /// ∂local/∂p (rotation transpose), and ∂local/∂a, ∂local/∂b (3×3 each).
    dp: Mat3,
    da: Mat3,
    db: Mat3,
}

impl TeethContact {
    /// Builds the contact with slave nodes. `areas[i]` is the tributary area (m²) of
    /// `slaves[i]`; `frame` the two mandible-attached nodes and their rest positions when the
    /// teeth move with the jaw.
    pub fn new(
        name: impl Into<String>,
        slaves: Vec<usize>,
        areas: &[f64],
        profile: TeethProfile,
        range: TeethRange,
        frame: Option<([usize; 2], [Vec3; 2])>,
        params: ContactParams,
    ) -> Self {
        let points = slaves.into_iter().map(SurfacePoint::node).collect();
        Self::on_points(name, points, areas, profile, range, frame, params)
    }

    /// Builds the contact with slave points (nodes or points of quads); `areas[i]` is the
    /// tributary area (m²) of `points[i]`.
    pub fn on_points(
        name: impl Into<String>,
        slaves: Vec<SurfacePoint>,
        areas: &[f64],
        profile: TeethProfile,
        range: TeethRange,
        frame: Option<([usize; 2], [Vec3; 2])>,
        params: ContactParams,
    ) -> Self {
        assert_eq!(
            areas.len(),
            slaves.len(),
            "one tributary area per slave point"
        );
        let k = areas.iter().map(|a| params.penalty * a.max(1e-8)).collect();
        let n = slaves.len();
        Self {
            name: name.into(),
            slaves,
            k,
            lambda: vec![0.0; n],
            rest_gap: vec![0.0; n],
            profile,
            range,
            frame,
            delta: params.onset_width,
            augmented: params.augmented_lagrangian,
        }
    }

    /// The slave points, in the order of [`ForceContributor::penetrations`].
    pub fn slave_points(&self) -> &[SurfacePoint] {
        &self.slaves
    }

    /// Measures each slave's gap from its depth in the teeth at `rest` where it starts inside
    /// them, so that the rest posture is free of contact forces. The mesh's nodes lie on (or
    /// just off) the teeth at rest, but the faces between them chord into the curved crest (up
    /// to 0.086 mm at level 1 since session 20, 0.123 mm before; the audit's rest depth), and a
    /// slave point inside the teeth at rest would push the lips off the posture the lip
    /// metrics measure from before any muscle acts. Measured
    /// (level 1, 0.5 s at rest, no activation): with the offsets no node moves more than
    /// 0.018 mm (0.017 with the nodes alone as slaves); without them (on the anisotropic
    /// lattice that was not kept) 0.11 mm and Pl 0.029 mm (0.015), and on the adopted lattice
    /// the initial push fails five of the seven step-input and large-step scenarios of
    /// `tests/step_acceptance.rs`. The offset travels with its point as the lips slide, so a
    /// point may rest that deep elsewhere; the audit's depth beyond rest bounds what that
    /// allows (0.079 mm, U4L2; 0.090 mm, U3L3, in session 19).
    pub fn with_rest_offsets(mut self, rest: &[Vec3]) -> Self {
        let pose = self.pose_in(rest);
        for i in 0..self.slaves.len() {
            self.rest_gap[i] = 0.0;
            if let Some((_, _, g)) = self.eval(&pose, rest, i) {
                self.rest_gap[i] = g.min(0.0);
            }
        }
        self
    }

    /// The teeth's pose from the frame nodes at `a`, `b`: the rotation about the lateral axis
    /// taking the rest frame direction to the current one, shared by every point.
    fn pose(&self, a: Vec3, b: Vec3) -> Pose {
        let (_, [a0, b0]) = self.frame?;
        let ang = |u: Vec3| u.y.atan2(u.z);
        let d = a - b;
        let theta = ang(d) - ang(a0 - b0);
        let (c, s) = (theta.cos(), theta.sin());
        // R(θ) rotates (y, z) by θ: y' = c y + s z, z' = −s y + c z (in the angle convention of
        // `ang`, which measures from +z towards +y). local = a0 + Rᵀ (p − a).
        let rt = Mat3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c);
        let drt = Mat3::new(0.0, 0.0, 0.0, 0.0, -s, -c, 0.0, c, -s);
        // ∂θ/∂a = ∂ang(d)/∂d = (0, z, −y)/(y² + z²).
        let q = d.y * d.y + d.z * d.z;
        let dtheta = Vec3::new(0.0, d.z / q, -d.y / q);
        Some(MovingPose {
            a,
            a0,
            rt,
            drt,
            dtheta,
        })
    }

    /// The point `p` in the teeth frame of `pose`, with the map's derivatives.
    fn in_pose(pose: &Pose, p: &Vec3) -> FramePoint {
        let Some(MovingPose {
            a,
            a0,
            rt,
            drt,
            dtheta,
        }) = *pose
        else {
            return FramePoint {
                local: *p,
                dp: Mat3::identity(),
                da: Mat3::zeros(),
                db: Mat3::zeros(),
            };
        };
        let r = p - a;
        let local = a0 + rt * r;
        let col = drt * r;
        let da = -rt + col * dtheta.transpose();
        let db = -(col * dtheta.transpose());
        FramePoint {
            local,
            dp: rt,
            da,
            db,
        }
    }

    /// The point `p` in the teeth frame with the frame nodes at `a`, `b`.
    #[cfg(test)]
    fn to_frame(&self, p: &Vec3, a: Vec3, b: Vec3) -> FramePoint {
        Self::in_pose(&self.pose(a, b), p)
    }

    /// The pose in the posture `x`.
    fn pose_in(&self, x: &[Vec3]) -> Pose {
        let [a, b] = self.frame_positions(x);
        self.pose(a, b)
    }

    /// s = λ/k − g and ∂g/∂(p, a, b) for slave i; `None` when out of range.
    fn eval(&self, pose: &Pose, x: &[Vec3], i: usize) -> Option<(f64, [Vec3; 3], f64)> {
        self.eval_in(pose, &self.slaves[i].position(x), i)
    }

    /// Penetration (m) of an arbitrary point `p` into these teeth in the posture `x` (for the
    /// frame nodes), as [`ForceContributor::max_penetration`] measures a slave's: the first-order
    /// normal distance −g/|∇g| when g < 0, else 0, and 0 outside the contact's height range.
    /// For [`super::PenetrationAudit`], which probes the lips' deep faces between the nodes.
    pub fn point_penetration(&self, x: &[Vec3], p: &Vec3) -> f64 {
        self.depth_in(&self.pose_in(x), p, 0.0)
    }

    /// [`TeethContact::point_penetration`] of many points in one posture.
    pub fn points_penetration(&self, x: &[Vec3], points: &[Vec3]) -> Vec<f64> {
        let pose = self.pose_in(x);
        points
            .iter()
            .map(|p| self.depth_in(&pose, p, 0.0))
            .collect()
    }

    /// The penetration of the point `p` in the pose `pose` beyond the gap `zero` (see
    /// [`TeethContact::point_penetration`]).
    fn depth_in(&self, pose: &Pose, p: &Vec3, zero: f64) -> f64 {
        let fp = Self::in_pose(pose, p);
        if fp.local.y < self.range.y_min || fp.local.y > self.range.y_max {
            return 0.0;
        }
        let (g, n, _) = self.profile.gap(&fp.local);
        // Off its zero set g is the radial distance; divided by |∇g| it is the first-order
        // normal distance, which is what penetration means.
        (-(g - zero) / (fp.dp.transpose() * n).norm().max(1e-12)).max(0.0)
    }

    fn frame_positions(&self, x: &[Vec3]) -> [Vec3; 2] {
        match self.frame {
            Some(([a, b], _)) => [x[a], x[b]],
            None => [Vec3::zeros(); 2],
        }
    }

    /// Like `eval` with the frame nodes at `pab[1..]` and the slave point at `pab[0]`.
    #[cfg(test)]
    fn eval_at(&self, pab: &[Vec3; 3], i: usize) -> Option<(f64, [Vec3; 3], f64)> {
        self.eval_in(&self.pose(pab[1], pab[2]), &pab[0], i)
    }

    /// Like `eval` with the slave point at `p` in the pose `pose`.
    fn eval_in(&self, pose: &Pose, p: &Vec3, i: usize) -> Option<(f64, [Vec3; 3], f64)> {
        let fp = Self::in_pose(pose, p);
        if fp.local.y < self.range.y_min || fp.local.y > self.range.y_max {
            return None;
        }
        let (g, n, _) = self.profile.gap(&fp.local);
        let g = g - self.rest_gap[i];
        let s = self.lambda[i] / self.k[i] - g;
        Some((
            s,
            [
                fp.dp.transpose() * n,
                fp.da.transpose() * n,
                fp.db.transpose() * n,
            ],
            g,
        ))
    }
}

impl ForceContributor for TeethContact {
    fn coupling_pairs(&self, out: &mut Vec<(usize, usize)>) {
        if let Some(([a, b], _)) = self.frame {
            for p in &self.slaves {
                for (n, _) in p.terms() {
                    out.push((n, a));
                    out.push((n, b));
                }
            }
            out.push((a, b));
        }
        for p in &self.slaves {
            for (i, (m, _)) in p.terms().enumerate() {
                for (n, _) in p.terms().skip(i + 1) {
                    out.push((m, n));
                }
            }
        }
    }

    fn add_contributions(&mut self, x: &[Vec3], sink: &mut dyn GradientSink) -> f64 {
        let mut energy = 0.0;
        let pose = self.pose_in(x);
        // The moving frame's Hessian: central differences of the analytic gradient over
        // (p, a, b); the poses with a or b moved are the same for every point.
        const EPS: f64 = 1e-7;
        let moved: Vec<[Pose; 2]> = match self.frame {
            Some(_) => {
                let [a, b] = self.frame_positions(x);
                (3..9)
                    .map(|m| {
                        let (which, c) = (m / 3, m % 3);
                        let shifted = |sign: f64| {
                            let mut ab = [a, b];
                            ab[which - 1][c] += sign * EPS;
                            self.pose(ab[0], ab[1])
                        };
                        [shifted(1.0), shifted(-1.0)]
                    })
                    .collect()
            }
            None => Vec::new(),
        };
        for i in 0..self.slaves.len() {
            let point = self.slaves[i];
            let p = point.position(x);
            let Some((s, grad, _)) = self.eval_in(&pose, &p, i) else {
                continue;
            };
            let (f, df) = law(self.k[i], self.delta, s);
            if f == 0.0 && df == 0.0 {
                continue;
            }
            energy += law_energy(self.k[i], self.delta, s);
            // The point's nodes carry p's derivatives times their weights; the frame nodes
            // their own: (node, weight, which of p, a, b). At most four nodes and two frame
            // nodes, on the stack.
            let mut all = [(0, 0.0, 0); 6];
            let mut len = 0;
            for (n, w) in point.terms() {
                all[len] = (n, w, 0);
                len += 1;
            }
            if let Some(([a, b], _)) = self.frame {
                all[len] = (a, 1.0, 1);
                all[len + 1] = (b, 1.0, 2);
                len += 2;
            }
            let terms = &all[..len];
            for &(n, w, which) in terms {
                sink.add_gradient(n, -f * w * grad[which]);
            }
            // Hessian over (p, a, b): f' ∇g∇gᵀ − f ∇²g. The curvature part w.r.t. the slave is
            // analytic; with a moving frame the cross terms come from central differences of
            // the gradient.
            let mut blocks = [[Mat3::zeros(); 3]; 3];
            if self.frame.is_none() {
                let (_, _, hg) = self.profile.gap(&p);
                blocks[0][0] = grad[0] * grad[0].transpose() * df - hg * f;
            } else {
                for m in 0..9 {
                    let (which, c) = (m / 3, m % 3);
                    let (gp, gm) = if which == 0 {
                        let (mut plus, mut minus) = (p, p);
                        plus[c] += EPS;
                        minus[c] -= EPS;
                        (
                            self.energy_gradient(&pose, &plus, i),
                            self.energy_gradient(&pose, &minus, i),
                        )
                    } else {
                        let [plus, minus] = &moved[m - 3];
                        (
                            self.energy_gradient(plus, &p, i),
                            self.energy_gradient(minus, &p, i),
                        )
                    };
                    for (row, block) in blocks.iter_mut().enumerate() {
                        block[which].set_column(c, &((gp[row] - gm[row]) / (2.0 * EPS)));
                    }
                }
            }
            for &(na, wa, ra) in terms {
                for &(nb, wb, rb) in terms {
                    sink.add_hessian(na, nb, &(blocks[ra][rb] * (wa * wb)));
                }
            }
        }
        energy
    }

    fn accept_step(&mut self, x: &[Vec3]) {
        if !self.augmented {
            return;
        }
        let pose = self.pose_in(x);
        for i in 0..self.slaves.len() {
            self.lambda[i] = match self.eval(&pose, x, i) {
                Some((s, _, _)) => law(self.k[i], self.delta, s).0,
                None => 0.0,
            };
        }
    }

    fn state(&self) -> Vec<f64> {
        self.lambda.clone()
    }

    fn set_state(&mut self, state: &[f64]) {
        if state.len() == self.lambda.len() {
            self.lambda.copy_from_slice(state);
        }
    }

    fn max_penetration(&self, x: &[Vec3]) -> f64 {
        self.penetrations(x).into_iter().fold(0.0, f64::max)
    }

    fn penetrations(&self, x: &[Vec3]) -> Vec<f64> {
        let pose = self.pose_in(x);
        self.slaves
            .iter()
            .zip(&self.rest_gap)
            .map(|(p, &zero)| self.depth_in(&pose, &p.position(x), zero))
            .collect()
    }

    fn name(&self) -> &str {
        &self.name
    }
}

impl TeethContact {
    /// The energy gradient of slave i w.r.t. (p, a, b) (for the moving frame's
    /// finite-difference Hessian).
    fn energy_gradient(&self, pose: &Pose, p: &Vec3, i: usize) -> [Vec3; 3] {
        match self.eval_in(pose, p, i) {
            Some((s, grad, _)) => {
                let f = law(self.k[i], self.delta, s).0;
                [-f * grad[0], -f * grad[1], -f * grad[2]]
            }
            None => [Vec3::zeros(); 3],
        }
    }
}

/// Upper against lower lip margin, node against its partner node (see the module docs).
pub struct PairedNodeContact {
    name: String,
    pairs: Vec<(usize, usize)>,
    k: Vec<f64>,
    lambda: Vec<f64>,
    delta: f64,
    augmented: bool,
}

impl PairedNodeContact {
    /// `pairs[i]` = (upper node, lower node); `areas[i]` the pair's contact area (m²).
    pub fn new(
        name: impl Into<String>,
        pairs: Vec<(usize, usize)>,
        areas: &[f64],
        params: ContactParams,
    ) -> Self {
        assert_eq!(areas.len(), pairs.len(), "one tributary area per node pair");
        let k = areas.iter().map(|a| params.penalty * a.max(1e-8)).collect();
        let n = pairs.len();
        Self {
            name: name.into(),
            pairs,
            k,
            lambda: vec![0.0; n],
            delta: params.onset_width,
            augmented: params.augmented_lagrangian,
        }
    }

    fn s(&self, x: &[Vec3], i: usize) -> f64 {
        let (u, l) = self.pairs[i];
        self.lambda[i] / self.k[i] - (x[u].y - x[l].y)
    }
}

impl ForceContributor for PairedNodeContact {
    fn coupling_pairs(&self, out: &mut Vec<(usize, usize)>) {
        out.extend(self.pairs.iter().copied());
    }

    fn add_contributions(&mut self, x: &[Vec3], sink: &mut dyn GradientSink) -> f64 {
        let mut e = 0.0;
        let ey = Vec3::new(0.0, 1.0, 0.0);
        let mut h = Mat3::zeros();
        for i in 0..self.pairs.len() {
            let s = self.s(x, i);
            let (f, df) = law(self.k[i], self.delta, s);
            if f == 0.0 && df == 0.0 {
                continue;
            }
            e += law_energy(self.k[i], self.delta, s);
            let (u, l) = self.pairs[i];
            // g = y_u − y_l: ∂E/∂y_u = −f, ∂E/∂y_l = +f.
            sink.add_gradient(u, -f * ey);
            sink.add_gradient(l, f * ey);
            h[(1, 1)] = df;
            sink.add_hessian(u, u, &h);
            sink.add_hessian(l, l, &h);
            h[(1, 1)] = -df;
            sink.add_hessian(u, l, &h);
            sink.add_hessian(l, u, &h);
        }
        e
    }

    fn accept_step(&mut self, x: &[Vec3]) {
        if self.augmented {
            for i in 0..self.pairs.len() {
                self.lambda[i] = law(self.k[i], self.delta, self.s(x, i)).0;
            }
        }
    }

    fn state(&self) -> Vec<f64> {
        self.lambda.clone()
    }

    fn set_state(&mut self, state: &[f64]) {
        if state.len() == self.lambda.len() {
            self.lambda.copy_from_slice(state);
        }
    }

    fn max_penetration(&self, x: &[Vec3]) -> f64 {
        self.penetrations(x).into_iter().fold(0.0, f64::max)
    }

    fn penetrations(&self, x: &[Vec3]) -> Vec<f64> {
        self.pairs
            .iter()
            .map(|&(u, l)| (x[l].y - x[u].y).max(0.0))
            .collect()
    }

    fn name(&self) -> &str {
        &self.name
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rot_x(theta: f64, v: Vec3) -> Vec3 {
        // Rotation about +x by theta (right-handed): y' = c y − s z, z' = s y + c z.
        let (c, s) = (theta.cos(), theta.sin());
        Vec3::new(v.x, c * v.y - s * v.z, s * v.y + c * v.z)
    }

    /// A lower-teeth contact with one slave (node 0) and frame nodes 1, 2 at rest `a0`, `b0`.
    fn moving_teeth() -> (TeethContact, Vec3, Vec3) {
        let profile = TeethProfile {
            arch_radius: 0.045,
            overjet: 0.005,
            edge: -0.0015,
            transition: 0.003,
            incisal_tip: None,
            upper_slope: 0.0,
        };
        let a0 = Vec3::new(0.0, 0.0019, -0.005);
        let b0 = a0 + Vec3::new(0.0, 0.0, -0.04);
        let all = TeethRange {
            y_min: f64::NEG_INFINITY,
            y_max: f64::INFINITY,
        };
        let c = TeethContact::new(
            "t",
            vec![0],
            &[1e-5],
            profile,
            all,
            Some(([1, 2], [a0, b0])),
            ContactParams::default(),
        );
        (c, a0, b0)
    }

    #[test]
    fn the_receding_upper_face_has_exact_derivatives() {
        let p = TeethProfile {
            arch_radius: 0.045,
            overjet: 0.005,
            edge: -0.0015,
            transition: 0.003,
            incisal_tip: None,
            upper_slope: 0.12,
        };
        // Continuity of the recession and its slope at both ends of the onset ramp.
        for y in [p.edge, p.edge + p.transition] {
            let (a, b) = (p.setback(y - 1e-12), p.setback(y + 1e-12));
            assert!((a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-6);
        }
        let h = 1e-7;
        for y in [-0.006, -0.003, -0.0005, 0.0005, 0.004, 0.015] {
            let x = Vec3::new(0.004, y, 0.0012);
            let (_, n, hess) = p.gap(&x);
            for i in 0..3 {
                let mut e = Vec3::zeros();
                e[i] = h;
                let (gp, np, _) = p.gap(&(x + e));
                let (gm, nm, _) = p.gap(&(x - e));
                assert!(
                    ((gp - gm) / (2.0 * h) - n[i]).abs() < 1e-6,
                    "y {y}: dg/dx{i}"
                );
                let col = (np - nm) / (2.0 * h);
                for j in 0..3 {
                    assert!((col[j] - hess[(j, i)]).abs() < 1e-3, "y {y}: H[{j}{i}]");
                }
            }
        }
    }

    #[test]
    fn moving_frame_maps_body_points_back_to_rest() {
        let (c, a0, b0) = moving_teeth();
        let pivot = Vec3::new(0.0, 0.04, -0.09);
        let shift = Vec3::new(0.0, -0.003, 0.004);
        let pose = |p: Vec3, th: f64| pivot + rot_x(th, p - pivot) + shift;
        let p0 = Vec3::new(0.01, -0.01, 0.002);
        for th in [-0.3, 0.1, 0.4] {
            let fp = c.to_frame(&pose(p0, th), pose(a0, th), pose(b0, th));
            assert!(
                (fp.local - p0).norm() < 1e-12,
                "θ {th}: {:?} vs {:?}",
                fp.local,
                p0
            );
        }
    }

    #[test]
    fn moving_frame_gradient_matches_finite_differences() {
        let (c, a0, b0) = moving_teeth();
        let base = [
            Vec3::new(0.004, -0.006, -0.0052),
            a0 + Vec3::new(0.0, -0.001, 0.0005),
            b0 + Vec3::new(0.0, 0.002, 0.0),
        ];
        let (_, grad, g) = c.eval_at(&base, 0).unwrap();
        let h = 1e-7;
        for w in 0..3 {
            for k in 0..3 {
                let mut p = base;
                let mut m = base;
                p[w][k] += h;
                m[w][k] -= h;
                let fd = (c.eval_at(&p, 0).unwrap().2 - c.eval_at(&m, 0).unwrap().2) / (2.0 * h);
                assert!(
                    (fd - grad[w][k]).abs() < 1e-6,
                    "node {w} comp {k}: fd {fd} vs {} (g {g})",
                    grad[w][k]
                );
            }
        }
    }

    #[test]
    fn plate_gap_derivatives_match_finite_differences_and_the_gap_is_continuous() {
        let (c, _, _) = moving_teeth();
        let plate = c.profile.lower_incisors(0.0019, 0.001);
        // Labial face, lingual face, over the rounded edge, and across the edge's centre height.
        let points = [
            Vec3::new(0.003, -0.004, -0.0052),
            Vec3::new(-0.002, -0.002, -0.0081),
            Vec3::new(0.001, 0.0014, -0.0062),
            Vec3::new(0.004, 0.0011, -0.0049),
        ];
        let h = 1e-7;
        for p in points {
            let (g, n, hg) = plate.gap(&p);
            for k in 0..3 {
                let mut a = p;
                let mut b = p;
                a[k] += h;
                b[k] -= h;
                let (ga, na, _) = plate.gap(&a);
                let (gb, nb, _) = plate.gap(&b);
                assert!(
                    ((ga - gb) / (2.0 * h) - n[k]).abs() < 1e-6,
                    "∂g/∂x{k} at {p:?}"
                );
                let col = (na - nb) / (2.0 * h);
                for r in 0..3 {
                    assert!(
                        (col[r] - hg[(r, k)]).abs() < 1e-4 * (1.0 + hg.amax()),
                        "H[{r},{k}] at {p:?}: fd {} vs {} (g {g})",
                        col[r],
                        hg[(r, k)]
                    );
                }
            }
        }
        // In front of the labial face the plate is the profile's lower face, and g is continuous
        // in y over the incisal edge (no range cut).
        let front = Vec3::new(0.0, -0.006, -0.004);
        assert!((plate.gap(&front).0 - c.profile.gap(&front).0).abs() < 1e-15);
        let mut prev = plate.gap(&Vec3::new(0.0, 0.003, -0.0055)).0;
        for k in 1..=100 {
            let g = plate
                .gap(&Vec3::new(0.0, 0.003 - k as f64 * 4e-5, -0.0055))
                .0;
            assert!((g - prev).abs() < 5e-5, "jump {prev} → {g}");
            prev = g;
        }
    }

    /// Records what a contributor writes.
    #[derive(Default)]
    struct Recorder {
        g: std::collections::HashMap<usize, Vec3>,
        h: std::collections::HashMap<(usize, usize), Mat3>,
    }

    impl GradientSink for Recorder {
        fn add_gradient(&mut self, n: usize, g: Vec3) {
            *self.g.entry(n).or_insert_with(Vec3::zeros) += g;
        }
        fn add_hessian(&mut self, i: usize, j: usize, h: &Mat3) {
            *self.h.entry((i, j)).or_insert_with(Mat3::zeros) += h;
        }
    }

    /// Energy against gradient and gradient against Hessian by central differences over every
    /// coordinate of `x`, and every off-diagonal block written declared by `coupling_pairs`.
    fn check_derivatives(c: &mut TeethContact, x: &[Vec3], label: &str) {
        let mut r = Recorder::default();
        assert!(
            c.add_contributions(x, &mut r) > 0.0,
            "{label}: not in contact"
        );
        let mut pairs = Vec::new();
        c.coupling_pairs(&mut pairs);
        for &(i, j) in r.h.keys().filter(|(i, j)| i != j) {
            assert!(
                pairs.contains(&(i, j)) || pairs.contains(&(j, i)),
                "{label}: block ({i}, {j}) not declared"
            );
        }
        let eps = 1e-8;
        let (mut g_err, mut g_max, mut h_err, mut h_max) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for n in 0..x.len() {
            for k in 0..3 {
                let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
                xp[n][k] += eps;
                xm[n][k] -= eps;
                let (mut rp, mut rm) = (Recorder::default(), Recorder::default());
                let de = (c.add_contributions(&xp, &mut rp) - c.add_contributions(&xm, &mut rm))
                    / (2.0 * eps);
                let g = r.g.get(&n).map_or(0.0, |v| v[k]);
                g_err = g_err.max((de - g).abs());
                g_max = g_max.max(g.abs());
                for m in 0..x.len() {
                    let at = |s: &Recorder| s.g.get(&m).copied().unwrap_or_else(Vec3::zeros);
                    let column = (at(&rp) - at(&rm)) / (2.0 * eps);
                    let block = r.h.get(&(m, n)).copied().unwrap_or_else(Mat3::zeros);
                    for row in 0..3 {
                        h_err = h_err.max((column[row] - block[(row, k)]).abs());
                        h_max = h_max.max(block[(row, k)].abs());
                    }
                }
            }
        }
        assert!(
            g_err < 1e-5 * g_max,
            "{label}: gradient {g_err:e} against {g_max:e}"
        );
        assert!(
            h_err < 1e-4 * h_max,
            "{label}: Hessian {h_err:e} against {h_max:e}"
        );
    }

    #[test]
    fn bilinear_slave_points_have_consistent_derivatives_on_fixed_and_moving_teeth() {
        let (node_contact, a0, b0) = moving_teeth();
        let all = TeethRange {
            y_min: f64::NEG_INFINITY,
            y_max: f64::INFINITY,
        };
        // A skewed, slightly warped quad pressed into the teeth.
        let quad = |depth: f64| {
            let c = Vec3::new(0.004, -0.006, -0.005 + depth);
            vec![
                c + Vec3::new(-0.002, -0.0015, 0.0001),
                c + Vec3::new(0.0025, -0.0018, -0.0002),
                c + Vec3::new(0.0021, 0.0022, 0.0003),
                c + Vec3::new(-0.0019, 0.0017, -0.0001),
            ]
        };
        let profile = node_contact.profile;
        for (s, t) in [(0.3, 0.6), (0.5, 0.0)] {
            let point = SurfacePoint::bilinear([0, 1, 2, 3], s, t);
            for depth in [-6e-4, -1e-5] {
                let contact = |profile, frame| {
                    let mut c = TeethContact::on_points(
                        "t",
                        vec![point],
                        &[1e-5],
                        profile,
                        all,
                        frame,
                        ContactParams::default(),
                    );
                    c.lambda[0] = 0.3;
                    c
                };
                let x = quad(depth);
                check_derivatives(&mut contact(profile, None), &x, "fixed");
                let mut xf = x.clone();
                xf.extend([
                    a0 + Vec3::new(0.0, -0.001, 0.0005),
                    b0 + Vec3::new(0.0, 0.002, 0.0),
                ]);
                let frame = Some(([4, 5], [a0, b0]));
                check_derivatives(&mut contact(profile, frame), &xf, "moving");
                let plate = profile.lower_incisors(0.0019, 0.001);
                check_derivatives(&mut contact(plate, frame), &xf, "moving plate");
            }
        }
    }
}
