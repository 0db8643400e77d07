"""The ``wristdrake`` command line.

Subcommands are modules of this package that provide ``add_arguments(parser)``
and ``run(args) -> int``. A bad scenario, model,
argument or output place prints one line ``wristdrake: error: ...`` and exits
with status 2; Ctrl-C exits with 130. Output folders and files go through
:mod:`wristdrake.outputs` (checked up front, written atomically).
"""

import argparse
import importlib
import sys
import time

# name -> (module, help); modules are imported only when their command runs.
COMMANDS = {
    "simulate": ("wristdrake.apps.simulate", "run a scenario; write log.csv and metrics.json"),
    "reproduce": (
        "wristdrake.apps.reproduce",
        "run every maneuver of the paper; write figures and a report",
    ),  # noqa: E501
    "teleop": ("wristdrake.apps.teleop", "drive the arm in Meshcat in real time"),
    "arm": (
        "wristdrake.apps.arm",
        "what the library made of a model: joints, frames, OPW parameters, a singular crossing",
    ),
    "compare": ("wristdrake.apps.compare", "compare our controllers with the baselines"),
    "bench": ("wristdrake.apps.bench", "measure controller and simulation speed"),
    "soak": ("wristdrake.apps.soak", "long random teleoperation, checking the invariants"),
    "sweep": (
        "wristdrake.apps.sweep",
        "many runs over the workspace on Dask: results.parquet, summary, maps",
    ),
}


class UsageError(Exception):
    """A bad command line or input file: reported in one line, exit status 2."""


class Progress:
    """The commands' one progress printer: a bar on ``stream`` (stderr), redrawn in place
    on a terminal; elsewhere a line per step, or per ``1/lines`` of the work (``lines``).

    Three ways to feed it: :meth:`step` (``reproduce``: announce each piece of work, then
    :meth:`finish`), calling it as ``bar(done, total, errors)`` (the sweep engine's
    callback, with the time left), or :meth:`percent` (``simulate``'s long runs: a line
    ``NAME: 42% (DETAIL)`` at most every ``interval_s`` of wall time).

    >>> import io
    >>> out = io.StringIO()
    >>> bar = Progress(2, stream=out, width=4, name="demo")
    >>> bar.step("a"); bar.step("b")
    >>> out.getvalue().splitlines()
    ['demo [----] 0/2 a', 'demo [##--] 1/2 b']
    """

    def __init__(
        self, total=0, *, stream=None, enabled=True, width=30, name="", lines=0, interval_s=0.0
    ):
        self.total = total
        self.done = 0
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.width = width
        self.name = name
        self.lines = lines
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._start = time.monotonic()
        self._shown = -1
        self.interval_s = interval_s
        self._next = self._start + interval_s

    def _bar(self, frac):
        filled = min(self.width, int(round(self.width * frac)))
        bar = "[" + "#" * filled + "-" * (self.width - filled) + "]"
        return f"{self.name} {bar}" if self.name else bar

    def _show(self, line, frac, last=False):
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r" + line.ljust(100)[:100] + ("\n" if last else ""))
        elif self.lines <= 0 or last or int(frac * self.lines) > self._shown:
            self._shown = int(frac * self.lines)
            self.stream.write(line + "\n")
        self.stream.flush()

    def step(self, label):
        """Announce the next piece of work (``label``) and advance the bar."""
        frac = self.done / self.total if self.total else 1.0
        self._show(f"{self._bar(frac)} {self.done}/{self.total} {label}", frac)
        self.done += 1

    def finish(self):
        """The full bar and the time taken."""
        elapsed = time.monotonic() - self._start
        line = f"{self._bar(1.0)} {self.total}/{self.total} done in {elapsed:.1f} s"
        self._show(line, 1.0, last=True)

    def percent(self, frac, detail):
        """A line ``NAME: 42% (DETAIL)`` when ``interval_s`` has passed since the last."""
        now = time.monotonic()
        if not self.enabled or now < self._next:
            return
        self._next = now + self.interval_s
        self.stream.write(f"{self.name}: {100 * frac:.0f}% ({detail})\n")
        self.stream.flush()

    def __call__(self, done, total, errors):
        """``done`` of ``total`` runs, ``errors`` of them failed (the sweep's callback)."""
        frac = done / total if total else 1.0
        elapsed = time.monotonic() - self._start
        eta = "" if frac <= 0 or frac >= 1 else f", {elapsed * (1 - frac) / frac:.0f} s left"
        line = f"{self._bar(frac)} {done}/{total} runs, {errors} errors{eta}"
        self._show(line, frac, last=done >= total)


def number(kind=float):
    """An argparse ``type`` reading an option's text as ``kind`` (float or int) by
    :func:`wristdrake.scenarios.scenario.parse_number`: ``1_0`` and non-ASCII digits are
    refused ("argument --hours: must be a number, got '1_0'"), not read as 10."""
    from wristdrake.scenarios.scenario import parse_number

    def read(text):
        try:
            return parse_number(text, "", kind)
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e).strip()) from None

    read.__name__ = kind.__name__
    return read


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def build_parser():
    parser = _Parser(
        prog="wristdrake",
        description="wristdrake: command a robot hand by "
        "velocity through the wrist singularity (Drake systems).",
    )
    from wristdrake import __version__

    parser.add_argument("--version", action="version", version=f"wristdrake {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        try:
            mod = importlib.import_module(module) if module != __name__ else sys.modules[__name__]
        except ImportError:
            continue
        mod.add_arguments(p)
    return parser


def _print_notes(show):
    """A ``warnings.showwarning`` that prints the library's model notes
    (:class:`wristdrake.arms.model.ModelNote`) as ``wristdrake: note: ...`` lines."""

    def showwarning(message, category, filename, lineno, file=None, line=None):
        if category.__name__ == "ModelNote":
            print(f"wristdrake: note: {message}", file=sys.stderr, flush=True)
        else:
            show(message, category, filename, lineno, file, line)

    return showwarning


def main(argv=None):
    """Entry point of the ``wristdrake`` console script."""
    import warnings

    with warnings.catch_warnings():
        # Each note once per run (UserWarnings as Python shows them by default; the
        # filter also forgets the notes an earlier run in this process showed).
        warnings.simplefilter("default", UserWarning)
        warnings.showwarning = _print_notes(warnings.showwarning)
        return _main(argv)


def _main(argv):
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        module = (
            sys.modules[args._module]
            if args._module in sys.modules
            else (importlib.import_module(args._module))
        )
        return module.run(args)
    except UsageError as e:
        print(f"wristdrake: error: {str(e).strip().splitlines()[0]}", file=sys.stderr)
        return 2
    except ValueError as e:  # ScenarioError and every parameter check
        message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"wristdrake: error: {message}", file=sys.stderr)
        return 2
    except OSError as e:  # a file that could not be written (disk full, permissions, ...)
        where = f" {str(e.filename)!r}" if e.filename else ""
        print(f"wristdrake: error: cannot write{where}: {e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wristdrake: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
