from django import template

from robot.events import mood_of

register = template.Library()


@register.filter
def mood(valence):
    return mood_of(valence)
