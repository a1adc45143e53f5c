"""The one entry point for benchmarks.

    python benchmarks/run.py            # a table
    python benchmarks/run.py --json     # one JSON object: metric name -> number
    python benchmarks/run.py --only stub_rtf ekf_cycles_per_s

Each ``benchmarks/bench_*.py`` module exposes ``METRICS``, a mapping of metric names to functions that
measure and return one number (a ratio or a rate measured in this run). Benchmarks pin BLAS to one thread
so that "per core" means one core.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

HERE = Path(__file__).resolve().parent


def discover() -> dict:
    metrics = {}
    for path in sorted(HERE.glob("bench_*.py")):
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        assert spec.loader is not None
        spec.loader.exec_module(module)
        metrics.update(getattr(module, "METRICS", {}))
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--only", nargs="+", metavar="METRIC", help="run just these metrics")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE.parent))
    metrics = discover()
    if args.only:
        unknown = sorted(set(args.only) - set(metrics))
        if unknown:
            print(f"unknown metric(s): {', '.join(unknown)}; known: {', '.join(sorted(metrics))}",
                  file=sys.stderr)
            return 2
        metrics = {k: metrics[k] for k in args.only}
    results = {}
    for name, fn in metrics.items():
        results[name] = float(fn())
        if not args.json:
            print(f"{name:32s} {results[name]:14.3f}", flush=True)
    if args.json:
        print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
