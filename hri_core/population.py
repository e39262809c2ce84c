"""Populations of simulated humans: declared distributions over scenario keys, sampled
into N subjects with a seed.

A population file (TOML) names a base scenario and declares, for any scenario key (the
same dotted names as ``hri run --set``), a distribution to draw it from; behaviours
(intention profiles) are drawn by weight, and each behaviour may declare distributions of
its own. Sampling is deterministic: subject ``i`` of a population with seed ``s`` is the
same whatever N is and wherever it is drawn (its generator is seeded by ``(s, i)``), so a
study on any engine and any number of workers sees the same humans.

A subject is plain data (its key → value overrides) and can be written out as a scenario
file (:meth:`Subject.to_toml`) that reruns it alone.

``humans = "other.toml"`` takes the ``[params]`` of another population file (relative to
this one), so that a population of other motions draws the same humans from one
declaration; keys of this file's own ``[params]`` are added, or replace the other's.

Example::

    name = "wrist_population"
    base = "paper_time_varying"          # a shipped scenario name or a path
    n = 300
    seed = 1

    [params]
    "limb.G_H" = { dist = "loguniform", lo = 0.6, hi = 30.0 }          # [N·m/rad]
    "limb.C_H" = { dist = "loguniform", lo = 0.02, hi = 0.2, times = "limb.G_H" }

    [[behaviours]]
    name = "reach"
    weight = 2
    set = { "intention.kind" = "min_jerk" }
    params = { "intention.reaches.0.duration" = { dist = "uniform", lo = 0.3, hi = 3.0 } }
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import ConfigError

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Distribution(_Strict):
    """One declared distribution of a scenario value.

    - ``uniform``: lo..hi; ``loguniform``: lo..hi on a log scale (lo > 0);
    - ``normal``: mean, std, optionally truncated to lo..hi (by resampling);
    - ``choice``: one of ``values`` (with optional ``weights``);
    - ``constant``: ``value``.

    ``integer`` rounds the draw. ``times = "other.key"`` multiplies the draw by the value
    drawn for that key (e.g. damping = ratio × stiffness). ``per_axis``: ``"auto"``
    (default) broadcasts one draw to every axis when the base scenario holds a list at
    that key and writes a plain number otherwise; ``"same"`` always broadcasts, ``"each"``
    draws every axis on its own, ``"scalar"`` writes a plain number.
    """

    dist: Literal["uniform", "loguniform", "normal", "choice", "constant"]
    lo: FiniteFloat | None = None
    hi: FiniteFloat | None = None
    mean: FiniteFloat | None = None
    std: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    values: list[Any] | None = None
    weights: list[Annotated[float, Field(ge=0, allow_inf_nan=False)]] | None = None
    value: Any = None
    integer: bool = False
    times: str | None = None
    per_axis: Literal["auto", "same", "each", "scalar"] = "auto"

    @model_validator(mode="after")
    def _check(self) -> Distribution:
        d = self.dist
        if d in ("uniform", "loguniform"):
            if self.lo is None or self.hi is None:
                raise ValueError(f"a {d} distribution needs lo and hi")
            if self.lo > self.hi:
                raise ValueError(f"lo > hi ({self.lo} > {self.hi})")
            if d == "loguniform" and self.lo <= 0:
                raise ValueError(f"a loguniform distribution needs lo > 0, got {self.lo}")
        elif d == "normal":
            if self.mean is None or self.std is None:
                raise ValueError("a normal distribution needs mean and std")
            if self.lo is not None and self.hi is not None and self.lo > self.hi:
                raise ValueError(f"lo > hi ({self.lo} > {self.hi})")
        elif d == "choice":
            if not self.values:
                raise ValueError("a choice needs a non-empty list of values")
            if self.weights is not None and (
                len(self.weights) != len(self.values) or sum(self.weights) <= 0
            ):
                raise ValueError("weights need one value >= 0 per choice, not all 0")
        elif self.value is None:
            raise ValueError("a constant needs a value")
        return self

    def draw(self, rng: np.random.Generator) -> Any:
        d = self.dist
        v: Any
        if d == "uniform":
            assert self.lo is not None and self.hi is not None
            v = float(rng.uniform(self.lo, self.hi))
        elif d == "loguniform":
            assert self.lo is not None and self.hi is not None
            v = float(math.exp(rng.uniform(math.log(self.lo), math.log(self.hi))))
        elif d == "normal":
            assert self.mean is not None and self.std is not None
            lo = -math.inf if self.lo is None else self.lo
            hi = math.inf if self.hi is None else self.hi
            for _ in range(1000):
                v = float(rng.normal(self.mean, self.std))
                if lo <= v <= hi:
                    break
            else:
                v = min(max(self.mean, lo), hi)
        elif d == "choice":
            assert self.values is not None
            p = None
            if self.weights is not None:
                w = np.asarray(self.weights, float)
                p = w / w.sum()
            v = self.values[int(rng.choice(len(self.values), p=p))]
        else:
            v = self.value
        if self.integer and isinstance(v, float):
            v = round(v)
        return v


class Behaviour(_Strict):
    """One intention behaviour: fixed overrides ``set`` and distributions ``params``."""

    name: str
    weight: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 1.0
    set: dict[str, Any] = {}
    params: dict[str, Distribution] = {}


class PopulationFile(_Strict):
    name: str
    description: str = ""
    base: str  # a shipped scenario name or a path relative to the population file
    humans: str | None = None  # a population file whose [params] this one takes
    n: Annotated[int, Field(ge=1, le=1_000_000)] = 100
    seed: Annotated[int, Field(ge=0)] = 0
    params: dict[str, Distribution] = {}
    behaviours: list[Behaviour] = []
    notes: dict[str, str] = {}  # where the ranges come from

    @model_validator(mode="after")
    def _check(self) -> PopulationFile:
        names = [b.name for b in self.behaviours]
        if len(set(names)) != len(names):
            raise ValueError("behaviour names must be unique")
        keys = set(self.params)
        for b in self.behaviours:
            for k, dist in {**self.params, **b.params}.items():
                if dist.times is not None and dist.times not in keys | set(b.params):
                    raise ValueError(f"{k}: times = {dist.times!r} names no sampled key")
        return self


@dataclass(frozen=True)
class Subject:
    """One sampled human: ``values`` maps scenario keys to the drawn values."""

    population: str
    index: int
    behaviour: str | None
    values: dict[str, Any]
    base: Path

    @property
    def id(self) -> str:
        return f"{self.population}-{self.index:05d}"

    def overrides(self) -> list[str]:
        """``--set`` strings (TOML values) for ``hri run``."""
        return [f"{k}={toml_value(v)}" for k, v in self.values.items()]

    def scenario_data(self) -> dict[str, Any]:
        """The subject's whole scenario table: the base scenario with every drawn value
        set (no ``base`` left to resolve)."""
        from .scenario import load_scenario_data, set_dotted

        data = load_scenario_data(self.base)
        for k, v in self.values.items():
            set_dotted(data, k, v)
        data["name"] = self.id
        beh = f", behaviour {self.behaviour}" if self.behaviour else ""
        data["description"] = f"subject {self.index} of population {self.population}{beh}"
        return data

    def to_toml(self) -> str:
        """A scenario file that reruns this subject alone (``hri run FILE``)."""
        head = (
            f"# subject {self.index} of population {self.population!r}, drawn from "
            f"{self.base.name}; rerun with: hri run THIS_FILE\n"
        )
        return head + dump_toml(self.scenario_data())

    def scenario(self) -> Any:
        """The validated :class:`~hri_core.scenario.Scenario` of this subject."""
        from .scenario import Scenario

        return Scenario.from_dict(self.scenario_data(), self.base.parent)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _list_field(dotted: str) -> bool:
    """Whether the scenario schema holds a list at ``dotted`` (a per-axis value)."""
    import typing

    from pydantic import BaseModel

    from .scenario import ScenarioFile

    model: Any = ScenarioFile
    ann: Any = None
    for part in dotted.split("."):
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return False
        info = model.model_fields.get(part)
        if info is None:
            return False
        ann = info.annotation
        args = [a for a in typing.get_args(ann) if a is not type(None)] or [ann]
        model = next((a for a in args if isinstance(a, type) and issubclass(a, BaseModel)), ann)
    inner = typing.get_args(ann) or (ann,)
    return any(typing.get_origin(a) is list or a is list for a in (ann, *inner))


def _get_dotted(data: Any, dotted: str) -> Any:
    node = data
    for p in dotted.split("."):
        if isinstance(node, list) and p.isdigit() and int(p) < len(node):
            node = node[int(p)]
        elif isinstance(node, dict) and p in node:
            node = node[p]
        else:
            return None
    return node


def dump_toml(data: dict[str, Any]) -> str:
    """A scenario table as TOML: top-level values, then one ``[section]`` per table
    (deeper tables inline)."""
    top = [f"{_toml_key(k)} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    out = "\n".join(top) + "\n"
    for k, v in data.items():
        if isinstance(v, dict):
            out += f"\n[{_toml_key(k)}]\n"
            out += "".join(f"{_toml_key(kk)} = {toml_value(vv)}\n" for kk, vv in v.items())
    return out


def _toml_key(key: str) -> str:
    """A TOML key: bare when it can be, quoted otherwise."""
    return key if key.replace("-", "_").isidentifier() else toml_value(key)


def toml_value(v: Any) -> str:
    """A Python value in TOML syntax (numbers, strings, booleans, lists, tables)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ConfigError(f"cannot write a non-finite value {v!r}", key="population")
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise ConfigError(f"cannot write {type(v).__name__} as TOML", key="population")


def format_validation_error(exc: ValidationError) -> ConfigError:
    """A pydantic error as one line naming the key (population and study files)."""
    err = exc.errors()[0]
    key = ".".join(str(p) for p in err["loc"]) or "(top level)"
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif err["type"] == "missing":
        msg = "required key is missing"
    return ConfigError(msg, key=key)


class Population:
    """A validated population; ``sample()`` gives its subjects."""

    def __init__(self, spec: PopulationFile, base: Path, n_axes: int) -> None:
        from .scenario import load_scenario_data

        self.spec = spec
        self.base = base
        self.base_data = load_scenario_data(base)
        self.n_axes = n_axes
        self.name = spec.name

    @staticmethod
    def from_dict(data: dict[str, Any], base_dir: Path | None = None) -> Population:
        from .scenario import load_scenario, resolve_scenario_path

        data = _with_humans(data, base_dir or Path.cwd())
        try:
            spec = PopulationFile.model_validate(data)
        except ValidationError as exc:
            raise format_validation_error(exc) from None
        base = resolve_scenario_path(spec.base, base_dir)
        sc = load_scenario(base)
        n_axes = 1 if sc.spec.plant.kind == "wrist" else 3
        pop = Population(spec, base, n_axes)
        # validate every key against the scenario schema: sample subject 0 of each
        # behaviour with every distribution at a draw, and build its scenario
        checks: list[Behaviour | None] = [*spec.behaviours] or [None]
        for b in checks:
            pop._validate_with(b)
        return pop

    def _validate_with(self, behaviour: Behaviour | None) -> None:
        rng = np.random.default_rng(0)
        values = self._draw(rng, behaviour)
        from .scenario import load_scenario

        try:
            load_scenario(self.base, [f"{k}={toml_value(v)}" for k, v in values.items()])
        except ConfigError as exc:
            where = f"behaviours.{behaviour.name}" if behaviour else "params"
            raise ConfigError(f"{exc}", key=f"population {self.name} ({where})") from None

    def _draw(self, rng: np.random.Generator, behaviour: Behaviour | None) -> dict[str, Any]:
        """Draw every declared key (declaration order, so appending a key keeps the
        earlier draws of a seed), then apply ``times`` and the per-axis broadcast."""
        dists = dict(self.spec.params)
        values: dict[str, Any] = {}
        if behaviour is not None:
            values.update(behaviour.set)
            dists.update(behaviour.params)
        raw: dict[str, Any] = {
            key: [d.draw(rng) for _ in range(self.n_axes)] if d.per_axis == "each" else d.draw(rng)
            for key, d in dists.items()
        }
        for key, d in dists.items():
            v = raw[key]
            if d.times is not None:
                v = np.asarray(v, float) * np.asarray(raw[d.times], float)
                v = v.tolist() if v.ndim else float(v)
            per_axis = d.per_axis
            if per_axis == "auto":
                here = _get_dotted(self.base_data, key)
                listed = isinstance(here, list) if here is not None else _list_field(key)
                per_axis = "same" if listed else "scalar"
            if per_axis == "same" and _is_number(v):
                v = [v] * self.n_axes
            values[key] = v
        return values

    def subject(self, index: int) -> Subject:
        """Subject ``index`` (deterministic for the population's seed)."""
        ss = np.random.SeedSequence([self.spec.seed, index])
        rng = np.random.default_rng(ss)
        behaviour = None
        bs = self.spec.behaviours
        if bs:
            w = np.asarray([b.weight for b in bs], float)
            behaviour = bs[int(rng.choice(len(bs), p=w / w.sum()))]
        values = self._draw(rng, behaviour)
        return Subject(
            population=self.name,
            index=index,
            behaviour=behaviour.name if behaviour else None,
            values=values,
            base=self.base,
        )

    def sample(self, n: int | None = None) -> list[Subject]:
        """The first ``n`` subjects (default: the file's ``n``)."""
        return [self.subject(i) for i in range(self.spec.n if n is None else n)]


def load_population(path: str | Path) -> Population:
    """Read and validate a population file. Raises ConfigError (one line, naming the
    key)."""
    p = Path(path)
    return Population.from_dict(read_population_file(p), p.parent)


def _with_humans(data: dict[str, Any], base_dir: Path) -> dict[str, Any]:
    """``data`` with the ``[params]`` of its ``humans`` file under its own (PopulationFile)."""
    humans = data.get("humans")
    if humans is None:
        return data
    if not isinstance(humans, str):
        raise ConfigError(f"must be a population file's path, got {humans!r}", key="humans")
    other = read_population_file(base_dir / humans, key="humans")
    if "humans" in other:
        raise ConfigError(f"{humans} takes its humans from another file itself", key="humans")
    own = data.get("params", {})
    theirs = other.get("params", {})
    if not (isinstance(own, dict) and isinstance(theirs, dict)):
        raise ConfigError("[params] must be a table", key="humans")
    return {**data, "params": {**theirs, **own}}


def read_population_file(p: Path, key: str | None = None) -> dict[str, Any]:
    """The raw table of the population file ``p``; an unreadable file or bad TOML is a
    one-line ConfigError under ``key`` (default: the path)."""
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(
            f"cannot read population file {p.name}: {exc.strerror}", key=key or str(p)
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", key=key or str(p)) from None
