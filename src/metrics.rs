//! Lip metrics: protrusion of the upper and lower lip and the frontal lip opening.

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
