"""Scenario files (TOML): one experiment each, validated before anything runs.

A scenario describes the plant, the human (limb model and intention x_Hd(t)), the target
impedance, the inner loop, the estimator, the sensor and the safety layer; both lanes
("fixed" and "intent") share all of it except the rest policy. Every key is checked: an
unknown key, a wrong type, NaN, a negative mass, dt <= 0 or p = 0 raises
:class:`~hri_core.errors.ConfigError` whose message names the key and what is allowed.

``load_scenario(path, overrides=["limb.G_H=[15.0]"])`` applies dotted overrides
(values in TOML syntax) before validation, so a user can change any parameter from the
command line and see what happens.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from .controllers import AdaptiveParams, ModelBasedParams, PostureParams
from .errors import ConfigError
from .impedance import ImpedanceParams
from .intention import (
    FigureEight,
    IntentionSource,
    MinJerkSequence,
    Reach,
    Recorded,
    Resist,
    Sinusoid,
    Tremor,
    hesitant_reaches,
)
from .lane import HoldParams, LaneConfig
from .limb import GainSchedule, LimbParams, SensorParams
from .rbfnn import RbfParams
from .resources import resolve_shipped, shipped_dir, shipped_names
from .rest_policy import REST_POLICIES, AssistParams, RestParams
from .safety import SafetyParams
from .schedules import Schedule

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


class WristSection(_Strict):
    mass: Positive = 0.4  # [kg]
    lever: Positive = 0.05  # [m]
    inertia_cm: Positive = 0.01  # [kg·m²] (incl. reflected motor inertia)
    damping: NonNeg = 0.05  # [N·m·s/rad]
    friction: NonNeg = 0.02  # [N·m]
    gravity: bool = False
    tau_limit: Positive = 5.0  # [N·m]


class PandaSection(_Strict):
    gravity_compensation: bool = True  # as Franka's torque interface does (plants/panda.py)
    joint_damping: NonNeg | None = None  # [N·m·s/rad] default: the URDF's


class PlantSection(_Strict):
    kind: Literal["wrist", "panda"] = "wrist"
    wrist: WristSection = WristSection()
    panda: PandaSection = PandaSection()
    q0: list[FiniteFloat] | None = None  # [rad] start posture (default: plant's home)


class ReachSection(_Strict):
    target: list[FiniteFloat]
    start: NonNeg  # [s]
    duration: Positive  # [s]


class TremorSection(_Strict):
    amplitude: list[NonNeg]  # [m or rad] per axis
    frequency_hz: Annotated[float, Field(gt=0, le=50, allow_inf_nan=False)] = 10.0
    phase: FiniteFloat = 0.0  # [rad]


class ResistSection(_Strict):
    start: NonNeg  # [s]
    duration: NonNeg  # [s]
    blend: Positive = 0.3  # [s]
    stiffness_factor: Positive = 2.0  # [-] the limb stiffens while it resists


class IntentionSection(_Strict):
    kind: Literal["min_jerk", "sinusoid", "figure8", "recorded", "hold", "hesitant"] = "min_jerk"
    initial: list[FiniteFloat] | None = None  # default: the handle's start position
    reaches: list[ReachSection] = []
    relative: bool = False  # targets/centers relative to the handle's start position
    center: list[FiniteFloat] | None = None
    amplitude: list[FiniteFloat] | None = None
    frequency_hz: Positive = 0.25
    size: Positive = 0.2  # [m] figure-eight width
    period: Positive = 6.0  # [s] figure-eight period
    axes: tuple[int, int] = (1, 2)
    ramp: NonNeg = 1.0  # [s]
    file: str | None = None  # recorded CSV (relative to the scenario file)
    # hesitant: one reach to `target` from `start` over `duration`, in stops + 1 legs
    target: list[FiniteFloat] | None = None
    start: NonNeg = 1.0  # [s]
    duration: Positive = 2.0  # [s]
    stops: Annotated[int, Field(ge=0, le=20)] = 2
    pause: NonNeg = 0.4  # [s]
    tremor: TremorSection | None = None  # added to any kind
    resist: ResistSection | None = None  # a window in which the human holds and resists


class ScheduleSection(_Strict):
    times: list[FiniteFloat] = [0.0]
    factors: list[Positive] = [1.0]


class LimbSection(_Strict):
    G_H: list[NonNeg]
    C_H: list[NonNeg]
    M_H: list[NonNeg] | None = None
    force_cap: Positive = 140.0
    stiffness_schedule: ScheduleSection = ScheduleSection()
    damping_schedule: ScheduleSection = ScheduleSection()
    delay: Annotated[float, Field(ge=0, le=0.25, allow_inf_nan=False)] = 0.0  # [s]
    delayed_fraction: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 1.0
    effort_stiffness: NonNeg = 0.0  # [1/m] or [1/rad]


class SensorSection(_Strict):
    preset: Literal["ideal", "ft_sensor", "franka_estimate"] = "ideal"
    noise_std: NonNeg | None = None  # [N] (None: the preset's)
    bias: list[FiniteFloat] | None = None
    cutoff_hz: NonNeg | None = None  # [Hz]
    drift_rate: FiniteFloat | None = None  # [N/s]
    seed: int = 0


_ASSIST = AssistParams()  # the defaults of [assist] are AssistParams' own


class AssistSection(_Strict):
    """``[assist]``: AssistParams' fields (units and meaning in its docstring), validated by
    type; the defaults are AssistParams' own, so they are defined once."""

    mass_ratio: Positive = _ASSIST.mass_ratio
    gain_ratio: NonNeg = _ASSIST.gain_ratio
    leash: Positive | None = _ASSIST.leash  # [m or rad]
    workspace_margin: NonNeg = _ASSIST.workspace_margin  # [m or rad]
    oscillation_threshold: NonNeg = _ASSIST.oscillation_threshold  # [-]
    oscillation_band_hz: Positive = _ASSIST.oscillation_band_hz  # [Hz]
    oscillation_window: Positive = _ASSIST.oscillation_window  # [s]
    gain_fall_time: Positive = _ASSIST.gain_fall_time  # [s]
    gain_recovery_time: Positive = _ASSIST.gain_recovery_time  # [s]
    velocity_floor: Positive = _ASSIST.velocity_floor  # [m/s or rad/s]
    edge_deceleration: Positive = _ASSIST.edge_deceleration  # [m/s² or rad/s²]
    force_cutoff_hz: NonNeg = _ASSIST.force_cutoff_hz  # [Hz]
    admittance_cutoff_hz: NonNeg = _ASSIST.admittance_cutoff_hz  # [Hz]
    noisy_admittance_cutoff_hz: NonNeg | None = _ASSIST.noisy_admittance_cutoff_hz  # [Hz]
    tare_s: Annotated[float, Field(ge=0, le=5, allow_inf_nan=False)] = _ASSIST.tare_s  # [s]
    brake_rate: NonNeg = _ASSIST.brake_rate  # [1/s]
    brake_gain: NonNeg = _ASSIST.brake_gain  # [-]
    brake_speed: Positive = _ASSIST.brake_speed  # [m/s or rad/s]
    brake_time: Positive = _ASSIST.brake_time  # [s] lag of the brake's damping
    joint_speed_fade: tuple[float, float] = _ASSIST.joint_speed_fade  # [-]
    joint_limit_band: NonNeg = _ASSIST.joint_limit_band  # [rad]
    joint_limit_time: Positive = _ASSIST.joint_limit_time  # [s]
    band_damping_ratio: NonNeg = _ASSIST.band_damping_ratio  # [-] of C_d
    band_damping_hz: Positive = _ASSIST.band_damping_hz  # [Hz]
    band_attack_time: Positive = _ASSIST.band_attack_time  # [s]
    band_release_time: Positive = _ASSIST.band_release_time  # [s]
    quiet_gain_ratio: Positive = _ASSIST.quiet_gain_ratio  # [-]
    quiet_noise_band: tuple[float, float] = _ASSIST.quiet_noise_band  # [N or N·m]
    force_band_hz: NonNeg = _ASSIST.force_band_hz  # [Hz]
    force_floor: Positive = _ASSIST.force_floor  # [N or N·m]
    force_noise_factor: NonNeg = _ASSIST.force_noise_factor  # [-]
    ring_speed: NonNeg = _ASSIST.ring_speed  # [m/s or rad/s]
    ring_band_hz: tuple[float, float] = _ASSIST.ring_band_hz  # [Hz]
    ring_reversals: Annotated[int, Field(ge=1)] = _ASSIST.ring_reversals  # [-]
    ring_highpass_hz: Positive = _ASSIST.ring_highpass_hz  # [Hz]


class LaneSection(_Strict):
    rest: str  # a name of rest_policy.REST_POLICIES
    description: str = ""
    # dotted overrides for this lane only (impedance, controller, estimator, assist,
    # rest_params, safety, hold); the human, the plant and the timing are shared by every lane
    set: dict[str, Any] = {}

    @field_validator("rest")
    @classmethod
    def _rest(cls, v: str) -> str:
        if v not in REST_POLICIES:
            raise ValueError(f"one of {', '.join(REST_POLICIES)}, got {v!r}")
        return v


DEFAULT_LANES = {"fixed": LaneSection(rest="fixed"), "intent": LaneSection(rest="intent")}
SHARED_SECTIONS = (
    "name",
    "description",
    "duration",
    "dt",
    "plant",
    "intention",
    "limb",
    "sensor",
    "lanes",
    "metrics",
    "notes",
)


class ImpedanceSection(_Strict):
    M_d: list[Positive]
    C_d: list[Positive]
    G_d: list[NonNeg]


class ScheduleSpec(_Strict):
    kind: Literal["constant", "exponential", "inverse_square"] = "constant"
    v0: NonNeg = 0.0
    T: Positive = 1.0


class PostureSection(_Strict):
    K_q: NonNeg = 10.0
    D_q: NonNeg = 2.0


class ControllerSection(_Strict):
    kind: Literal["adaptive", "model_based"] = "adaptive"
    K: list[Positive] = [1.0]
    b: list[Positive] = [0.1, 0.1, 0.1, 0.1]
    a: ScheduleSpec = ScheduleSpec(kind="constant", v0=1.0)
    sigma: ScheduleSpec = ScheduleSpec(kind="constant", v0=0.1)
    theta0: list[NonNeg] = [0.0, 0.0, 0.0, 0.0]
    phi1: Literal["proof", "printed"] = "proof"
    K_z: Positive = 100.0
    damping: Positive = 1e-3
    posture: PostureSection = PostureSection()
    robust_gain_max: Positive | None = None  # [N·s/m] (AdaptiveParams)
    anti_windup: bool = True  # after a clipped torque: θ̂ does not grow, gain bound below
    clipped_gain_max: NonNeg | None = None  # [N·s/m] (AdaptiveParams)
    # [Hz] the robot's own model's inertia fed forward for ẍ_r low-passed at this cutoff
    # (AdaptiveParams; None: (28) as printed, no model). The model-based loop feeds the
    # whole model forward by construction and does not read it.
    feedforward_cutoff_hz: Positive | None = None


class EstimatorSection(_Strict):
    p: Annotated[int, Field(ge=1, le=4096)] = 10
    centers: Literal["paper", "grid"] | list[list[FiniteFloat]] = "paper"
    grid: tuple[int, int, int] = (1, 1, 1)
    width: Positive = 1.0
    input_scale: tuple[Positive, Positive, Positive] = (1.0, 1.0, 1.0)
    input_offset: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (0.0, 0.0, 0.0)
    offset_from_start: bool = False  # input_offset's x entry += the axis' start position
    normalized_basis: bool = False
    alpha: NonNeg | None = None  # [position/(force·s)]
    alpha_per_sample: NonNeg | None = None  # the paper's convention; alpha = this / dt
    sign: Literal[1, -1] = 1
    dead_zone: NonNeg = 0.0
    derivative: Literal["complementary", "filter", "difference", "passive"] = "complementary"
    omega_c: NonNeg = 2.0
    init: Literal["zero", "match_start"] = "match_start"


class SafetySection(_Strict):
    saturate: bool = True
    tau_rate_limit: Positive | None = 1000.0
    joint_margin: Positive | None = 0.1
    joint_stiffness: Positive = 50.0
    velocity_fraction: Positive | None = 0.9
    velocity_damping: Positive = 5.0
    workspace_min: list[FiniteFloat] | None = None
    workspace_max: list[FiniteFloat] | None = None
    max_sensor_force: Positive = 1000.0
    max_speed: Positive | None = None  # [m/s] or [rad/s]
    speed_alarm: Positive | None = None  # [m/s] or [rad/s] (SafetyParams)


class HoldSection(_Strict):
    M_d: Positive = 1.0
    C_d: Positive = 60.0
    G_d: NonNeg = 900.0
    length_scale: Positive = 0.1  # [m]


class MetricsSection(_Strict):
    target_tolerance: Positive = 0.02  # [rad] or [m]
    # also run both lanes with the model-based inner loop and report its figures beside
    # the scenario's own (summary.json "model_based_reference")
    compare_model_based: bool = False


class ScenarioFile(_Strict):
    name: str
    description: str = ""
    duration: Annotated[float, Field(gt=0, le=3600, allow_inf_nan=False)]
    dt: Annotated[float, Field(gt=0, le=0.01, allow_inf_nan=False)] = 1e-3
    plant: PlantSection = PlantSection()
    intention: IntentionSection
    limb: LimbSection
    sensor: SensorSection = SensorSection()
    impedance: ImpedanceSection
    controller: ControllerSection = ControllerSection()
    estimator: EstimatorSection = EstimatorSection()
    safety: SafetySection = SafetySection()
    hold: HoldSection = HoldSection()
    assist: AssistSection = AssistSection()
    # the other rest policies' own tables, checked by their dataclasses
    # (rest_policy.RestParams): [rest_params.variable_admittance] ...
    rest_params: dict[str, dict[str, FiniteFloat]] = {}
    lanes: dict[str, LaneSection] = DEFAULT_LANES
    metrics: MetricsSection = MetricsSection()
    notes: dict[str, str] = {}  # provenance of values: "paper" / "ours: why"

    @field_validator("lanes")
    @classmethod
    def _lanes(cls, v: dict[str, LaneSection]) -> dict[str, LaneSection]:
        if not v:
            raise ValueError("at least one lane")
        for name, lane in v.items():
            if not name.isidentifier():
                raise ValueError(f"lane name {name!r}: letters, digits and '_' only")
            for key in lane.set:
                if key.split(".")[0] in SHARED_SECTIONS:
                    raise ValueError(
                        f"lane {name!r} cannot set {key!r}: every lane shares the human, "
                        "the plant and the timing"
                    )
        return v

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not v or not all(c.isalnum() or c in "-_" for c in v):
            raise ValueError("letters, digits, '-' and '_' only")
        return v


def _fields_at(loc: tuple[Any, ...]) -> list[str]:
    """The keys allowed in the table at ``loc`` (a path of keys into :class:`ScenarioFile`;
    list indices are skipped), for spelling suggestions; [] if not a table."""
    model: type[BaseModel] = ScenarioFile
    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return []
        ann = field.annotation
        # unwrap Optional / list[...] to the table's model, if any
        for arg in (ann, *getattr(ann, "__args__", ())):
            if isinstance(arg, type) and issubclass(arg, BaseModel):
                model = arg
                break
            inner = getattr(arg, "__args__", ())
            sub = next((a for a in inner if isinstance(a, type) and issubclass(a, BaseModel)), None)
            if sub is not None:
                model = sub
                break
        else:
            return []
    return list(model.model_fields)


def _did_you_mean(loc: tuple[Any, ...]) -> str | None:
    """The closest allowed key to the unknown last key of ``loc`` (``G_HH`` → ``G_H``)."""
    import difflib

    if not loc or not isinstance(loc[-1], str):
        return None
    close = difflib.get_close_matches(loc[-1], _fields_at(loc[:-1]), n=1, cutoff=0.6)
    return close[0] if close else None


def _format_validation(exc: ValidationError) -> ConfigError:
    errors = exc.errors()
    # A misspelt key shows up as an unknown key *and* the missing key it was meant to be;
    # report the spelling (with a suggestion), which is the cause.
    err = next(
        (e for e in errors if e["type"] == "extra_forbidden" and _did_you_mean(e["loc"])),
        errors[0],
    )
    key = ".".join(str(p) for p in err["loc"]) or "(top level)"
    msg = err["msg"]
    inp = err.get("input")
    if err["type"] == "extra_forbidden":
        hint = _did_you_mean(err["loc"])
        msg = f"unknown key; did you mean {hint}?" if hint else "unknown key"
        msg += " (see scenarios/README.md for the keys)"
    elif err["type"] == "missing":
        msg = "required key is missing"
    if err["type"] not in ("missing", "extra_forbidden") and not isinstance(inp, dict):
        msg += f" (got {inp!r})"
    if err["type"] == "list_type" and isinstance(inp, int | float) and not isinstance(inp, bool):
        msg += f"; a per-axis value is a list, one entry per human axis: write [{inp!r}]"
    return ConfigError(msg, key=key)


def set_dotted(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``a.b.c`` in nested tables; a numeric part indexes a list (``reaches.0.duration``
    changes the first reach)."""
    parts = dotted.split(".")
    node: Any = data
    for i, p in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            if not p.isdigit() or int(p) >= len(node):
                raise ConfigError(
                    f"{p!r} is not an index of this list of {len(node)} entries", key=dotted
                )
            if last:
                node[int(p)] = value
                return
            node = node[int(p)]
            continue
        if not isinstance(node, dict):
            raise ConfigError("cannot set a key below a value (not a table)", key=dotted)
        if last:
            node[p] = value
            return
        node = node.setdefault(p, {})


def parse_override(text: str) -> tuple[str, Any]:
    """``"limb.G_H=[15.0]"`` → ``("limb.G_H", [15.0])`` (the value in TOML syntax;
    a bare word is taken as a string)."""
    if "=" not in text:
        raise ConfigError(f"expected KEY=VALUE, got {text!r}", key="--set")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key or not all(part.isidentifier() or part.isdigit() for part in key.split(".")):
        raise ConfigError(f"not a dotted key: {key!r}", key="--set")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


class Scenario:
    """A validated scenario, with the core objects built from it."""

    def __init__(self, spec: ScenarioFile, base_dir: Path | None = None) -> None:
        self.spec = spec
        self.base_dir = base_dir or Path.cwd()
        self.name = spec.name
        self.duration = spec.duration
        self.dt = spec.dt

    # -- construction -------------------------------------------------------------------
    @staticmethod
    def from_dict(data: dict[str, Any], base_dir: Path | None = None) -> Scenario:
        try:
            spec = ScenarioFile.model_validate(data)
        except ValidationError as exc:
            raise _format_validation(exc) from None
        sc = Scenario(spec, base_dir)
        sc.build_plant_info()  # cross-field checks now, not at run time
        return sc

    def with_overrides(self, overrides: list[str]) -> Scenario:
        data = self.spec.model_dump(mode="python")
        for text in overrides:
            key, value = parse_override(text)
            set_dotted(data, key, value)
        return Scenario.from_dict(data, self.base_dir)

    # -- builders --------------------------------------------------------------------------
    def plant_spec(self) -> tuple[str, dict[str, Any]]:
        """The plant's kind and every argument it is built from (a study worker's plant
        cache keys on this: two scenarios with the same spec can share a plant)."""
        p = self.spec.plant
        hand = max(self.spec.limb.M_H) if self.spec.limb.M_H else 0.0
        if p.kind == "wrist":
            return "wrist", {"dt": self.dt, "hand_inertia": hand, **p.wrist.model_dump()}
        return "panda", {
            "dt": self.dt,
            "joint_damping": p.panda.joint_damping,
            "gravity_compensation": p.panda.gravity_compensation,
            "hand_mass": hand,
        }

    def make_plant(self) -> Any:
        kind, kwargs = self.plant_spec()
        if kind == "wrist":
            from .plants.wrist import WristParams, WristPlant

            return WristPlant(WristParams(**kwargs))
        from .plants.panda import PandaPlant

        return PandaPlant(**kwargs)

    def build_plant_info(self) -> None:
        """Validate everything that depends on the plant's dimensions."""
        nh = 1 if self.spec.plant.kind == "wrist" else 3
        nq = 1 if self.spec.plant.kind == "wrist" else 7
        nt = 1 if self.spec.plant.kind == "wrist" else 6
        s = self.spec
        for key, vals in (
            ("limb.G_H", s.limb.G_H),
            ("limb.C_H", s.limb.C_H),
            ("limb.M_H", s.limb.M_H),
            ("impedance.M_d", s.impedance.M_d),
            ("impedance.C_d", s.impedance.C_d),
            ("impedance.G_d", s.impedance.G_d),
            ("sensor.bias", s.sensor.bias),
            ("safety.workspace_min", s.safety.workspace_min),
            ("safety.workspace_max", s.safety.workspace_max),
        ):
            if vals is not None and len(vals) != nh:
                raise ConfigError(
                    f"needs {nh} value(s) for the {s.plant.kind} "
                    f"(one per human axis), got {len(vals)}",
                    key=key,
                )
        if len(s.controller.K) not in (1, nt):
            raise ConfigError(
                f"needs 1 or {nt} values, got {len(s.controller.K)}", key="controller.K"
            )
        if len(s.controller.b) != 4 or len(s.controller.theta0) != 4:
            raise ConfigError("b and theta0 need 4 values (j = 1..4)", key="controller")
        if s.plant.q0 is not None and len(s.plant.q0) != nq:
            raise ConfigError(f"needs {nq} joint angles [rad]", key="plant.q0")
        if s.estimator.alpha is not None and s.estimator.alpha_per_sample is not None:
            raise ConfigError("give alpha or alpha_per_sample, not both", key="estimator.alpha")
        it = s.intention
        for k, r in enumerate(it.reaches):
            if len(r.target) != nh:
                raise ConfigError(f"needs {nh} value(s)", key=f"intention.reaches.{k}.target")
        if it.kind == "min_jerk" and not it.reaches:
            raise ConfigError(
                "a min_jerk intention needs at least one reach", key="intention.reaches"
            )
        if it.kind == "recorded" and not it.file:
            raise ConfigError("a recorded intention needs a file", key="intention.file")
        self.build_lane_configs()  # raises ConfigError from the core's own checks

    def _estimator(self, spec: ScenarioFile | None = None) -> RbfParams:
        e = (spec or self.spec).estimator
        alpha = e.alpha
        if alpha is None:
            alpha = (
                RbfParams.alpha_from_per_sample(e.alpha_per_sample, self.dt)
                if e.alpha_per_sample is not None
                else 10.0
            )
        centers: Any = (
            e.centers if isinstance(e.centers, str) else tuple(tuple(c) for c in e.centers)
        )
        return RbfParams(
            p=e.p,
            centers=centers,
            grid=e.grid,
            width=e.width,
            input_scale=e.input_scale,
            input_offset=e.input_offset,
            offset_from_start=e.offset_from_start,
            normalized_basis=e.normalized_basis,
            alpha=alpha,
            sign=e.sign,
            dead_zone=e.dead_zone,
            derivative=e.derivative,
            omega_c=e.omega_c,
            init=e.init,
        )

    def lane_specs(self) -> dict[str, tuple[str, ScenarioFile]]:
        """Every lane: its rest policy and the scenario as that lane sees it (the
        scenario with the lane's own ``set`` overrides)."""
        out: dict[str, tuple[str, ScenarioFile]] = {}
        for name, lane in self.spec.lanes.items():
            spec = self.spec
            if lane.set:
                data = spec.model_dump(mode="python")
                for key, value in lane.set.items():
                    set_dotted(data, key, value)
                try:
                    spec = ScenarioFile.model_validate(data)
                except ValidationError as exc:
                    err = _format_validation(exc)
                    raise ConfigError(
                        f"lane {name!r} (with its own set): {err}", key=f"lanes.{name}.set"
                    ) from None
            out[name] = (lane.rest, spec)
        return out

    def lane_names(self) -> list[str]:
        return list(self.spec.lanes)

    def _limb(self) -> LimbParams:
        lb = self.spec.limb
        stiff = GainSchedule(
            tuple(lb.stiffness_schedule.times), tuple(lb.stiffness_schedule.factors)
        )
        res = self.spec.intention.resist
        if res is not None:  # the limb stiffens while the human resists
            s0, s1 = res.start, res.start + res.duration
            times = [max(0.0, s0 - 0.05), s0 + 1e-6, s1 + 1e-6, s1 + res.blend]
            factors = [1.0, res.stiffness_factor, res.stiffness_factor, 1.0]
            window = GainSchedule(tuple(times), tuple(factors))
            union = sorted(set(stiff.times) | set(times))
            stiff = GainSchedule(tuple(union), tuple(float(stiff(t) * window(t)) for t in union))
        return LimbParams(
            G_H=tuple(lb.G_H),
            C_H=tuple(lb.C_H),
            M_H=tuple(lb.M_H) if lb.M_H else None,
            force_cap=lb.force_cap,
            stiffness_schedule=stiff,
            damping_schedule=GainSchedule(
                tuple(lb.damping_schedule.times), tuple(lb.damping_schedule.factors)
            ),
            delay=lb.delay,
            delayed_fraction=lb.delayed_fraction,
            effort_stiffness=lb.effort_stiffness,
        )

    def _sensor(self) -> SensorParams:
        sn = self.spec.sensor
        given = {
            k: v
            for k, v in (
                ("noise_std", sn.noise_std),
                ("cutoff_hz", sn.cutoff_hz),
                ("drift_rate", sn.drift_rate),
            )
            if v is not None
        }
        bias = tuple(sn.bias) if sn.bias else None
        if sn.preset == "ideal":
            return SensorParams(bias=bias, seed=sn.seed, **given)
        return SensorParams.preset(sn.preset, bias=bias, seed=sn.seed, **given)

    def build_lane_configs(self) -> dict[str, LaneConfig]:
        """One :class:`LaneConfig` per lane (``[lanes]``; default ``fixed`` + ``intent``),
        all with the same human, sensor and plant."""
        limb = self._limb()
        sensor = self._sensor()
        return {
            name: self._lane_config(rest, spec, limb, sensor)
            for name, (rest, spec) in self.lane_specs().items()
        }

    def _lane_config(
        self, rest: str, s: ScenarioFile, limb: LimbParams, sensor: SensorParams
    ) -> LaneConfig:
        imp = ImpedanceParams(
            tuple(s.impedance.M_d), tuple(s.impedance.C_d), tuple(s.impedance.G_d)
        )
        c = s.controller
        posture = PostureParams(c.posture.K_q, c.posture.D_q)
        ctrl: AdaptiveParams | ModelBasedParams
        if c.kind == "adaptive":
            ctrl = AdaptiveParams(
                K=tuple(c.K),
                b=(c.b[0], c.b[1], c.b[2], c.b[3]),
                a=Schedule(c.a.kind, c.a.v0, c.a.T),
                sigma=Schedule(c.sigma.kind, c.sigma.v0, c.sigma.T),
                theta0=(c.theta0[0], c.theta0[1], c.theta0[2], c.theta0[3]),
                phi1=c.phi1,
                damping=c.damping,
                posture=posture,
                robust_gain_max=c.robust_gain_max,
                anti_windup=c.anti_windup,
                clipped_gain_max=c.clipped_gain_max,
                feedforward_cutoff_hz=c.feedforward_cutoff_hz,
            )
        else:
            ctrl = ModelBasedParams(K_z=c.K_z, damping=c.damping, posture=posture)
        sf = s.safety
        safety = SafetyParams(
            saturate=sf.saturate,
            tau_rate_limit=sf.tau_rate_limit,
            joint_margin=sf.joint_margin,
            joint_stiffness=sf.joint_stiffness,
            velocity_fraction=sf.velocity_fraction,
            velocity_damping=sf.velocity_damping,
            workspace_min=tuple(sf.workspace_min) if sf.workspace_min else None,
            workspace_max=tuple(sf.workspace_max) if sf.workspace_max else None,
            max_sensor_force=sf.max_sensor_force,
            max_speed=sf.max_speed,
            speed_alarm=sf.speed_alarm,
        )
        hold = HoldParams(s.hold.M_d, s.hold.C_d, s.hold.G_d, s.hold.length_scale)
        a = s.assist
        return LaneConfig(
            rest=rest,  # type: ignore[arg-type]
            limb=limb,
            impedance=imp,
            controller=ctrl,
            estimator=self._estimator(s),
            sensor=sensor,
            safety=safety,
            hold=hold,
            assist=AssistParams(**a.model_dump()),
            rest_params=RestParams.from_tables(s.rest_params),
        )

    def intention(self, x0: tuple[float, ...]) -> IntentionSource:
        """x_Hd(t), with ``x0`` the handle's start position (for relative targets)."""
        it = self.spec.intention
        nh = len(x0)

        def rel(v: list[float] | None, default: tuple[float, ...]) -> tuple[float, ...]:
            if v is None:
                return default
            if len(v) != nh:
                raise ConfigError(f"needs {nh} value(s)", key="intention")
            return tuple(a + (b if it.relative else 0.0) for a, b in zip(v, x0, strict=True))

        src = self._base_intention(x0, rel)
        if it.resist is not None:
            src = Resist(src, it.resist.start, it.resist.duration, it.resist.blend)
        if it.tremor is not None:
            if len(it.tremor.amplitude) != nh:
                raise ConfigError(f"needs {nh} value(s)", key="intention.tremor.amplitude")
            src = Tremor(src, tuple(it.tremor.amplitude), it.tremor.frequency_hz, it.tremor.phase)
        return src

    def _base_intention(self, x0: tuple[float, ...], rel: Any) -> IntentionSource:
        it = self.spec.intention
        nh = len(x0)
        if it.kind == "hesitant":
            if it.target is None:
                raise ConfigError("a hesitant intention needs a target", key="intention.target")
            return hesitant_reaches(
                rel(it.initial, x0) if it.initial else x0,
                rel(it.target, x0),
                it.start,
                it.duration,
                it.stops,
                it.pause,
            )
        if it.kind == "min_jerk":
            reaches = tuple(Reach(rel(r.target, x0), r.start, r.duration) for r in it.reaches)
            return MinJerkSequence(
                initial=rel(it.initial, x0) if it.initial else x0, reaches=reaches
            )
        if it.kind == "hold":
            return MinJerkSequence(initial=rel(it.initial, x0) if it.initial else x0, reaches=())
        if it.kind == "sinusoid":
            if it.amplitude is None:
                raise ConfigError("a sinusoid needs an amplitude", key="intention.amplitude")
            return Sinusoid(
                center=rel(it.center, x0),
                amplitude=tuple(it.amplitude),
                frequency_hz=it.frequency_hz,
                ramp=it.ramp,
            )
        if it.kind == "figure8":
            return FigureEight(
                center=rel(it.center, x0),
                size=it.size,
                period=it.period,
                axes=it.axes,
                ramp=it.ramp,
            )
        assert it.file is not None
        path = Path(it.file)
        if not path.is_absolute():
            path = self.base_dir / path
        rec = Recorded.from_csv(path)
        if rec.n != nh:
            raise ConfigError(
                f"{path} has {rec.n} position column(s), the plant needs {nh}", key="intention.file"
            )
        return rec

    def targets(self, x0: tuple[float, ...]) -> list[tuple[float, tuple[float, ...]]]:
        """(start time [s], target) of every reach, for the time-to-target metric."""
        src = self.intention(x0)
        while isinstance(src, Tremor):  # the tremor rides on the reaches
            src = src.base
        if isinstance(src, MinJerkSequence):
            return [(r.start, r.target) for r in src.reaches]
        return []


def _merge(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """Tables merge key by key; any other value of ``top`` replaces ``base``'s."""
    out = dict(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _resolve_base(data: dict[str, Any], path: Path, depth: int) -> dict[str, Any]:
    """``base = "other.toml"`` (relative to the file): start from that scenario and
    override it with this file's keys. Chains up to 8 deep."""
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ConfigError("must be a file name (string)", key="base")
    if depth >= 8:
        raise ConfigError("more than 8 nested bases (a cycle?)", key="base")
    bp = resolve_scenario_path(base, path.parent)
    try:
        base_data = tomllib.loads(bp.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(
            f"cannot read base scenario {bp.name}: {exc.strerror}", key="base"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"base scenario {bp.name} is not valid TOML: {exc}", key="base") from None
    return _merge(_resolve_base(base_data, bp, depth + 1), data)


def load_scenario_data(path: str | Path) -> dict[str, Any]:
    """The raw (unvalidated) table of a scenario file, its ``base`` resolved."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read scenario file: {exc.strerror}", key=str(p)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", key=str(p)) from None
    return _resolve_base(data, p, depth=0)


def load_scenario(path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Read, override and validate a scenario file (a path, or the bare name of a shipped
    scenario). Raises ConfigError (one line)."""
    p = resolve_scenario_path(path)
    data = load_scenario_data(p)
    for text_ov in overrides or []:
        key, value = parse_override(text_ov)
        set_dotted(data, key, value)
    try:
        return Scenario.from_dict(data, p.parent)
    except ConfigError as exc:
        raise ConfigError(str(exc), key=p.name) from None


SCENARIO_DIR = shipped_dir("scenarios")  # scenarios/ of the checkout, or of the wheel


def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped in :data:`SCENARIO_DIR`."""
    return shipped_names("scenarios")


def resolve_scenario_path(name_or_path: str | Path, base_dir: Path | None = None) -> Path:
    """A scenario file from a path (absolute, or relative to ``base_dir`` or the current
    folder) or from the bare name of a shipped scenario (``paper_time_varying``). An
    unknown name lists the shipped ones."""
    return resolve_shipped("scenarios", name_or_path, base_dir)


DEFAULT_REPLAY_BASE = {1: "paper_time_varying.toml", 3: "panda_reach.toml"}


def replay_scenario(
    recording: Path, base: str | Path | None = None, overrides: list[str] | None = None
) -> Scenario:
    """A scenario that replays a recorded handle path (``t`` and one ``x_Hd*`` column per
    axis). ``base`` gives plant, human and controllers (default: the paper wrist scenario
    for one axis, ``panda_reach`` for three); the duration is the recording's."""
    rec = Recorded.from_csv(recording)
    base_path = Path(base) if base else SCENARIO_DIR / DEFAULT_REPLAY_BASE.get(rec.n, "")
    if not base_path.is_file():
        raise ConfigError(
            f"no base scenario for a {rec.n}-axis recording; give one", key="--scenario"
        )
    data = tomllib.loads(base_path.read_text(encoding="utf-8"))
    data["name"] = f"replay_{recording.stem}".replace(".", "_")
    data["description"] = f"replay of {recording.name} on {base_path.name}"
    data["duration"] = max(rec.duration, 1e-3)
    data["intention"] = {"kind": "recorded", "file": str(recording.resolve())}
    for text in overrides or []:
        key, value = parse_override(text)
        set_dotted(data, key, value)
    return Scenario.from_dict(data, base_path.parent)
