"""Street map, debris speeds, Dijkstra routes and user motion (MODEL.md §3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from envs.uav_noma.config import ScenarioConfig
from envs.uav_noma.mobility import (
    Routes,
    StreetMap,
    draw_destinations,
    make_street_map,
    plan_routes,
    positions_at,
    street_graph,
    user_start_points,
)

CFG = ScenarioConfig()
CCC = np.array(CFG.ccc_xy_m)  # (500, 500)


@pytest.fixture(scope="module")
def street_map() -> StreetMap:
    return make_street_map(np.random.default_rng(7), CFG)


@pytest.fixture(scope="module")
def routes(street_map: StreetMap) -> tuple[np.ndarray, Routes]:
    dest = draw_destinations(np.random.default_rng(8), street_map, 12, CCC, CFG.min_destination_distance_m)
    return dest, plan_routes(street_map, CCC, dest)


# ---------------------------------------------------------------------- helpers
def route_cells(street_map: StreetMap, routes: Routes, k: int) -> np.ndarray:
    """Cells visited by user k: the cells of the centre waypoints (odd indices), padding removed."""
    cells = street_map.cell_of(routes.waypoints_xy_m[k, 1::2])
    return cells[np.concatenate([[True], cells[1:] != cells[:-1]])]


def assert_route_on_streets(street_map: StreetMap, routes: Routes) -> None:
    """Every waypoint segment (21 points each) and every 1 s position lies on a street cell."""
    w = routes.waypoints_xy_m  # (K, L, 2)
    s = np.linspace(0, 1, 21)[None, None, :, None]
    segment_points = w[:, :-1, None] + s * (w[:, 1:, None] - w[:, :-1, None])  # (K, L-1, 21, 2)
    assert street_map.is_street_xy(segment_points).all()
    finite = routes.duration_s[np.isfinite(routes.duration_s)]
    horizon = math.ceil(finite.max()) + 2 if finite.size else 2
    for t in range(horizon):
        assert street_map.is_street_xy(positions_at(routes, t)).all(), t


def assert_cells_adjacent(street_map: StreetMap, routes: Routes) -> None:
    """Consecutive route cells are 4-neighbours: never a diagonal jump across a block corner."""
    n = street_map.n_cells
    for k in range(len(routes.duration_s)):
        ix, iy = np.divmod(route_cells(street_map, routes, k), n)
        assert np.all(np.abs(np.diff(ix)) + np.abs(np.diff(iy)) == 1)


def origin_leg_s(street_map: StreetMap, origin: np.ndarray) -> float:
    """Time from the origin point to its cell centre at the origin cell's speed."""
    cell = int(street_map.cell_of(origin))
    return float(np.linalg.norm(street_map.cell_center_m(cell) - origin) / street_map.speed_mps.flat[cell])


# ---------------------------------------------------------------------- layout
def test_layout_at_hand_picked_cells(street_map: StreetMap) -> None:
    # 1000 m / 10 m = 100 cells. ix is a street column when (10·ix) mod 100 < 20, i.e. ix mod 10 ∈ {0, 1}.
    assert street_map.n_cells == 100
    s = street_map.is_street
    assert s[0, 0] and s[1, 1] and s[0, 5] and s[5, 0] and s[10, 37]  # on a street column or row
    assert s[50, 50] and s[51, 51]  # the intersection at the CCC
    assert not s[5, 5] and not s[2, 2] and not s[9, 9] and not s[55, 42]  # inside blocks (20 m is not < 20 m)
    # Fraction of street cells: 1 − 0.8² = 0.36.
    assert s.mean() == pytest.approx(0.36)
    # CCC (500, 500) lies in cell (50, 50), flat 50·100 + 50 = 5050, centre (505, 505).
    assert street_map.cell_of(CCC) == 5050
    np.testing.assert_allclose(street_map.cell_center_m(5050), [505.0, 505.0])
    assert street_map.is_street_xy(CCC) and not street_map.is_street_xy(np.array([55.0, 55.0]))
    assert not street_map.is_street_xy(np.array([-1.0, 5.0]))  # outside the map


def test_debris_speeds(street_map: StreetMap) -> None:
    # speed = V_max − C with C ~ U(0, 0.7·10): street speeds in [3, 10] m/s, buildings 0.
    v = street_map.speed_mps
    assert np.all(v[~street_map.is_street] == 0)
    street_v = v[street_map.is_street]
    assert street_v.min() >= 3.0 and street_v.max() <= 10.0
    assert street_v.mean() == pytest.approx(6.5, abs=0.15)  # mean of U(3, 10); 3600 cells
    again = make_street_map(np.random.default_rng(7), CFG)
    np.testing.assert_array_equal(again.speed_mps, v)  # the map is a function of its generator


def test_edge_costs_hand_computed() -> None:
    # 2×2 street cells, 10 m: v[ix, iy] = [[2, 5], [4, 10]] m/s; flat index ix·2 + iy.
    speed = np.array([[2.0, 5.0], [4.0, 10.0]])
    graph = street_graph(np.ones((2, 2), bool), speed, 10.0)
    assert graph.nnz == 8  # 4 undirected edges, both directions
    assert graph[0, 2] == pytest.approx(5 / 2 + 5 / 4)  # (0,0)→(1,0): 3.75 s
    assert graph[0, 1] == pytest.approx(5 / 2 + 5 / 5)  # (0,0)→(0,1): 3.5 s
    assert graph[1, 3] == pytest.approx(5 / 5 + 5 / 10)  # (0,1)→(1,1): 1.5 s
    assert graph[2, 3] == pytest.approx(5 / 4 + 5 / 10)  # (1,0)→(1,1): 1.75 s
    assert graph[3, 2] == graph[2, 3] and graph[0, 3] == 0  # symmetric; no diagonal edge
    # A building (0,1) cuts its edges: only (0,0)–(1,0) and (1,0)–(1,1) remain.
    graph = street_graph(np.array([[True, False], [True, True]]), speed * np.array([[1, 0], [1, 1]]), 10.0)
    assert graph.nnz == 4 and graph[0, 1] == 0 and graph[1, 3] == 0


def test_edge_costs_on_map(street_map: StreetMap) -> None:
    v = street_map.speed_mps
    # (0,0)→(1,0) is flat 0 → 100; (50,50)→(50,51) is 5050 → 5051; cost (10/2)/v_a + (10/2)/v_b.
    assert street_map.graph[0, 100] == pytest.approx(5 / v[0, 0] + 5 / v[1, 0])
    assert street_map.graph[5050, 5051] == pytest.approx(5 / v[50, 50] + 5 / v[50, 51])
    assert street_map.graph[202].nnz == 0  # (2,2) is a building
    clean = make_street_map(np.random.default_rng(0), ScenarioConfig(debris_max_fraction=0.0))
    np.testing.assert_allclose(clean.graph.data, 1.0)  # no debris: 5/10 + 5/10 = 1 s per edge
    # x-neighbour pairs: 20 street rows × 99 + 80 other rows × 10 (pairs (0,1), (10,11), …); same along y;
    # both directions stored: 2 · 2 · (20·99 + 80·10) = 11120.
    assert clean.graph.nnz == 2 * 2 * (20 * 99 + 80 * 10)


# ---------------------------------------------------------------------- destinations
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), min_distance_m=st.floats(0.0, 600.0))
def test_destinations_far_and_on_streets(street_map: StreetMap, seed: int, min_distance_m: float) -> None:
    dest = draw_destinations(np.random.default_rng(seed), street_map, 20, CCC, min_distance_m)
    assert dest.shape == (20,)
    assert street_map.is_street.ravel()[dest].all()
    assert np.all(np.linalg.norm(street_map.cell_center_m(dest) - CCC, axis=-1) >= min_distance_m)


def test_destinations_impossible_distance(street_map: StreetMap) -> None:
    with pytest.raises(ValueError, match="min_distance_m"):
        draw_destinations(np.random.default_rng(0), street_map, 3, CCC, 2000.0)


# ---------------------------------------------------------------------- routes
def test_routes_stay_on_streets(street_map: StreetMap, routes: tuple[np.ndarray, Routes]) -> None:
    _, r = routes
    assert_route_on_streets(street_map, r)
    assert_cells_adjacent(street_map, r)


def test_route_time_is_shortest_path_time(street_map: StreetMap, routes: tuple[np.ndarray, Routes]) -> None:
    dest, r = routes
    dist_s = dijkstra(street_map.graph, indices=5050)
    leg_s = origin_leg_s(street_map, CCC)  # √(5² + 5²) m = 7.07 m at the origin cell's speed
    np.testing.assert_allclose(r.duration_s, dist_s[dest] + leg_s, rtol=1e-12)
    for k in range(len(dest)):
        cells = route_cells(street_map, r, k)
        assert cells[0] == 5050 and cells[-1] == dest[k]
        edge_s = np.asarray(street_map.graph[cells[:-1], cells[1:]]).ravel()
        assert np.all(edge_s > 0)  # every step is an edge of the graph
        assert edge_s.sum() == pytest.approx(dist_s[dest[k]], rel=1e-12)


def test_arrival_when_shortest_path_says(street_map: StreetMap, routes: tuple[np.ndarray, Routes]) -> None:
    dest, r = routes
    goal = street_map.cell_center_m(dest)
    expected_s = dijkstra(street_map.graph, indices=5050)[dest] + origin_leg_s(street_map, CCC)
    steps = np.arange(math.ceil(expected_s.max()) + 3)
    at_goal = np.array([np.all(np.isclose(positions_at(r, t), goal), axis=-1) for t in steps])  # (T, K)
    first = at_goal.argmax(axis=0)
    assert at_goal.any(axis=0).all()
    assert np.all(np.abs(first - expected_s) <= 1)
    assert np.all(at_goal[first.max() :])  # once there, users stay


def test_start_at_origin_and_speed_bound(street_map: StreetMap, routes: tuple[np.ndarray, Routes]) -> None:
    _, r = routes
    np.testing.assert_array_equal(positions_at(r, 0.0), np.broadcast_to(CCC, (12, 2)))
    track = np.stack([positions_at(r, t) for t in np.arange(0, 200, 1.0)])  # (T, K, 2)
    step_m = np.linalg.norm(np.diff(track, axis=0), axis=-1)
    assert step_m.max() <= CFG.max_user_speed_mps + 1e-9  # never faster than V_max
    assert step_m.max() > 0.3 * CFG.max_user_speed_mps  # and they do move


def test_positions_match_reference_interp(routes: tuple[np.ndarray, Routes]) -> None:
    _, r = routes
    for t in (0.0, 0.3, 1.0, 17.5, 60.0, 123.4, 1e4):
        ref = np.array(
            [
                [np.interp(t, r.arrival_time_s[k], r.waypoints_xy_m[k, :, i]) for i in range(2)]
                for k in range(len(r.duration_s))
            ]
        )
        np.testing.assert_allclose(positions_at(r, t), ref, atol=1e-9)


def test_destination_in_origin_cell(street_map: StreetMap) -> None:
    r = plan_routes(street_map, CCC, np.array([5050, 5051]))
    leg_s = origin_leg_s(street_map, CCC)
    assert r.duration_s[0] == pytest.approx(leg_s)
    np.testing.assert_allclose(positions_at(r, 0.0), [[500, 500], [500, 500]])
    np.testing.assert_allclose(positions_at(r, 100.0), [[505, 505], [505, 515]])
    # Half-way along the 7.07 m diagonal leg: (502.5, 502.5).
    np.testing.assert_allclose(positions_at(r, leg_s / 2)[0], [502.5, 502.5])


def test_users_never_move_when_vmax_is_zero() -> None:
    cfg = ScenarioConfig(max_user_speed_mps=0.0)
    still = make_street_map(np.random.default_rng(0), cfg)
    assert still.graph.nnz == 0 and np.all(still.speed_mps == 0)
    dest = draw_destinations(np.random.default_rng(1), still, 5, CCC, 200.0)
    r = plan_routes(still, CCC, np.append(dest, 5050))  # also a destination in the origin cell
    assert np.all(np.isinf(r.duration_s))
    for t in (0.0, 1.0, 179.0, 1e6):
        np.testing.assert_array_equal(positions_at(r, t), np.broadcast_to(CCC, (6, 2)))


def test_bad_input(street_map: StreetMap, routes: tuple[np.ndarray, Routes]) -> None:
    with pytest.raises(ValueError, match="origin_xy_m"):
        plan_routes(street_map, np.array([55.0, 55.0]), np.array([0]))  # inside a block
    with pytest.raises(ValueError, match="destination_cells"):
        plan_routes(street_map, CCC, np.array([202]))  # a building cell
    with pytest.raises(ValueError, match="t_s"):
        positions_at(routes[1], -1.0)


# ---------------------------------------------------------------------- properties on small maps
@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    area_size_m=st.sampled_from([100.0, 150.0, 230.0, 300.0]),
    street_pitch_m=st.sampled_from([30.0, 40.0, 50.0, 70.0]),
    street_width_m=st.sampled_from([5.0, 10.0, 20.0]),
    max_user_speed_mps=st.sampled_from([1.0, 10.0, 25.0]),
    n_users=st.integers(1, 8),
    data=st.data(),
)
def test_routes_properties_small_maps(
    seed: int,
    area_size_m: float,
    street_pitch_m: float,
    street_width_m: float,
    max_user_speed_mps: float,
    n_users: int,
    data: st.DataObject,
) -> None:
    cfg = ScenarioConfig(
        area_size_m=area_size_m,
        street_pitch_m=street_pitch_m,
        street_width_m=min(street_width_m, street_pitch_m - 10.0),
        max_user_speed_mps=max_user_speed_mps,
        uav_init_radius_m=0.0,
        user_start_radius_m=1.0,  # starts snapped to streets: any centre is allowed (this test draws origins)
    )
    rng = np.random.default_rng(seed)
    m = make_street_map(rng, cfg)
    street = np.flatnonzero(m.is_street.ravel())
    origin_cell = int(street[data.draw(st.integers(0, street.size - 1))])
    origin = m.cell_center_m(origin_cell) + data.draw(st.sampled_from([-4.0, 0.0, 3.0]))  # inside the cell
    dest = draw_destinations(rng, m, n_users, origin, min_distance_m=area_size_m / 4)

    r = plan_routes(m, origin, dest)
    assert r.waypoints_xy_m.shape[:2] == r.arrival_time_s.shape
    assert np.all(np.diff(r.arrival_time_s, axis=1) >= 0)
    expected_s = dijkstra(m.graph, indices=origin_cell)[dest] + origin_leg_s(m, origin)
    np.testing.assert_allclose(r.duration_s, expected_s, rtol=1e-12)
    np.testing.assert_allclose(positions_at(r, 0.0), np.broadcast_to(origin, (n_users, 2)))
    np.testing.assert_allclose(positions_at(r, float(r.duration_s.max())), m.cell_center_m(dest), atol=1e-9)
    assert_route_on_streets(m, r)
    assert_cells_adjacent(m, r)


# ---------------------------------------------------------------------- start points, one origin per user
def test_user_start_points_at_radius_zero_are_the_origin_itself(street_map: StreetMap) -> None:
    start = user_start_points(street_map, CCC, 6, 3, 0.0)
    np.testing.assert_array_equal(start, np.broadcast_to(CCC, (6, 2)))  # the CCC, not its cell's centre


def test_user_start_points_hand_picked(street_map: StreetMap) -> None:
    """U = 3 groups at 150 m: ideal points (650, 500), (425, 629.9), (425, 370.1) snap to street centres."""
    start = user_start_points(street_map, CCC, 6, 3, 150.0)
    groups = [[645.0, 505.0], [415.0, 625.0], [415.0, 375.0]]
    np.testing.assert_array_equal(start, groups + groups)  # user k in group k mod U
    assert street_map.is_street_xy(start).all()
    # 4 groups at 100 m, one per street leaving the CCC's crossing (each ideal point is a cell corner:
    # the tie goes to the lowest cell index).
    np.testing.assert_array_equal(
        user_start_points(street_map, CCC, 5, 4, 100.0),
        [[595.0, 505.0], [495.0, 605.0], [395.0, 505.0], [495.0, 405.0], [595.0, 505.0]],
    )


@settings(max_examples=30, deadline=None)
@given(
    n_users=st.integers(0, 12),
    n_groups=st.integers(1, 6),
    radius_m=st.floats(1.0, 500.0),
)
def test_user_start_points_properties(
    street_map: StreetMap, n_users: int, n_groups: int, radius_m: float
) -> None:
    start = user_start_points(street_map, CCC, n_users, n_groups, radius_m)
    assert start.shape == (n_users, 2)
    assert street_map.is_street_xy(start).all()
    group = np.arange(n_users) % n_groups
    for k in range(n_users):  # same group, same point; every point near its ideal point
        np.testing.assert_array_equal(start[k], start[group[k]])
        angle = 2 * np.pi * group[k] / n_groups
        ideal = CCC + radius_m * np.array([np.cos(angle), np.sin(angle)])
        # a building block is 80 m wide: a street cell centre lies within half a block and a cell of any point
        assert np.linalg.norm(start[k] - ideal) <= (100 - 20) / 2 + 10 * np.sqrt(2)


def test_user_start_points_bad_input(street_map: StreetMap) -> None:
    with pytest.raises(ValueError, match="n_groups=0"):
        user_start_points(street_map, CCC, 6, 0, 10.0)
    with pytest.raises(ValueError, match=r"radius_m=-1\.0"):
        user_start_points(street_map, CCC, 6, 3, -1.0)
    with pytest.raises(ValueError, match="n_users=True"):
        user_start_points(street_map, CCC, True, 3, 10.0)


def test_one_origin_is_the_same_as_that_origin_for_every_user(
    street_map: StreetMap, routes: tuple[np.ndarray, Routes]
) -> None:
    dest, r = routes
    tiled = plan_routes(street_map, np.tile(CCC, (len(dest), 1)), dest)
    np.testing.assert_array_equal(tiled.waypoints_xy_m, r.waypoints_xy_m)
    np.testing.assert_array_equal(tiled.arrival_time_s, r.arrival_time_s)


@settings(max_examples=20, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_users=st.integers(1, 8),
    radius_m=st.sampled_from([0.0, 60.0, 150.0]),
)
def test_routes_from_one_origin_per_user_match_a_loop_over_users(
    street_map: StreetMap, seed: int, n_users: int, radius_m: float
) -> None:
    """The batched routes (one Dijkstra over the distinct start cells) equal one call per user."""
    rng = np.random.default_rng(seed)
    origins = user_start_points(street_map, CCC, n_users, 3, radius_m)
    origins = origins + rng.uniform(-4.0, 4.0, origins.shape) * (radius_m > 0)  # anywhere in the start cell
    dest = draw_destinations(rng, street_map, n_users, CCC, CFG.min_destination_distance_m)
    r = plan_routes(street_map, origins, dest)
    np.testing.assert_array_equal(positions_at(r, 0.0), origins)
    for k in range(n_users):
        alone = plan_routes(street_map, origins[k], dest[k : k + 1])
        assert r.duration_s[k] == alone.duration_s[0]
        for t in (0.0, 0.4, 3.0, 25.0, 80.0, 1e4):
            np.testing.assert_array_equal(positions_at(r, t)[k], positions_at(alone, t)[0])
    assert_route_on_streets(street_map, r)
    assert_cells_adjacent(street_map, r)


def test_per_user_origins_bad_input(street_map: StreetMap) -> None:
    with pytest.raises(ValueError, match=r"shape \(3, 2\): expected \(2,\) or \(K, 2\), K = 2"):
        plan_routes(street_map, np.tile(CCC, (3, 1)), np.array([5050, 5051]))
    with pytest.raises(ValueError, match=r"origin_xy_m=\[\[55.0, 55.0\]\]"):
        plan_routes(street_map, np.array([CCC, [55.0, 55.0]]), np.array([5050, 5051]))
