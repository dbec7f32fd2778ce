//! Scenes and experiments as data.
//!
//! A [`SceneSpec`] says which bodies, muscles and contacts exist; a simulation builds only what it
//! names. An experiment ([`experiment`]) is a list of [`Case`]s: a scene plus activation profiles.

use std::fmt;

/// Upper or lower half of the orbicularis-oris loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LipHalf {
    /// Upper lip.
    Upper,
    /// Lower lip.
    Lower,
}

/// Tissue layer through the thickness.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Layer {
    /// Deep: next to bone and teeth.
    Deep,
    /// Middle.
    Middle,
    /// Superficial: next to the skin.
    Superficial,
}

impl Layer {
    /// All layers, deep to superficial.
    pub const ALL: [Layer; 3] = [Layer::Deep, Layer::Middle, Layer::Superficial];
    /// The paper's letter: D, M or S.
    pub fn letter(self) -> char {
        match self {
            Layer::Deep => 'D',
            Layer::Middle => 'M',
            Layer::Superficial => 'S',
        }
    }
    /// From the paper's letter.
    pub fn from_letter(c: char) -> Option<Self> {
        match c {
            'D' => Some(Layer::Deep),
            'M' => Some(Layer::Middle),
            'S' => Some(Layer::Superficial),
            _ => None,
        }
    }
    /// 0 for deep, 1 middle, 2 superficial.
    pub fn index(self) -> usize {
        self as usize
    }
}

impl LipHalf {
    /// Both halves.
    pub const ALL: [LipHalf; 2] = [LipHalf::Upper, LipHalf::Lower];
    /// `upper` or `lower`, as in the FMU variable names.
    pub fn name(self) -> &'static str {
        match self {
            LipHalf::Upper => "upper",
            LipHalf::Lower => "lower",
        }
    }
}

/// One of the 24 disjoint orbicularis-oris element sets: half × layer × ring (1 = marginal,
/// 4 = peripheral).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct OoSet {
    /// Upper or lower lip.
    pub half: LipHalf,
    /// Tissue layer.
    pub layer: Layer,
    /// Ring 1..=4.
    pub ring: u8,
}

impl OoSet {
    /// All 24 sets in FMU order: half, then layer (S, M, D), then ring.
    pub fn all() -> Vec<OoSet> {
        let mut v = Vec::with_capacity(24);
        for half in LipHalf::ALL {
            for layer in [Layer::Superficial, Layer::Middle, Layer::Deep] {
                for ring in 1..=4 {
                    v.push(OoSet { half, layer, ring });
                }
            }
        }
        v
    }
    /// Position in [`OoSet::all`] (0..24).
    pub fn index(self) -> usize {
        let h = self.half as usize;
        let l = 2 - self.layer.index();
        h * 12 + l * 4 + (self.ring as usize - 1)
    }
    /// FMU variable name, e.g. `OO.upper.S1`.
    pub fn fmu_name(self) -> String {
        format!(
            "OO.{}.{}{}",
            self.half.name(),
            self.layer.letter(),
            self.ring
        )
    }
}

impl fmt::Display for OoSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}.{}{}",
            self.half.name(),
            self.layer.letter(),
            self.ring
        )
    }
}

/// Parses the paper's names for a union of OO sets, both halves: `S1`, `S123`, `M1`, `D4`,
/// `DMS3` (all layers, ring 3). Returns `None` on anything else.
pub fn parse_oo_name(name: &str) -> Option<Vec<OoSet>> {
    let layers: Vec<Layer> = name
        .chars()
        .take_while(|c| c.is_ascii_alphabetic())
        .map(Layer::from_letter)
        .collect::<Option<_>>()?;
    let rings: Vec<u8> = name
        .chars()
        .skip(layers.len())
        .map(|c| c.to_digit(10).map(|d| d as u8))
        .collect::<Option<_>>()?;
    if layers.is_empty() || rings.is_empty() || rings.iter().any(|&r| !(1..=4).contains(&r)) {
        return None;
    }
    let mut v = Vec::new();
    for half in LipHalf::ALL {
        for &layer in &layers {
            for &ring in &rings {
                v.push(OoSet { half, layer, ring });
            }
        }
    }
    v.sort();
    v.dedup();
    Some(v)
}

/// "upper ring u + lower ring l, all layers" (experiment 2's configurations).
pub fn upper_lower_all_layers(upper_ring: u8, lower_ring: u8) -> Vec<OoSet> {
    let mut v = Vec::new();
    for layer in Layer::ALL {
        v.push(OoSet {
            half: LipHalf::Upper,
            layer,
            ring: upper_ring,
        });
        v.push(OoSet {
            half: LipHalf::Lower,
            layer,
            ring: lower_ring,
        });
    }
    v.sort();
    v
}

/// The jaw muscles (bilateral pairs; one activation drives both sides).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum JawMuscle {
    /// Anterior digastric (opener; to the hyoid).
    AnteriorDigastric,
    /// Inferior head of the lateral pterygoid (opener, protrudes).
    InferiorLateralPterygoid,
    /// Superior head of the lateral pterygoid.
    SuperiorLateralPterygoid,
    /// Anterior temporalis (closer).
    AnteriorTemporalis,
    /// Middle temporalis (closer).
    MiddleTemporalis,
    /// Posterior temporalis (closer, retrudes).
    PosteriorTemporalis,
    /// Superficial masseter (closer).
    SuperficialMasseter,
    /// Deep masseter (closer).
    DeepMasseter,
    /// Medial pterygoid (closer).
    MedialPterygoid,
}

impl JawMuscle {
    /// All jaw muscles in FMU order.
    pub const ALL: [JawMuscle; 9] = [
        JawMuscle::AnteriorDigastric,
        JawMuscle::InferiorLateralPterygoid,
        JawMuscle::SuperiorLateralPterygoid,
        JawMuscle::AnteriorTemporalis,
        JawMuscle::MiddleTemporalis,
        JawMuscle::PosteriorTemporalis,
        JawMuscle::SuperficialMasseter,
        JawMuscle::DeepMasseter,
        JawMuscle::MedialPterygoid,
    ];
    /// FMU variable name suffix, e.g. `anteriorDigastric`.
    pub fn fmu_name(self) -> &'static str {
        match self {
            JawMuscle::AnteriorDigastric => "anteriorDigastric",
            JawMuscle::InferiorLateralPterygoid => "inferiorLateralPterygoid",
            JawMuscle::SuperiorLateralPterygoid => "superiorLateralPterygoid",
            JawMuscle::AnteriorTemporalis => "anteriorTemporalis",
            JawMuscle::MiddleTemporalis => "middleTemporalis",
            JawMuscle::PosteriorTemporalis => "posteriorTemporalis",
            JawMuscle::SuperficialMasseter => "superficialMasseter",
            JawMuscle::DeepMasseter => "deepMasseter",
            JawMuscle::MedialPterygoid => "medialPterygoid",
        }
    }
    /// Maximum force per side in N (reference jaw model).
    pub fn max_force_n(self) -> f64 {
        match self {
            JawMuscle::AnteriorDigastric => 40.0,
            JawMuscle::InferiorLateralPterygoid => 66.9,
            JawMuscle::SuperiorLateralPterygoid => 28.7,
            JawMuscle::AnteriorTemporalis => 158.0,
            JawMuscle::MiddleTemporalis => 95.6,
            JawMuscle::PosteriorTemporalis => 75.6,
            JawMuscle::SuperficialMasseter => 190.4,
            JawMuscle::DeepMasseter => 81.6,
            JawMuscle::MedialPterygoid => 174.8,
        }
    }
    /// Index in [`JawMuscle::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// What a scene contains. Anything not named here is not built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SceneSpec {
    /// A dynamic, muscle-driven mandible coupled to the face; `false` holds the jaw at rest
    /// (no rigid body, no jaw muscles).
    pub dynamic_jaw: bool,
    /// Upper lip against lower lip contact.
    pub lip_lip_contact: bool,
    /// Lips against the incisors and gums.
    pub lip_teeth_contact: bool,
}

impl Default for SceneSpec {
    fn default() -> Self {
        Self {
            dynamic_jaw: false,
            lip_lip_contact: true,
            lip_teeth_contact: true,
        }
    }
}

/// A piecewise-linear activation profile a(t): (time s, activation) knots, constant beyond.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile(pub Vec<(f64, f64)>);

impl Profile {
    /// The paper's protocol: 0 → `level` linearly over 0–400 ms, held to 500 ms.
    pub fn paper_ramp(level: f64) -> Self {
        Profile(vec![(0.0, 0.0), (0.4, level), (0.5, level)])
    }
    /// A constant activation.
    pub fn constant(level: f64) -> Self {
        Profile(vec![(0.0, level)])
    }
    /// a(t).
    pub fn at(&self, t: f64) -> f64 {
        let k = &self.0;
        if k.is_empty() {
            return 0.0;
        }
        if t <= k[0].0 {
            return k[0].1;
        }
        for w in k.windows(2) {
            let ((t0, a0), (t1, a1)) = (w[0], w[1]);
            if t <= t1 {
                return if t1 > t0 {
                    a0 + (a1 - a0) * (t - t0) / (t1 - t0)
                } else {
                    a1
                };
            }
        }
        k[k.len() - 1].1
    }
}

/// One run: a scene, the OO sets driven by one profile, the jaw muscles by another, and a duration.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Name as in the paper's tables (`D1`, `U3L2`, `jaw16`).
    pub name: String,
    /// Scene contents.
    pub scene: SceneSpec,
    /// Active OO sets (each driven by `oo_profile`).
    pub oo_sets: Vec<OoSet>,
    /// OO activation profile.
    pub oo_profile: Profile,
    /// Jaw muscles and their activation profiles (empty when the jaw is held at rest).
    pub jaw_muscles: Vec<(JawMuscle, Profile)>,
    /// Simulated duration in s.
    pub duration: f64,
}

/// The jaw opener activation levels of experiment 3 (anterior digastric and inferior lateral
/// pterygoid together), found by calibration so that the jaw opens by about 10, 16 and 21 mm with
/// the face attached: `lipjaw calibrate-jaw` bisects the opener activation in the experiment-3
/// scene (OO upper 3 + lower 2 at 0.5, default mesh level) until the opening at 500 ms is within
/// 0.25 mm of the target (measured 9.85, 15.99 and 21.09 mm on the session-8 anatomy; session 6's
/// levels 0.06640625/0.12109375/0.1796875 gave 10.09, 16.00 and 20.98 mm). Recalibrated when the jaw opening
/// became the lower incisor's displacement ([`crate::jaw::Mandible::opening_mm`]; the old
/// measure, the change of the incisor distance, needed 0.140625/0.21875/0.359375, which lowered
/// the incisors by 18.8/24/30 mm), and again for the calibrated anatomy of session 6 (before it
/// 0.05859375/0.11328125/0.171875). The reference reached 10 mm at 10 % and 16 mm at 20 %
/// (MODEL.md), a ratio of 2 between the two levels; ours is 1.82.
pub const EXPERIMENT3_OPENER_LEVELS: [(f64, f64); 3] =
    [(10.0, 0.06640625), (16.0, 0.125), (21.0, 0.1875)];

/// An experiment's cases.
pub fn experiment(n: u32) -> Option<Vec<Case>> {
    let rest = SceneSpec::default();
    let ramp = Profile::paper_ramp(0.5);
    match n {
        1 => Some(
            [Layer::Deep, Layer::Middle, Layer::Superficial]
                .iter()
                .flat_map(|&layer| (1..=4u8).map(move |ring| (layer, ring)))
                .map(|(layer, ring)| Case {
                    name: format!("{}{}", layer.letter(), ring),
                    scene: rest,
                    oo_sets: LipHalf::ALL
                        .iter()
                        .map(|&half| OoSet { half, layer, ring })
                        .collect(),
                    oo_profile: ramp.clone(),
                    jaw_muscles: vec![],
                    duration: 0.5,
                })
                .collect(),
        ),
        2 => Some(
            [(3, 2), (4, 2), (3, 3), (4, 3)]
                .iter()
                .map(|&(u, l)| Case {
                    name: format!("U{u}L{l}"),
                    scene: rest,
                    oo_sets: upper_lower_all_layers(u, l),
                    oo_profile: ramp.clone(),
                    jaw_muscles: vec![],
                    duration: 0.5,
                })
                .collect(),
        ),
        3 => Some(
            EXPERIMENT3_OPENER_LEVELS
                .iter()
                .map(|&(mm, a)| Case {
                    name: format!("jaw{mm:.0}"),
                    scene: SceneSpec {
                        dynamic_jaw: true,
                        ..rest
                    },
                    oo_sets: upper_lower_all_layers(3, 2),
                    oo_profile: ramp.clone(),
                    jaw_muscles: vec![
                        (JawMuscle::AnteriorDigastric, Profile::paper_ramp(a)),
                        (JawMuscle::InferiorLateralPterygoid, Profile::paper_ramp(a)),
                    ],
                    duration: 0.5,
                })
                .collect(),
        ),
        _ => None,
    }
}

/// Experiment `n`'s case called `name` (e.g. `case(2, "U3L2")`).
pub fn case(n: u32, name: &str) -> Option<Case> {
    experiment(n)?.into_iter().find(|c| c.name == name)
}

/// The case called `name` in whichever experiment has it, with the experiment's number (case
/// names are unique across experiments: `D1`…`S4`, `U3L2`…, `jaw10`…).
pub fn find_case(name: &str) -> Option<(u32, Case)> {
    (1..)
        .map_while(|n| experiment(n).map(|cases| (n, cases)))
        .find_map(|(n, cases)| cases.into_iter().find(|c| c.name == name).map(|c| (n, c)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oo_names_parse_like_the_paper() {
        assert_eq!(parse_oo_name("S1").unwrap().len(), 2);
        assert_eq!(parse_oo_name("S123").unwrap().len(), 6);
        assert_eq!(parse_oo_name("DMS3").unwrap().len(), 6);
        assert!(parse_oo_name("X1").is_none());
        assert!(parse_oo_name("S5").is_none());
        assert!(parse_oo_name("S").is_none());
    }

    #[test]
    fn set_indices_are_a_bijection() {
        let all = OoSet::all();
        for (i, s) in all.iter().enumerate() {
            assert_eq!(s.index(), i);
        }
    }

    #[test]
    fn paper_ramp() {
        let p = Profile::paper_ramp(0.5);
        assert_eq!(p.at(0.0), 0.0);
        assert!((p.at(0.2) - 0.25).abs() < 1e-12);
        assert_eq!(p.at(0.45), 0.5);
        assert_eq!(p.at(9.0), 0.5);
    }

    #[test]
    fn experiments_have_the_papers_case_counts() {
        assert_eq!(experiment(1).unwrap().len(), 12);
        assert_eq!(experiment(2).unwrap().len(), 4);
        assert_eq!(experiment(3).unwrap().len(), 3);
        assert!(experiment(4).is_none());
    }

    #[test]
    fn cases_are_found_by_name() {
        assert_eq!(case(2, "U3L2").unwrap().name, "U3L2");
        assert!(case(1, "U3L2").is_none());
        for (n, name) in [(1, "D1"), (1, "S4"), (2, "U4L3"), (3, "jaw16")] {
            let (m, c) = find_case(name).unwrap();
            assert_eq!((m, c.name.as_str()), (n, name));
        }
        assert!(find_case("X9").is_none());
    }
}
