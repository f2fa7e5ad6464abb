"""flexkane: dynamics and simulation of robots with flexible links and flexible joints.

Pinocchio-shaped: ``model = flexkane.load(urdf, flex)``, ``data = model.create_data()``, then
free functions on ``(model, data, ...)`` with NumPy arrays in and out
(:func:`forward_dynamics`, :func:`inverse_dynamics`, :func:`mass_matrix`, :func:`energy`,
:func:`tip_deflections`, :func:`natural_modes`); :func:`simulate` runs a scenario file or a URDF
exactly as ``flexkane simulate`` does; :class:`Simulator` advances a state under held torques or
runs a Python controller at a rate.

Units: SI throughout (s, m, rad, kg, N, N·m, J, Hz). Coordinates are in the CLI's order
(``model.coordinates``): motor coordinates of flexible joints, joint coordinates, modal
coordinates.
"""

from __future__ import annotations

import json
from os import PathLike
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _flexkane
from ._errors import LoadError, SimulationError
from ._flexkane import (
    PD,
    Data,
    Model,
    energy,
    forward_dynamics,
    inverse_dynamics,
    load,
    mass_matrix,
    natural_modes,
    tip_deflections,
)

__all__ = [
    "LoadError",
    "SimulationError",
    "Model",
    "Data",
    "PD",
    "Result",
    "Simulator",
    "load",
    "forward_dynamics",
    "inverse_dynamics",
    "mass_matrix",
    "energy",
    "tip_deflections",
    "natural_modes",
    "simulate",
]

__version__ = "0.1.0"

PathArg = Union[str, "PathLike[str]"]


class Result:
    """Rows of a run: ``t`` [s], ``columns`` (the ``states.csv`` header), ``values`` (2-D array,
    one row per sample), ``result[name]`` (one column), ``summary`` (dict: the ``summary.json``
    content for :func:`simulate`; stop reason and counters for :meth:`Simulator.track`) and
    ``files`` (written files, when an output directory was asked for)."""

    __slots__ = ("columns", "values", "summary", "files", "_index")

    def __init__(
        self,
        columns: Sequence[str],
        values: np.ndarray,
        summary: Optional[Dict[str, Any]] = None,
        files: Sequence[str] = (),
    ) -> None:
        self.columns: List[str] = list(columns)
        self.values: np.ndarray = values
        self.summary: Dict[str, Any] = dict(summary or {})
        self.files: List[str] = list(files)
        self._index = {c: i for i, c in enumerate(self.columns)}

    @property
    def t(self) -> np.ndarray:
        """Sample times [s]."""
        return self.values[:, 0]

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.values[:, self._index[name]]
        except KeyError:
            raise KeyError(
                f"no column {name!r}; the columns are: {', '.join(self.columns)}"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return int(self.values.shape[0])

    def __repr__(self) -> str:
        stop = self.summary.get("stop", {}).get("kind", "?")
        return f"Result({len(self)} rows x {len(self.columns)} columns, stop: {stop})"

    def to_pandas(self) -> Any:
        """The rows as a ``pandas.DataFrame`` (columns as in ``states.csv``); needs pandas."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Result.to_pandas needs pandas: pip install pandas") from e
        return pd.DataFrame(self.values, columns=self.columns)


def _stop_message(summary: Dict[str, Any]) -> str:
    stop = summary.get("stop", {})
    kind = stop.get("kind", "unknown")
    details = ", ".join(f"{k}={v}" for k, v in stop.items() if k != "kind")
    return f"{kind}: {details}" if details else kind


def simulate(
    path: PathArg,
    *,
    t_end: Optional[float] = None,
    integrator: Optional[str] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    step: Optional[float] = None,
    dt: Optional[float] = None,
    flex: Optional[PathArg] = None,
    motors_locked: bool = False,
    gravity: Optional[Sequence[float]] = None,
    set: Optional[Mapping[str, float]] = None,
    tau: Optional[Mapping[str, float]] = None,
    out: Optional[PathArg] = None,
    plots: bool = True,
    package_paths: Iterable[PathArg] = (),
    atol_scaled: Optional[float] = None,
) -> Result:
    """Run a scenario YAML or a URDF as ``flexkane simulate`` does and return its rows.

    Keyword arguments are the CLI's overrides: ``t_end`` [s], ``integrator`` (a name of
    ``flexkane integrators``), ``rtol``, ``atol`` (one value for every component) or
    ``atol_scaled`` (a fraction of each component's characteristic magnitude, the CLI's
    ``--atol-scaled``; the default is 1e-3), ``step`` (fixed step [s]), ``dt`` (sample
    interval [s]), ``flex`` (flexibility YAML), ``motors_locked``, ``gravity`` [m/s²],
    ``set={coordinate: value}`` (initial q [rad, m]), ``tau={joint: value}`` (constant torque
    [N·m]). Files (``states.csv``, ``summary.json`` and, unless ``plots=False``, the plots) are
    written only when ``out`` is given. The values are those of the CLI's ``states.csv``, digit
    for digit. The interpreter lock is released during the run.

    Raises :class:`LoadError` for bad input and :class:`SimulationError` (with the partial
    ``Result``) when the run stops early.
    """
    columns, values, summary_json, files = _flexkane._simulate(
        path,
        t_end=t_end,
        integrator=integrator,
        rtol=rtol,
        atol=atol,
        step=step,
        dt=dt,
        flex=flex,
        motors_locked=motors_locked,
        gravity=None if gravity is None else [float(g) for g in gravity],
        set=None if set is None else {str(k): float(v) for k, v in set.items()},
        tau=None if tau is None else {str(k): float(v) for k, v in tau.items()},
        out=out,
        plots=plots,
        package_paths=[str(p) for p in package_paths],
        atol_scaled=atol_scaled,
    )
    result = Result(columns, values, json.loads(summary_json), files)
    if result.summary.get("stop", {}).get("kind") != "completed":
        final = result.summary.get("final_time")
        raise SimulationError(
            f"the run stopped early at t = {final} s: {_stop_message(result.summary)} "
            "(rows so far are in .result)",
            result.summary.get("stop"),
            result,
        )
    return result


Controller = Union[Callable[[float, np.ndarray, np.ndarray], Any], PD]


class Simulator(_flexkane.Simulator):
    """A simulation of one model: ``reset(q, v)``, ``advance_to(t, tau)`` (tau held over the
    interval, one integrator session across the calls) and ``track(scenario, controller)`` /
    ``track(controller=..., t_end=...)`` (a controller at a rate with a zero-order hold).
    ``t`` [s], ``q``, ``v`` and ``stats`` give the current state and counters.

    ``Simulator(model, integrator="radau5", rtol=1e-6, atol=1e-8, step=None, gravity=None,
    motors_locked=False)``.
    """

    def track(
        self,
        scenario: Union[PathArg, float, None] = None,
        controller: Optional[Controller] = None,
        t_end: Optional[float] = None,
        rate: Optional[float] = None,
        dt: Optional[float] = None,
    ) -> Result:
        """Run ``controller(t, q, v) -> tau`` (NumPy arrays in: time [s], coordinates and rates
        of length nq; one torque per joint out, as in ``model.joints``, [N·m] or [N]) every
        ``1/rate`` s, the torque held between ticks; or a :class:`PD` (the same law in Rust).
        Returns the rows every ``dt`` [s]: ``t``, coordinates, ``<name>_dot``, ``tau.<joint>``
        (applied), and in ``summary`` the counters, ``stop``, ``final_time`` and the time spent
        in the Python controller.

        Without a scenario the run goes from the current state to ``t_end`` [s]; ``rate``
        defaults to 1000 Hz and ``dt`` to ``1/rate``. ``track(t_end, controller)`` (a number
        first) is the same as ``track(controller=controller, t_end=t_end)``.

        With ``scenario`` (a tracking scenario YAML, as ``flexkane track`` reads, for the robot
        of this Simulator: same coordinates, same gravity) the controller replaces the file's
        ``controller`` block: the simulator goes back to t = 0 at the scenario's start (at rest
        in static equilibrium at its ``initial`` link angles, with its ``initial`` speeds, as
        ``flexkane track`` starts; counters reset), and ``t_end``, ``rate`` and ``dt`` default
        to its ``duration``, ``controller.rate`` [Hz] and ``output.dt``. The file's ``inputs``
        torques and series are added to the controller's as a disturbance, its ``allocation``
        QP limits the controller's torques, and against its ``reference`` the tracking metrics
        are computed (``summary["tracking"]``: RMS and max error per joint, residual tip
        vibration, ...; ``summary["thresholds_exceeded"]`` against its ``thresholds``). The
        controller always gets the full state (the block's ``sensing``, ``kind`` and gains are
        its own business). The model and the integrator are this Simulator's; no files are
        written. Blocks ``flexkane track`` does not run (``collision``, locked motors) raise
        :class:`LoadError`.

        Raises :class:`SimulationError` with the partial ``Result`` when the run fails (a
        controller exception is its ``__cause__``)."""
        if isinstance(scenario, (int, float)) and not isinstance(scenario, bool):
            if t_end is not None:
                raise TypeError("track: t_end given twice (first argument and t_end=)")
            scenario, t_end = None, float(scenario)
        if controller is None:
            raise TypeError("track: a controller is required (controller=...)")
        if scenario is None and t_end is None:
            raise TypeError("track: give a scenario file or t_end [s]")
        try:
            columns, values, info = self._track(
                t_end, controller, rate, dt, None if scenario is None else str(scenario)
            )
        except SimulationError as e:
            if isinstance(e.result, tuple):
                e.result = Result(*e.result)
            raise
        return Result(columns, values, info)
