//! Lip metrics: protrusion of the upper and lower lip and the frontal lip opening.
//!
//! - Pu / Pl: the anterior (z) coordinate of the most anterior upper / lower lip point, now minus
//!   at rest (the point may be a different flesh point than at rest), in mm.
//! - W, H, A: the face's exterior surface is projected orthographically onto the frontal (x–y)
//!   plane; the lip opening is the uncovered region containing the mouth centre (the midpoint of
//!   the upper and lower lip margins at the midline). It is measured exactly per vertical scan
//!   line (the covered intervals of every projected exterior triangle are merged), with scan lines
//!   every 0.02 mm: W is its horizontal extent, H its vertical extent, A its area (trapezoidal
//!   rule). A closed mouth (the centre is covered) gives W = H = A = 0.

use crate::Vec3;

/// The lip metrics of one posture, in mm and mm².
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LipMetrics {
    /// Upper lip protrusion Pu (mm, + forward), relative to rest.
    pub upper_protrusion_mm: f64,
    /// Lower lip protrusion Pl (mm, + forward), relative to rest.
    pub lower_protrusion_mm: f64,
    /// Lip opening width W in the frontal projection (mm).
    pub opening_width_mm: f64,
    /// Lip opening height H in the frontal projection (mm).
    pub opening_height_mm: f64,
    /// Lip opening area A in the frontal projection (mm²).
    pub opening_area_mm2: f64,
    /// The lips are closed (no opening around the mouth centre).
    pub closed: bool,
    /// Jaw opening (mm): upper to lower mid-incisor distance relative to occlusion.
    pub jaw_opening_mm: f64,
}

/// Frontal-projection opening of a surface with a hole.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Opening {
    /// Horizontal extent (mm).
    pub width_mm: f64,
    /// Vertical extent (mm).
    pub height_mm: f64,
    /// Area (mm²).
    pub area_mm2: f64,
}

/// Scan-line spacing (mm).
const SCAN_MM: f64 = 0.02;

/// Measures the uncovered region around `centre` (m; x, y used) of the projection of `triangles`
/// (node indices into `x`, metres) on the x–y plane.
pub fn frontal_opening(
    x: &[Vec3],
    triangles: &[[usize; 3]],
    centre: Vec3,
    scratch: &mut Vec<(f64, f64)>,
) -> Opening {
    // Work in mm. Triangles are projected once and bucketed by x (1 mm bins), so a scan line
    // only visits the triangles that can cross it.
    let cx = centre.x * 1e3;
    let cy = centre.y * 1e3;
    let proj: Vec<[(f64, f64); 3]> = triangles
        .iter()
        .map(|t| std::array::from_fn(|k| (x[t[k]].x * 1e3, x[t[k]].y * 1e3)))
        .collect();
    let x_lo = proj
        .iter()
        .flatten()
        .map(|p| p.0)
        .fold(f64::INFINITY, f64::min);
    let x_hi = proj
        .iter()
        .flatten()
        .map(|p| p.0)
        .fold(f64::NEG_INFINITY, f64::max);
    const BIN_MM: f64 = 1.0;
    let nbins = if x_hi > x_lo {
        ((x_hi - x_lo) / BIN_MM).ceil() as usize + 1
    } else {
        1
    };
    let bin_of = |xs: f64| (((xs - x_lo) / BIN_MM).floor().max(0.0) as usize).min(nbins - 1);
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); nbins];
    for (i, p) in proj.iter().enumerate() {
        let lo = p.iter().map(|q| q.0).fold(f64::INFINITY, f64::min);
        let hi = p.iter().map(|q| q.0).fold(f64::NEG_INFINITY, f64::max);
        for b in bins.iter_mut().take(bin_of(hi) + 1).skip(bin_of(lo)) {
            b.push(i as u32);
        }
    }
    let covered = |xs: f64, scratch: &mut Vec<(f64, f64)>| {
        scratch.clear();
        if xs < x_lo || xs > x_hi {
            return;
        }
        for &ti in &bins[bin_of(xs)] {
            let p = &proj[ti as usize];
            let (lo, hi) = (
                p.iter().map(|q| q.0).fold(f64::INFINITY, f64::min),
                p.iter().map(|q| q.0).fold(f64::NEG_INFINITY, f64::max),
            );
            if xs < lo || xs > hi {
                continue;
            }
            let mut ymin = f64::INFINITY;
            let mut ymax = f64::NEG_INFINITY;
            for k in 0..3 {
                let (a, b) = (p[k], p[(k + 1) % 3]);
                if (a.0 - xs) * (b.0 - xs) <= 0.0 {
                    let y = if (b.0 - a.0).abs() < 1e-15 {
                        a.1.min(b.1)
                    } else {
                        a.1 + (b.1 - a.1) * (xs - a.0) / (b.0 - a.0)
                    };
                    let y2 = if (b.0 - a.0).abs() < 1e-15 {
                        a.1.max(b.1)
                    } else {
                        y
                    };
                    ymin = ymin.min(y);
                    ymax = ymax.max(y2);
                }
            }
            if ymin <= ymax {
                scratch.push((ymin, ymax));
            }
        }
    };
    // The uncovered interval at scan line xs that overlaps (or contains) `want`.
    let gap_at = |xs: f64, want: (f64, f64), scratch: &mut Vec<(f64, f64)>| -> Option<(f64, f64)> {
        covered(xs, scratch);
        scratch.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Merge and look at the holes between merged intervals.
        let mut best: Option<(f64, f64)> = None;
        let mut reach = f64::NEG_INFINITY;
        for &(lo, hi) in scratch.iter() {
            if lo > reach && reach > f64::NEG_INFINITY {
                let hole = (reach, lo);
                if hole.0 < want.1 && hole.1 > want.0 {
                    best = Some(match best {
                        None => hole,
                        Some(b) => {
                            if hole.1 - hole.0 > b.1 - b.0 {
                                hole
                            } else {
                                b
                            }
                        }
                    });
                }
            }
            reach = reach.max(hi);
        }
        best
    };
    let Some(g0) = gap_at(cx, (cy, cy), scratch) else {
        return Opening::default();
    };
    let mut area = 0.0;
    let mut h_lo = g0.0;
    let mut h_hi = g0.1;
    let mut extent = [0.0f64; 2];
    for (side, dir) in [-1.0f64, 1.0].into_iter().enumerate() {
        let mut prev = g0;
        let mut k = 1usize;
        loop {
            let xs = cx + dir * SCAN_MM * k as f64;
            match gap_at(xs, prev, scratch) {
                Some(g) => {
                    area += 0.5 * ((prev.1 - prev.0) + (g.1 - g.0)) * SCAN_MM;
                    h_lo = h_lo.min(g.0);
                    h_hi = h_hi.max(g.1);
                    prev = g;
                    k += 1;
                    if k > 200_000 {
                        break;
                    }
                }
                None => {
                    // The opening closes within the last interval: a tapering tip.
                    let tip = 0.5 * SCAN_MM;
                    area += 0.5 * (prev.1 - prev.0) * tip;
                    extent[side] = SCAN_MM * (k - 1) as f64 + tip;
                    break;
                }
            }
        }
    }
    Opening {
        width_mm: extent[0] + extent[1],
        height_mm: h_hi - h_lo,
        area_mm2: area,
    }
}

/// Computes [`LipMetrics`] of a face: the lip node sets, the exterior triangles and the rest
/// reference.
#[derive(Debug, Clone)]
pub struct LipMetricsCalculator {
    upper_lip: Vec<usize>,
    lower_lip: Vec<usize>,
    centre_pairs: Vec<(usize, usize)>,
    triangles: Vec<[usize; 3]>,
    rest_upper_z: f64,
    rest_lower_z: f64,
}

fn max_z(x: &[Vec3], set: &[usize]) -> f64 {
    set.iter()
        .map(|&n| x[n].z)
        .fold(f64::NEG_INFINITY, f64::max)
}

impl LipMetricsCalculator {
    /// `quads`: the exterior faces; `centre_pairs`: (upper, lower) margin node pairs whose
    /// midpoints define the mouth centre; `rest`: rest positions.
    pub fn new(
        rest: &[Vec3],
        upper_lip: Vec<usize>,
        lower_lip: Vec<usize>,
        centre_pairs: Vec<(usize, usize)>,
        quads: &[[usize; 4]],
    ) -> Self {
        let triangles = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        Self {
            rest_upper_z: max_z(rest, &upper_lip),
            rest_lower_z: max_z(rest, &lower_lip),
            upper_lip,
            lower_lip,
            centre_pairs,
            triangles,
        }
    }

    /// The mouth centre at positions `x`.
    pub fn centre(&self, x: &[Vec3]) -> Vec3 {
        let n = self.centre_pairs.len().max(1) as f64;
        self.centre_pairs
            .iter()
            .map(|&(u, l)| 0.5 * (x[u] + x[l]))
            .sum::<Vec3>()
            / n
    }

    /// Metrics at positions `x` (m). `jaw_opening_mm` is left 0; the caller sets it.
    pub fn compute(&self, x: &[Vec3]) -> LipMetrics {
        let o = frontal_opening(x, &self.triangles, self.centre(x), &mut Vec::new());
        LipMetrics {
            upper_protrusion_mm: (max_z(x, &self.upper_lip) - self.rest_upper_z) * 1e3,
            lower_protrusion_mm: (max_z(x, &self.lower_lip) - self.rest_lower_z) * 1e3,
            opening_width_mm: o.width_mm,
            opening_height_mm: o.height_mm,
            opening_area_mm2: o.area_mm2,
            closed: o.area_mm2 == 0.0,
            jaw_opening_mm: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A planar sheet of quads in z = 0 with an elliptic hole (semi-axes a, b mm), built as a polar
    /// grid between the ellipse and an outer ellipse.
    fn sheet_with_hole(a: f64, b: f64) -> (Vec<Vec3>, Vec<[usize; 4]>) {
        let (nt, nr) = (720, 6);
        let mut x = Vec::new();
        for r in 0..=nr {
            let s = 1.0 + 1.5 * r as f64 / nr as f64;
            for t in 0..nt {
                let th = 2.0 * std::f64::consts::PI * t as f64 / nt as f64;
                x.push(Vec3::new(s * a * th.cos(), s * b * th.sin(), 0.0) * 1e-3);
            }
        }
        let mut q = Vec::new();
        for r in 0..nr {
            for t in 0..nt {
                let t1 = (t + 1) % nt;
                q.push([r * nt + t, r * nt + t1, (r + 1) * nt + t1, (r + 1) * nt + t]);
            }
        }
        (x, q)
    }

    fn tris(q: &[[usize; 4]]) -> Vec<[usize; 3]> {
        q.iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect()
    }

    #[test]
    fn elliptic_opening_is_measured_exactly() {
        for (a, b) in [(10.0, 3.0), (7.0, 2.5), (13.0, 5.0)] {
            let (x, q) = sheet_with_hole(a, b);
            let o = frontal_opening(&x, &tris(&q), Vec3::zeros(), &mut Vec::new());
            let area = std::f64::consts::PI * a * b;
            assert!(
                (o.width_mm - 2.0 * a).abs() < 0.1,
                "W {} vs {}",
                o.width_mm,
                2.0 * a
            );
            assert!(
                (o.height_mm - 2.0 * b).abs() < 0.1,
                "H {} vs {}",
                o.height_mm,
                2.0 * b
            );
            assert!(
                (o.area_mm2 - area).abs() < 1.0,
                "A {} vs {area}",
                o.area_mm2
            );
        }
    }

    #[test]
    fn touching_lips_give_zero() {
        // Two rectangles (upper and lower lip) sharing an edge: no opening.
        let x = vec![
            Vec3::new(-0.02, 0.0, 0.0),
            Vec3::new(0.02, 0.0, 0.0),
            Vec3::new(0.02, 0.01, 0.0),
            Vec3::new(-0.02, 0.01, 0.0),
            Vec3::new(-0.02, -0.01, 0.0),
            Vec3::new(0.02, -0.01, 0.0),
        ];
        let q = [[0, 1, 2, 3], [4, 5, 1, 0]];
        let o = frontal_opening(&x, &tris(&q), Vec3::zeros(), &mut Vec::new());
        assert_eq!(o, Opening::default());
    }

    #[test]
    fn rigid_translation_gives_exact_protrusion() {
        let (x, q) = sheet_with_hole(10.0, 3.0);
        let upper: Vec<usize> = (0..x.len()).filter(|&i| x[i].y > 0.0).collect();
        let lower: Vec<usize> = (0..x.len()).filter(|&i| x[i].y < 0.0).collect();
        let m = LipMetricsCalculator::new(&x, upper, lower, vec![(180, 540)], &q);
        let moved: Vec<Vec3> = x.iter().map(|p| p + Vec3::new(0.0, 0.0, 0.00337)).collect();
        let r = m.compute(&moved);
        assert!((r.upper_protrusion_mm - 3.37).abs() < 1e-9);
        assert!((r.lower_protrusion_mm - 3.37).abs() < 1e-9);
        assert!((r.opening_area_mm2 - std::f64::consts::PI * 30.0).abs() < 1.0);
    }
}
