"""Sum a suite run's compile report: `python tests/compile_report.py DIR [N]`.

DIR is what LFG_TEST_COMPILE_REPORT named for the run (tests/conftest.py). Prints the
run's wall and compile seconds, the N tests that compile most, and the N functions whose
compiles cost most over all tests (a function compiled by many tests is one to share).
"""

import json
import sys
from collections import defaultdict
from pathlib import Path


def main(folder: str, top: int = 25) -> None:
    rows = [json.loads(line) for f in Path(folder).glob("*.jsonl") for line in f.open()]
    total = defaultdict(float)
    for r in rows:
        for k in ("wall", "trace", "lower", "compile", "cache_read"):
            total[k] += r.get(k, 0.0)
    print(f"{len(rows)} tests; " + ", ".join(f"{k} {v:.0f} s" for k, v in total.items()))
    print(f"\n{'wall':>7} {'compile':>8} {'trace+lower':>11}  test")
    for r in sorted(rows, key=lambda r: -r.get("compile", 0.0))[:top]:
        tl = r.get("trace", 0.0) + r.get("lower", 0.0)
        print(f"{r['wall']:7.1f} {r.get('compile', 0.0):8.1f} {tl:11.1f}  {r['test']}")
    funs: dict[str, list[float]] = defaultdict(lambda: [0.0, 0])
    for r in rows:
        for fun, s in r["by_fun"].items():
            funs[fun][0] += s
            funs[fun][1] += 1
    print(f"\n{'compile':>8} {'tests':>5}  function")
    for fun, (s, n) in sorted(funs.items(), key=lambda kv: -kv[1][0])[:top]:
        print(f"{s:8.1f} {n:5d}  {fun}")


if __name__ == "__main__":
    main(sys.argv[1], *(int(a) for a in sys.argv[2:]))
