"""`python -m fkbs bench`: fkbs against scikit-fuzzy and pyfuzzylite, same systems, same run.

scikit-fuzzy and pyfuzzylite are optional and imported only here, lazily. Their "batch" columns are
a loop of single evaluations on a reused simulation (neither library evaluates arrays of inputs in
these versions), measured on fewer samples than fkbs, as the table says; per-evaluation figures are
comparable.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np

from . import load
from .engine import CHUNK, Engine
from .rules import And, Not, Proposition

SK_SINGLE = 200
SK_BATCH = 1_000
FL_SINGLE = 200
FL_BATCH = 500
FKBS_SINGLE = 20_000


# ---------------------------------------------------------------------------------------
# scikit-fuzzy
def _sk_mf(fuzz, t, x):
    p = t.params
    makers = {
        "triangle": lambda: fuzz.trimf(x, list(p)),
        "trapezoid": lambda: fuzz.trapmf(x, list(p)),
        "gaussian": lambda: fuzz.gaussmf(x, p[0], p[1]),
        "gauss2": lambda: fuzz.gauss2mf(x, *p),
        "bell": lambda: fuzz.gbellmf(x, *p),
        "sigmoid": lambda: fuzz.sigmf(x, p[1], p[0]),
        "psigmoid": lambda: fuzz.psigmf(x, p[1], p[0], p[3], p[2]),
        "sshape": lambda: fuzz.smf(x, *p),
        "zshape": lambda: fuzz.zmf(x, *p),
        "pishape": lambda: fuzz.pimf(x, *p),
    }
    return makers[t.kind]() if t.kind in makers else t.membership(x)


def to_skfuzzy(engine: Engine, input_points: int = 101, output_points: int = 101):
    """An equivalent scikit-fuzzy ControlSystemSimulation (Mamdani, min/max, no hedges)."""
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    if engine.kind != "mamdani" or (engine.conjunction.name, engine.disjunction.name) != (
        "min",
        "max",
    ):
        raise ValueError("to_skfuzzy supports Mamdani engines with min/max operators")
    ants, cons = {}, {}
    for v in engine.inputs:
        a = ctrl.Antecedent(np.linspace(v.minimum, v.maximum, input_points), v.name)
        for t in v.terms:
            a[t.name] = _sk_mf(fuzz, t, a.universe)
        ants[v.name] = a
    for o in engine.outputs:
        c = ctrl.Consequent(np.linspace(o.minimum, o.maximum, output_points), o.name, o.defuzzifier)
        for t in o.terms:
            c[t.name] = _sk_mf(fuzz, t, c.universe)
        cons[o.name] = c

    def expr(node):
        if isinstance(node, Proposition):
            if node.hedges not in ((), ("not",)):
                raise ValueError("scikit-fuzzy has no hedges")
            e = ants[node.variable][node.term]
            return ~e if node.hedges else e
        if isinstance(node, Not):
            return ~expr(node.operand)
        items = [expr(o) for o in node.operands]
        acc = items[0]
        for it in items[1:]:
            acc = (acc & it) if isinstance(node, And) else (acc | it)
        return acc

    rules = [
        ctrl.Rule(expr(r.antecedent), [cons[c.variable][c.term] % r.weight for c in r.consequents])
        if r.weight != 1.0
        else ctrl.Rule(expr(r.antecedent), [cons[c.variable][c.term] for c in r.consequents])
        for r in engine.rules
    ]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def skfuzzy_evaluate(sim, engine: Engine, values: dict) -> dict:
    for k, v in values.items():
        sim.input[k] = v
    sim.compute()
    return {o.name: float(sim.output[o.name]) for o in engine.outputs}


# ---------------------------------------------------------------------------------------
# pyfuzzylite
def to_pyfuzzylite(engine: Engine, resolution: int = 100):
    import fuzzylite as fl

    def term(t):
        p = t.params
        kinds = {
            "triangle": lambda: fl.Triangle(t.name, *p),
            "trapezoid": lambda: fl.Trapezoid(t.name, *p),
            "gaussian": lambda: fl.Gaussian(t.name, p[0], p[1]),
            "bell": lambda: fl.Bell(t.name, p[2], p[0], p[1]),
            "rectangle": lambda: fl.Rectangle(t.name, *p),
            "sigmoid": lambda: fl.Sigmoid(t.name, p[1], p[0]),
            "constant": lambda: fl.Constant(t.name, p[0]),
        }
        if t.kind not in kinds:
            raise ValueError(f"to_pyfuzzylite does not map {t.kind} terms")
        return kinds[t.kind]()

    e = fl.Engine(name=engine.name)
    e.input_variables = [
        fl.InputVariable(
            name=v.name,
            minimum=v.minimum,
            maximum=v.maximum,
            lock_range=True,
            terms=[term(t) for t in v.terms],
        )
        for v in engine.inputs
    ]
    norms = {
        "min": fl.Minimum,
        "prod": fl.AlgebraicProduct,
        "max": fl.Maximum,
        "probabilistic_sum": fl.AlgebraicSum,
    }
    defuzz = {
        "centroid": lambda: fl.Centroid(resolution),
        "bisector": lambda: fl.Bisector(resolution),
    }
    e.output_variables = [
        fl.OutputVariable(
            name=v.name,
            minimum=v.minimum,
            maximum=v.maximum,
            default_value=v.default,
            aggregation=norms[engine.aggregation.name](),
            defuzzifier=defuzz[v.defuzzifier](),
            terms=[term(t) for t in v.terms],
        )
        for v in engine.outputs
    ]

    def text(node):
        if isinstance(node, Proposition):
            # `x is any` has no term, as in the FLL writer
            return " ".join(
                [node.variable, "is", *node.hedges, *([node.term] if node.term else [])]
            )
        if isinstance(node, Not):
            raise ValueError("pyfuzzylite has no NOT over a compound antecedent")
        word = " and " if isinstance(node, And) else " or "
        return "(" + word.join(text(o) for o in node.operands) + ")"

    block = fl.RuleBlock(
        name="rules",
        conjunction=norms[engine.conjunction.name](),
        disjunction=norms[engine.disjunction.name](),
        implication=norms[engine.implication.name](),
        activation=fl.General(),
    )
    e.rule_blocks = [block]
    for r in engine.rules:
        cons = " and ".join(f"{c.variable} is {c.term}" for c in r.consequents)
        w = f" with {r.weight!r}" if r.weight != 1.0 else ""
        ante = text(r.antecedent)
        block.rules.append(fl.Rule.create(f"if {ante} then {cons}{w}", e))
    return e


def pyfuzzylite_vectorised() -> bool:
    """pyfuzzylite 8 evaluates numpy arrays of inputs; 7.x only scalars."""
    import fuzzylite as fl

    version = getattr(fl, "__version__", None) or fl.library.version
    return int(str(version).split(".")[0]) >= 8


def pyfuzzylite_batch(fe, engine: Engine, batch: dict) -> dict:
    for k, v in batch.items():
        fe.input_variable(k).value = v
    fe.process()
    return {o.name: fe.output_variable(o.name).value for o in engine.outputs}


def pyfuzzylite_evaluate(fe, engine: Engine, values: dict) -> dict:
    for k, v in values.items():
        fe.input_variable(k).value = v
    fe.process()
    return {o.name: fe.output_variable(o.name).value for o in engine.outputs}


# ---------------------------------------------------------------------------------------------- run
def _inputs(engine: Engine, n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {v.name: rng.uniform(v.minimum, v.maximum, n) for v in engine.inputs}


def _rows(batch: dict[str, np.ndarray]) -> list[dict[str, float]]:
    names = list(batch)
    return [
        dict(zip(names, vals, strict=True))
        for vals in zip(*(batch[n].tolist() for n in names), strict=True)
    ]


def _time_each(fn: Callable[[dict], object], rows) -> float:
    t0 = time.perf_counter()
    for r in rows:
        fn(r)
    return (time.perf_counter() - t0) / len(rows)


def _best(fn, repeat=3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _fmt_t(seconds: float) -> str:
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} us"
    if seconds < 1:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds:.2f} s"


def run(
    baseline: str,
    tipper: str,
    sizes=(10_000, 1_000_000),
    compare: bool = True,
    singles: int = FKBS_SINGLE,
    out=sys.stdout,
):
    """Print the comparison table; returns its rows."""
    systems = [("baseline", load(baseline)), ("tipper", load(tipper))]
    header = ["system", "library", "single eval", "single evals/s"]
    header += [f"batch {n:,}: evals/s" for n in sizes] + ["measured on"]
    table = []
    for label, engine in systems:
        rows = _rows(_inputs(engine, singles, 1))
        t_single = min(_time_each(engine.evaluate, rows) for _ in range(3))
        rates = []
        for n in sizes:
            b = _inputs(engine, n, 2)
            run_batch = engine.evaluate_batch
            rates.append(n / _best(lambda b=b, f=run_batch: f(b), 3 if n <= 100_000 else 1))
        table.append(
            [label, "fkbs (exact centroid)", _fmt_t(t_single), f"{1 / t_single:,.0f}"]
            + [f"{r:,.0f}" for r in rates]
            + [f"{singles:,} single evals, best of 3; batches as stated"]
        )
        if not compare:
            continue
        for lib, build, evaluate, n_single, n_loop, note in (
            (
                "scikit-fuzzy",
                to_skfuzzy,
                skfuzzy_evaluate,
                SK_SINGLE,
                SK_BATCH,
                "101-point universes",
            ),
            (
                "pyfuzzylite",
                to_pyfuzzylite,
                pyfuzzylite_evaluate,
                FL_SINGLE,
                FL_BATCH,
                "resolution 100",
            ),
        ):
            try:
                sim = build(engine)
            except ImportError:
                table.append([label, lib, "not installed", ""] + [""] * len(sizes) + [""])
                continue
            except ValueError as exc:
                table.append([label, lib, f"n/a ({exc})", ""] + [""] * len(sizes) + [""])
                continue

            def fn(r, sim=sim, e=engine, ev=evaluate):
                return ev(sim, e, r)

            single = _time_each(fn, rows[:n_single])
            if lib == "pyfuzzylite" and pyfuzzylite_vectorised():
                b = _inputs(engine, sizes[0], 3)
                loop = _best(lambda b=b, sim=sim, e=engine: pyfuzzylite_batch(sim, e, b), 1)
                loop /= sizes[0]
                note = f"{note}; batch = arrays of {sizes[0]:,} (pyfuzzylite 8)"
                n_loop = 0
            else:
                loop = _time_each(fn, _rows(_inputs(engine, n_loop, 3)))
            batch_cells = [
                f"{1 / loop:,.0f} (fkbs {r * loop:,.0f}x)" if i == 0 else "not run (too slow)"
                for i, r in enumerate(rates)
            ]
            table.append(
                [
                    label,
                    lib,
                    f"{_fmt_t(single)} (fkbs {single / t_single:,.0f}x)",
                    f"{1 / single:,.0f}",
                ]
                + batch_cells
                + [
                    f"{n_single} single evals; "
                    + (f"batch = a loop of {n_loop:,}; " if n_loop else "")
                    + note
                ]
            )
    widths = [max(len(str(r[i])) for r in [header, *table]) for i in range(len(header))]
    line = " | ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))
    out.write(line + "\n" + "-|-".join("-" * w for w in widths) + "\n")
    for r in table:
        out.write(" | ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)) + "\n")
    out.write(
        "(fkbs Nx) = how many times faster fkbs is, against fkbs's first batch size for batches.\n"
        "scikit-fuzzy 0.5 and pyfuzzylite 7 cannot evaluate arrays: their batch figure is a loop\n"
        "of single evaluations on one reused simulation. fkbs batches run in chunks of "
        f"{CHUNK:,} rows.\n"
    )
    return table
