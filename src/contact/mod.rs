//! Contact: deformable surfaces against rigid surfaces and against each other.
//!
//! Every contact here is *slave nodes against a master* whose vertices are nodes of the global
//! node array. A rigid master (teeth) is a set of constrained nodes (fixed, or attached to the
//! mandible); the engine maps what is written on them to whatever drives them.
//! - [`NodeToSurfaceContact`]: one pass, slave nodes against one master surface (lip on teeth).
//! - [`TwoPassContact`]: two deformable surfaces against each other (lip on lip), each surface's
//!   nodes against the other's triangles.
//! - What the face uses: analytic teeth surfaces ([`TeethContact`]), upper against lower margin
//!   node pairs ([`PairedNodeContact`]), and each lip's nodes kept out of the other lip's elements
//!   ([`InteriorContact`], where the pairs shear). [`PenetrationAudit`] checks all of them in the
//!   deformed mesh.
//!
//! Method: penalty with its consistent tangent plus an augmented-Lagrangian multiplier per slave
//! node, updated once per accepted step; parry3d-f64 BVH built once and refitted. See
//! [`NodeToSurfaceContact`] for the formulas. nalgebra is used throughout; parry's glam vectors
//! appear only inside [`node_to_surface`]'s tree refit.

pub mod analytic;
pub mod audit;
mod geometry;
pub mod interior;
pub mod lattice;
pub mod node_to_surface;
pub mod sliding;
pub mod surface;
pub mod two_pass;

pub use analytic::{
    IncisalTip, PairedNodeContact, SurfacePoint, TeethContact, TeethProfile, TeethRange,
};
pub use audit::{Overlap, PenetrationAudit};
pub use interior::InteriorContact;
pub use lattice::LatticeRule;
pub use node_to_surface::NodeToSurfaceContact;
pub use sliding::{Footprint, SlidingMarginContact};
pub use surface::ContactSurface;
pub use two_pass::TwoPassContact;

/// Tunables of a contact (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// ε_N, penalty per unit tributary area (N/m³ = Pa per metre of penetration); the slave
    /// stiffness is k_s = ε_N·A_s. Default 1e8: a 10 kPa contact pressure (several times what the
    /// lips exert on the teeth) penetrates 0.1 mm before the first multiplier update, and with
    /// 16 mm² per node k_s = 1600 N/m, about 30× the tissue's nodal stiffness E·h for
    /// E ≈ 15 kPa, h ≈ 4 mm: stiff enough to bound penetration, soft enough for the solver.
    pub penalty: f64,
    /// δ, width of the quadratic onset of the contact law (m): the force starts δ/2 before
    /// touching and is linear from δ/2 of effective penetration on. Default 2e-5 m (0.02 mm).
    pub onset_width: f64,
    /// Largest |gap| searched (m), both sides: nodes further than this from the master are not in
    /// contact, and a node pushed deeper is lost. Default 2e-3 m.
    pub search_distance: f64,
    /// Radius (m) around each slave's rest position within which master triangles enter the
    /// fixed sparsity pattern; bounds the sliding that keeps a consistent tangent. Default 1e-2 m.
    pub pair_radius: f64,
    /// Update the multipliers in `accept_step` (augmented Lagrangian). Default true; false is a
    /// pure penalty method.
    pub augmented_lagrangian: bool,
    /// Skip master triangles that have the slave node as a vertex (needed where slave and master
    /// surfaces share nodes, e.g. at the mouth corners). Default true.
    pub exclude_self: bool,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            penalty: 1e8,
            onset_width: 2e-5,
            search_distance: 2e-3,
            pair_radius: 1e-2,
            augmented_lagrangian: true,
            exclude_self: true,
        }
    }
}

impl ContactParams {
    /// Checks that every value is finite and in range.
    pub fn validate(&self) -> Result<(), ContactError> {
        let check = |name: &'static str, v: f64, allow_zero: bool| {
            if v.is_finite() && (v > 0.0 || (allow_zero && v == 0.0)) {
                Ok(())
            } else {
                Err(ContactError::BadParameter { name, value: v })
            }
        };
        check("penalty", self.penalty, false)?;
        check("onset_width", self.onset_width, true)?;
        check("search_distance", self.search_distance, false)?;
        check("pair_radius", self.pair_radius, true)?;
        Ok(())
    }
}

/// Counters of a contact, cumulative since construction (except `active`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ContactStats {
    /// BVH builds (1: the tree is built once and only refitted afterwards).
    pub tree_builds: u64,
    /// BVH refits (`set_vertices`), done when a master node moved.
    pub tree_refits: u64,
    /// Calls of `add_contributions`.
    pub evaluations: u64,
    /// Closest-point queries in `add_contributions`.
    pub queries: u64,
    /// Slave nodes with a non-zero force at the last `add_contributions`.
    pub active: usize,
    /// Active contacts (summed over calls) that coupled a slave to a master node outside the
    /// rest-state pattern, whose off-diagonal blocks the engine therefore drops.
    pub outside_pattern: u64,
    /// Multiplier updates (`accept_step` calls with the augmented Lagrangian on).
    pub multiplier_updates: u64,
}

/// Why a contact could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum ContactError {
    /// A parameter is non-finite or out of range.
    BadParameter {
        /// Field of [`ContactParams`].
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The slave and area lists differ in length.
    AreaCount {
        /// Number of slaves.
        slaves: usize,
        /// Number of areas.
        areas: usize,
    },
    /// A slave area is not finite and positive.
    BadArea {
        /// Global node index.
        slave: usize,
        /// The area (m²).
        area: f64,
    },
    /// A node index exceeds the node array.
    NodeOutOfRange {
        /// "slave node" or "master triangle".
        what: &'static str,
        /// Position in the slave list or triangle list.
        index: usize,
    },
    /// A master triangle repeats a node or has zero area at rest.
    DegenerateTriangle {
        /// Index in the triangle list.
        triangle: usize,
    },
    /// The master surface has no triangles.
    EmptyMaster,
    /// parry refused to build the tree.
    Tree(String),
}

impl std::fmt::Display for ContactError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::BadParameter { name, value } => {
                write!(f, "contact parameter `{name}` = {value} is not valid")
            }
            Self::AreaCount { slaves, areas } => {
                write!(f, "{slaves} slave nodes but {areas} tributary areas")
            }
            Self::BadArea { slave, area } => {
                write!(
                    f,
                    "slave node {slave} has tributary area {area} m² (must be > 0)"
                )
            }
            Self::NodeOutOfRange { what, index } => {
                write!(f, "{what} {index} refers to a node outside the node array")
            }
            Self::DegenerateTriangle { triangle } => {
                write!(f, "master triangle {triangle} is degenerate at rest")
            }
            Self::EmptyMaster => write!(f, "the master surface has no triangles"),
            Self::Tree(e) => write!(f, "could not build the contact tree: {e}"),
        }
    }
}

impl std::error::Error for ContactError {}

#[cfg(test)]
mod tests {
    /// The triangle-surface contacts and the analytic ones use the same smoothed penalty law,
    /// written twice so that each keeps its order of operations: the two agree to round-off.
    #[test]
    fn the_two_copies_of_the_law_agree() {
        let (k, delta) = (3.7e4, 2e-5);
        for i in -40..=40 {
            let s = f64::from(i) * 0.5e-6;
            let (f, df) = super::analytic::law(k, delta, s);
            let e = super::analytic::law_energy(k, delta, s);
            let (ee, ff, dff) = super::node_to_surface::contact_law(s, delta).unwrap_or_default();
            for (a, b) in [(f, k * ff), (df, k * dff), (e, k * ee)] {
                assert!(
                    (a - b).abs() <= 1e-12 * a.abs().max(1e-12),
                    "s = {s}: {a} vs {b}"
                );
            }
        }
    }
}
