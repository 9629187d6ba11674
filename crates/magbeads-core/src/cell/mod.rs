//! The red blood cell: its resting shape (Evans–Fung), the mesh of nodes and springs that
//! models it ([`model::CellModel`]), and the cell placed among the particles ([`body::CellBody`]).

pub mod body;
pub mod drag;
pub mod mesh;
pub mod mills;
pub mod model;
pub mod shape;

pub use mesh::{Mesh, MeshKind};
pub use shape::EvansFung;
