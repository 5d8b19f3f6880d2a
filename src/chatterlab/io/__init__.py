"""Files: FRFs (UFF 58/58b, CSV, CutPro ``.frf``) and model files (TOML)."""

from chatterlab.io.frf_files import FileFormat, check_sign_convention, read_frf, write_frf
from chatterlab.io.model_file import MachineModel, dump_model, load_model, model_data, model_from_dict, model_to_toml

__all__ = [
    "FileFormat",
    "MachineModel",
    "check_sign_convention",
    "dump_model",
    "load_model",
    "model_data",
    "model_from_dict",
    "model_to_toml",
    "read_frf",
    "write_frf",
]
