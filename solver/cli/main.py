"""The ``demdoe`` command.

Core commands live here; the service adds its own (``serve``, ``worker``, ...) through the
``demdoe.commands`` entry-point group, so the core never imports the service and still offers
one command to the user.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from importlib.metadata import EntryPoint, entry_points
from typing import NoReturn

from solver import __version__
from solver.cli import (
    commands,
    dem_commands,
    discrepancy_commands,
    plan_commands,
    sequential_commands,
    straw_commands,
)
from solver.errors import DemdoeError

PLUGIN_GROUP = "demdoe.commands"
_COMMAND_MODULES = (
    commands, dem_commands, straw_commands, discrepancy_commands, sequential_commands,
    plan_commands,
)
_CORE_NAMES = frozenset(name for m in _COMMAND_MODULES for name in m.NAMES)


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error on one line and exits 2, like our own errors."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{self.prog}: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(2)


def _plugins() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=PLUGIN_GROUP)}


def build_parser(plugin_names: Sequence[str] = ()) -> argparse.ArgumentParser:
    parser = _Parser(
        prog="demdoe", description="Design-of-experiments optimisation for DEM studies."
    )
    parser.add_argument("--version", action="version", version=f"demdoe {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in _COMMAND_MODULES:
        module.register(sub)
    for name in plugin_names:
        p = sub.add_parser(
            name, help=f"service command (see 'demdoe {name} --help')", add_help=False
        )
        p.add_argument("rest", nargs=argparse.REMAINDER)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    # scanning the installed distributions for plugins costs start-up time; a core
    # command needs none of them
    core = bool(args_list) and args_list[0] in _CORE_NAMES
    plugins = {} if core else _plugins()
    if args_list and args_list[0] in plugins and args_list[0] not in _CORE_NAMES:
        command: Callable[[list[str]], int] = plugins[args_list[0]].load()
        return int(command(args_list[1:]))
    parser = build_parser(sorted(set(plugins) - _CORE_NAMES))
    args = parser.parse_args(args_list)
    try:
        return int(args.handler(args))
    except DemdoeError as err:
        sys.stderr.write(f"demdoe {args.command}: error: {err.one_line()}\n")
        return 2
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
