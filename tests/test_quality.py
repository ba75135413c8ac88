"""Force closure and Ferrari-Canny quality of planar parallel grasps (omplgrasp.quality)."""

import math

import numpy as np
import pytest

from omplgrasp.quality import contact_wrenches, ferrari_canny_l1, grasp_quality, target_rho


def to_image(q, u, v):
    """Image coordinates of the grasp-frame point (u, v) at q = (x, y, theta, d)."""
    x, y, theta, _ = q
    c, s = math.cos(theta), math.sin(theta)
    return (x + u * c - v * s, y + u * s + v * c)


def segment_contacts(q, seg1, seg2):
    """Contacts of finger 1 (at u = -d/2) over v in seg1 and finger 2 (u = +d/2) over v in seg2."""
    half = 0.5 * q[3]
    return (
        (to_image(q, -half, seg1[0]), to_image(q, -half, seg1[1])),
        (to_image(q, half, seg2[0]), to_image(q, half, seg2[1])),
    )


def fibonacci_sphere(n):
    """n well-spread unit vectors (golden-angle spiral)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def min_support(points, n=20_000, rounds=(0.05, 5e-3, 5e-4), n_local=4_000, seed=0):
    """min over unit w of h(w) = max_i w . p_i, by sampling (no convex hull involved).

    When the origin is inside the hull, h on the unit sphere is >= epsilon
    everywhere and equals it at the nearest facet's normal, so every sample
    is an upper bound.  h has a kink there (it grows linearly with the angle
    to the normal), so after the 20k global directions the search is refined
    in shrinking caps around the best direction so far.
    """
    rng = np.random.default_rng(seed)
    dirs = fibonacci_sphere(n)
    h = (dirs @ points.T).max(axis=1)
    best_w, best_h = dirs[np.argmin(h)], float(h.min())
    for radius in rounds:
        cand = best_w + radius * rng.uniform(-1.0, 1.0, size=(n_local, 3))
        cand /= np.linalg.norm(cand, axis=1, keepdims=True)
        h = (cand @ points.T).max(axis=1)
        if h.min() < best_h:
            best_w, best_h = cand[np.argmin(h)], float(h.min())
    return best_h


# --- disc held across a diameter ------------------------------------------------------------------
#
# theta = 0, R = rho, centroid 0.  Finger 1 at (-R, 0), n = (1, 0), f = (1, +-m),
# tau = rx*fy - ry*fx = -R*(+-m): wrenches (1, m, -m), (1, -m, m).  Finger 2 at (R, 0), f = (-1, +-m),
# tau = R*(+-m): wrenches (-1, m, m), (-1, -m, -m).  They form a tetrahedron centred on the origin; the
# facet through the first three has normal (m, 1, 1) / sqrt(m^2 + 2) and n . p = m for the three, so
# epsilon = m / sqrt(m^2 + 2) (all four facets alike by symmetry).


@pytest.mark.parametrize("mu", [0.1, 0.5, 1.0])
def test_disc_diameter_grasp(mu):
    R = 7.0
    contacts = (((-R, 0.0), (-R, 0.0)), ((R, 0.0), (R, 0.0)))
    closure, eps = grasp_quality(contacts, 0.0, (0.0, 0.0), R, mu)
    assert closure
    assert eps == pytest.approx(mu / math.sqrt(2.0 + mu**2), abs=1e-9)


@pytest.mark.parametrize("mu", [0.1, 0.5, 1.0])
def test_disc_quality_is_frame_invariant(mu):
    # The same grasp rotated by 0.7 rad about, and translated with, a centroid at (30, -12).
    R = 7.0
    q = (30.0, -12.0, 0.7, 2.0 * R)
    contacts = segment_contacts(q, (0.0, 0.0), (0.0, 0.0))
    closure, eps = grasp_quality(contacts, q[2], q[:2], R, mu)
    assert closure
    assert eps == pytest.approx(mu / math.sqrt(2.0 + mu**2), abs=1e-9)


def test_frictionless_grasp_is_never_closed():
    R = 7.0
    contacts = (((-R, 0.0), (-R, 0.0)), ((R, 0.0), (R, 0.0)))
    assert grasp_quality(contacts, 0.0, (0.0, 0.0), R, 0.0) == (False, 0.0)
    # The wrenches are kept (edges coincide) but span a plane: no force closure.
    w = contact_wrenches(contacts, 0.0, (0.0, 0.0), R, 0.0)
    assert w.shape == (8, 3)
    np.testing.assert_array_equal(w[0::2], w[1::2])
    assert ferrari_canny_l1(w) == 0.0


# --- square held across two opposite faces --------------------------------------------------------
#
# Half-size a, theta = 0, centroid 0, rho = a*sqrt(2), c = 1/sqrt(2), m = mu.  Finger 1 touches
# x = -a at r = (-a, s*a), s = +-1, with f = (1, e*m), e = +-1: tau = -a*e*m - s*a.  Finger 2 touches
# x = a at r = (a, s*a) with f = (-1, e*m): tau = a*e*m + s*a.  So the 8 wrenches are
#     p(sg, e, s) = (sg, e*m, -sg*c*(e*m + s)),   sg = +1 (finger 1), -1 (finger 2),
# independent of a.  Their hull has 8 facets:
#   * x = +-1 (the four wrenches of one finger, a parallelogram): distance 1;
#   * y = +-m (the four wrenches with the same e, a parallelogram): distance m;
#   * four triangles, e.g. through (1, m, (1-m)c), (1, -m, (1+m)c), (-1, m, (1+m)c) with normal
#     (m, 1, sqrt(2)) / sqrt(m^2 + 3): n . p = (1 + m) / sqrt(m^2 + 3) on them, and (m - 1), (1 - 3m),
#     (-1 - 3m) (all smaller) over sqrt(m^2 + 3) on the other five: distance (1 + m) / sqrt(m^2 + 3).
# (V - E + F = 8 - 14 + 8 = 2.)  Hence epsilon = min(1, m, (1 + m) / sqrt(m^2 + 3)) = min(m, 1), since
# (1 + m)^2 >= m^2 (m^2 + 3) for m <= 1 and (1 + m)^2 >= m^2 + 3 for m >= 1.  For mu = 0.5: 0.5 -- a
# pure force along the fingers, resisted by friction alone.


def square_closed_form(mu):
    return min(1.0, mu, (1.0 + mu) / math.sqrt(mu**2 + 3.0))


@pytest.mark.parametrize("mu", [0.5, 2.0])
def test_square_face_grasp(mu):
    a = 4.0
    q = (0.0, 0.0, 0.0, 2.0 * a)
    contacts = segment_contacts(q, (-a, a), (-a, a))
    rho = a * math.sqrt(2.0)
    closure, eps = grasp_quality(contacts, 0.0, (0.0, 0.0), rho, mu)
    assert closure
    expected = square_closed_form(mu)
    assert expected == pytest.approx(min(mu, 1.0), abs=1e-15)
    assert eps == pytest.approx(expected, abs=1e-9)
    # Independent check: the support function over well-spread directions (an upper bound).
    sampled = min_support(contact_wrenches(contacts, 0.0, (0.0, 0.0), rho, mu))
    assert expected - 1e-12 <= sampled <= expected + 1e-3


def test_square_face_grasp_rotated():
    a, mu = 4.0, 0.5
    q = (55.0, 21.0, -2.3, 2.0 * a)
    contacts = segment_contacts(q, (-a, a), (-a, a))
    closure, eps = grasp_quality(contacts, q[2], q[:2], a * math.sqrt(2.0), mu)
    assert closure
    assert eps == pytest.approx(0.5, abs=1e-9)


# --- contacts that do not face each other ---------------------------------------------------------
#
# Finger 1 over v in [5, 6] at u = -1, finger 2 over v in [-6, -5] at u = +1 (d = 2).  The line between
# the closest contacts, (-1, 5) and (1, -5), makes an angle atan(10 / 2) = atan(5) with the closing
# axis; every other pair is steeper.  Nguyen: force closure iff that line lies strictly inside both
# friction cones (half-angle atan(mu)), i.e. iff mu > 5.


@pytest.mark.parametrize("theta", [0.0, 1.3])
def test_offset_contacts_need_friction(theta):
    q = (10.0, 20.0, theta, 2.0)
    contacts = segment_contacts(q, (5.0, 6.0), (-6.0, -5.0))
    centroid, rho = q[:2], 6.5
    assert grasp_quality(contacts, theta, centroid, rho, 0.1) == (False, 0.0)
    assert grasp_quality(contacts, theta, centroid, rho, 4.5)[0] is False
    assert grasp_quality(contacts, theta, centroid, rho, 5.5)[0] is True
    closure, eps = grasp_quality(contacts, theta, centroid, rho, 10.0)
    assert closure and eps > 0.0


def test_epsilon_grows_with_friction():
    # Raising mu to mu' puts the old cone edges inside the new cone (n + mu t is a convex combination
    # of n + mu' t and n - mu' t), so the hull grows; here the weakest direction depends on mu.
    q = (3.0, -4.0, 0.4, 6.0)
    contacts = segment_contacts(q, (-2.0, 1.5), (-0.5, 3.0))
    values = [grasp_quality(contacts, q[2], (3.5, -3.0), 5.0, mu)[1] for mu in (0.05, 0.1, 0.2, 0.4, 0.8)]
    assert values[0] > 0.0
    assert all(b > a for a, b in zip(values, values[1:])), values


def test_ferrari_canny_l1_degenerate_and_outside():
    # Fewer than 4 wrenches, a flat set, and a tetrahedron not containing the origin.
    assert ferrari_canny_l1(np.eye(3)) == 0.0
    assert ferrari_canny_l1([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]) == 0.0
    assert ferrari_canny_l1([[1, 0, 0], [2, 0, 0], [1, 1, 0], [1, 0, 1]]) == 0.0
    # The octahedron |x| + |y| + |z| <= 1: facet distance 1 / sqrt(3).
    octa = np.vstack([np.eye(3), -np.eye(3)])
    assert ferrari_canny_l1(octa) == pytest.approx(1.0 / math.sqrt(3.0), abs=1e-12)


# --- target_rho -----------------------------------------------------------------------------------


def test_target_rho_square_and_single_cell():
    # A filled 21x21 square, cells 5..25: centre (15, 15), corner cell centres 10*sqrt(2) away.
    mask = np.zeros((40, 40), dtype=bool)
    mask[5:26, 5:26] = True
    assert target_rho(mask, (15.0, 15.0)) == pytest.approx(10.0 * math.sqrt(2.0), abs=1e-12)
    # Off-centre: the farthest corner (25, 25) from (10, 12) is hypot(15, 13) away.
    assert target_rho(mask, (10.0, 12.0)) == pytest.approx(math.hypot(15.0, 13.0), abs=1e-12)
    one = np.zeros((9, 9), dtype=bool)
    one[4, 6] = True
    assert target_rho(one, (6.0, 4.0)) == 0.5
    with pytest.raises(ValueError):
        target_rho(np.zeros((5, 5), dtype=bool), (2.0, 2.0))
