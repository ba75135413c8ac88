import numpy as np
import pytest
import shapely

from omplgrasp.gripper import Gripper
from omplgrasp.scene import Scene


@pytest.fixture
def gripper():
    return Gripper(finger_length=30, finger_thickness=6, palm_thickness=8, min_opening=0, max_opening=60)


@pytest.fixture
def box_scene():
    """A 21x30 rectangle (x 40..60, y 40..69) alone on a 120x120 grid."""
    return Scene.from_polygons(shapely.box(40, 40, 60, 69), shape=(120, 120))


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """The compiled kernels loaded (or built, on a fresh install) once, before any test
    runs against a time limit: a test's clock then measures planning only."""
    from omplgrasp.warmup import warmup

    return warmup()


def pytest_collection_finish(session):
    """Modules with a ``start_early()`` (subprocesses that mostly wait) start it as soon
    as one of their tests is selected: the waiting overlaps every test before theirs."""
    for module in {item.module for item in session.items if isinstance(item, pytest.Function)}:
        start = getattr(module, "start_early", None)
        if callable(start):
            start()
