"""Before / after of the analytic solver's ``solve`` in ONE process, interleaved (a noisy neighbour
then slows both alike): the ``analytic`` package of another revision is extracted (``git archive``)
into out/bench_ab/<commit>/ as package ``analytic_before`` and imported beside this tree's.

    .venv/bin/python benchmarks/bench_analytic_ab.py --against main [--repeats 1000]

Prints min / median (ms) of ``solve(method="fast")`` and ``solve()`` (newton) on the reference
model's Table 2 cases cycled (what ``python -m comparison bench`` reports as fast_solve_ms and
newton_solve_ms), the table evaluations per solve, and how far apart the two revisions' answers
are.  The first run against a revision compiles its kernels there (~30 s of CPU); later runs load them.
Numbers, never a test.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "assets" / "alexandru2022_2sr1ss"


def _extract(rev: str, into: Path) -> None:
    """The ``analytic`` package of ``rev`` as ``into/analytic_before`` (its absolute self-imports renamed)."""
    if (into / "analytic_before").is_dir():
        return
    into.mkdir(parents=True, exist_ok=True)
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "analytic"], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=tar, check=True)
    (into / "analytic").rename(into / "analytic_before")
    for p in (into / "analytic_before").rglob("*.py"):
        s = p.read_text()
        p.write_text(s.replace("from analytic.", "from analytic_before.").replace("import analytic.", "import analytic_before."))


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default="main", help="the revision to compare with (default: main)")
    ap.add_argument("--repeats", type=int, default=1000)
    a = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from comparison.model import load_model

    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", a.against], check=True, capture_output=True,
                         text=True).stdout.strip()
    where = ROOT / "out" / "bench_ab" / sha
    _extract(a.against, where)
    sys.path.insert(0, str(where))
    from analytic_before.equilibrium import AnalyticSolver as Before

    from analytic.equilibrium import AnalyticSolver as After

    m = load_model(MODEL)
    solvers = {a.against: Before(m), "this tree": After(m)}
    cases = [(np.asarray(r.left_n, float), np.asarray(r.right_n, float)) for r in m.reference_equilibria]
    for s in solvers.values():
        for left, right in cases:
            s.solve(left, right, method="fast")
            s.solve(left, right)
    times = {(k, meth): [] for k in solvers for meth in ("fast", "newton")}
    for i in range(a.repeats):
        left, right = cases[i % len(cases)]
        for meth in ("fast", "newton"):
            for k, s in solvers.items():
                t0 = time.perf_counter()
                s.solve(left, right, method=meth)
                times[k, meth].append(time.perf_counter() - t0)
    for (k, meth), v in times.items():
        v = np.array(v) * 1e3
        print(f"{meth:7s} {k:12s} min {v.min():.4f}  median {np.median(v):.4f} ms  (n={len(v)})")
    worst = {meth: 0.0 for meth in ("fast", "newton")}
    for left, right in cases:
        for meth in worst:
            ra, rb = (s.solve(left, right, method=meth) for s in solvers.values())
            worst[meth] = max(worst[meth], float(np.max(np.abs(ra.z - rb.z))))
        ev = [s.solve(left, right, method="fast").evaluations for s in solvers.values()]
        print(f"  case {left.tolist()} {right.tolist()}: table evaluations {ev[0]} -> {ev[1]}")
    print(f"largest |dZ_G| between the revisions: fast {worst['fast']:.2e} mm, newton {worst['newton']:.2e} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
