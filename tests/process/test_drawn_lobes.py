"""``LobeDiagram.drawn_lobes``: the one-pass decimation equals Ramer–Douglas–Peucker branch by branch."""

import dataclasses

import numpy as np
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure
from chatterlab.process import Lobe, OrthogonalCut, lobes


def _textbook_rdp(x, y, tolerance, keep):
    """Indices kept by recursive Ramer–Douglas–Peucker between the forced points ``keep`` (distance to
    the chord's line; to the left point where the chord has no length; the first farthest point)."""
    kept = set(keep) | {0, x.size - 1}

    def split(a, b):
        if b - a < 2:
            return
        dx, dy = x[b] - x[a], y[b] - y[a]
        px, py = x[a + 1 : b] - x[a], y[a + 1 : b] - y[a]
        chord = np.hypot(dx, dy)
        dist = np.abs(dx * py - dy * px) / chord if chord > 0 else np.hypot(px, py)
        k = int(np.argmax(dist))
        if dist[k] > tolerance:
            kept.add(a + 1 + k)
            split(a, a + 1 + k)
            split(a + 1 + k, b)

    anchors = sorted(kept)
    for a, b in zip(anchors[:-1], anchors[1:]):
        split(a, b)
    return np.array(sorted(kept))


def _expected(diagram, tolerance):
    """Each branch simplified alone, with the documented rule: ends, lowest point, both points of
    every segment crossing the plot's top kept; coordinates speed/range, min(b, top)/top."""
    top = diagram.plot_top_m()
    width = diagram.speed_rpm[-1] - diagram.speed_rpm[0]
    out = []
    for lobe in diagram.lobes:
        if lobe.speed_rpm.size == 0:
            out.append(np.zeros(0, dtype=int))
            continue
        above = lobe.b_lim_m >= top
        crossing = np.flatnonzero(above[1:] != above[:-1])
        keep = [int(np.argmin(lobe.b_lim_m)), *crossing, *(crossing + 1)]
        x = (lobe.speed_rpm - diagram.speed_rpm[0]) / width
        out.append(_textbook_rdp(x, np.minimum(lobe.b_lim_m, top) / top, tolerance, keep))
    return out


def test_drawn_lobes_keep_what_rdp_keeps_branch_by_branch():
    # Two modes, fine frequency grid: long lobe branches, most of each far above the plot's top.
    s = Structure.from_modal([480.0, 610.0], [0.03, 0.02], k=[2e7, 3e7], directions=("u",))
    diagram = lobes(
        s,
        OrthogonalCut(1e9, [1.0], [1.0], ("u",)),
        speed_rpm=(3000.0, 12000.0),
        n_speeds=80,
        freq_hz=np.linspace(300.0, 900.0, 30001),
    )
    top = diagram.plot_top_m()
    s0, s1 = diagram.speed_rpm[0], diagram.speed_rpm[-1]
    extra = (  # the edge cases: one point, two points, no point, a branch wholly above the top
        Lobe(1, np.array([0.5 * (s0 + s1)]), np.array([2 * top]), np.array([500.0])),
        Lobe(2, np.array([s0, s1]), np.array([0.5 * top, 3 * top]), np.array([500.0, 501.0])),
        Lobe(3, np.zeros(0), np.zeros(0), np.zeros(0)),
        Lobe(4, np.linspace(s0, s1, 50), top * (2 + np.sin(np.linspace(0, 9, 50))), np.full(50, 500.0)),
    )
    diagram = dataclasses.replace(diagram, lobes=diagram.lobes[:3] + extra + diagram.lobes[3:])
    n_points = sum(lobe.speed_rpm.size for lobe in diagram.lobes)
    n_above = sum(int((lobe.b_lim_m >= top).sum()) for lobe in diagram.lobes)
    assert len(diagram.lobes) > 10 and n_above > n_points / 2  # the case the one pass is made for
    for tolerance in (2e-3, 2e-2):
        drawn = diagram.drawn_lobes(tolerance)
        assert len(drawn) == len(diagram.lobes)
        for lobe, shown, index in zip(diagram.lobes, drawn, _expected(diagram, tolerance)):
            assert shown.N == lobe.N
            assert_allclose(shown.speed_rpm, lobe.speed_rpm[index], rtol=0, atol=0)
            assert_allclose(shown.b_lim_m, lobe.b_lim_m[index], rtol=0, atol=0)
            assert_allclose(shown.chatter_freq_hz, lobe.chatter_freq_hz[index], rtol=0, atol=0)
    assert sum(lobe.speed_rpm.size for lobe in diagram.drawn_lobes()) < n_points / 20
