//! The one error type of the core. Every fallible public function returns
//! [`CoreError`]; the Python bindings map each variant to a subclass of
//! `toposlice.ToposliceError` by an exhaustive `match` (`toposlice-py/src/errors.rs`), so a
//! new variant does not compile until it has its Python class.

use thiserror::Error;

/// Which slice of an interspace a tree belongs to (for messages).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    Lower,
    Upper,
}

impl Side {
    pub fn name(self) -> &'static str {
        match self {
            Side::Lower => "lower",
            Side::Upper => "upper",
        }
    }
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CoreError {
    /// A parent list that is not a rooted forest under the VHC.
    #[error("{context}invalid contour tree: {reason}")]
    InvalidTree { context: String, reason: String },

    /// A requested number of singular points that no candidate has.
    #[error("{0}")]
    InfeasibleSingularities(String),

    /// The exact computation would exceed what this version can do in reasonable time/memory.
    #[error("{0}")]
    TooLarge(String),

    /// An index or argument outside its range (e.g. a candidate index).
    #[error("{0}")]
    OutOfRange(String),

    /// An argument of the wrong shape or kind (arrays of the wrong width, indices that refer
    /// to nothing, an unknown objective or weight name).
    #[error("{0}")]
    InvalidArgument(String),

    /// A broken invariant of the core itself (a bug: please report).
    #[error("internal error in toposlice core (please report): {0}")]
    Internal(String),
}

impl CoreError {
    pub(crate) fn tree(side: Option<Side>, reason: impl Into<String>) -> Self {
        CoreError::InvalidTree {
            context: match side {
                Some(s) => format!("{s} slice: "),
                None => String::new(),
            },
            reason: reason.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, CoreError>;
