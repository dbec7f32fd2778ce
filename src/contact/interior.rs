//! Slave nodes kept out of the volume of a set of elements.
//!
//! The lip–lip contact proper ([`super::PairedNodeContact`]) holds each upper margin node above
//! the lower node it was cut from. Where the single OO rings slide the lips past each other
//! beyond the rest lens, the pairs shear and a node sinks into the other lip between its
//! partner's neighbours: [`super::PenetrationAudit`] found 0.40 mm in experiment 1's S2.
//! [`InteriorContact`] catches exactly that and nothing else:
//!
//! - **Where.** A slave node is in contact only while it lies inside one of the master elements
//!   (the trilinear map inverted by Newton, the audit's test; faces included, so that a node on
//!   a face between two master elements or on the half model's symmetry plane is caught) and
//!   deeper than `audit::TOUCHING` (1 pm) below the master's exterior. The test needs no
//!   surface normal, so it is unambiguous where the two lips' surfaces coincide at rest (the
//!   margins, cut from each other) and fold (the ends of the rest lens), which a signed
//!   closest-point gap is not; and a node in front of or behind the other lip is simply
//!   outside it, so nothing props the lips apart there.
//! - **How deep.** The penetration d is the distance to the nearest point x_p of the master's
//!   exterior quads (each read as four triangles about its centre), searched within
//!   [`super::audit::DEPTH_SEARCH`]; the node is pushed along n = (x_p − x_s)/d. Margin, skin and
//!   mucosa are all one surface here, so a lower lip that slides in front of the upper one meets
//!   the upper lip's skin.
//! - **Law.** E = Φ(d − δ/2) with [`super::analytic`]'s smoothed law (stiffness k = ε·A per
//!   slave, A a quarter of each exterior quad on the slave): the force starts from zero at the
//!   surface with a continuous slope, is linear from d = δ on. Pure penalty, no multiplier: the
//!   contact has no gap outside the volume from which a multiplier could be released smoothly.
//! - **Tangent.** Gauss–Newton, df·∇d∇dᵀ with ∂d/∂x_s = −n and ∂d/∂x_j = wⱼ n (wⱼ the weights of
//!   the quad's nodes at x_p): positive semi-definite; the curvature of d is left out, which
//!   changes the convergence rate of a step in contact, never its equilibrium.
//! - **Candidates.** Master elements and quads near each slave at rest (centroid within
//!   [`CANDIDATE_RADIUS`]) that do not contain the slave (sides share nodes at the mouth
//!   corners). Only the quads within [`super::ContactParams::pair_radius`] enter the sparsity
//!   pattern: every coupling across the lip opening is fill-in for the factorisation.

use super::ContactParams;
use super::analytic::{law, law_energy};
use super::audit::{DEPTH_SEARCH, TOUCHING, bounds, contains, inside_element};
use super::geometry::{add_quad_point, closest_point_on_triangle, quad_point_pairs};
use crate::Vec3;
use crate::fem::{ForceContributor, GradientSink};

/// How far (m, at rest) from a slave its candidate master elements and quads lie (their
/// centroids): the sliding the contact follows.
pub const CANDIDATE_RADIUS: f64 = 1e-2;

/// Mean rest position of `nodes`.
fn centroid(rest: &[Vec3], nodes: &[usize]) -> Vec3 {
    nodes.iter().map(|&n| rest[n]).sum::<Vec3>() / nodes.len() as f64
}

/// Slave nodes against the interior of master elements (see the module docs).
pub struct InteriorContact {
    name: String,
    slaves: Vec<usize>,
    k: Vec<f64>,
    elements: Vec<[usize; 8]>,
    quads: Vec<[usize; 4]>,
    /// Candidate master elements of each slave.
    element_candidates: Vec<Vec<usize>>,
    /// Candidate master exterior quads of each slave.
    quad_candidates: Vec<Vec<usize>>,
    /// Whether each candidate quad's nodes are in the sparsity pattern.
    in_pattern: Vec<Vec<bool>>,
    delta: f64,
}

/// Where a slave is against the master.
#[derive(Debug, Clone, Copy)]
enum Placement {
    /// Outside every candidate element, or on the master's exterior (lips that touch).
    Outside,
    /// Inside, pushed out through the nearest exterior point.
    Inside(Inside),
    /// Inside with no exterior point within [`DEPTH_SEARCH`]: no force (no direction to push),
    /// and the step's checks see it at that depth.
    Lost,
}

/// A slave inside the master: its depth (m), the quad of the nearest exterior point, that
/// point's weights on the quad's nodes and the unit direction out.
#[derive(Debug, Clone, Copy)]
struct Inside {
    depth: f64,
    quad: usize,
    w: [f64; 4],
    n: Vec3,
}

impl InteriorContact {
    /// `slaves[i]` with tributary area `areas[i]` (m²) against the master `elements` and their
    /// exterior `quads`, candidates chosen at the positions `rest` (within [`CANDIDATE_RADIUS`]).
    /// From `params`: `penalty`, `onset_width`, and `pair_radius`, within which a candidate
    /// quad's nodes enter the sparsity pattern (the tangent blocks of a contact with a quad
    /// further away are dropped, and counted by the engine).
    pub fn new(
        name: impl Into<String>,
        slaves: Vec<usize>,
        areas: &[f64],
        elements: Vec<[usize; 8]>,
        quads: Vec<[usize; 4]>,
        rest: &[Vec3],
        params: ContactParams,
    ) -> Self {
        assert_eq!(
            areas.len(),
            slaves.len(),
            "one tributary area per slave node"
        );
        // Items (elements or quads) near slave s at rest: centroid within `CANDIDATE_RADIUS`,
        // the slave not one of their nodes.
        let near = |s: usize, items: &mut dyn Iterator<Item = &[usize]>| -> Vec<usize> {
            items
                .enumerate()
                .filter(|(_, nodes)| {
                    !nodes.contains(&s)
                        && (centroid(rest, nodes) - rest[s]).norm_squared()
                            <= CANDIDATE_RADIUS * CANDIDATE_RADIUS
                })
                .map(|(k, _)| k)
                .collect()
        };
        let element_candidates = slaves
            .iter()
            .map(|&s| near(s, &mut elements.iter().map(|e| &e[..])))
            .collect();
        let quad_candidates = slaves
            .iter()
            .map(|&s| near(s, &mut quads.iter().map(|q| &q[..])))
            .collect();
        let mut contact = Self {
            name: name.into(),
            k: areas.iter().map(|a| params.penalty * a.max(1e-8)).collect(),
            slaves,
            elements,
            quads,
            element_candidates,
            quad_candidates,
            in_pattern: Vec::new(),
            delta: params.onset_width,
        };
        let radii = vec![params.pair_radius; contact.slaves.len()];
        contact.set_pattern(rest, &radii);
        contact
    }
    /// Sets each slave's pattern radius (m, at rest; `radii[i]` for `slaves[i]`) in place of
    /// `params.pair_radius`: on a graded or refined mesh a radius in element sizes keeps the
    /// pattern to the quads next to each slave.
    pub fn with_pattern_radii(mut self, rest: &[Vec3], radii: &[f64]) -> Self {
        self.set_pattern(rest, radii);
        self
    }

    /// Marks the candidate quads whose centre lies within `radii[i]` of slave i at rest.
    fn set_pattern(&mut self, rest: &[Vec3], radii: &[f64]) {
        assert_eq!(radii.len(), self.slaves.len(), "one radius per slave node");
        self.in_pattern = self
            .slaves
            .iter()
            .zip(radii)
            .zip(&self.quad_candidates)
            .map(|((&s, &r), qs)| {
                qs.iter()
                    .map(|&q| (centroid(rest, &self.quads[q]) - rest[s]).norm_squared() <= r * r)
                    .collect()
            })
            .collect();
    }

    /// Number of slave nodes.
    pub fn slave_count(&self) -> usize {
        self.slaves.len()
    }

    /// Where slave i is at `x`.
    fn placement(&self, x: &[Vec3], i: usize) -> Placement {
        let p = x[self.slaves[i]];
        let is_inside = self.element_candidates[i].iter().any(|&e| {
            let el = &self.elements[e];
            let (lo, hi) = bounds(el.iter().map(|&n| x[n]));
            contains(&lo, &hi, &p) && inside_element(el, x, &p)
        });
        if !is_inside {
            return Placement::Outside;
        }
        let mut best: Option<Inside> = None;
        for &q in &self.quad_candidates[i] {
            let quad = self.quads[q];
            let corners = quad.map(|v| x[v]);
            let centre = corners.iter().sum::<Vec3>() / 4.0;
            for k in 0..4 {
                let cp = closest_point_on_triangle(&p, &corners[k], &corners[(k + 1) % 4], &centre);
                if best.as_ref().is_some_and(|b| cp.dist >= b.depth) {
                    continue;
                }
                let mut w = [0.25 * cp.bary[2]; 4];
                w[k] += cp.bary[0];
                w[(k + 1) % 4] += cp.bary[1];
                let xp: Vec3 = (0..4).map(|j| corners[j] * w[j]).sum();
                best = Some(Inside {
                    depth: cp.dist,
                    quad: q,
                    w,
                    n: (xp - p) / cp.dist.max(f64::MIN_POSITIVE),
                });
            }
        }
        match best {
            Some(b) if b.depth > DEPTH_SEARCH => Placement::Lost,
            Some(b) if b.depth > TOUCHING => Placement::Inside(b),
            Some(_) => Placement::Outside,
            None => Placement::Lost,
        }
    }
}

impl ForceContributor for InteriorContact {
    fn coupling_pairs(&self, out: &mut Vec<(usize, usize)>) {
        for (i, cands) in self.quad_candidates.iter().enumerate() {
            for (&q, _) in cands.iter().zip(&self.in_pattern[i]).filter(|(_, p)| **p) {
                quad_point_pairs(self.slaves[i], &self.quads[q], out);
            }
        }
    }

    fn add_contributions(&mut self, x: &[Vec3], sink: &mut dyn GradientSink) -> f64 {
        let mut e = 0.0;
        for i in 0..self.slaves.len() {
            let Placement::Inside(c) = self.placement(x, i) else {
                continue;
            };
            let s = c.depth - 0.5 * self.delta;
            let (f, df) = law(self.k[i], self.delta, s);
            if f == 0.0 && df == 0.0 {
                continue;
            }
            e += law_energy(self.k[i], self.delta, s);
            // ∂d/∂x_s = −n, ∂d/∂x_j = wⱼ n; E = Φ(d − δ/2): ∂E/∂d = f, ∂²E/∂d² = df.
            add_quad_point(
                sink,
                self.slaves[i],
                &self.quads[c.quad],
                &c.w,
                &-c.n,
                f,
                df,
            );
        }
        e
    }

    fn accept_step(&mut self, _x: &[Vec3]) {}

    fn state(&self) -> Vec<f64> {
        Vec::new()
    }

    fn set_state(&mut self, _state: &[f64]) {}

    fn max_penetration(&self, x: &[Vec3]) -> f64 {
        self.penetrations(x).into_iter().fold(0.0, f64::max)
    }

    fn penetrations(&self, x: &[Vec3]) -> Vec<f64> {
        (0..self.slaves.len())
            .map(|i| match self.placement(x, i) {
                Placement::Inside(c) => c.depth,
                Placement::Outside => 0.0,
                Placement::Lost => DEPTH_SEARCH,
            })
            .collect()
    }

    fn name(&self) -> &str {
        &self.name
    }
}
