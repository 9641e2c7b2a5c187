"""The ``rocketfmu`` command: one group, a module per subcommand (see SUBCOMMANDS).

Library errors (RocketfmuError: bad rocket file, motor file, value out of range) become
one line on stderr and exit status 2, with no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings

from ..core.errors import DataWarning, RocketfmuError

_default_showwarning = warnings.showwarning

#: subcommand name -> module in this package defining add_parser(subparsers) and run(args).
SUBCOMMANDS = {
    "simulate": "simulate",
    "presets": "presets",
    "fmu": "fmu",
    "cosim": "cosim",
    "log": "log",
    "compare": "compare",
    "view": "compare",
    "validate": "validate",
    "calibrate": "calibrate",
    "sweep": "study",
    "montecarlo": "study",
    "sensitivity": "sensitivity",
    "weather": "weather",
    "aero": "aero",
    "import": "importer",
    "motors": "motors",
}

EXIT_USAGE = 2


class UsageError(RocketfmuError):
    """A command-line mistake."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage too by default)
        sub = self.prog.removeprefix("rocketfmu").strip()  # main() prints "rocketfmu: error: " itself
        raise UsageError(f"{sub}: {message}" if sub else message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="rocketfmu", description="Rocket flight model with launch-day weather, FMU and flight-log tools")
    from .. import __version__
    parser.add_argument("--version", action="version", version=f"rocketfmu {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for module in dict.fromkeys(SUBCOMMANDS.values()):  # a module may define several (compare and view)
        importlib.import_module(f"{__name__}.{module}").add_parser(sub)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None):
    # Data warnings are for the user: one line, no source location.
    if issubclass(category, DataWarning):
        print(f"rocketfmu: warning: {message}", file=sys.stderr)
    else:
        _default_showwarning(message, category, filename, lineno, file, line)


def _terminate(signum, frame):
    # SIGTERM unwinds like Ctrl-C, so that atomic writers remove their .part files.
    print("rocketfmu: terminated", file=sys.stderr)
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    import signal
    import threading

    warnings.showwarning = _show_warning
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
        # Ctrl-C stops a run even when started from a shell that ignores SIGINT for background
        # jobs (Python then leaves it ignored): the viewer's --web loop waits for it.
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args) or 0)
    except RocketfmuError as exc:
        print(f"rocketfmu: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # output piped into 'head' and closed: not an error
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:  # an output path that cannot be written, a file that vanished
        name = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        print(f"rocketfmu: error:{name} {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("rocketfmu: interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.showwarning = _default_showwarning

