"""Files: FRFs (UFF 58/58b, CSV, CutPro ``.frf``), tap-test time records (UFF 58 type 1, CSV) and model files (TOML)."""

from chatterlab.io.frf_files import (
    Convention,
    FileFormat,
    FRFFile,
    check_sign_convention,
    load_frf,
    read_frf,
    write_frf,
)
from chatterlab.io.model_file import MachineModel, dump_model, load_model, model_data, model_from_dict, model_to_toml
from chatterlab.io.model_template import ModelTemplate
from chatterlab.io.time_records import TimeChannel, TimeRecords, read_time_records
from chatterlab.io.tool_tip import driving_point_channel, milling_cut_from_values, tool_tip_frf
from chatterlab.paths import get_path, parse_path, set_path

__all__ = [
    "Convention",
    "FRFFile",
    "FileFormat",
    "MachineModel",
    "ModelTemplate",
    "TimeChannel",
    "TimeRecords",
    "check_sign_convention",
    "driving_point_channel",
    "dump_model",
    "get_path",
    "load_frf",
    "load_model",
    "model_data",
    "model_from_dict",
    "milling_cut_from_values",
    "model_to_toml",
    "parse_path",
    "read_frf",
    "read_time_records",
    "set_path",
    "tool_tip_frf",
    "write_frf",
]
