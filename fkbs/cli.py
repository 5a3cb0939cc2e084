"""`python -m fkbs` — evaluate, check, convert and bench rule bases.

Exit status: 0 ok; 1 `check` found warnings or errors in the rule base; 2 usage or file errors (the
message goes to stderr, without a traceback).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

from . import dump, load, load_all
from .defuzzifiers import DISCRETISATIONS
from .dialects import DIALECTS
from .errors import FKBSError, InputError
from .fcl import dumps_fcl_all
from .fis import dumps_fis


class _Usage(Exception):
    pass


def _jsonable(obj):
    if isinstance(obj, float):
        return None if math.isnan(obj) else obj
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    return obj


def _load(args):
    engine = load(args.file, dialect=args.dialect, block=args.block)
    if args.resolution is None and args.discretisation is None:
        return engine
    return engine.with_resolution(args.resolution, args.discretisation)


def _parse_sets(sets):
    values = {}
    for item in sets:
        name, sep, raw = item.partition("=")
        if not sep or not name:
            raise _Usage(f"--set expects NAME=VALUE, got {item!r}")
        try:
            values[name.strip()] = float(raw)
        except ValueError:
            raise _Usage(f"--set {name}: {raw!r} is not a number") from None
    return values


def _evaluate(args, out) -> int:
    engine = _load(args)
    if args.csv:
        if args.set:
            raise _Usage("use either --set or --csv, not both")
        return _evaluate_csv(engine, args, out)
    if args.out:
        raise _Usage("--out goes with --csv")
    result = engine.evaluate(_parse_sets(args.set), trace=args.trace)
    d = result.to_dict()
    if not args.trace:
        d = {k: d[k] for k in ("inputs", "outputs", "defaulted")}
    json.dump(_jsonable(d), out, indent=2)
    out.write("\n")
    return 0


def _evaluate_csv(engine, args, out) -> int:
    names = [v.name for v in engine.inputs]
    try:
        with open(args.csv, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            header = reader.fieldnames or []
            missing = [n for n in names if n not in header]
            if missing:
                raise InputError(
                    f"{args.csv}: missing column(s) {', '.join(missing)}; inputs are "
                    f"{', '.join(names)}"
                )
            cols: dict[str, list[float]] = {n: [] for n in names}
            for row in reader:
                for n in names:
                    try:
                        cols[n].append(float(row[n]))
                    except (TypeError, ValueError):
                        raise InputError(
                            f"{args.csv}: line {reader.line_num}: column {n!r} is not a number: "
                            f"{row[n]!r}"
                        ) from None
    except OSError as exc:
        raise InputError(f"cannot read {args.csv}: {exc.strerror or exc}") from None
    for n in names:
        bad = [i for i, v in enumerate(cols[n]) if v != v]
        if bad:
            raise InputError(f"{args.csv}: line {bad[0] + 2}: input {n!r} is NaN")
    result = engine.evaluate_batch(cols) if cols[names[0]] else {v.name: [] for v in engine.outputs}
    outputs = [v.name for v in engine.outputs]
    rows = [
        [repr(cols[n][i]) for n in names] + [repr(float(result[o][i])) for o in outputs]
        for i in range(len(cols[names[0]]))
    ]
    if args.out:
        with open(args.out, "w", newline="", encoding="utf-8") as fh:
            _write_csv(fh, names + outputs, rows)
    else:
        _write_csv(out, names + outputs, rows)
    return 0


def _write_csv(fh, header, rows) -> None:
    w = csv.writer(fh, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)


def _check(args, out) -> int:
    from .check import lint

    errors: list = []
    if args.block is None:
        engines = load_all(args.file, errors=errors, dialect=args.dialect)
    else:
        engines = {
            args.block: load(args.file, errors=errors, dialect=args.dialect, block=args.block)
        }
    status = 0
    for name, engine in engines.items():
        findings = lint(engine, errors)
        for f in findings:
            out.write(f"{f}\n")
        bad = [f for f in findings if f.level in ("error", "warning")]
        where = args.file if len(engines) == 1 else f"{args.file} [{name}]"
        out.write(
            f"{where}: {len(engine.rules)} rules, {len(bad)} problem(s), "
            f"{len(findings) - len(bad)} note(s)\n"
        )
        status = 1 if bad else status
        errors = []  # rules that did not parse are reported once, with the first block
    return status


def _convert(args, out) -> int:
    output = Path(args.output)
    to = args.to or "iec"
    if output.suffix.lower() == ".fcl" and args.block is None:
        engines = load_all(args.input, dialect=args.dialect)
        output.write_text(dumps_fcl_all(engines.values(), to), encoding="utf-8")
    else:
        engine = load(args.input, dialect=args.dialect, block=args.block)
        if output.suffix.lower() == ".fis":
            output.write_text(dumps_fis(engine, args.to or "matlab"), encoding="utf-8")
        else:
            dump(engine, output, dialect=to)
    out.write(f"wrote {args.output}\n")
    return 0


def _bench(args, out) -> int:
    from .bench import run

    run(
        baseline=args.baseline,
        tipper=args.tipper,
        sizes=tuple(args.sizes),
        compare=not args.no_compare,
        singles=args.singles,
        out=out,
    )
    return 0


def _reading(p) -> None:
    p.add_argument(
        "--dialect", choices=DIALECTS, help="read FCL as this dialect (default: tell from the text)"
    )
    p.add_argument("--block", metavar="NAME", help="the function block of a multi-block FCL file")


def _parser() -> argparse.ArgumentParser:
    root = Path(__file__).resolve().parent.parent / "rules"
    p = argparse.ArgumentParser(
        prog="python -m fkbs", description="RNA's fuzzy knowledge-based system"
    )
    sub = p.add_subparsers(dest="command", required=True)
    ev = sub.add_parser("evaluate", help="evaluate a rule base (.fcl, .fis or .fll)")
    ev.add_argument("file")
    _reading(ev)
    ev.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="an input value"
    )
    ev.add_argument(
        "--csv", metavar="INPUTS.csv", help="one input per row, columns named after inputs"
    )
    ev.add_argument("--out", metavar="OUT.csv", help="where --csv writes (default: stdout)")
    ev.add_argument(
        "--trace", action="store_true", help="also print memberships, rule strengths, sets"
    )
    ev.add_argument(
        "--resolution",
        type=int,
        metavar="N",
        help="defuzzify on N points (MATLAB's way unless --discretisation says otherwise)",
    )
    ev.add_argument(
        "--discretisation",
        choices=sorted(DISCRETISATIONS),
        help="integrate as that engine does, on --resolution points or the file's (default: exact)",
    )
    ch = sub.add_parser("check", help="lint a rule base, and say what its dialect decided")
    ch.add_argument("file")
    _reading(ch)
    cv = sub.add_parser("convert", help="convert between .fcl, .fis and .fll")
    cv.add_argument("input")
    cv.add_argument("output")
    cv.add_argument("--dialect", choices=DIALECTS, help="the dialect of an FCL input")
    cv.add_argument("--block", metavar="NAME", help="the function block to convert")
    cv.add_argument(
        "--to",
        choices=(*DIALECTS, "matlab"),
        help="the dialect to write (FCL: iec, jfuzzylogic, fuzzylite; .fis: matlab, fuzzylite)",
    )
    be = sub.add_parser("bench", help="time fkbs against scikit-fuzzy and pyfuzzylite")
    be.add_argument("--baseline", default=str(root / "rna_baseline.fcl"))
    be.add_argument("--tipper", default=str(root / "tipper.fis"))
    be.add_argument("--sizes", type=int, nargs="+", default=[10_000, 1_000_000], metavar="N")
    be.add_argument("--singles", type=int, default=20_000, metavar="N", help="fkbs single evals")
    be.add_argument("--no-compare", action="store_true", help="time fkbs only")
    return p


def main(argv=None, out=None) -> int:
    out = out or sys.stdout
    args = _parser().parse_args(argv)
    if getattr(args, "resolution", None) is not None and args.resolution < 2:
        sys.stderr.write("fkbs: error: --resolution must be at least 2\n")
        return 2
    handler = {"evaluate": _evaluate, "check": _check, "convert": _convert, "bench": _bench}[
        args.command
    ]
    try:
        return handler(args, out)
    except (FKBSError, _Usage, OSError) as exc:
        sys.stderr.write(f"fkbs: error: {exc}\n")
        return 2
