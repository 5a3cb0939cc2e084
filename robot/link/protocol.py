"""The robot protocol ``rna.v1``: one schema per message, and errors that name the field.

Robot → server messages are JSON objects ``{"op", "id", "seq", "ts", ...}``; an
observation whose ``frame`` is ``"face"`` or ``"frame"`` is followed by one binary
message holding that JPEG. Server → robot messages carry the same envelope. The full
specification, with units and error codes, is robot/link/PROTOCOL.md; this module is its code.
"""

import json
import time
import uuid
from typing import Annotated, Any, Literal

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from robot.perception.fusion import EmotionEstimate
from robot.vocabulary import MODALITIES, USER_ACTIONS

PROTOCOL = "rna.v1"

Finite = Annotated[float, Field(allow_inf_nan=False)]
Ident = Annotated[str, Field(pattern=r"^[A-Za-z0-9_.:-]{1,64}$")]
Unit = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
Signed = Annotated[float, Field(ge=-1, le=1, allow_inf_nan=False)]


class ProtocolError(Exception):
    """A message the server cannot take; sent back to the robot as an ``error``."""

    def __init__(self, code: str, message: str, field: str | None = None, ref: str | None = None):
        super().__init__(message)
        self.code = code
        self.message = message
        self.field = field
        self.ref = ref


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Envelope(_Strict):
    id: Ident
    seq: Annotated[int, Field(ge=0, le=2**53)]
    ts: Annotated[float, Field(gt=1e9, lt=1e11, allow_inf_nan=False)]


class Capabilities(_Strict):
    client: Annotated[str, Field(max_length=64)] = "unknown"
    camera_fov_deg: Annotated[float, Field(ge=20, le=170, allow_inf_nan=False)] = 60.0
    frame_width: Annotated[int, Field(ge=16, le=8192)] = 640
    frame_height: Annotated[int, Field(ge=16, le=8192)] = 480
    drive: bool = False
    models: list[Literal[MODALITIES]] = []


class Hello(Envelope):
    op: Literal["hello"]
    robot: Annotated[str, Field(min_length=1, max_length=64)]
    token: Annotated[str, Field(min_length=1, max_length=200)]
    session: Annotated[str, Field(max_length=64)] | None = None
    capabilities: Capabilities = Capabilities()


class VisitMessage(Envelope):
    op: Literal["visit"]
    action: Literal["start", "end"]
    patient: Annotated[str, Field(min_length=1, max_length=32)] | None = None


class Pcm(_Strict):
    rate: Annotated[int, Field(ge=8000, le=48000)]
    samples: Annotated[str, Field(max_length=200_000)]


class ObservationMessage(Envelope):
    op: Literal["observation"]
    frame: Literal["none", "face", "frame"] = "none"
    sound_db: Annotated[float, Field(ge=0, le=140, allow_inf_nan=False)] | None = None
    pcm: Pcm | None = None
    head_pitch: Annotated[float, Field(ge=-90, le=90, allow_inf_nan=False)] | None = None
    distance_cm: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] | None = None
    action: Literal[USER_ACTIONS] | None = None
    emotions: dict[Literal[MODALITIES], EmotionEstimate] = {}
    environment: Annotated[
        dict[
            Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]{0,31}$")],
            Finite | Annotated[str, Field(max_length=64)],
        ],
        Field(max_length=20),
    ] = {}


class Telemetry(Envelope):
    op: Literal["telemetry"]
    battery: Unit | None = None
    kickstand: Literal["deployed", "retracted"] | None = None
    pole_height: Unit | None = None
    rtt_ms: Annotated[float, Field(ge=0, le=60000, allow_inf_nan=False)] | None = None


class Ack(Envelope):
    op: Literal["ack"]
    command: Annotated[str, Field(min_length=1, max_length=64)]


class Heartbeat(Envelope):
    op: Literal["heartbeat"]


ROBOT_MESSAGES = {
    "hello": Hello,
    "visit": VisitMessage,
    "observation": ObservationMessage,
    "telemetry": Telemetry,
    "ack": Ack,
    "heartbeat": Heartbeat,
}


def parse_robot_message(text: str) -> Envelope:
    """The message, validated; a ``ProtocolError`` naming the field otherwise."""
    try:
        data = json.loads(text)
    except (ValueError, RecursionError):
        raise ProtocolError("bad_json", "the message is not valid JSON") from None
    if not isinstance(data, dict):
        raise ProtocolError("bad_message", "a message must be a JSON object")
    ref = data.get("id") if isinstance(data.get("id"), str) else None
    op = data.get("op")
    model = ROBOT_MESSAGES.get(op) if isinstance(op, str) else None
    if model is None:
        valid = ", ".join(ROBOT_MESSAGES)
        raise ProtocolError("unknown_op", f"unknown op {op!r}; valid: {valid}", "op", ref)
    try:
        return model.model_validate(data)
    except ValidationError as error:
        first = error.errors()[0]
        field = ".".join(str(part) for part in first["loc"]) or None
        raise ProtocolError("bad_message", f"{field}: {first['msg']}", field, ref) from None


def check_jpeg(data: bytes, max_bytes: int) -> np.ndarray:
    """The decoded image of a binary frame; a ``ProtocolError`` for an oversized or bad one."""
    if len(data) > max_bytes:
        raise ProtocolError(
            "frame_too_large", f"the frame has {len(data)} bytes; the limit is {max_bytes}", "frame"
        )
    image = None
    if data[:2] == b"\xff\xd8":
        image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise ProtocolError("bad_jpeg", "the frame is not a decodable JPEG image", "frame")
    return image


# ---------------------------------------------------------------- server -> robot


class Drive(_Strict):
    throttle: Signed
    turn: Signed


class NoArgs(_Strict):
    pass


class TurnBy(_Strict):
    degrees: Annotated[float, Field(ge=-180, le=180, allow_inf_nan=False)]


class Pole(_Strict):
    action: Literal["up", "down", "stop"]


class Kickstand(_Strict):
    action: Literal["deploy", "retract"]


class Express(_Strict):
    expression: Literal["neutral", "smile"]


class Speak(_Strict):
    text: Annotated[str, Field(min_length=1, max_length=500)]


class Record(_Strict):
    action: Literal["start", "stop"]


class Approach(_Strict):
    distance_cm: Annotated[float, Field(ge=50, le=70, allow_inf_nan=False)]


COMMANDS: dict[str, type[_Strict]] = {
    "drive": Drive,
    "stop": NoArgs,
    "turn_by": TurnBy,
    "pole": Pole,
    "kickstand": Kickstand,
    "express": Express,
    "speak": Speak,
    "record": Record,
    "approach": Approach,
}
# Drive commands live only as long as the robot's deadman; the server resends them.
COMMAND_TTL_S = {"drive": 0.5}
DEFAULT_COMMAND_TTL_S = 10.0


def command_args(name: str, args: dict[str, Any]) -> dict[str, Any]:
    """Validated arguments of a command; ``ValueError`` for an unknown or malformed one."""
    schema = COMMANDS.get(name)
    if schema is None:
        raise ValueError(f"unknown command {name!r}; valid: {', '.join(COMMANDS)}")
    return schema.model_validate(args).model_dump()


def new_message_id() -> str:
    return uuid.uuid4().hex


def server_message(op: str, seq: int, **fields) -> str:
    return json.dumps({"op": op, "id": new_message_id(), "seq": seq, "ts": time.time(), **fields})
