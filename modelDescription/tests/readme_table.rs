//! The README's variable table is the generated one (never retyped): regenerate it with
//! `cargo run -p lipjaw-model-description --bin lipjaw-package-fmu -- --markdown`.

#[test]
fn readme_variable_table_matches_the_variable_table() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
    let (begin, end) = ("<!-- BEGIN VARIABLES -->\n", "<!-- END VARIABLES -->");
    let start = readme
        .find(begin)
        .expect("README has a BEGIN VARIABLES marker")
        + begin.len();
    let stop = readme
        .find(end)
        .expect("README has an END VARIABLES marker");
    let generated =
        lipjaw_model_description::doc::markdown_table(lipjaw_model_description::model());
    assert_eq!(
        readme[start..stop].trim(),
        generated.trim(),
        "README variable table is stale"
    );
}
