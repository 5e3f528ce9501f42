"""python3 -m twomr.sweep SWEEP.json [--scheduler ADDR] [--out results.csv] [--runs-per-task N]

Runs the sweep of SWEEP.json (docs/python.md "Sweeps") with a progress bar on stderr and writes
its table as CSV to --out, or to standard output without it. Without --scheduler it starts a Dask
LocalCluster on this machine; --scheduler tcp://host:8786 runs on that cluster, --scheduler serial
in this process. Exit status: 0 when it ran (failed runs are rows with their error; the count is
printed on stderr), 2 for a bad spec or command line.
"""

import argparse
import json
import sys

from . import SweepSpecError, run


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m twomr.sweep",
                                     description="Run a twomr sweep (a grid or Monte Carlo over a scenario) on Dask.")
    parser.add_argument("sweep", metavar="SWEEP.json", help="the sweep spec: {scenario, grid} or "
                        "{scenario, samples, seed, random}")
    parser.add_argument("--scheduler", metavar="ADDR", default=None,
                        help="a Dask scheduler such as tcp://host:8786, or 'serial' (default: a LocalCluster here)")
    parser.add_argument("--out", metavar="results.csv", default=None, help="CSV file to write (default: stdout)")
    parser.add_argument("--runs-per-task", metavar="N", type=int, default=None,
                        help="runs per Dask task (default: chosen from a measurement of the per-task overhead)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    args = parser.parse_args(argv)
    try:
        with open(args.sweep, encoding="utf-8") as f:
            spec = json.load(f)
    except (OSError, ValueError) as e:
        print(f"twomr.sweep: cannot read {args.sweep}: {e}", file=sys.stderr)
        return 2
    stats = {}
    try:
        frame = run(spec, scheduler=args.scheduler, runs_per_task=args.runs_per_task,
                    progress=not args.no_progress, stats=stats)
    except SweepSpecError as e:
        print(f"twomr.sweep: {args.sweep}: {e}", file=sys.stderr)
        return 2
    if args.out:
        frame.to_csv(args.out, index=False)
    else:
        frame.to_csv(sys.stdout, index=False)
    failed = frame.loc[frame["error"].notna(), "run"].nunique()
    runs = frame["run"].nunique()
    detail = f", {stats['tasks']} tasks of {stats['runs_per_task']} runs on {stats['workers']} workers" if stats else ""
    print(f"twomr.sweep: {runs} runs{detail}, {failed} failed" + (f", written to {args.out}" if args.out else ""),
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
