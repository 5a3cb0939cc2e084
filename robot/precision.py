"""How many digits RNA keeps of a number it stores: seven significant ones.

A ward keeps a month of per-frame readings and decisions; a float written in full takes about
eighteen characters, seven digits about nine, and nothing RNA measures or decides is known to
more than four.
"""

import json

SIGNIFICANT_DIGITS = 7


class CompactJSON(json.JSONEncoder):
    """JSON without a space after each ``,`` and ``:``. The embedded default stores a JSON field
    as text, and a frame's observation and decision hold some two hundred of them: kept whole,
    the decision row no longer fits three to an SQLite page (PostgreSQL's jsonb ignores it)."""

    item_separator = ","
    key_separator = ":"


def compact(value):
    """``value`` with every float in it to seven significant digits, JSON-ready."""
    if isinstance(value, float):
        return float(f"{value:.{SIGNIFICANT_DIGITS}g}")
    if isinstance(value, dict):
        return {key: compact(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [compact(item) for item in value]
    return value
