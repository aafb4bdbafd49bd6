# SPDX-License-Identifier: Apache-2.0
"""map_server files and OccupancyGrid fields -> the occupancy grid (lbcs_ros.maps.grid)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from map_worlds import ROOM
from PIL import Image

from lbcs_ros.io.files import InputError
from lbcs_ros.maps import grid_from_message, read_map

# Gray values and what map_server makes of them with occupied_thresh 0.65, free_thresh 0.196
# (p = 1 - g / 255 in float32; >= occupied -> 100, <= free -> 0; scale: between them
# round((p - free) / (occupied - free) * 100); raw: g if g <= 100), worked out by hand.
GRAY = [0, 50, 100, 128, 200, 205, 230, 254, 255]
TRINARY = [100, 100, -1, -1, -1, -1, 0, 0, 0]
SCALE = [100, 100, 91, 67, 4, 0, 0, 0, 0]
RAW = [0, 50, 100, -1, -1, -1, -1, -1, -1]
NEGATE = [0, -1, -1, -1, 100, 100, 100, 100, 100]  # p = g / 255


def _write(folder: Path, image_file: str, **keys: object) -> Path:
    meta = {"image": image_file, "resolution": 0.1, "origin": [1.0, 2.0, 0.0], "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196, **keys}
    text = "".join(f"{k}: {v}\n" for k, v in meta.items() if v is not None)
    path = folder / "map.yaml"
    path.write_text(text)
    return path


def _pgm(folder: Path, rows: list[list[int]], name: str = "map.pgm") -> None:
    h, w = len(rows), len(rows[0])
    (folder / name).write_bytes(b"P5\n# made by a test\n%d %d\n255\n" % (w, h)
                                + bytes(v for row in rows for v in row))


@pytest.mark.parametrize(("mode", "negate", "want"), [
    ("trinary", 0, TRINARY), ("scale", 0, SCALE), ("raw", 0, RAW), ("trinary", 1, NEGATE),
    ("Trinary", "true", NEGATE)])
def test_pixel_values_follow_map_server(tmp_path: Path, mode: str, negate: object,
                                        want: list[int]) -> None:
    _pgm(tmp_path, [GRAY])
    grid = read_map(_write(tmp_path, "map.pgm", mode=mode, negate=negate))
    assert grid.data.dtype == np.int8
    assert grid.data[0].tolist() == want


def test_mode_defaults_to_trinary(tmp_path: Path) -> None:
    _pgm(tmp_path, [GRAY])
    assert read_map(_write(tmp_path, "map.pgm")).data[0].tolist() == TRINARY


def test_row_zero_is_the_bottom_and_origin_is_kept(tmp_path: Path) -> None:
    _pgm(tmp_path, [[0, 255, 255], [255, 255, 0]])  # image top row first
    grid = read_map(_write(tmp_path, "map.pgm", origin=[1.0, 2.0, 0.5]))
    assert grid.data.tolist() == [[0, 0, 100], [100, 0, 0]]
    assert grid.origin == (1.0, 2.0, 0.5) and grid.resolution == 0.1
    # Cell (0, 2)'s centre: (2.5, 0.5) cells from the origin, turned by the yaw.
    x, y = grid.cell_centres(np.array([0]), np.array([2]))[0]
    c, s = math.cos(0.5), math.sin(0.5)
    assert (x, y) == pytest.approx((1.0 + c * 0.25 - s * 0.05, 2.0 + s * 0.25 + c * 0.05))
    assert grid.to_grid(grid.to_world(np.array([[0.3, 0.7]])))[0] == pytest.approx([0.3, 0.7])


def test_png_gray_rgb_and_alpha(tmp_path: Path) -> None:
    row = np.array([GRAY], dtype=np.uint8)
    Image.fromarray(row, "L").save(tmp_path / "gray.png")
    assert read_map(_write(tmp_path, "gray.png")).data[0].tolist() == TRINARY
    Image.fromarray(np.dstack([row] * 3), "RGB").save(tmp_path / "rgb.png")
    assert read_map(_write(tmp_path, "rgb.png", mode="scale")).data[0].tolist() == SCALE
    alpha = np.full_like(row, 255)
    alpha[0, 0] = 254  # not opaque: unknown in trinary and scale, kept in raw
    Image.fromarray(np.dstack([row, alpha]), "LA").save(tmp_path / "la.png")
    assert read_map(_write(tmp_path, "la.png")).data[0].tolist() == [-1, *TRINARY[1:]]
    assert read_map(_write(tmp_path, "la.png", mode="raw")).data[0].tolist() == RAW


def test_sixteen_bit_pgm_is_scaled_to_eight(tmp_path: Path) -> None:
    (tmp_path / "map.pgm").write_bytes(b"P5 2 1 65535\n" + bytes([0, 0, 255, 255]))
    assert read_map(_write(tmp_path, "map.pgm")).data.tolist() == [[100, 0]]


def test_the_room_map(tmp_path: Path) -> None:
    grid = read_map(ROOM)
    assert (grid.height, grid.width, grid.resolution) == (60, 100, 0.05)
    assert grid.origin == (-1.0, -0.5, 0.0)
    assert grid.data[0, 50] == 100 and grid.data[10, 10] == 0  # bottom wall, floor
    assert grid.data[55, 5] == -1  # the unknown corner is at the top left
    assert set(np.unique(grid.data).tolist()) == {-1, 0, 100}


@pytest.mark.parametrize(("keys", "where", "reason"), [
    ({"image": None}, "image", "missing"),
    ({"image": "''"}, "image", "must be the image's file name"),
    ({"resolution": 0}, "resolution", "must be > 0"),
    ({"resolution": "fine"}, "resolution", "must be a number"),
    ({"origin": "[1, 2]"}, "origin", "must be [x, y, yaw]"),
    ({"occupied_thresh": 1.5}, "occupied_thresh", "must be <= 1, got 1.5"),
    ({"free_thresh": None}, "free_thresh", "missing"),
    ({"negate": "maybe"}, "negate", "must be 0 or 1"),
    ({"mode": "fancy"}, "mode", "must be one of trinary, scale, raw"),
])
def test_bad_fields_are_one_line_naming_the_key(tmp_path: Path, keys: dict[str, object],
                                                where: str, reason: str) -> None:
    _pgm(tmp_path, [GRAY])
    with pytest.raises(InputError) as info:
        read_map(_write(tmp_path, "map.pgm", **keys))
    message = str(info.value)
    assert "\n" not in message and f"map.yaml: {where}" in message and reason in message


@pytest.mark.parametrize(("data", "reason"), [
    (b"P5\n3 1\n255\n\x00", "need 3"), (b"P5\n3\n", "expected width, height and maxval"),
    (b"GIF89a", "not a binary PGM (P5) or PNG"), (b"\x89PNG\r\n\x1a\nbroken", "cannot decode")])
def test_bad_images_are_refused(tmp_path: Path, data: bytes, reason: str) -> None:
    (tmp_path / "map.pgm").write_bytes(data)
    with pytest.raises(InputError, match=r"map\.pgm") as info:
        read_map(_write(tmp_path, "map.pgm"))
    assert reason in str(info.value)


def test_image_path_is_relative_to_the_yaml(tmp_path: Path) -> None:
    (tmp_path / "images").mkdir()
    _pgm(tmp_path / "images", [GRAY])
    grid = read_map(_write(tmp_path, "images/map.pgm"))
    assert grid.data[0].tolist() == TRINARY
    with pytest.raises(InputError, match="cannot read"):
        read_map(_write(tmp_path, "elsewhere.pgm"))


def test_occupancy_grid_fields_give_the_same_grid() -> None:
    grid = read_map(ROOM)
    yaw = 0.3
    q = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    again = grid_from_message(0.05, (-1.0, -0.5, 0.0), q, grid.width, grid.height,
                              grid.data.ravel().tolist())
    assert np.array_equal(again.data, grid.data)
    assert again.origin == pytest.approx((-1.0, -0.5, yaw))


@pytest.mark.parametrize(("kwargs", "reason"), [
    ({"data": [0, 0, 0]}, "has 3 values for 2 x 2"),
    ({"data": [0, 0, 0, 101]}, "data[3]: must be -1 (unknown) or 0..100"),
    ({"origin_orientation": (0.1, 0.0, 0.0, 0.99)}, "rotation about z only"),
    ({"resolution": 0.0}, "info.resolution: must be > 0"),
])
def test_bad_occupancy_grid_fields(kwargs: dict[str, object], reason: str) -> None:
    args: dict[str, object] = {"resolution": 0.05, "origin_position": (0.0, 0.0, 0.0),
                               "origin_orientation": (0.0, 0.0, 0.0, 1.0), "width": 2,
                               "height": 2, "data": [0, 0, 0, 0], **kwargs}
    with pytest.raises(InputError) as info:
        grid_from_message(**args)  # type: ignore[arg-type]
    assert reason in str(info.value)
