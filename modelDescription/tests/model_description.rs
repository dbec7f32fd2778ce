//! modelDescription.xml round-trips: what the writer wrote, parsed back with quick-xml, equals the
//! table; the FMI 2.0 rules on attributes, units and ModelStructure (§2.2.8) hold; value
//! references never move; the archive follows the FMI packaging rules.

use lipjaw_model_description::units::{UNITS, display_unit_belongs, unit};
use lipjaw_model_description::{
    Causality, Initial, Value, VarType, Variability, doc, model, package, xml,
};
use quick_xml::Reader;
use quick_xml::events::Event;
use std::collections::{HashMap, HashSet};

/// Every (name, value reference) ever released. Appending is fine; changing a line breaks SSP
/// files and scripts of users.
const RELEASED: &[(&str, u32)] = &[
    ("OO.upper.S1", 1000),
    ("OO.upper.S2", 1001),
    ("OO.upper.S3", 1002),
    ("OO.upper.S4", 1003),
    ("OO.upper.M1", 1004),
    ("OO.upper.M2", 1005),
    ("OO.upper.M3", 1006),
    ("OO.upper.M4", 1007),
    ("OO.upper.D1", 1008),
    ("OO.upper.D2", 1009),
    ("OO.upper.D3", 1010),
    ("OO.upper.D4", 1011),
    ("OO.lower.S1", 1012),
    ("OO.lower.S2", 1013),
    ("OO.lower.S3", 1014),
    ("OO.lower.S4", 1015),
    ("OO.lower.M1", 1016),
    ("OO.lower.M2", 1017),
    ("OO.lower.M3", 1018),
    ("OO.lower.M4", 1019),
    ("OO.lower.D1", 1020),
    ("OO.lower.D2", 1021),
    ("OO.lower.D3", 1022),
    ("OO.lower.D4", 1023),
    ("jaw.anteriorDigastric", 1100),
    ("jaw.inferiorLateralPterygoid", 1101),
    ("jaw.superiorLateralPterygoid", 1102),
    ("jaw.anteriorTemporalis", 1103),
    ("jaw.middleTemporalis", 1104),
    ("jaw.posteriorTemporalis", 1105),
    ("jaw.superficialMasseter", 1106),
    ("jaw.deepMasseter", 1107),
    ("jaw.medialPterygoid", 1108),
    ("lips.upperProtrusion", 2000),
    ("lips.lowerProtrusion", 2001),
    ("lips.openingWidth", 2002),
    ("lips.openingHeight", 2003),
    ("lips.openingArea", 2004),
    ("lips.closed", 2005),
    ("jaw.opening", 2006),
    ("jaw.incisorProtrusion", 2007),
    ("jaw.incisorHeight", 2008),
    ("lips.cornerForward", 2009),
    ("lips.cornerUp", 2010),
    ("lips.cornerLateral", 2011),
    ("diagnostics.newtonIterations", 2100),
    ("diagnostics.substeps", 2101),
    ("diagnostics.internalSteps", 2102),
    ("diagnostics.maxVolumeChange", 2103),
    ("diagnostics.maxPenetration", 2104),
    ("diagnostics.maxStepError", 2105),
    ("diagnostics.lipOverlap", 2106),
    ("diagnostics.teethOverlapBeyondRest", 2107),
    ("diagnostics.teethOverlap", 2108),
    ("scene.jaw", 3000),
    ("scene.lipLipContact", 3001),
    ("scene.lipTeethContact", 3002),
    ("mesh.level", 3010),
    ("anatomy.mouthWidth", 3100),
    ("anatomy.restLipGap", 3101),
    ("anatomy.upperLipHeight", 3102),
    ("anatomy.lowerLipHeight", 3103),
    ("anatomy.upperLipThickness", 3104),
    ("anatomy.lowerLipThickness", 3105),
    ("anatomy.tissueThickness", 3106),
    ("anatomy.archRadius", 3107),
    ("anatomy.upperIncisorEdge", 3108),
    ("anatomy.overbite", 3109),
    ("anatomy.overjet", 3110),
    ("anatomy.ooRingWidth", 3111),
    ("anatomy.faceHalfWidth", 3112),
    ("anatomy.faceTop", 3113),
    ("anatomy.faceBottom", 3114),
    ("anatomy.restOpeningWidth", 3115),
    ("anatomy.mandibleAttachmentDepth", 3116),
    ("anatomy.maxillaAttachmentHeight", 3124),
    ("material.c10", 3200),
    ("material.c01", 3201),
    ("material.c11", 3202),
    ("material.c20", 3203),
    ("material.c02", 3204),
    ("material.bulkModulus", 3205),
    ("material.density", 3206),
    ("material.sigmaMax", 3207),
    ("material.c3", 3208),
    ("material.c4", 3209),
    ("material.lambdaStar", 3210),
    ("material.passiveScaledBySigmaMax", 3211),
    ("material.forceLength", 3212),
    ("material.rayleighAlpha", 3213),
    ("material.rayleighBeta", 3214),
    ("solver.stepSize", 3300),
    ("solver.fullNewton", 3301),
    ("solver.tolerance", 3302),
    ("solver.maxNewtonIterations", 3303),
    ("solver.maxSubstepDepth", 3312),
    ("solver.maxStepError", 3313),
    ("solver.contactIterations", 3314),
    ("jaw.gravity", 3400),
    ("jaw.forceVelocity", 3401),
    ("jaw.maxShorteningVelocity", 3402),
];

type Attrs = HashMap<String, String>;

#[derive(Debug, Default)]
struct Parsed {
    root: HashMap<String, String>,
    cosim: HashMap<String, String>,
    units: HashMap<String, (HashMap<String, String>, Vec<String>)>,
    categories: Vec<String>,
    experiment: HashMap<String, String>,
    /// (ScalarVariable attributes, type element name, type element attributes).
    vars: Vec<(Attrs, String, Attrs)>,
    outputs: Vec<(usize, Option<String>)>,
    initial_unknowns: Vec<(usize, Option<String>)>,
}

fn attrs(e: &quick_xml::events::BytesStart) -> HashMap<String, String> {
    e.attributes()
        .map(|a| {
            let a = a.unwrap();
            (
                a.key.as_ref().to_string(),
                a.normalized_value(quick_xml::XmlVersion::Implicit1_0)
                    .unwrap()
                    .into_owned(),
            )
        })
        .collect()
}

fn parse(text: &str) -> Parsed {
    let mut r = Reader::from_str(text);
    let mut p = Parsed::default();
    let mut stack: Vec<String> = Vec::new();
    let mut current_unit = String::new();
    loop {
        let ev = r.read_event().unwrap();
        let (e, empty) = match &ev {
            Event::Start(e) => (e.clone(), false),
            Event::Empty(e) => (e.clone(), true),
            Event::End(_) => {
                stack.pop();
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let name = e.name().as_ref().to_string();
        let a = attrs(&e);
        let parent = stack.last().map(String::as_str).unwrap_or("");
        match (parent, name.as_str()) {
            ("", "fmiModelDescription") => p.root = a,
            ("fmiModelDescription", "CoSimulation") => p.cosim = a,
            ("UnitDefinitions", "Unit") => {
                current_unit = a["name"].clone();
                p.units
                    .insert(current_unit.clone(), (HashMap::new(), vec![]));
            }
            ("Unit", "BaseUnit") => p.units.get_mut(&current_unit).unwrap().0 = a,
            ("Unit", "DisplayUnit") => p
                .units
                .get_mut(&current_unit)
                .unwrap()
                .1
                .push(a["name"].clone()),
            ("LogCategories", "Category") => p.categories.push(a["name"].clone()),
            ("fmiModelDescription", "DefaultExperiment") => p.experiment = a,
            ("ModelVariables", "ScalarVariable") => p.vars.push((a, String::new(), HashMap::new())),
            ("ScalarVariable", ty) => {
                let last = p.vars.last_mut().unwrap();
                last.1 = ty.to_string();
                last.2 = a;
            }
            ("Outputs", "Unknown") => p
                .outputs
                .push((a["index"].parse().unwrap(), a.get("dependencies").cloned())),
            ("InitialUnknowns", "Unknown") => p
                .initial_unknowns
                .push((a["index"].parse().unwrap(), a.get("dependencies").cloned())),
            _ => {}
        }
        if !empty {
            stack.push(name);
        }
    }
    p
}

fn written() -> (String, Parsed) {
    let text = xml::model_description_xml(model(), "2024-01-02T03:04:05Z");
    let p = parse(&text);
    (text, p)
}

#[test]
fn header_capabilities_and_experiment() {
    let (_, p) = written();
    assert_eq!(p.root["fmiVersion"], "2.0");
    assert_eq!(p.root["guid"], model().guid());
    assert_eq!(p.root["generationDateAndTime"], "2024-01-02T03:04:05Z");
    for k in [
        "description",
        "author",
        "version",
        "license",
        "generationTool",
    ] {
        assert!(!p.root[k].is_empty(), "{k}");
    }
    assert_eq!(p.cosim["modelIdentifier"], "LipJaw");
    for k in [
        "canHandleVariableCommunicationStepSize",
        "canGetAndSetFMUstate",
        "canSerializeFMUstate",
        "canNotUseMemoryManagementFunctions",
    ] {
        assert_eq!(p.cosim[k], "true", "{k}");
    }
    for k in [
        "canInterpolateInputs",
        "canRunAsynchronuously",
        "providesDirectionalDerivative",
    ] {
        assert_eq!(p.cosim[k], "false", "{k}");
    }
    assert_eq!(p.experiment["startTime"].parse::<f64>().unwrap(), 0.0);
    assert_eq!(p.experiment["stopTime"].parse::<f64>().unwrap(), 0.5);
    assert_eq!(p.experiment["stepSize"].parse::<f64>().unwrap(), 0.01);
    let cats: Vec<_> = lipjaw_model_description::LOG_CATEGORIES
        .iter()
        .map(|c| c.0)
        .collect();
    assert_eq!(p.categories, cats);
}

#[test]
fn variables_round_trip() {
    let (_, p) = written();
    let t = model();
    assert_eq!(p.vars.len(), t.variables().len());
    for ((sv, ty, ta), v) in p.vars.iter().zip(t.variables()) {
        assert_eq!(sv["name"], v.name);
        assert_eq!(
            sv["valueReference"].parse::<u32>().unwrap(),
            v.value_reference
        );
        assert_eq!(sv["description"], v.description);
        assert_eq!(sv["causality"], v.causality.xml_name());
        assert_eq!(sv["variability"], v.variability.xml_name());
        assert_eq!(
            sv.get("initial").map(String::as_str),
            v.initial.map(|i| i.xml_name())
        );
        assert_eq!(ty, v.var_type.xml_name());
        let start = ta.get("start").map(|s| match v.var_type {
            VarType::Real => Value::Real(s.parse().unwrap()),
            VarType::Integer => Value::Integer(s.parse().unwrap()),
            VarType::Boolean => Value::Boolean(s.parse().unwrap()),
        });
        assert_eq!(start, v.start, "{}", v.name);
        let num = |k: &str| ta.get(k).map(|s| s.parse::<f64>().unwrap());
        assert_eq!(num("min"), v.min, "{}", v.name);
        assert_eq!(num("max"), v.max, "{}", v.name);
        assert_eq!(num("nominal"), v.nominal, "{}", v.name);
        assert_eq!(ta.get("unit").map(String::as_str), v.unit, "{}", v.name);
        assert_eq!(ta.get("displayUnit").map(String::as_str), v.display_unit);
        if v.var_type != VarType::Real {
            // FMI 2.0: Integer has no unit; Boolean has only start.
            assert!(
                !ta.contains_key("unit") && !ta.contains_key("displayUnit"),
                "{}",
                v.name
            );
        }
        if v.var_type == VarType::Boolean {
            assert!(ta.keys().all(|k| k == "start"), "{}", v.name);
        }
    }
}

#[test]
fn start_values_are_the_library_defaults() {
    let t = model();
    let defaults = lipjaw::config::SimulationConfig::default();
    for v in t.variables() {
        if let lipjaw_model_description::Binding::Parameter(p) = v.binding {
            assert_eq!(v.start, Some(p.get(&defaults)), "{}", v.name);
        }
    }
    assert_eq!(
        t.by_name("material.c10").unwrap().start,
        Some(Value::Real(2500.0))
    );
    assert_eq!(
        t.by_name("mesh.level").unwrap().start,
        Some(Value::Integer(1))
    );
}

#[test]
fn legal_triples_and_start_rules() {
    for v in model().variables() {
        let legal = matches!(
            (v.causality, v.variability, v.initial),
            (
                Causality::Parameter,
                Variability::Fixed | Variability::Tunable,
                Some(Initial::Exact)
            ) | (
                Causality::CalculatedParameter,
                Variability::Fixed | Variability::Tunable,
                Some(Initial::Approx | Initial::Calculated)
            ) | (
                Causality::Input,
                Variability::Discrete | Variability::Continuous,
                None
            ) | (
                Causality::Output,
                Variability::Discrete | Variability::Continuous,
                Some(_)
            )
        );
        assert!(legal, "{}: illegal triple", v.name);
        // Start required for parameters, inputs and initial exact/approx; forbidden for calculated.
        let needs_start = matches!(v.causality, Causality::Parameter | Causality::Input)
            || matches!(v.initial, Some(Initial::Exact | Initial::Approx));
        assert_eq!(v.start.is_some(), needs_start, "{}: start", v.name);
        if let Some(s) = v.start {
            assert_eq!(s.var_type(), v.var_type, "{}", v.name);
        }
        if v.variability == Variability::Continuous {
            assert_eq!(
                v.var_type,
                VarType::Real,
                "{}: only Real may be continuous",
                v.name
            );
        }
        if let (Some(lo), Some(hi)) = (v.min, v.max) {
            assert!(lo <= hi, "{}", v.name);
        }
        if let Some(Value::Real(s)) = v.start {
            assert!(
                v.min.is_none_or(|lo| s >= lo) && v.max.is_none_or(|hi| s <= hi),
                "{}",
                v.name
            );
        }
        assert!(!v.description.is_empty(), "{}", v.name);
    }
}

#[test]
fn units_are_defined_with_exponents_and_own_their_display_units() {
    let (_, p) = written();
    for v in model().variables() {
        if let Some(u) = v.unit {
            assert!(
                unit(u).is_some() && p.units.contains_key(u),
                "{}: unit {u}",
                v.name
            );
            let d = v.display_unit.unwrap();
            assert!(
                display_unit_belongs(u, d),
                "{}: {d} is not a display unit of {u}",
                v.name
            );
            assert!(d == u || p.units[u].1.iter().any(|x| x == d));
        } else {
            assert!(v.display_unit.is_none(), "{}", v.name);
        }
    }
    let exps = |u: &str| {
        let b = &p.units[u].0;
        let g = |k: &str| b.get(k).map_or(0, |s| s.parse::<i32>().unwrap());
        (
            g("kg"),
            g("m"),
            g("s"),
            b.get("factor").map_or(1.0, |s| s.parse::<f64>().unwrap()),
        )
    };
    assert_eq!(exps("mm"), (0, 1, 0, 1e-3));
    assert_eq!(exps("mm2"), (0, 2, 0, 1e-6));
    assert_eq!(exps("Pa"), (1, -1, -2, 1.0));
    assert_eq!(exps("kg/m3"), (1, -3, 0, 1.0));
    assert_eq!(exps("s"), (0, 0, 1, 1.0));
    assert_eq!(exps("1/s"), (0, 0, -1, 1.0));
    assert_eq!(p.units.len(), UNITS.len());
}

#[test]
fn model_structure_follows_section_2_2_8() {
    let (_, p) = written();
    let t = model();
    let vars = t.variables();
    let outputs: Vec<usize> = (1..=vars.len())
        .filter(|&i| vars[i - 1].causality == Causality::Output)
        .collect();
    let got: Vec<usize> = p.outputs.iter().map(|o| o.0).collect();
    assert_eq!(got, outputs, "Outputs lists exactly the outputs, in order");
    assert!(
        p.outputs.iter().all(|o| o.1.as_deref() == Some("")),
        "no direct feedthrough"
    );
    let expected_iu: Vec<usize> = (1..=vars.len())
        .filter(|&i| {
            let v = &vars[i - 1];
            (v.causality == Causality::Output
                && matches!(v.initial, Some(Initial::Approx | Initial::Calculated)))
                || v.causality == Causality::CalculatedParameter
        })
        .collect();
    let got: Vec<usize> = p.initial_unknowns.iter().map(|o| o.0).collect();
    assert_eq!(got, expected_iu);
    for (i, deps) in &p.initial_unknowns {
        for d in deps.as_deref().unwrap_or("").split_whitespace() {
            let d: usize = d.parse().unwrap();
            assert!(
                d >= 1 && d <= vars.len(),
                "index {d} is 1-based and in range"
            );
            let v = &vars[d - 1];
            // Initial unknowns may depend on inputs and exact parameters only.
            assert!(
                v.causality == Causality::Input
                    || (v.causality == Causality::Parameter && v.initial == Some(Initial::Exact)),
                "initial unknown {i} depends on {}",
                v.name
            );
        }
    }
}

#[test]
fn value_references_never_move() {
    let t = model();
    for &(name, vr) in RELEASED {
        let v = t
            .by_name(name)
            .unwrap_or_else(|| panic!("{name} was removed"));
        assert_eq!(v.value_reference, vr, "{name} was renumbered");
    }
    let vrs: HashSet<u32> = t.variables().iter().map(|v| v.value_reference).collect();
    let names: HashSet<&str> = t.variables().iter().map(|v| v.name.as_str()).collect();
    assert_eq!(
        vrs.len(),
        t.variables().len(),
        "value references are unique"
    );
    assert_eq!(names.len(), t.variables().len(), "names are unique");
    assert_eq!(
        t.variables()
            .iter()
            .filter(|v| v.causality == Causality::Input)
            .count(),
        33
    );
}

#[test]
fn guid_follows_the_table() {
    let t = model();
    assert_eq!(
        t.guid(),
        lipjaw_model_description::guid::guid_of(t.variables())
    );
    let mut changed = t.variables().to_vec();
    changed[0].max = Some(2.0);
    assert_ne!(t.guid(), lipjaw_model_description::guid::guid_of(&changed));
    assert_eq!(t.guid().len(), 38);
}

#[test]
fn documentation_lists_every_variable() {
    let html = doc::index_html(model());
    let md = doc::markdown_table(model());
    for v in model().variables() {
        assert!(
            html.contains(&format!("<code>{}</code>", v.name)),
            "{}",
            v.name
        );
        assert!(md.contains(&format!("`{}`", v.name)), "{}", v.name);
    }
    assert_eq!(md.lines().count(), model().variables().len() + 2);
}

/// Central-directory fields read from the raw bytes: (name, version needed, method, external
/// attributes).
fn central_directory(b: &[u8]) -> Vec<(String, u16, u16, u32)> {
    let u16_at = |i: usize| u16::from_le_bytes([b[i], b[i + 1]]);
    let u32_at = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap());
    let mut out = vec![];
    let mut i = 0;
    while i + 46 <= b.len() {
        if u32_at(i) == 0x0201_4b50 {
            let n = u16_at(i + 28) as usize;
            let name = String::from_utf8(b[i + 46..i + 46 + n].to_vec()).unwrap();
            out.push((name, u16_at(i + 6), u16_at(i + 10), u32_at(i + 38)));
            i += 46 + n;
        } else {
            i += 1;
        }
    }
    out
}

#[test]
fn archive_layout() {
    let md = xml::model_description_xml(model(), "2024-01-02T03:04:05Z");
    let so = vec![0x7fu8; 10_000];
    let bytes = package::fmu_bytes(&md, "<html></html>", &so).unwrap();
    let cd = central_directory(&bytes);
    let names: Vec<&str> = cd.iter().map(|e| e.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "modelDescription.xml",
            "binaries/linux64/LipJaw.so",
            "documentation/index.html"
        ]
    );
    for (name, needed, method, ext) in &cd {
        assert!(*needed <= 20, "{name}: version needed {needed} (zip64?)");
        assert_eq!(*method, 8, "{name}: deflate");
        assert!(!name.contains('\\'));
        let mode = ext >> 16;
        assert_ne!(mode & 0o170000, 0o120000, "{name} is a symlink");
    }
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    let mut f = z.by_name("modelDescription.xml").unwrap();
    let mut back = String::new();
    std::io::Read::read_to_string(&mut f, &mut back).unwrap();
    assert_eq!(back, md);
}
