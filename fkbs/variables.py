"""Input and output variables: a name, a range [minimum, maximum] and named terms."""

from __future__ import annotations

import math
from collections.abc import Sequence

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
        if not self.minimum < self.maximum:
            raise DefinitionError(
                f"variable {self.name!r}: range needs minimum < maximum "
                f"(got {self.minimum:g} .. {self.maximum:g})"
            )
        self.terms = list(terms)
        names = [t.name for t in self.terms]
        if not names:
            raise DefinitionError(f"variable {self.name!r} has no terms")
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

    `default` may be NaN (the result still says the output defaulted).
    """

    def __init__(self, name, minimum, maximum, terms, defuzzifier="centroid", default=math.nan):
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
        if self.is_sugeno and self.defuzzifier not in ("weighted_average", "weighted_sum"):
            raise DefinitionError(
                f"output {self.name!r} has Sugeno terms: its defuzzifier must be weighted_average "
                "or "
                f"weighted_sum, not {self.defuzzifier}"
            )
