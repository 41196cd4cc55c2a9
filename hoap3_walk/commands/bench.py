"""`hoap3-walk bench NAME --json OUT`: run one benchmark, write its JSON and print a table."""

from __future__ import annotations

import argparse
import importlib

from hoap3_walk import bench
from hoap3_walk.bench.common import finish


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments: the benchmark name, --json, --list, and each benchmark's own options."""
    parser.add_argument("name", nargs="?", choices=bench.names(), help="which benchmark")
    parser.add_argument("--json", metavar="OUT", help="write the result object to this file")
    parser.add_argument("--list", action="store_true", help="print the benchmark names and exit")
    parser.add_argument("--quick", action="store_true", help="a smaller run, for smoke tests")
    for name in bench.names():  # each benchmark's own options, if it has any
        module = importlib.import_module(f"hoap3_walk.bench.{name}")
        if hasattr(module, "add_arguments"):
            module.add_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Run the named benchmark."""
    if args.list or not args.name:
        print("\n".join(bench.names()))
        return 0 if args.list else 2
    module = importlib.import_module(f"hoap3_walk.bench.{args.name}")
    finish(args.name, module.run(args), args.json)
    return 0
