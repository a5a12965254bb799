//! The one error type of the core. Every fallible public function returns
//! [`CoreError`]; the Python bindings map each variant to a subclass of
//! `toposlice.ToposliceError`.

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

    /// Short machine name of the variant (used by the bindings to pick the exception class).
    pub fn kind(&self) -> &'static str {
        match self {
            CoreError::InvalidTree { .. } => "InvalidTreeError",
            CoreError::InfeasibleSingularities(_) => "InfeasibleSingularitiesError",
            CoreError::TooLarge(_) => "TooLargeError",
            CoreError::OutOfRange(_) => "OutOfRangeError",
        }
    }
}

pub type Result<T> = std::result::Result<T, CoreError>;
