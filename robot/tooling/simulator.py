"""A simulated Double 2: a real WebSocket client that streams a scenario and obeys commands.

It sends real JPEG frames (a face photograph shipped with scikit-image) with its own,
client-side emotion estimate for the scenario's emotion. The photograph smiles; in a
distressed phase the camera shows it with the mouth hidden, as behind a hand, which the
server's expression model reads as a negative emotion (fear, surprise), so the server's
reading and the scenario agree. It also sends sound levels and head pitch; it acknowledges
every command, drives its simulated base, and stops when drive commands go stale (the
deadman) or the link drops.
"""

import asyncio
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np
import websockets
from skimage import data as sample_images

from robot.behaviour.approach import AVERAGE_FACE_WIDTH_CM
from robot.link.protocol import PROTOCOL
from robot.perception.faces import largest_face
from robot.tooling.scenarios import FACES, Scenario

MIN_BACKOFF_S = 0.5
MAX_BACKOFF_S = 8.0
SPEED_CM_S = 50.0
TURN_DEG_S = 90.0


def hide_mouth(photo: np.ndarray, face: tuple[int, int, int, int]) -> np.ndarray:
    """The photograph with the lower third of the face blurred, as behind a hand."""
    x, y, w, h = face
    covered = photo.copy()
    lower = (slice(y + h * 65 // 100, y + h), slice(x, x + w))
    covered[lower] = cv2.GaussianBlur(covered[lower], (41, 41), 0)
    return covered


class FaceCamera:
    """The robot's camera looking at the patient: a real face photograph, as large in the frame
    as a 14 cm wide face at that distance would be through a lens of the given field of view."""

    def __init__(self, width: int = 640, height: int = 480, fov_deg: float = 60.0):
        self.width, self.height, self.fov_deg = width, height, fov_deg
        photo = cv2.cvtColor(sample_images.astronaut(), cv2.COLOR_RGB2BGR)
        x, y, w, h = largest_face(photo)
        # The face and a margin around it, so the detector sees a head, not a cut-out.
        top, left = max(0, y - h // 2), max(0, x - w // 2)
        crop = (slice(top, y + h + h // 2), slice(left, x + w + w // 2))
        self.portraits = {
            "smiling": photo[crop],
            "distressed": hide_mouth(photo, (x, y, w, h))[crop],
        }
        self.face_fraction = w / self.portraits["smiling"].shape[1]

    def jpeg(self, distance_cm: float, face: str | None = None) -> bytes:
        """The frame at that distance; ``face`` is the scenario's (distressed or anything else)."""
        portrait = self.portraits["distressed" if face == "distressed" else "smiling"]
        focal_px = (self.width / 2) / math.tan(math.radians(self.fov_deg) / 2)
        face_px = focal_px * AVERAGE_FACE_WIDTH_CM / max(10.0, distance_cm)
        scale = face_px / (self.face_fraction * portrait.shape[1])
        portrait = cv2.resize(portrait, None, fx=scale, fy=scale)
        frame = np.full((self.height, self.width, 3), 200, np.uint8)
        ph, pw = portrait.shape[:2]
        top, left = (self.height - ph) // 2, (self.width - pw) // 2
        # Paste the part of the portrait that fits (a face very close overflows the frame).
        fy, fx = max(0, -top), max(0, -left)
        ty, tx = max(0, top), max(0, left)
        h, w = min(ph - fy, self.height - ty), min(pw - fx, self.width - tx)
        frame[ty : ty + h, tx : tx + w] = portrait[fy : fy + h, fx : fx + w]
        return cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, 80])[1].tobytes()


@dataclass
class SimulatedBase:
    """The Double 2's drive: position in cm, heading in degrees, kickstand and pole."""

    x: float = 0.0
    y: float = 0.0
    heading: float = 0.0
    throttle: float = 0.0
    turn: float = 0.0
    drive_expires_at: float = 0.0
    kickstand: str = "deployed"
    pole_height: float = 0.0
    updated_at: float = field(default_factory=time.time)

    @property
    def moving(self) -> bool:
        return bool(self.throttle or self.turn)

    def drive(self, throttle: float, turn: float, expires_at: float, now: float) -> None:
        self.tick(now)
        self.kickstand = "retracted"
        self.throttle, self.turn, self.drive_expires_at = throttle, turn, expires_at

    def stop(self, now: float) -> None:
        self.tick(now)
        self.throttle = self.turn = 0.0

    def tick(self, now: float) -> None:
        """Move until now; past the last drive command's expiry the deadman has stopped it."""
        moving_until = min(now, self.drive_expires_at) if self.moving else self.updated_at
        dt = max(0.0, moving_until - self.updated_at)
        self.heading = (self.heading + self.turn * TURN_DEG_S * dt) % 360
        rad = math.radians(self.heading)
        self.x += self.throttle * SPEED_CM_S * dt * math.cos(rad)
        self.y += self.throttle * SPEED_CM_S * dt * math.sin(rad)
        if now >= self.drive_expires_at:
            self.throttle = self.turn = 0.0
        self.updated_at = now


@dataclass
class Tally:
    observations: int = 0
    acks: int = 0
    commands: list[dict] = field(default_factory=list)
    errors: list[dict] = field(default_factory=list)
    # What became of its observations: re-based on the server's clock, shed, refused.
    notices: list[dict] = field(default_factory=list)
    reconnects: int = 0
    expression: str = "neutral"
    recording: bool = False


class SimulatedRobot:
    def __init__(
        self,
        url: str,
        serial: str,
        token: str,
        patient: str,
        scenario: Scenario,
        fps: float = 5.0,
        loop: bool = False,
        say: Callable[[str], None] = print,
        distance_cm: float = 60.0,
    ):
        self.url, self.serial, self.token, self.patient = url, serial, token, patient
        self.scenario, self.fps, self.loop, self.say = scenario, fps, loop, say
        self.base = SimulatedBase()
        self.tally = Tally()
        self.session: str | None = None
        self.seq = 0
        self.camera = FaceCamera()
        self.battery = 0.9
        # The patient sits straight ahead; the base drives along x towards them.
        self.patient_x = distance_cm

    async def run(self, seconds: float, until: Callable[["SimulatedRobot"], bool] | None = None):
        """Stream for ``seconds`` (0: for ever) or until ``until(self)`` holds, reconnecting with
        backoff when the link fails; returns the tally."""
        self.until = until or (lambda robot: False)
        started = time.monotonic()
        deadline = started + seconds if seconds > 0 else math.inf
        backoff = MIN_BACKOFF_S
        while time.monotonic() < deadline and not self.until(self):
            reading = self.scenario.at(time.monotonic() - started, self.loop)
            if not reading.connected:
                await asyncio.sleep(1 / self.fps)
                continue
            try:
                await self._connected_stream(started, deadline)
                backoff = MIN_BACKOFF_S
            except (OSError, websockets.exceptions.WebSocketException) as error:
                self.base.stop(time.time())
                self.say(f"link failed ({error}); retrying in {backoff:g} s")
                await asyncio.sleep(min(backoff, max(0.0, deadline - time.monotonic())))
                backoff = min(MAX_BACKOFF_S, backoff * 2)
        return self.tally

    async def _connected_stream(self, started: float, deadline: float) -> None:
        async with websockets.connect(self.url, subprotocols=[PROTOCOL], max_size=2**22) as socket:
            await self._hello(socket)
            receiver = asyncio.ensure_future(self._receive(socket))
            try:
                next_frame = time.monotonic()
                while time.monotonic() < deadline and not receiver.done() and not self.until(self):
                    t = time.monotonic() - started
                    reading = self.scenario.at(t, self.loop)
                    if not reading.connected:
                        self.say("link lost: the robot stops (deadman)")
                        self.base.stop(time.time())
                        return
                    await self._observe(socket, reading)
                    if self.tally.observations % round(5 * self.fps) == 1:
                        await self._telemetry(socket)
                    next_frame += 1 / self.fps
                    await asyncio.sleep(max(0.0, next_frame - time.monotonic()))
            finally:
                receiver.cancel()

    async def _send(self, socket, op: str, **fields) -> str:
        self.seq += 1
        message_id = f"{self.serial}-{self.seq}"
        body = {"op": op, "id": message_id, "seq": self.seq, "ts": time.time(), **fields}
        await socket.send(json.dumps(body))
        return message_id

    async def _hello(self, socket) -> None:
        await self._send(
            socket,
            "hello",
            robot=self.serial,
            token=self.token,
            session=self.session,
            capabilities={"client": "rna-simulator", "camera_fov_deg": 60, "drive": True},
        )
        welcome = json.loads(await socket.recv())
        if welcome["op"] != "welcome":
            raise ConnectionRefusedError(f"{welcome.get('code')}: {welcome.get('message')}")
        if self.session is not None:
            self.tally.reconnects += 1
        self.session = welcome["session"]
        self.say(f"welcome: session {self.session[:8]}")
        if not welcome.get("visit"):
            await self._send(socket, "visit", action="start", patient=self.patient)

    @property
    def distance_cm(self) -> float:
        return math.hypot(self.patient_x - self.base.x, self.base.y)

    async def _observe(self, socket, reading) -> None:
        emotions = {}
        if reading.face:
            emotions["face"] = {"probabilities": FACES[reading.face], "confidence": 0.9}
        await self._send(
            socket,
            "observation",
            frame="frame",
            sound_db=reading.sound_db,
            head_pitch=reading.head_pitch,
            action=reading.action,
            emotions=emotions,
        )
        self.base.tick(time.time())
        await socket.send(self.camera.jpeg(self.distance_cm, reading.face))
        self.tally.observations += 1

    async def _telemetry(self, socket) -> None:
        # The simulated battery runs down a little with every report.
        self.battery = max(0.05, self.battery - 0.001)
        await self._send(
            socket,
            "telemetry",
            battery=round(self.battery, 3),
            kickstand=self.base.kickstand,
            pole_height=self.base.pole_height,
        )

    async def _receive(self, socket) -> None:
        async for raw in socket:
            message = json.loads(raw)
            op = message["op"]
            if op == "ack":
                self.tally.acks += 1
            elif op == "error":
                self.tally.errors.append(message)
                self.say(f"error {message['code']}: {message['message']}")
            elif op == "notice":
                self.tally.notices.append(message)
            elif op == "command":
                await self._obey(socket, message["command"])

    async def _obey(self, socket, command: dict) -> None:
        name, args, now = command["name"], command["args"], time.time()
        if command["expires_at"] < now:
            self.say(f"ignored stale {name}")
            return
        if name == "drive":
            self.base.drive(args["throttle"], args["turn"], command["expires_at"], now)
        elif name == "stop":
            self.base.stop(now)
        elif name == "kickstand":
            self.base.kickstand = "deployed" if args["action"] == "deploy" else "retracted"
        elif name == "pole":
            step = {"up": 0.1, "down": -0.1, "stop": 0.0}[args["action"]]
            self.base.pole_height = min(1.0, max(0.0, self.base.pole_height + step))
        elif name == "express":
            self.tally.expression = args["expression"]
        elif name == "record":
            self.tally.recording = args["action"] == "start"
        if name != "drive" or not self.tally.commands or self.tally.commands[-1]["name"] != "drive":
            self.say(f"command {name} {args}")
        self.tally.commands.append(command)
        await self._send(socket, "ack", command=command["id"])
