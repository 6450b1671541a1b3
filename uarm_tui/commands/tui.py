"""``uarm-tui tui``: NOT YET IMPLEMENTED (placeholder so the CLI skeleton imports)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("tui", help="(not yet implemented)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    raise SystemExit("uarm-tui tui: not implemented yet")
