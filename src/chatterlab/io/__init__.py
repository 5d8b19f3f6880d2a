"""Files: FRFs (UFF 58/58b, CSV, CutPro ``.frf``) and model files (TOML)."""

from chatterlab.io.frf_files import FileFormat, check_sign_convention, read_frf, write_frf

__all__ = ["FileFormat", "check_sign_convention", "read_frf", "write_frf"]
