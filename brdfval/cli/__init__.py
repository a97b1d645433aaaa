"""The ``brdfval`` command line: one entry point, one module per subcommand group.

Each module in `COMMAND_MODULES` exposes ``register(subparsers)``, adding its subcommands with
``set_defaults(func=...)``; ``func(args) -> int`` is the exit status.

Failures end in one place, `main`: a brdfval error (`brdfval.errors`) or an operating-system error
(a folder where a file is wanted, a full disk, no permission) is printed as one line naming the
file or value, ``brdfval COMMAND: error: ...``, with exit status 1; anything else is a bug, printed
as one ``internal error`` line with exit status 70 (``BRDFVAL_TRACEBACK=1`` shows the traceback).
Warnings are printed as one ``warning:`` line each. When the reader of the standard output goes
away (``brdfval db list | head``) the command stops quietly with status 141 (128 + SIGPIPE), as
command-line tools do; a broken pipe elsewhere (a serial port) is an error like any other.
"""

from __future__ import annotations

import argparse
import importlib
import os
import select
import signal
import sys
import warnings
from collections.abc import Sequence

from brdfval import __version__
from brdfval.errors import BRDFValError

__all__ = ["main", "build_parser", "COMMAND_MODULES", "add_command", "error_line", "EXIT_ERROR",
           "EXIT_INTERNAL", "EXIT_STDOUT_CLOSED"]

#: Exit status of a refused input or a failed command.
EXIT_ERROR = 1
#: Exit status of an unexpected exception (a bug), as sysexits' EX_SOFTWARE.
EXIT_INTERNAL = 70
#: Exit status when the standard output's reader has gone, as a shell reports SIGPIPE.
EXIT_STDOUT_CLOSED = 128 + signal.SIGPIPE

COMMAND_MODULES: tuple[str, ...] = (
    "brdfval.cli.files",
    "brdfval.cli.doctor",
    "brdfval.cli.database",
    "brdfval.cli.show",
    "brdfval.cli.main_job",
    "brdfval.cli.render",
    "brdfval.cli.preprocess",
    "brdfval.cli.evaluate",
    "brdfval.cli.capture",
    "brdfval.cli.sampling",
    "brdfval.cli.report",
)


class _Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Help with "(default: X)" added where it says something: not when the help already states
    its default, nor for defaults of None or False (an unset option, an off flag)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if "(default" in text or action.default is None or action.default is False:
            return text
        return super()._get_help_string(action)


def add_command(
    subparsers: argparse._SubParsersAction, name: str, help: str, example: str, description: str = ""
) -> argparse.ArgumentParser:
    """Add a subcommand whose ``--help`` ends with a worked example."""
    return subparsers.add_parser(
        name,
        help=help,
        description=description or help,
        epilog=f"example:\n  {example}",
        formatter_class=_Formatter,
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="brdfval",
        description="Measure, sparsely sample, reconstruct, render and validate anisotropic BRDFs.",
        epilog="examples:\n  brdfval main\n"
               "  brdfval db synth && brdfval show m076_fabric111 --out fabric111.png",
        formatter_class=_Formatter,
    )
    parser.add_argument("--version", action="version", version=f"brdfval {__version__}")
    parser.add_argument(
        "--variant",
        help="Mitsuba variant (overrides BRDFVAL_VARIANT and the automatic choice)",
        default=None,
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(subparsers)
    return parser


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def error_line(exc: BaseException) -> str:
    """The one-line text of a failure: the brdfval message, or the OS error with its file names."""
    if isinstance(exc, OSError) and not isinstance(exc, BRDFValError) and exc.strerror:
        names = [str(n) for n in (exc.filename, exc.filename2) if n is not None]
        return _one_line(f"{' -> '.join(names)}: {exc.strerror}" if names else exc.strerror)
    return _one_line(str(exc) or type(exc).__name__)


def _stdout_reader_gone() -> bool:
    """Whether the standard output is a pipe whose reading end has been closed."""
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & select.POLLERR for _, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):  # no poll (Windows), or no real file descriptor
        return False


def _silence_stdout() -> None:
    """Point the standard output at /dev/null, so that the interpreter's final flush of what is
    still buffered does not fail a second time."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.variant:
        os.environ["BRDFVAL_VARIANT"] = args.variant
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    command = f"brdfval {args.command}"

    def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
        print(f"{command}: warning: {_one_line(str(message))}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show_warning
        try:
            status = int(args.func(args) or 0)
            sys.stdout.flush()  # a closed pipe fails here, not in the interpreter's exit
            return status
        except BrokenPipeError as exc:
            if not _stdout_reader_gone():
                print(f"{command}: error: {error_line(exc)}", file=sys.stderr)
                return EXIT_ERROR
            _silence_stdout()
            return EXIT_STDOUT_CLOSED
        except (BRDFValError, OSError) as exc:
            print(f"{command}: error: {error_line(exc)}", file=sys.stderr)
            return EXIT_ERROR
        except KeyboardInterrupt:
            print(f"{command}: interrupted", file=sys.stderr)
            return 130
        except Exception as exc:
            if os.environ.get("BRDFVAL_TRACEBACK"):
                raise
            print(f"{command}: internal error: {type(exc).__name__}: {error_line(exc)} (a bug in "
                  "brdfval; BRDFVAL_TRACEBACK=1 shows where)", file=sys.stderr)
            return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
