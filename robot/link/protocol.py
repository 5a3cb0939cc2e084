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

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from robot.perception.fusion import EmotionEstimate
from robot.vocabulary import MODALITIES, USER_ACTIONS

PROTOCOL = "rna.v1"

Finite = Annotated[float, Field(allow_inf_nan=False)]
Ident = Annotated[str, Field(pattern=r"^[A-Za-z0-9_.:-]{1,64}$")]
Unit = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
Signed = Annotated[float, Field(ge=-1, le=1, allow_inf_nan=False)]


# Every code the server may send, each documented in PROTOCOL.md (a test holds the two together).
ERROR_CODES = frozenset(
    {
        "bad_json",
        "bad_message",
        "unknown_op",
        "message_too_large",
        "rate_limited",
        "not_authenticated",
        "already_authenticated",
        "bad_token",
        "token_revoked",
        "too_many_attempts",
        "no_hello",
        "no_visit",
        "unknown_patient",
        "duplicate",
        "frame_missing",
        "unexpected_binary",
        "frame_too_large",
        "bad_jpeg",
        "unknown_command",
        "server_error",
    }
)
# What became of one stored observation, told to the robot after its ``ack``.
NOTICE_CODES = frozenset({"clock_rebased", "shed", "refused"})
# WebSocket close codes the server ends a robot's socket with.
CLOSE_BAD_PROTOCOL = 4400
CLOSE_BAD_TOKEN = 4401
CLOSE_NO_HELLO = 4408
CLOSE_TOO_MANY_ATTEMPTS = 4429
CLOSE_CODES = frozenset(
    {CLOSE_BAD_PROTOCOL, CLOSE_BAD_TOKEN, CLOSE_NO_HELLO, CLOSE_TOO_MANY_ATTEMPTS}
)


class ProtocolError(Exception):
    """A message the server cannot take; sent back to the robot as an ``error``."""

    def __init__(self, code: str, message: str, field: str | None = None, ref: str | None = None):
        if code not in ERROR_CODES:
            raise ValueError(f"{code!r} is not an error code of the protocol")
        super().__init__(message)
        self.code = code
        self.message = message
        self.field = field
        self.ref = ref


class _Strict(BaseModel):
    # Strict: "55" is not a number and true is not 1 (a whole number is still a number).
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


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


# Start-of-frame markers (baseline, progressive, lossless, arithmetic): they carry the size.
_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}
_STANDALONE = {0x01, *range(0xD0, 0xD8)}
_START_OF_SCAN = 0xDA


def jpeg_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) read from a JPEG's frame header without decoding it.

    None unless the bytes start a JPEG whose segments lead to a frame header and then to
    the start of its scan. Only the headers are read: a 6000 × 6000 frame costs nothing to
    refuse, where decoding it would take a quarter of a second and a hundred megabytes.
    """
    if data[:2] != b"\xff\xd8":
        return None
    size = None
    at = 2
    while at + 4 <= len(data):
        if data[at] != 0xFF:
            return None
        marker = data[at + 1]
        if marker == 0xFF:  # fill byte before a marker
            at += 1
            continue
        if marker in _STANDALONE:
            at += 2
            continue
        if marker == _START_OF_SCAN:
            return size
        if marker in (0xD8, 0xD9):
            return None
        length = int.from_bytes(data[at + 2 : at + 4], "big")
        if length < 2 or at + 2 + length > len(data):
            return None
        if marker in _SOF:
            if size is not None or length < 8:
                return None
            height = int.from_bytes(data[at + 5 : at + 7], "big")
            width = int.from_bytes(data[at + 7 : at + 9], "big")
            if not width or not height:
                return None
            size = (width, height)
        at += 2 + length
    return None


def check_jpeg(data: bytes, max_bytes: int, max_pixels: int) -> tuple[int, int]:
    """A binary frame's (width, height); a ``ProtocolError`` for an oversized or bad one.

    The workers decode the frame; here only its headers are read.
    """
    if len(data) > max_bytes:
        raise ProtocolError(
            "frame_too_large", f"the frame has {len(data)} bytes; the limit is {max_bytes}", "frame"
        )
    size = jpeg_size(data)
    if size is None:
        raise ProtocolError("bad_jpeg", "the frame is not a JPEG image", "frame")
    width, height = size
    if width * height > max_pixels:
        raise ProtocolError(
            "frame_too_large",
            f"the frame is {width} × {height} pixels; the limit is {max_pixels} pixels",
            "frame",
        )
    return size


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
