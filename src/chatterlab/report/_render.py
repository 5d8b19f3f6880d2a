"""A figure's PNG and SVG from one drawing.

``savefig`` draws a figure once per file, and the drawing — ticks located and formatted, every label
laid out, legends measured, each artist walked — costs far more than writing either format.
:func:`png_and_svg` walks the figure once with a renderer that hands every drawing call to both
matplotlib's Agg renderer (the PNG, at the figure's dpi) and its SVG renderer (72 units per inch, the
display coordinates scaled by 72/dpi on the way).  The PNG is byte for byte the one ``savefig`` writes;
the SVG is the same drawing as vector paths, laid out as the PNG is (text metrics from Agg).  A figure
that draws anything else (images, meshes, rasterised or filtered artists, TeX) is drawn twice as
before: the calls are checked, never guessed.
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING, cast

if TYPE_CHECKING:
    from matplotlib.backend_bases import RendererBase
    from matplotlib.figure import Figure


class _NotForBoth(Exception):
    """The figure needs a drawing call that :class:`_BothRenderers` does not pass on to both files."""


class _BothRenderers:
    """A renderer that passes every drawing call to an Agg and an SVG renderer (module docstring).

    Measurements (text extents, points to pixels, canvas size) are Agg's, at the figure's dpi: the
    layout is the PNG's.  The SVG receives each call with the display coordinates scaled to points
    (``to_points`` = scale(72/dpi)): transforms and clip boxes; line widths, dashes, font sizes and
    hatches are in points already.
    """

    _raster_depth = 0  # read by matplotlib's draw wrappers
    _rasterizing = False

    def __init__(self, agg, svg, dpi: float) -> None:
        from matplotlib.transforms import Affine2D

        self._agg, self._svg = agg, svg
        self._to_points = Affine2D().scale(72.0 / dpi)

    def __getattr__(self, name: str):
        if name.startswith(("draw_", "start_", "stop_")):  # a drawing call this class does not know
            raise _NotForBoth(name)
        return getattr(self._agg, name)

    def _svg_gc(self, gc):
        """``gc`` with its clip box and clip path in points."""
        from matplotlib.backend_bases import GraphicsContextBase
        from matplotlib.transforms import TransformedPath

        box, (path, affine) = gc.get_clip_rectangle(), gc.get_clip_path()
        if box is None and path is None:
            return gc
        out = GraphicsContextBase()
        out.copy_properties(gc)
        out.set_clip_rectangle(None if box is None else box.transformed(self._to_points))
        out.set_clip_path(None if path is None else TransformedPath(path, affine + self._to_points))
        return out

    def open_group(self, s, gid=None):
        self._agg.open_group(s, gid)
        self._svg.open_group(s, gid)

    def close_group(self, s):
        self._agg.close_group(s)
        self._svg.close_group(s)

    def draw_path(self, gc, path, transform, rgbFace=None):
        self._agg.draw_path(gc, path, transform, rgbFace)
        self._svg.draw_path(self._svg_gc(gc), path, transform + self._to_points, rgbFace)

    def draw_markers(self, gc, marker_path, marker_trans, path, trans, rgbFace=None):
        self._agg.draw_markers(gc, marker_path, marker_trans, path, trans, rgbFace)
        self._svg.draw_markers(
            self._svg_gc(gc), marker_path, marker_trans + self._to_points, path, trans + self._to_points, rgbFace
        )

    def draw_path_collection(self, gc, master_transform, paths, all_transforms, offsets, offset_trans, *args, **kwargs):
        self._agg.draw_path_collection(
            gc, master_transform, paths, all_transforms, offsets, offset_trans, *args, **kwargs
        )
        self._svg.draw_path_collection(
            self._svg_gc(gc),
            master_transform + self._to_points,
            paths,
            all_transforms,
            offsets,
            offset_trans + self._to_points,
            *args,
            **kwargs,
        )

    def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
        import matplotlib as mpl

        self._agg.draw_text(gc, x, y, s, prop, angle, ismath=ismath, mtext=mtext)
        # As text, the SVG would place it from mtext's own position at the figure's dpi, not from (x, y).
        as_path = mpl.rcParams["svg.fonttype"] == "path"
        x_pt, y_pt = self._to_points.transform((x, y))
        self._svg.draw_text(
            self._svg_gc(gc), x_pt, y_pt, s, prop, angle, ismath=ismath, mtext=mtext if as_path else None
        )


def png_and_svg(figure: Figure, *, dpi: float = 110) -> tuple[bytes, str]:
    """The PNG (``dpi``) and the SVG of ``figure`` from one drawing (module docstring).

    Returns the PNG bytes — those of ``figure.savefig(..., format="png", dpi=dpi)`` — and the SVG text.

    Parameters
    ----------
    figure : matplotlib Figure
        The figure; its face and edge colours are the files' background.
    dpi : float
        Resolution of the PNG, dots per inch.
    """
    import matplotlib as mpl
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.backends.backend_svg import RendererSVG

    saved_dpi = figure.dpi
    canvas = FigureCanvasAgg(figure)
    try:
        figure.dpi = dpi
        agg = canvas.get_renderer()
        agg.clear()
        width_in, height_in = figure.get_size_inches()
        text = io.StringIO()
        svg = RendererSVG(width_in * 72, height_in * 72, text, image_dpi=dpi)
        png = io.BytesIO()
        try:
            # Not a RendererBase subclass on purpose: a call it does not define must not fall to a default.
            figure.draw(cast("RendererBase", _BothRenderers(agg, svg, dpi)))
        except _NotForBoth:
            figure.savefig(png, format="png", dpi=dpi)
            figure.set_layout_engine("none")  # keep the axes where the PNG's layout put them
            text = io.StringIO()
            figure.savefig(text, format="svg")
            return png.getvalue(), text.getvalue()
        svg.finalize()
        mpl.image.imsave(png, canvas.buffer_rgba(), format="png", origin="upper", dpi=dpi)
        return png.getvalue(), text.getvalue()
    finally:
        figure.dpi = saved_dpi
