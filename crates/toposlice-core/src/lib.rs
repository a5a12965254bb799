//! toposlice-core: enumeration and exact counting of contour correspondences between two
//! parallel slices, after Owada, Shinagawa and Nielsen, "Enumeration of contour correspondence"
//! (2003). See `SPEC.md` of the project for every term.
//!
//! - [`tree`]: contour trees as parent lists, validated.
//! - [`transform`]: the transforms of one side (E0 set + valid block partition), generated lazily.
//! - [`shape`]: rooted trees up to isomorphism (canonical codes, automorphisms).
//! - [`count`]: exact counting without enumerating (big integers).
//! - [`enumerate`]: a streaming, deterministic enumeration of candidates.
//! - [`rank`]: the objectives and the exact k-best search; [`components`]: candidates from
//!   their components; [`priced`]: the priced whole-stack programme.
//! - [`geometry`]: planar predicates and tolerances; [`tiling`]: bands between contours;
//!   [`meshcheck`]: crossings, untangling and the topology of a triangle mesh;
//!   [`voxelize`]: voxel masks of closed meshes; [`hermite`]: the interpolating smoothing;
//!   [`morph`]: the morph part of a junction or a dome (fields, levels, extraction, checks);
//!   [`text`]: numbers written as text (DICOM decimal strings); [`threads`]: whether a kernel
//!   may use rayon's threads from the calling one.

mod bits;
pub mod components;
pub mod count;
pub mod enumerate;
pub mod error;
pub mod geometry;
pub mod hermite;
pub mod meshcheck;
pub mod marching;
pub mod meshtopo;
pub mod morph;
pub mod priced;
pub mod rank;
pub mod reach;
pub mod shape;
pub mod text;
pub mod threads;
pub mod tiling;
pub mod transform;
pub mod tree;
pub mod voxelize;

pub use count::{census, count, count_with_blocks, min_singularities};
pub use enumerate::{Candidate, CandidateStream};
pub use error::{CoreError, Result, Side};
pub use transform::{Fate, SingularKind, SingularPoint, Transform, TransformGen};
pub use tree::ContourTree;

#[cfg(test)]
mod testing;
