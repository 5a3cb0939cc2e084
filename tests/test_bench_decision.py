"""bench_decision decides frames through the live pipeline before and after a long history and
prints what each decision cost: the figures a hospital reads to trust that a month of history
does not slow the ward's robots."""

import os
import re
import subprocess
import sys

from django.conf import settings


def test_the_benchmark_prints_each_phase_and_its_verdict_on_a_database_of_its_own(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "REDIS_URL")}
    env["RNA_DATA_DIR"] = str(tmp_path)
    run = subprocess.run(
        [sys.executable, "manage.py", "bench_decision", "--embedded"]
        + ["--earlier", "500", "--decisions", "10", "--warmup", "2"],
        cwd=settings.BASE_DIR,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    phases = re.findall(
        r"^(.+?)\s+10 decisions\s+median\s+([\d.]+) ms.*?(\d+) queries each$",
        run.stdout,
        flags=re.M,
    )
    assert [name.strip() for name, _, _ in phases] == [
        "start of a visit (empty history)",
        "start of a visit (beside the history)",
        "after 500 earlier decisions",
    ]
    assert all(float(ms) > 0 and 0 < int(queries) <= 9 for _, ms, queries in phases)
    assert re.search(
        r"Median after [\d,]+ decisions in the visit .*: (PASS|FAIL)$", run.stdout, re.M
    )
    # It used a database of its own: the data directory's own database was never made.
    assert not (tmp_path / "rna.sqlite3").exists()
