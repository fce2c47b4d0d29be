"""Plan-view frame of the scenario for ``render_mode="rgb_array"`` (matplotlib object API, Agg, no pyplot).

Streets light grey, building blocks dark; users are dots coloured by their serving UAV, their destinations
small crosses of the same colour; UAVs are triangles in their own colour, sized by altitude and labelled
with it; a thin line joins each UAV to each of its users.
"""

from __future__ import annotations

import weakref

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from envs.uav_noma.mobility import StreetMap

__all__ = ["render_frame"]

FIGURE_SIZE_IN = 6.0
DPI = 100  # 600 × 600 px
STREET_RGB = (217, 217, 217)
BUILDING_RGB = (64, 64, 72)
UNSERVED_RGB = (0.55, 0.55, 0.55)
# tab10 without its grey (index 7), which would vanish on the streets
UAV_COLOURS = np.array(
    [
        (0.122, 0.467, 0.706),
        (1.000, 0.498, 0.055),
        (0.173, 0.627, 0.173),
        (0.839, 0.153, 0.157),
        (0.580, 0.404, 0.741),
        (0.549, 0.337, 0.294),
        (0.890, 0.467, 0.761),
        (0.737, 0.741, 0.133),
        (0.090, 0.745, 0.812),
    ]
)

_map_images: weakref.WeakKeyDictionary[StreetMap, np.ndarray] = weakref.WeakKeyDictionary()


def _map_image(street_map: StreetMap) -> np.ndarray:
    """(n_y, n_x, 3) uint8 image of the street raster, rows = y (for ``origin="lower"``), cached per map."""
    image = _map_images.get(street_map)
    if image is None:
        image = np.where(street_map.is_street.T[..., None], STREET_RGB, BUILDING_RGB).astype(np.uint8)
        _map_images[street_map] = image
    return image


def render_frame(
    street_map: StreetMap,
    user_xy_m: np.ndarray,
    uav_xyz_m: np.ndarray,
    serving: np.ndarray,
    destinations_xy_m: np.ndarray | None,
    t_s: float,
    area_size_m: float,
    max_altitude_m: float,
    title: str = "",
) -> np.ndarray:
    """Draw one frame.

    :param street_map: the map (its raster is cached per map).
    :param user_xy_m: (K, 2) user positions (m).
    :param uav_xyz_m: (U, 3) UAV positions (m).
    :param serving: (K,) int serving UAV per user; a negative value draws the user grey and unlinked.
    :param destinations_xy_m: (K, 2) destinations (m), or None to omit them.
    :param t_s: simulation time (s), shown in the title.
    :param area_size_m: side of the plotted square (m).
    :param max_altitude_m: h_max (m); the UAV triangle grows with h / h_max.
    :param title: text appended to the title.
    :return: (600, 600, 3) uint8 RGB.
    """
    users = np.asarray(user_xy_m, dtype=float).reshape(-1, 2)
    uavs = np.asarray(uav_xyz_m, dtype=float).reshape(-1, 3)
    serving = np.asarray(serving, dtype=np.int64).reshape(-1)
    if len(serving) != len(users) or np.any(serving >= len(uavs)):
        raise ValueError(f"serving={serving!r} is invalid: expected {len(users)} UAV indices < {len(uavs)}")
    if not max_altitude_m > 0:
        raise ValueError(f"max_altitude_m={max_altitude_m!r} is invalid: expected a height > 0")

    uav_colour = UAV_COLOURS[np.arange(len(uavs)) % len(UAV_COLOURS)]
    served = serving >= 0
    user_colour = np.where(served[:, None], uav_colour[np.maximum(serving, 0)], UNSERVED_RGB)

    fig = Figure(figsize=(FIGURE_SIZE_IN, FIGURE_SIZE_IN), dpi=DPI)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.11, 0.08, 0.86, 0.86))
    side_m = street_map.n_cells * street_map.cell_size_m
    ax.imshow(_map_image(street_map), origin="lower", extent=(0, side_m, 0, side_m), interpolation="nearest")
    ax.set_xlim(0, area_size_m)
    ax.set_ylim(0, area_size_m)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"t = {t_s:.0f} s" + (f" — {title}" if title else ""))

    links = np.stack([uavs[serving[served], :2], users[served]], axis=1)  # (n_served, 2 ends, 2)
    ax.add_collection(LineCollection(links, colors=user_colour[served], linewidths=0.8, alpha=0.8, zorder=2))
    if destinations_xy_m is not None:
        dest = np.asarray(destinations_xy_m, dtype=float).reshape(-1, 2)
        ax.scatter(dest[:, 0], dest[:, 1], marker="x", s=25, c=user_colour, linewidths=1.2, zorder=2)
    ax.scatter(users[:, 0], users[:, 1], s=28, c=user_colour, edgecolors="black", linewidths=0.5, zorder=3)
    size = 60 + 140 * np.clip(uavs[:, 2] / max_altitude_m, 0, 1)
    ax.scatter(uavs[:, 0], uavs[:, 1], marker="^", s=size, c=uav_colour, edgecolors="black", zorder=4)
    for u, (x, y, h) in enumerate(uavs):  # one label per UAV, not per link
        ax.annotate(
            f"U{u} {h:.0f} m",
            (x, y),
            xytext=(7, 5),
            textcoords="offset points",
            fontsize=8,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.75, "lw": 0},
            zorder=5,
        )

    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
