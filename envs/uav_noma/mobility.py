"""User mobility: Manhattan street grid with debris, Dijkstra routes from the CCC (MODEL.md §3, paper §II-B).

The area is a raster of square cells indexed ``[ix, iy]``; cell ``(ix, iy)`` covers
``[ix·c, (ix+1)·c) × [iy·c, (iy+1)·c)`` with c the cell size. The flat index of a cell is ``ix·n + iy``
(C order of the ``(n, n)`` arrays), which is also its node number in the street graph.

A cell is street when ``(ix·c) mod pitch < width`` or ``(iy·c) mod pitch < width``; the rest are building
blocks, impassable. Each street cell carries a debris cost C ~ U(0, f·V_max) and a speed V_max − C.
Users start at or near the CCC (:func:`user_start_points`) and follow the fastest route to their
destination; the routes are one ``scipy.sparse.csgraph.dijkstra`` call from the users' start cells, and
:func:`positions_at` interpolates all users at once every time step.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from envs.uav_noma.config import ScenarioConfig, on_street_line

__all__ = [
    "Routes",
    "StreetMap",
    "draw_destinations",
    "make_street_map",
    "plan_routes",
    "positions_at",
    "positions_on",
    "street_graph",
    "user_start_points",
]


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)  # eq=False: hash by identity, so a StreetMap can key a cache (render.py)
class StreetMap:
    """The street raster, its debris speeds and its routing graph (MODEL.md §3).

    :param cell_size_m: side of one square cell (m).
    :param n_cells: n, cells per side; the map covers ``[0, n·cell_size_m]²``.
    :param is_street: (n, n) bool, indexed ``[ix, iy]``; False on building blocks.
    :param speed_mps: (n, n) float, user speed V_max − C on a street cell (m/s); 0 on buildings.
    :param graph: (n², n²) ``scipy.sparse.csr_array``; entry ``[a, b]`` is the travel time (s) from the centre
        of street cell a to the centre of its 4-neighbour b: ``(c/2)/v_a + (c/2)/v_b``. Only street cells
        with a positive speed have edges.
    """

    cell_size_m: float
    n_cells: int
    is_street: np.ndarray
    speed_mps: np.ndarray
    graph: csr_array

    def cell_center_m(self, cells: np.ndarray | int) -> np.ndarray:
        """Centre of flat-indexed cells: (...,) int → (..., 2) xy (m)."""
        cells = np.asarray(cells)
        ix, iy = np.divmod(cells, self.n_cells)
        return (np.stack([ix, iy], axis=-1) + 0.5) * self.cell_size_m

    def cell_of(self, xy_m: np.ndarray) -> np.ndarray:
        """Flat index of the cell containing each point: (..., 2) xy (m) → (...,) int.

        Points outside the map are clipped to the nearest border cell (use :meth:`is_street_xy` to test).
        """
        xy_m = _as_xy(xy_m, "xy_m")
        ij = np.clip(np.floor(xy_m / self.cell_size_m).astype(np.int64), 0, self.n_cells - 1)
        return ij[..., 0] * self.n_cells + ij[..., 1]

    def is_street_xy(self, xy_m: np.ndarray) -> np.ndarray:
        """Whether each point lies on a street cell: (..., 2) xy (m) → (...,) bool; False outside the map."""
        xy_m = _as_xy(xy_m, "xy_m")
        side_m = self.n_cells * self.cell_size_m
        inside = np.all((xy_m >= 0) & (xy_m <= side_m), axis=-1)
        return inside & self.is_street.ravel()[self.cell_of(xy_m)]


@dataclass(frozen=True, eq=False)
class Routes:
    """Every user's route, padded to a common number of waypoints L.

    :param waypoints_xy_m: (K, L, 2) route points (m): the origin, the centre of the origin cell, then
        alternately the border to the next cell and that cell's centre, up to the destination centre;
        padded with the last point. A user who cannot move (V_max = 0) has every waypoint at the origin.
    :param arrival_time_s: (K, L) time (s) the user reaches each waypoint, starting at 0, non-decreasing,
        padded with the last time; ``inf`` after the origin for a user who cannot move.
    :param duration_s: (K,) time to reach the destination (s), ``inf`` if it is never reached.
    """

    waypoints_xy_m: np.ndarray
    arrival_time_s: np.ndarray
    duration_s: np.ndarray


def street_graph(is_street: np.ndarray, speed_mps: np.ndarray, cell_size_m: float) -> csr_array:
    """4-neighbour graph over street cells, edge cost = travel time (s) between the two cell centres.

    Half a cell is crossed at the speed of each cell: cost ``(c/2)/v_a + (c/2)/v_b`` (MODEL.md §3,
    "distance / speed"). Cells with zero speed (buildings, or V_max = 0) have no edges.

    :param is_street: (n, n) bool ``[ix, iy]``.
    :param speed_mps: (n, n) speed (m/s).
    :param cell_size_m: cell side (m).
    :return: (n², n²) csr_array with both directions stored.
    """
    n = is_street.shape[0]
    node = np.arange(n * n).reshape(n, n)
    passable = is_street & (speed_mps > 0)
    half_time_s = np.divide(cell_size_m / 2, speed_mps, out=np.full(speed_mps.shape, np.inf), where=passable)
    rows, cols, costs = [], [], []
    lo, hi, every = slice(None, -1), slice(1, None), slice(None)
    for a, b in (((lo, every), (hi, every)), ((every, lo), (every, hi))):  # x-neighbours, y-neighbours
        both = passable[a] & passable[b]
        node_a, node_b = node[a][both], node[b][both]
        cost_s = half_time_s[a][both] + half_time_s[b][both]
        rows += [node_a, node_b]
        cols += [node_b, node_a]
        costs += [cost_s, cost_s]
    return csr_array(
        (np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))), shape=(n * n, n * n)
    )


def make_street_map(rng: np.random.Generator, cfg: ScenarioConfig | Mapping[str, Any]) -> StreetMap:
    """Draw the street map and its debris once per env (MODEL.md §3).

    Uses ``cfg.area_size_m``, ``cell_size_m``, ``street_pitch_m``, ``street_width_m``,
    ``max_user_speed_mps`` and ``debris_max_fraction``.

    :param rng: the map's random generator (debris costs).
    :param cfg: scenario config (or a mapping of its fields).
    """
    cfg = ScenarioConfig.from_mapping(cfg)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng={rng!r} is invalid: expected a numpy.random.Generator")
    cell_m = float(cfg.cell_size_m)
    n = int(np.ceil(cfg.area_size_m / cell_m - 1e-9))  # a partial last cell still counts
    street_line = on_street_line(np.arange(n) * cell_m, cfg.street_pitch_m, cfg.street_width_m)
    is_street = street_line[:, None] | street_line[None, :]
    v_max = float(cfg.max_user_speed_mps)
    debris_mps = rng.uniform(0.0, cfg.debris_max_fraction * v_max, size=(n, n))
    speed_mps = np.where(is_street, v_max - debris_mps, 0.0)
    graph = street_graph(is_street, speed_mps, cell_m)
    return StreetMap(cell_m, n, _readonly(is_street), _readonly(speed_mps), graph)


def draw_destinations(
    rng: np.random.Generator,
    street_map: StreetMap,
    n_users: int,
    origin_xy_m: np.ndarray,
    min_distance_m: float,
) -> np.ndarray:
    """Draw one destination per user: a uniform street cell whose centre is ≥ min_distance_m from the origin.

    Users draw independently (two may share a destination).

    :param rng: the episode's random generator.
    :param n_users: K.
    :param origin_xy_m: (2,) the CCC (m).
    :param min_distance_m: minimum Euclidean distance from the origin to the destination centre (m).
    :return: (K,) flat cell indices.
    """
    if isinstance(n_users, bool) or not isinstance(n_users, int | np.integer) or n_users < 0:
        raise ValueError(f"n_users={n_users!r} is invalid: expected an integer ≥ 0")
    origin = _as_xy(origin_xy_m, "origin_xy_m").reshape(2)
    centres = street_map.cell_center_m(np.arange(street_map.n_cells**2))
    far = np.linalg.norm(centres - origin, axis=-1) >= min_distance_m
    candidates = np.flatnonzero(street_map.is_street.ravel() & far)
    if candidates.size == 0:
        raise ValueError(
            f"min_distance_m={min_distance_m!r} is invalid: no street cell is that far from {origin.tolist()}"
        )
    return rng.choice(candidates, size=int(n_users))


def user_start_points(
    street_map: StreetMap, origin_xy_m: np.ndarray, n_users: int, n_groups: int, radius_m: float
) -> np.ndarray:
    """Where each user starts (MODEL.md §3.3): at the origin, or in groups round it. No randomness.

    ``radius_m`` = 0: every user starts on the origin point itself. ``radius_m`` > 0: user k belongs to
    group k mod ``n_groups``; group j starts at the centre of the street cell nearest to
    ``origin + radius_m·(cos 2πj/n_groups, sin 2πj/n_groups)`` (ties: the lowest cell index).

    :param origin_xy_m: (2,) the CCC (m).
    :param n_users: K.
    :param n_groups: number of groups (U in the env), ≥ 1.
    :param radius_m: distance of the groups' ideal points from the origin (m), ≥ 0.
    :return: (K, 2) start points (m), on street cells when ``radius_m`` > 0.
    """
    origin = _as_xy(origin_xy_m, "origin_xy_m").reshape(2)
    for name, value, low in (("n_users", n_users, 0), ("n_groups", n_groups, 1)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise ValueError(f"{name}={value!r} is invalid: expected an integer ≥ {low}")
    if not (np.isfinite(radius_m) and radius_m >= 0):
        raise ValueError(f"radius_m={radius_m!r} is invalid: expected a finite distance ≥ 0")
    if radius_m == 0:
        return np.tile(origin, (int(n_users), 1))
    angle = 2 * np.pi * np.arange(n_groups) / n_groups
    ideal = origin + radius_m * np.column_stack([np.cos(angle), np.sin(angle)])  # (groups, 2)
    street_cells = np.flatnonzero(street_map.is_street.ravel())
    centres = street_map.cell_center_m(street_cells)  # (S, 2)
    nearest = np.argmin(np.linalg.norm(ideal[:, None] - centres[None], axis=-1), axis=1)  # (groups,)
    return centres[nearest][np.arange(n_users) % n_groups]


def plan_routes(street_map: StreetMap, origin_xy_m: np.ndarray, destination_cells: np.ndarray) -> Routes:
    """Fastest routes from each user's origin to its destination, by one Dijkstra from the origin cells.

    A route goes from its origin point straight to the centre of that point's cell (at that cell's speed),
    then cell centre to cell centre along scipy's shortest path, each half cell at its own speed. A
    destination in the origin cell gives a route that ends at that cell's centre.

    :param origin_xy_m: (2,) one origin for every user (the CCC), or (K, 2) one per user (m); each must
        lie on a street cell.
    :param destination_cells: (K,) flat indices of street cells.
    """
    dest = np.asarray(destination_cells).reshape(-1)
    origins = _as_xy(origin_xy_m, "origin_xy_m")
    if origins.ndim == 1:
        origins = np.broadcast_to(origins, (dest.size, 2))
    if origins.shape != (dest.size, 2):
        raise ValueError(
            f"origin_xy_m has shape {origins.shape}: expected (2,) or (K, 2), K = {dest.size} destinations"
        )
    n_nodes = street_map.n_cells**2
    street = street_map.is_street.ravel()
    on_street = street_map.is_street_xy(origins)
    if not np.all(on_street):
        raise ValueError(
            f"origin_xy_m={origins[~on_street].tolist()} is invalid: expected points on street cells"
        )
    if dest.size and (not np.issubdtype(dest.dtype, np.integer) or dest.min() < 0 or dest.max() >= n_nodes):
        raise ValueError(
            f"destination_cells={dest!r} is invalid: expected flat cell indices in [0, {n_nodes})"
        )
    if not np.all(street[dest]):
        raise ValueError(f"destination_cells={dest[~street[dest]]!r} are invalid: expected street cells")
    speed = street_map.speed_mps.ravel()
    if dest.size == 0:  # no user: no route (and no Dijkstra source)
        return Routes(_readonly(np.empty((0, 2, 2))), _readonly(np.zeros((0, 2))), _readonly(np.empty(0)))
    origin_cell = street_map.cell_of(origins)  # (K,)
    sources, source_of = np.unique(origin_cell, return_inverse=True)  # one Dijkstra row per distinct cell

    dist_s, pred = dijkstra(street_map.graph, directed=True, indices=sources, return_predecessors=True)
    dist_s, pred = dist_s.reshape(len(sources), -1), pred.reshape(len(sources), -1)  # (sources, n²)
    moves = np.isfinite(dist_s[source_of, dest]) & (speed[origin_cell] > 0)  # False only when V_max = 0

    # Walk back from all destinations at once; the loop runs over path length, vectorized over users.
    cur = np.where(moves, dest, origin_cell)
    back = [cur]
    while np.any(cur != origin_cell):
        cur = np.where(cur != origin_cell, pred[source_of, cur], origin_cell)
        back.append(cur)
    back = np.stack(back, axis=1)  # (K, P): destination … origin, then origin repeated
    n_path = np.count_nonzero(back != origin_cell[:, None], axis=1) + 1  # cells on each path, origin included
    order = n_path[:, None] - 1 - np.arange(back.shape[1])  # reverse each row, pad with the destination
    path = np.take_along_axis(back, np.maximum(order, 0), axis=1)  # (K, P): origin … destination …

    centre = street_map.cell_center_m(path)  # (K, P, 2)
    border = (centre[:, :-1] + centre[:, 1:]) / 2  # (K, P-1, 2), shared edge of consecutive cells
    K, P = path.shape
    waypoints = np.empty((K, 2 * P, 2))
    waypoints[:, 0] = origins
    waypoints[:, 1::2] = centre
    waypoints[:, 2::2] = border

    half_cell_m = street_map.cell_size_m / 2
    step = path[:, 1:] != path[:, :-1]  # False on padding
    leg_s = np.zeros((K, 2 * P - 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        leg_s[:, 0] = np.linalg.norm(centre[:, 0] - origins, axis=-1) / speed[origin_cell]
        leg_s[:, 1::2] = np.where(step, half_cell_m / speed[path[:, :-1]], 0.0)  # centre → border
        leg_s[:, 2::2] = np.where(step, half_cell_m / speed[path[:, 1:]], 0.0)  # border → next centre
    arrival = np.concatenate([np.zeros((K, 1)), np.cumsum(leg_s, axis=1)], axis=1)
    waypoints[~moves] = origins[~moves, None]
    arrival[~moves, 1:] = np.inf
    return Routes(_readonly(waypoints), _readonly(arrival), _readonly(arrival[:, -1].copy()))


def positions_at(routes: Routes, t_s: float) -> np.ndarray:
    """Every user's position at time t, by linear interpolation along its route (vectorized over users).

    Users stop at their destination; a user who cannot move stays at the origin.

    :param t_s: time since the episode start (s), ≥ 0.
    :return: (K, 2) xy (m).
    """
    return positions_on(routes, np.array([t_s], dtype=float))[0]


_TRACK_CHUNK = 4_000_000
"""Most (time, user, waypoint) comparisons :func:`positions_on` holds at once (bytes of a bool array)."""


def positions_on(routes: Routes, times_s: np.ndarray) -> np.ndarray:
    """Every user's position at each of several times: :func:`positions_at` for each, in one pass.

    Why: the env needs the users at every time step of an episode, and their motion depends on t alone
    (§3.3), so it computes the whole track at reset instead of ~15 small numpy calls per time step.
    The arithmetic is elementwise and the same as for one time, so each row equals ``positions_at``.

    :param times_s: (T,) times since the episode start (s), each finite and ≥ 0.
    :return: (T, K, 2) xy (m).
    """
    t = np.asarray(times_s, dtype=float)
    if t.ndim != 1 or not (np.all(np.isfinite(t)) and np.all(t >= 0)):
        raise ValueError(f"t_s={times_s!r} is invalid: expected finite times ≥ 0")
    times = routes.arrival_time_s  # (K, L)
    points = routes.waypoints_xy_m  # (K, L, 2)
    K, L = times.shape
    rows = np.arange(K)
    count = np.empty((t.size, K), dtype=np.intp)  # waypoints reached by each time, per user
    chunk = max(_TRACK_CHUNK // max(K * L, 1), 1)
    for start in range(0, t.size, chunk):
        part = t[start : start + chunk, None, None]
        count[start : start + chunk] = np.count_nonzero(times <= part, axis=2)
    seg = np.minimum(count, L - 1) - 1  # (T, K) segment seg → seg+1
    t0, t1 = times[rows, seg], times[rows, seg + 1]
    span = t1 - t0
    frac = np.divide(t[:, None] - t0, span, out=np.ones(seg.shape), where=span > 0)  # 0 span: end
    frac = np.clip(frac, 0.0, 1.0)[..., None]  # inf span (cannot move): 0, stays put
    p0 = points[rows, seg]
    return p0 + frac * (points[rows, seg + 1] - p0)


def _as_xy(xy_m: np.ndarray, name: str) -> np.ndarray:
    xy = np.asarray(xy_m, dtype=float)
    if xy.ndim == 0 or xy.shape[-1] != 2:
        raise ValueError(f"{name} has shape {xy.shape}: expected (..., 2) xy coordinates in m")
    return xy
