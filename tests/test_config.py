"""Experiment configs: shipped files, key-path errors, map checks, round trips."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
import shapely

from experiments.config import (
    PAPER_TESTS,
    SHIPPED_CONFIGS,
    ExperimentConfig,
    check_against_world,
    config_to_yaml,
    load_config,
    shipped_config_path,
)
from setfusion.errors import ConfigError
from setfusion.world.maps import load_paper_map


def _write(tmp_path: Path, text: str, name: str = "cfg.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def test_shipped_configs_load_and_describe_the_paper_tests():
    # Section 5: test 1 = path b + C-estimator, 2 = b + dead reckoning,
    # 3 = a + C-estimator, 4 = a + dead reckoning (path a shortest, path b SUF).
    expected = {
        "test1": ("suf", "c_estimator"),
        "test2": ("suf", "dead_reckoning"),
        "test3": ("shortest", "c_estimator"),
        "test4": ("shortest", "dead_reckoning"),
    }
    for name in SHIPPED_CONFIGS:
        assert shipped_config_path(name).is_file()
        cfg = load_config(name)
        assert isinstance(cfg, ExperimentConfig)
    for name, (path, loc) in expected.items():
        cfg = load_config(name)
        assert (cfg.path.kind, cfg.localization.kind) == (path, loc)
        assert cfg.paper_test == int(name[-1])
        assert cfg.robot.radius == 9.0
    assert tuple(expected) == PAPER_TESTS


def test_shipped_true_errors_are_within_the_declared_bounds():
    # the C-estimator's guarantee needs |systematic| + random <= declared for every field
    for name in PAPER_TESTS:
        cfg = load_config(name)
        declared = cfg.odometry.declared.model_dump()
        for field, bound in declared.items():
            assert cfg.odometry.true.worst_case(field) <= bound + 1e-15, (name, field)
        assert not cfg.odometry.true.exceed_declared


def test_unknown_key_names_the_key_path(tmp_path):
    p = _write(tmp_path, """
        extends: default
        odometry:
          true:
            distance_scale: 0.01
    """)
    with pytest.raises(ConfigError, match=r"odometry\.true\.distance_scale: extra inputs are not"):
        load_config(p)


def test_wrong_type_names_the_key_and_the_value(tmp_path):
    p = _write(tmp_path, "legs: many\n")
    with pytest.raises(ConfigError, match=r"legs: .*valid integer.*'many'"):
        load_config(p)
    with pytest.raises(ConfigError, match=r"localization\.kind: .*'kalman'"):
        load_config({"localization": {"kind": "kalman"}})
    with pytest.raises(ConfigError, match=r"sensor\.max_range: .*greater than 0"):
        load_config({"sensor": {"max_range": -1.0}})


def test_missing_map_file_is_named(tmp_path):
    p = _write(tmp_path, "map: no_such_map.yaml\n")
    with pytest.raises(ConfigError, match=r"map: map file not found: .*no_such_map\.yaml"):
        load_config(p)


def test_missing_config_file_and_bad_yaml(tmp_path):
    with pytest.raises(ConfigError, match="config file not found"):
        load_config(tmp_path / "absent.yaml")
    p = _write(tmp_path, "legs: [1, 2\n")
    with pytest.raises(ConfigError, match=r"invalid YAML"):
        load_config(p)


def test_true_errors_beyond_the_declared_bounds_are_refused_unless_allowed():
    over = {"odometry": {"true": {"systematic": {"distance_scale": 0.5}}}}
    with pytest.raises(ConfigError, match=r"odometry\.true\.distance_scale: expected \|systematic"):
        load_config("test1", over)
    over["odometry"]["true"]["exceed_declared"] = True
    cfg = load_config("test1", over)
    assert cfg.odometry.true.worst_case("distance_scale") > cfg.odometry.declared.distance_scale


def test_yaml_true_key_is_a_name_not_a_boolean(tmp_path):
    # YAML 1.1 reads `true:` as the boolean True; the loader restores the key's name
    p = _write(tmp_path, """
        odometry:
          true:
            random: {distance_noise: 0.05}
    """)
    assert load_config(p).odometry.true.random.distance_noise == 0.05


def test_waypoints_kind_requires_and_forbids_waypoints():
    with pytest.raises(ConfigError, match=r"path\.waypoints: expected at least 2"):
        load_config({"path": {"kind": "waypoints"}})
    with pytest.raises(ConfigError, match=r"path\.waypoints: expected no explicit waypoints"):
        load_config({"path": {"kind": "suf", "waypoints": [[20, 23], [60, 23]]}})


def test_waypoint_inside_an_obstacle_is_detected_and_named():
    world = load_paper_map()
    bad = (90.0, 43.0)  # inside the upper bar of the paper map
    # independent oracle: shapely's distance to the obstacles is below the robot radius
    dist = min(shapely.Point(bad).distance(o) for o in world.obstacles)
    assert dist < 9.0
    cfg = load_config({"path": {"kind": "waypoints", "waypoints": [[20, 23], bad, [160, 23]]}})
    with pytest.raises(ConfigError, match=r"path\.waypoints\[1\]: waypoint \(90, 43\) is inside"):
        check_against_world(cfg, world)
    ok = load_config({"path": {"kind": "waypoints", "waypoints": [[20, 23], [160, 23]]}})
    check_against_world(ok, world)  # no error


def test_unknown_named_configuration():
    cfg = load_config({"path": {"kind": "suf", "start": "nowhere"}})
    with pytest.raises(ConfigError, match=r"path\.start: .*'nowhere'"):
        check_against_world(cfg, load_paper_map())


def test_extends_and_overrides_merge_deeply(tmp_path):
    p = _write(tmp_path, """
        extends: test3
        name: mine
        odometry:
          declared: {turn_noise: 0.004}
    """)
    cfg = load_config(p, {"seed": 7})
    base = load_config("test3")
    assert cfg.name == "mine" and cfg.seed == 7
    assert cfg.localization == base.localization
    assert cfg.odometry.declared.turn_noise == 0.004
    assert cfg.odometry.declared.distance_scale == base.odometry.declared.distance_scale


def test_resolved_yaml_round_trips(tmp_path):
    cfg = load_config("test2", {"seed": 3, "legs": 5})
    p = tmp_path / "resolved.yaml"
    p.write_text(config_to_yaml(cfg), encoding="utf-8")
    assert load_config(p) == cfg


def test_configs_are_frozen():
    cfg = load_config("test1")
    with pytest.raises(Exception, match="frozen"):
        cfg.legs = 3  # type: ignore[misc]


@pytest.mark.parametrize("body", ["", "\n  \n", "# only a comment\n", "null\n", "~\n"],
                         ids=["empty", "blank", "comment", "null", "tilde"])
def test_an_empty_config_file_is_refused_not_read_as_the_defaults(tmp_path, body):
    p = _write(tmp_path, body)
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    assert str(exc.value).startswith(
        f"{p.resolve()}: expected a mapping of config keys, found an empty file")


def test_an_unknown_key_gets_the_closest_key_of_its_section(tmp_path):
    p = _write(tmp_path, """
        extends: default
        odometry:
          true:
            systematic:
              distanse_scale: 0.01
        sensr: {}
    """)
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    msg = str(exc.value)
    assert "\n" not in msg
    assert ("odometry.true.systematic.distanse_scale: extra inputs are not permitted; "
            "did you mean 'distance_scale'?") in msg
    assert "sensr: extra inputs are not permitted; did you mean 'sensor'?" in msg


def test_a_missing_config_names_the_shipped_ones_and_the_closest(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError) as exc:
        load_config("tset2")
    msg = str(exc.value)
    assert msg.startswith("tset2: config file not found: ")
    assert all(name in msg for name in SHIPPED_CONFIGS)
    assert msg.endswith("did you mean 'test2'?")
    p = _write(tmp_path, "extends: defualt\n")
    with pytest.raises(ConfigError, match=r"extends: defualt: config file not found: .*"
                                          r"did you mean 'default'\?$"):
        load_config(p)


def test_the_shipped_config_names_are_the_package_data_configs():
    folder = shipped_config_path("default").parent
    files = {f.stem for f in folder.glob("*.yaml")} - {"paper_table1"}  # a table, not a config
    assert set(SHIPPED_CONFIGS) == files
