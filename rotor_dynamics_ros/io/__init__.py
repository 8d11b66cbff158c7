"""Results in and out: FRF files (npz, CSV, UFF/UNV dataset 58, CutPro .frf; frf_files.py, cutpro.py), the
computed tool-tip FRF (tool_tip_frf.py) and figures drawn on matplotlib axes (figures.py, matplotlib
imported only when drawing)."""
from .cutpro import write_cutpro
from .frf_files import FrfFileError, MeasuredFrf, combine_frfs, entry_name, read_frf, write_frf, write_frf_csv
from .tool_tip_frf import ToolTipFrf

__all__ = ["FrfFileError", "MeasuredFrf", "ToolTipFrf", "combine_frfs", "entry_name", "read_frf", "write_cutpro",
           "write_frf", "write_frf_csv"]
