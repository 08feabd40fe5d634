"""Pheromone heatmap colours: the viridis colormap as a small numpy LUT.

Viridis (van der Walt and Smith, matplotlib 2015) is perceptually uniform and
readable by colour-blind viewers. It is stored here as 33 evenly spaced
anchors (within 3/255 of matplotlib's 256-entry table) and interpolated
linearly, so the app does not import matplotlib at run time.
"""

from __future__ import annotations

import struct
import zlib
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Scale = Literal["linear", "log"]
SCALES: tuple[Scale, ...] = ("linear", "log")

_VIRIDIS_ANCHORS = np.array(
    [
        (68, 1, 84),
        (71, 13, 96),
        (72, 24, 106),
        (72, 35, 116),
        (71, 45, 123),
        (69, 55, 129),
        (66, 64, 134),
        (62, 73, 137),
        (59, 82, 139),
        (55, 91, 141),
        (51, 99, 141),
        (47, 107, 142),
        (44, 114, 142),
        (41, 122, 142),
        (38, 130, 142),
        (35, 137, 142),
        (33, 145, 140),
        (31, 152, 139),
        (31, 160, 136),
        (34, 167, 133),
        (40, 174, 128),
        (50, 182, 122),
        (63, 188, 115),
        (78, 195, 107),
        (94, 201, 98),
        (112, 207, 87),
        (132, 212, 75),
        (152, 216, 62),
        (173, 220, 48),
        (194, 223, 35),
        (216, 226, 25),
        (236, 229, 27),
        (253, 231, 37),
    ],
    dtype=np.float64,
)


def _build_lut() -> NDArray[np.uint8]:
    t = np.linspace(0.0, 1.0, len(_VIRIDIS_ANCHORS))
    x = np.linspace(0.0, 1.0, 256)
    lut = np.stack([np.interp(x, t, _VIRIDIS_ANCHORS[:, k]) for k in range(3)], axis=1)
    out = np.round(lut).astype(np.uint8)
    out.flags.writeable = False
    return out


VIRIDIS_LUT: NDArray[np.uint8] = _build_lut()
"""``(256, 3) uint8`` viridis, dark purple (0) to yellow (255)."""


def viridis(values: NDArray[np.floating]) -> NDArray[np.uint8]:
    """Map values in [0, 1] to viridis colours.

    Args:
        values: ``(...)`` floats; clipped to [0, 1], nan maps to 0.

    Returns:
        ``(..., 3) uint8`` RGB.
    """
    v = np.nan_to_num(np.asarray(values, dtype=np.float64), nan=0.0)
    idx = np.clip(np.round(v * 255.0), 0, 255).astype(np.intp)
    return VIRIDIS_LUT[idx]


def normalize(values: NDArray[np.floating], mask: NDArray[np.bool_], scale: Scale = "linear") -> NDArray[np.float64]:
    """Scale values to [0, 1] over the masked cells of this frame.

    ``linear``: ``(v - min) / (max - min)``; ``log``: the same on ``log(v)``
    with non-positive values treated as the smallest positive one. Both use
    the minimum and maximum of this frame only (normalized per frame). Cells
    outside ``mask`` get 0; a flat frame maps to 0 everywhere.

    Args:
        values: ``(...)`` floats, e.g. ``(rows, cols) float32`` pheromone.
        mask: boolean array of the same shape; True where the value counts.
        scale: ``"linear"`` or ``"log"``.

    Returns:
        ``(...) float64`` in [0, 1].
    """
    v = np.asarray(values, dtype=np.float64)
    m = np.asarray(mask, dtype=bool) & np.isfinite(v)
    out = np.zeros(v.shape, dtype=np.float64)
    if not m.any():
        return out
    sel = v[m]
    if scale == "log":
        positive = sel[sel > 0]
        if len(positive) == 0:
            return out
        sel = np.log(np.maximum(sel, positive.min()))
    elif scale != "linear":
        raise ValueError(f"scale must be 'linear' or 'log', got {scale!r}")
    lo, hi = float(sel.min()), float(sel.max())
    if hi - lo > 1e-12 * max(1.0, abs(hi)):
        out[m] = (sel - lo) / (hi - lo)
    return out


def legend_image(width: int = 256, height: int = 14) -> NDArray[np.uint8]:
    """``(height, width, 3) uint8`` colour bar, low values on the left."""
    row = viridis(np.linspace(0.0, 1.0, width))
    return np.ascontiguousarray(np.broadcast_to(row, (height, width, 3)))


def pixels_per_cell(rows: int, cols: int, max_side: int = 256) -> int:
    """Pixels per cell of a heat image, so that its longer side stays within ``max_side`` (at least 1)."""
    return max(1, min(16, max_side // max(rows, cols, 1)))


def cell_image(colours: NDArray[np.uint8], k: int) -> NDArray[np.uint8]:
    """Blow a ``(rows, cols, 3) uint8`` colour grid up to ``(rows*k, cols*k, 3)`` blocks.

    With ``k >= 8`` each block gets a one-pixel border at 80 % brightness, so
    the grid's cells stay visible under the heatmap.
    """
    img = np.repeat(np.repeat(np.asarray(colours, dtype=np.uint8), k, axis=0), k, axis=1)
    if k >= 8:
        img[k - 1 :: k, :] = img[k - 1 :: k, :] // 5 * 4
        img[:, k - 1 :: k] = img[:, k - 1 :: k] // 5 * 4
    return img


def encode_png(image: NDArray[np.uint8], level: int = 3) -> bytes:
    """A ``(h, w, 3) uint8`` RGB image as PNG bytes: no row filter, zlib at ``level``.

    About 5x faster than viser's imageio fallback on the blocky heat images
    (0.6 against 3.2 ms for 256x256 on this machine, and smaller), and zlib
    releases the interpreter lock while it compresses.
    """
    img = np.ascontiguousarray(image, dtype=np.uint8)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"expected an (h, w, 3) image, got shape {img.shape}")
    h, w, _ = img.shape
    raw = np.empty((h, 1 + 3 * w), dtype=np.uint8)
    raw[:, 0] = 0  # filter type 0 (none) on every row
    raw[:, 1:] = img.reshape(h, 3 * w)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)  # 8-bit RGB, no interlace
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw.tobytes(), level))
        + chunk(b"IEND", b"")
    )
