"""Results in and out: FRF files (npz, CSV, UFF/UNV dataset 58; frf_files.py), the computed tool-tip FRF
(tool_tip_frf.py) and figures drawn on matplotlib axes (figures.py, matplotlib imported only when
drawing)."""
from .frf_files import FrfFileError, MeasuredFrf, read_frf, write_frf, write_frf_csv
from .tool_tip_frf import ToolTipFrf

__all__ = ["FrfFileError", "MeasuredFrf", "ToolTipFrf", "read_frf", "write_frf", "write_frf_csv"]
