//! The specialisation constants' IDs and meanings, one table for every stage
//! (`spec_table.rs`, which build.rs also reads to define `SPEC_<NAME>` for the GLSL).

include!("spec_table.rs");

/// The row of `id`, if the table has one.
pub fn by_id(id: u32) -> Option<&'static SpecConstant> {
    SPEC_CONSTANTS.iter().find(|c| c.id == id)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One ID, one row; one name, one row; the `id` constants are the rows' IDs.
    #[test]
    fn ids_and_names_are_unique() {
        for (k, a) in SPEC_CONSTANTS.iter().enumerate() {
            for b in &SPEC_CONSTANTS[k + 1..] {
                assert_ne!(a.id, b.id, "{} and {} share an ID", a.name, b.name);
                assert_ne!(a.name, b.name);
            }
        }
        assert_eq!(by_id(id::TERMINATE).map(|c| c.name), Some("TERMINATE"));
        assert_eq!(
            by_id(id::COLOR_TEXTURE).map(|c| c.kind),
            Some(SpecKind::Bool)
        );
    }
}
