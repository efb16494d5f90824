"""The metadata sidecar ``<session>.json``: one schema, one reader.

Discovery (``io.folder``), preprocessing (``movements``) and the writers (the synthetic
cohort and the DRL rollout through ``write_recording``) all go through :func:`read_meta` or
:func:`check_meta`, so a key means the same thing everywhere: ``"amputee": "yes"`` is an
error naming the file and the key, not an able-bodied subject in one place and an amputee in
another. Every key is optional; an unknown key (a typo like ``"ampute"``) is an error that
lists the known ones. ``docs/importing.md`` has the table of keys, types and writers.

The readers return the file's own JSON object (validated, not converted), so a valid
sidecar reads exactly as it did before the schema existed.
"""

import json
import os
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, WrapValidator
from pydantic_core import PydanticCustomError

from synergy_elbow.io.plain import RecordingError, fail, target_range


def _expect(what: str) -> WrapValidator:
    """Any error inside the annotated value becomes one: ``expected <what>``."""

    def wrap(value: Any, handler: Any) -> Any:
        try:
            return handler(value)
        except ValidationError:
            raise PydanticCustomError("expected", what) from None

    return WrapValidator(wrap)


Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Point = Annotated[
    list[Finite], Field(min_length=3, max_length=3), _expect("[x, y, z], 3 finite numbers (m)")
]
TargetNumber = Annotated[str, Field(pattern=r"^[1-9][0-9]*$")]
Numbers = Annotated[Finite | list[Finite], _expect("a finite number or a list of them")]


class _Strict(BaseModel):
    # Absent keys are None (never validated, never read: the readers return the JSON
    # itself); an explicit null is a wrong type like any other.
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class Segments(_Strict):
    """The arm of the recording (``targets.segments_of``, study 3's sidecar arm)."""

    upper_arm_m: Positive = Field(description="shoulder to elbow, m")
    forearm_m: Positive = Field(description="elbow to wrist, m")
    hand_m: Positive = Field(description="wrist to fingertip, m")
    shoulder: Point = Field(None, description="shoulder in the thorax frame, m; absent = 0")


class Sidecar(_Strict):
    """Every key a sidecar may hold (all optional), with its type and range."""

    protocol: Literal["P1", "P2", "P3"] = Field(None, description="the recording's protocol")
    subject: str = Field(None, description="subject name (cohort sanity keys)")
    session: str = Field(None, description="session name (cohort sanity keys)")
    fs_hz: Positive = Field(None, description="rate of the time stamps, Hz (checked)")
    amputee: bool = Field(None, description="true: elbow columns dropped, no elbow truth")
    segments: Segments = Field(None, description="arm segment lengths, m")
    targets: dict[TargetNumber, Point] = Field(None, description="target -> fingertip, m")
    rest: Point = Field(None, description="rest / centre fingertip position, m")
    seed: int = Field(None, description="generator seed (provenance)")
    generator: str = Field(None, description="what wrote the recording (provenance)")
    generator_version: str = Field(None, description="its version (provenance)")
    policy: str = Field(None, description="DRL policy class (provenance)")
    stature_m: Positive = Field(None, description="stature, m (provenance)")
    body_mass_kg: Positive = Field(None, description="body mass, kg (provenance)")
    wrist: str = Field(None, description="how the wrist was treated (provenance)")
    targets_world: dict[TargetNumber, Point] = Field(None, description="upright frame, m")
    trunk_lean_deg: dict[TargetNumber, Finite] = Field(None, description="lean per target")
    hip: Point = Field(None, description="hip in the thorax frame, m (provenance)")
    sensor_noise_deg: Annotated[float, Field(ge=0, allow_inf_nan=False)] = Field(
        None, description="white sensor noise SD, deg (provenance)"
    )
    style: dict[str, Numbers] = Field(None, description="cohort style traits (provenance)")
    timing_s: dict[str, Finite] = Field(None, description="DRL task timing, s (provenance)")
    reward: dict[str, Finite] = Field(None, description="DRL reward weights (provenance)")
    notes: str = Field(None, description="free text")


KNOWN_KEYS: tuple[str, ...] = tuple(Sidecar.model_fields)

_EXPECTED = {
    "bool_type": "expected true or false",
    "float_type": "expected a number",
    "finite_number": "expected a finite number",
    "int_type": "expected a whole number",
    "string_type": "expected a string",
    "dict_type": "expected an object {...}",
    "model_type": "expected an object {...}",
    "list_type": "expected a list",
    "literal_error": "expected one of {expected}",
    "greater_than": "expected a number > {gt}",
    "greater_than_equal": "expected a number >= {ge}",
    "string_pattern_mismatch": 'expected a target number written as a string ("1", "2", ...)',
    "expected": "expected {what}",
}


def _shown(value: Any) -> str:
    text = json.dumps(value, allow_nan=True, default=str)
    return text if len(text) <= 60 else text[:57] + "..."


def _model_at(loc: tuple) -> type[BaseModel] | None:
    """The model whose keys sit at ``loc`` (``()``: the sidecar; ``("segments",)``...)."""
    model: type[BaseModel] = Sidecar
    for part in loc:
        field = model.model_fields.get(str(part))
        inner = field.annotation if field is not None else None
        if not (isinstance(inner, type) and issubclass(inner, BaseModel)):
            return None
        model = inner
    return model


def _message(path: os.PathLike | str, error: Mapping[str, Any]) -> RecordingError:
    """One line for the first validation error: the file, the key, what was expected."""
    loc = tuple(error["loc"])
    loc = loc[:-1] if loc and loc[-1] == "[key]" else loc  # a dict key, not its value
    key = ".".join(str(p) for p in loc)
    kind = error["type"]
    if not loc and kind in ("model_type", "dict_type"):
        return fail(
            path, f'expected a JSON object {{"key": value, ...}}, got {_shown(error["input"])}'
        )
    if kind == "extra_forbidden":
        known = _model_at(loc[:-1])
        listed = ", ".join(known.model_fields) if known is not None else "none"
        return fail(path, f"unknown key {key!r}; the known keys here are {listed}")
    if kind == "missing":
        parent = _model_at(loc[:-1])
        needs = [k for k, f in parent.model_fields.items() if f.is_required()] if parent else []
        return fail(
            path,
            f"key {key!r} is missing ({'.'.join(map(str, loc[:-1]))} needs {', '.join(needs)})",
        )
    template = _EXPECTED.get(kind)
    ctx = error.get("ctx") or {}
    context = {k: f"{v:g}" if isinstance(v, float) else str(v) for k, v in ctx.items()}
    if kind == "expected":
        context["what"] = error["msg"]
    expected = template.format(**context) if template else error["msg"]
    return fail(path, f"key {key!r}: {expected}, got {_shown(error['input'])}")


def check_meta(
    meta: Any, *, path: str | os.PathLike, targets: Collection[int] | None = None
) -> None:
    """Validate a sidecar's content; ``targets`` (a protocol's target numbers) also bounds
    the keys of ``targets``. Raises :class:`RecordingError` naming ``path`` and the key."""
    try:
        Sidecar.model_validate(meta, strict=True)
    except ValidationError as err:
        raise _message(path, err.errors()[0]) from None
    if targets is None or not isinstance(meta.get("targets"), Mapping):
        return
    for number in meta["targets"]:
        if int(number) not in targets:
            raise fail(
                path,
                f"key 'targets.{number}': not one of the protocol's targets "
                f"({target_range(targets)})",
            )


def _unique_keys(path: Path, pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object whose keys are unique (``json`` would silently keep the last)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise fail(path, f"key {key!r} appears twice")
        out[key] = value
    return out


def read_meta(path: str | os.PathLike, *, targets: Collection[int] | None = None) -> dict[str, Any]:
    """Read and validate a metadata sidecar (:func:`check_meta`); an empty dict when the
    file does not exist."""
    path = Path(path)
    if not path.exists():
        return {}
    try:
        meta = json.loads(path.read_text(), object_pairs_hook=lambda p: _unique_keys(path, p))
    except json.JSONDecodeError as err:
        raise fail(path, f"invalid JSON: {err.msg}", err.lineno) from err
    check_meta(meta, path=path, targets=targets)
    return meta


def check_sidecar_rate(
    meta: Mapping[str, Any], *, meta_path: str | os.PathLike, source: str, data_rate_hz: float
) -> None:
    """A sidecar's ``fs_hz`` must agree with the rate of the recording's own time stamps
    (within 0.5 %): otherwise one of them is wrong, and which is unknown."""
    stated = meta.get("fs_hz")
    if stated is None:
        return
    if not abs(stated - data_rate_hz) <= 0.005 * data_rate_hz:
        raise fail(
            meta_path,
            f"fs_hz is {stated:g} Hz, but the time stamps of {source} are at "
            f"{data_rate_hz:g} Hz; correct the sidecar or the recording",
        )
