"""Writing outputs safely: checked before anything is written, written atomically, never over
a user's file unless asked.

Every refusal is an :class:`~carene.inputs.InputError` naming the output (the command line
prints it as its one line ``error: <file>: <what>`` with exit status 2). The rules:

- an output that is one of the inputs, or given for two outputs, is refused even with
  ``force``;
- an output that exists is refused without ``force``; a folder, or a place whose folder
  cannot hold it (not a folder, not writable), always;
- each file is written through a temporary file in its folder and renamed (POSIX
  ``rename`` is atomic), so that a reader never sees half a file; several outputs that go
  together (:func:`write_outputs`) are all written to temporary files first and renamed
  together, so that a failure or an interrupt leaves every one as it was.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .inputs import InputError

__all__ = ["same_file", "check_outputs", "write_outputs", "write_atomic", "to_csv"]

#: Columns a later stage takes factor levels from: written in full, not to six digits.
EXACT_COLUMNS = ("speed_mps_ship", "displacement_kg_ship", "rho_model", "rho_ship")


def same_file(a, b) -> bool:
    """Whether two paths name the same file (after resolving links)."""
    try:
        return Path(a).resolve() == Path(b).resolve()
    except OSError:
        return False


def check_outputs(outputs, inputs=(), force: bool = False) -> None:
    """Refuse, before anything is written, an output that is an input or another output
    (even with ``force``), one that exists (without ``force``), and one whose folder cannot
    hold it. ``None`` entries (an output not asked for) are skipped."""
    outputs = [Path(p) for p in outputs if p is not None]
    for i, out in enumerate(outputs):
        for inp in inputs:
            if inp is not None and same_file(out, Path(inp)):
                raise InputError("is an input of this command; choose another output", str(out))
        for other in outputs[:i]:
            if same_file(out, other):
                raise InputError("is given for two outputs; give each its own file", str(out))
        if out.is_dir():
            raise InputError("is a folder; give a file name", str(out))
        if out.exists() and not force:
            raise InputError("exists; pass --force to overwrite it", str(out))
        parent = out.parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise InputError(f"cannot be written: {parent} is not a folder", str(out))
        if not os.access(parent, os.W_OK):
            raise InputError(f"cannot be written: {parent} is not writable", str(out))


def write_outputs(items, force: bool = False, inputs=(), cancelled=None,
                  on_written=None) -> None:
    """Write several outputs together, all or none: every one checked first
    (:func:`check_outputs`), each then written to a temporary file beside it, and only once
    all are written are they renamed over their names, with SIGINT and SIGTERM held back
    for those renames (delivered after them). A failure or an interrupt before the renames
    leaves every output as it was, an existing one included (``force``: it used to be
    replaced at once, so that an interrupt among several left new and old side by side).

    Parameters
    ----------
    items : iterable of (path, text)
        ``text`` a str, or bytes (images); a ``None`` path is skipped.
    cancelled : callable, optional
        Asked once the checks pass and again before the renames; when it returns true
        nothing is written and ``KeyboardInterrupt`` is raised (the command line's signal
        handlers: a solver may have swallowed an interrupt, and the results are then not
        what was asked).
    on_written : callable, optional
        Called once every output is in place, before a signal held back is delivered (the
        command line then says that its outputs were written).
    """
    items = [(Path(p), text) for p, text in items if p is not None]
    check_outputs([p for p, _ in items], inputs, force)
    if cancelled is not None and cancelled():
        raise KeyboardInterrupt
    staged = []
    try:
        for path, text in items:
            if path.exists() and not force:
                raise InputError("exists; pass --force to overwrite it", str(path))
            _stage(path, text, staged)
        if cancelled is not None and cancelled():
            raise KeyboardInterrupt
        with _signals_held():
            for i, (tmp, path) in enumerate(staged):
                _replace(tmp, path, f"; {i} of {len(staged)} outputs written")
            staged = []
            if on_written is not None:
                on_written()
    finally:
        for tmp, _ in staged:
            Path(tmp).unlink(missing_ok=True)


class _signals_held:
    """SIGINT and SIGTERM held back while the outputs are renamed, then delivered, where this
    is the main thread (where Python handles signals). Two holds: the thread's signal mask
    (``pthread_sigmask``), and, since the kernel gives a process's signal to any thread that
    does not block it (a BLAS thread pool), a handler of this hold's own that records a
    signal arriving anyway; on leaving, the handlers before it are restored and each signal
    recorded is raised again for them."""

    SIGNALS = ("SIGINT", "SIGTERM")

    def __enter__(self):
        import signal
        import threading

        self.mask, self.handlers, self.arrived = None, {}, []
        if threading.current_thread() is not threading.main_thread():
            return self
        sigs = [getattr(signal, n) for n in self.SIGNALS if hasattr(signal, n)]
        for sig in sigs:
            self.handlers[sig] = signal.signal(sig, lambda signum, frame: self.arrived.append(signum))
        if hasattr(signal, "pthread_sigmask"):
            self.mask = signal.pthread_sigmask(signal.SIG_BLOCK, set(sigs))
        return self

    def __exit__(self, *exc):
        import signal

        for sig, handler in self.handlers.items():
            signal.signal(sig, handler)
        if self.mask is not None:
            # a signal blocked meanwhile is delivered here, to the handlers restored
            signal.pthread_sigmask(signal.SIG_SETMASK, self.mask)
        for sig in dict.fromkeys(self.arrived):
            signal.raise_signal(sig)
        return False


def _stage(path: Path, text, staged: list) -> str:
    """``text`` written to a temporary file beside ``path`` (its name returned, and appended
    with ``path`` to ``staged`` as soon as it exists, so that the caller's cleanup finds it),
    with an ordinary file's permissions; removed again if anything fails or an interrupt
    comes."""
    tmp, fd = "", None
    try:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            # held back while the file is made and recorded: an interrupt between the two
            # left a stray temporary file
            with _signals_held():
                fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                                           suffix=".tmp")
                staged.append((tmp, path))
        except OSError as e:   # a folder that cannot hold it (read-only, a file, a full disk)
            raise InputError(f"cannot be written: {e.strerror or e}", str(path)) from None
        with _removed_on_failure(tmp, path):
            fh = os.fdopen(fd, "wb") if isinstance(text, bytes) else \
                os.fdopen(fd, "w", encoding="utf-8", newline="")
            fd = None                       # the file object closes it from here
            with fh:
                fh.write(text)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)   # mkstemp makes 0600; an output is an ordinary file
    except BaseException:
        if fd is not None:                  # interrupted before the file object took it
            os.close(fd)
        if tmp:
            Path(tmp).unlink(missing_ok=True)
        raise
    return tmp


@contextmanager
def _removed_on_failure(tmp: str, path: Path, written: str = ""):
    """The temporary file ``tmp`` of ``path`` removed if the block fails; an ``OSError`` as
    the output's ``InputError`` (saying what of the outputs was ``written``)."""
    try:
        yield
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        raise InputError(f"cannot be written: {e.strerror or e}{written}", str(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_atomic(path, text, force: bool) -> None:
    """Write ``text`` (str, or bytes for images) to ``path`` through a temporary file in the
    same folder, then rename."""
    path = Path(path)
    if path.exists() and not force:
        raise InputError("exists; pass --force to overwrite it", str(path))
    staged: list = []
    try:
        _replace(_stage(path, text, staged), path)
        staged = []
    finally:
        for tmp, _ in staged:       # an interrupt between the staging and the rename
            Path(tmp).unlink(missing_ok=True)


def _replace(tmp: str, path: Path, written: str = "") -> None:
    """The staged ``tmp`` renamed over ``path`` (atomic); on failure it is removed, and
    the error says what of the outputs was ``written``."""
    with _removed_on_failure(tmp, path, written):
        os.replace(tmp, path)


def to_csv(frame) -> str:
    """A table as the CSV carene writes: six significant digits, except the columns a later
    stage reads levels from (:data:`EXACT_COLUMNS`), written in full."""
    exact = [c for c in EXACT_COLUMNS if c in frame.columns]
    if exact:
        frame = frame.copy()
        for c in exact:
            frame[c] = [f"{v:.15g}" for v in frame[c].to_numpy(float)]
    return frame.to_csv(index=False, float_format="%.6g")
