//! Physics library of magbeads: the magnet's field, induced moments, dipolar interactions,
//! fluid drag and the studies built from them. SI units everywhere (metre, second, kilogram,
//! ampere, tesla); no I/O, no CLI, no plotting.
//!
//! The simulation is a pipeline of stages, each one module:
//! [`field`] (sheets + bias → B, ∇B) → [`moment`] (B → m) → [`dipole`] (m → bead-bead B, F, τ)
//! → [`fluid`] (drag) → [`study`] (analyses that combine them).
#![warn(missing_docs)]

pub mod analysis;
pub mod cell;
pub mod chain_links;
pub mod checkpoint;
pub mod constants;
pub mod dipole;
pub mod dynamics;
pub mod field;
pub mod fluid;
pub mod hydro;
pub mod moment;
pub mod mutual;
pub mod numbers;
pub mod response;
pub mod run;
pub mod scenario;
pub mod study;
pub mod traffic;
mod union_find;

pub use glam::{DMat3, DVec3};
