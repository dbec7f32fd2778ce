//! `lipjaw-package-fmu`: writes modelDescription.xml and documentation/index.html from the table
//! and zips them with the release cdylib into `target/fmu/LipJaw.fmu`.
//!
//! Usage: `lipjaw-package-fmu [--so PATH] [--out DIR]` or `lipjaw-package-fmu --markdown`.
//! Defaults: `--so <workspace>/target/release/libLipJaw.so`, `--out <workspace>/target/fmu`.
//! `SOURCE_DATE_EPOCH`, when set, fixes generationDateAndTime (reproducible builds).

use lipjaw_model_description::{doc, model, package, xml};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{SystemTime, UNIX_EPOCH};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lipjaw-package-fmu: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let root = manifest.parent().map_or(manifest.clone(), PathBuf::from);
    let mut so = root.join("target/release/libLipJaw.so");
    let mut out = root.join("target/fmu");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--markdown" => {
                print!("{}", doc::markdown_table(model()));
                return Ok(());
            }
            "--so" => so = args.next().ok_or("--so needs a path")?.into(),
            "--out" => out = args.next().ok_or("--out needs a directory")?.into(),
            "-h" | "--help" => {
                println!("usage: lipjaw-package-fmu [--so PATH] [--out DIR] | --markdown");
                return Ok(());
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    let secs = match std::env::var("SOURCE_DATE_EPOCH") {
        Ok(s) => s
            .parse::<u64>()
            .map_err(|e| format!("SOURCE_DATE_EPOCH: {e}"))?,
        Err(_) => SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_err(|e| e.to_string())?
            .as_secs(),
    };
    let table = model();
    let md = xml::model_description_xml(table, &xml::utc_timestamp(secs));
    let html = doc::index_html(table);
    let lib = std::fs::read(&so)
        .map_err(|e| format!("{}: {e} (build the cdylib first)", so.display()))?;
    let fmu = package::fmu_bytes(&md, &html, &lib).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let path = out.join(format!(
        "{}.fmu",
        lipjaw_model_description::MODEL_IDENTIFIER
    ));
    std::fs::write(&path, fmu).map_err(|e| format!("{}: {e}", path.display()))?;
    std::fs::write(out.join("modelDescription.xml"), &md).map_err(|e| e.to_string())?;
    println!("wrote {} (GUID {})", path.display(), table.guid());
    Ok(())
}
