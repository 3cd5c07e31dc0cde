#!/usr/bin/python3
"""Regenerates the small committed test maps (deterministic patterns the tests recompute)."""
import os

import numpy as np
from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))


def testmap_pixels() -> np.ndarray:
    """10 x 10 image, rows top-down: black where (r + 2c) % 7 == 0, grey 205 on row 5, else white."""
    r, c = np.mgrid[0:10, 0:10]
    img = np.full((10, 10), 254, dtype=np.uint8)
    img[5, :] = 205
    img[(r + 2 * c) % 7 == 0] = 0
    return img


def main() -> None:
    Image.fromarray(testmap_pixels(), "L").save(os.path.join(HERE, "testmap.pgm"))
    with open(os.path.join(HERE, "testmap.yaml"), "w") as f:
        f.write("image: testmap.pgm\nresolution: 0.1\norigin: [2.0, 3.0, 1.0]\nnegate: 0\n"
                "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    with open(os.path.join(HERE, "testmap_negate.yaml"), "w") as f:
        f.write("image: testmap.pgm\nresolution: 0.1\norigin: [-2.0, -3.0, -1.0]\nnegate: 1\n"
                "occupied_thresh: 0.5\nfree_thresh: 0.2\n")
    with open(os.path.join(HERE, "broken.yaml"), "w") as f:
        f.write("image: testmap.pgm\nresolution: 0.1\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")


if __name__ == "__main__":
    main()
