"""Reading a pole's angle back from an animation frame's pixels, independently of the drawing.

The pixels of a pole's colour form a thin bar; its principal axis is the pole. The angle
is measured from vertical, positive when the tip leans right, like the state's angles.
"""

from __future__ import annotations

import math

import numpy as np

#: The poles' colours in the frames (orlcli.output.animation: _POLE_1, _POLE_2).
POLE_1 = (0xCC, 0x99, 0x66)
POLE_2 = (0x2E, 0x86, 0xDE)


def pole_pixels(frame: np.ndarray, color: tuple[int, int, int], tolerance: int = 12) -> np.ndarray:
    """(row, column) of the largest connected patch of pixels within ``tolerance`` of ``color``.

    The largest patch is the pole: a few antialiased pixels elsewhere (a red label's edge
    blended with white) can come near the colour too.
    """
    from scipy import ndimage

    diff = np.abs(frame[:, :, :3].astype(np.int16) - np.array(color, dtype=np.int16))
    labels, count = ndimage.label(diff.max(axis=2) <= tolerance)
    if count == 0:
        return np.empty((0, 2), dtype=np.int64)
    sizes = np.bincount(labels.ravel())[1:]
    return np.argwhere(labels == 1 + int(np.argmax(sizes)))


def pole_angle(frame: np.ndarray, color: tuple[int, int, int], tolerance: int = 12) -> float:
    """The pole's angle from vertical in degrees (positive: leaning right), from its pixels."""
    pixels = pole_pixels(frame, color, tolerance)
    assert len(pixels) >= 20, f"only {len(pixels)} pixels of the pole's colour {color}"
    rows, cols = pixels[:, 0].astype(float), pixels[:, 1].astype(float)
    cov = np.cov(np.vstack([cols - cols.mean(), rows - rows.mean()]))
    values, vectors = np.linalg.eigh(cov)
    dx, dy = vectors[:, np.argmax(values)]
    if dy > 0:  # point the axis up the image (rows grow downwards)
        dx, dy = -dx, -dy
    return math.degrees(math.atan2(dx, -dy))
