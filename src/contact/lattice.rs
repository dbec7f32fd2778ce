//! Where the lip–teeth contact needs slave points between the nodes, and how many.
//!
//! The teeth are analytic ([`super::TeethContact`]) and convex along their section where the
//! labial face turns over the upper incisal edge into the setback towards the lower incisors:
//! there the profile's curvature is 6·overjet/transition² (3.3 /mm for the reference subject,
//! a radius of 0.3 mm). A deep face held out of the teeth only at its nodes (4–6 mm apart) cuts
//! a chord through that crest (the penetration audit measured up to 1.24 mm in the paper's runs
//! before session 19),
//! and a chord of length h over curvature κ sags κh²/8 into it. [`LatticeRule`] puts an
//! (N_s + 1) × (N_t + 1) lattice of points on each quad, N_s and N_t chosen so that the lattice
//! spacing along both parameters is at most h with κh²/8 = [`CREST_SAG`] on the faces that can
//! reach the crest, and at most [`FAR_SPACING`] elsewhere. The penetration audit probes each
//! quad at twice these divisions, between the points.

use super::TeethProfile;
use crate::Vec3;

/// The sag (m) of a lattice chord over the teeth's most curved section that the spacing near
/// the crest allows: the 0.1 mm penetration bound.
pub const CREST_SAG: f64 = 1e-4;

/// Lattice spacing (m) on faces that cannot reach the crest: the labial faces there curve with
/// the dental arch (radius ≥ 20 mm; a 2 mm chord sags 0.025 mm).
pub const FAR_SPACING: f64 = 2e-3;

/// Heights (m) from the upper incisal edge within which a face may reach the crest during a
/// run: opening the jaw slides the faces just above the lip opening down over the edge (in
/// jaw10 at level 1 a quad 0–4.2 mm above the slit at rest, 2.4–6.6 mm above the edge, spans
/// it; with 2 mm instead of 5 mm the audit found 0.19 mm there), and the lower incisors'
/// rounded tip lies `overbite` (3.4 mm) above the edge.
pub const CREST_REACH: f64 = 5e-3;

/// Bounds of the spacing near the crest (m), whatever the profile's curvature.
const CREST_SPACING_RANGE: (f64, f64) = (0.25e-3, 2e-3);

/// How finely to place points on the deep surface's quads (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticeRule {
    /// Rest heights (m) of the faces that may reach the crest.
    pub band: (f64, f64),
    /// Spacing (m) on those faces.
    pub crest_spacing: f64,
    /// Spacing (m) elsewhere.
    pub far_spacing: f64,
}

impl LatticeRule {
    /// The rule for the teeth `profiles` (the skull-fixed profile first; its edge is the crest).
    pub fn for_teeth(profiles: &[TeethProfile]) -> Self {
        let kappa = profiles
            .iter()
            .map(TeethProfile::max_curvature)
            .fold(0.0, f64::max);
        let (lo, hi) = CREST_SPACING_RANGE;
        let crest_spacing = if kappa > 0.0 {
            (8.0 * CREST_SAG / kappa).sqrt().clamp(lo, hi)
        } else {
            hi
        };
        let e = profiles[0].edge;
        Self {
            band: (e - CREST_REACH, e + CREST_REACH),
            crest_spacing,
            far_spacing: FAR_SPACING,
        }
    }

    /// Divisions (N_s, N_t) of the quad `q` (corner nodes, rest positions `rest`) along its
    /// parameters s (corner 0 → 1, 3 → 2) and t (corner 0 → 3, 1 → 2): the longer of the two
    /// edges along each over the spacing that applies to the quad, rounded up. Each lattice
    /// cell then spans at most that spacing along both of its sides, however elongated the quad
    /// (the deep faces run up to 5 : 1).
    pub fn divisions(&self, rest: &[Vec3], q: &[usize; 4]) -> (usize, usize) {
        let (y0, y1) = q
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &n| {
                (lo.min(rest[n].y), hi.max(rest[n].y))
            });
        let near = y1 >= self.band.0 && y0 <= self.band.1;
        let h = if near {
            self.crest_spacing
        } else {
            self.far_spacing
        };
        let edge = |a: usize, b: usize| (rest[q[a]] - rest[q[b]]).norm();
        let n = |l: f64| ((l / h).ceil() as usize).max(1);
        (n(edge(0, 1).max(edge(3, 2))), n(edge(0, 3).max(edge(1, 2))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile() -> TeethProfile {
        TeethProfile {
            arch_radius: 0.025,
            overjet: 5e-3,
            edge: -2.4e-3,
            transition: 3e-3,
            incisal_tip: None,
            upper_slope: 0.3,
        }
    }

    #[test]
    fn the_crest_spacing_bounds_the_chord_sag() {
        let r = LatticeRule::for_teeth(&[profile()]);
        let kappa = 6.0 * 5e-3 / (3e-3 * 3e-3);
        assert!((kappa * r.crest_spacing.powi(2) / 8.0 - CREST_SAG).abs() < 1e-12);
        assert!(
            (r.crest_spacing - 0.49e-3).abs() < 0.01e-3,
            "{}",
            r.crest_spacing
        );
        // A gentler setback needs fewer points, down to the far spacing's bound.
        let gentle = TeethProfile {
            overjet: 0.1e-3,
            ..profile()
        };
        assert_eq!(LatticeRule::for_teeth(&[gentle]).crest_spacing, 2e-3);
    }

    #[test]
    fn quads_near_the_crest_are_divided_finer() {
        let r = LatticeRule::for_teeth(&[profile()]);
        // A quad 4 mm wide and `h` high from height y.
        let quad = |y: f64, h: f64| {
            vec![
                Vec3::new(0.0, y, 0.0),
                Vec3::new(4e-3, y, 0.0),
                Vec3::new(4e-3, y + h, 0.0),
                Vec3::new(0.0, y + h, 0.0),
            ]
        };
        assert_eq!(r.divisions(&quad(-4e-3, 4e-3), &[0, 1, 2, 3]), (9, 9));
        assert_eq!(r.divisions(&quad(10e-3, 4e-3), &[0, 1, 2, 3]), (2, 2));
        assert_eq!(r.divisions(&quad(-12e-3, 4e-3), &[0, 1, 2, 3]), (2, 2));
        // An elongated quad is divided along each side by that side's length.
        assert_eq!(r.divisions(&quad(-4e-3, 1e-3), &[0, 1, 2, 3]), (9, 3));
        assert_eq!(r.divisions(&quad(-4e-3, 1e-3), &[1, 2, 3, 0]), (3, 9));
    }
}
