"""Hostile input: YAML files (maps, configs), field caches and scans, each refused or missed
with one clear message naming the user's key or argument."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from experiments.config import load_config
from planning.cache import CacheWarning, FieldCache
from setfusion.errors import ConfigError, ShapeError, ValidationError
from setfusion.world.laser import Scan
from setfusion.world.loader import load_map
from setfusion.yamlio import MAX_YAML_DEPTH, load_yaml, parse_yaml

PAPER_MAP = Path(__file__).resolve().parents[1] / "setfusion" / "world" / "maps" / "paper.yaml"


def _one_line(exc: pytest.ExceptionInfo) -> str:
    text = str(exc.value)
    assert "\n" not in text and len(text) < 400, text
    return text


# ----------------------------------------------------------------------------- YAML loader
def test_duplicate_key_is_refused_with_both_lines() -> None:
    with pytest.raises(ConfigError, match=r"f\.yaml: line 3, column 1: duplicate key "
                                          r"'obstacles' \(first at line 1\)") as exc:
        parse_yaml("obstacles: [1]\nname: x\nobstacles: [2]\n", "f.yaml")
    _one_line(exc)


def test_duplicate_nested_key_is_refused() -> None:
    with pytest.raises(ConfigError, match="duplicate key 'radius'"):
        parse_yaml("robot:\n  radius: 9\n  radius: 10\n", "c.yaml")


def test_alias_bomb_is_refused_fast_with_a_short_message() -> None:
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
        for p, c in zip("abcdefgh", "bcdefghi", strict=True)
    ) + "name: *i\n"
    assert len(bomb) < 500
    with pytest.raises(ConfigError, match="expected no YAML anchors, found &a") as exc:
        parse_yaml(bomb, "bomb.yaml")
    _one_line(exc)
    with pytest.raises(ConfigError, match="expected no YAML aliases, found \\*a"):
        parse_yaml("x: *a\n", "alias.yaml")


def test_nesting_depth_is_bounded() -> None:
    deep = "[" * (MAX_YAML_DEPTH + 1) + "]" * (MAX_YAML_DEPTH + 1)
    with pytest.raises(ConfigError, match=f"expected nesting at most {MAX_YAML_DEPTH} deep"):
        parse_yaml(deep, "deep.yaml")
    ok = "[" * MAX_YAML_DEPTH + "]" * MAX_YAML_DEPTH
    assert parse_yaml(ok) is not None


def test_file_size_is_bounded(tmp_path: Path) -> None:
    f = tmp_path / "big.yaml"
    f.write_text("name: " + "x" * 2000 + "\n")
    with pytest.raises(ConfigError, match="expected a YAML file of at most 1000 bytes"):
        load_yaml(f, max_bytes=1000)
    assert load_yaml(f, max_bytes=4000)["name"] == "x" * 2000


def test_non_utf8_is_one_line(tmp_path: Path) -> None:
    f = tmp_path / "latin1.yaml"
    f.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(ConfigError, match=r"latin1\.yaml: expected UTF-8 text, found byte "
                                          r"0xe9 at offset 9") as exc:
        load_map(f)
    _one_line(exc)


def test_exponent_numbers_are_numbers() -> None:
    assert parse_yaml("a: 1e6\nb: -2E-3\nc: 1e\nd: '1e6'\n") == \
        {"a": 1e6, "b": -2e-3, "c": "1e", "d": "1e6"}
    assert yaml.safe_load("a: 1e6") == {"a": "1e6"}  # the stock loader is unchanged


def test_plain_documents_parse_as_safe_load_does() -> None:
    text = PAPER_MAP.read_text(encoding="utf-8")
    assert parse_yaml(text) == yaml.safe_load(text)
    with pytest.raises(ConfigError, match="invalid YAML"):
        parse_yaml("!!python/object:os.system {}\n", "evil.yaml")


# ----------------------------------------------------------------------------- maps
def test_map_with_two_obstacle_lists_is_refused(tmp_path: Path) -> None:
    data = yaml.safe_load(PAPER_MAP.read_text(encoding="utf-8"))
    text = yaml.safe_dump(data, sort_keys=False)
    f = tmp_path / "twice.yaml"
    f.write_text(text + "obstacles: []\n")
    with pytest.raises(ConfigError, match=r"twice\.yaml: line \d+, column 1: duplicate key "
                                          r"'obstacles'"):
        load_map(f)


def test_huge_regular_polygon_is_refused_quickly(tmp_path: Path) -> None:
    f = tmp_path / "sides.yaml"
    f.write_text(
        "name: m\nboundary: {rectangle: [0, 0, 100, 100]}\nobstacles:\n"
        "  - name: o\n    regular: {center: [50, 50], radius: 5, sides: 1000000000}\n"
    )
    with pytest.raises(ConfigError, match=r"obstacles\[0\]\.regular\.sides: expected an "
                                          r"integer in \[3, 1024\], found 1000000000"):
        load_map(f)


# ----------------------------------------------------------------------------- configs
def _config_file(tmp_path: Path, body: str) -> Path:
    f = tmp_path / "c.yaml"
    f.write_text("extends: default\n" + body)
    return f


@pytest.mark.parametrize(
    ("body", "pattern"),
    [
        ("legs: true\n", r"legs: input should be a valid integer \(found True\)"),
        ("legs: '3'\n", r"legs: input should be a valid integer \(found '3'\)"),
        ("legs: 1000000000\n", r"legs: input should be less than or equal to 100000"),
        ("sensor: {n_beams: 1e9}\n", r"sensor\.n_beams: input should be a valid integer "
                                     r"\(found 1000000000\.0\)"),
        ("sensor: {n_beams: 1000000000}\n",
         r"sensor\.n_beams: input should be less than or equal to 100000"),
        ("robot: {radius: yes}\n", r"robot\.radius: input should be a valid number"),
        ("path: {planner: {refine: 1}}\n", r"path\.planner\.refine: input should be a valid "
                                           r"boolean"),
        ("path: {planner: {resolution_theta_deg: 7}}\n",
         r"path\.planner\.resolution_theta_deg: expected a step in degrees that divides 360, "
         r"found 7"),
        ("description: &d x\n", r"expected no YAML anchors"),
        ("seed: 1\nseed: 2\n", r"duplicate key 'seed'"),
    ],
)
def test_config_values_are_strict_and_bounded(tmp_path: Path, body: str, pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern) as exc:
        load_config(_config_file(tmp_path, body))
    _one_line(exc)


def test_resource_knobs_that_need_the_map_name_the_key(tmp_path: Path) -> None:
    from experiments.runner import prepare

    cases = [
        ("robot: {radius: 1e6}\n", r"robot\.radius: expected a radius that fits in map "
                                         r"'paper' \(less than 60 in"),
        ("robot: {radius: 10.0}\n", r"robot\.radius: expected the radius of map 'paper' "
                                    r"\(robot_radius: 9"),
        ("path: {planner: {resolution_xy: 0.001}}\n",
         r"path\.planner\.resolution_xy: expected a field grid of at most 50000000 cells"),
        ("localization: {rings: [1000, 1000], n_orientations: 100}\n",
         r"localization\.rings: expected \(1 \+ sum\(rings\)\) \* n_orientations <= 100000"),
        ("path: {start: [5.0, 5.0, 0.0]}\n", r"path\.start: pose \(5, 5\) is inside an obstacle"),
    ]
    for body, pattern in cases:
        cfg = load_config(_config_file(tmp_path, body))
        with pytest.raises(ConfigError, match=pattern):
            prepare(cfg)


def test_inherited_relative_map_resolves_against_the_file_that_wrote_it(tmp_path: Path) -> None:
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "lab.yaml").write_text(PAPER_MAP.read_text(encoding="utf-8"))
    (tmp_path / "base").mkdir()
    (tmp_path / "base" / "base.yaml").write_text("extends: default\nmap: ../maps/lab.yaml\n")
    (tmp_path / "runs").mkdir()
    child = tmp_path / "runs" / "child.yaml"
    child.write_text("extends: ../base/base.yaml\nname: child\n")
    assert Path(load_config(child).map) == (tmp_path / "maps" / "lab.yaml").resolve()


# ----------------------------------------------------------------------------- caches
def _arrays() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {"values": rng.uniform(1.0, 2.0, (4, 5, 3)), "free": np.ones((4, 5), bool)}


KEY = "ab" * 32


def _load_warns(cache: FieldCache, match: str) -> None:
    with pytest.warns(CacheWarning, match=match):
        assert cache.load(KEY, {"values": (4, 5, 3)}) is None


def test_cache_round_trip_checks_digest_and_shapes(tmp_path: Path) -> None:
    cache = FieldCache(tmp_path)
    arrays = _arrays()
    cache.save(KEY, arrays)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = cache.load(KEY, {"values": (4, 5, 3), "free": (4, 5)})
    assert got is not None and got.keys() == arrays.keys()
    assert all(np.array_equal(got[k], arrays[k]) for k in arrays)
    with pytest.warns(CacheWarning, match=r"array 'values': expected shape \(4, 5, 4\)"):
        assert cache.load(KEY, {"values": (4, 5, 4)}) is None


def test_truncated_cache_is_a_miss_then_replaced(tmp_path: Path) -> None:
    cache = FieldCache(tmp_path)
    p = cache.save(KEY, _arrays())
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    _load_warns(cache, "unreadable")
    cache.save(KEY, _arrays())  # the rebuild replaces it atomically
    assert cache.load(KEY) is not None
    assert [f.name for f in tmp_path.iterdir()] == [p.name]  # no temporary file left behind


def test_every_single_bit_flip_in_the_data_is_caught(tmp_path: Path) -> None:
    cache = FieldCache(tmp_path)
    p = cache.save(KEY, _arrays())
    good = p.read_bytes()
    values = _arrays()["values"].tobytes()
    start = good.index(values)  # np.savez stores members uncompressed
    rng = np.random.default_rng(1)
    for pos in rng.integers(start, start + len(values), 20):
        bad = bytearray(good)
        bad[pos] ^= 1 << int(rng.integers(0, 8))
        p.write_bytes(bytes(bad))
        with pytest.warns(CacheWarning):  # a zip CRC error or a digest mismatch
            assert cache.load(KEY) is None


def test_foreign_string_typed_or_zeroed_cache_is_a_miss(tmp_path: Path) -> None:
    cache = FieldCache(tmp_path)
    p = cache.path(KEY)
    np.savez(p, values=np.zeros((4, 5, 3)), free=np.ones((4, 5), bool))  # no digest
    _load_warns(cache, "no digest")
    np.savez(p, values=np.full((4, 5, 3), "1.0"), __sha256__=np.array("0" * 64))
    _load_warns(cache, "non-numeric dtype")
    good = cache.save(KEY, _arrays())
    with np.load(good) as data:
        tampered = {k: data[k] for k in data.files}
    tampered["values"] = np.zeros_like(tampered["values"])  # zeroed, old digest kept
    np.savez(p, **tampered)
    _load_warns(cache, "digest mismatch")


def test_cache_refuses_to_store_non_numeric_arrays(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match=r"arrays\['values'\]: expected a numeric"):
        FieldCache(tmp_path).save(KEY, {"values": np.array(["a", "b"])})


# ----------------------------------------------------------------------------- scans
def _scan(**changes: object) -> Scan:
    b = 4
    parts: dict[str, object] = {
        "angles": np.linspace(-1.0, 1.0, b),
        "ranges": np.array([1.0, 2.0, np.inf, 3.0]),
        "valid": np.array([True, True, False, True]),
        "true_segment": np.array([0, 1, -1, 2]),
    }
    parts.update(changes)
    return Scan(**parts)  # type: ignore[arg-type]


def test_valid_scan_is_read_only_copy() -> None:
    s = _scan()
    assert s.n_valid == 3 and not s.ranges.flags.writeable
    assert s.points().shape == (3, 2)


@pytest.mark.parametrize(
    ("changes", "error", "pattern"),
    [
        ({"ranges": np.array(["1", "2", "3", "4"])}, ValidationError,
         "ranges: expected an array of real numbers, found dtype <U1"),
        ({"ranges": np.array([1, 2, 3, 4]) + 0j}, ValidationError,
         "ranges: expected an array of real numbers, found dtype complex128"),
        ({"valid": np.array([True, False])}, ShapeError,
         r"valid: expected shape \(4,\) \(one entry per beam\), found \(2,\)"),
        ({"valid": np.array([1, 1, 0, 1])}, ValidationError, "valid: expected an array of "
                                                             "booleans"),
        ({"ranges": np.array([1.0, 2.0, np.inf])}, ShapeError,
         r"ranges: expected shape \(4,\), found \(3,\)"),
        ({"ranges": np.array([1.0, np.nan, np.inf, 3.0])}, ValidationError, "ranges"),
        ({"ranges": np.array([1.0, -2.0, np.inf, 3.0])}, ValidationError,
         r"ranges\[1\]: expected a finite range >= 0 for a valid beam, found -2.0"),
        ({"ranges": np.array([1.0, np.inf, np.inf, 3.0])}, ValidationError,
         r"ranges\[1\]: expected a finite range >= 0 for a valid beam, found inf"),
        ({"angles": np.array([0.0, np.inf, 1.0, 2.0])}, ValidationError, "angles"),
        ({"true_segment": np.array([0.0, 1.0, -1.0, 2.0])}, ValidationError,
         "true_segment: expected an array of integers"),
        ({"true_segment": np.array([0, 1, -2, 2])}, ValidationError,
         r"true_segment\[2\]: expected a segment index >= -1"),
    ],
)
def test_bad_scans_name_the_argument(changes: dict, error: type, pattern: str) -> None:
    with pytest.raises(error, match=pattern):
        _scan(**changes)
