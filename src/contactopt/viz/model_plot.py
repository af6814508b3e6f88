"""Draw a planar model (or the x–z projection of a 3D one) in a configuration."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model.constraints import PointContact, ShapeContact


def _xz(p):
    return np.array([p[0], p[2]])


def draw_model(system, q=None, *, ax=None, path: str | Path | None = None,
               show_contacts: bool = True):
    """Draw bodies from their shapes, contact points and the terrain; returns the axes."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse as EllipsePatch

    q = system.nominal_q if q is None else np.asarray(q, float)
    positions, rotations = system.body_poses(q)
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(6, 5))
    points = []
    for i, body in enumerate(system.tree.bodies):
        p, R = positions[i], rotations[i]
        for shape in body.shapes:
            kind = shape[0]
            if kind == "segment":
                a, b = (_xz(p + R @ np.asarray(s, float)) for s in shape[1:3])
                ax.plot([a[0], b[0]], [a[1], b[1]], "-", lw=3, color="tab:blue")
                points += [a, b]
            elif kind in ("circle", "ellipse"):
                c = _xz(p + R @ np.asarray(shape[1], float))
                w, h = (2 * shape[2], 2 * shape[2]) if kind == "circle" else \
                    (2 * shape[2], 2 * shape[3])
                angle = np.degrees(np.arctan2(-R[2, 0], R[0, 0]))
                ax.add_patch(EllipsePatch(c, w, h, angle=angle, fill=False, lw=2,
                                          color="tab:orange"))
                points += [c - max(w, h) / 2, c + max(w, h) / 2]
            elif kind == "box":
                w, h = shape[1]
                corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h], [-w, -h]]) / 2
                world = [_xz(p + R @ np.array([x, 0, z])) for x, z in corners]
                ax.plot(*np.array(world).T, "-", lw=2, color="tab:blue")
                points += world
        if body.mass > 0:
            com = _xz(p + R @ body.com)
            ax.plot(*com, "o", color="k", ms=3)
            points.append(com)
    if show_contacts:
        for c in system.contacts:
            con = c.constraint
            if isinstance(con, (PointContact, ShapeContact)):
                i = [b.name for b in system.tree.bodies].index(con.body)
                pt = _xz(positions[i] + rotations[i] @ con.point)
                ax.plot(*pt, "s", color="tab:red", ms=4)
                points.append(pt)
    pts = np.array(points) if points else np.zeros((1, 2))
    lo, hi = pts.min(axis=0) - 0.2, pts.max(axis=0) + 0.2
    terrains = {type(c.constraint.terrain).__name__: c.constraint.terrain
                for c in system.contacts if isinstance(c.constraint, PointContact)}
    xs = np.linspace(lo[0] - 0.3, hi[0] + 0.3, 400)
    for terrain in terrains.values():
        ax.plot(xs, terrain.height_at(xs), "-", color="saddlebrown", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlim(lo[0] - 0.3, hi[0] + 0.3)
    ax.set_ylim(min(lo[1], -0.05) - 0.1, hi[1] + 0.1)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(system.name)
    if own and path is not None:
        ax.figure.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(ax.figure)
    return ax
