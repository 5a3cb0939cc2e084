from django import template

from robot.cognition.explain import explain
from robot.events import mood_of

register = template.Library()


@register.filter
def mood(valence):
    return mood_of(valence)


@register.filter
def words(value: str) -> str:
    """call_nurses → call nurses."""
    return str(value).replace("_", " ")


@register.filter
def sum_of(values) -> int:
    return sum(values)


@register.filter
def explanation(decision) -> list[str]:
    """The decision in words, line by line."""
    return explain(decision)
