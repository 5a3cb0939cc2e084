"""The dashboard listens to the robot: a call for the nurses becomes an alert, in the same
transaction as the decision, so that no call is lost between the two."""

from django.dispatch import receiver

from dashboard.alerts import raise_for_decision
from robot.events import decision_made


@receiver(decision_made, dispatch_uid="dashboard-alert-on-call")
def alert_on_call(sender, decision, **kwargs) -> None:
    if decision.call_raised:
        raise_for_decision(decision)
