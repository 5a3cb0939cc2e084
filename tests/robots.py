"""Drive the real ASGI application's robot socket the way a robot does."""

import json
import time

import cv2
from channels.testing import WebsocketCommunicator
from skimage import data as sample_images

from rna_site.asgi import application


def jpeg_of_a_face() -> bytes:
    """A real photograph shipped with scikit-image (the astronaut), as the robot's JPEG."""
    rgb = sample_images.astronaut()[0:220, 140:340]
    ok, encoded = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok
    return encoded.tobytes()


class RobotSocket:
    def __init__(self):
        self.socket = WebsocketCommunicator(application, "/ws/robot/", subprotocols=["rna.v1"])
        self.seq = 0

    async def connect(self):
        connected, subprotocol = await self.socket.connect()
        assert connected and subprotocol == "rna.v1"
        return self

    async def send(self, op: str, **fields) -> str:
        self.seq += 1
        message_id = f"m{self.seq}"
        body = {"op": op, "id": message_id, "seq": self.seq, "ts": time.time(), **fields}
        await self.socket.send_to(text_data=json.dumps(body))
        return message_id

    async def send_raw(self, text: str | None = None, binary: bytes | None = None):
        await self.socket.send_to(text_data=text, bytes_data=binary)

    async def receive(self, timeout: float = 3) -> dict:
        return json.loads(await self.socket.receive_from(timeout=timeout))

    async def receive_op(self, op: str, timeout: float = 3) -> dict:
        """The next message with this op, skipping others (e.g. commands while waiting for acks)."""
        deadline = time.monotonic() + timeout
        while True:
            message = await self.receive(timeout=max(0.05, deadline - time.monotonic()))
            if message["op"] == op:
                return message

    async def hello(self, robot, token: str, session: str | None = None) -> dict:
        await self.send(
            "hello",
            robot=robot.serial,
            token=token,
            session=session,
            capabilities={"client": "test", "camera_fov_deg": 60},
        )
        return await self.receive()

    async def start_visit(self, patient) -> dict:
        await self.send("visit", action="start", patient=patient.hospital_id)
        return await self.receive_op("ack")

    async def observe(self, **fields) -> dict:
        fields.setdefault("sound_db", 60.0)
        fields.setdefault("head_pitch", 0.0)
        await self.send("observation", **fields)
        return await self.receive_op("ack")

    async def nothing(self, timeout: float = 0.3) -> bool:
        return await self.socket.receive_nothing(timeout=timeout)

    async def close(self):
        await self.socket.disconnect()
