"""Tracking a moved target between frames, for :class:`omplgrasp.Replanner`.

When the target moved between two frames, its rigid motion (a turn and a
shift in the image plane) is estimated from the two target bitmaps
(:func:`estimate_motion`): image moments give the first guess (the shift of
the centroid, the turn of the principal axis), then an ICP-like alignment of
the outer contour's cells refines it (point to nearest point, the worst tenth of the
pairs left out each round so that a few cells of segmentation jitter do not
pull it).  The estimate is rejected, as a change of shape rather than a
motion, when the target's area changed by more than :data:`AREA_TOLERANCE`,
the aligned boundaries lie more than :data:`MAX_RESIDUAL` cells apart (root
mean square of the nearest distances), or more than :data:`MAX_OUTLIERS` of
either boundary's cells lie farther than :data:`OUTLIER_CELLS` from the
other.

Nothing here decides validity: the Replanner carries the last grasp,
pre-grasp and path with the estimate and then checks them exactly in the new
frame (grasp checker, collision grid, :func:`omplgrasp.ompl.validity.verify_path`).
A poor estimate costs a full plan, never an invalid result.  A carried grasp
that does not hold is closed again from poses around it (:func:`regrasp`: a near
ring, then a wider one); a carried path is routed to the grasp's pre-grasp, a
motion of it that collides bridged round the obstacle, or its free prefix
re-connected (:func:`route`).

:class:`FrameView` is what those checks read of a frame: its own scene,
collision grid, grasp checker and fields, the last full problem's space.
:meth:`omplgrasp.grasp.GraspChecker.updated` makes the frame's collision grid
and grasp checker from the last frame's, recomputing only the rows whose cells
changed (the clearance map, a lower bound that only speeds up the exact tests,
is lowered near the newly occupied cells).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from .angles import wrap
from .approach import steady_opening, through_pre_grasp
from .collision import Footprint, GridCollider
from .contact import Code
from .grasp import GraspChecker
from .model import Fields, GraspModel
from .ompl.space import GraspSpace
from .ompl.validity import verify_path
from .planners.connect import rrt_connect
from .potential import Potential
from .scene import Scene

__all__ = [
    "FrameView",
    "RigidMotion",
    "carried_transit",
    "estimate_motion",
    "fields_hold",
    "regrasp",
    "route",
]

#: Largest relative change of the target's area that may still be a motion.
AREA_TOLERANCE = 0.15
#: Largest root mean square distance (cells) of the aligned boundaries.
MAX_RESIDUAL = 2.0
#: A boundary cell this far (cells) from the other aligned boundary is an outlier ...
OUTLIER_CELLS = 4.0
#: ... and at most this fraction of either boundary may be.
MAX_OUTLIERS = 0.15
#: Rounds of the alignment, and the fraction of pairs it keeps each round.
ICP_ROUNDS = 30
ICP_KEEP = 0.9


@dataclass(frozen=True)
class RigidMotion:
    """``p' = R(angle) p + shift`` in grid coordinates (x right, y down, cells).

    Attributes
    ----------
    angle : float
        The turn (radians), as a gripper's ``theta`` turns with it.
    shift : (float, float)
        The translation (cells) after the turn about the origin.
    residual : float
        Root mean square distance (cells) of the aligned boundaries.
    """

    angle: float
    shift: tuple[float, float]
    residual: float = 0.0

    @classmethod
    def identity(cls) -> RigidMotion:
        return cls(0.0, (0.0, 0.0))

    def inverse(self) -> RigidMotion:
        """The motion back."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        tx, ty = self.shift
        return RigidMotion(-self.angle, (-(c * tx + s * ty), -(-s * tx + c * ty)), self.residual)

    def then(self, other: RigidMotion) -> RigidMotion:
        """This motion, then ``other``."""
        return _compose(other.angle, np.asarray(other.shift, float), self)

    def points(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) points moved."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        xy = np.asarray(xy, float).reshape(-1, 2)
        return np.column_stack(
            [c * xy[:, 0] - s * xy[:, 1] + self.shift[0], s * xy[:, 0] + c * xy[:, 1] + self.shift[1]]
        )

    def configuration(self, q) -> tuple[float, float, float, float]:
        """A gripper configuration ``(x, y, theta, d)`` moved with the target."""
        ((x, y),) = self.points([q[0], q[1]])
        return (float(x), float(y), float(wrap(float(q[2]) + self.angle)), float(q[3]))

    def configurations(self, qs: np.ndarray) -> np.ndarray:
        """(N, 4) configurations moved with the target."""
        qs = np.array(qs, float).reshape(-1, 4)
        qs[:, :2] = self.points(qs[:, :2])
        qs[:, 2] = wrap(qs[:, 2] + self.angle)
        return qs


def _boundary(mask: np.ndarray, x0: int, y0: int) -> np.ndarray:
    """(N, 2) float ``(x, y)`` of the cells of the outer contours of ``mask`` (holes left
    out: a speck of segmentation noise inside the target is no boundary to align)."""
    contours, _ = cv2.findContours(mask.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    pts = np.vstack([c.reshape(-1, 2) for c in contours]) if contours else np.zeros((0, 2), int)
    return (pts + (x0, y0)).astype(float)  # a cell twice on a one-cell-wide part: no matter


def _axis(mask: np.ndarray) -> tuple[float, float, float, float]:
    """Centroid ``(x, y)``, principal-axis angle and elongation (eigenvalue ratio) of a crop."""
    m = cv2.moments(mask.view(np.uint8), binaryImage=True)
    cx, cy = m["m10"] / m["m00"], m["m01"] / m["m00"]
    a, b, c = m["mu20"] / m["m00"], m["mu11"] / m["m00"], m["mu02"] / m["m00"]
    root = math.sqrt(max(0.0, (a - c) ** 2 / 4 + b * b))
    lo, hi = (a + c) / 2 - root, (a + c) / 2 + root
    return cx, cy, 0.5 * math.atan2(2 * b, a - c), hi / max(lo, 1e-9)


def _kabsch(p: np.ndarray, q: np.ndarray) -> tuple[float, np.ndarray]:
    """The turn and shift that take the points ``p`` nearest to ``q`` (least squares)."""
    mp, mq = p.mean(axis=0), q.mean(axis=0)
    h = (p - mp).T @ (q - mq)
    angle = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = math.cos(angle), math.sin(angle)
    return angle, mq - np.array([c * mp[0] - s * mp[1], s * mp[0] + c * mp[1]])


def estimate_motion(old: np.ndarray, new: np.ndarray) -> RigidMotion | None:
    """The rigid motion that takes the target bitmap ``old`` onto ``new``, or None.

    None when no rigid motion explains the change (the module docstring's
    tests): the shape changed, or the target was lost.  Turns of less than a
    quarter turn between frames are found; a shape with a symmetry (a box)
    is matched to the turn nearest zero.
    """

    old, new = np.ascontiguousarray(old, bool), np.ascontiguousarray(new, bool)
    boxes = [cv2.boundingRect(m.view(np.uint8)) for m in (old, new)]
    if boxes[0][2] == 0 or boxes[1][2] == 0:
        return None
    h, w = old.shape
    pad = 2
    x0, y0 = max(0, min(b[0] for b in boxes) - pad), max(0, min(b[1] for b in boxes) - pad)
    x1 = min(w, max(b[0] + b[2] for b in boxes) + pad)
    y1 = min(h, max(b[1] + b[3] for b in boxes) + pad)
    a_old, a_new = np.ascontiguousarray(old[y0:y1, x0:x1]), np.ascontiguousarray(new[y0:y1, x0:x1])
    n_old, n_new = np.count_nonzero(a_old), np.count_nonzero(a_new)
    if abs(n_new - n_old) > AREA_TOLERANCE * n_old:
        return None
    p, q = _boundary(a_old, x0, y0), _boundary(a_new, x0, y0)
    (cxo, cyo, th_o, el_o), (cxn, cyn, th_n, el_n) = _axis(a_old), _axis(a_new)
    turn = 0.0
    if min(el_o, el_n) > 1.2:  # an axis to turn by; modulo a half turn, the one nearest zero
        turn = (th_n - th_o + math.pi / 2) % math.pi - math.pi / 2
    c, s = math.cos(turn), math.sin(turn)
    x0o, y0o = cxo + x0, cyo + y0
    motion = RigidMotion(turn, (cxn + x0 - (c * x0o - s * y0o), cyn + y0 - (s * x0o + c * y0o)))
    from scipy.spatial import cKDTree  # scipy.spatial loads only when a target moved

    tree = cKDTree(q)
    for _ in range(ICP_ROUNDS):
        moved = motion.points(p)
        dist, idx = tree.query(moved)
        keep = dist <= np.partition(dist, int(ICP_KEEP * (len(dist) - 1)))[int(ICP_KEEP * (len(dist) - 1))]
        angle, shift = _kabsch(moved[keep], q[idx[keep]])
        motion = _compose(angle, shift, motion)
        if abs(angle) < 1e-4 and float(np.hypot(*shift)) < 1e-2:  # a hundredth of a cell
            break
    moved = motion.points(p)
    forward = tree.query(moved)[0]
    back = cKDTree(moved).query(q)[0]
    kept = np.sort(forward)[: max(1, int(ICP_KEEP * len(forward)))]
    residual = float(np.sqrt(np.mean(kept**2)))
    outliers = max(float(np.mean(forward > OUTLIER_CELLS)), float(np.mean(back > OUTLIER_CELLS)))
    if residual > MAX_RESIDUAL or outliers > MAX_OUTLIERS:
        return None
    return RigidMotion(motion.angle, motion.shift, residual)


def _compose(angle: float, shift: np.ndarray, motion: RigidMotion) -> RigidMotion:
    """The motion ``(angle, shift)`` after ``motion``."""
    c, s = math.cos(angle), math.sin(angle)
    tx, ty = motion.shift
    return RigidMotion(
        float(wrap(motion.angle + angle)),
        (float(c * tx - s * ty + shift[0]), float(s * tx + c * ty + shift[1])),
    )


# -- the frame's problem, made cheaply ----------------------------------------


class FrameView:
    """What the re-checks of a frame read of a problem (:func:`omplgrasp.ompl.validity.verify_path`,
    :func:`omplgrasp.approach.pre_grasp`, the grasp records): the frame's own
    scene, collision grid and grasp checker; its own fields when given (a
    moved target), else those of the last problem built whole, which the
    caller made sure hold where the records read them; the space of that
    problem (the same grid size and gripper)."""

    def __init__(
        self,
        scene: Scene,
        base,
        start: tuple,
        *,
        fields: Fields | None = None,
        checker: GraspChecker | None = None,
        weights=None,
    ) -> None:
        self.scene = scene
        self.gripper = base.gripper
        if checker is None:
            collider = GridCollider(scene, base.gripper)
            checker = GraspChecker(
                scene,
                base.gripper,
                min_overlap=base.checker.min_overlap,
                friction=base.checker.friction,
                collider=collider,
            )
        self.checker, self.collider = checker, checker.collider
        self.si, self.grasp_space = base.si, base.grasp_space
        #: whether the fields are the last full problem's
        self.fields_borrowed = fields is None
        if fields is None:
            self.potential, self.fields = base.potential, base.fields
        else:
            self.fields = fields
            a, b = (1.0, 1.0) if weights is None else (weights.alpha, weights.beta)  # the config's fields
            self.potential = Potential(
                base.gripper, fields.border, fields.focus, alpha=a, beta=b, target=scene.target
            )
        self.model = GraspModel(scene, self.gripper, self.collider, self.checker, self.fields, self.potential)
        self.start = start


def fields_hold(base, scene: Scene, qs) -> bool:
    """Whether ``base``'s fields hold, in ``scene``, at every cell the grasp records of ``qs`` read.

    Both fields are wavefronts from seeds that depend on the target alone (the
    caller makes sure of the border field's: a nearly convex target, or a
    planner without the graspable-contour narrowing,
    :func:`omplgrasp.model.graspable_contour`), through cells whose
    passability only the obstacles change.  Let ``C`` be the
    cells whose obstacle changed and ``D`` the least old value on ``C`` and its
    8-neighbours.  A cell whose old value is below ``D`` keeps it: its old
    shortest path has only values below ``D``, so it avoids ``C``; a new path
    through ``C`` enters it from a neighbour reached at ``D`` or more.  A cell
    blocked in both scenes keeps -1.  The records read the cells within the
    gripper's radius (and 3 cells) of each grasp centre.
    """
    b = base.scene
    if (
        b.shape != scene.shape
        or b.focus_points != scene.focus_points
        or not np.array_equal(b.target, scene.target)
        or not np.array_equal(b.excluded, scene.excluded)
    ):
        return False
    changed = b.obstacles != scene.obstacles
    near = cv2.dilate(changed.view(np.uint8), np.ones((3, 3), np.uint8)) > 0
    r = int(math.ceil(base.gripper.radius)) + 3
    for field, blocked in (
        (base.fields.border, scene.obstacles | scene.target),
        (base.fields.focus, scene.obstacles),
    ):
        values = field[near]
        values = values[values >= 0]
        bound = int(values.min()) if len(values) else np.iinfo(np.int64).max
        for q in qs:
            x, y = int(round(float(q[0]))), int(round(float(q[1])))
            win = (slice(max(0, y - r), max(0, y + r + 1)), slice(max(0, x - r), max(0, x + r + 1)))
            f = field[win]
            if changed[win].any() or not (((f >= 0) & (f < bound)) | ((f < 0) & blocked[win])).all():
                return False
    return True


# -- carrying and repairing the last path ---------------------------------------

#: The poses near a carried grasp from which the fingers are closed again when it does
#: not hold as it is, in two rings tried in turn (the second when the first holds no
#: grasp: a jittered boundary that grew into a finger or the palm): shifts (cells)
#: across (along the closing axis) and along the fingers, turns (radians), and openings
#: wider than the grasp's (cells).
REGRASP_RINGS = (
    {
        "across": (0.0,),  # the closing recentres the hand on the first finger to touch
        "along": (0.0, -1.0, 1.0, -2.0, 2.0, -3.0, 3.0),
        "turns": tuple(0.01 * k for k in (0, -1, 1, -2, 2, -3, 3, -4, 4, -6, 6, -8, 8, -10, 10)),
        "openings": (4.0,),
    },
    {
        "across": (0.0, -4.0, 4.0),
        "along": tuple(2.0 * k for k in range(-5, 6)),
        "turns": tuple(0.05 * k for k in range(-8, 9)),
        "openings": (4.0, 12.0, 20.0),
    },
)


#: Closings a batch, nearest first.
REGRASP_BATCH = 256


@functools.lru_cache(maxsize=8)
def _ring_offsets(turns: tuple, across: tuple, along: tuple, openings: tuple, radius: float) -> np.ndarray:
    """(N, 5) ``(turn index, turn, across, along, opening)`` of a ring's poses, nearest
    first: the order does not depend on the pose the ring is around."""
    rows, cost = [], []
    for k, dth in enumerate(turns):
        for du in across:
            for dv in along:
                for extra in openings:
                    rows.append((k, dth, du, dv, extra))
                    cost.append(abs(du) + abs(dv) + radius * abs(dth) + 0.01 * extra)
    return np.array(rows, float)[np.argsort(cost, kind="stable")]


def _ring(q, ring: dict, top: float, radius: float) -> np.ndarray:
    """The open poses of one ring of :data:`REGRASP_RINGS` around ``q``, nearest first."""
    x, y, theta, d = (float(v) for v in q)
    turns = tuple(ring["turns"])
    key = (tuple(ring["across"]), tuple(ring["along"]), tuple(ring["openings"]))
    k, dth, du, dv, extra = _ring_offsets(turns, *key, float(radius)).T
    k = k.astype(np.intp)
    c = np.array([math.cos(theta + t) for t in turns])[k]  # math's, as a pose's turn is
    s = np.array([math.sin(theta + t) for t in turns])[k]
    return np.column_stack(
        (x + du * c - dv * s, y + du * s + dv * c, wrap(theta + dth), np.minimum(top, d + extra))
    )


def regrasp(checker: GraspChecker, q):
    """A stable, free grasp at the carried grasp ``q`` or, when ``q`` does not hold (a
    cell of the target's raster more or less at a contact), the nearest one of the
    fingers closed again from the poses of :data:`REGRASP_RINGS` around it (a batch
    a ring, :meth:`omplgrasp.grasp.GraspChecker.close_many`); or None.  Each is the
    checker's exact test and the collision grid's."""
    check = checker.check(q)
    if check.stable and checker.collider.is_free(q):
        return check
    top, radius = float(checker.gripper.max_opening), float(checker.gripper.radius)
    for ring in REGRASP_RINGS:
        poses = _ring(q, ring, top, radius)
        for k in range(0, len(poses), REGRASP_BATCH):  # nearest first: the first batch that holds one
            codes, closed, _ = checker.close_many(poses[k : k + REGRASP_BATCH])
            stable = np.flatnonzero(codes == Code.STABLE)
            if not len(stable):
                continue
            free = checker.collider.codes(closed[stable]) == Footprint.FREE
            if free.any():
                out = checker.check(closed[int(stable[np.argmax(free)])])  # the test as the re-check makes it
                if out.stable:
                    return out
    return None


#: Random samples of the short RRT-Connect search that re-connects a path to its pre-grasp.
REPAIR_SAMPLES = 200
#: That search samples within this many gripper radii of the ends it joins.
REPAIR_REACH = 2.0
#: The last try joins the prefix to the pre-grasp with this many times the samples and reach.
REPAIR_WIDER = 3
#: The transit states within this many gripper radii of the last pre-grasp move with the target.
CARRY_REACH = 1.5


def carried_transit(path: np.ndarray, tail: int, motion: RigidMotion, radius: float) -> np.ndarray:
    """The transit of the last path (its states before the ``tail`` ones: pre-grasp,
    approach, grasp), its last states near the pre-grasp moved with the target
    (the start never)."""
    transit = np.array(path[: len(path) - tail], float)
    pre = np.asarray(path[len(path) - tail], float)
    k = len(transit)
    while k > 1 and math.hypot(*(transit[k - 1, :2] - pre[:2])) <= CARRY_REACH * radius:
        k -= 1
    if k < len(transit):
        transit[k:] = motion.configurations(transit[k:])
    return transit


def route(
    view, transits: list[np.ndarray], q, approach, rng: np.random.Generator
) -> tuple[np.ndarray, bool] | None:
    """A verified path from the start (each transit's first state) to the grasp ``q``
    through its straight ``approach``, and whether it needed a search; None without one.

    First as :func:`omplgrasp.plan` routes a planner's path, for each of
    ``transits`` in turn: the latest state with a free motion to the pre-grasp,
    then the approach and the closing (:func:`omplgrasp.approach.through_pre_grasp`,
    :func:`omplgrasp.approach.steady_opening`).  Else the free prefix of the
    first transit in this frame, routed the same way, or joined to the
    pre-grasp by a seeded RRT-Connect of :data:`REPAIR_SAMPLES` samples drawn
    near the gap (:func:`omplgrasp.planners.connect.rrt_connect`), shortcut;
    else the transit with the motion that collides bridged by the same short
    search, back onto its free rest (:func:`_bridge`), routed; last the prefix
    joined by a search of :data:`REPAIR_WIDER` times the samples and reach.
    Every path returned passed :func:`omplgrasp.ompl.validity.verify_path` in ``view``.
    """

    def routed(transit: np.ndarray) -> np.ndarray | None:
        path = through_pre_grasp(view, transit, q, approach)
        if path is None:
            return None
        path = steady_opening(view, path)
        return path if verify_path(view, path) < 0 else None

    for transit in transits:
        path = routed(transit)
        if path is not None:
            return path, False
    transit = transits[0]
    bad = verify_path(view, transit)
    if bad == 0 and not view.collider.is_free(transit[0]):
        return None
    prefix = transit if bad < 0 else transit[: bad + 1]
    path = None if bad < 0 else routed(prefix)  # a free transit: routed above, as it is
    if path is not None:
        return path, True
    for scale in (1, REPAIR_WIDER):
        found = _join(view, prefix[-1], np.asarray(approach.pre_grasp, float), rng, scale)
        if found is not None:
            chain, _ = _spliced(view, [prefix[:-1], found[0]])
            path = steady_opening(view, np.vstack([chain[:-1], np.array(approach.tail(q))]))
            if verify_path(view, path) < 0:
                return path, True
        if bad >= 0 and scale == 1:  # a detour around what blocks it, back onto the transit's free rest
            bridged = _bridge(view, transit, bad, rng)
            path = None if bridged is None else routed(bridged)
            if path is not None:
                return path, True
    return None


def _join(view, a: np.ndarray, b: np.ndarray, rng: np.random.Generator, scale: int = 1):
    """A seeded RRT-Connect of ``scale`` times :data:`REPAIR_SAMPLES` samples from ``a`` to
    ``b``, drawn within ``scale`` times :data:`REPAIR_REACH` gripper radii of them (its
    path, or None)."""
    g = view.gripper
    h, w = view.scene.shape
    reach = scale * REPAIR_REACH * g.radius
    ends = np.vstack([a, b])
    lo_xy = np.maximum(0.0, ends[:, :2].min(axis=0) - reach)
    hi_xy = np.minimum((w - 1.0, h - 1.0), ends[:, :2].max(axis=0) + reach)
    return rrt_connect(
        a,
        [b],
        is_free=view.collider.is_free,
        motion_free=lambda p, q: view.collider.motion_free(p, q)[0],
        low=(lo_xy[0], lo_xy[1], -math.pi, g.min_opening),
        high=(hi_xy[0], hi_xy[1], math.pi, g.max_opening),
        yaw_weight=g.radius,
        rng=rng,
        samples=scale * REPAIR_SAMPLES,
    )


def _spliced(view, parts: list[np.ndarray]) -> tuple[np.ndarray, bool]:
    """``parts`` one after the other, yaws wrapped as :func:`omplgrasp.ompl.validity.verify_path`
    checks them (the arcs OMPL sweeps), shortcut when that path is valid; and whether it is."""
    out = np.ascontiguousarray(np.vstack(parts))
    out[:, 2] = wrap(out[:, 2])
    valid = verify_path(view, out) < 0
    return (out[view.collider.shortcut(out)] if valid else out), valid


def _free_rest(view, transit: np.ndarray, bad: int) -> int | None:
    """The first state ``j > bad`` of ``transit`` that is free and from which the rest is
    (``verify_path(view, transit[j:]) < 0``), or None: one backward scan, each motion
    checked once.

    The rest from ``k`` holds when its states are finite, its motions free and its
    states after the first within bounds: that holds from ``k`` on down to some
    ``k0`` and for no ``k`` before it; ``j`` is the first free state from ``max(k0, bad + 1)``.
    """
    path = np.array(transit, float)
    path[:, 2] = wrap(path[:, 2])  # as verify_path checks it
    finite = np.isfinite(path).all(axis=1)
    state = view.si.allocState()

    def in_bounds(q: np.ndarray) -> bool:
        GraspSpace.set_state(state, q)
        return bool(view.si.satisfiesBounds(state))

    k = len(path) - 1
    if k <= bad or not finite[k]:
        return None
    while (
        k - 1 > bad
        and finite[k - 1]
        and view.collider.path_free(path[k - 1 : k + 1]) < 0
        and in_bounds(path[k])
    ):
        k -= 1
    for j in range(k, len(path)):
        if view.collider.is_free(transit[j]) and view.collider.is_free(path[j]):
            return j
    return None


def _bridge(view, transit: np.ndarray, bad: int, rng: np.random.Generator) -> np.ndarray | None:
    """``transit`` whose motion ``bad`` collides, that motion replaced by a short search
    (:func:`_join`) from its state ``bad`` to the first later state from which the rest
    of the transit is free (:func:`_free_rest`); or None."""
    j = _free_rest(view, transit, bad)
    if j is None:
        return None
    found = _join(view, transit[bad], transit[j], rng)
    if found is None:
        return None
    out, valid = _spliced(view, [transit[:bad], found[0], transit[j + 1 :]])
    return out if valid else None
