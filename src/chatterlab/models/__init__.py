"""Built-in machines: the paper's cross slide (model file ``data/cross_slide.toml`` and its builder)."""

from chatterlab.models.cross_slide import CrossSlide, build_assembly, build_structure, cross_slide, load_data

__all__ = ["CrossSlide", "build_assembly", "build_structure", "cross_slide", "load_data"]
