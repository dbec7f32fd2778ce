//! The FMU archive: `modelDescription.xml`, `binaries/linux64/LipJaw.so`,
//! `documentation/index.html`; deflate, "version needed" 2.0 (no zip64), forward slashes, fixed
//! timestamps (so the archive depends on its contents only).

use crate::MODEL_IDENTIFIER;
use std::io::{Cursor, Write};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

/// Path of the shared library inside the FMU.
pub fn binary_path() -> String {
    format!("binaries/linux64/{MODEL_IDENTIFIER}.so")
}

/// Zips the FMU in memory: XML, documentation and the shared library's bytes.
pub fn fmu_bytes(
    model_description: &str,
    index_html: &str,
    so: &[u8],
) -> zip::result::ZipResult<Vec<u8>> {
    let mut z = ZipWriter::new(Cursor::new(Vec::new()));
    let opts = |mode: u32| {
        SimpleFileOptions::default()
            .compression_method(CompressionMethod::Deflated)
            .last_modified_time(DateTime::default())
            .large_file(false)
            .unix_permissions(mode)
    };
    let entries: [(String, &[u8], u32); 3] = [
        (
            "modelDescription.xml".into(),
            model_description.as_bytes(),
            0o644,
        ),
        (binary_path(), so, 0o755),
        (
            "documentation/index.html".into(),
            index_html.as_bytes(),
            0o644,
        ),
    ];
    for (name, data, mode) in entries {
        z.start_file(name, opts(mode))?;
        z.write_all(data)?;
    }
    Ok(z.finish()?.into_inner())
}
