from django.apps import AppConfig


class RobotConfig(AppConfig):
    name = "robot"
    verbose_name = "Robots, wards and patients"

    def ready(self) -> None:
        # Changes to the knowledge base renew its revision (what workers keep is read again).
        from robot import revision  # noqa: F401
