//! The procedural anatomy's parameters (all lengths in mm), with the reference subject's values as
//! defaults, and their validation.
//!
//! Geometry convention (see [`crate::axes`]): the lip opening is centred at the origin of the
//! frontal plane; the labial face of the upper incisors passes through z = 0 at the midline; the
//! dental arch bends backwards (−z) laterally with radius `arch_radius_mm`.

use std::fmt;

/// Named, documented anatomy parameters in mm.
///
/// **Calibration (session 6).** The defaults of `rest_lip_gap_mm`, `rest_opening_width_mm`,
/// `oo_ring_width_mm`, `oo_ring_bow_mm`, `margin_gap_extent_mm`, `upper_incisor_edge_mm`,
/// `arch_radius_mm`, `upper_lip_height_mm` and `lower_lip_height_mm` are a least-squares fit to
/// the reference study's Tables 1–2 (`scripts/calibrate-anatomy`: compass search over ten free
/// parameters inside anatomical boxes, mesh level 0; `margin_teeth_gap_mm` stayed at 4), with
/// the upper lip leaning forward (`upper_lip_setback_mm` and `upper_alveolar_setback_mm` 2, the
/// lower end of the soft-tissue norm) and the rest gap raised from the fit's 3.7 to 4.15 mm so
/// that upper 3 + lower 2 keeps its rounding area. At mesh level 1 it holds 8 of the 13
/// findings of experiments 1–2 (5 before) and all of experiment 3, and lowers most RMS errors
/// (docs/paper-agreement.md, "Least-squares calibration of the free anatomy"). The subject's measured dimensions
/// (mouth width, lip thicknesses, overbite, overjet, tissue thickness) keep their values. The
/// values before it: gap 4, opening width 30, ring width 4, bow 2, extent 8, incisor edge −1.5,
/// arch radius 45, lip heights 17 and 17, setbacks 0.
///
/// **Recalibration (session 8)**, after the marginal ring's lip-line fibres
/// (`oo_lip_line_rings`) and the new mouth centre had moved the optimum: the same compass
/// search at mesh level 1 (the default level, so no level transfer), over the ten parameters
/// plus `upper_lip_setback_mm` [0, 4], with `restOpeningWidth` in [12, 40] and 30 per failing
/// finding in the cost (`scripts/calibrate-anatomy --level 1 --iterations 3 --findings-weight
/// 30 --param …`: 61 evaluations, about 20 minutes on two cores). Cost 354 → 297, the same
/// findings; it moved `rest_lip_gap_mm` 4.15 → 3.85, `rest_opening_width_mm` 22 → 19.2,
/// `margin_gap_extent_mm` 8.8 → 6.4, `upper_incisor_edge_mm` −1.8 → −2.4, `arch_radius_mm`
/// 52.5 → 57.5, `lower_lip_height_mm` 18.5 → 19 and `upper_lip_setback_mm` 2 → 1.6 (the
/// alveolar setback stays 2). docs/paper-agreement.md, "Least-squares calibration of the free anatomy".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnatomyParams {
    /// Mouth width, corner to corner, measured along the dental arch (reference ≈ 52).
    pub mouth_width_mm: f64,
    /// Vertical gap between the lips at the midline at rest (lips slightly apart). Default 3.85
    /// since session 8 (the level-1 refit, see the type's documentation); 4.15 in session 6 (the
    /// least-squares fit's 3.7 raised so that upper 3 + lower 2 kept its rounding area); 4 before, at the upper end of the normal
    /// resting interlabial gap, calibrated together with `rest_opening_width_mm` (see there).
    pub rest_lip_gap_mm: f64,
    /// Upper lip height: lip opening to nose base (reference 15–20).
    pub upper_lip_height_mm: f64,
    /// Lower lip height: lip opening to the chin groove.
    pub lower_lip_height_mm: f64,
    /// Upper lip thickness front to back (reference ≈ 11).
    pub upper_lip_thickness_mm: f64,
    /// Lower lip thickness front to back (reference ≈ 13).
    pub lower_lip_thickness_mm: f64,
    /// Soft-tissue thickness over the bone away from the lips (reference ≈ 10, range 5–19).
    pub tissue_thickness_mm: f64,
    /// Radius of curvature of the dental arch in the transverse plane.
    pub arch_radius_mm: f64,
    /// Height of the upper incisor edge relative to the lip opening (negative: below it).
    pub upper_incisor_edge_mm: f64,
    /// Vertical overlap of the incisors (reference ≈ 3.4).
    pub overbite_mm: f64,
    /// Horizontal distance from the upper to the lower incisor labial face (reference ≈ 5).
    pub overjet_mm: f64,
    /// Radial width of one orbicularis-oris ring (four rings per lip half).
    pub oo_ring_width_mm: f64,
    /// Half-width of the modelled face patch (lateral extent to the fixed rim).
    pub face_half_width_mm: f64,
    /// Height of the patch above the lip opening (to the fixed rim below the nose).
    pub face_top_mm: f64,
    /// Depth of the patch below the lip opening (to the rim under the chin).
    pub face_bottom_mm: f64,
    /// Width of the rest lip opening along the arch, centred on the midline: the lips are apart
    /// (a lens of height `rest_lip_gap_mm` at the midline) only over this width and touch from
    /// its ends out to the mouth corners, as real lips at rest do. At most `mouth_width_mm`;
    /// equal to it, the lens spans the whole mouth (the model before this parameter: rest
    /// W ≈ 49 mm).
    ///
    /// Calibration (superseded in session 6, see the type's documentation): the then default
    /// 30 mm (about 60 % of the mouth width) with a 4 mm midline gap was
    /// chosen by a screen of experiments 1–2 (docs/paper-agreement.md, "Calibration"): rest widths
    /// 20–52 mm × midline gaps 2–5 mm at mesh level 0, the best two checked at level 1, for the
    /// number of the paper's findings that hold and the RMS distance to its tables. Against the
    /// 52 mm / 2 mm lens it keeps every finding that held, adds the rounding area of upper 3 +
    /// lower 2 (28.6 mm², range 20–30), cuts the W RMS from 24 to 17 mm (experiment 1) and from 15
    /// to 9 mm (experiment 2) and the lip–lip penetration from 0.11 to 0.07 mm; the single-ring
    /// areas get worse (A RMS 28 → 48 mm²: the superficial rings no longer close the lips). 25 mm
    /// fits experiments 1–2 better (W RMS 14 / 2.7 mm) but left 0.19 mm of penetration at 500 ms in
    /// experiment 3's jaw16, over the test's 0.1 mm.
    ///
    /// Re-measured in session 5 on the anatomy of then (bowed rings, margin clearance, the upper
    /// lip still vertical: `upper_lip_setback_mm` and `upper_alveolar_setback_mm` 0; level 1,
    /// `lipjaw reproduce --experiment 1|2|3 --level 1 --anatomy restOpeningWidth=W`): 25 mm keeps
    /// the same findings and the jaw calibration (9.75 / 15.97 / 21.15 mm), penetration is no
    /// longer a problem (jaw16 0.015 mm), and the RMS errors fall but experiment 1's H (Pl / W / A
    /// 1.74 / 16.7 / 34.9 → 1.54 / 14.3 / 27.9; experiment 2 Pl / W 2.53 / 9.0 → 2.10 / 5.7;
    /// experiment 1 H 1.06 → 1.16), but superficial ring 1 no longer closes the lips (S1: A 0 →
    /// 15.6 mm², W 23.8 mm) and the deep layer's growing width rests on a 0.16 mm step; 22 and
    /// 20 mm lose "deep W, H, A grow with ring" (W RMS 12.3 / 10.0 mm). So 30 mm stayed then.
    /// Session 6: 22 mm, from the joint least-squares fit; session 8: 19.2 mm, the level-1 refit
    /// (see the type's documentation).
    pub rest_opening_width_mm: f64,
    /// Depth below the lip opening from which the deep surface of the lower face is attached to
    /// the mandible (the chin); above it the lower lip and the mentalis region are loose tissue
    /// that slides on the lower incisors and gums. Default 21.2 mm since session 9, when the
    /// attachment's edge was put on a node line of every level (`maxilla_attachment_height_mm`
    /// has the reason). It was 17 mm before (it had equalled `lower_lip_height_mm`), but the
    /// attachment then began at the first grid row deeper than 17 mm: 23.4 / 21.2 / 20.1 /
    /// 19.0 mm on levels 0 / 1 / 2 / 3, so the default level used 21.2 mm, which it keeps bit
    /// for bit (at 21 mm, experiment 3's jaw16 fails at 10 ms steps: docs/paper-agreement.md). At 17 mm exactly
    /// (the line snaps to the rings' end, 16.8 mm) the deep attachment reaches under ring 4 and
    /// three of experiment 1's findings fail (docs/paper-agreement.md, "Deep attachments on every level").
    /// Measured: moving it towards the chin (22 or 27 mm) leaves experiment 3's lip opening
    /// unchanged (H 14.7 mm at 10 mm jaw opening, level 1): the lower lip follows the jaw through
    /// the chin skin and the lateral rim, not through the deep attachment. With the patch
    /// extended to the chin as well (`face_bottom_mm` 40–45 with the attachment at 27–43 mm) the
    /// chin tissue is long enough to stretch and the lower lip follows the jaw less (H 15.1 →
    /// 12.4–13.1 mm at 10 mm jaw opening, level 0), but with the jaw at rest the lips then open
    /// more (upper 3 + lower 2 leaves the rounding range) and the deep-largest order of experiment
    /// 1 breaks; not adopted (docs/paper-agreement.md, "Experiment 3: the lower lip follows the jaw"). (Those
    /// openings were the old measure, the change of the incisor distance, under which "10 mm"
    /// lowered the incisors by 18.8 mm.) Re-measured with the jaw opening as the lower incisor's
    /// travel, openers recalibrated for each variant (level 1, 10/16/21 mm): `faceBottom` 40 +
    /// attachment 27 gives H 7.9/11.6/14.9 mm (A 122/219/308 mm²), with `restLipGap` 3.5 as
    /// well H 7.3/10.9/14.3 mm (A 111/208/298), against today's 8.8/13.3/17.2 (146/272/381): the
    /// longer free chin lets the OO's purse string hold the lower lip 1.5–3 mm higher, but the
    /// jaw-at-rest costs above are unchanged, so still not adopted.
    pub mandible_attachment_depth_mm: f64,
    /// Height above the lip opening from which the deep surface of the upper face is attached
    /// to the maxilla: the upper labial vestibule's fornix, where the lip's mucosa turns onto
    /// the alveolar bone. Below it the upper lip slides on the incisors and gums. Anatomy: the
    /// upper central incisor's crown is about 10–11 mm tall and the vestibule about 9–12 mm deep
    /// from the gingival margin, so with the incisal edge 2.4 mm below the opening the fornix
    /// lies about 15–21 mm above it. Default 20.9 mm: the edge the default level used before
    /// this parameter (session 9), when the attachment began at the first grid row above
    /// `upper_lip_height_mm` (20.9 mm at levels 0, 1 and 3, 22.3 at level 2); both attachment
    /// edges now lie on a node line at every level, and level 1 is unchanged bit for bit
    /// (docs/paper-agreement.md, "Deep attachments on every level").
    pub maxilla_attachment_height_mm: f64,
    /// Exponent p of the canonical OO fibre loop, the superellipse |u/a|^p + |v/b|^p = 1 through
    /// the middle of the rings (dimensionless; not a length). 2 is an ellipse, whose fibres curve
    /// along the whole lip (a purse string: tension × curvature pulls the lips towards the
    /// opening); larger values square the loop off like the rectangular ring bands, with the
    /// curvature concentrated at the mouth corners. Default 4.
    ///
    /// Measured (docs/paper-agreement.md, "Experiment 3: the lower lip follows the jaw"): the purse string is real
    /// but weak against the jaw. At 2 the lips close more with the jaw at rest (upper 3 + lower 2:
    /// A 28 → 10 mm², out of the rounding range; the deep-largest order of experiment 1 breaks)
    /// while experiment 3's opening height falls by only 1.5 mm (15.1 → 13.7 mm at 10 mm jaw
    /// opening, level 0); at 3 (level 1) H falls by 0.4 mm and the deep-largest order still
    /// breaks (ring 2: M 69.5 < S 70.8 mm²). Not adopted: the default stays 4.
    pub oo_loop_exponent: f64,
    /// How many marginal OO rings (0–4, a whole number; dimensionless) have fibres that follow
    /// the lip line instead of the canonical loop: between the mouth corners, the fibres of
    /// those rings' elements run along the element's own rows as built (the rest opening's
    /// lens, the bow, the arch); the outer rings and the corners keep the canonical loop's rule
    /// (MODEL.md, [`crate::face::fibre_directions`]). 0 is that rule everywhere. Default 1: the marginal
    /// ring, the pars marginalis, which runs along the vermilion. Why: the canonical loop (a
    /// superellipse through rings 2–3) leaves the ring-1 fibres nearly horizontal where the
    /// margin curves down to the rest opening's ends (up to 15.5° off the margin at level 1),
    /// so once the margins have flattened their tension has no closing component and
    /// superficial ring 1 left a 1 mm slit (W 20.3 mm); along the lip line it closes the lips
    /// with lip–lip contact, as in the paper (session 7's closure study: `lipjaw reproduce
    /// --experiment 1 --anatomy ooLipLineRings=0|1`). Every ring (4) closes superficial ring 1
    /// too and keeps the same findings but moves experiment 2 further from the paper.
    pub oo_lip_line_rings: f64,
    /// How many ring widths (0–4; dimensionless) the rest opening's lens shape is carried
    /// unchanged away from the opening before it fades out over two ring widths: 0 (the
    /// default, the model since session 4) lets the rows above and below the lens flatten
    /// within rings 1–2, so that ring 2 is pinched where the lens is tallest (3.2 mm against its
    /// 4.2 mm width at the midline, level 1); from 1 on the inner rings are uniform bands
    /// concentric with the opening. Library and CLI only (not an FMU variable), for screens.
    pub rest_lens_hold_rings: f64,
    /// Frontal-plane bow of the OO rings (mm): the grid rows above the lip opening arch upwards
    /// and those below it downwards by this much at the midline, falling as (1 − (2u/mouth
    /// width)²)² to zero at the mouth corners; the bow is reached over the first ring (the
    /// margin itself, and so the rest opening, stays as it is) and kept out to the rim. The
    /// fibres follow the bowed rows. A curved band under tension T presses towards its centre of
    /// curvature with T·κ, so bowed rings press the lips towards the opening, which straight
    /// bands along a straight slit cannot (docs/paper-agreement.md, "Experiment 1: why a single ring does not
    /// close the lips").
    ///
    /// Calibration: the default 2 mm, with `margin_teeth_gap_mm` 4, was chosen by a screen of
    /// experiments 1–3 (docs/paper-agreement.md, "Experiment 1: why a single ring does not close the lips"): bow
    /// 0–6 mm × clearance 0–4 mm at mesh level 0, the leads checked at level 1, for the number of
    /// the paper's findings that hold. At level 1 it adds the deep rings' growing opening (T1
    /// "deep W, H, A grow with ring") and closes the lips completely with superficial ring 1,
    /// losing none; the bow alone closes every ring and every all-layer case (6 mm: S1 closed,
    /// experiment 2 shut), so it is kept small. 0 gives the straight rows of the model before.
    /// Session 6's least-squares fit set 2.4 mm; on that anatomy superficial ring 1 no longer
    /// closes the lips (A 16 mm² at level 1).
    pub oo_ring_bow_mm: f64,
    /// Clearance between the lip margin's deep surface and the teeth at rest (mm): the deep
    /// surface stands this far in front of the incisors on the slit, falling linearly to zero
    /// two OO rings away (and over the last ring width before the mouth corners), while the skin
    /// keeps its place (the margin is thinner by as much). The margin is then not backed by the
    /// teeth and can roll back before it touches them: the deep rings then evert the margin and
    /// open the mouth more the further out they lie. Default 4 (calibrated with
    /// `oo_ring_bow_mm`, see there); 0 gives the lips of the model before, resting on the teeth
    /// up to the margin.
    pub margin_teeth_gap_mm: f64,
    /// Thinning of the lips towards the margin (mm): the skin surface steps back by this much on
    /// the slit, falling linearly to zero two OO rings away, with the same weight as
    /// `margin_teeth_gap_mm` (the lip never gets thinner than 2 mm). Default 0 (no taper).
    ///
    /// Measured, not adopted: 4–6 mm make one more finding hold at level 1 (middle-layer
    /// protrusion grows with ring) only by a 0.01 mm margin (Pu M1 0.42, M2 0.43 mm), because the
    /// thinner margin moves the rest lip's most anterior point up the lip and every protrusion
    /// shrinks (experiment 2 Pu/Pl RMS 0.9/3.0 → 2.4/5.1 mm).
    pub lip_margin_taper_mm: f64,
    /// Recession of the upper incisors' labial face and of the maxilla above them at the nose
    /// base (mm): real upper incisors are proclined and the alveolar process recedes towards the
    /// A point, so the surface the upper lip rests on slopes backwards as it rises instead of
    /// being a vertical cylinder. The teeth surface ([`crate::contact::TeethProfile`]) and the
    /// deep surface of the face above the upper incisal edge step back by this much at v =
    /// `upper_lip_height_mm`, linearly in height from the edge (a C¹ ramp over the first 3 mm
    /// above it) and on beyond; the lower incisors and the jaw's incisor points are unchanged.
    /// The skin is set back by `upper_lip_setback_mm` independently (equal values tilt the upper
    /// lip without changing its thickness; 2 and 2 lean the whole upper lip forward by about 7°,
    /// keeping its 11 mm thickness). Default 2 since session 6 (see `upper_lip_setback_mm`); 0
    /// is the vertical labial face.
    ///
    /// Calibration: see `upper_lip_setback_mm`; on its own (with the skin set back 2 mm) 2–4 mm
    /// changed no finding and kept the teeth contact within 0.1 mm (level 0), 3 mm lowered the
    /// jaw openings by 0.3 mm (9.5/15.6/20.9 mm at level 1), 2 mm by 0.1 mm.
    pub upper_alveolar_setback_mm: f64,
    /// Recession of the upper lip's skin at the nose base behind the vermilion (mm): in profile
    /// the upper lip leans forward, its most anterior point (labrale superius) lies in front of
    /// the subnasale (by 3.3–3.7 ± 1.2–1.7 mm to a true vertical through subnasale in Arnett's
    /// soft-tissue cephalometric norms). The skin above the upper incisal edge steps back by
    /// this much at v = `upper_lip_height_mm`, with the ramp of `upper_alveolar_setback_mm`;
    /// the lip stays at least 2 mm thick. Without it the upper lip's skin is a vertical
    /// surface 17 mm tall and its "most anterior point" is wherever the lip bulges most: in
    /// experiment 1 the upper-lip protrusion of rings 1–2 was a 0.2–0.6 mm bulge 12–16 mm above
    /// the margin while the margin itself rolled back by up to 1.3 mm (deep ring 1), so the
    /// protrusion did not grow with ring. With the lip leaning forward the protrusion is that of
    /// the vermilion, as in a profile photograph or the reference's lip-point measure.
    ///
    /// Default 1.6 since the session-8 refit (the type's documentation); `upper_alveolar_setback_mm`
    /// stays 2. Default 2 in session 6 (with `upper_alveolar_setback_mm` 2), together with the
    /// least-squares fit of the other free parameters (see the type's documentation): on that
    /// anatomy the fast ramp below completes (U3L2 0 → 0.5 in 100 ms: OK at levels 0 and 1, 3
    /// and 6 sub-steps). The history:
    ///
    /// Measured, not adopted then (default 0, the vertical lip): a screen of experiments 1–3 (docs/paper-agreement.md,
    /// "Experiment 1: the upper lip's profile"; skin setback 0–4 mm × alveolar setback 0–6 mm at
    /// mesh level 0, the leads checked at level 1) found 2 mm (with `upper_alveolar_setback_mm`
    /// 2; the lower end of the norm) best. At level 1 it adds "protrusion grows with ring" in the deep and the
    /// middle layer (Pu D −0.67/−0.28/1.64/2.21 mm: ring 1 rolls the vermilion back, ring 2
    /// still pulls the whole lip back a little), loses none, experiment 3 keeps 4/4 and its jaw
    /// calibration; the same seven findings hold at level 1 for 1.75–2.5 mm (with 2 mm alveolar
    /// setback) and for 1–3 mm of alveolar setback (with 2 mm). At level 0 1–1.5 mm is too
    /// little (the ring-2 lip point still ties with ring 1); from 3 mm on (the norm's mean is
    /// 3.5) upper 3 + lower 2 opens past the rounding range (A 30–37 mm²). The deep and middle
    /// rings 1–2 move the vermilion back (Pu −0.67 to −0.06 mm) where the paper's protrude it.
    /// Not adopted because the leaning lip makes fast inputs much harsher: U3L2 ramped to 0.5 in
    /// 100 ms (the stability report's control case) inverts an element at 40 ms at level 0 and
    /// reaches |J − 1| = 0.128 with 21 halvings at level 1 (0.020 and 0.014 on the vertical lip),
    /// and 20 ms steps with one contact augmentation move jaw16's Pu by 1.2 mm at level 1. The
    /// inversion is a snap-through: the upper deep ring-1 element over the margin's clearance
    /// jumps 4 mm forward within one 5 ms step (Pu 0.33 → 4.93 mm at 30–35 ms), which a linearly
    /// implicit step overshoots; full Newton follows it through smaller snaps with halvings.
    pub upper_lip_setback_mm: f64,
    /// Recession of the lower lip's skin at the chin groove behind the lower vermilion (mm):
    /// the labiomental fold lies behind the lower lip's most anterior point. The skin below the
    /// slit steps back by this much at v = −`lower_lip_height_mm` (a C¹ ramp from the slit, full
    /// slope from 3 mm below it). Default 0 (a vertical lower lip, the model before).
    ///
    /// Measured, not adopted (level 0, with the upper lip set back 2 mm): 1–2 mm raise the
    /// lower-lip protrusion of rings 2–4 (experiment 2 Pl RMS 2.6 → 2.3 mm) but ring 1 then
    /// rolls the lower vermilion back (Pl M1/S1 −0.3 to −1.1 mm) and upper 3 + lower 2 leaves
    /// the rounding range at 2 mm (A 31.7 mm²).
    pub lower_lip_setback_mm: f64,
    /// Height of the margin region (mm of grid height from the slit) over which
    /// `margin_teeth_gap_mm` and `lip_margin_taper_mm` fall linearly to zero. Default 6.4 since
    /// the session-8 refit, 8.8 after the session-6 fit; before it 8 (two rings of the then 4 mm width, the model before; until
    /// this parameter the extent was always two ring widths).
    ///
    /// Measured, not adopted: at 4 mm (the clearance under ring 1 only) the deep ring 2 no
    /// longer slides back into the clearance and protrudes the upper lip (level 0: Pu D2 −0.07
    /// → +0.13 mm; with the lips set back 2 mm and `oo_ring_bow_mm` 2.5, D 0.38/0.52/1.96/2.50
    /// mm at level 1, exp. 1 Pu/Pl RMS 0.89/1.50 mm), but the superficial ring 1 then no
    /// longer closes the lips (A 18–28 mm²), the single-ring widths grow (W RMS 17 → 20 mm),
    /// upper 3 + lower 2 leaves the rounding range (31.4 mm²), and with the lips set back
    /// 1.5 mm instead the findings hang on margins of 0.03 mm (Pu D1 0.46 against D2 0.49) and
    /// 0.6 mm² (upper 3 + lower 2 at 29.4 mm²).
    pub margin_gap_extent_mm: f64,
}

impl Default for AnatomyParams {
    fn default() -> Self {
        Self {
            mouth_width_mm: 52.0,
            rest_lip_gap_mm: 3.85,
            upper_lip_height_mm: 20.0,
            lower_lip_height_mm: 19.0,
            upper_lip_thickness_mm: 11.0,
            lower_lip_thickness_mm: 13.0,
            tissue_thickness_mm: 10.0,
            arch_radius_mm: 57.5,
            upper_incisor_edge_mm: -2.4,
            overbite_mm: 3.4,
            overjet_mm: 5.0,
            oo_ring_width_mm: 4.2,
            face_half_width_mm: 65.0,
            face_top_mm: 25.0,
            face_bottom_mm: 30.0,
            rest_opening_width_mm: 19.2,
            mandible_attachment_depth_mm: 21.2,
            maxilla_attachment_height_mm: 20.9,
            oo_loop_exponent: 4.0,
            oo_lip_line_rings: 1.0,
            rest_lens_hold_rings: 0.0,
            oo_ring_bow_mm: 2.4,
            margin_teeth_gap_mm: 4.0,
            lip_margin_taper_mm: 0.0,
            upper_alveolar_setback_mm: 2.0,
            upper_lip_setback_mm: 1.6,
            lower_lip_setback_mm: 0.0,
            margin_gap_extent_mm: 6.4,
        }
    }
}

/// A parameter outside its admissible range.
#[derive(Debug, Clone, PartialEq)]
pub struct AnatomyError {
    /// The offending parameter's name (as in the FMU: `anatomy.<name>`); empty when no single
    /// parameter is to blame (the combination builds a broken mesh).
    pub parameter: &'static str,
    /// Its value.
    pub value: f64,
    /// What was expected.
    pub expected: String,
}

impl fmt::Display for AnatomyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.parameter.is_empty() {
            // No single parameter: the combination (e.g. the mesh it builds) is refused.
            return write!(f, "the anatomy is invalid: expected {}", self.expected);
        }
        write!(
            f,
            "anatomy parameter {} = {} is invalid: expected {}",
            self.parameter, self.value, self.expected
        )
    }
}

impl std::error::Error for AnatomyError {}

/// Reads one parameter.
pub type AnatomyGetter = fn(&AnatomyParams) -> f64;

/// Radius of the lower incisors' rounded incisal edge, half the crown's labio-lingual thickness
/// near the edge (mm): a lower central incisor is about 6 mm thick at the cervix and tapers to
/// 1–2 mm in its incisal third. The lips' lower-teeth surface and the mandible's incisal stop
/// both use it.
pub const LOWER_INCISAL_RADIUS_MM: f64 = 1.0;

/// Labio-lingual thickness of the upper incisors' incisal edge (mm), capped at half the overjet
/// so that the lower incisors' labial face stays behind it: where the upper incisors' lingual
/// face, which guides a protruding jaw, begins ([`crate::jaw::Mandible`]'s incisal stop).
pub const UPPER_INCISAL_EDGE_THICKNESS_MM: f64 = 1.0;

/// Admissible range of each parameter: (name, getter, min, max). The FMU declares the same
/// bounds as min/max of its variables.
pub const ANATOMY_RANGES: &[(&str, AnatomyGetter, f64, f64)] = &[
    ("mouthWidth", |a| a.mouth_width_mm, 35.0, 70.0),
    ("restLipGap", |a| a.rest_lip_gap_mm, 0.5, 8.0),
    ("upperLipHeight", |a| a.upper_lip_height_mm, 12.0, 25.0),
    ("lowerLipHeight", |a| a.lower_lip_height_mm, 12.0, 25.0),
    ("upperLipThickness", |a| a.upper_lip_thickness_mm, 6.0, 19.0),
    ("lowerLipThickness", |a| a.lower_lip_thickness_mm, 6.0, 19.0),
    ("tissueThickness", |a| a.tissue_thickness_mm, 5.0, 19.0),
    ("archRadius", |a| a.arch_radius_mm, 35.0, 80.0),
    ("upperIncisorEdge", |a| a.upper_incisor_edge_mm, -6.0, 2.0),
    ("overbite", |a| a.overbite_mm, 0.0, 6.0),
    ("overjet", |a| a.overjet_mm, 1.0, 9.0),
    ("ooRingWidth", |a| a.oo_ring_width_mm, 2.5, 6.0),
    ("faceHalfWidth", |a| a.face_half_width_mm, 40.0, 70.0),
    ("faceTop", |a| a.face_top_mm, 20.0, 40.0),
    ("faceBottom", |a| a.face_bottom_mm, 20.0, 45.0),
    ("restOpeningWidth", |a| a.rest_opening_width_mm, 4.0, 70.0),
    (
        "mandibleAttachmentDepth",
        |a| a.mandible_attachment_depth_mm,
        8.0,
        43.0,
    ),
    ("ooRingBow", |a| a.oo_ring_bow_mm, 0.0, 10.0),
    ("marginTeethGap", |a| a.margin_teeth_gap_mm, 0.0, 6.0),
    ("lipMarginTaper", |a| a.lip_margin_taper_mm, 0.0, 6.0),
    (
        "upperAlveolarSetback",
        |a| a.upper_alveolar_setback_mm,
        0.0,
        10.0,
    ),
    ("upperLipSetback", |a| a.upper_lip_setback_mm, 0.0, 8.0),
    ("lowerLipSetback", |a| a.lower_lip_setback_mm, 0.0, 8.0),
    ("marginGapExtent", |a| a.margin_gap_extent_mm, 2.0, 16.0),
    (
        "maxillaAttachmentHeight",
        |a| a.maxilla_attachment_height_mm,
        8.0,
        38.0,
    ),
];

/// Admissible range of [`AnatomyParams::oo_loop_exponent`] (dimensionless, so not in
/// [`ANATOMY_RANGES`], whose entries are lengths in mm).
pub const OO_LOOP_EXPONENT_RANGE: (f64, f64) = (1.5, 10.0);

/// Height over which the deep surface steps back from the upper to the lower incisors, and over
/// which the upper labial face's recession reaches its full slope above the incisal edge (mm).
pub const TEETH_TRANSITION_MM: f64 = 3.0;

/// The C¹ ramp that starts a recession at x = 0 with zero slope and reaches slope 1 over
/// [`TEETH_TRANSITION_MM`] t: 0 for x ≤ 0, x²/(2t) up to t, x − t/2 beyond (mm).
pub fn transition_ramp(x: f64) -> f64 {
    let t = TEETH_TRANSITION_MM;
    if x <= 0.0 {
        0.0
    } else if x < t {
        x * x / (2.0 * t)
    } else {
        x - 0.5 * t
    }
}

impl AnatomyParams {
    /// The C¹ ramp of the upper face's recession above the incisal edge at height `v` (mm),
    /// normalised to 1 at the nose base (v = `upper_lip_height_mm`): zero slope at the edge,
    /// full slope from one [`TEETH_TRANSITION_MM`] above it, and that slope on beyond the nose
    /// base. The deep surface recedes by `upper_alveolar_setback_mm` times it, the skin by
    /// `upper_lip_setback_mm` times it; the teeth's `TeethProfile::upper_recession` is the same
    /// ramp in m.
    pub fn upper_recession_ramp(&self, v: f64) -> f64 {
        let e = self.upper_incisor_edge_mm;
        transition_ramp(v - e) / (self.upper_lip_height_mm - e - 0.5 * TEETH_TRANSITION_MM)
    }

    /// The upper and lower mid-incisor points at rest (occlusion), in m: the upper incisal edge
    /// on the midline at the lip opening's depth, and the lower incisor tip above it by the
    /// overbite and behind it by the overjet. The face generator's jaw frame, the mandible's
    /// rest incisor point and the jaw-opening measure all start from these.
    pub fn incisor_points_m(&self) -> (crate::Vec3, crate::Vec3) {
        let e = self.upper_incisor_edge_mm;
        (
            crate::Vec3::new(0.0, e, 0.0) * 1e-3,
            crate::Vec3::new(0.0, e + self.overbite_mm, -self.overjet_mm) * 1e-3,
        )
    }

    /// The defaults before the session-6 calibration (see the type's documentation), with the
    /// canonical loop's fibres everywhere (`ooLipLineRings` 0, the rule before session 7): the
    /// anatomy on which the solver tests' contact scenarios were found and the accuracy and
    /// stability reports of session 5 were measured.
    pub fn before_calibration() -> Self {
        Self {
            rest_lip_gap_mm: 4.0,
            upper_lip_height_mm: 17.0,
            lower_lip_height_mm: 17.0,
            arch_radius_mm: 45.0,
            upper_incisor_edge_mm: -1.5,
            oo_ring_width_mm: 4.0,
            rest_opening_width_mm: 30.0,
            oo_ring_bow_mm: 2.0,
            upper_alveolar_setback_mm: 0.0,
            upper_lip_setback_mm: 0.0,
            margin_gap_extent_mm: 8.0,
            oo_lip_line_rings: 0.0,
            // The deep attachments' edges the coarse level had then (the first grid rows past
            // the upper lip height and past 17 mm below the opening), so that the solver
            // tests' coarse scenarios keep their mesh bit for bit.
            maxilla_attachment_height_mm: 20.5,
            mandible_attachment_depth_mm: 23.0,
            ..Self::default()
        }
    }

    /// The parameter an [`ANATOMY_RANGES`] name (the FMU's `anatomy.<name>`) refers to.
    pub fn field_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "mouthWidth" => &mut self.mouth_width_mm,
            "restLipGap" => &mut self.rest_lip_gap_mm,
            "upperLipHeight" => &mut self.upper_lip_height_mm,
            "lowerLipHeight" => &mut self.lower_lip_height_mm,
            "upperLipThickness" => &mut self.upper_lip_thickness_mm,
            "lowerLipThickness" => &mut self.lower_lip_thickness_mm,
            "tissueThickness" => &mut self.tissue_thickness_mm,
            "archRadius" => &mut self.arch_radius_mm,
            "upperIncisorEdge" => &mut self.upper_incisor_edge_mm,
            "overbite" => &mut self.overbite_mm,
            "overjet" => &mut self.overjet_mm,
            "ooRingWidth" => &mut self.oo_ring_width_mm,
            "faceHalfWidth" => &mut self.face_half_width_mm,
            "faceTop" => &mut self.face_top_mm,
            "faceBottom" => &mut self.face_bottom_mm,
            "restOpeningWidth" => &mut self.rest_opening_width_mm,
            "mandibleAttachmentDepth" => &mut self.mandible_attachment_depth_mm,
            "maxillaAttachmentHeight" => &mut self.maxilla_attachment_height_mm,
            "ooLoopExponent" => &mut self.oo_loop_exponent,
            "ooLipLineRings" => &mut self.oo_lip_line_rings,
            "restLensHoldRings" => &mut self.rest_lens_hold_rings,
            "ooRingBow" => &mut self.oo_ring_bow_mm,
            "marginTeethGap" => &mut self.margin_teeth_gap_mm,
            "lipMarginTaper" => &mut self.lip_margin_taper_mm,
            "upperAlveolarSetback" => &mut self.upper_alveolar_setback_mm,
            "upperLipSetback" => &mut self.upper_lip_setback_mm,
            "lowerLipSetback" => &mut self.lower_lip_setback_mm,
            "marginGapExtent" => &mut self.margin_gap_extent_mm,
            _ => return None,
        })
    }

    /// Checks every parameter against [`ANATOMY_RANGES`] and the combinations that would give a
    /// broken mesh; the error names the first offending parameter.
    pub fn validate(&self) -> Result<(), AnatomyError> {
        for &(name, get, lo, hi) in ANATOMY_RANGES {
            let v = get(self);
            if !v.is_finite() || v < lo || v > hi {
                return Err(AnatomyError {
                    parameter: name,
                    value: v,
                    expected: format!("a finite value in [{lo}, {hi}] mm"),
                });
            }
        }
        let p = self.oo_loop_exponent;
        if !p.is_finite() || !(OO_LOOP_EXPONENT_RANGE.0..=OO_LOOP_EXPONENT_RANGE.1).contains(&p) {
            return Err(AnatomyError {
                parameter: "ooLoopExponent",
                value: p,
                expected: format!(
                    "a finite value in [{}, {}]",
                    OO_LOOP_EXPONENT_RANGE.0, OO_LOOP_EXPONENT_RANGE.1
                ),
            });
        }
        let n = self.oo_lip_line_rings;
        if !(n.is_finite() && (0.0..=4.0).contains(&n) && n.fract() == 0.0) {
            return Err(AnatomyError {
                parameter: "ooLipLineRings",
                value: n,
                expected: "a whole number of rings from 0 to 4".into(),
            });
        }
        let h = self.rest_lens_hold_rings;
        if !(h.is_finite() && (0.0..=4.0).contains(&h)) {
            return Err(AnatomyError {
                parameter: "restLensHoldRings",
                value: h,
                expected: "a finite number of ring widths from 0 to 4".into(),
            });
        }
        let rings = 4.0 * self.oo_ring_width_mm;
        if self.face_top_mm < rings + 2.0 {
            return Err(AnatomyError {
                parameter: "faceTop",
                value: self.face_top_mm,
                expected: format!(
                    "at least 4 OO rings (ooRingWidth {} mm) + 2 mm = {} mm",
                    self.oo_ring_width_mm,
                    rings + 2.0
                ),
            });
        }
        if self.face_bottom_mm < rings + 2.0 {
            return Err(AnatomyError {
                parameter: "faceBottom",
                value: self.face_bottom_mm,
                expected: format!(
                    "at least 4 OO rings (ooRingWidth {} mm) + 2 mm = {} mm",
                    self.oo_ring_width_mm,
                    rings + 2.0
                ),
            });
        }
        if self.face_half_width_mm < 0.5 * self.mouth_width_mm + rings + 2.0 {
            return Err(AnatomyError {
                parameter: "faceHalfWidth",
                value: self.face_half_width_mm,
                expected: format!(
                    "at least half the mouth width + 4 OO rings (ooRingWidth {} mm) + 2 mm = {} mm",
                    self.oo_ring_width_mm,
                    0.5 * self.mouth_width_mm + rings + 2.0
                ),
            });
        }
        if self.rest_opening_width_mm > self.mouth_width_mm {
            return Err(AnatomyError {
                parameter: "restOpeningWidth",
                value: self.rest_opening_width_mm,
                expected: format!("at most the mouth width = {} mm", self.mouth_width_mm),
            });
        }
        // The upper face's recession s·ramp(v) is capped at two heights (`upperAlveolarSetback`
        // named, with the largest value allowed).
        let s = self.upper_alveolar_setback_mm;
        let cap = |v: f64, limit: f64, given: &str, what: &str| {
            let ramp = self.upper_recession_ramp(v);
            if s * ramp > limit {
                return Err(AnatomyError {
                    parameter: "upperAlveolarSetback",
                    value: s,
                    expected: format!(
                        "at most {:.2} mm with this {given}: {what} would recede {:.2} mm there, \
                         more than {limit:.2} mm",
                        limit / ramp,
                        s * ramp
                    ),
                });
            }
            Ok(())
        };
        // The upper face's recession keeps its slope above the nose base out to the upper rim.
        // Its highest grid point lies at most faceTop + ooRingBow + restLipGap/2 above the
        // opening (on the midline, where the bow and the rest lens are largest). A steep
        // alveolar setback on a short upper lip under a tall patch would carry the deep surface
        // there behind the arch axis, where the columns cross and the elements invert; within
        // half the arch radius the rim's elements keep at least half their width.
        cap(
            self.face_top_mm + self.oo_ring_bow_mm + 0.5 * self.rest_lip_gap_mm,
            0.5 * self.arch_radius_mm,
            "faceTop, ooRingBow, restLipGap, upperLipHeight, upperIncisorEdge and archRadius",
            "the deep surface at the upper rim (half the arch radius at most)",
        )?;
        // Over the overbite the upper incisors' labial face stays in front of the lower ones':
        // receded by more than the overjet there, it would lie behind them, and the lip resting
        // on it would start inside the lower incisors. Half the overjet keeps them apart.
        cap(
            self.upper_incisor_edge_mm + self.overbite_mm,
            0.5 * self.overjet_mm,
            "overjet, overbite, upperIncisorEdge and upperLipHeight",
            "the upper incisors' face at the lower incisal edge (half the overjet at most)",
        )?;
        // The deep attachments' edges need no check against the patch: an edge at or beyond the
        // rim (or within a quarter of an outer element of it) leaves only the rim attached.
        // The arch must not bend the face patch past 90° at its lateral rim.
        if self.face_half_width_mm > 0.5 * std::f64::consts::PI * self.arch_radius_mm {
            return Err(AnatomyError {
                parameter: "archRadius",
                value: self.arch_radius_mm,
                expected: format!(
                    "at least 2·faceHalfWidth/π = {:.1} mm",
                    2.0 * self.face_half_width_mm / std::f64::consts::PI
                ),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        AnatomyParams::default().validate().unwrap();
    }

    #[test]
    fn error_names_the_parameter() {
        let a = AnatomyParams {
            overjet_mm: -1.0,
            ..Default::default()
        };
        assert_eq!(a.validate().unwrap_err().parameter, "overjet");
        let a = AnatomyParams {
            upper_lip_height_mm: f64::NAN,
            ..Default::default()
        };
        assert_eq!(a.validate().unwrap_err().parameter, "upperLipHeight");
        let a = AnatomyParams {
            rest_opening_width_mm: 60.0,
            ..Default::default()
        };
        assert_eq!(a.validate().unwrap_err().parameter, "restOpeningWidth");
        // An attachment edge beyond the patch is valid (only the rim is attached then).
        let a = AnatomyParams {
            maxilla_attachment_height_mm: 38.0,
            mandible_attachment_depth_mm: 43.0,
            ..Default::default()
        };
        assert!(a.validate().is_ok());
        let mut a = AnatomyParams::default();
        *a.field_mut("ooLoopExponent").unwrap() = 1.0;
        assert_eq!(a.validate().unwrap_err().parameter, "ooLoopExponent");
    }
}
