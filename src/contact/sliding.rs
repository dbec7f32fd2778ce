//! Lip margin against lip margin with a projection that follows the sliding.
//!
//! [`super::PairedNodeContact`] pairs each upper margin node with the lower node it was cut
//! from, for good. Where the lips touch beyond the rest lens, the single OO rings slide them past
//! each other by millimetres, the pairs shear, and a node sinks into the other lip between its
//! partner's neighbours (up to 0.40 mm in experiment 1, found by
//! [`super::PenetrationAudit`]). [`SlidingMarginContact`] instead holds each slave node against
//! the point of the other margin's surface vertically above or below it:
//!
//! - The master is a set of quads, each read as four triangles about its centre (the mean of its
//!   nodes): a mirror-symmetric mesh then gives a mirror-symmetric surface, which one fixed
//!   diagonal per quad does not (with it the full model's left and right lips differed by
//!   0.17 mm where the half model has one side).
//! - The gap is g = n·(x_s − Σ wⱼ x_j) with the master quad, the weights wⱼ of its four nodes at
//!   the projected point and the direction n frozen for the step: g is linear in the positions,
//!   so its gradient is constant and the penalty's Hessian is df·∇g ∇gᵀ, exact.
//! - The projection is vertical: the triangle whose footprint in the transverse (x, z) plane
//!   holds the slave's, n = ±e_y towards the slave. A slave outside every footprint (in front of
//!   or behind the other margin) has no contact. The margins lie nearly in the plane of
//!   the lip opening; a 3-D closest point with the surface's own normal, tried first, let
//!   U4L2's gaps reach 0.79 mm where the margins fold at the ends of the rest lens.
//! - When a step is accepted, the augmented-Lagrangian multiplier is updated first, then the
//!   projection is recomputed at the accepted positions. The projection is part of the
//!   contributor's state, so a rollback or a restored FMU state continues bit for bit. The
//!   penetrations that the step's acceptance checks read use a fresh projection.
//! - Only surface points within [`super::ContactParams::search_distance`] above or below the slave
//!   are taken; a slave with none has no contact until one comes within reach.
//! - Candidates are the master quads whose four nodes lie within
//!   [`super::ContactParams::pair_radius`] of the slave at rest and that do not contain the slave
//!   itself (the margins share their nodes at the mouth corners); they fix the sparsity pattern.
//! - Two instances, upper nodes on the lower margin and lower nodes on the upper margin, close
//!   both ways (a one-pass contact lets the master's nodes poke through between the slaves).
//!
//! The law is [`super::analytic`]'s: stiffness k = ε·A per slave, a quadratic onset of width δ.
//!
//! **The face does not use it (session 16).** Put in the scene in place of the pairs (a probe in
//! `src/simulation.rs`'s `build`, not kept) with [`Footprint::Nearest`], it keeps the lips within
//! 0.085 mm of each other in experiments 1–3 where the pairs let them overlap by 0.40 mm, with
//! the same findings. But the margins end: a node that runs past the other lip's margin (a lower
//! lip protruding past the upper) leaves every footprint. Clamped to the margin's edge
//! ([`Footprint::Nearest`]) it props a closed-loop closure 0.57 mm open; dropped
//! ([`Footprint::Containing`]) it re-enters a footprint already 0.12–0.16 mm deep, which the
//! step's increase bound refuses (S1, U3L3). It needs the lips' skin near the opening as a
//! contact surface too (`docs/paper-agreement.md`, session 16). The face keeps the pairs and adds
//! [`super::InteriorContact`] since session 17, which has that surface.

use super::ContactParams;
use super::analytic::{law, law_energy};
use super::geometry::{add_quad_point, closest_point_on_triangle, quad_point_pairs};
use crate::Vec3;
use crate::fem::{ForceContributor, GradientSink};

/// Slave nodes of one margin against the quads of the other (see the module docs).
pub struct SlidingMarginContact {
    name: String,
    slaves: Vec<usize>,
    k: Vec<f64>,
    lambda: Vec<f64>,
    /// Master quads, each read as four triangles about its centre (the mean of its nodes), so
    /// that a mirrored mesh gives a mirrored surface (a fixed diagonal would not).
    quads: Vec<[usize; 4]>,
    /// Candidate master quads of each slave.
    candidates: Vec<Vec<usize>>,
    /// The frozen projection of each slave: master quad, weights of its four nodes, unit normal.
    projection: Vec<Projection>,
    /// Largest |gap| at which a surface point is taken (m): [`ContactParams::search_distance`].
    search: f64,
    footprint: Footprint,
    delta: f64,
    augmented: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Projection {
    quad: usize,
    w: [f64; 4],
    n: Vec3,
}

/// How far outside a triangle's footprint a slave may lie and still project onto it (m): round-off
/// on a shared edge.
const FOOTPRINT_TOLERANCE: f64 = 1e-9;

/// A slave out of reach of every candidate.
const NO_PROJECTION: Projection = Projection {
    quad: usize::MAX,
    w: [0.0; 4],
    n: Vec3::new(0.0, 0.0, 0.0),
};

/// What a slave outside every footprint of its candidates projects onto.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Footprint {
    /// The nearest footprint, its weights clamped to it: the margin's edge props the slave (the
    /// variant measured in the face: a closure stays 0.57 mm open).
    Nearest,
    /// Nothing: only a footprint that holds the slave's (the face's S1 and U3L3 are refused when
    /// a node re-enters one too deep).
    Containing,
}

/// Values per slave in [`ForceContributor::state`]: λ, the quad, four weights, the normal.
const STATE_PER_SLAVE: usize = 9;

impl SlidingMarginContact {
    /// `slaves[i]` with tributary area `areas[i]` (m²) against the master `quads` (outward
    /// normals by counter-clockwise winding, facing the slaves), projected at the positions
    /// `rest`, with `footprint` deciding a slave outside every footprint. A slave with no
    /// candidate quad never touches.
    pub fn new(
        name: impl Into<String>,
        slaves: Vec<usize>,
        areas: &[f64],
        quads: Vec<[usize; 4]>,
        rest: &[Vec3],
        params: ContactParams,
        footprint: Footprint,
    ) -> Self {
        assert_eq!(
            areas.len(),
            slaves.len(),
            "one tributary area per slave node"
        );
        let r2 = params.pair_radius * params.pair_radius;
        let candidates: Vec<Vec<usize>> = slaves
            .iter()
            .map(|&s| {
                (0..quads.len())
                    .filter(|&q| {
                        let quad = &quads[q];
                        !quad.contains(&s)
                            && quad
                                .iter()
                                .all(|&v| (rest[v] - rest[s]).norm_squared() <= r2)
                    })
                    .collect()
            })
            .collect();
        let n = slaves.len();
        let mut c = Self {
            name: name.into(),
            k: areas.iter().map(|a| params.penalty * a.max(1e-8)).collect(),
            lambda: vec![0.0; n],
            slaves,
            quads,
            candidates,
            projection: vec![NO_PROJECTION; n],
            search: params.search_distance,
            footprint,
            delta: params.onset_width,
            augmented: params.augmented_lagrangian,
        };
        c.project(rest);
        c
    }

    /// The vertical projection of slave i onto its candidates at `x`: the triangle (of the four
    /// about each quad's centre) whose footprint in the transverse (x, z) plane holds the
    /// slave's, within the search distance above or below; the direction is vertical, towards
    /// the slave's side (the sign of the triangle normal's y). `None` when no footprint holds
    /// the slave.
    fn projection_at(&self, x: &[Vec3], i: usize) -> Option<Projection> {
        let flat = |v: Vec3| Vec3::new(v.x, 0.0, v.z);
        let pf = flat(x[self.slaves[i]]);
        let mut best: Option<(f64, Projection)> = None;
        for &q in &self.candidates[i] {
            let quad = self.quads[q];
            let corners = quad.map(|v| x[v]);
            let centre = corners.iter().sum::<Vec3>() / 4.0;
            for k in 0..4 {
                let (a, b) = (corners[k], corners[(k + 1) % 4]);
                let ny = (b - a).cross(&(centre - a)).y;
                if ny == 0.0 {
                    continue;
                }
                let cp = closest_point_on_triangle(&pf, &flat(a), &flat(b), &flat(centre));
                // With `Footprint::Containing` only a footprint that holds the slave's: a slave
                // in front of or behind the other margin is not under it.
                if (self.footprint == Footprint::Containing && cp.dist > FOOTPRINT_TOLERANCE)
                    || best.as_ref().is_some_and(|(d, _)| cp.dist >= *d)
                {
                    continue;
                }
                let mut w = [0.25 * cp.bary[2]; 4];
                w[k] += cp.bary[0];
                w[(k + 1) % 4] += cp.bary[1];
                let pr = Projection {
                    quad: q,
                    w,
                    n: Vec3::new(0.0, ny.signum(), 0.0),
                };
                // Only a surface within the search distance above or below can be touched: far
                // from the opening's plane (a wide-open mouth, the margins' steep ends) a
                // footprint can fall on a part of the other lip that is nowhere near.
                if self
                    .gap_with(x, i, &pr)
                    .is_some_and(|g| g.abs() <= self.search)
                {
                    best = Some((cp.dist, pr));
                }
            }
        }
        best.map(|(_, pr)| pr)
    }

    /// Re-projects every slave at `x`; a slave with no triangle within the search distance has
    /// none (and no contact) until a later step finds one.
    fn project(&mut self, x: &[Vec3]) {
        for i in 0..self.slaves.len() {
            self.projection[i] = self.projection_at(x, i).unwrap_or(NO_PROJECTION);
        }
    }

    /// The gap of slave i at `x` with the projection `pr`.
    fn gap_with(&self, x: &[Vec3], i: usize, pr: &Projection) -> Option<f64> {
        let quad = self.quads.get(pr.quad)?;
        let q: Vec3 = (0..4).map(|j| x[quad[j]] * pr.w[j]).sum();
        Some(pr.n.dot(&(x[self.slaves[i]] - q)))
    }

    /// The gap of slave i at `x` with its frozen projection, or `None` without one.
    fn gap(&self, x: &[Vec3], i: usize) -> Option<f64> {
        self.gap_with(x, i, &self.projection[i])
    }
}

impl ForceContributor for SlidingMarginContact {
    fn coupling_pairs(&self, out: &mut Vec<(usize, usize)>) {
        for (i, cands) in self.candidates.iter().enumerate() {
            for &q in cands {
                quad_point_pairs(self.slaves[i], &self.quads[q], out);
            }
        }
    }

    fn add_contributions(&mut self, x: &[Vec3], sink: &mut dyn GradientSink) -> f64 {
        let mut e = 0.0;
        for i in 0..self.slaves.len() {
            let Some(g) = self.gap(x, i) else { continue };
            let s = self.lambda[i] / self.k[i] - g;
            let (f, df) = law(self.k[i], self.delta, s);
            if f == 0.0 && df == 0.0 {
                continue;
            }
            e += law_energy(self.k[i], self.delta, s);
            let pr = self.projection[i];
            // ∂g/∂x_s = n, ∂g/∂x_j = −wⱼ n; E = Φ(λ/k − g): ∂E/∂g = −f, ∂²E/∂g² = df.
            add_quad_point(
                sink,
                self.slaves[i],
                &self.quads[pr.quad],
                &pr.w,
                &pr.n,
                -f,
                df,
            );
        }
        e
    }

    fn accept_step(&mut self, x: &[Vec3]) {
        if self.augmented {
            for i in 0..self.slaves.len() {
                if let Some(g) = self.gap(x, i) {
                    let s = self.lambda[i] / self.k[i] - g;
                    self.lambda[i] = law(self.k[i], self.delta, s).0;
                }
            }
        }
        self.project(x);
    }

    fn state(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(STATE_PER_SLAVE * self.slaves.len());
        for (l, pr) in self.lambda.iter().zip(&self.projection) {
            let q = if pr.quad == usize::MAX {
                -1.0
            } else {
                pr.quad as f64
            };
            out.extend_from_slice(&[
                *l, q, pr.w[0], pr.w[1], pr.w[2], pr.w[3], pr.n.x, pr.n.y, pr.n.z,
            ]);
        }
        out
    }

    fn set_state(&mut self, state: &[f64]) {
        if state.len() != STATE_PER_SLAVE * self.slaves.len() {
            return;
        }
        for (i, v) in state.chunks_exact(STATE_PER_SLAVE).enumerate() {
            self.lambda[i] = v[0];
            let q = v[1];
            self.projection[i] = Projection {
                quad: if q >= 0.0 && (q as usize) < self.quads.len() {
                    q as usize
                } else {
                    usize::MAX
                },
                w: [v[2], v[3], v[4], v[5]],
                n: Vec3::new(v[6], v[7], v[8]),
            };
        }
    }

    fn max_penetration(&self, x: &[Vec3]) -> f64 {
        self.penetrations(x).into_iter().fold(0.0, f64::max)
    }

    /// Measured with a fresh projection at `x`, not the frozen one of the forces: a slave that
    /// slid far within a step is judged against the triangle now under it (the step's
    /// acceptance checks read this), not against the plane of its old one extended.
    fn penetrations(&self, x: &[Vec3]) -> Vec<f64> {
        (0..self.slaves.len())
            .map(|i| {
                self.projection_at(x, i)
                    .and_then(|pr| self.gap_with(x, i, &pr))
                    .map_or(0.0, |g| (-g).max(0.0))
            })
            .collect()
    }

    fn name(&self) -> &str {
        &self.name
    }
}
