"""The ``carene`` entry point: runs the command line (:mod:`carene.reports.cli`) and turns
what ends it into the shell's words.

- Bad input and usage errors: one line ``error: <file>[:<row>]: <what>`` on stderr (under
  ``--json`` a JSON object on stdout), exit status 2, no traceback.
- Ctrl-C: ``error: interrupted; nothing was written``, status 130; SIGTERM: status 143. The
  handlers note the signal, so that an interrupt a solver swallowed (CasADi may turn Ctrl-C
  into one point's failure and go on) still stops the outputs being written
  (:func:`cancelled`, asked by :func:`carene.outputs.write_outputs`), and raise it again
  every :data:`RETRY_S` until it reaches Python's frames: a polar of thousands of points
  went on to its end when CasADi swallowed the one interrupt (measured: one vpp run in 8
  interrupted 2 s into its solving still ran 20 s later).
"""

from __future__ import annotations

import json
import os
import signal
import sys


def one_blas_thread() -> None:
    """One BLAS thread unless the user set another count. The matrices of a campaign are
    small (a few thousand rows at most): OpenBLAS's threads gain nothing on them and, on a
    machine with other work, spin against it (measured on this project's 2-core machine
    under load: a 500 x 191 least squares 3.4 s with two threads, 0.01 s with one). It must
    be set before numpy is first imported, hence when this module is imported."""
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


one_blas_thread()

import typer  # noqa: E402

from carene.inputs import InputError  # noqa: E402


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Python next runs (a KeyboardInterrupt, so that whatever cleans
    up after an interrupt cleans up after it too)."""


#: Set by the SIGTERM handler: an interrupt is then a termination (status 143).
_terminated = False
#: Set by either handler: a signal arrived, whether or not its exception got through.
_signalled = False
#: Set once the command's outputs are all written (an interrupt after that loses nothing).
_written = False


#: How often a swallowed interrupt is raised again, s.
RETRY_S = 0.2


def cancelled() -> bool:
    """Whether a signal arrived during this run (then nothing is to be written)."""
    return _signalled


def write(items, force: bool, inputs=()) -> None:
    """Write a command's outputs together (:func:`carene.outputs.write_outputs`), nothing
    once a signal arrived."""
    from carene.outputs import write_outputs

    def written():
        global _written
        _written = True

    write_outputs(items, force, inputs, cancelled, written)


def _retry() -> None:
    """Raise the interrupt again every RETRY_S (SIGALRM), in case a solver swallows it."""
    if hasattr(signal, "setitimer") and signal.getsignal(signal.SIGALRM) is _on_alarm:
        signal.setitimer(signal.ITIMER_REAL, RETRY_S, RETRY_S)


def _on_alarm(signum, frame):
    """The interrupt again, unless one is being handled already (a cleanup: removing a
    partial output, ending the workers) or this module is answering it."""
    if not _signalled or sys.exc_info()[0] is not None:
        return
    if frame is not None and frame.f_code.co_filename == __file__:
        return
    raise _Terminated() if _terminated else KeyboardInterrupt()


def _on_sigterm(signum, frame):
    global _terminated, _signalled
    _terminated = _signalled = True
    _retry()
    raise _Terminated()


def _on_sigint(signum, frame):
    global _signalled
    _signalled = True
    _retry()
    raise KeyboardInterrupt


def _interrupted() -> int:
    """One line and the shell's status for the signal: 130 (SIGINT) or 143 (SIGTERM)."""
    what = ("its outputs were all written before it" if _written else "nothing was written")
    if _terminated:
        typer.echo(f"error: terminated (SIGTERM); {what}", err=True)
        return 143
    typer.echo(f"error: interrupted; {what}", err=True)
    return 130


def _error(err: InputError, as_json: bool, where: str | None = None) -> int:
    """The one line on stderr, or under --json a JSON object on stdout; status 2. An error
    of an option (no file) is placed on the command (``carene vpp: --tws ...``)."""
    if as_json:
        typer.echo(json.dumps({"error": err.message, "file": err.file, "row": err.row}))
    else:
        typer.echo(err.located(where).line(), err=True)
    return 2


def print_version(value: bool):
    """``carene --version``: print the version and exit."""
    if value:
        import carene

        typer.echo(f"carene {carene.__version__}")
        raise typer.Exit(0)


def _click_exceptions():
    """The click exception modules in use: click's own and typer's vendored copy."""
    mods = []
    try:
        from typer import _click  # typer >= 0.16 vendors click

        mods.append(_click.exceptions)
    except ImportError:  # pragma: no cover - older typer
        pass
    import click

    mods.append(click.exceptions)
    return mods


def _non_finite_option(args) -> InputError | None:
    """An option given NaN or infinity (``--windward nan``, ``--form-factor=inf``): click's
    FLOAT takes them, and no command means them."""
    import math

    for i, a in enumerate(args):
        if not a.startswith("--") or a == "--":
            continue
        name, eq, value = a.partition("=")
        if not eq:
            if i + 1 >= len(args):
                continue
            value = args[i + 1]
        for part in value.replace(":", ",").split(","):
            try:
                x = float(part)
            except ValueError:
                continue
            if not math.isfinite(x):
                return InputError(f"{name} must be a finite number, got {value!r}")
    return None


def _usage_error(e: Exception, as_json: bool, where: str) -> int | None:
    """Status for click's usage errors, aborts and exits; None for anything else."""
    for ex in _click_exceptions():
        # typer's vendored copy has no Abort or Exit: each looked up where it exists.
        if isinstance(e, getattr(ex, "NoArgsIsHelpError", ())):
            # ``carene simulate`` alone: its help, as ``carene`` alone prints its own (the
            # whole usage block was an "error" line)
            typer.echo(e.format_message())
            return 0
        if isinstance(e, getattr(ex, "UsageError", ())):
            return _error(InputError(f"{e.format_message()} (see --help)", where.strip()),
                          as_json)
        if isinstance(e, getattr(ex, "ClickException", ())):
            return _error(InputError(e.format_message(), where.strip()), as_json)
        if isinstance(e, getattr(ex, "Abort", ())):
            return _interrupted()
        if isinstance(e, getattr(ex, "Exit", ())):
            code = int(getattr(e, "exit_code", 0) or 0)
            return _interrupted() if code == 130 else code
    if isinstance(e, RuntimeError) and "KeyboardInterrupt" in str(e):
        return _interrupted()   # CasADi wraps an interrupt in a RuntimeError
    return None


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app, turning bad input and usage errors into one line and exit
    status 2, an interrupt into status 130 (SIGTERM: 143), with nothing partial written."""
    import threading

    from carene.reports.cli import app

    global _terminated, _signalled, _written
    _terminated = _signalled = _written = False
    args = list(sys.argv[1:] if argv is None else argv)
    as_json = "--json" in args
    if not args:
        args = ["--help"]
    # Where an option's error is placed: the command (``carene vpp``, ``carene simulate race``).
    words = [a for a in args[:2] if not a.startswith("-")]
    where = "carene " + " ".join(words[:2] if words[:1] == ["simulate"] else words[:1])
    bad = _non_finite_option(args)
    if bad is not None:
        return _error(bad, as_json, where)
    previous = {}
    if threading.current_thread() is threading.main_thread():
        previous = {signal.SIGTERM: signal.signal(signal.SIGTERM, _on_sigterm)}
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            previous[signal.SIGINT] = signal.signal(signal.SIGINT, _on_sigint)
        if hasattr(signal, "setitimer"):
            previous[signal.SIGALRM] = signal.signal(signal.SIGALRM, _on_alarm)
    try:
        rv = app(args=args, standalone_mode=False)
        if rv == 130 or _signalled:   # typer turns an interrupt into Exit(130), returned
            return _interrupted()
        return rv if isinstance(rv, int) else 0
    except InputError as e:
        return _error(e, as_json, where)
    except typer.Exit as e:
        return _interrupted() if e.exit_code == 130 else e.exit_code
    except SystemExit as e:  # pragma: no cover - click may still exit
        return int(e.code or 0)
    except KeyboardInterrupt:
        return _interrupted()
    except Exception as e:  # click usage errors and the like
        if _terminated:
            return _interrupted()
        code = _usage_error(e, as_json, where)
        if code is None:
            raise
        return code
    finally:
        if signal.SIGALRM in previous:
            signal.setitimer(signal.ITIMER_REAL, 0)
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def run() -> None:
    """The ``carene`` script: :func:`main`, its status the process's.

    The collector is told that what is alive at the end needs no collecting (``gc.freeze``):
    the interpreter's exit would otherwise walk every object of numpy and pandas once more
    (0.05-0.09 s of `carene fit`, measured). Exit handlers and ``weakref.finalize`` still
    run; what is frozen is not collected, so a reference cycle's ``__del__`` does not run at
    exit (the outputs are all written, atomically, before this point)."""
    import gc

    status = main()
    gc.freeze()
    sys.exit(status)
