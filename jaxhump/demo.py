"""The main job (`make run`): simulate the seed vehicle at 54 km/h and write its figure."""

from __future__ import annotations

import argparse
import sys

from .cli import main as cli_main


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="out")
    args = parser.parse_args(argv)
    return cli_main(["simulate", "--speed", "54", "--t-end", "10", "--out", args.out])


if __name__ == "__main__":
    sys.exit(main())
