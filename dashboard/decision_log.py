"""The patient page's decision log: the latest decisions, those that read the same merged.

A robot decides several times a second; thirty frames of a calm patient say one thing, so
consecutive decisions with the same actions, expression and state are one row with their
count and time span. The page shows the rows this function gives and nothing else reads
them, so another source of history can replace it behind the same fragment
(``templates/dashboard/_decision_log.html``).
"""

import datetime
from dataclasses import dataclass

from dashboard import timefmt
from robot.cognition.explain import explain
from robot.events import mood_of
from robot.models import Decision

# The newest decisions read (an index range, whatever the history's length) and rows shown.
READ = 300
ROWS = 30


@dataclass
class LogRow:
    newest: Decision
    first_at: datetime.datetime
    count: int

    @property
    def last_at(self) -> datetime.datetime:
        return self.newest.ts

    @property
    def span(self) -> str:
        return timefmt.span(self.first_at, self.last_at)

    @property
    def actions(self) -> list[str]:
        return self.newest.actions

    @property
    def expression(self) -> str:
        return self.newest.expression

    @property
    def mood(self) -> str:
        return mood_of(self.newest.perception.get("valence"))

    @property
    def call_raised(self) -> bool:
        return self.newest.call_raised

    @property
    def explanation(self) -> list[str]:
        return explain(self.newest)


def _reads_as(decision: Decision) -> tuple:
    return (
        tuple(decision.actions),
        decision.expression,
        mood_of(decision.perception.get("valence")),
        decision.call_raised,
    )


def decision_log(patient, read: int = READ, rows: int = ROWS) -> list[LogRow]:
    """Newest first: runs of consecutive decisions that read the same, at most ``rows``."""
    decisions = Decision.objects.filter(patient=patient).order_by("-ts")[:read]
    log: list[LogRow] = []
    key = None
    for decision in decisions:
        current = _reads_as(decision)
        if log and current == key and not decision.call_raised:
            log[-1].first_at = decision.ts
            log[-1].count += 1
            continue
        if len(log) == rows:
            break
        log.append(LogRow(newest=decision, first_at=decision.ts, count=1))
        key = current
    return log
