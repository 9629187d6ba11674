//! Cells: the red cell's resting shape (Evans–Fung) or a sphere (a white or a tumour cell), the mesh of nodes and springs that
//! models it ([`model::CellModel`]), and the cell placed among the particles ([`body::CellBody`]).

pub mod body;
#[cfg(test)]
mod capsule_tests;
pub mod drag;
pub mod mesh;
pub mod mills;
pub mod model;
pub mod shape;

pub use mesh::{Mesh, MeshKind};
pub use shape::{CellShape, EvansFung};
