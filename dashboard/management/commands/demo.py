from django.core.management import call_command
from django.core.management.base import BaseCommand

from dashboard.demo import seed_demo


class Command(BaseCommand):
    help = "Set up the embedded demo (migrate, seed a ward, patients, a robot, users) and serve it."

    def add_arguments(self, parser):
        parser.add_argument("--host", default="127.0.0.1")
        parser.add_argument("--port", type=int, default=8000)
        parser.add_argument("--no-serve", action="store_true", help="Set up and seed only.")

    def handle(self, *args, host, port, no_serve, **options):
        call_command("migrate", interactive=False, verbosity=0)
        call_command("collectstatic", interactive=False, verbosity=0)
        site = seed_demo()
        # The simulated robot and the baseline rule base join the demo here, once they exist.
        self._print_sign_in(site, host, port)
        if not no_serve:
            self._serve(host, port)

    def _print_sign_in(self, site, host, port):
        out = self.stdout
        out.write(self.style.SUCCESS(f"RNA demo: http://{host}:{port}/"))
        out.write("Sign in with (these work for this demo only and change on every run):")
        for username, password in site.passwords.items():
            out.write(f"  {username:<8} {password}")
        out.write(f"Robot {site.robot.serial} token: {site.robot_token}")

    def _serve(self, host, port):
        from daphne.cli import CommandLineInterface

        CommandLineInterface().run(
            ["--bind", host, "--port", str(port), "rna_site.asgi:application"]
        )
