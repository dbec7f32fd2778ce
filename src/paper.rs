//! The reference study's tables, for reporting only (never used by the model).
//!
//! The JSON is a copy of the paper's tables kept with the tests (`tests/data/paper_tables.json`).

/// The paper's tables as JSON text.
pub const TABLES_JSON: &str = include_str!("../tests/data/paper_tables.json");

/// The parsed tables.
pub fn tables() -> serde_json::Value {
    serde_json::from_str(TABLES_JSON).expect("the stored paper tables are valid JSON")
}
