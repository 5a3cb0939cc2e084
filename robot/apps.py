from django.apps import AppConfig


class RobotConfig(AppConfig):
    name = "robot"
    verbose_name = "Robots, wards and patients"
