"""The cutting process: orthogonal cut, oriented FRF, limit width, speed equation, lobes (eqs. 1–8)."""

from chatterlab.process.cut import OrthogonalCut

__all__ = ["OrthogonalCut"]
