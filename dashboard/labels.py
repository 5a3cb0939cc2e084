"""Words for nurses: how an alert's reason names the rule base's inputs, their units and terms.

Experts set them in the workbench. They ride with the rule base in its FCL, as comment lines
that fkbs and other FCL tools skip, so saving a version, exporting and importing keep them::

    // label sound: voice
    // unit sound: dB
    // label sound.low: quiet

An input or a term without words of its own takes the research baseline's (``DEFAULTS``), else
its own name.
"""

import functools
import re
from dataclasses import dataclass, field

LINE = re.compile(
    r"^[ \t]*// (label|unit) ([A-Za-z_]\w*)(?:\.([A-Za-z_]\w*))?:[ \t]?(.*?)[ \t]*$",
    re.MULTILINE,
)
HEADER = "// Words for nurses: how an alert's reason names these inputs and their terms."
MAX_LENGTH = 60

# The research baseline's inputs in a nurse's words (DESIGN.md section 3).
DEFAULTS: dict[str, dict] = {
    "emotion": {
        "label": "face",
        "unit": "",
        "terms": {"negative": "distressed", "neutral": "calm", "positive": "content"},
    },
    "sound": {
        "label": "voice",
        "unit": "dB",
        "terms": {"low": "quiet", "normal": "speaking normally", "high": "loud"},
    },
    "head": {
        "label": "head",
        "unit": "° down",
        "terms": {"normal": "head up", "low": "looking down", "high": "head bowed"},
    },
    "room_noise": {"label": "room noise", "unit": "dB", "terms": {}},
}


class LabelError(ValueError):
    """Words that cannot be kept; the message says which."""


def parse(fcl_text: str) -> dict:
    """The words written in an FCL text: ``{input: {"label", "unit", "terms": {term: words}}}``,
    only what is there."""
    found: dict[str, dict] = {}
    for kind, variable, term, words in LINE.findall(fcl_text):
        entry = found.setdefault(variable, {})
        if kind == "unit" and not term:
            entry["unit"] = words
        elif kind == "label" and term:
            entry.setdefault("terms", {})[term] = words
        elif kind == "label":
            entry["label"] = words
    return found


def fcl_lines(labels: dict) -> list[str]:
    """The comment lines that carry ``labels`` in FCL (none for none)."""
    lines = []
    for variable, entry in labels.items():
        if entry.get("label"):
            lines.append(f"// label {variable}: {entry['label']}")
        if entry.get("unit"):
            lines.append(f"// unit {variable}: {entry['unit']}")
        lines += [f"// label {variable}.{t}: {w}" for t, w in entry.get("terms", {}).items() if w]
    return [HEADER, *lines] if lines else []


def _words(value, what: str) -> str:
    words = " ".join(str(value or "").split())
    if len(words) > MAX_LENGTH:
        raise LabelError(f"{what} is longer than {MAX_LENGTH} characters")
    if "*)" in words or "(*" in words:
        raise LabelError(f"{what} may not contain (* or *)")
    return words


def clean(labels, inputs: list[dict]) -> dict:
    """Words an expert gave for ``inputs`` (the spec's), on one line each and only for inputs
    and terms that exist; empty words fall back to the defaults. ``LabelError`` otherwise."""
    if not isinstance(labels, dict):
        raise LabelError("send the words as an object per input")
    known = {v["name"]: {t["name"] for t in v["terms"]} for v in inputs}
    kept: dict[str, dict] = {}
    for variable, entry in labels.items():
        if variable not in known:
            raise LabelError(f"there is no input {variable!r}")
        if not isinstance(entry, dict):
            raise LabelError(f"the words for {variable} must be an object")
        out = {}
        for key in ("label", "unit"):
            words = _words(entry.get(key), f"the {key} of {variable}")
            if words:
                out[key] = words
        terms = entry.get("terms") or {}
        if not isinstance(terms, dict):
            raise LabelError(f"the terms of {variable} must be an object")
        for term, value in terms.items():
            if term not in known[variable]:
                raise LabelError(f"{variable} has no term {term!r}")
            words = _words(value, f"the words for {variable}.{term}")
            if words:
                out.setdefault("terms", {})[term] = words
        if out:
            kept[variable] = out
    return kept


def for_inputs(labels: dict, names: list[str]) -> dict:
    """``labels`` without words for inputs the rule base no longer has."""
    return {name: entry for name, entry in labels.items() if name in names}


@dataclass(frozen=True)
class Words:
    """Lookup of the words in force: the rule base's own, else the defaults, else the names."""

    labels: dict = field(default_factory=dict)

    def _entry(self, variable: str, key: str):
        own = self.labels.get(variable, {}).get(key)
        return own if own else DEFAULTS.get(variable, {}).get(key)

    def variable(self, name: str) -> str:
        return self._entry(name, "label") or name.replace("_", " ")

    def unit(self, name: str) -> str:
        return self._entry(name, "unit") or ""

    def term(self, variable: str, term: str) -> str:
        own = self.labels.get(variable, {}).get("terms", {}).get(term)
        default = DEFAULTS.get(variable, {}).get("terms", {}).get(term)
        return own or default or term.replace("_", " ")


@functools.lru_cache(maxsize=32)
def words_of(fcl_text: str) -> Words:
    """The words of a rule base's FCL (versions never change, so each text is read once)."""
    return Words(parse(fcl_text))
