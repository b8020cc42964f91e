"""One odometry error schema: the config sections follow ``ERROR_FIELDS`` exactly.

The YAML sections are static pydantic models (mypy reads them); this test is what makes
``setfusion.world.odometry.ERROR_FIELDS`` their single source of truth: same names in the same
order, the schema's defaults, the schema's sign bounds, and one conversion to the toolkit's
objects (``error_values``) that the robot and the estimator/EKF both go through.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from annotated_types import Ge

from experiments.config import (
    DeclaredBounds,
    ExperimentConfig,
    RandomErrors,
    SystematicErrors,
    error_values,
    load_config,
)
from experiments.robot import OdometryErrorModel
from experiments.runner import declared_bounds
from setfusion.errors import ConfigError
from setfusion.world.odometry import ERROR_FIELDS, OdometryErrorBounds, OdometryErrors

SLOPE_FIELDS = ("slope_scale", "slope_veer", "slope_direction")


def _ge(model: type, name: str) -> float | None:
    meta = model.model_fields[name].metadata
    return next((m.ge for m in meta if isinstance(m, Ge)), None)


def test_bounds_and_random_sections_are_the_schema() -> None:
    schema_defaults = {f.name: f.default for f in dataclasses.fields(OdometryErrors)}
    for model in (DeclaredBounds, RandomErrors):
        assert tuple(model.model_fields) == ERROR_FIELDS, model.__name__  # names and order
        for name in ERROR_FIELDS:
            assert _ge(model, name) == 0.0, (model.__name__, name)  # |error| ≤ bound ≥ 0
            assert model.model_fields[name].annotation is float
    # the random half-widths default to the schema's (no error); the declared bounds default
    # to valid bounds of the schema
    assert RandomErrors().model_dump() == schema_defaults
    assert dataclasses.asdict(DeclaredBounds().to_bounds()) == DeclaredBounds().model_dump()


def test_systematic_section_is_the_schema_plus_the_slope() -> None:
    names = tuple(SystematicErrors.model_fields)
    errs = tuple(n for n in names if n not in SLOPE_FIELDS)
    assert names == errs + SLOPE_FIELDS
    assert set(errs) <= set(ERROR_FIELDS)
    assert errs == tuple(f for f in ERROR_FIELDS if f in errs)  # schema order
    for name in errs:  # signed biases, defaulting to the schema's zero
        assert _ge(SystematicErrors, name) is None
        assert SystematicErrors.model_fields[name].default == 0.0
    assert all(f.endswith("_noise") for f in ERROR_FIELDS if f not in errs)  # noise: random only


@pytest.mark.parametrize("name", ERROR_FIELDS)
def test_each_field_reaches_the_robot_and_the_estimator_under_its_own_name(name: str) -> None:
    k = ERROR_FIELDS.index(name)
    base = load_config("test1")
    cfg = load_config("test1", {"odometry": {"declared": {name: 0.5}, "true": {
        "random": {name: 0.125}, "systematic": (
            {name: -0.25} if name in SystematicErrors.model_fields else {})}}})
    other = np.arange(len(ERROR_FIELDS)) != k
    bounds, before = declared_bounds(cfg), declared_bounds(base)
    assert isinstance(bounds, OdometryErrorBounds) and getattr(bounds, name) == 0.5
    assert all(getattr(bounds, f) == getattr(before, f) for f in ERROR_FIELDS if f != name)
    model = OdometryErrorModel.from_config(cfg.odometry.true)
    model0 = OdometryErrorModel.from_config(base.odometry.true)
    assert model.noise[k] == 0.125 and np.array_equal(model.noise[other], model0.noise[other])
    expect_bias = -0.25 if name in SystematicErrors.model_fields else 0.0
    assert model.bias[k] == expect_bias
    assert np.array_equal(model.bias[other], model0.bias[other])
    assert error_values(cfg.odometry.declared)[k] == 0.5
    with pytest.raises(ConfigError, match=rf"odometry\.declared\.{name}"):
        load_config("test1", {"odometry": {"declared": {name: -1.0}}})


def test_experiment_config_uses_the_sections() -> None:
    odo = ExperimentConfig.model_fields["odometry"].annotation
    assert odo.model_fields["declared"].annotation is DeclaredBounds
