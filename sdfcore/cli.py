"""`sdfnet`: one console script, a subcommand per capability.

Each capability registers its own subcommands from a thin module (parse, call the core,
report); this file only assembles them, so adding a command touches no one else's code.
Modules import nothing heavy at the top, so `sdfnet --help` and `sdfnet edit` start fast.
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys

# (module, what it adds); a module that does not exist yet is skipped, any other error is not.
COMMAND_MODULES = (
    "sdfcore.cli_core",        # render, primitives
    "app.cli",                 # edit
    "sdfcore.mesh.cli",        # export
    "sdfcore.dataset.cli",     # dataset
    "sdfcore.learn.cli",       # train, predict, bench accuracy
    "sdfcore.vae.cli",         # vae train|score|traverse, bench vae (after learn: shares bench)
)


class Parser(argparse.ArgumentParser):
    """argparse, with every number a value: its own test for 'looks like a negative number'
    takes -5 and -0.5 but not -1e300, -inf or -5,5,-10, which it then reads as unknown options
    ("expected 6 arguments", issue 13 item 13). No sdfnet option starts with a digit, '.', 'inf'
    or 'nan', so nothing is lost. Subparsers inherit the class (add_subparsers uses type(self))."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(?:\.?\d|inf|nan)", re.IGNORECASE)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="sdfnet", description=(
        "SDFNet Studio: CSG scenes of signed-distance primitives: render, edit, export, "
        "generate datasets, and turn images into scenes."))
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name and (name == e.name or name.startswith(e.name + ".")):
                continue
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    from .jobs import end_progress_lines
    from .scene import SceneError
    try:
        return int(args.func(args) or 0)
    except SceneError as e:
        end_progress_lines()
        print(f"sdfnet {args.command}: {e}", file=sys.stderr)
        return 2
    except (FileNotFoundError, PermissionError, IsADirectoryError, OSError) as e:
        end_progress_lines()
        print(f"sdfnet {args.command}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        end_progress_lines()
        print(f"sdfnet {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
