"""ScenarioConfig: defaults from the paper's table, derived units, and one clear error per bad value."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from envs.uav_noma.config import ScenarioConfig


def test_defaults_match_paper_table():
    cfg = ScenarioConfig()
    assert (cfg.n_uavs, cfg.n_users, cfg.max_users_per_uav) == (3, 6, 4)
    assert cfg.carrier_frequency_hz == 2e9 and cfg.bandwidth_hz == 15e3
    assert cfg.n_steps == 180 and cfg.recluster_interval_s == 60
    assert cfg.ccc_xy_m == (500.0, 500.0)
    # 29 dBm = 10^(2.9) mW = 794.33 mW
    assert cfg.max_tx_power_w == pytest.approx(0.794328, rel=1e-6)
    # N = -100 dBm/Hz + 10·log10(15000) = -100 + 41.7609 = -58.2391 dBm = 1.5e-9 W
    assert cfg.noise_power_w == pytest.approx(1.5e-9, rel=1e-9)
    assert 10 * math.log10(cfg.noise_power_w) + 30 == pytest.approx(-58.2391, abs=1e-4)


def test_equal_clusters_capacity_is_k_over_u():
    assert ScenarioConfig(equal_clusters=True).capacity == 2
    assert ScenarioConfig().capacity == 4


def test_from_mapping_accepts_yaml_lists_and_overrides():
    cfg = ScenarioConfig.from_mapping({"power_levels": [1.0, 0.5], "n_users": 5}, access="oma")
    assert cfg.power_levels == (1.0, 0.5) and cfg.n_users == 5 and cfg.access == "oma"
    assert ScenarioConfig.from_mapping(cfg) is cfg


def test_unknown_key_is_rejected_with_suggestion():
    with pytest.raises(ValueError, match=r"'n_uav' \(did you mean 'n_uavs'\?\)"):
        ScenarioConfig.from_mapping({"n_uav": 3})


BAD_CONFIGS = [
    ({"n_uavs": 0}, "n_uavs"),
    ({"n_users": 0}, "n_users"),
    ({"n_users": 13}, "n_users"),  # more than U·υ = 12
    ({"min_altitude_m": 150.0}, "max_altitude_m"),  # h_min ≥ h_max
    ({"bandwidth_hz": 0.0}, "bandwidth_hz"),
    ({"bandwidth_hz": -1.0}, "bandwidth_hz"),
    ({"area_size_m": -5.0}, "area_size_m"),
    ({"step_s": 0}, "step_s"),
    ({"max_user_speed_mps": -1.0}, "max_user_speed_mps"),
    ({"access": "cdma"}, "access"),
    ({"channel": "free-space"}, "channel"),
    ({"flight_dims": 1}, "flight_dims"),
    ({"recluster_interval_s": 0}, "recluster_interval_s"),
    ({"power_levels": (1.5,)}, "power_levels"),
    ({"split_ratios": ()}, "split_ratios"),
    ({"equal_clusters": True, "n_users": 7}, "n_users"),
    ({"uav_init_altitude_m": (10.0, 95.0)}, "uav_init_altitude_m"),
    ({"debris_max_fraction": 1.0}, "debris_max_fraction"),
    ({"street_width_m": 100.0}, "street_width_m"),
    ({"n_uavs": 2.5}, "n_uavs"),
    ({"carrier_frequency_hz": float("nan")}, "carrier_frequency_hz"),
    ({"fixed_altitude_m": 200.0}, "fixed_altitude_m"),
    ({"observe_user_set": True}, "user_offset_scale_m"),  # the rows need a unit
    ({"observe_user_velocity": True}, "observe_user_velocity"),  # it extends the rows
]


@pytest.mark.parametrize(("kwargs", "field"), BAD_CONFIGS, ids=[f for _, f in BAD_CONFIGS])
def test_bad_config_names_the_field_and_value(kwargs, field):
    with pytest.raises(ValueError, match=rf"^{field}=") as err:
        ScenarioConfig.from_mapping(kwargs)
    assert "expected" in str(err.value)


def test_a_side_whose_centre_is_off_the_streets_fails_at_construction():
    """The users start at the CCC (area centre): 550 m lies inside a building block (pitch 100, width 20).
    With start groups round it (user_start_radius_m > 0) the starts are snapped to streets: allowed."""
    with pytest.raises(ValueError, match=r"area_size_m=1100\.0 .*lies on a street"):
        ScenarioConfig(area_size_m=1100.0, user_start_radius_m=0.0)
    assert ScenarioConfig(area_size_m=1100.0).area_size_m == 1100.0  # the default start: pairs round it


@given(st.integers(min_value=40, max_value=500))
@settings(max_examples=60, deadline=None)
def test_the_ccc_check_agrees_with_the_street_raster(tens_of_m):
    """Accepted exactly when the centre's 10 m cell is a street cell: cell i = ⌊side/2 / 10⌋, street when
    10·i mod 100 < 20, i.e. i mod 10 ∈ {0, 1}; an accepted map has the CCC on a street."""
    import numpy as np

    from envs.uav_noma.mobility import make_street_map

    area = 10.0 * tens_of_m
    fields = {"area_size_m": area, "uav_init_radius_m": 20.0, "user_start_radius_m": 0.0}  # users on the CCC
    on_street = (tens_of_m // 2) % 10 in (0, 1)
    if not on_street:
        with pytest.raises(ValueError, match="area_size_m"):
            ScenarioConfig(**fields)
        return
    cfg = ScenarioConfig(**fields)
    assert make_street_map(np.random.default_rng(0), cfg).is_street_xy(np.array(cfg.ccc_xy_m))
