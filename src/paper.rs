//! The reference study's tables, for reporting only (never used by the model).
//!
//! The JSON is a copy of the paper's tables kept with the tests (`tests/data/paper_tables.json`).

/// The paper's tables as JSON text.
pub const TABLES_JSON: &str = include_str!("../tests/data/paper_tables.json");

/// The parsed tables.
pub fn tables() -> serde_json::Value {
    serde_json::from_str(TABLES_JSON).expect("the stored paper tables are valid JSON")
}

/// The metric names of the tables, in column order.
pub const METRICS: [&str; 5] = ["Pu", "Pl", "W", "H", "A"];

/// The paper's (Pu, Pl, W, H, A) for a case of an experiment, by the case names of
/// [`crate::scene::experiment`] (`D1`…`S4`, `U3L2`…, `jaw10`…).
pub fn reference_values(experiment: u32, case: &str) -> Option<[f64; 5]> {
    let t = tables();
    match experiment {
        1 => {
            let layer = case.get(0..1)?;
            let ring: usize = case.get(1..)?.parse().ok()?;
            let t1 = &t["table1"];
            let mut out = [0.0; 5];
            for (k, m) in METRICS.iter().enumerate() {
                out[k] = t1[m][layer].get(ring.checked_sub(1)?)?.as_f64()?;
            }
            Some(out)
        }
        2 => {
            let (u, l) = case.strip_prefix('U')?.split_once('L')?;
            let (u, l): (u64, u64) = (u.parse().ok()?, l.parse().ok()?);
            let c = t["table2"]["cases"].as_array()?.iter().find(|c| {
                c["upper_ring"].as_u64() == Some(u) && c["lower_ring"].as_u64() == Some(l)
            })?;
            let mut out = [0.0; 5];
            for (k, m) in METRICS.iter().enumerate() {
                out[k] = c[m].as_f64()?;
            }
            Some(out)
        }
        3 => {
            let mm: f64 = case.strip_prefix("jaw")?.parse().ok()?;
            let c = t["table3"]["cases"]
                .as_array()?
                .iter()
                .find(|c| c["jaw_opening"].as_f64() == Some(mm))?;
            let mut out = [0.0; 5];
            for (k, m) in METRICS.iter().enumerate() {
                out[k] = c[m].as_f64()?;
            }
            Some(out)
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_case_has_reference_values() {
        for n in 1..=3 {
            for c in crate::scene::experiment(n).unwrap() {
                assert!(reference_values(n, &c.name).is_some(), "{n} {}", c.name);
            }
        }
        assert_eq!(reference_values(1, "D4").unwrap()[4], 74.6);
    }
}
