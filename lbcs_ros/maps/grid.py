# SPDX-License-Identifier: Apache-2.0
"""Occupancy grids: map_server's YAML + image files, or an OccupancyGrid message's fields.

Both give an `OccupancyMap`: int8 cells with the values an ``nav_msgs/OccupancyGrid`` carries
(-1 unknown, 0 free .. 100 occupied), row 0 at the bottom (the message's order: cell (i, j)
is data[i * width + j], its lower-left corner at origin + (j, i) * resolution, turned by the
origin's yaw).

The files follow Nav2's map_server (nav2_map_server, map_io.cpp, the same on Jazzy, Kilted
and Rolling), key by key:
- ``image`` (required, not empty): relative to the YAML's folder unless absolute;
- ``resolution`` (m per cell, > 0), ``origin`` ([x, y, yaw] of the lower-left cell's corner);
- ``occupied_thresh``, ``free_thresh`` (required), ``negate`` (required; 0/1 or a boolean);
- ``mode`` (optional, default trinary; case-insensitive): trinary, scale or raw.
Other keys are left alone (map_server ignores them too).

A pixel's gray value g (0..255; a colour pixel's Rec. 601 luma, as GraphicsMagick's grayscale
conversion takes it) becomes p = 1 - g / 255 (p = g / 255 with negate), in float32 as
map_server computes it; then
- trinary: 100 where p >= occupied_thresh, 0 where p <= free_thresh (free wins if both),
  -1 otherwise;
- scale: the same, and between the thresholds round((p - free) / (occupied - free) * 100),
  half away from zero;
- raw: g itself where 0 <= g <= 100, -1 otherwise;
- in trinary and scale mode a pixel whose alpha is below 255 is -1;
- the image's top row is the map's last row (the image is flipped).

Decoding. A binary PGM (P5, what map_server's saver and slam_toolbox write) is read with
numpy: its header is four tokens, the rest is the raster. A PNG is read with Pillow, which
matplotlib (a dependency) already needs and uses for PNG itself: it gives the exact integer
pixels and the alpha channel, where matplotlib.image.imread gives rescaled floats. Other
formats are refused by name.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lbcs_ros.io.checks import number_problem
from lbcs_ros.io.files import ErrorFactory, InputError, read_bytes, read_yaml
from lbcs_ros.io.limits import MAX_MAP_CELLS, MAX_MAP_IMAGE_BYTES

MODES = ("trinary", "scale", "raw")
UNKNOWN = -1
FREE = 0
OCCUPIED = 100
OCCUPIED_MIN = 65
"""Cells with a value >= this count as occupied (`OccupancyMap.blocked`): map_server's
default occupied_thresh, 0.65, on the message's 0..100 scale. A trinary map holds only
-1, 0 and 100, where any threshold in 1..100 gives the same cells."""
_PNG = b"\x89PNG\r\n\x1a\n"


@dataclass(frozen=True)
class OccupancyMap:
    """An occupancy grid: `data` (height, width) int8, row 0 at the bottom (y smallest)."""

    data: np.ndarray
    resolution: float
    origin: tuple[float, float, float]  # x, y, yaw of the lower-left corner of cell (0, 0)
    source: str = "<map>"

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    def blocked(self, unknown_is_occupied: bool = True,
                occupied_min: int = OCCUPIED_MIN) -> np.ndarray:
        """Cells the robot must not enter: value >= occupied_min, and unknown ones if asked."""
        out = self.data >= occupied_min
        if unknown_is_occupied:
            out |= self.data < 0
        return out

    def to_world(self, grid_xy: np.ndarray) -> np.ndarray:
        """(k, 2) points of the grid frame (metres from cell (0, 0)'s corner) in the map frame."""
        x0, y0, yaw = self.origin
        c, s = math.cos(yaw), math.sin(yaw)
        g = np.asarray(grid_xy, dtype=float).reshape(-1, 2)
        return np.column_stack((x0 + c * g[:, 0] - s * g[:, 1], y0 + s * g[:, 0] + c * g[:, 1]))

    def to_grid(self, world_xy: np.ndarray) -> np.ndarray:
        """(k, 2) map-frame points in the grid frame (the inverse of `to_world`)."""
        x0, y0, yaw = self.origin
        c, s = math.cos(yaw), math.sin(yaw)
        w = np.asarray(world_xy, dtype=float).reshape(-1, 2)
        dx, dy = w[:, 0] - x0, w[:, 1] - y0
        return np.column_stack((c * dx + s * dy, -s * dx + c * dy))

    def cell_centres(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(k, 2) map-frame centres of cells (rows[k], cols[k])."""
        g = np.column_stack(((np.asarray(cols) + 0.5) * self.resolution,
                             (np.asarray(rows) + 0.5) * self.resolution))
        return self.to_world(g)

    def extent(self) -> tuple[float, float, float, float]:
        """xmin, xmax, ymin, ymax of the map's corners in the map frame."""
        w, h = self.width * self.resolution, self.height * self.resolution
        corners = self.to_world(np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]))
        return (float(corners[:, 0].min()), float(corners[:, 0].max()),
                float(corners[:, 1].min()), float(corners[:, 1].max()))


# --- map_server files ---------------------------------------------------------------------


def read_map(path: str | Path, error: ErrorFactory = InputError) -> OccupancyMap:
    """The occupancy grid of a map_server YAML file and its image (see the module).

    Raises `error(where, reason)`, one line: where is the YAML (with its key) or the image.
    """
    path = Path(path)
    doc = read_yaml(path, error)
    where = str(path)
    if not isinstance(doc, dict):
        raise error(where, "must be a mapping of map_server keys (image, resolution, origin, "
                    "negate, occupied_thresh, free_thresh, mode)")
    image = _required(doc, "image", where, error)
    if not isinstance(image, str) or not image:
        raise error(f"{where}: image", f"must be the image's file name, got {image!r}")
    resolution = _float(_required(doc, "resolution", where, error), f"{where}: resolution",
                        error, lo=0.0, lo_open=True)
    origin = _required(doc, "origin", where, error)
    if not isinstance(origin, list) or len(origin) != 3:
        raise error(f"{where}: origin", f"must be [x, y, yaw] (3 numbers), got {origin!r}")
    ox, oy, yaw = (_float(v, f"{where}: origin[{i}]", error) for i, v in enumerate(origin))
    occupied, free = (_float(_required(doc, key, where, error), f"{where}: {key}", error,
                             lo=0.0, hi=1.0) for key in ("occupied_thresh", "free_thresh"))
    negate = _required(doc, "negate", where, error)
    if isinstance(negate, bool):
        negate = int(negate)
    if not isinstance(negate, int):
        raise error(f"{where}: negate", f"must be 0 or 1 (or true/false), got {negate!r}")
    mode = doc.get("mode", "trinary")
    if not isinstance(mode, str) or mode.lower() not in MODES:
        raise error(f"{where}: mode", f"must be one of {', '.join(MODES)}, got {mode!r}")
    image_path = Path(image) if os.path.isabs(image) else path.parent / image
    gray, alpha = decode_image(image_path, error)
    data = occupancy_values(gray, alpha, mode.lower(), bool(negate), occupied, free)
    return OccupancyMap(np.ascontiguousarray(data[::-1]), resolution, (ox, oy, yaw), where)


def occupancy_values(gray: np.ndarray, alpha: np.ndarray | None, mode: str, negate: bool,
                     occupied_thresh: float, free_thresh: float) -> np.ndarray:
    """map_server's cell values of an image (rows top first, as in the file)."""
    if mode == "raw":
        return np.where(gray <= OCCUPIED, gray, UNKNOWN).astype(np.int8)
    p = gray.astype(np.float32) / np.float32(255.0)
    if not negate:
        p = np.float32(1.0) - p
    occ, free = np.float32(occupied_thresh), np.float32(free_thresh)
    out = np.full(gray.shape, UNKNOWN, dtype=np.int8)
    out[p >= occ] = OCCUPIED
    out[p <= free] = FREE
    if mode == "scale":
        between = (p > free) & (p < occ)
        scaled = (p[between] - free) / (occ - free) * np.float32(100.0)
        out[between] = np.floor(scaled + np.float32(0.5)).astype(np.int8)  # half away from 0
    if alpha is not None:
        out[alpha < 255] = UNKNOWN
    return out


def decode_image(path: Path, error: ErrorFactory = InputError
                 ) -> tuple[np.ndarray, np.ndarray | None]:
    """The gray values (uint8, rows top first) and alpha (None: opaque) of a PGM or PNG."""
    data = read_bytes(path, MAX_MAP_IMAGE_BYTES, error)
    where = str(path)
    if data[:2] == b"P5":
        return _pgm(data, where, error), None
    if data[:8] == _PNG:
        return _png(data, where, error)
    raise error(where, "not a binary PGM (P5) or PNG image (the map formats read here)")


def _pgm(data: bytes, where: str, error: ErrorFactory) -> np.ndarray:
    tokens: list[int] = []
    i = 2
    while len(tokens) < 3:
        while i < len(data) and data[i:i + 1].isspace():
            i += 1
        if data[i:i + 1] == b"#":  # a comment runs to the end of its line
            end = data.find(b"\n", i)
            i = len(data) if end < 0 else end + 1
            continue
        j = i
        while j < len(data) and data[j:j + 1].isdigit():
            j += 1
        if j == i:
            raise error(where, "PGM header: expected width, height and maxval")
        tokens.append(int(data[i:j]))
        i = j
    if not data[i:i + 1].isspace():
        raise error(where, "PGM header: maxval must be followed by one whitespace byte")
    width, height, maxval = tokens
    if width < 1 or height < 1 or not 1 <= maxval <= 65535:
        raise error(where, f"PGM header: width {width}, height {height}, maxval {maxval} "
                    "(need >= 1, >= 1, 1..65535)")
    _check_cells(width, height, where, error)
    depth = 1 if maxval < 256 else 2
    raster = data[i + 1:]
    need = width * height * depth
    if len(raster) < need:
        raise error(where, f"PGM raster: {len(raster)} bytes for {width} x {height} pixels, "
                    f"need {need}")
    pixels = np.frombuffer(raster[:need], dtype=np.uint8 if depth == 1 else ">u2")
    return _to_8bit(pixels.reshape(height, width), maxval)


def _png(data: bytes, where: str, error: ErrorFactory) -> tuple[np.ndarray, np.ndarray | None]:
    import io

    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(io.BytesIO(data)) as img:
            _check_cells(img.width, img.height, where, error)
            img.load()
            mode = img.mode
            if mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif mode == "1":
                img = img.convert("L")
            elif mode in ("PA", "La"):
                img = img.convert("RGBA")
            pixels = np.asarray(img)
            mode = img.mode
    except (OSError, UnidentifiedImageError, ValueError) as exc:
        raise error(where, f"cannot decode the PNG: {exc}") from None
    alpha = None
    if mode in ("LA", "RGBA"):
        alpha, pixels = pixels[..., -1].astype(np.uint8), pixels[..., :-1]
    if mode.startswith("I"):  # 16-bit gray (I;16) or 32-bit integer
        return _to_8bit(pixels.astype(np.int64), 65535), alpha
    if pixels.ndim == 3:
        if pixels.shape[2] == 1:
            pixels = pixels[..., 0]
        else:  # Rec. 601 luma, as GraphicsMagick turns colour into gray
            rgb = pixels[..., :3].astype(np.float64)
            pixels = np.floor(0.299 * rgb[..., 0] + 0.587 * rgb[..., 1] + 0.114 * rgb[..., 2]
                              + 0.5)
    return np.clip(pixels, 0, 255).astype(np.uint8), alpha


def _to_8bit(pixels: np.ndarray, maxval: int) -> np.ndarray:
    if maxval == 255:
        return pixels.astype(np.uint8)
    scaled = np.floor(np.minimum(pixels, maxval).astype(np.float64) * 255.0 / maxval + 0.5)
    return scaled.astype(np.uint8)


def _check_cells(width: int, height: int, where: str, error: ErrorFactory) -> None:
    if width * height > MAX_MAP_CELLS:
        raise error(where, f"{width} x {height} cells, over the limit of {MAX_MAP_CELLS:,}")


def _required(doc: dict[str, Any], key: str, where: str, error: ErrorFactory) -> Any:
    if key not in doc:
        raise error(f"{where}: {key}", "missing (a map_server key)")
    return doc[key]


def _float(value: Any, where: str, error: ErrorFactory, lo: float | None = None,
           hi: float | None = None, lo_open: bool = False) -> float:
    problem = number_problem(value, lo, hi, lo_open)
    if problem is not None:
        raise error(where, problem)
    return float(value)


# --- OccupancyGrid messages ---------------------------------------------------------------


def grid_from_message(resolution: float, origin_position: Sequence[float],
                      origin_orientation: Sequence[float], width: int, height: int,
                      data: Sequence[int] | np.ndarray, source: str = "map",
                      error: ErrorFactory = InputError) -> OccupancyMap:
    """An `OccupancyMap` from an OccupancyGrid's fields, as plain values.

    `origin_position` is info.origin.position (x, y[, z]), `origin_orientation` its
    quaternion (x, y, z, w): the map lies in the plane, so only the yaw about z is kept (a
    tilted origin is refused). `data` holds width * height values in -1..100, row-major from
    the bottom row.
    """
    res = _float(resolution, f"{source}: info.resolution", error, lo=0.0, lo_open=True)
    if width < 1 or height < 1:
        raise error(f"{source}: info", f"width and height must be >= 1, got {width} x {height}")
    _check_cells(width, height, f"{source}: info", error)
    pos = [_float(v, f"{source}: info.origin.position", error) for v in origin_position]
    q = [_float(v, f"{source}: info.origin.orientation", error) for v in origin_orientation]
    if len(pos) < 2 or len(q) != 4:
        raise error(f"{source}: info.origin", "needs a position (x, y) and a quaternion")
    qx, qy, qz, qw = q
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if norm < 1e-9 or math.hypot(qx, qy) > 1e-6 * norm:
        raise error(f"{source}: info.origin.orientation",
                    f"must be a rotation about z only, got {q}")
    yaw = 2.0 * math.atan2(qz, qw)
    yaw = math.atan2(math.sin(yaw), math.cos(yaw))
    cells = np.asarray(data)
    if cells.size != width * height:
        raise error(f"{source}: data", f"has {cells.size} values for {width} x {height} cells")
    if cells.size and (cells.min() < -1 or cells.max() > 100):
        bad = int(np.flatnonzero((cells < -1) | (cells > 100))[0])
        raise error(f"{source}: data[{bad}]", f"must be -1 (unknown) or 0..100, got "
                    f"{int(cells[bad])}")
    grid = cells.astype(np.int8).reshape(height, width)
    return OccupancyMap(grid, res, (pos[0], pos[1], yaw), source)
