//! The red blood cell: its resting shape (Evans–Fung) and the mesh of nodes and springs that
//! models it.

pub mod body;
pub mod drag;
pub mod mesh;
pub mod mills;
pub mod shape;

pub use mesh::{Mesh, MeshKind};
pub use shape::EvansFung;
