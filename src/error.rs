//! How an error reads: its own message, then each cause's, joined by ": ".
//!
//! Every error of the crate says only what went wrong at its own level and hands its cause
//! on through [`std::error::Error::source`], never printing it as well (so no cause reads
//! twice). [`Chain`] writes the whole line, as the binary's `main` prints anyhow's chain;
//! use it where an error becomes text: a report's `failed` list, a Python exception.

use std::error::Error;
use std::fmt;

/// An error and its causes on one line: `outer: cause: root cause`.
///
/// ```
/// let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
/// let err = isolate::scene::SceneError::Io { path: "a.json".into(), source: io };
/// assert_eq!(isolate::error::Chain(&err).to_string(), "a.json: no such file");
/// ```
#[derive(Clone, Copy)]
pub struct Chain<'a>(pub &'a (dyn Error + 'static));

impl fmt::Display for Chain<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)?;
        let mut cause = self.0.source();
        while let Some(e) = cause {
            write!(f, ": {e}")?;
            cause = e.source();
        }
        Ok(())
    }
}

impl fmt::Debug for Chain<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

/// [`Chain`] as a `String`.
pub fn chain_text(err: &(dyn Error + 'static)) -> String {
    Chain(err).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("outer")]
    struct Outer(#[source] Middle);

    #[derive(Debug, thiserror::Error)]
    #[error("middle")]
    struct Middle(#[source] std::io::Error);

    #[test]
    fn each_cause_is_said_once_in_order() {
        let err = Outer(Middle(std::io::Error::other("root")));
        assert_eq!(chain_text(&err), "outer: middle: root");
    }

    #[test]
    fn a_transparent_wrapper_adds_no_words() {
        #[derive(Debug, thiserror::Error)]
        enum Wrap {
            #[error(transparent)]
            Inner(#[from] Middle),
        }
        let err = Wrap::from(Middle(std::io::Error::other("root")));
        assert_eq!(chain_text(&err), "middle: root");
    }
}
