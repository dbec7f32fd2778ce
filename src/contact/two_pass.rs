//! Two deformable surfaces against each other.

use super::{ContactError, ContactParams, ContactStats, ContactSurface, NodeToSurfaceContact};
use crate::Vec3;
use crate::fem::{ForceContributor, GradientSink};

/// Symmetric (two-pass) contact between two deformable surfaces A and B: the nodes of A against
/// the triangles of B, and the nodes of B against the triangles of A, each pass a
/// [`NodeToSurfaceContact`] with its own multipliers.
///
/// Why two passes: one pass lets master nodes poke through the slave surface between slave
/// nodes when the meshes are not matched; two passes close both ways (Hallquist's symmetric
/// treatment). Each pass uses the full penalty, so a contact seen by both passes is about twice
/// as stiff; the augmented-Lagrangian updates drive the penetration to zero either way, and the
/// two multipliers share the load in proportion to their stiffness. Nodes belonging to both
/// surfaces (the mouth corners) are skipped against their own triangles when
/// [`ContactParams::exclude_self`] is on. State is pass A's multipliers followed by pass B's.
pub struct TwoPassContact {
    name: String,
    a_on_b: NodeToSurfaceContact,
    b_on_a: NodeToSurfaceContact,
}

impl TwoPassContact {
    /// Builds both passes; slave areas are the tributary areas of each surface's nodes on their
    /// own surface at `rest`.
    pub fn new(
        name: impl Into<String>,
        a: &ContactSurface,
        b: &ContactSurface,
        rest: &[Vec3],
        params: ContactParams,
    ) -> Result<Self, ContactError> {
        let name = name.into();
        let pass = |slave_side: &ContactSurface, master: &ContactSurface, tag: &str| {
            let nodes = slave_side.nodes();
            if nodes.iter().any(|&n| n >= rest.len()) {
                return Err(ContactError::NodeOutOfRange {
                    what: "slave node",
                    index: 0,
                });
            }
            let areas = slave_side.tributary_areas(&nodes, rest);
            NodeToSurfaceContact::new(format!("{name}:{tag}"), nodes, &areas, master, rest, params)
        };
        let a_on_b = pass(a, b, "a_on_b")?;
        let b_on_a = pass(b, a, "b_on_a")?;
        Ok(Self {
            name,
            a_on_b,
            b_on_a,
        })
    }

    /// The two passes (A's nodes on B, B's nodes on A).
    pub fn passes(&self) -> (&NodeToSurfaceContact, &NodeToSurfaceContact) {
        (&self.a_on_b, &self.b_on_a)
    }

    /// Counters of both passes.
    pub fn stats(&self) -> (ContactStats, ContactStats) {
        (*self.a_on_b.stats(), *self.b_on_a.stats())
    }
}

impl ForceContributor for TwoPassContact {
    fn coupling_pairs(&self, out: &mut Vec<(usize, usize)>) {
        self.a_on_b.coupling_pairs(out);
        self.b_on_a.coupling_pairs(out);
    }

    fn add_contributions(&mut self, x: &[Vec3], sink: &mut dyn GradientSink) -> f64 {
        self.a_on_b.add_contributions(x, sink) + self.b_on_a.add_contributions(x, sink)
    }

    fn accept_step(&mut self, x: &[Vec3]) {
        self.a_on_b.accept_step(x);
        self.b_on_a.accept_step(x);
    }

    fn state(&self) -> Vec<f64> {
        let mut s = self.a_on_b.state();
        s.extend(self.b_on_a.state());
        s
    }

    fn set_state(&mut self, state: &[f64]) {
        let na = self.a_on_b.slaves().len();
        if state.len() == na + self.b_on_a.slaves().len() {
            self.a_on_b.set_state(&state[..na]);
            self.b_on_a.set_state(&state[na..]);
        }
    }

    fn max_penetration(&self, x: &[Vec3]) -> f64 {
        self.a_on_b
            .max_penetration(x)
            .max(self.b_on_a.max_penetration(x))
    }

    /// Both passes' points, the first pass's slaves first.
    fn penetrations(&self, x: &[Vec3]) -> Vec<f64> {
        let mut p = self.a_on_b.penetrations(x);
        p.extend(self.b_on_a.penetrations(x));
        p
    }

    fn name(&self) -> &str {
        &self.name
    }
}
