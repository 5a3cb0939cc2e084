"""The output surface: one output of a rule base over two of its inputs, the others held.

As MATLAB's Surface Viewer shows it, but computed by the engine's batch path in one call
(a 101 × 101 grid is one ``evaluate_batch`` of 10,201 rows), so every value is the engine's.
The difference view subtracts another version's surface on the same grid, so an expert sees
where a draft moves the robot's decisions.
"""

from dataclasses import dataclass

import numpy as np

from dashboard.workbench import drafts
from robot.knowledge import rule_bases

MAX_STEPS = 201


class SurfaceError(ValueError):
    """A surface that cannot be drawn; the message says which choice to change."""


@dataclass(frozen=True)
class Grid:
    output: str
    x: str
    y: str
    held: dict[str, float]
    steps: int = 101


def engine_of(spec: dict):
    return rule_bases.compile_rule_base(drafts.checked_fcl(spec)).engine


def _ranges(engine) -> dict[str, tuple[float, float]]:
    return {v.name: (v.minimum, v.maximum) for v in engine.inputs}


def check_grid(engine, grid: Grid) -> dict[str, np.ndarray]:
    """The batch inputs for the grid: x varies along columns, y along rows."""
    ranges = _ranges(engine)
    outputs = [v.name for v in engine.outputs]
    if grid.output not in outputs:
        raise SurfaceError(f"unknown output {grid.output!r}; choose one of {', '.join(outputs)}")
    for axis in (grid.x, grid.y):
        if axis not in ranges:
            raise SurfaceError(f"unknown input {axis!r}; choose one of {', '.join(ranges)}")
    if grid.x == grid.y:
        raise SurfaceError("choose two different inputs for the two axes")
    if not 2 <= grid.steps <= MAX_STEPS:
        raise SurfaceError(f"steps must be between 2 and {MAX_STEPS}")
    xs = np.linspace(*ranges[grid.x], grid.steps)
    ys = np.linspace(*ranges[grid.y], grid.steps)
    columns, rows = np.meshgrid(xs, ys)
    batch = {grid.x: columns.ravel(), grid.y: rows.ravel()}
    for name, (low, high) in ranges.items():
        if name not in batch:
            value = float(grid.held.get(name, (low + high) / 2))
            if not np.isfinite(value):
                raise SurfaceError(f"the value held for {name!r} must be a number")
            batch[name] = np.full(columns.size, min(high, max(low, value)))
    return batch


def values(engine, grid: Grid, batch: dict[str, np.ndarray]) -> np.ndarray:
    """The output over the grid as rows (y) × columns (x); NaN where no rule decides."""
    return engine.evaluate_batch(batch)[grid.output].reshape(grid.steps, grid.steps)


def threshold_for(output: str, facts: dict) -> float | None:
    """The ``on`` threshold of the behaviour this output proposes (call, record, smile)."""
    for behaviour, (name, _) in rule_bases.BEHAVIOUR_OUTPUTS.items():
        if name == output:
            return facts.get(f"{behaviour}.on")
    return None


def _json(array: np.ndarray) -> list[list[float | None]]:
    return [[None if not np.isfinite(v) else round(float(v), 6) for v in row] for row in array]


def surface(spec: dict, grid: Grid, facts: dict, minus: dict | None = None) -> dict:
    """The draft's surface, or with ``minus`` (another rule base's spec) the difference."""
    engine = engine_of(spec)
    batch = check_grid(engine, grid)
    z = values(engine, grid, batch)
    if minus is not None:
        other = engine_of(minus)
        if _ranges(other) != _ranges(engine) or grid.output not in [v.name for v in other.outputs]:
            raise SurfaceError(
                "the two rule bases differ in their inputs or outputs: no difference to draw"
            )
        z = z - values(other, grid, batch)
    held = {
        name: float(column[0]) for name, column in batch.items() if name not in (grid.x, grid.y)
    }
    return {
        "output": grid.output,
        "x": {"name": grid.x, "values": batch[grid.x][: grid.steps].round(6).tolist()},
        "y": {"name": grid.y, "values": batch[grid.y][:: grid.steps].round(6).tolist()},
        "held": held,
        "z": _json(z),
        "difference": minus is not None,
        "threshold": None if minus is not None else threshold_for(grid.output, facts),
    }
