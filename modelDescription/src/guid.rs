//! The GUID: a 128-bit FNV-1a hash of the variable table and the unit definitions, formatted as
//! `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}`.
//!
//! Any change of a name, value reference, type, causality, variability, initial, start value,
//! bound or unit changes the GUID, so an importer can never pair a binary with a
//! modelDescription.xml from another table.

use crate::table::Variable;
use crate::units::UNITS;

const FNV128_OFFSET: u128 = 0x6c62272e07bb014262b821756295c58d;
const FNV128_PRIME: u128 = 0x0000000001000000000000000000013b;

/// FNV-1a, 128 bit: h ← (h ⊕ byte) · p mod 2¹²⁸.
pub fn fnv1a_128(bytes: &[u8]) -> u128 {
    bytes.iter().fold(FNV128_OFFSET, |h, &b| {
        (h ^ u128::from(b)).wrapping_mul(FNV128_PRIME)
    })
}

/// Formats 128 bits as a braced, hyphenated hex GUID.
pub fn format_guid(h: u128) -> String {
    let x = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &x[0..8],
        &x[8..12],
        &x[12..16],
        &x[16..20],
        &x[20..32]
    )
}

/// The GUID of a table: the hash of a canonical text of every variable and unit.
pub fn guid_of(vars: &[Variable]) -> String {
    let mut text = String::from("LipJaw FMI 2.0 CS\n");
    for v in vars {
        // Debug output of every field is canonical enough: it is deterministic and includes
        // every attribute that reaches the XML.
        text.push_str(&format!(
            "{}|{}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{}\n",
            v.name,
            v.value_reference,
            v.var_type,
            v.causality,
            v.variability,
            v.initial,
            v.start,
            v.min,
            v.max,
            v.nominal,
            v.quantity,
            v.unit,
            v.display_unit,
            v.description
        ));
    }
    for u in UNITS {
        text.push_str(&format!("{u:?}\n"));
    }
    format_guid(fnv1a_128(text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_128_known_vectors() {
        // Reference values of the FNV specification (draft-eastlake-fnv).
        assert_eq!(fnv1a_128(b""), FNV128_OFFSET);
        assert_eq!(fnv1a_128(b"a"), 0xd228cb696f1a8caf78912b704e4a8964);
    }

    #[test]
    fn guid_format() {
        let g = format_guid(0x0123456789abcdef0011223344556677);
        assert_eq!(g, "{01234567-89ab-cdef-0011-223344556677}");
    }
}
