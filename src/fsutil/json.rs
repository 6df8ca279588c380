//! The one way the crate serialises JSON for a file: the bytes, or an error naming what
//! could not be written (never an empty file in its place).

/// A value that could not be serialised.
#[derive(Debug, thiserror::Error)]
#[error("serialising {what} as JSON")]
pub struct JsonError {
    /// What was being serialised ("the manifest", "a sample's states", ...).
    pub what: &'static str,
    /// The cause.
    #[source]
    pub source: serde_json::Error,
}

/// Pretty-printed, with a final newline.
pub(crate) fn pretty<T: serde::Serialize + ?Sized>(
    what: &'static str,
    v: &T,
) -> Result<Vec<u8>, JsonError> {
    let mut bytes = serde_json::to_vec_pretty(v).map_err(|source| JsonError { what, source })?;
    bytes.push(b'\n');
    Ok(bytes)
}

/// On one line, with no final newline (a member of a larger file or archive).
pub(crate) fn compact<T: serde::Serialize + ?Sized>(
    what: &'static str,
    v: &T,
) -> Result<Vec<u8>, JsonError> {
    serde_json::to_vec(v).map_err(|source| JsonError { what, source })
}

/// On one line, with a final newline (a JSON Lines record, or a file read whole by programs).
pub(crate) fn line<T: serde::Serialize + ?Sized>(
    what: &'static str,
    v: &T,
) -> Result<Vec<u8>, JsonError> {
    let mut bytes = compact(what, v)?;
    bytes.push(b'\n');
    Ok(bytes)
}

/// As a `serde_json::Value`, to be edited before it is written.
pub fn value<T: serde::Serialize + ?Sized>(
    what: &'static str,
    v: &T,
) -> Result<serde_json::Value, JsonError> {
    serde_json::to_value(v).map_err(|source| JsonError { what, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_json_cannot_hold_is_an_error_naming_it() {
        // A map with non-string keys cannot be a JSON object.
        let map: std::collections::BTreeMap<(u8, u8), u8> = [((1, 2), 3)].into();
        let e = pretty("the test's map", &map).unwrap_err();
        // The message says what; the cause follows in the chain, once.
        assert_eq!(e.to_string(), "serialising the test's map as JSON");
        let text = crate::error::chain_text(&e);
        assert!(
            text.starts_with("serialising the test's map as JSON: ") && text.len() > 40,
            "{text}"
        );
        assert!(line("x", &map).is_err() && value("x", &map).is_err());
        assert_eq!(pretty("x", &[1, 2]).unwrap(), b"[\n  1,\n  2\n]\n");
        assert_eq!(line("x", &[1, 2]).unwrap(), b"[1,2]\n");
        assert_eq!(compact("x", &[1, 2]).unwrap(), b"[1,2]");
    }
}
