"""Input and output variables: a name, a range [minimum, maximum] and named terms.

A variable may have no terms: jFuzzyLogic and fuzzylite files declare inputs that only a linear or
function term reads, and outputs that always answer their default. A range may be empty (minimum
== maximum), as fuzzylite allows: an input then always reads that value, and a Mamdani output has
nothing to integrate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from . import norms as _norms
from .errors import DefinitionError
from .terms import Term

DEFUZZIFIERS = ("centroid", "bisector", "mom", "som", "lom", "weighted_average", "weighted_sum")


class Variable:
    def __init__(self, name: str, minimum: float, maximum: float, terms: Sequence[Term]):
        self.name = str(name)
        if not self.name.isidentifier():
            raise DefinitionError(f"variable name {self.name!r} must be an identifier")
        self.minimum = float(minimum)
        self.maximum = float(maximum)
        if not (math.isfinite(self.minimum) and math.isfinite(self.maximum)):
            raise DefinitionError(f"variable {self.name!r}: range must be finite")
        self.terms = list(terms)
        if not self.minimum <= self.maximum:
            raise DefinitionError(
                f"variable {self.name!r}: range needs minimum <= maximum "
                f"(got {self.minimum:g} .. {self.maximum:g})"
            )
        names = [t.name for t in self.terms]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise DefinitionError(
                f"variable {self.name!r}: duplicate term(s) {', '.join(sorted(dup))}"
            )
        for n in names:
            if not n.isidentifier():
                raise DefinitionError(
                    f"variable {self.name!r}: term name {n!r} must be an identifier"
                )

    @property
    def range(self) -> tuple[float, float]:
        return (self.minimum, self.maximum)

    def term(self, name: str) -> Term:
        for t in self.terms:
            if t.name == name:
                return t
        raise KeyError(name)

    def term_names(self) -> list[str]:
        return [t.name for t in self.terms]

    def __repr__(self):
        cls = type(self).__name__
        return f"{cls}({self.name!r}, {self.minimum!r}, {self.maximum!r}, {self.terms!r})"


class InputVariable(Variable):
    """An input; values outside [minimum, maximum] are clipped to the range before fuzzification."""

    def __init__(self, name, minimum, maximum, terms):
        super().__init__(name, minimum, maximum, terms)
        for t in self.terms:
            if t.sugeno:
                raise DefinitionError(
                    f"input {self.name!r}: term {t.name!r} is a Sugeno {t.kind} term (outputs only)"
                )


class OutputVariable(Variable):
    """An output with its defuzzifier and the `default` reported when no rule concludes on it.

    `default` may be NaN (the result still says the output defaulted). The keyword-only settings
    carry what fuzzylite and jFuzzyLogic put on an output:

    * `aggregation` — this output's own accumulation norm (None: the engine's). On a weighted
      output it also accumulates the activations of each position (terms with the same definition
      share one) before weighting them, as fuzzylite 7+ and jFuzzyLogic's COGS do; without it
      every rule weighs on its own.
    * `tsukamoto` — a weighted output whose terms are monotonic takes, for each activation w, the
      x where the term reaches w (fuzzylite's Tsukamoto), instead of the term's centroid.
    * `lock_previous` — in a batch, a row where the output would default (or is NaN) keeps the
      previous row's value, as fuzzylite's `lock-previous` and jFuzzyLogic's `DEFAULT := NC` do
      over a series of evaluations. A single evaluation has no previous row.
    * `lock_range` — the value is clipped to [minimum, maximum].
    * `resolution` — the number of points the file asks an integrating engine to use; it applies
      only under a discretisation (`Engine(discretisation=...)`), never to exact integration.
    """

    def __init__(
        self,
        name,
        minimum,
        maximum,
        terms,
        defuzzifier="centroid",
        default=math.nan,
        *,
        aggregation: str | None = None,
        tsukamoto: bool = False,
        lock_previous: bool = False,
        lock_range: bool = False,
        resolution: int | None = None,
    ):
        super().__init__(name, minimum, maximum, terms)
        self.defuzzifier = str(defuzzifier).lower()
        if self.defuzzifier not in DEFUZZIFIERS:
            raise DefinitionError(
                f"output {self.name!r}: unknown defuzzifier {defuzzifier!r}; valid: "
                f"{', '.join(DEFUZZIFIERS)}"
            )
        self.default = float(default)
        kinds = {t.sugeno or t.kind == "singleton" for t in self.terms}
        if len(kinds) > 1:
            raise DefinitionError(
                f"output {self.name!r} mixes Sugeno (constant/linear/singleton) and Mamdani terms"
            )
        self.is_sugeno = kinds == {True}
        weighted = self.defuzzifier in ("weighted_average", "weighted_sum")
        if self.is_sugeno and not weighted:
            raise DefinitionError(
                f"output {self.name!r} has Sugeno terms: its defuzzifier must be weighted_average "
                "or "
                f"weighted_sum, not {self.defuzzifier}"
            )
        self.aggregation = (
            None
            if aggregation is None
            else _norms.get(getattr(aggregation, "name", aggregation), "s", "aggregation")
        )
        self.tsukamoto = bool(tsukamoto)
        if self.tsukamoto:
            flat = [t.name for t in self.terms if not t.monotonic]
            if not weighted or flat:
                raise DefinitionError(
                    f"output {self.name!r}: Tsukamoto needs a weighted defuzzifier and monotonic "
                    f"terms (ramp, sigmoid, sshape, zshape, concave, arc)"
                    + (f"; not monotonic: {', '.join(flat)}" if flat else "")
                )
        self.lock_previous = bool(lock_previous)
        self.lock_range = bool(lock_range)
        if resolution is not None and int(resolution) < 2:
            raise DefinitionError(f"output {self.name!r}: resolution must be at least 2 points")
        self.resolution = None if resolution is None else int(resolution)

    @property
    def weighted(self) -> bool:
        return self.defuzzifier in ("weighted_average", "weighted_sum")
