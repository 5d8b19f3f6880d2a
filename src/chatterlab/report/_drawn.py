"""The lobe diagrams as the report draws them, decimated once for both figure kinds."""

from __future__ import annotations

import dataclasses
import weakref

from chatterlab.process import LobeDiagram

_DRAWN: weakref.WeakKeyDictionary[LobeDiagram, LobeDiagram] = weakref.WeakKeyDictionary()


def drawn_diagram(diagram: LobeDiagram) -> LobeDiagram:
    """``diagram`` with its lobes replaced by :meth:`~LobeDiagram.drawn_lobes`, computed once per diagram.

    The decimation of a computed diagram's lobes (millions of points for the cross slide) costs as
    much as drawing a figure; the PNG/SVG figure and the interactive one share it.  Drawing the
    result draws the same lines: the decimation (Ramer–Douglas–Peucker, with the minima and the
    crossings of the plot's top kept) keeps every point it kept the first time, and the envelope and
    plot range are the diagram's own.
    """
    drawn = _DRAWN.get(diagram)
    if drawn is None:
        drawn = _DRAWN[diagram] = dataclasses.replace(diagram, lobes=diagram.drawn_lobes())
    return drawn
