//! Point–triangle geometry for contact: closest point with its feature, and the signed gap with
//! its exact first and second derivatives with respect to every node involved.
//!
//! The gap of a slave point against a master triangle is the signed distance to the closest
//! point of the triangle. Three regimes, all C¹-continuous with each other:
//! - **face** (the projection falls inside the triangle): `g = n·(x_s − x_a)`, with
//!   `n = (x_b − x_a)×(x_c − x_a)/|…|` the outward unit normal (counter-clockwise winding seen from
//!   outside). A smooth function of all 12 coordinates, differentiated exactly, including the
//!   variation of the normal; the projection's variation drops out because, inside the face, the
//!   closest-point distance *is* the plane distance.
//! - **edge** (projection on an edge x_i–x_j at parameter t): `g = σ|r|`, `r = x_s − x_i − t(x_j − x_i)`,
//!   t the minimiser; its Hessian follows from the value-function rule
//!   `∇²(½|r|²) = BᵀB − w wᵀ/|e|²` (see [`gap_edge`]).
//! - **vertex**: `g = σ|x_s − x_v|`.
//!
//! σ = ±1 is the side, from the angle-weighted pseudo-normal of the feature (Bærentzen & Aanæs
//! 2005), which classifies inside/outside correctly at convex and concave edges and vertices.

use crate::{Mat3, Vec3};

/// Which feature of a triangle a closest point lies on (local vertex numbers 0, 1, 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Feature {
    /// Strictly inside the face.
    Face,
    /// On the edge from local vertex `.0` to local vertex `.1`, at parameter `.2` ∈ (0, 1).
    Edge(u8, u8, f64),
    /// On local vertex `.0`.
    Vertex(u8),
}

/// The closest point of a triangle to a query point.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Closest {
    /// The feature it lies on.
    pub feature: Feature,
    /// Distance (m).
    pub dist: f64,
    /// Barycentric coordinates of the closest point.
    pub bary: [f64; 3],
}

/// Closest point of triangle (a, b, c) to p, by Voronoi regions (Ericson, *Real-Time Collision
/// Detection*, §5.1.5). Exact feature classification is what lets the gap pick the right formula.
pub(crate) fn closest_point_on_triangle(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> Closest {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    let make = |bary: [f64; 3], feature| {
        let q = a * bary[0] + b * bary[1] + c * bary[2];
        Closest {
            feature,
            dist: (p - q).norm(),
            bary,
        }
    };
    if d1 <= 0.0 && d2 <= 0.0 {
        return make([1.0, 0.0, 0.0], Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return make([0.0, 1.0, 0.0], Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let t = d1 / (d1 - d3);
        return make([1.0 - t, t, 0.0], Feature::Edge(0, 1, t));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return make([0.0, 0.0, 1.0], Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let t = d2 / (d2 - d6);
        return make([1.0 - t, 0.0, t], Feature::Edge(0, 2, t));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return make([0.0, 1.0 - t, t], Feature::Edge(1, 2, t));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    make([1.0 - v - w, v, w], Feature::Face)
}

/// The signed gap and its derivatives with respect to up to four nodes (slave first).
#[derive(Debug, Clone, Copy)]
pub(crate) struct GapDerivatives {
    /// Number of nodes involved (2 vertex, 3 edge, 4 face).
    pub n: usize,
    /// Signed gap g (m), negative when penetrating.
    pub g: f64,
    /// ∂g/∂x_k for the involved nodes.
    pub grad: [Vec3; 4],
    /// ∂²g/∂x_k∂x_l (1/m); only the leading n×n blocks are meaningful.
    pub hess: [[Mat3; 4]; 4],
    /// Whether `hess` holds the curvature of g (false when it was left out, see the callers).
    pub has_curvature: bool,
}

fn skew(v: &Vec3) -> Mat3 {
    Mat3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Face regime: `g = n·(x_s − x_a)` and its exact gradient and Hessian in (x_s, x_a, x_b, x_c).
///
/// Derived in the independent variables z = (d, e₁, e₂) = (x_s − x_a, x_b − x_a, x_c − x_a):
/// with c = e₁×e₂, n = c/|c|, P = I − nnᵀ and q = P d/|c|,
/// ∂g/∂d = n, ∂g/∂e₁ = e₂×q, ∂g/∂e₂ = q×e₁; ∂n/∂e₁ = −P[e₂]×/|c|, ∂n/∂e₂ = P[e₁]×/|c|;
/// ∂q/∂d = P/|c|, ∂q/∂e_k = −(n ⊗ ∂g/∂e_k + g ∂n/∂e_k + q ⊗ nᵀ∂c/∂e_k)/|c|;
/// then mapped to node coordinates by the constant linear map z = T y. Returns `None` for a
/// degenerate triangle.
#[allow(clippy::needless_range_loop)] // block-index algebra reads clearer with indices
pub(crate) fn gap_face(s: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> Option<GapDerivatives> {
    let d = s - a;
    let e1 = b - a;
    let e2 = c - a;
    let cv = e1.cross(&e2);
    let cn = cv.norm();
    if cn.is_nan() || cn <= f64::MIN_POSITIVE {
        return None;
    }
    let n = cv / cn;
    let g = n.dot(&d);
    let p = Mat3::identity() - n * n.transpose();
    let q = (d - n * g) / cn;
    let gz = [n, e2.cross(&q), q.cross(&e1)];
    // ∂c/∂e_k and ∂n/∂e_k.
    let dc = [-skew(&e2), skew(&e1)];
    let dn = [p * dc[0] / cn, p * dc[1] / cn];
    // ∂q/∂z_j, j = d, e1, e2.
    let dq = [
        p / cn,
        -(n * gz[1].transpose() + dn[0] * g + q * (n.transpose() * dc[0])) / cn,
        -(n * gz[2].transpose() + dn[1] * g + q * (n.transpose() * dc[1])) / cn,
    ];
    let sk_e1 = skew(&e1);
    let sk_e2 = skew(&e2);
    let sk_q = skew(&q);
    let mut hz = [[Mat3::zeros(); 3]; 3];
    // Row d: ∂n/∂z.
    hz[0][1] = dn[0];
    hz[0][2] = dn[1];
    // Row e1: ∂(e₂×q)/∂z = [e₂]× ∂q/∂z − [q]× ∂e₂/∂z.
    for j in 0..3 {
        hz[1][j] = sk_e2 * dq[j];
    }
    hz[1][2] -= sk_q;
    // Row e2: ∂(q×e₁)/∂z = −[e₁]× ∂q/∂z + [q]× ∂e₁/∂z.
    for j in 0..3 {
        hz[2][j] = -(sk_e1 * dq[j]);
    }
    hz[2][1] += sk_q;
    // z = T y with y = (s, a, b, c): d = s − a, e1 = b − a, e2 = c − a.
    const T: [[f64; 4]; 3] = [
        [1.0, -1.0, 0.0, 0.0],
        [0.0, -1.0, 1.0, 0.0],
        [0.0, -1.0, 0.0, 1.0],
    ];
    let mut grad = [Vec3::zeros(); 4];
    let mut hess = [[Mat3::zeros(); 4]; 4];
    for (i, gi) in grad.iter_mut().enumerate() {
        for (pz, row) in T.iter().enumerate() {
            if row[i] != 0.0 {
                *gi += gz[pz] * row[i];
            }
        }
    }
    for i in 0..4 {
        for j in 0..4 {
            let mut h = Mat3::zeros();
            for pz in 0..3 {
                let tpi = T[pz][i];
                if tpi == 0.0 {
                    continue;
                }
                for qz in 0..3 {
                    let tqj = T[qz][j];
                    if tqj != 0.0 {
                        h += hz[pz][qz] * (tpi * tqj);
                    }
                }
            }
            // The exact Hessian is symmetric; symmetrise to remove round-off asymmetry.
            hess[i][j] = h;
        }
    }
    for i in 0..4 {
        for j in i..4 {
            let m = (hess[i][j] + hess[j][i].transpose()) * 0.5;
            hess[i][j] = m;
            hess[j][i] = m.transpose();
        }
    }
    Some(GapDerivatives {
        n: 4,
        g,
        grad,
        hess,
        has_curvature: true,
    })
}

/// Edge or vertex regime: `g = σ|r|` with `r = x_s − Σ_k b_k x_k` the vector from the closest
/// point. `coef` holds the coefficients of r in the involved nodes (1, −(1−t), −t for an edge;
/// 1, −1 for a vertex), `edge` the edge vector x_j − x_i for an edge. `pseudo_normal` gives σ and
/// the direction used when |r| = 0.
///
/// Hessian of V = ½|r|²: for a vertex BᵀB; for an edge, t is a minimiser, so
/// ∇²V = BᵀB − w wᵀ/|e|² with w = Bᵀe + (0, −r, r) (value-function rule). Then
/// ∇|r| = ∇V/|r| and ∇²|r| = (∇²V − ∇|r|∇|r|ᵀ)/|r|. `with_curvature = false` leaves ∇²g at zero.
#[allow(clippy::needless_range_loop)] // block-index algebra reads clearer with indices
pub(crate) fn gap_feature(
    r: &Vec3,
    coef: &[f64],
    edge: Option<&Vec3>,
    pseudo_normal: &Vec3,
    with_curvature: bool,
) -> GapDerivatives {
    let n = coef.len();
    let len = r.norm();
    let sigma = if r.dot(pseudo_normal) <= 0.0 {
        -1.0
    } else {
        1.0
    };
    // Below this length the direction of r is noise; fall back to the pseudo-normal.
    let tiny = 1e-12;
    let (dir, curv) = if len > tiny {
        (r / len, with_curvature)
    } else {
        (pseudo_normal.normalize(), false)
    };
    let mut grad = [Vec3::zeros(); 4];
    for k in 0..n {
        grad[k] = dir * (sigma * coef[k]);
    }
    let mut hess = [[Mat3::zeros(); 4]; 4];
    if curv {
        let proj = (Mat3::identity() - dir * dir.transpose()) / len;
        for k in 0..n {
            for l in 0..n {
                hess[k][l] = proj * (sigma * coef[k] * coef[l]);
            }
        }
        if let Some(e) = edge {
            let e2 = e.norm_squared();
            // w blocks for (s, i, j): e, −(1−t)e − r, −t e + r, with coef = (1, −(1−t), −t).
            let w = [e * coef[0], e * coef[1] - r, e * coef[2] + r];
            for k in 0..3 {
                for l in 0..3 {
                    hess[k][l] -= w[k] * w[l].transpose() * (sigma / (e2 * len));
                }
            }
        }
    }
    GapDerivatives {
        n,
        g: sigma * len,
        grad,
        hess,
        has_curvature: curv,
    }
}

/// The node pairs of a slave node against a point of a master quad: the slave with each quad
/// node, and the quad's nodes with each other ([`crate::fem::ForceContributor::coupling_pairs`]).
pub(crate) fn quad_point_pairs(slave: usize, quad: &[usize; 4], out: &mut Vec<(usize, usize)>) {
    for (j, &v) in quad.iter().enumerate() {
        out.push((slave, v));
        for &u in &quad[j + 1..] {
            out.push((v, u));
        }
    }
}

/// Adds c·∇m and df·∇m∇mᵀ for a measure m of a slave node against the point Σ wⱼ x_j of a
/// master quad with ∂m/∂x_s = a and ∂m/∂x_j = −wⱼ a (a gap or depth along a frozen direction):
/// the gradient and Gauss–Newton Hessian of an energy E(m) with E′ = c, E″ = df.
pub(crate) fn add_quad_point(
    sink: &mut dyn crate::fem::GradientSink,
    slave: usize,
    quad: &[usize; 4],
    w: &[f64; 4],
    a: &Vec3,
    c: f64,
    df: f64,
) {
    let nodes = [slave, quad[0], quad[1], quad[2], quad[3]];
    let g = [1.0, -w[0], -w[1], -w[2], -w[3]];
    let aa: crate::Mat3 = a * a.transpose() * df;
    for p in 0..5 {
        if g[p] == 0.0 {
            continue;
        }
        sink.add_gradient(nodes[p], a * (c * g[p]));
        for q in 0..5 {
            if g[q] != 0.0 {
                sink.add_hessian(nodes[p], nodes[q], &(aa * (g[p] * g[q])));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_regions() {
        let a = Vec3::new(0.0, 0.0, 0.0);
        let b = Vec3::new(1.0, 0.0, 0.0);
        let c = Vec3::new(0.0, 1.0, 0.0);
        let f = closest_point_on_triangle(&Vec3::new(0.2, 0.2, -0.5), &a, &b, &c);
        assert_eq!(f.feature, Feature::Face);
        assert!((f.dist - 0.5).abs() < 1e-14);
        let e = closest_point_on_triangle(&Vec3::new(0.5, -1.0, 0.0), &a, &b, &c);
        assert!(matches!(e.feature, Feature::Edge(0, 1, t) if (t - 0.5).abs() < 1e-14));
        let e = closest_point_on_triangle(&Vec3::new(1.0, 1.0, 0.0), &a, &b, &c);
        assert!(matches!(e.feature, Feature::Edge(1, 2, t) if (t - 0.5).abs() < 1e-14));
        let v = closest_point_on_triangle(&Vec3::new(-1.0, -1.0, 1.0), &a, &b, &c);
        assert_eq!(v.feature, Feature::Vertex(0));
        assert!((v.dist - 3f64.sqrt()).abs() < 1e-14);
    }
}
