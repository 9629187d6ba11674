"""magbeads from Python: the magnet's field, the dipolar solvers and the dynamics of magnetic
bead chains in a microfluidic filter, with numpy arrays in SI units.

Example:
    >>> import magbeads
    >>> s = magbeads.Scenario.default()
    >>> B, grad = magbeads.field(s, [[0.0, 1e-3, 0.0]])
    >>> rows = magbeads.equilibrium(s, chi=[0.4], bias_T=[0.0])

Every function and class has a docstring with an example: ``help(magbeads.dipoles)``.
Errors: :class:`ScenarioError` (a ``ValueError``) for a scenario or value magbeads refuses,
:class:`ComputationError` (a ``RuntimeError``) for a computation that could not go on.
"""

from ._magbeads import (
    ComputationError,
    DipoleResult,
    Scenario,
    ScenarioError,
    Simulation,
    __version__,
    cell_on_chain,
    dipoles,
    equilibrium,
    field,
    stretch,
    sweep,
)

__all__ = [
    "ComputationError",
    "DipoleResult",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "__version__",
    "cell_on_chain",
    "dipoles",
    "equilibrium",
    "field",
    "stretch",
    "sweep",
]
