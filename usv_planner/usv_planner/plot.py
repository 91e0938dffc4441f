"""Plan figure (matplotlib, Agg backend): water, islands, targets, dead zones, cells, path, home.

Map frame, metres, equal axes. Lanes are drawn in blue, turns in green, transits dashed orange.
"""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import PathPatch  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402

from usv_planner.api import Plan, polygons_of  # noqa: E402

_KIND_STYLE = {
    "lane": {"color": "#1f5fbf", "lw": 0.8, "ls": "-"},
    "turn": {"color": "#2ca02c", "lw": 0.8, "ls": "-"},
    "transit": {"color": "#ff7f0e", "lw": 1.0, "ls": "--"},
}


def _patch(poly, **kw) -> PathPatch:
    verts, codes = [], []
    for ring in [poly.exterior, *poly.interiors]:
        xy = np.asarray(ring.coords)
        verts.extend(xy)
        codes.extend([MplPath.MOVETO] + [MplPath.LINETO] * (len(xy) - 2) + [MplPath.CLOSEPOLY])
    return PathPatch(MplPath(np.asarray(verts), codes), **kw)


def plot_plan(plan: Plan, out_path: str | os.PathLike, dpi: int = 150) -> None:
    """Draw ``plan`` to a PNG file at ``out_path``."""
    m = plan.mission
    fig, ax = plt.subplots(figsize=(10, 7))
    try:
        ax.add_patch(_patch(m.water, facecolor="#dceefb", edgecolor="#5b7c99", lw=1.0))
        for poly in m.targets:
            ax.add_patch(_patch(poly, facecolor="#fff3c4", edgecolor="#c9a227", lw=0.8))
        for poly in m.dead_zones:
            ax.add_patch(_patch(poly, facecolor="#f4b6b6", edgecolor="#c0392b", lw=1.0, hatch="//"))
        for cell in plan.cells:
            ax.add_patch(_patch(cell.polygon, facecolor="none", edgecolor="black", lw=0.6))
            c = cell.polygon.representative_point()
            ax.annotate(str(cell.visit_order), (c.x, c.y), fontsize=6, ha="center", va="center")
        for poly in polygons_of(plan.lane_region):
            ax.add_patch(_patch(poly, facecolor="none", edgecolor="#888888", lw=0.4, ls=":"))
        for kind, style in _KIND_STYLE.items():
            first = True
            for seg in plan.segments:
                if seg.kind != kind:
                    continue
                xy = plan.segment_points(seg)
                ax.plot(xy[:, 0], xy[:, 1], label=kind if first else None, **style)
                first = False
        ax.plot(*m.home, marker="*", color="crimson", ms=12, ls="none", label="home")
        st = plan.stats
        ax.set_title(
            f"{m.name}: {st['cells']} cells, {st['turns']} turns, {st['length_m']:.0f} m "
            f"(lanes {st['lane_length_m']:.0f} m), swept {100 * st['swept_fraction']:.1f} %, "
            f"w = {plan.lane_spacing:g} m",
            fontsize=9,
        )
        ax.set_xlabel("x east (m, map)")
        ax.set_ylabel("y north (m, map)")
        ax.set_aspect("equal")
        minx, miny, maxx, maxy = m.water.bounds
        pad = 0.03 * max(maxx - minx, maxy - miny)
        ax.set_xlim(minx - pad, maxx + pad)
        ax.set_ylim(miny - pad, maxy + pad)
        ax.legend(loc="upper right", fontsize=7)
        fig.tight_layout()
        fig.savefig(out_path, dpi=dpi)
    finally:
        plt.close(fig)
