"""Cost of `make run`'s global design search, beside the local search it replaced.

Runs the `make run` street design (`python -m jaxhump.design.demo`: 30 km/h street,
round-top humps, small car, mid-size car and van) in fresh processes, alternating:

- global (the default): 48 designs screened over the box, 8 starts of 40 Adam steps;
- local: `--starts 1 --screen 0`, one search of 40 steps from the initial design (what
  `make run` ran before the global search; the same program, bit for bit).

Each runs `--repeats` times after one warm-up run of each (so the compilation cache holds
both programs); the wall time of every run is printed, with the best of each and their
ratio (target: at most 2x), and each one's verdict.

Run: `.venv/bin/python benchmarks/bench_global_search.py` (`--repeats N`, default 2).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

COMMAND = ["optimize", "--profile", "round-top", "--target-kmh", "30", "--vehicle-preset",
           "small_car", "--vehicle-preset", "mid_size_car", "--vehicle-preset", "van",
           "--steps", "40", "-q"]
VARIANTS = {"global": [], "local": ["--starts", "1", "--screen", "0"]}


def _run(extra: list[str], out: Path) -> tuple[float, str]:
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "jaxhump.cli", *COMMAND, *extra, "--out",
                           str(out)], capture_output=True, text=True, check=False, cwd=ROOT)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(extra) or 'global'}: exit {proc.returncode}\n"
                         f"{proc.stderr[-2000:]}")
    verdict = next((line for line in proc.stdout.splitlines() if line.startswith("verdict")),
                   "verdict: (not printed)")
    return wall, verdict


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats = {args.repeats} is outside the accepted range [1, inf)")
    times = {name: [] for name in VARIANTS}
    verdicts = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, extra in VARIANTS.items():  # warm-up: fills the compilation cache
            _run(extra, Path(tmp) / f"warm-{name}")
        for i in range(args.repeats):
            for name, extra in VARIANTS.items():
                wall, verdicts[name] = _run(extra, Path(tmp) / f"{name}-{i}")
                times[name].append(wall)
                print(f"{name:6s} run {i + 1}: {wall:6.1f} s", flush=True)
    best = {name: min(t) for name, t in times.items()}
    print(f"best: global {best['global']:.1f} s, local {best['local']:.1f} s, ratio "
          f"{best['global'] / best['local']:.2f}x (target <= 2x)")
    for name, verdict in verdicts.items():
        print(f"{name:6s} {verdict}")


if __name__ == "__main__":
    main()
