"""The wire messages of `awda-schema` (`shared-schema/src/message.rs`), field for field
and in the same order (the order is the encoding). See DESIGN.md's message sequence."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Annotated

from awda.link.limits import (
    MAX_ID_LEN,
    MAX_NAME_LEN,
    MAX_PLAN_WAYPOINTS,
    MAX_TEXT_LEN,
    MAX_TOKEN_LEN,
)
from awda.link.wire import (
    BOOL,
    BYTES,
    F32,
    U8,
    U16,
    U32,
    U64,
    VEC3,
    Newtype,
    Opt,
    Seq,
    Str,
    Struct,
    Union,
)

Vec3 = Annotated[tuple[float, float, float], VEC3]


@dataclass(frozen=True)
class CameraMatrix:
    """Third-person camera `M`, 4x4 row-major: robot point -> [u·w, v·w, w, 1]."""

    rows: Annotated[tuple[tuple[float, ...], ...], Seq(Seq(F32, length=4), length=4)]


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels; OpenCV axes (x right, y down, z forward)."""

    width: Annotated[int, U16]
    height: Annotated[int, U16]
    fx: Annotated[float, F32]
    fy: Annotated[float, F32]
    cx: Annotated[float, F32]
    cy: Annotated[float, F32]


@dataclass(frozen=True)
class Pose:
    """Camera-to-robot pose: p = position + rotation @ q (rotation row-major)."""

    position: Vec3
    rotation: Annotated[tuple[tuple[float, ...], ...], Seq(VEC3, length=3)]


@dataclass(frozen=True)
class AttributeMask:
    """Bit i = attribute i of the manifest's list is on."""

    bits: Annotated[int, U8]


@dataclass(frozen=True)
class Waypoint:
    """A tool-centre-point target with the attributes on at arrival."""

    position: Vec3
    attributes: Annotated[AttributeMask, Newtype(AttributeMask)]


@dataclass(frozen=True)
class Plan:
    """Waypoints in order."""

    waypoints: Annotated[tuple[Waypoint, ...], Seq(Struct(Waypoint), cap=MAX_PLAN_WAYPOINTS)] = ()


@dataclass(frozen=True)
class RgbView:
    """RGB, 3 bytes per pixel, row 0 at the top."""

    width: Annotated[int, U16]
    height: Annotated[int, U16]
    data: Annotated[bytes, BYTES]


class DepthUnit(enum.Enum):
    """Depth pixel encoding: f32 metres or u16 millimetres, little-endian."""

    METRES = "Metres"
    MILLIMETRES = "Millimetres"


@dataclass(frozen=True)
class DepthView:
    """Depth image, z along the optical axis, row 0 at the top."""

    width: Annotated[int, U16]
    height: Annotated[int, U16]
    unit: DepthUnit
    data: Annotated[bytes, BYTES]


@dataclass(frozen=True)
class DepthObservation:
    """An eye-in-hand depth image with the camera pose at capture time."""

    depth: DepthView
    pose: Pose


@dataclass(frozen=True)
class Action:
    """Normalised tool-centre-point delta and gripper command."""

    delta: Vec3
    gripper: Annotated[float, F32]


class Primitive(enum.Enum):
    """The motor primitive that produced a command."""

    HOLD = "Hold"
    MOVE = "Move"
    GRASP = "Grasp"
    CARRY = "Carry"
    RELEASE = "Release"
    PRESS = "Press"


class HoldReason(enum.Enum):
    """Why the runtime holds still."""

    NO_PLAN = "NoPlan"
    BAD_INPUT = "BadInput"
    WATCHDOG = "Watchdog"
    PRIMITIVE_TIMEOUT = "PrimitiveTimeout"
    NO_OBJECT = "NoObject"
    ERROR = "Error"
    STEP_LIMIT = "StepLimit"


@dataclass(frozen=True)
class Running:
    """Status: executing the plan."""


@dataclass(frozen=True)
class PlanComplete:
    """Status: every waypoint visited."""


@dataclass(frozen=True)
class Holding:
    """Status: holding still for `reason`."""

    reason: HoldReason


Status = Running | PlanComplete | Holding
STATUS = Union([Running, PlanComplete, Holding], wrap=True)


class ErrorCode(enum.Enum):
    """Error classes."""

    PROTOCOL = "Protocol"
    VERSION = "Version"
    BAD_FRAME = "BadFrame"
    BAD_INPUT = "BadInput"
    MODEL = "Model"
    TIMEOUT = "Timeout"
    INTERNAL = "Internal"
    UNAUTHORIZED = "Unauthorized"


@dataclass(frozen=True)
class Hello:
    """Robot -> runtime: opens the session."""

    protocol: Annotated[int, U8]
    robot: Annotated[str, Str(MAX_NAME_LEN)]


@dataclass(frozen=True)
class HelloToken:
    """Robot -> runtime: opens the session with the shared token a runtime may require."""

    protocol: Annotated[int, U8]
    robot: Annotated[str, Str(MAX_NAME_LEN)]
    token: Annotated[str, Str(MAX_TOKEN_LEN)]


@dataclass(frozen=True)
class HelloAck:
    """Runtime -> robot: accepts and says what the model needs."""

    protocol: Annotated[int, U8]
    model_id: Annotated[str, Str(MAX_ID_LEN)]
    frames: Annotated[int, U16]
    height: Annotated[int, U16]
    width: Annotated[int, U16]
    max_demo_frames: Annotated[int, U16]


@dataclass(frozen=True)
class EpisodeStart:
    """Robot -> runtime: a new episode with its cameras."""

    episode: Annotated[int, U32]
    seed: Annotated[int, U64]
    camera: Annotated[CameraMatrix, Newtype(CameraMatrix)]
    eye_in_hand: Intrinsics
    demo_frames: Annotated[int, U16]


@dataclass(frozen=True)
class DemoFrame:
    """Robot -> runtime: one demonstration frame."""

    index: Annotated[int, U16]
    rgb: RgbView


@dataclass(frozen=True)
class Observation:
    """Robot -> runtime: the current scene image o1."""

    rgb: RgbView


@dataclass(frozen=True)
class SetPlan:
    """Robot -> runtime: a plan from elsewhere (oracle mode)."""

    waypoints: Annotated[tuple[Waypoint, ...], Seq(Struct(Waypoint), cap=MAX_PLAN_WAYPOINTS)] = ()


@dataclass(frozen=True)
class PlanReport:
    """Runtime -> robot: the plan it executes; bit i of `clamped` = waypoint i clamped."""

    plan: Plan
    clamped: Annotated[int, U16]


@dataclass(frozen=True)
class State:
    """Robot -> runtime: one control step's state (+ depth when asked for)."""

    step: Annotated[int, U32]
    tcp: Vec3
    gripper: Annotated[float, F32]
    depth: Annotated[DepthObservation | None, Opt(Struct(DepthObservation))] = None


@dataclass(frozen=True)
class Command:
    """Runtime -> robot: the action for this step."""

    action: Action
    primitive: Primitive
    waypoint: Annotated[int, U8]
    want_depth: Annotated[bool, BOOL]
    status: Annotated[Status, STATUS]


@dataclass(frozen=True)
class EpisodeEnd:
    """Robot -> runtime: the episode is over."""

    success: Annotated[bool, BOOL]


@dataclass(frozen=True)
class EpisodeSummary:
    """Runtime -> robot: what happened."""

    episode: Annotated[int, U32]
    steps: Annotated[int, U32]
    success: Annotated[bool, BOOL]
    waypoints_reached: Annotated[int, U8]
    aborts: Annotated[int, U16]
    holds: Annotated[int, U32]
    retries: Annotated[int, U16]


@dataclass(frozen=True)
class Error:
    """Either way: something went wrong."""

    code: ErrorCode
    text: Annotated[str, Str(MAX_TEXT_LEN)] = field(default="")


Message = (
    Hello
    | HelloAck
    | EpisodeStart
    | DemoFrame
    | Observation
    | SetPlan
    | PlanReport
    | State
    | Command
    | EpisodeEnd
    | EpisodeSummary
    | Error
    | HelloToken
)
# Wire tags are positions in this list: the Rust enum's variant order.
MESSAGE_TYPES: list[type] = [
    Hello,
    HelloAck,
    EpisodeStart,
    DemoFrame,
    Observation,
    SetPlan,
    PlanReport,
    State,
    Command,
    EpisodeEnd,
    EpisodeSummary,
    Error,
    HelloToken,
]
# serde_json names the Rust variant, which differs from the payload struct here.
MESSAGE = Union(MESSAGE_TYPES, names={PlanReport: "Plan"})
