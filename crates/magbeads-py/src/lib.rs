//! Python binding of magbeads: the extension module `magbeads._magbeads`, which the Python
//! package `magbeads` re-exports. numpy arrays in and out, SI units, the work without the GIL,
//! errors as Python exceptions carrying the command line's messages. The physics stays in
//! `magbeads-core`; this crate only converts and calls.

mod arrays;
mod dipoles;
mod equilibrium;
mod errors;
mod field;
mod interrupt;
mod scenario;
mod simulation;
mod studies;
mod sweep;

use pyo3::prelude::*;

/// The extension module: its functions, classes and exceptions.
#[pymodule]
fn _magbeads(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ScenarioError", m.py().get_type::<errors::ScenarioError>())?;
    m.add(
        "ComputationError",
        m.py().get_type::<errors::ComputationError>(),
    )?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<dipoles::DipoleResult>()?;
    m.add_class::<simulation::Simulation>()?;
    m.add_function(wrap_pyfunction!(field::field, m)?)?;
    m.add_function(wrap_pyfunction!(dipoles::dipoles, m)?)?;
    m.add_function(wrap_pyfunction!(equilibrium::equilibrium, m)?)?;
    m.add_function(wrap_pyfunction!(studies::stretch, m)?)?;
    m.add_function(wrap_pyfunction!(studies::cell_on_chain, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    Ok(())
}
