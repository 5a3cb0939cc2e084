"""Tools around the product, never on its runtime path: the simulated robot and its scenarios,
the benchmarks, and the internals of the perception training commands."""
