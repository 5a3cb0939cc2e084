"""The robot's WebSocket (protocol ``rna.v1``, see robot/link/PROTOCOL.md).

The first message must be ``hello`` with the robot's token. A bad message gets an
``error`` naming the field and the connection stays up; only a bad or revoked token, too
many sign-in attempts, or no hello in time, close it. Drive commands in force are resent
about five times a second, each expiring after half a second, so a robot whose link stalls
stops by its own deadman.
"""

import asyncio
import logging
import time

from channels.db import database_sync_to_async
from channels.generic.websocket import AsyncWebsocketConsumer
from django.conf import settings

from robot import events
from robot.link import commands, intake, limits
from robot.link.clock import describe
from robot.link.protocol import (
    CLOSE_BAD_PROTOCOL,
    CLOSE_BAD_TOKEN,
    CLOSE_NO_HELLO,
    CLOSE_TOO_MANY_ATTEMPTS,
    NOTICE_CODES,
    PROTOCOL,
    ObservationMessage,
    ProtocolError,
    check_jpeg,
    parse_robot_message,
    server_message,
)
from robot.models import Robot

logger = logging.getLogger(__name__)

DRIVE_RESEND_S = 0.2
DRIVE_TTL_S = 0.5
# The periodic last_seen write also checks that the robot's token still holds.
SEEN_EVERY_S = 2.0


@database_sync_to_async
def _authenticate(serial: str, token: str) -> Robot | None:
    robot = Robot.authenticate(token)
    return robot if robot is not None and robot.serial == serial else None


class RobotConsumer(AsyncWebsocketConsumer):
    robot: Robot | None = None
    session = None
    visit = None
    # The time of the visit's latest observation: a later one is never stored earlier.
    visit_last_ts: float | None = None
    group_name: str | None = None
    awaiting_frame: ObservationMessage | None = None
    # The id of a refused observation whose frame is still to come, and to be dropped.
    skip_frame_of: str | None = None
    # The id of the message being handled, named in any error that answers it.
    ref: str | None = None
    # The server's clock when the observation being stored came.
    received: float | None = None
    # Closing: whatever else the socket still brings is not read.
    closing = False
    drive_task: asyncio.Task | None = None
    hello_timer: asyncio.TimerHandle | None = None

    async def connect(self):
        self.seq = 0
        self.last_seen_write = 0.0
        offered = self.scope.get("subprotocols") or []
        if offered and PROTOCOL not in offered:
            # Accepted without a subprotocol, then closed: a refusal before accept() is only
            # an HTTP 403, and the robot could not tell it from any other.
            await self.accept()
            self.closing = True
            await self.close(code=CLOSE_BAD_PROTOCOL, reason=f"this server speaks {PROTOCOL}")
            return
        self.limits = limits.ConnectionLimits(
            settings.ROBOT_MAX_OBSERVATIONS_PER_S,
            settings.ROBOT_MAX_BYTES_PER_S,
            settings.ROBOT_RATE_BURST_S,
        )
        await self.accept(PROTOCOL if offered else None)
        self.hello_timer = asyncio.get_running_loop().call_later(
            settings.ROBOT_HELLO_TIMEOUT_S, lambda: asyncio.ensure_future(self._no_hello())
        )

    async def _no_hello(self):
        if self.robot is None:
            await self.send_error(ProtocolError("no_hello", "no hello in time; closing"))
            await self.close_with(CLOSE_NO_HELLO)

    async def disconnect(self, code):
        if self.hello_timer is not None:
            self.hello_timer.cancel()
        self._stop_driving()
        if self.group_name:
            await self.channel_layer.group_discard(self.group_name, self.channel_name)
        if self.session is not None:
            await database_sync_to_async(intake.end_session)(self.session.pk)
            await events.announce_presence(
                self.robot.ward_id, self.robot.pk, self.robot.name, False
            )
            logger.info("robot %s disconnected (code %s)", self.robot.serial, code)

    # ------------------------------------------------------------------ incoming

    async def receive(self, text_data=None, bytes_data=None):
        if self.closing:
            return
        self.ref = None
        try:
            if bytes_data is not None:
                await self._receive_frame(bytes_data)
            else:
                await self._receive_text(text_data)
        except ProtocolError as error:
            if error.ref is None:
                error.ref = self.ref
            await self.send_error(error)
        except Exception:
            logger.exception("robot link: message could not be handled")
            await self.send_error(
                ProtocolError("server_error", "the server could not handle it", ref=self.ref)
            )

    async def _receive_text(self, text: str):
        self.skip_frame_of = None
        size = len(text.encode())
        within_rate = self.limits.bytes.take(size)
        if size > settings.ROBOT_MAX_MESSAGE_BYTES:
            await self._drop_awaited_frame()
            raise ProtocolError(
                "message_too_large",
                f"messages are limited to {settings.ROBOT_MAX_MESSAGE_BYTES} bytes",
            )
        try:
            message = parse_robot_message(text)
        finally:
            await self._drop_awaited_frame()
        self.ref = message.id
        if self.robot is None and message.op != "hello":
            raise ProtocolError(
                "not_authenticated", "send hello with the robot's token first", "op"
            )
        if message.op == "observation" and within_rate:
            within_rate = self.limits.observations.take()
        if not within_rate:
            self._skip_frame(message)
            raise ProtocolError(
                "rate_limited",
                f"over {settings.ROBOT_MAX_OBSERVATIONS_PER_S} observations or "
                f"{settings.ROBOT_MAX_BYTES_PER_S} bytes a second; this message was not stored",
            )
        await getattr(self, f"on_{message.op}")(message)
        await self._note_seen()

    def _skip_frame(self, message):
        """A refused observation's frame, when it has one, is dropped when it comes."""
        if isinstance(message, ObservationMessage) and message.frame != "none":
            self.skip_frame_of = message.id

    async def _drop_awaited_frame(self):
        """A text message came where a frame was announced: keep the readings, say so."""
        if self.awaiting_frame is None:
            return
        header, self.awaiting_frame = self.awaiting_frame, None
        await self._store(header, None)
        await self.send_error(
            ProtocolError(
                "frame_missing",
                "the observation announced a frame but the next message was not binary; "
                "its readings were kept without the frame",
                "frame",
                header.id,
            )
        )

    async def _receive_frame(self, data: bytes):
        within_rate = self.limits.bytes.take(len(data))
        if self.skip_frame_of is not None:
            self.skip_frame_of = None
            return
        if self.awaiting_frame is None:
            raise ProtocolError(
                "unexpected_binary",
                "a binary message must follow an observation that announces a frame",
            )
        header, self.awaiting_frame = self.awaiting_frame, None
        self.ref = header.id
        if not within_rate:
            raise ProtocolError(
                "rate_limited",
                f"over {settings.ROBOT_MAX_BYTES_PER_S} bytes a second; "
                "this observation was not stored",
                "frame",
            )
        try:
            check_jpeg(data, settings.ROBOT_MAX_FRAME_BYTES, settings.ROBOT_MAX_FRAME_PIXELS)
        except ProtocolError as error:
            error.message += "; the observation's readings were kept without it"
            await self._store(header, None)
            raise
        await self._store(header, data)

    async def on_hello(self, message):
        if self.robot is not None:
            raise ProtocolError("already_authenticated", "this connection already said hello", "op")
        # However long the answer waits for its turn, the hello came in time.
        self.hello_timer.cancel()
        address = (self.scope.get("client") or ["?"])[0]
        wait = await database_sync_to_async(limits.sign_in_wait)(address, message.robot)
        if wait is None:
            logger.warning("robot sign-in throttled: serial %r from %s", message.robot, address)
            await self.send_error(
                ProtocolError(
                    "too_many_attempts",
                    "too many sign-in attempts for this robot or from this address; "
                    "try again later",
                    "token",
                )
            )
            await self.close_with(CLOSE_TOO_MANY_ATTEMPTS)
            return
        await asyncio.sleep(wait)
        robot = await _authenticate(message.robot, message.token)
        if robot is None:
            logger.warning("robot sign-in refused: serial %r from %s", message.robot, address)
            await self.send_error(
                ProtocolError("bad_token", "unknown robot or revoked token", "token")
            )
            await self.close_with(CLOSE_BAD_TOKEN)
            return
        await database_sync_to_async(limits.sign_in_succeeded)(address, message.robot)
        self.robot = robot
        self.session = await database_sync_to_async(intake.start_session)(
            robot, message.session, address, message.capabilities.model_dump()
        )
        self.visit = await database_sync_to_async(intake.open_visit)(robot)
        self.visit_last_ts = await database_sync_to_async(intake.last_ts)(self.visit)
        self.group_name = events.robot_group(robot.pk)
        await self.channel_layer.group_add(self.group_name, self.channel_name)
        await self.send_message(
            "welcome",
            ref=message.id,
            session=self.session.key,
            protocol=PROTOCOL,
            heartbeat_s=5,
            max_frame_bytes=settings.ROBOT_MAX_FRAME_BYTES,
            visit=self.visit.pk if self.visit else None,
        )
        await events.announce_presence(robot.ward_id, robot.pk, robot.name, True)
        for payload in await database_sync_to_async(intake.pending_payloads)(robot):
            await self._send_command(payload)
        logger.info(
            "robot %s connected from %s (session %s)", robot.serial, address, self.session.key[:8]
        )

    async def on_visit(self, message):
        if message.action == "start":
            self.visit = await database_sync_to_async(intake.start_visit)(
                self.robot, message.patient
            )
        else:
            await database_sync_to_async(intake.end_visit)(self.robot)
            self.visit = None
        self.visit_last_ts = await database_sync_to_async(intake.last_ts)(self.visit)
        await self.send_message("ack", ref=message.id, visit=self.visit.pk if self.visit else None)

    async def on_observation(self, message):
        if self.visit is None:
            self._skip_frame(message)
            raise ProtocolError("no_visit", "start a visit with a patient before observing", "op")
        self.received = time.time()
        if message.frame != "none":
            self.awaiting_frame = message
            return
        await self._store(message, None)

    async def _store(self, message, jpeg: bytes | None):
        observation = await database_sync_to_async(intake.store_observation)(
            self.robot, self.session, self.visit, message, jpeg, self.received, self.visit_last_ts
        )
        self.visit_last_ts = observation.ts.timestamp()
        await self.send_message("ack", ref=message.id, observation=observation.pk)
        if observation.clock:
            await self.send_notice(
                "clock_rebased", describe(observation.clock), message.id, observation.pk
            )

    async def on_telemetry(self, message):
        fields = message.model_dump(
            include={"battery", "kickstand", "pole_height", "rtt_ms"}, exclude_none=True
        )
        await database_sync_to_async(intake.update_telemetry)(self.robot.pk, fields)

    async def on_ack(self, message):
        known = await database_sync_to_async(commands.acknowledge)(self.robot, message.command)
        if not known:
            raise ProtocolError(
                "unknown_command",
                f"no command {message.command!r} for this robot",
                "command",
                message.id,
            )

    async def on_heartbeat(self, message):
        await self.send_message("heartbeat", ref=message.id)

    async def _note_seen(self):
        now = time.monotonic()
        if self.session is not None and now - self.last_seen_write >= SEEN_EVERY_S:
            self.last_seen_write = now
            current = await database_sync_to_async(intake.seen)(
                self.robot.pk, self.session.pk, self.robot.token_hash
            )
            if not current:
                await self._revoked()

    async def robot_revoked(self, event):
        """The robot's token was revoked or replaced (group ``robot-<id>``)."""
        current = await database_sync_to_async(intake.token_is_current)(
            self.robot.pk, self.robot.token_hash
        )
        if not current:
            await self._revoked()

    async def _revoked(self):
        logger.warning("robot %s: its token was revoked; closing its socket", self.robot.serial)
        await self.send_error(
            ProtocolError("token_revoked", "this robot's token was revoked; closing", "token")
        )
        await self.close_with(CLOSE_BAD_TOKEN)

    async def close_with(self, code: int):
        self.closing = True
        await self.close(code=code)

    # ------------------------------------------------------------------ outgoing

    async def send_message(self, op: str, **fields):
        self.seq += 1
        await self.send(text_data=server_message(op, self.seq, **fields))

    async def send_error(self, error: ProtocolError):
        await self.send_message(
            "error", code=error.code, message=error.message, field=error.field, ref=error.ref
        )

    async def send_notice(self, code: str, message: str, ref: str | None, observation: int):
        if code not in NOTICE_CODES:
            raise ValueError(f"{code!r} is not a notice code of the protocol")
        await self.send_message(
            "notice", code=code, message=message, ref=ref, observation=observation
        )

    async def robot_notice(self, event):
        """What became of one of this robot's observations (group ``robot-<id>``)."""
        ref = await database_sync_to_async(intake.notice_ref)(self.robot.pk, event["observation"])
        await self.send_notice(event["code"], event["message"], ref, event["observation"])

    async def robot_command(self, event):
        """A command stored for this robot (group ``robot-<id>``)."""
        payload = await database_sync_to_async(intake.command_payload)(
            self.robot.pk, event["command"]
        )
        if payload is not None:
            await self._send_command(payload)

    async def _send_command(self, payload: dict):
        if payload["name"] in ("drive", "stop"):
            self._stop_driving()
        if payload["name"] == "drive" and payload["hold_until"]:
            self.drive_task = asyncio.ensure_future(self._keep_driving(payload))
            return
        await self.send_message("command", command=payload)

    async def _keep_driving(self, payload: dict):
        while True:
            now = time.time()
            await self.send_message("command", command={**payload, "expires_at": now + DRIVE_TTL_S})
            if now + DRIVE_RESEND_S >= payload["hold_until"]:
                return
            await asyncio.sleep(DRIVE_RESEND_S)

    def _stop_driving(self):
        if self.drive_task is not None:
            self.drive_task.cancel()
            self.drive_task = None
