//! The articular-eminence path of the condyle.
//!
//! The path is the graph of a cubic in the sagittal plane, parametrised by the condyle's forward
//! travel `s` (m) from its rest position C₀ in the glenoid fossa:
//!
//! C(s) = C₀ + (0, y(s), s),  y(s) = a s + b s² + c s³,
//!
//! with the three coefficients fixed by the three conditions y′(0) = σ₀ (initial slope, the
//! steep posterior slope of the eminence), y′(L) = σ_L (the flatter crest) and y(L) = −D (total
//! descent D over the forward travel L). With the defaults L = 12 mm, D = 5 mm, σ₀ = −0.70,
//! σ_L = −0.17 (MODEL.md) this gives y″ > 0 throughout [0, L]: the slope rises monotonically from
//! −0.70 to −0.17. Because the condyle position is *defined* as C(s), it lies on the path exactly
//! for every s; no constraint force or multiplier is needed. The cubic continues smoothly outside
//! [0, L]; the mandible's joint limits keep s inside.

/// The cubic eminence path (all lengths in m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EminencePath {
    /// Forward travel L of the condyle from the fossa to the crest (m).
    pub length: f64,
    /// Linear coefficient a = y′(0) (dimensionless).
    pub a: f64,
    /// Quadratic coefficient b (1/m).
    pub b: f64,
    /// Cubic coefficient c (1/m²).
    pub c: f64,
}

impl EminencePath {
    /// The cubic with y′(0) = `slope_start`, y′(L) = `slope_end` and y(L) = −`descent`, over the
    /// forward travel `length` = L (lengths in m).
    ///
    /// Solving a L + b L² + c L³ = −D and a + 2 b L + 3 c L² = σ_L with a = σ₀:
    /// c = (σ_L + σ₀ + 2D/L) / L², b = (−D/L − σ₀ − c L²) / L.
    pub fn new(length: f64, descent: f64, slope_start: f64, slope_end: f64) -> Self {
        let l = length;
        let a = slope_start;
        let c = (slope_end + slope_start + 2.0 * descent / l) / (l * l);
        let b = (-descent / l - a - c * l * l) / l;
        Self { length, a, b, c }
    }

    /// Vertical offset y(s) of the condyle from its rest height (m).
    pub fn y(&self, s: f64) -> f64 {
        s * (self.a + s * (self.b + s * self.c))
    }
    /// Slope y′(s).
    pub fn dy(&self, s: f64) -> f64 {
        self.a + s * (2.0 * self.b + 3.0 * self.c * s)
    }
    /// Curvature term y″(s) (1/m).
    pub fn d2y(&self, s: f64) -> f64 {
        2.0 * self.b + 6.0 * self.c * s
    }
    /// y‴ (1/m², constant).
    pub fn d3y(&self) -> f64 {
        6.0 * self.c
    }
}

impl Default for EminencePath {
    /// MODEL.md: 12 mm forward, 5 mm down, slope −0.70 → −0.17.
    fn default() -> Self {
        Self::new(12e-3, 5e-3, -0.70, -0.17)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_path_meets_its_conditions() {
        let p = EminencePath::default();
        assert!((p.y(0.0)).abs() < 1e-15);
        assert!((p.dy(0.0) + 0.70).abs() < 1e-12);
        assert!((p.dy(12e-3) + 0.17).abs() < 1e-12);
        assert!((p.y(12e-3) + 5e-3).abs() < 1e-15);
        // Slope rises monotonically over the path.
        for i in 0..=100 {
            assert!(p.d2y(12e-3 * i as f64 / 100.0) > 0.0);
        }
    }
}
