import numpy as np
import pytest


def make_images(n: int = 24, size: int = 32, seed: int = 0) -> np.ndarray:
    """uint8 (n, size, size, 3): a coloured square on a grey table, at a random place."""
    rng = np.random.default_rng(seed)
    imgs = np.full((n, size, size, 3), 90, dtype=np.uint8)
    s = size // 4
    for i in range(n):
        y, x = rng.integers(0, size - s, 2)
        imgs[i, y:y + s, x:x + s] = rng.integers(0, 256, 3)
    return imgs


@pytest.fixture(scope="session")
def images() -> np.ndarray:
    return make_images()
