import asyncio

from django.core.management.base import BaseCommand, CommandError

from robot.models import Robot
from robot.tooling.scenarios import SCENARIOS
from robot.tooling.simulator import SimulatedRobot


class Command(BaseCommand):
    help = "Stream a named scenario to RNA as a simulated Double 2 robot (a real WebSocket client)."

    def add_arguments(self, parser):
        parser.add_argument("--url", default="ws://127.0.0.1:8000/ws/robot/")
        parser.add_argument("--token", required=True, help="The robot's token.")
        parser.add_argument("--scenario", default="distressed", choices=sorted(SCENARIOS))
        parser.add_argument("--fps", type=float, default=5.0)
        parser.add_argument("--seconds", type=float, default=60.0, help="0 streams for ever.")
        parser.add_argument("--loop", action="store_true", help="Repeat the scenario.")
        parser.add_argument("--serial", help="The robot's serial (default: the token's robot).")
        parser.add_argument("--patient", help="Hospital identifier (default: its first patient).")
        parser.add_argument(
            "--distance", type=float, default=60.0, help="Starting distance to the patient, cm."
        )

    def handle(
        self, *args, url, token, scenario, fps, seconds, loop, serial, patient, distance, **_
    ):
        if not 0 < fps <= 30:
            raise CommandError("--fps must be above 0 and at most 30")
        if serial is None or patient is None:
            robot = Robot.authenticate(token)
            if robot is None:
                raise CommandError("No robot holds this token (revoked or mistyped).")
            serial = serial or robot.serial
            first = robot.patients.order_by("room").first()
            if patient is None and first is None:
                raise CommandError(f"{robot} has no assigned patient; pass --patient.")
            patient = patient or first.hospital_id
        chosen = SCENARIOS[scenario]
        self.stdout.write(
            f"Streaming '{chosen.name}' ({chosen.description}) to {url} at {fps:g} fps"
        )
        simulated = SimulatedRobot(
            url, serial, token, patient, chosen, fps, loop, self.stdout.write
        )
        try:
            tally = asyncio.run(simulated.run(seconds))
        except (OSError, ConnectionRefusedError) as error:
            raise CommandError(f"Cannot stream to {url}: {error}") from None
        except KeyboardInterrupt:
            tally = simulated.tally
        self.stdout.write(
            f"Sent {tally.observations} observations, {tally.acks} acknowledged; "
            f"{len(tally.commands)} commands obeyed; {len(tally.errors)} errors; "
            f"{tally.reconnects} reconnects; {simulated.distance_cm:.0f} cm from the patient, "
            f"kickstand {simulated.base.kickstand}, face {tally.expression}."
        )
