"""Study files (TOML): a base scenario, a grid and/or a population, and the lanes to run.

A study's runs are the cross product of its grid points and its population's subjects
(either may be absent; with neither, the study is one run of the base scenario). Run
``i`` is grid point ``i // n_subjects`` with subject ``i % n_subjects``; its id is
``r{i:06d}``. Everything a run needs is plain data computed from the file, so every
engine and every number of workers sees the same runs.

Example::

    name = "wrist_stability_map"
    scenario = "paper_time_varying"        # a shipped scenario's name, or a path
    lanes = ["fixed", "intent"]            # default: every lane of the scenario
    set = { duration = 4.0 }               # --set overrides for every run

    [grid]                                 # every combination of these values
    "limb.G_H" = { lo = 0.5, hi = 30.0, n = 10, scale = "log" }   # [N·m/rad]
    "limb.C_H" = [0.02, 0.05, 0.1, 0.2]                           # [N·m·s/rad]

    [population]                           # a population file (hri_core.population) ...
    file = "../populations/wrist.toml"     # relative to the study file
    n = 50                                 # optional: overrides the file's n and seed
    # ... or the same keys inline: params = {...}, [[population.behaviours]], n, seed

A grid value is a number, a list, a string or a boolean in TOML syntax, exactly what
``hri run --set KEY=VALUE`` takes; a number given for a key the base scenario holds as a
per-axis list (``limb.G_H``) is broadcast to every axis, as a population does. When a
study names both ``scenario`` and a population file, the study's scenario replaces the
population's ``base``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..errors import ConfigError
from ..population import (
    Behaviour,
    Distribution,
    Population,
    _get_dotted,
    _list_field,
    dump_toml,
    format_validation_error,
    read_population_file,
)
from ..resources import resolve_shipped
from ..scenario import (
    Scenario,
    load_scenario_data,
    parse_override,
    resolve_scenario_path,
    set_dotted,
)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PopulationSection(_Strict):
    """``file`` (a population file), or the keys of one inline (its base is the study's
    scenario); ``n`` and ``seed`` override the file's."""

    file: str | None = None
    n: Annotated[int, Field(ge=1, le=1_000_000)] | None = None
    seed: Annotated[int, Field(ge=0)] | None = None
    description: str = ""
    params: dict[str, Distribution] = {}
    behaviours: list[Behaviour] = []
    notes: dict[str, str] = {}


class StudyFile(_Strict):
    name: str
    description: str = ""
    scenario: str | None = None  # default: the population file's base
    lanes: list[str] | None = None  # default: every lane of the base scenario
    reference_lane: str | None = None  # ratios are over this lane (default "fixed")
    set: dict[str, Any] = {}  # overrides applied to every run (keys as --set)
    grid: dict[str, Any] | None = None
    population: PopulationSection | None = None
    worst: Annotated[int, Field(ge=0, le=1000)] = 10  # worst runs listed in the report
    notes: dict[str, str] = {}


def grid_values(key: str, axis: Any) -> list[Any]:
    """The values of one grid axis: a list, ``{values = [...]}`` or ``{lo, hi, n, scale}``
    (``scale = "linear"`` or ``"log"``; ``n`` points including both ends)."""
    where = f"grid.{key}"
    if isinstance(axis, list):
        values = axis
    elif isinstance(axis, dict) and set(axis) == {"values"}:
        values = axis["values"]
        if not isinstance(values, list):
            raise ConfigError("values must be a list", key=where)
    elif isinstance(axis, dict) and "values" not in axis:
        unknown = set(axis) - {"lo", "hi", "n", "scale"}
        if unknown:
            raise ConfigError(f"unknown key {sorted(unknown)[0]!r}", key=where)
        lo, hi, n = axis.get("lo"), axis.get("hi"), axis.get("n")
        scale = axis.get("scale", "linear")
        nums = (lo, hi)
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in nums):
            raise ConfigError("a range needs numbers lo and hi", key=where)
        assert isinstance(lo, int | float) and isinstance(hi, int | float)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ConfigError("lo and hi must be finite", key=where)
        if lo > hi:
            raise ConfigError(f"lo > hi ({lo} > {hi})", key=where)
        if not isinstance(n, int) or isinstance(n, bool) or n < 0:
            raise ConfigError("a range needs a whole number of points n >= 1", key=where)
        if scale not in ("linear", "log"):
            raise ConfigError(f"scale is 'linear' or 'log', got {scale!r}", key=where)
        if scale == "log" and lo <= 0:
            raise ConfigError(f"a log range needs lo > 0, got {lo}", key=where)
        pts = np.geomspace(lo, hi, n) if scale == "log" else np.linspace(lo, hi, n)
        values = [float(f"{v:.12g}") for v in pts]  # 0.1, not 0.10000000000000002
    else:
        raise ConfigError(
            "a list of values, {values = [...]} or {lo, hi, n, scale}", key=where
        ) from None
    if not values:
        raise ConfigError("empty grid (no values)", key=where)
    return values


def flatten_value(key: str, value: Any) -> dict[str, Any]:
    """Table columns of one parameter: a number as is; a list of one number as that
    number; a longer list of numbers as ``key.0``, ``key.1``, ...; anything else in TOML
    syntax (a string column)."""
    from ..population import toml_value

    if value is None or isinstance(value, bool | int | float | str):
        return {key: value}
    if isinstance(value, list) and all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    ):
        if len(value) == 1:
            return {key: value[0]}
        return {f"{key}.{i}": v for i, v in enumerate(value)}
    return {key: toml_value(value)}


@dataclass(frozen=True)
class RunSpec:
    """One run of a study: ``values`` (dotted scenario key → value) go on top of the
    base scenario; ``params`` are their table columns."""

    index: int
    grid_point: int | None
    subject: int | None
    behaviour: str | None
    values: dict[str, Any]
    params: dict[str, Any]

    @property
    def run_id(self) -> str:
        return run_id(self.index)


def run_id(index: int) -> str:
    return f"r{index:06d}"


class Study:
    """A validated study (see the module docstring): ``n_runs``, ``run(i)``, ``runs()``,
    ``scenario_data(run)``."""

    def __init__(
        self,
        spec: StudyFile,
        text: str,
        base: Path,
        base_data: dict[str, Any],
        lanes: tuple[str, ...],
        reference_lane: str | None,
        grid: dict[str, list[Any]],
        population: Population | None,
    ) -> None:
        self.spec = spec
        self.name = spec.name
        self.text = text
        self.base = base
        self.base_data = base_data
        self.lanes = lanes
        self.reference_lane = reference_lane
        self.grid = grid
        self.population = population
        self.n_points = math.prod(len(v) for v in grid.values()) if grid else 1
        self.n_subjects = population.spec.n if population is not None else 1
        self.n_runs = self.n_points * self.n_subjects
        plant = base_data.get("plant", {}).get("kind", "wrist")
        self.n_axes = 1 if plant == "wrist" else 3  # human axes

    # -- construction -------------------------------------------------------------------
    @staticmethod
    def from_text(text: str, base_dir: Path, source: str = "study") -> Study:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"not valid TOML: {exc}", key=source) from None
        try:
            spec = StudyFile.model_validate(data)
        except ValidationError as exc:
            raise format_validation_error(exc) from None
        if not spec.name or not all(c.isalnum() or c in "-_" for c in spec.name):
            raise ConfigError("letters, digits, '-' and '_' only", key="name")
        population, base = _population(spec, base_dir)
        if base is None:
            raise ConfigError("required key is missing (or give a population file)", key="scenario")
        base_data = load_scenario_data(base)
        for key, value in spec.set.items():
            where = f"set.{key}"
            _check_key(key, where)
            set_dotted(base_data, key, value)
        sc = _validate(base_data, base, "set")
        lanes_all = lane_names(sc)
        lanes = tuple(spec.lanes) if spec.lanes is not None else lanes_all
        if not lanes:
            raise ConfigError("name at least one lane", key="lanes")
        for i, ln in enumerate(lanes):
            if ln not in lanes_all:
                raise ConfigError(
                    f"no lane {ln!r} in scenario {sc.name} (it has: {', '.join(lanes_all)})",
                    key=f"lanes.{i}",
                )
        if len(set(lanes)) != len(lanes):
            raise ConfigError("a lane is named twice", key="lanes")
        ref = spec.reference_lane
        if ref is not None and ref not in lanes:
            raise ConfigError(f"{ref!r} is not one of the study's lanes", key="reference_lane")
        if ref is None and "fixed" in lanes and len(lanes) > 1:
            ref = "fixed"
        grid: dict[str, list[Any]] = {}
        if spec.grid is not None:
            if not spec.grid:
                raise ConfigError("empty grid (give at least one key)", key="grid")
            for key, axis in spec.grid.items():
                _check_key(key, f"grid.{key}")
                grid[key] = grid_values(key, axis)
        sampled = set(population.spec.params) if population else set()
        for b in population.spec.behaviours if population else []:
            sampled |= set(b.params) | set(b.set)
        both = sorted(sampled & set(grid))
        if both:
            raise ConfigError("is both a grid key and a population key", key=f"grid.{both[0]}")
        study = Study(spec, text, base, base_data, lanes, ref, grid, population)
        study._validate_grid(sc)
        return study

    def _validate_grid(self, sc: Scenario) -> None:
        """Every grid value once (the other keys at their first value), so a bad one is
        named before anything runs."""
        first = {k: v[0] for k, v in self.grid.items()}
        for key, values in self.grid.items():
            for v in values:
                data = copy.deepcopy(self.base_data)
                for k, val in {**first, key: v}.items():
                    set_dotted(data, k, self._broadcast(k, val))
                try:
                    Scenario.from_dict(data, self.base.parent)
                except ConfigError as exc:
                    raise ConfigError(f"value {v!r}: {exc}", key=f"grid.{key}") from None

    def _broadcast(self, key: str, value: Any) -> Any:
        """A number for a per-axis list key → that number on every axis (the rule of a
        population's ``per_axis = "auto"``)."""
        if not isinstance(value, int | float) or isinstance(value, bool):
            return value
        here = _get_dotted(self.base_data, key)
        listed = isinstance(here, list) if here is not None else _list_field(key)
        if not listed:
            return value
        n = len(here) if isinstance(here, list) else self.n_axes
        return [value] * n

    # -- runs ---------------------------------------------------------------------------
    def run(self, index: int) -> RunSpec:
        if not 0 <= index < self.n_runs:
            raise IndexError(index)
        point, subj = divmod(index, self.n_subjects)
        values: dict[str, Any] = {}
        params: dict[str, Any] = {}
        grid_point: int | None = None
        if self.grid:
            grid_point = point
            for (key, vals), i in zip(self.grid.items(), self.grid_indices(point), strict=True):
                values[key] = self._broadcast(key, vals[i])
                params.update(flatten_value(key, vals[i]))
        subject: int | None = None
        behaviour: str | None = None
        if self.population is not None:
            s = self.population.subject(subj)
            subject, behaviour = s.index, s.behaviour
            for key, v in s.values.items():
                values[key] = v
                params.update(flatten_value(key, v))
        return RunSpec(index, grid_point, subject, behaviour, values, params)

    def grid_indices(self, point: int) -> tuple[int, ...]:
        """The index into each grid key's values of grid point ``point`` (the last key
        varies fastest)."""
        idx = []
        for vals in reversed(list(self.grid.values())):
            point, i = divmod(point, len(vals))
            idx.append(i)
        return tuple(reversed(idx))

    def runs(self) -> Iterator[RunSpec]:
        for i in range(self.n_runs):
            yield self.run(i)

    def scenario_data(self, run: RunSpec) -> dict[str, Any]:
        """The run's whole scenario table (no ``base`` left to resolve)."""
        data = copy.deepcopy(self.base_data)
        for key, value in run.values.items():
            set_dotted(data, key, value)
        data["name"] = f"{self.name}-{run.run_id}"
        what = [f"grid point {run.grid_point}"] if run.grid_point is not None else []
        if run.subject is not None:
            what.append(f"subject {run.subject}")
        data["description"] = f"run {run.run_id} of study {self.name}" + (
            f" ({', '.join(what)})" if what else ""
        )
        return data

    def scenario_toml(self, run: RunSpec) -> str:
        """A scenario file that reruns this run alone (``hri run FILE``)."""
        head = f"# run {run.run_id} of study {self.name!r}; rerun with: hri run THIS_FILE\n"
        return head + dump_toml(self.scenario_data(run))

    def fingerprint(self) -> str:
        """Changes whenever the runs would: the study's spec and the base scenario."""
        doc = {
            "spec": self.spec.model_dump(mode="json"),
            "base": self.base_data,
            "population": self.population.spec.model_dump(mode="json") if self.population else None,
        }
        blob = json.dumps(doc, sort_keys=True, default=str).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    @property
    def base_dir(self) -> Path:
        return self.base.parent


def lane_names(sc: Scenario) -> tuple[str, ...]:
    """The lanes a scenario runs, by name (its ``[lanes]`` table)."""
    return tuple(sc.lane_names())


def _check_key(key: str, where: str) -> None:
    try:
        parse_override(f"{key}=0")
    except ConfigError:
        raise ConfigError("not a dotted scenario key", key=where) from None


def _validate(data: dict[str, Any], base: Path, where: str) -> Scenario:
    try:
        return Scenario.from_dict(copy.deepcopy(data), base.parent)
    except ConfigError as exc:
        raise ConfigError(str(exc), key=where) from None


def _population(spec: StudyFile, base_dir: Path) -> tuple[Population | None, Path | None]:
    """The study's population (or None) and its base scenario path."""
    sec = spec.population
    base = resolve_scenario_path(spec.scenario, base_dir) if spec.scenario is not None else None
    if sec is None:
        return None, base
    overrides = {k: v for k, v in (("n", sec.n), ("seed", sec.seed)) if v is not None}
    if sec.file is not None:
        if sec.params or sec.behaviours:
            raise ConfigError(
                "give a population file or its keys inline, not both", key="population"
            )
        path = (base_dir / sec.file).resolve()
        data = read_population_file(path, key="population.file")
        pop_dir = path.parent
        where = f"population ({path.name})"
    else:
        if base is None:
            raise ConfigError("an inline population needs the study's scenario", key="scenario")
        data = sec.model_dump(exclude={"file", "n", "seed"}, exclude_defaults=True)
        data["name"] = spec.name
        pop_dir = base_dir
        where = "population"
    data.update(overrides)
    if base is not None:
        data["base"] = str(base)
    try:
        pop = Population.from_dict(data, pop_dir)
    except ConfigError as exc:
        raise ConfigError(str(exc), key=where) from None
    return pop, pop.base


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (a path, or the bare name of a shipped study such as
    ``ci_wrist_grid``). Raises ConfigError (one line, naming the key)."""
    p = resolve_shipped("studies", path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read study file: {exc.strerror}", key=str(p)) from None
    return Study.from_text(text, p.resolve().parent, source=str(path))
