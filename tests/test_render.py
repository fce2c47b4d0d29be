"""Plan-view frames (render.py)."""

from __future__ import annotations

import numpy as np
import pytest

from envs.uav_noma.config import ScenarioConfig
from envs.uav_noma.mobility import StreetMap, make_street_map
from envs.uav_noma.render import BUILDING_RGB, STREET_RGB, UAV_COLOURS, render_frame

CFG = ScenarioConfig()
USERS = np.array([[505, 505], [515, 600], [300, 505], [705, 210], [505, 905], [905, 905]], float)
SERVING = np.array([0, 0, 1, 1, 2, -1])  # the last user unserved: grey, no link
DESTINATIONS = np.array([[105, 505], [515, 905], [15, 505], [905, 15], [505, 995], [995, 995]], float)
UAVS = np.array([[450, 550, 80], [300, 400, 150], [600, 850, 20]], float)


@pytest.fixture(scope="module")
def street_map() -> StreetMap:
    return make_street_map(np.random.default_rng(0), CFG)


def frame(street_map: StreetMap, uavs: np.ndarray = UAVS, destinations: np.ndarray | None = DESTINATIONS):
    return render_frame(street_map, USERS, uavs, SERVING, destinations, 42.0, CFG.area_size_m, 150.0, "test")


def test_frame_shape_dtype_and_content(street_map: StreetMap) -> None:
    img = frame(street_map)
    assert img.shape == (600, 600, 3) and img.dtype == np.uint8
    colours = np.unique(img.reshape(-1, 3), axis=0)
    assert len(colours) >= 20  # map, background, 3 UAV colours, antialiased edges, text
    pixels = img.reshape(-1, 3)
    # The static map: light-grey streets and dark blocks both cover a good share of the frame.
    # Streets are 36 % and blocks 64 % of a plot that fills ~74 % of the 600×600 frame.
    street_share = np.all(pixels == STREET_RGB, axis=1).mean()
    building_share = np.all(pixels == BUILDING_RGB, axis=1).mean()
    assert 0.15 < street_share < 0.4 and 0.3 < building_share < 0.6


def test_uav_move_changes_pixels(street_map: StreetMap) -> None:
    before = frame(street_map, destinations=None)
    moved = UAVS.copy()
    moved[1, :2] += 250.0  # UAV1 from (300, 400) to (550, 650)
    after = frame(street_map, moved, destinations=None)
    changed = np.any(before != after, axis=-1)
    assert changed.sum() > 200
    # Pixel column of x: the axes span 11 %–97 % of 600 px for 0–1000 m → col ≈ 66 + 0.516·x.
    # Rows: 8 %–94 % from the bottom → row ≈ 552 − 0.516·y. The old UAV1 spot changed.
    col, row = round(66 + 0.516 * 300), round(552 - 0.516 * 400)
    assert changed[row - 8 : row + 8, col - 8 : col + 8].any()
    orange = np.round(UAV_COLOURS[1] * 255)  # UAV1's fill (255, 127, 14)
    assert np.all(np.abs(before[row, col] - orange) <= 1)  # the triangle was there …
    assert np.any(np.abs(after[row, col].astype(int) - orange) > 30)  # … and has left
    assert not np.array_equal(before, frame(street_map))  # destinations are drawn too


def test_bad_serving(street_map: StreetMap) -> None:
    with pytest.raises(ValueError, match="serving"):
        render_frame(street_map, USERS, UAVS, np.array([0, 0, 1, 1, 2, 3]), None, 0.0, 1000.0, 150.0)
