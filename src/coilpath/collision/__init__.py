"""Collision between the bodies of a formation: exact clearance, the paper's point sets, probability.

Bodies are the rectangles of :mod:`coilpath.geometry` (the one body-rectangle
function, the one corner order and the one separating-axis routine); only bodies
whose indices differ by at least 2 can collide (hinged neighbours share a handle).

:mod:`coilpath.collision.exact`
    The exact model: signed SAT separations of body pairs, the k-d tree broad
    phase, the clearance per time (batched, chunked for large formations) and its
    cost estimate.
:mod:`coilpath.collision.pointset`
    The paper's discrete point-set model (Section III): point grids, the
    quaternion rotation, the centre-distance pre-check.
:mod:`coilpath.collision.probability`
    The probability of contact under Gaussian handle errors: closed form and
    Monte Carlo.
:mod:`coilpath.collision.space`
    The finite space: exact clearance of body rectangles to a boundary polygon
    (or circle) and to obstacle polygons.

Everything public is re-exported here, with the rectangle functions of
:mod:`coilpath.geometry` that collision users work with.

Examples
--------
>>> from coilpath.formation import Formation
>>> f = Formation.uniform(4, 2.0, 0.3, 0.2)
>>> xy = [[0.0, 0.0], [1.6, 0.0], [1.6, 0.6], [0.0, 0.6], [0.0, -1.0]]  # folded: body 3 crosses body 0
>>> clearance(xy, f).value.round(12).tolist(), pointset_contact(xy, f).flag.tolist()
([-0.35], [True])
"""

import sys

from ..lazy import lazy_exports

#: Every public name and the module that defines it, loaded on first use: a command that
#: needs one clearance does not pay for the probability's scipy.special or the space's kernels.
_EXPORTS = lazy_exports(
    sys.modules[__name__],
    {
        "..geometry": "body_corners body_frames rectangle_params separation",
        ".exact": (
            "DEFAULT_HORIZON Clearance PairSeparations candidate_pairs check_horizon check_state clearance "
            "clearance_all_pairs clearance_chunked clearance_cost pair_separation pair_separations"
        ),
        ".pointset": (
            "PointsetContact PointsetGrid body_points pointset_contact pointset_grid pointset_overlap "
            "quaternion_z_rotation"
        ),
        ".probability": "PROBABILITY_BATCH check_sigma collision_probability collision_probability_mc",
        ".space": "Space body_space_clearance check_polygon make_space polygon_clearance_cost",
    },
)
__all__ = _EXPORTS.names
__dir__ = _EXPORTS.dir


def __getattr__(name: str) -> object:  # a def: readers of the source see the names are lazy
    return _EXPORTS.load(name)
