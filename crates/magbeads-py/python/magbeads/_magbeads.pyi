"""Type stubs of the extension module (the docstrings are in the module itself)."""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
Vectors = npt.NDArray[np.float64]

class ScenarioError(ValueError): ...
class ComputationError(RuntimeError): ...

class Scenario:
    @staticmethod
    def default() -> Scenario: ...
    @staticmethod
    def load(path: Union[str, PathLike[str]]) -> Scenario: ...
    @staticmethod
    def from_toml(text: str, origin: str = "<string>") -> Scenario: ...
    def set(self, key: str, value: Any) -> None: ...
    def to_toml(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def check(self) -> Dict[str, float]: ...
    def __getitem__(self, key: str) -> Any: ...
    @property
    def seed(self) -> int: ...

class DipoleResult:
    field: Optional[Vectors]
    force: Optional[Vectors]
    torque: Optional[Vectors]
    energy: Optional[float]
    solver: str
    parameters: Dict[str, float]
    plan: Optional[Dict[str, Any]]
    estimated_force_error: float
    measured_force_error: float
    measured_field_error: Optional[float]
    tuning_s: float
    evaluation_s: float
    stage_s: Dict[str, float]

def field(scenario: Scenario, points: ArrayLike) -> Tuple[Vectors, npt.NDArray[np.float64]]: ...
def dipoles(
    positions: ArrayLike,
    moments: ArrayLike,
    *,
    box: Optional[Tuple[float, float, float]] = None,
    solver: str = "auto",
    accuracy: float = 1e-4,
    want: Sequence[str] = ("field", "force", "torque", "energy"),
    repeat: int = 1,
    plan: Optional[Dict[str, Any]] = None,
) -> DipoleResult: ...
def equilibrium(
    scenario: Scenario,
    chi: Optional[Sequence[float]] = None,
    bias_T: Optional[Sequence[float]] = None,
) -> List[Dict[str, Any]]: ...

def stretch(
    scenario: Scenario,
    forces_N: Optional[Sequence[float]] = None,
    tolerance_m_per_s: float = 1e-7,
) -> Dict[str, Any]: ...
def cell_on_chain(
    scenario: Scenario,
    hold: str = "fixed",
    chain_beads: int = 10,
    upstream_m: float = 20e-6,
    offset_x_m: float = 1e-6,
    duration_s: float = 0.3,
    sample_interval_s: float = 1e-4,
) -> Dict[str, Any]: ...

class Simulation:
    def __init__(self, scenario: Scenario, positions: Optional[ArrayLike] = None) -> None: ...
    def step(self) -> float: ...
    def run(
        self,
        until_s: Optional[float] = None,
        every_s: Optional[float] = None,
        callback: Optional[Callable[[Simulation], Optional[bool]]] = None,
        progress: bool = True,
    ) -> None: ...
    @property
    def time_s(self) -> float: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def steps(self) -> int: ...
    @property
    def positions(self) -> Vectors: ...
    @property
    def moments(self) -> Vectors: ...
    @property
    def forces(self) -> Vectors: ...
    @property
    def velocities(self) -> Vectors: ...
    @property
    def ids(self) -> npt.NDArray[np.uint32]: ...
    @property
    def species(self) -> npt.NDArray[np.uint32]: ...
    @property
    def species_table(self) -> List[Dict[str, Any]]: ...
    @property
    def scenario(self) -> Scenario: ...
    @property
    def dipole_tunings(self) -> List[Dict[str, Any]]: ...
    def chains(self) -> Dict[str, Any]: ...
    def observables(self) -> Dict[str, Any]: ...
    def save_checkpoint(self, path: Union[str, PathLike[str]]) -> None: ...
    @staticmethod
    def resume(path: Union[str, PathLike[str]]) -> Simulation: ...
def sweep(
    path: Union[str, "PathLike[str]"],
    out: Optional[Union[str, "PathLike[str]"]] = None,
    *,
    jobs: Optional[int] = None,
    resume: bool = False,
    branch: bool = True,
    shard: Optional[str] = None,
    progress: bool = True,
) -> Dict[str, Any]: ...
