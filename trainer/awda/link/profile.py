"""The robot profile (`awda_schema::profile`), read and written as TOML."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tomli_w
import tomllib

from awda.link.limits import MAX_NAME_LEN
from awda.link.manifest import write_atomic
from awda.link.messages import Intrinsics, Pose, Vec3
from awda.link.wire import BOOL, F32, U16, U32, Seq, Str, Struct


@dataclass(frozen=True)
class ActionScale:
    """Metres per action unit and the largest action component."""

    metres_per_unit: Annotated[float, F32]
    max_component: Annotated[float, F32]


@dataclass(frozen=True)
class GripperProfile:
    """Gripper commands and readings."""

    open: Annotated[float, F32]
    close: Annotated[float, F32]
    closed_on_nothing: Annotated[float, F32]
    settle_steps: Annotated[int, U16]
    release_on_the_move: Annotated[bool, BOOL] = False
    release_idle_steps: Annotated[int, U16] = 0


@dataclass(frozen=True)
class Workspace:
    """Tool-centre-point bounds in the robot frame."""

    low: Vec3
    high: Vec3


@dataclass(frozen=True)
class EyeInHand:
    """Eye-in-hand camera: expected intrinsics and mount relative to the TCP."""

    intrinsics: Intrinsics
    mount: Pose


@dataclass(frozen=True)
class MoveGains:
    """Free-space move gains."""

    gain: Annotated[float, F32]
    tolerance: Annotated[float, F32]
    max_steps: Annotated[int, U16]
    push_gain: Annotated[float, F32] = 0.0


@dataclass(frozen=True)
class GraspGains:
    """Grasp primitive gains and limits."""

    hover_height: Annotated[float, F32]
    approach_raise: Annotated[float, F32]
    centre_tolerance: Annotated[float, F32]
    centre_steps: Annotated[int, U16]
    descend_offset: Annotated[float, F32]
    lift_height: Annotated[float, F32]
    max_steps: Annotated[int, U16]
    retries: Annotated[int, U16] = 0  # `#[serde(default)]` in Rust
    slip_steps: Annotated[int, U16] = 3
    lift_speed: Annotated[float, F32] = 0.0
    stall_steps: Annotated[int, U16] = 0
    carry_speed: Annotated[float, F32] = 0.0


@dataclass(frozen=True)
class DepthLimits:
    """Grasp localisation limits."""

    max_range: Annotated[float, F32]
    table_height: Annotated[float, F32]
    min_object_height: Annotated[float, F32]
    min_component_pixels: Annotated[int, U16]
    # `#[serde(default)]` in Rust: profiles older than these fields still load
    support_fraction: Annotated[float, F32] = 0.0
    support_band: Annotated[float, F32] = F32.round(0.01)
    max_component_fraction: Annotated[float, F32] = 1.0
    grasp_window: Annotated[float, F32] = 0.0
    surface_share: Annotated[float, F32] = 0.0
    local_step: Annotated[float, F32] = 0.0
    local_share: Annotated[float, F32] = 0.0
    finger_reach: Annotated[tuple[float, float], Seq(F32, length=2)] = (0.0, 0.0)
    finger_clearance: Annotated[float, F32] = 0.0
    finger_shift: Annotated[float, F32] = 0.0


@dataclass(frozen=True)
class SafetyLimits:
    """Watchdog and episode limits."""

    watchdog_ms: Annotated[int, U32]
    max_episode_steps: Annotated[int, U32]


@dataclass(frozen=True)
class LinkLimits:
    """TCP link timeouts and keep-alive; every field optional (Rust's defaults)."""

    stale_ms: Annotated[int, U32] = 1000
    idle_timeout_ms: Annotated[int, U32] = 0
    keepalive_idle_s: Annotated[int, U32] = 5
    keepalive_interval_s: Annotated[int, U32] = 1
    keepalive_probes: Annotated[int, U32] = 3


@dataclass(frozen=True)
class RobotProfile:
    """A robot, as the runtime sees it."""

    name: Annotated[str, Str(MAX_NAME_LEN)]
    control_rate_hz: Annotated[float, F32]
    action: ActionScale
    gripper: GripperProfile
    workspace: Workspace
    eye_in_hand: EyeInHand
    move: MoveGains
    grasp: GraspGains
    depth: DepthLimits
    safety: SafetyLimits
    link: LinkLimits = LinkLimits()


_WIRE = Struct(RobotProfile)


def read_profile(path: str | Path) -> RobotProfile:
    """Reads a TOML profile; errors name the file."""
    try:
        return _WIRE.from_json(tomllib.loads(Path(path).read_text()))
    except (ValueError, KeyError, TypeError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"{path}: not a valid robot profile: {e}") from e


def profile_to_toml(profile: RobotProfile) -> str:
    """TOML text of a profile."""
    return tomli_w.dumps(_to_lists(_WIRE.to_json(profile)))


def write_profile(path: str | Path, profile: RobotProfile) -> None:
    """Writes a profile atomically."""
    write_atomic(Path(path), profile_to_toml(profile).encode())


def _to_lists(obj: object) -> object:
    if isinstance(obj, dict):
        return {k: _to_lists(v) for k, v in obj.items()}
    if isinstance(obj, tuple | list):
        return [_to_lists(v) for v in obj]
    return obj
