"""The exceptions of flexkane."""

from __future__ import annotations

from typing import Any, List, Optional, Tuple

__all__ = ["LoadError", "SimulationError"]


class LoadError(ValueError):
    """A robot, flexibility file or scenario that cannot be used.

    The message is the CLI's diagnostics, one problem per line
    (``FILE:LINE:COL: error: ELEMENT: MESSAGE``), then the count. ``diagnostics`` holds them as
    tuples ``(file, line, column, element, message, severity)`` (line and column may be None).
    """

    def __init__(self, message: str, diagnostics: Optional[List[Tuple[Any, ...]]] = None):
        super().__init__(message)
        self.diagnostics = list(diagnostics or [])


class SimulationError(RuntimeError):
    """A run that stopped before its end time.

    ``reason`` is the stop reason as in ``summary.json`` (a dict with ``kind``:
    ``integrator_failure``, ``non_finite``, ``interrupted``, ``collision``,
    ``controller_failure``, ... and details); ``result`` is what was computed up to the stop (a
    :class:`flexkane.Result` for ``simulate`` and ``Simulator.track``, a dict ``{t, q, v}`` of
    the state reached for ``Simulator.advance_to``). An exception raised by a Python controller
    is the ``__cause__``.
    """

    def __init__(self, message: str, reason: Optional[dict] = None, result: Any = None):
        super().__init__(message)
        self.reason = dict(reason or {})
        self.result = result
