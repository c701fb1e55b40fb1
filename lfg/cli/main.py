"""The `lfg` command: one subcommand a module, bad input -> one line and exit code 2."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from functools import partial

from lfg.errors import LfgError

# Subcommand modules; each has `add_parser(subparsers)` setting `func`.
COMMANDS = (
    "simulate",
    "render",
    "train",
    "evaluate",
    "reproduce",
    "bench",
    "demo",
    "importers",
    "serve",
    "export",
    "fit",
    "infer",
)


class UsageError(Exception):
    """A command line argparse refuses (an unknown option, a value not among the choices)."""


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line (its message names the option and the
    allowed values) and `main` returns 2, like every other bad input."""

    def error(self, message: str):  # type: ignore[override]
        raise UsageError(f"{self.prog}: error: {message}")


def build_parser() -> argparse.ArgumentParser:
    import importlib

    p = OneLineParser(
        prog="lfg",
        description="Leader-follower graphs: simulate, learn and influence who leads whom.",
    )
    from lfg import __version__

    p.add_argument("--version", action="version", version=f"lfg {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"lfg.cli.{name}").add_parser(sub)
    return p


def _show_warning(command: str, message, category, *_args, **_kw) -> None:
    if issubclass(category, UserWarning):
        print(f"lfg {command}: warning: {message}", file=sys.stderr)
    else:
        print(f"lfg {command}: {category.__name__}: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as e:
        print(e, file=sys.stderr)
        return 2
    try:
        with warnings.catch_warnings():
            # A warning for the user (a squeezed import, ...) reads like the errors do.
            warnings.showwarning = partial(_show_warning, args.command)
            rc = args.func(args)
    except LfgError as e:
        print(f"lfg {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lfg {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
