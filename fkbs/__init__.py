"""fkbs — RNA's fuzzy knowledge-based system, as a plain Python + numpy library (no Django).

Build an engine from a file or in code, then evaluate it as often as you like::

    import fkbs

    engine = fkbs.load("rules/rna_baseline.fcl")          # .fcl, .fis or .fll
    result = engine.evaluate({"emotion": -0.7, "sound": 40, "head": 25}, trace=True)
    result.outputs        # {"nurse_call": 0.81..., "record": ..., "expression": ...}
    result.defaulted      # outputs no rule concluded on (they hold their variable's default)
    result.memberships    # input -> term -> degree          (trace=True)
    result.strengths      # firing strength of each rule     (trace=True)
    result.aggregated     # output -> (x, y) aggregated set  (trace=True)

    batch = engine.evaluate_batch({"emotion": e, "sound": s, "head": h})   # dict of arrays
    batch["nurse_call"], batch.defaulted["nurse_call"]

In code::

    from fkbs import Engine, InputVariable, OutputVariable, Trapezoid, Triangle

    emotion = InputVariable("emotion", -1, 1, [Trapezoid("negative", -1, -1, -0.6, 0), ...])
    engine = Engine([emotion, ...], [nurse_call, ...], ["IF emotion IS negative THEN nurse_call IS
    yes"])

Files: `load(path, dialect=..., block=...)`, `load_all(path)` (every FCL function block),
`loads_fcl(text)` / `dumps_fcl(engine, dialect)` (IEC 61131-7, jFuzzyLogic or fuzzylite FCL; see
`fkbs.dialects`), `loads_fll(text)` / `dumps_fll(engine)`, `loads_fis(text)` /
`dumps_fis(engine, dialect)` (MATLAB's or fuzzylite's), `dump(engine, path)`. Lint:
`fkbs.check.lint(engine)`. CLI: `python -m fkbs evaluate|check|convert|bench`.

Semantics in brief: Mamdani or Takagi-Sugeno; inputs are clipped to their range; NaN, missing or
unknown inputs raise `InputError`; an output no rule concludes on takes its `default` and is listed
in `defaulted` (never an exception). Centroid, bisector and the maxima defuzzifiers are exact for
piecewise-linear output terms with min/product implication and max/sum aggregation; otherwise on a
fine grid; `resolution=N` and `discretisation="matlab" | "fuzzylite" | "fuzzylite6" |
"jfuzzylogic"` reproduce those engines' integration instead.
Errors are `FKBSError` subclasses: `RuleSyntaxError` (line, column, valid names),
`TermParameterError`, `FileFormatError` (line), `DefinitionError`, `InputError`, `ExportError`. See
fkbs/README.md.
"""

from __future__ import annotations

from pathlib import Path

from .engine import BatchResult, Engine, Result
from .errors import (
    DefinitionError,
    ExportError,
    FileFormatError,
    FKBSError,
    InputError,
    RuleSyntaxError,
    TermParameterError,
)
from .fcl import dumps_fcl, dumps_fcl_all, loads_fcl, loads_fcl_all
from .fis import dumps_fis, loads_fis
from .fll import dumps_fll, loads_fll
from .rules import Rule, parse_rule
from .terms import (
    Arc,
    Bell,
    Binary,
    Concave,
    Constant,
    Cosine,
    DSigmoid,
    DSigmoidPositive,
    Function,
    Gauss2,
    Gaussian,
    Linear,
    PiecewiseLinear,
    PiShape,
    PSigmoid,
    Ramp,
    Rectangle,
    SemiEllipse,
    Sigmoid,
    Singleton,
    Spike,
    SShape,
    Term,
    Trapezoid,
    Triangle,
    ZShape,
)
from .variables import InputVariable, OutputVariable

FORMATS = (".fcl", ".fis", ".fll")


def _format(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise FileFormatError(
            f"unknown file type {path.suffix!r}: use .fcl, .fis or .fll", 0, str(path)
        )
    return suffix


def _text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise FileFormatError(f"cannot read file: {exc.strerror or exc}", 0, str(path)) from None
    except UnicodeDecodeError:
        raise FileFormatError("file is not UTF-8 text", 0, str(path)) from None


def load(
    path: str | Path,
    *,
    errors: list | None = None,
    dialect: str | None = None,
    block: str | None = None,
) -> Engine:
    """Load an engine from a `.fcl`, `.fis` or `.fll` file.

    An FCL file is read in `dialect` ("iec", "jfuzzylogic" or "fuzzylite"), or in the one its text
    shows when None; one with several function blocks needs `block` (or `load_all`).
    """
    path = Path(path)
    suffix = _format(path)
    text = _text(path)
    if suffix == ".fcl":
        return loads_fcl(text, path=str(path), errors=errors, dialect=dialect, block=block)
    loader = loads_fis if suffix == ".fis" else loads_fll
    return loader(text, path=str(path), errors=errors)


def load_all(
    path: str | Path, *, errors: list | None = None, dialect: str | None = None
) -> dict[str, Engine]:
    """Every engine in a file, by name: each function block of an FCL file, in file order."""
    path = Path(path)
    if _format(path) == ".fcl":
        return loads_fcl_all(_text(path), path=str(path), errors=errors, dialect=dialect)
    engine = load(path, errors=errors)
    return {engine.name: engine}


def dump(engine: Engine, path: str | Path, *, dialect: str = "iec") -> None:
    """Write `engine` to a `.fcl` (in `dialect`), `.fis` or `.fll` file, chosen by the suffix."""
    path = Path(path)
    suffix = _format(path)
    if suffix == ".fcl":
        text = dumps_fcl(engine, dialect)
    else:
        text = dumps_fis(engine) if suffix == ".fis" else dumps_fll(engine)
    path.write_text(text, encoding="utf-8")


__all__ = [
    "Arc",
    "BatchResult",
    "Bell",
    "Binary",
    "Concave",
    "Constant",
    "Cosine",
    "DSigmoid",
    "DSigmoidPositive",
    "DefinitionError",
    "Engine",
    "ExportError",
    "FKBSError",
    "FileFormatError",
    "Function",
    "Gauss2",
    "Gaussian",
    "InputError",
    "InputVariable",
    "Linear",
    "OutputVariable",
    "PSigmoid",
    "PiShape",
    "PiecewiseLinear",
    "Ramp",
    "Rectangle",
    "Result",
    "Rule",
    "RuleSyntaxError",
    "SShape",
    "SemiEllipse",
    "Sigmoid",
    "Singleton",
    "Spike",
    "Term",
    "TermParameterError",
    "Trapezoid",
    "Triangle",
    "ZShape",
    "dump",
    "dumps_fcl",
    "dumps_fcl_all",
    "dumps_fis",
    "dumps_fll",
    "load",
    "load_all",
    "loads_fcl",
    "loads_fcl_all",
    "loads_fis",
    "loads_fll",
    "parse_rule",
]
