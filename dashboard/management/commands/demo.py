import subprocess
import sys

from django.conf import settings
from django.core.management import call_command
from django.core.management.base import BaseCommand

from dashboard.demo import seed_demo
from robot.link.limits import daphne_options


class Command(BaseCommand):
    help = (
        "Set up the embedded demo (migrate, seed a ward, patients, a robot, users), serve it, "
        "and stream a simulated robot whose patient becomes distressed."
    )

    def add_arguments(self, parser):
        parser.add_argument("--host", default="127.0.0.1")
        parser.add_argument("--port", type=int, default=8000)
        parser.add_argument("--scenario", default="distressed")
        parser.add_argument("--no-robot", action="store_true", help="Serve without the simulator.")
        parser.add_argument("--no-serve", action="store_true", help="Set up and seed only.")

    def handle(self, *args, host, port, scenario, no_robot, no_serve, **options):
        call_command("migrate", interactive=False, verbosity=0)
        call_command("collectstatic", interactive=False, verbosity=0)
        site = seed_demo()
        self._print_sign_in(site, host, port)
        if no_serve:
            return
        simulator = None if no_robot else self._start_simulator(site, host, port, scenario)
        try:
            self._serve(host, port)
        finally:
            if simulator is not None:
                simulator.terminate()
                simulator.wait(timeout=10)

    def _print_sign_in(self, site, host, port):
        out = self.stdout
        out.write(self.style.SUCCESS(f"RNA demo: http://{host}:{port}/"))
        out.write("Sign in with (these work for this demo only and change on every run):")
        for username, password in site.passwords.items():
            out.write(f"  {username:<8} {password}")
        out.write(f"Robot {site.robot.serial} token: {site.robot_token}")

    def _start_simulator(self, site, host, port, scenario):
        """The simulated robot runs as its own process, as a real robot would, and loops."""
        self.stdout.write(f"Simulated robot {site.robot.serial} streams the '{scenario}' scenario.")
        return subprocess.Popen(
            [
                sys.executable,
                str(settings.BASE_DIR / "manage.py"),
                "simulate_robot",
                f"--url=ws://{host}:{port}/ws/robot/",
                f"--token={site.robot_token}",
                f"--scenario={scenario}",
                "--seconds=0",
                "--loop",
            ]
        )

    def _serve(self, host, port):
        from daphne.cli import CommandLineInterface

        CommandLineInterface().run(
            ["--bind", host, "--port", str(port), *daphne_options(), "rna_site.asgi:application"]
        )
