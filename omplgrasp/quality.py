"""Force closure and the Ferrari-Canny quality of a planar parallel grasp with friction.

Each finger touches the target along a contact segment on its inner face;
the two ends of each segment are taken as point contacts with Coulomb
friction.  A point contact with unit normal force spans a planar friction cone
whose two edges give two wrenches ``(fx, fy, tau / rho)``, where ``rho``
(a length, usually :func:`target_rho`) makes the torque commensurate with the
force.  The grasp is in force closure when the origin lies strictly inside the
convex hull of all the edge wrenches, and its L1 quality ``epsilon`` is the
radius of the largest ball around the origin inside that hull: the smallest
disturbance wrench the grasp fails to resist when the normal forces add up to
one.

References
----------
C. Ferrari and J. Canny, "Planning optimal grasps", Proc. IEEE ICRA, 1992.
V.-D. Nguyen, "Constructing force-closure grasps", Int. J. Robotics Research
7(3), 1988.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from .angles import wrap
from .raster import bounding_box, crop

if TYPE_CHECKING:
    from .grasp import GraspCheck, GraspChecker
    from .gripper import Configuration
    from .settings.types import QualityConfig

__all__ = [
    "Quality",
    "QualityModel",
    "contact_wrenches",
    "ferrari_canny_l1",
    "grasp_quality",
    "target_rho",
]

_TINY = 1e-12


def contact_wrenches(
    contacts: Sequence[Sequence[Sequence[float]]],
    theta: float,
    centroid: Sequence[float] | np.ndarray,
    rho: float,
    mu: float,
) -> np.ndarray:
    """Friction-cone edge wrenches of the four segment ends of a grasp.

    Parameters
    ----------
    contacts : ((p1a, p1b), (p2a, p2b))
        For each finger, the two end points ``(x, y)`` (image coordinates) of
        its contact segment.  Finger 1 pushes along ``+u``, finger 2 along
        ``-u``, with ``u = (cos theta, sin theta)``.
    theta : float
        Grasp orientation (rad).
    centroid : (x, y)
        Point about which torques are taken.
    rho : float
        Torque scale (> 0): the third wrench component is ``tau / rho``.
    mu : float
        Friction coefficient (>= 0).

    Returns
    -------
    np.ndarray, shape (8, 3)
        Rows ``(fx, fy, tau / rho)`` with ``f = n + e * mu * t`` (``n`` the
        inward normal, ``t = (-sin theta, cos theta)``, ``e = +1, -1``) and
        ``tau = rx * fy - ry * fx``, ``r = p - centroid``; ordered by finger,
        then segment end, then ``e``.  With ``mu == 0`` the two edges of each
        contact coincide and both rows are kept.

    Raises
    ------
    ValueError
        If ``rho`` is not > 0 or ``mu`` is not >= 0.
    """
    if not rho > 0:
        raise ValueError(f"rho must be > 0, got {rho!r}")
    if not mu >= 0:
        raise ValueError(f"mu must be >= 0, got {mu!r}")
    u = np.array([math.cos(theta), math.sin(theta)])
    t = np.array([-math.sin(theta), math.cos(theta)])
    c = np.asarray(centroid, dtype=float)
    rows = []
    for finger, normal in zip(contacts, (u, -u)):
        for p in finger:
            r = np.asarray(p, dtype=float) - c
            for e in (1.0, -1.0):
                f = normal + e * mu * t
                tau = r[0] * f[1] - r[1] * f[0]
                rows.append((f[0], f[1], tau / rho))
    return np.array(rows, dtype=float)


def ferrari_canny_l1(wrenches: np.ndarray | Sequence[Sequence[float]]) -> float:
    """L1 Ferrari-Canny measure of a set of planar wrenches.

    Parameters
    ----------
    wrenches : array_like, shape (K, 3)
        Wrenches ``(fx, fy, tau / rho)`` (:func:`contact_wrenches`).

    Returns
    -------
    float
        The distance from the origin to the nearest facet plane of the convex
        hull of ``wrenches`` when the origin lies strictly inside it, else 0.0.
        A degenerate hull (fewer than 4 affinely independent wrenches) gives 0.0.
    """
    from scipy.spatial import ConvexHull, QhullError  # scipy.spatial: when a grasp is measured

    w = np.asarray(wrenches, dtype=float)
    if w.ndim != 2 or w.shape[1] != 3 or len(w) < 4 or not np.all(np.isfinite(w)):
        return 0.0
    try:
        hull = ConvexHull(w)
    except QhullError:
        return 0.0
    # Rows (n, off) with unit n and n . x + off <= 0 inside: the origin's
    # distance to each facet plane is -off.
    offsets = hull.equations[:, 3]
    if not np.all(offsets < -_TINY):
        return 0.0
    return float(np.min(-offsets))


def grasp_quality(
    contacts: Sequence[Sequence[Sequence[float]]],
    theta: float,
    centroid: Sequence[float] | np.ndarray,
    rho: float,
    mu: float,
) -> tuple[bool, float]:
    """Force closure and L1 quality of a planar parallel grasp.

    Parameters
    ----------
    contacts : ((p1a, p1b), (p2a, p2b))
        The contact segments' end points ``(x, y)`` (:func:`contact_wrenches`).
    theta : float
        Grasp orientation (rad).
    centroid : (x, y)
        Point about which torques are taken.
    rho : float
        Torque scale (> 0).
    mu : float
        Friction coefficient (>= 0).

    Returns
    -------
    (bool, float)
        ``(force_closure, epsilon)``: ``epsilon`` is :func:`ferrari_canny_l1`
        of the contact wrenches and ``force_closure`` is ``epsilon > 1e-12``.
        With ``mu == 0`` it is ``(False, 0.0)``: without friction the two
        fingers cannot resist a force along ``v``.
    """
    if mu == 0:
        return False, 0.0
    epsilon = ferrari_canny_l1(contact_wrenches(contacts, theta, centroid, rho, mu))
    return epsilon > _TINY, epsilon


def target_rho(target: np.ndarray, centroid: Sequence[float] | np.ndarray) -> float:
    """Torque scale of a target: its largest distance from ``centroid``.

    Parameters
    ----------
    target : np.ndarray, shape (H, W), bool
        Target mask; cell ``[r, c]`` has its centre at ``(x=c, y=r)``.
    centroid : (x, y)
        The point distances are measured from (cells).

    Returns
    -------
    float
        The largest distance from ``centroid`` to the centre of an outer
        contour cell of ``target`` (``cv2.findContours``, ``RETR_EXTERNAL``,
        ``CHAIN_APPROX_NONE``), and at least 0.5 (half a cell).

    Raises
    ------
    ValueError
        If the mask is empty.
    """
    target = np.asarray(target, dtype=bool)
    r0, r1, c0, c1 = bounding_box(target)
    if r0 > r1:
        raise ValueError("target mask is empty")
    # the contours of the target's bounding box: those of the whole grid, shifted (OpenCV
    # traces a contour along the image's edge as any other), and at least one
    mask = np.ascontiguousarray(crop(target), dtype=np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    pts = (np.concatenate([c.reshape(-1, 2) for c in contours]) + (c0, r0)).astype(float)
    dist = np.hypot(pts[:, 0] - centroid[0], pts[:, 1] - centroid[1])
    return max(0.5, float(dist.max()))


@dataclass(frozen=True)
class Quality:
    """The quality record of one grasp (``"quality"`` in the result JSON).

    Attributes
    ----------
    friction : float
        The friction coefficient ``mu`` it was measured with.
    force_closure : bool
        Whether the grasp is in force closure (:func:`grasp_quality`).
    epsilon : float
        The L1 Ferrari-Canny quality (:func:`grasp_quality`).
    robust : float or None
        The fraction of the perturbed closings still stable and free
        (:meth:`QualityModel.robust`); None without samples.
    """

    friction: float
    force_closure: bool
    epsilon: float
    #: fraction of the perturbed closings still stable and free; None without samples
    robust: float | None

    def to_dict(self) -> dict[str, Any]:
        """The record as a JSON-ready mapping of plain floats and bools.

        Returns
        -------
        dict
            ``friction``, ``force_closure``, ``epsilon`` and ``robust`` (None
            without samples).
        """
        return {
            "friction": float(self.friction),
            "force_closure": bool(self.force_closure),
            "epsilon": float(self.epsilon),
            "robust": None if self.robust is None else float(self.robust),
        }


class QualityModel:
    """Force closure, ``epsilon`` and ``robust`` of the grasps of one problem.

    ``robust`` closes the fingers again from ``samples`` perturbed open poses:
    the grasp centre moved by normal noise of ``noise_xy`` cells in ``x`` and
    ``y``, ``theta`` by ``noise_theta`` radians, the fingers opened to
    :meth:`open_width`.  A sample counts when the open pose is free, the
    closing ends in a stable grasp and the closing motion is free.  The noise
    is drawn once from ``seed``, so every grasp meets the same perturbations
    (grasps compare fairly, and a seed gives the same numbers).

    Parameters
    ----------
    checker : GraspChecker
        The problem's checker: its scene's target (centroid and ``rho``), its
        gripper, footprint tests, closing and ``friction``.
    noise_xy : float
        Standard deviation (cells) of the grasp centre's error in ``x`` and ``y``.
    noise_theta : float
        Standard deviation (radians) of the orientation's error.
    samples : int
        Perturbed closings per grasp; 0 makes ``robust`` None.
    seed : int or None
        Seed of the noise (``numpy.random.default_rng``).
    """

    def __init__(
        self,
        checker: GraspChecker,
        *,
        noise_xy: float = 1.0,
        noise_theta: float = 0.035,
        samples: int = 32,
        seed: int | None = 1,
    ) -> None:
        self.checker = checker
        self.centroid = checker.scene.centroid
        self.rho = target_rho(checker.scene.target, self.centroid)
        self.noise_xy = float(noise_xy)
        self.samples = int(samples)
        rng = np.random.default_rng(seed)
        self._noise = rng.standard_normal((self.samples, 3)) * np.array([noise_xy, noise_xy, noise_theta])
        #: :meth:`robust` by configuration: a run's guide and its result collection
        #: measure the same kept grasps
        self._robust: dict[tuple[float, ...], float | None] = {}

    @classmethod
    def configured(cls, checker: GraspChecker, quality: QualityConfig, seed: int | None) -> QualityModel:
        """The model of a config's ``quality`` section.

        Parameters
        ----------
        checker : GraspChecker
            The stability test the perturbed closings use.
        quality : QualityConfig
            Its noise and samples (``cfg.quality``).
        seed : int or None
            Seed of the noise (``cfg.planner.seed``).

        Returns
        -------
        QualityModel
        """
        return cls(
            checker,
            noise_xy=quality.noise_xy,
            noise_theta=quality.noise_theta,
            samples=quality.samples,
            seed=seed,
        )

    def open_width(self, d: float) -> float:
        """The opening the perturbed closings start from.

        Parameters
        ----------
        d : float
            The grasp's opening (cells).

        Returns
        -------
        float
            ``d`` plus three noise deviations and a cell on each side, at most
            ``max_opening``.
        """
        return float(min(self.checker.gripper.max_opening, d + 2 * (3 * self.noise_xy + 1)))

    def robust(self, q: Configuration) -> float | None:
        """The fraction of perturbed closings from around ``q`` that end stable and free.

        Parameters
        ----------
        q : Configuration
            The grasp ``(x, y, theta, d)``.

        Returns
        -------
        float or None
            In ``[0, 1]``, of all ``samples`` (an open pose in collision counts
            as a failure); None when ``samples`` is 0.  Measured once per
            configuration (the model's checker and noise are fixed).
        """
        if self.samples == 0:
            return None
        key = tuple(float(v) for v in q)
        if key not in self._robust:
            self._robust[key] = self._measure_robust(*key)
        return self._robust[key]

    def _measure_robust(self, x: float, y: float, theta: float, d: float) -> float:
        """:meth:`robust` of ``(x, y, theta, d)``, closed again."""
        n = self._noise
        pre = np.column_stack(
            [
                x + n[:, 0],
                y + n[:, 1],
                wrap(theta + n[:, 2]),
                np.full(len(n), self.open_width(d)),
            ]
        )
        checker = self.checker
        pre = pre[checker.collider.codes(pre, early=True) == 0]
        if len(pre) == 0:
            return 0.0
        codes, closed, _ = checker.close_many(pre)
        ok = np.flatnonzero(codes == 0)
        free = checker.collider.motions_free(pre[ok], closed[ok])
        return int(np.count_nonzero(free)) / self.samples

    def measure(self, check: GraspCheck) -> Quality:
        """The quality of a stable grasp.

        Parameters
        ----------
        check : GraspCheck
            The grasp's test, with its contacts.

        Returns
        -------
        Quality
            Force closure and ``epsilon`` with the checker's ``friction``, and
            :meth:`robust`.
        """
        closure, epsilon = self.closure(check)
        return Quality(self.checker.friction, closure, epsilon, self.robust(check.q))

    def closure(self, check: GraspCheck) -> tuple[bool, float]:
        """Force closure and ``epsilon`` of a stable grasp, with the checker's ``friction``.

        :func:`grasp_quality` about the target's centroid.

        Parameters
        ----------
        check : GraspCheck
            The grasp's test, with its contacts.

        Returns
        -------
        tuple of (bool, float)
            Whether the contacts are in force closure, and ``epsilon``.
        """
        return grasp_quality(check.contacts, check.q[2], self.centroid, self.rho, self.checker.friction)
