"""Errors raised by fkbs. Every one is an `FKBSError`, so callers can catch a single class."""

from __future__ import annotations


class FKBSError(Exception):
    """Base class of every error raised by fkbs."""


class TermParameterError(FKBSError, ValueError):
    """A membership function was given parameters it cannot work with (e.g. a triangle with a >
    b)."""


class DefinitionError(FKBSError, ValueError):
    """An engine definition is inconsistent (duplicate names, unknown operator, bad range...)."""


class InputError(FKBSError, ValueError):
    """Inputs given to `Engine.evaluate` are missing, unknown or NaN."""


class RuleSyntaxError(FKBSError, ValueError):
    """A rule could not be parsed or refers to an unknown variable or term.

    `line` and `column` are 1-based; `valid` lists the names that would have been accepted at that
    position (variables, terms or keywords), closest matches first.
    """

    def __init__(self, message: str, line: int, column: int, valid: list[str] | None = None):
        self.reason = message
        self.line = line
        self.column = column
        self.valid = list(valid or [])
        text = f"line {line}, column {column}: {message}"
        if self.valid:
            text += "; valid names: " + ", ".join(self.valid)
        super().__init__(text)


class FileFormatError(FKBSError, ValueError):
    """An FCL or FIS file is malformed; `line` is the 1-based line of the problem (0 if unknown)."""

    def __init__(self, message: str, line: int = 0, path: str | None = None):
        self.reason = message
        self.line = line
        self.path = path
        where = f"{path}:" if path else ""
        where += f"line {line}: " if line else (" " if path else "")
        super().__init__(f"{where}{message}")


class ExportError(FKBSError, ValueError):
    """An engine uses a feature that the target file format cannot express."""
