//! Fixed-length number arrays of the scene file, read strictly: serde's arrays take the
//! first N elements of a longer TOML array and drop the rest, so `eye = [1, 1, 1, 5, 5]`
//! was accepted as `[1, 1, 1]`. Here any other length, and any non-finite element, is an
//! error that toml reports with the key and line.

use serde::de::Error as _;
use serde::{Deserialize, Deserializer};

/// `#[serde(deserialize_with = "crate::scene::fixed::finite")]` on a `[f32; N]` field.
pub fn finite<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f32; N], D::Error> {
    let v = Vec::<f32>::deserialize(d)?;
    if v.len() != N {
        return Err(D::Error::custom(format!(
            "expected {N} numbers, found {}",
            v.len()
        )));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(D::Error::custom(format!("{x} is not a finite number")));
    }
    let mut out = [0.0; N];
    out.copy_from_slice(&v);
    Ok(out)
}

#[cfg(test)]
mod tests {
    #[derive(serde::Deserialize, Debug)]
    struct T {
        #[serde(deserialize_with = "super::finite")]
        v: [f32; 3],
    }

    /// Three numbers pass; two, four, a NaN or an infinity are refused.
    #[test]
    fn only_the_right_length_of_finite_numbers_passes() {
        assert_eq!(
            toml::from_str::<T>("v = [1, 2, 3]").unwrap().v,
            [1.0, 2.0, 3.0]
        );
        for bad in [
            "v = [1, 2]",
            "v = [1, 2, 3, 4]",
            "v = [1, nan, 3]",
            "v = [1, 2, inf]",
        ] {
            assert!(toml::from_str::<T>(bad).is_err(), "{bad} was accepted");
        }
    }
}
