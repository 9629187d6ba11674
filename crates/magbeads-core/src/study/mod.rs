//! Studies: analyses that combine the pipeline's stages into the paper's results.

pub mod cell_chain;
pub mod equilibrium;
pub mod held_chain;
pub mod stretch;
