"""Whether a foot's collision geometry is a flat sole (`sole_flatness`), and the file's defect when it is not.

The model, the balance of the real robot (`solvers.robots.balance`) and the CoP constraint all take a sole to
be flat: its support polygon is the hull of the foot's collision points within `SOLE_BAND` of the lowest one
(`solvers.robots.urdf`), and a CoP anywhere inside it is held. A rigid foot placed flat on flat ground rests
only on its lowest points, though. When the points of that band differ in height by more than
`SOLE_FLAT_TOL`, the foot rests on those within `RESTING_TOL` of the lowest (the Talos's `ankle_X_collision.stl`:
3 of its 20 band vertices, all at the heel's inner corner, their hull 1 % of the sole polygon), and a CoP
outside them tips it onto other vertices: in PyBullet the contact then jumps between vertices from one step to
the next (docs/robots-verify.md). That is reported as a `sole_not_flat` defect. Units: [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SOLE_FLAT_TOL = 1e-4  # [m] the sole band's points may differ in height by this much (a flat sole)
RESTING_TOL = 2e-5  # [m] points this close above the lowest one carry a foot placed flat on the ground


@dataclass(frozen=True)
class SoleFlatness:
    """The sole band of a foot (rows: its collision points near the lowest one, torso frame at the reference,
    z up): how far its heights spread [m], how many points it has, how many a flat-placed foot rests on
    (within `RESTING_TOL` of the lowest), the area of their hull over the band's hull [-], and that of the largest
    face of the band's lower convex hull, on which a foot tilted to it would rest [-] (1 for a plane band)."""

    spread_m: float
    points: int
    resting_points: int
    resting_area_share: float
    largest_face_share: float = 1.0

    @property
    def flat(self) -> bool:
        return self.spread_m <= SOLE_FLAT_TOL


def _hull_area(points: np.ndarray) -> float:
    """Area [m²] of the convex hull of 2-D `points` (0 when they span no area)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return float(ConvexHull(points).volume)  # a 2-D hull's "volume" is its area
    except (QhullError, ValueError):
        return 0.0


def largest_lower_face(band: np.ndarray) -> float:
    """Area [m²] of the largest face of the lower convex hull of the 3-D `band` (faces whose outward normal is
    within 8° of −z, coplanar triangles joined): a rigid foot on flat ground rests on one such face (PyBullet
    collides a moving body's mesh as its convex hull). The 2-D hull's area when the band is a plane."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(band)
    except (QhullError, ValueError):  # a plane band: one face
        return _hull_area(band[:, :2])
    faces: dict[tuple[float, ...], float] = {}
    for simplex, eq in zip(hull.simplices, hull.equations, strict=True):
        if eq[2] > -np.cos(np.radians(8.0)):
            continue
        a, b, c = band[simplex]
        key = tuple(np.round(eq / np.linalg.norm(eq[:3]), 6))
        faces[key] = faces.get(key, 0.0) + 0.5 * float(np.linalg.norm(np.cross(b - a, c - a)))
    return max(faces.values(), default=0.0)


def sole_flatness(band: np.ndarray) -> SoleFlatness:
    """`SoleFlatness` of the sole band `band` (rows x, y, z [m], z along the sole's normal)."""
    band = np.asarray(band, dtype=float)
    z = band[:, 2]
    resting = band[z <= z.min() + RESTING_TOL]
    whole = _hull_area(band[:, :2])
    share = _hull_area(resting[:, :2]) / whole if whole > 0 else 1.0
    face = min(1.0, largest_lower_face(band) / whole) if whole > 0 else 1.0
    return SoleFlatness(float(z.max() - z.min()), len(band), len(resting), float(share), float(face))


def sole_defect_detail(flatness: SoleFlatness) -> str:
    """The sentence of a `sole_not_flat` defect."""
    return (
        f"the sole's {flatness.points} collision points within 1 mm of its lowest span "
        f"{flatness.spread_m * 1e3:.2f} mm in height [m]; placed flat, the foot rests on {flatness.resting_points} "
        f"of them, {100 * flatness.resting_area_share:.0f} % of the sole polygon's area; tilted onto the largest face "
        f"of their lower convex hull, on {100 * flatness.largest_face_share:.0f} %"
    )
