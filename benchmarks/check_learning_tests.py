"""Do the default suite's learning tests hold on any CPU? Every case of ``tests/learning_cases.py`` on ten seeds.

Float results differ between CPUs and act like another seed, so a learning test's criterion must hold on 10 of
10 seeds, not only on the one the test runs (the recipe's default). Each run is the case's recipe as a command
with ``--seed S``; the figure the test bounds and whether it holds are printed per seed, with the worst figure
against the bound. Results are appended to ``docs/study_learning_tests.jsonl`` as they finish; a (case, seed)
already there is not run again (a killed check resumes; ``--fresh`` starts over).

    python benchmarks/check_learning_tests.py                       # every case, seeds 100-109
    python benchmarks/check_learning_tests.py --cases a2c_pendulum_improves --seeds 0 1 2
    python benchmarks/check_learning_tests.py --report              # the table of the stored results
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _load_cases() -> dict:
    """``tests/learning_cases.py``'s cases, loaded by path (the tests are not an installed package)."""
    spec = importlib.util.spec_from_file_location("learning_cases", ROOT / "tests" / "learning_cases.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["learning_cases"] = module  # the dataclass resolves its annotations through it
    spec.loader.exec_module(module)
    return module.CASES


CASES = _load_cases()

RESULTS = ROOT / "docs" / "study_learning_tests.jsonl"


def run_case(name: str, seed: int, work: Path) -> dict:
    case = CASES[name]
    out = work / f"{name}_seed{seed}"
    cmd = [sys.executable, str(ROOT / "recipes" / f"{case.recipe}.py"), *case.argv, *case.extra]
    cmd += ["--seed", str(seed), "--out", str(out), "--overwrite"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if proc.returncode != 0:
        return {"case": name, "seed": seed, "figure": None, "holds": False, "error": proc.stderr.strip()[-300:]}
    figure = float(case.figure(json.loads((out / "summary.json").read_text())))
    return {"case": name, "seed": seed, "figure": figure, "holds": bool(case.holds(figure))}


def stored() -> list[dict]:
    return [json.loads(line) for line in RESULTS.read_text().splitlines() if line.strip()] if RESULTS.exists() else []


def _fmt(x: float | None) -> str:
    return "error" if x is None else "inf" if math.isinf(x) else f"{x:.4g}"


def report(rows: list[dict], cases: list[str]) -> str:
    lines = ["| case | criterion | seeds | holds | figures (by seed) |", "|---|---|---|---|---|"]
    for name in cases:
        mine = sorted((r for r in rows if r["case"] == name), key=lambda r: r["seed"])
        if not mine:
            continue
        figs = ", ".join(f"{r['seed']}: {_fmt(r['figure'])}" for r in mine)
        held = sum(r["figure"] is not None and CASES[name].holds(r["figure"]) for r in mine)  # today's criterion
        lines.append(f"| {name} | {CASES[name].what} | {len(mine)} | **{held}/{len(mine)}** | {figs} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    parser.add_argument("--seeds", nargs="*", type=int, default=list(range(100, 110)))
    parser.add_argument("--report", action="store_true", help="print the stored results only")
    parser.add_argument("--fresh", action="store_true", help="forget the stored results of these cases")
    args = parser.parse_args()
    rows = stored()
    if args.fresh:
        rows = [r for r in rows if r["case"] not in args.cases]
        RESULTS.write_text("".join(json.dumps(r) + "\n" for r in rows))
    if not args.report:
        done = {(r["case"], r["seed"]) for r in rows}
        with tempfile.TemporaryDirectory() as work:
            for name in args.cases:
                for seed in args.seeds:
                    if (name, seed) in done:
                        continue
                    row = run_case(name, seed, Path(work))
                    rows.append(row)
                    with RESULTS.open("a") as f:
                        f.write(json.dumps(row) + "\n")
                    print(f"{name} seed {seed}: {row['figure']} {'holds' if row['holds'] else 'FAILS'}", flush=True)
    print(report(rows, args.cases))


if __name__ == "__main__":
    main()
