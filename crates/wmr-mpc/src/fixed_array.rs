//! Fixed-length arrays in scenario files, length checked.
//!
//! serde reads `[f64; N]` as a tuple of `N` elements and leaves the rest of
//! the sequence to the format; the `toml` crate then drops the extra
//! elements without a word, so `center = [1, 2, 3]` would read as `[1, 2]`.
//! Fields holding a fixed-length array name [`exact`] (or [`exact_option`]
//! for an optional one) as their `deserialize_with`, which reads the whole
//! array and refuses any other length with serde's own message (`invalid
//! length 3, expected an array of length 2`), so the parser reports it at
//! the key with its line.

use serde::de::{Deserializer, Error as _};
use serde::Deserialize;

/// Reads an array of exactly `N` numbers.
pub(crate) fn exact<'de, D, const N: usize>(deserializer: D) -> Result<[f64; N], D::Error>
where
    D: Deserializer<'de>,
{
    let v = Vec::<f64>::deserialize(deserializer)?;
    let len = v.len();
    v.try_into()
        .map_err(|_| D::Error::invalid_length(len, &format!("an array of length {N}").as_str()))
}

/// [`exact`] for an optional array (the field also needs `#[serde(default)]`).
pub(crate) fn exact_option<'de, D, const N: usize>(
    deserializer: D,
) -> Result<Option<[f64; N]>, D::Error>
where
    D: Deserializer<'de>,
{
    exact(deserializer).map(Some)
}

#[cfg(test)]
mod tests {
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    struct Fields {
        #[serde(deserialize_with = "super::exact")]
        pair: [f64; 2],
        #[serde(default, deserialize_with = "super::exact_option")]
        maybe: Option<[f64; 3]>,
    }

    fn parse(text: &str) -> Result<Fields, String> {
        toml::from_str(text).map_err(|e| e.to_string())
    }

    #[test]
    fn the_right_length_reads_as_written() {
        let f = parse("pair = [1.0, 2.0]\nmaybe = [3.0, 4.0, 5.0]\n").unwrap();
        assert_eq!(f.pair, [1.0, 2.0]);
        assert_eq!(f.maybe, Some([3.0, 4.0, 5.0]));
        assert_eq!(parse("pair = [1, 2]\n").unwrap().maybe, None);
    }

    #[test]
    fn longer_and_shorter_arrays_are_refused_at_their_key() {
        for (text, needles) in [
            (
                "pair = [1.0, 2.0, 3.0]\n",
                ["pair", "invalid length 3", "length 2"],
            ),
            ("pair = [1.0]\n", ["pair", "invalid length 1", "length 2"]),
            (
                "pair = [1, 2]\nmaybe = [1, 2, 3, 4]\n",
                ["maybe", "invalid length 4", "length 3"],
            ),
        ] {
            let e = parse(text).unwrap_err();
            for n in needles {
                assert!(e.contains(n), "{text:?}: {n:?} not in {e}");
            }
        }
    }

    /// The plain serde array is what this module exists for: it truncates.
    #[test]
    fn a_plain_array_would_truncate() {
        #[derive(Deserialize)]
        struct Plain {
            pair: [f64; 2],
        }
        let p: Plain = toml::from_str("pair = [1.0, 2.0, 3.0]\n").unwrap();
        assert_eq!(p.pair, [1.0, 2.0]);
    }
}
