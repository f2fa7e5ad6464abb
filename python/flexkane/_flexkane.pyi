"""Type stub of the compiled module `flexkane._flexkane` (re-exported by `flexkane`).

Units: SI (s, m, rad, kg, N, N·m, J, Hz). Vectors of length `nq` are in `Model.coordinates`
order; per-joint vectors are in `Model.joints` order.
"""

from os import PathLike
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "PathLike[str]"]
_Vec = npt.ArrayLike
_F64 = npt.NDArray[np.float64]

class Model:
    """A robot model (immutable), built by `load`."""

    @property
    def name(self) -> str: ...
    @property
    def coordinates(self) -> List[str]:
        """Coordinate names in the CLI's order (motors, joints, modes)."""
    @property
    def nq(self) -> int:
        """Number of generalized coordinates."""
    @property
    def nv(self) -> int:
        """Number of generalized speeds (= nq)."""
    @property
    def joints(self) -> List[str]:
        """Moving joints, tree order (the order of per-joint torques)."""
    @property
    def links(self) -> List[str]:
        """Links that carry a body frame, tree order."""
    @property
    def flexible_links(self) -> List[str]: ...
    @property
    def actuated(self) -> List[int]:
        """Per joint: the coordinate its actuator acts on (motor of a flexible joint)."""
    @property
    def joint_coordinates(self) -> List[int]:
        """Per joint: its link-side coordinate θ."""
    @property
    def gravity(self) -> _F64:
        """Gravity in the world frame [m/s²]."""
    def index(self, name: str) -> int: ...
    def generalized_forces(self, tau: Union[_Vec, Mapping[str, float]]) -> _F64:
        """Length-nq generalized forces [N·m, N] from per-joint torques."""
    def vector(self, values: Mapping[str, float]) -> _F64:
        """Length-nq coordinate vector from {name: value}."""
    def create_data(self) -> Data: ...
    def with_gravity(self, gravity: Sequence[float]) -> Model: ...
    def rigid_counterpart(self) -> Model: ...

class Data:
    """Workspace of the algorithms for one model (create with `Model.create_data`)."""

class PD:
    """Rust PD law per joint: tau = kp·(target − q[actuated]) − kd·v[actuated]."""

    def __init__(self, kp: Sequence[float], kd: Sequence[float], target: Sequence[float]) -> None: ...

def load(urdf: _Path, flex: Optional[_Path] = None, package_paths: Sequence[_Path] = ()) -> Model:
    """Load a URDF (+ flexibility YAML); raises `LoadError` with every problem."""

def forward_dynamics(model: Model, data: Data, q: _Vec, v: _Vec, tau: _Vec) -> _F64:
    """Accelerations [rad/s², m/s²] (length nq)."""

def inverse_dynamics(model: Model, data: Data, q: _Vec, v: _Vec, a: _Vec) -> _F64:
    """Generalized forces [N·m, N] (length nq) producing `a`."""

def mass_matrix(model: Model, data: Data, q: _Vec) -> _F64:
    """M(q), nq × nq."""

def energy(model: Model, data: Data, q: _Vec, v: _Vec) -> Dict[str, float]:
    """kinetic, gravity, bending, joint_springs, total [J]."""

def tip_deflections(model: Model, data: Data, q: _Vec) -> Dict[str, _F64]:
    """{flexible link: [y, z] tip displacement in the beam frame [m]}."""

def natural_modes(
    model: Model, q: Optional[Union[_Vec, Mapping[str, float]]] = None, motors: str = "locked"
) -> Tuple[_F64, _F64]:
    """(frequencies [Hz], shapes nq × modes)."""

def _simulate(path: _Path, **overrides: Any) -> Tuple[List[str], _F64, str, List[str]]: ...

class Simulator:
    def __init__(
        self,
        model: Model,
        integrator: str = "radau5",
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        step: Optional[float] = None,
        gravity: Optional[Sequence[float]] = None,
        motors_locked: bool = False,
    ) -> None:
        """`rtol=None`: 1e-2 for radau5 (which tightens it to 4.6e-3 internally), 1e-3 for the
        other methods. `atol=None`: 1e-3 of each state component's characteristic magnitude (the
        link's deflection under its weight and what it carries), as `flexkane simulate` defaults
        to."""
    def reset(
        self,
        q: Optional[Union[_Vec, Mapping[str, float]]] = None,
        v: Optional[Union[_Vec, Mapping[str, float]]] = None,
    ) -> None:
        """Back to t = 0 at `q`, `v`; counters zeroed; the next `advance_to` starts a new
        integrator session."""
    @property
    def t(self) -> float:
        """Current time [s]."""
    @property
    def q(self) -> _F64: ...
    @property
    def v(self) -> _F64: ...
    @property
    def stats(self) -> Dict[str, int]: ...
    def advance_to(self, t: float, tau: Optional[Union[_Vec, Mapping[str, float]]] = None) -> None:
        """Advance to `t` [s], `tau` (per joint) held; one integrator session across calls (a
        new `tau` is told to it as a control tick); lock released."""
    def _track(
        self,
        t_end: Optional[float],
        controller: Union[Callable[[float, _F64, _F64], _Vec], PD],
        rate: Optional[float] = None,
        dt: Optional[float] = None,
        scenario: Optional[_Path] = None,
    ) -> Tuple[List[str], _F64, Dict[str, Any]]:
        """The engine of `flexkane.Simulator.track(scenario=None, controller=None, t_end=None,
        rate=None, dt=None) -> Result` (the public method, in `flexkane/__init__.py`): with
        `scenario`, back to t = 0 at its start, and `t_end`, `rate` [Hz], `dt` [s] default to
        its `duration`, `controller.rate`, `output.dt`; without, from the current state to
        `t_end`, 1000 Hz, rows every 1/rate."""
