"""Every config model (each StrictModel in the package, found by importing every module) rejects
NaN and ±inf in every number field, and values beyond a field's bounds, with the field's name."""

from __future__ import annotations

import importlib
import math
import pkgutil
import types
import typing
from pathlib import Path
from typing import Any

import annotated_types as at
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, ValidationError

import ssmr_cli
from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import StrictModel, format_validation_error, load_config
from ssmr_cli.errors import ConfigError


def _all_models() -> list[type[StrictModel]]:
    for mod in pkgutil.walk_packages(ssmr_cli.__path__, "ssmr_cli."):
        importlib.import_module(mod.name)
    seen: list[type[StrictModel]] = []
    todo = list(StrictModel.__subclasses__())
    while todo:
        cls = todo.pop()
        if cls not in seen:
            seen.append(cls)
            todo += cls.__subclasses__()
    return sorted(seen, key=lambda c: f"{c.__module__}.{c.__qualname__}")


MODELS = _all_models()


def _shape(annotation: Any, value: float, number: type = float) -> Any:
    """``value`` put where ``annotation`` holds a ``number`` (float or int: a list item, a
    mapping value...); None if the annotation holds none."""
    if annotation is number:
        return number(value)
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        for arg in args:
            if (shaped := _shape(arg, value, number)) is not None:
                return shaped
        return None
    if origin in (list, tuple, set, frozenset) and args:
        inner = _shape(args[0], value, number)
        return None if inner is None else [inner]
    if origin is dict and len(args) == 2:
        inner = _shape(args[1], value, number)
        return None if inner is None else {"k": inner}
    if origin is typing.Annotated:
        return _shape(args[0], value, number)
    return None


FLOAT_FIELDS = [
    (model, name)
    for model in MODELS
    for name, info in model.model_fields.items()
    if _shape(info.annotation, 1.0) is not None
]


def _errors_at(model: type[BaseModel], data: dict[str, Any], field: str) -> list[dict[str, Any]]:
    with pytest.raises(ValidationError) as info:
        model.model_validate(data)
    return [e for e in info.value.errors() if e["loc"] and e["loc"][0] == field]


def test_the_models_are_all_found() -> None:
    names = {m.__name__ for m in MODELS}
    assert {"DriveConfig", "GainsConfig", "CompensationConfig", "SimConfig", "TrainConfig",
            "EvaluateConfig", "StatsConfig", "PlotConfig", "CampaignConfig"} <= names
    assert len(FLOAT_FIELDS) >= 40 and len(INT_FIELDS) >= 10


@pytest.mark.parametrize(("model", "field"), FLOAT_FIELDS,
                         ids=[f"{m.__name__}.{f}" for m, f in FLOAT_FIELDS])
@settings(max_examples=6, deadline=None)
@given(value=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_non_finite_values_are_rejected_naming_the_field(
    model: type[StrictModel], field: str, value: float
) -> None:
    data = {field: _shape(model.model_fields[field].annotation, value)}
    errors = _errors_at(model, data, field)
    assert errors, f"{model.__name__}.{field} accepted {value}"
    assert any(e["type"] == "finite_number" for e in errors), errors
    line = format_validation_error("c.yaml", ValidationError.from_exception_data(
        model.__name__, [{"type": e["type"], "loc": e["loc"], "input": e["input"],
                          "ctx": e.get("ctx", {})} for e in errors]))
    assert line.startswith(f"c.yaml: {field}") and "finite" in line


def _bounds(model: type[StrictModel], field: str) -> list[tuple[str, float]]:
    out = []
    for meta in model.model_fields[field].metadata:
        for kind in ("gt", "ge", "lt", "le"):
            bound = getattr(meta, kind, None)
            if isinstance(meta, at.Gt | at.Ge | at.Lt | at.Le) and bound is not None:
                out.append((kind, float(bound)))
    return out


INT_FIELDS = [
    (model, name)
    for model in MODELS
    for name, info in model.model_fields.items()
    if _shape(info.annotation, 1, int) is not None
]
BOUNDED = [(m, f, b) for m, f in FLOAT_FIELDS + INT_FIELDS for b in _bounds(m, f)]


@pytest.mark.parametrize(("model", "field", "bound"), BOUNDED,
                         ids=[f"{m.__name__}.{f}.{b[0]}" for m, f, b in BOUNDED])
@settings(max_examples=8, deadline=None)
@given(excess=st.floats(min_value=1e-6, max_value=1e12, allow_nan=False))
def test_values_beyond_a_bound_are_rejected_naming_the_field(
    model: type[StrictModel], field: str, bound: tuple[str, float], excess: float
) -> None:
    kind, limit = bound
    number: type = float if (model, field) in FLOAT_FIELDS else int
    if number is int:
        excess = max(1.0, round(excess))
    # just across the bound (exactly on it for the strict ones)
    if kind in ("gt", "ge"):
        value = limit if kind == "gt" else limit - max(excess, abs(limit) * 1e-9)
    else:
        value = limit if kind == "lt" else limit + max(excess, abs(limit) * 1e-9)
    data = {field: _shape(model.model_fields[field].annotation, value, number)}
    errors = _errors_at(model, data, field)
    assert errors, f"{model.__name__}.{field} accepted {value} ({kind} {limit})"


@pytest.mark.parametrize(
    ("key", "value"),
    [("controller.gains.lambda1", ".inf"), ("controller.compensation.x0_m", ".nan"),
     ("manoeuvre.duration_s", ".nan"), ("controller.limits.v_max_mps", "-.inf")],
)
def test_yaml_non_finite_values_name_the_field(tmp_path: Path, key: str, value: str) -> None:
    *parents, leaf = key.split(".")
    text = "manoeuvre: {kind: straight, duration_s: 5}\n"
    nested = f"{leaf}: {value}"
    for p in reversed(parents):
        nested = f"{p}: {{{nested}}}"
    if parents and parents[0] == "manoeuvre":
        text = f"manoeuvre: {{kind: straight, {leaf}: {value}}}\n"
    else:
        text += nested + "\n"
    path = tmp_path / "drive.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=rf"drive\.yaml: {key}: Input should be a finite number"):
        load_config(path, DriveConfig)
