"""The result of a tool-tip computation, whichever path made it (the receptance coupling of assembly/, the
FEM reference of fem/): ``ToolTipFrf``, the FRF H, and the 4×4 R formed on demand. It lives here, below
both, so that the FEM reference does not import the code it checks."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import figures
from .frf_files import write_frf

__all__ = ["ToolTipFrf"]


class _OnDemand:
    """Dataclass field whose value may be given as a zero-argument callable: it is called on the
    first access and its result kept (the 4×4 station-order R is rarely read, H always)."""

    def __set_name__(self, owner, name):
        self.key = "_" + name

    def __get__(self, obj, owner=None):
        if obj is None:
            raise AttributeError(self.key)  # no default value for the dataclass
        v = obj.__dict__[self.key]
        if callable(v):
            v = obj.__dict__[self.key] = v()
        return v

    def __set__(self, obj, value):
        obj.__dict__[self.key] = value


@dataclass(frozen=True)
class ToolTipFrf:
    """Tool-tip receptance. frequency_hz (n,) Hz; H (n, 2, 2) m/N, H[:, i, j] = displacement i per
    force j (x = 0, y = 1); R (n, 4, 4) in station order (ux, θy, uy, θx), formed when first read
    (it may be passed as a callable returning it); speed_rpm rev/min."""
    frequency_hz: np.ndarray
    H: np.ndarray
    R: np.ndarray = _OnDemand()
    speed_rpm: float
    tool_id: str
    method: str

    def plot(self, ax=None, *, entries=None, **style):
        """|H| (m/N) and phase (deg) against frequency (Hz); ax: (magnitude, phase) axes or None."""
        title = f"tool {self.tool_id}, {self.speed_rpm:g} rpm ({self.method})"
        return figures.draw_frf(self.frequency_hz, self.H, ax, entries=entries, title=title, **style)

    def to_npz(self, path) -> None:
        """npz with frequency_hz (n,) Hz, H (n, 2, 2) m/N, speed_rpm, tool_id, method (read_frf reads it)."""
        write_frf(path, self.frequency_hz, self.H, speed_rpm=float(self.speed_rpm), tool_id=self.tool_id,
                  method=self.method)

    def to_csv(self, path) -> None:
        """CSV: frequency_hz, then Re/Im of Hxx, Hxy, Hyx, Hyy in m/N, speed_rpm and tool_id in comment
        lines (read_frf reads it)."""
        write_frf(path, self.frequency_hz, self.H, speed_rpm=float(self.speed_rpm), tool_id=self.tool_id)
