import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
REAL_HOUSE = SHARED_DATA / "mp3d_house" / "example_mp3d_scene.house"
ROOM_OBJECTS = SHARED_DATA / "mp3d_room_objects"

os.environ.setdefault("ROOMENV_CACHE", str(REPO / ".cache" / "roomenv"))


@pytest.fixture
def real_house() -> Path:
    if not REAL_HOUSE.is_file():
        pytest.skip("../shared/data/mp3d_house is absent")
    return REAL_HOUSE


@pytest.fixture
def room_objects() -> Path:
    if not ROOM_OBJECTS.is_dir():
        pytest.skip("../shared/data/mp3d_room_objects is absent")
    return ROOM_OBJECTS


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory) -> Path:
    """Two generated houses in the habitat layout (seeds 3: two levels, and 5)."""
    from roomenv.scene.mp3d import write_generated
    from roomenv.scene.procedural import generate_house

    root = tmp_path_factory.mktemp("houses")
    for seed in (3, 5):
        write_generated(generate_house(seed), root)
    return root
