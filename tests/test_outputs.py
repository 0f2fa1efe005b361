"""Writing outputs safely (carene.outputs) and the library's writers that use it: refusals
are InputErrors naming the output, several outputs go together or not at all, and a signal
that arrived stops the writing."""

from pathlib import Path

import pytest

from carene.inputs import InputError
from carene.outputs import check_outputs, to_csv, write_atomic, write_outputs

ROOT = Path(__file__).resolve().parent.parent


def test_refusals_name_the_output(tmp_path):
    inp = tmp_path / "campaign.toml"
    inp.write_text("x")
    out = tmp_path / "plan.csv"
    with pytest.raises(InputError, match="is an input of this command") as e:
        check_outputs([inp], [inp], force=True)           # even with force
    assert e.value.file == str(inp)
    with pytest.raises(InputError, match="given for two outputs"):
        check_outputs([out, tmp_path / "." / "plan.csv"], force=True)
    with pytest.raises(InputError, match="is a folder"):
        check_outputs([tmp_path])
    out.write_text("old")
    with pytest.raises(InputError, match="exists; pass --force"):
        check_outputs([out])
    check_outputs([out], force=True)
    with pytest.raises(InputError, match="is not a folder"):
        check_outputs([inp / "under_a_file.csv"], force=True)
    check_outputs([None, tmp_path / "new" / "deep.csv"])  # a folder to be made is fine


def test_outputs_go_together_or_not_at_all(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    with pytest.raises(TypeError):   # the second cannot be written: the first is removed
        write_outputs([(a, "one"), (b, 42)])
    assert not a.exists() and not b.exists()
    assert list(tmp_path.iterdir()) == []                 # no temporary file left
    write_outputs([(a, "one"), (b, b"\x89PNG")])
    assert a.read_text() == "one" and b.read_bytes() == b"\x89PNG"


def test_a_signal_that_arrived_writes_nothing(tmp_path):
    out = tmp_path / "polar.csv"
    with pytest.raises(KeyboardInterrupt):
        write_outputs([(out, "x")], cancelled=lambda: True)
    assert not out.exists()


def test_an_existing_file_is_kept_without_force(tmp_path):
    out = tmp_path / "hull.json"
    out.write_text("the user's")
    with pytest.raises(InputError, match="exists"):
        write_atomic(out, "new", force=False)
    assert out.read_text() == "the user's"


def test_levels_are_written_in_full():
    import pandas as pd

    text = to_csv(pd.DataFrame({"speed_mps_ship": [1 / 3], "drag_N": [1 / 3]}))
    assert text.splitlines()[1] == "0.333333333333333,0.333333"


def test_write_report_never_overwrites_its_inputs(tmp_path):
    """``carene.write_report`` wrote over any file it was given, its own campaign file
    included; it now refuses an input (before building the report), and an existing report
    only without ``force``."""
    import carene

    (tmp_path / "campaign.toml").write_text((ROOT / "data" / "campaign.toml").read_text())
    before = (tmp_path / "campaign.toml").read_text()
    with pytest.raises(InputError, match="is an input"):
        carene.write_report(tmp_path, tmp_path / "campaign.toml")
    assert (tmp_path / "campaign.toml").read_text() == before
    out = carene.write_report(tmp_path)
    assert out.read_text(encoding="utf-8").lstrip().lower().startswith("<!doctype html")
    with pytest.raises(InputError, match="exists"):
        carene.write_report(tmp_path, force=False)
    with pytest.raises(InputError, match="is not a folder"):
        carene.write_report(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no campaign.toml"):
        carene.write_report(tmp_path / "empty")


def _in_a_main_thread(code: str) -> str:
    """Run ``code`` in a fresh interpreter (signals are held and handled in a process's main
    thread, which a pytest-xdist worker's tests are not): its stdout."""
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, cwd=ROOT).stdout


def test_overwritten_outputs_are_all_new_or_all_old(tmp_path):
    """With --force over existing outputs, an interrupt while they are written leaves every
    one as it was (a newcomer found the new CSV beside the old summary and figure, the
    summary's SHA-256 then naming another CSV); once they are all staged, a SIGINT waits for
    the renames and is delivered after them, every output new."""
    out = _in_a_main_thread(f"""
import os, signal
from pathlib import Path
import carene.outputs as outputs
d = Path({str(tmp_path)!r})
files = [d / n for n in ("race.csv", "race.summary.json", "race.png")]
for f in files:
    f.write_text("old")
real, calls = outputs._stage, []
def interrupted_at_the_second(path, text, staged):
    calls.append(path)
    if len(calls) == 2:
        raise KeyboardInterrupt
    return real(path, text, staged)
outputs._stage = interrupted_at_the_second
try:
    outputs.write_outputs([(f, "new") for f in files], force=True)
except KeyboardInterrupt:
    print("staging interrupted:", [f.read_text() for f in files], len(list(d.iterdir())))
outputs._stage = real
replace = os.replace
def signalled_replace(a, b):   # a Ctrl-C arriving in the middle of the renames
    if b == files[0]:
        os.kill(os.getpid(), signal.SIGINT)
    return replace(a, b)
os.replace = signalled_replace
try:
    outputs.write_outputs([(f, "new") for f in files], force=True)
except KeyboardInterrupt:
    print("renames interrupted:", [f.read_text() for f in files])
""")
    assert out.splitlines() == ["staging interrupted: ['old', 'old', 'old'] 3",
                                "renames interrupted: ['new', 'new', 'new']"]


def test_an_interrupt_as_a_temporary_file_is_made_leaves_none(tmp_path):
    """A Ctrl-C between the temporary file's making and its name being known (inside
    mkstemp) left a stray hidden file beside the output; it is now held for that moment and
    the file removed, its descriptor closed (the review found it left open)."""
    out = _in_a_main_thread(f"""
import os, signal, tempfile
from pathlib import Path
import carene.outputs as outputs
d = Path({str(tmp_path)!r})
real = tempfile.mkstemp
def signalled_mkstemp(*a, **k):
    made = real(*a, **k)                      # the file exists, its name not yet returned
    os.kill(os.getpid(), signal.SIGINT)
    return made
tempfile.mkstemp = signalled_mkstemp
fds = len(os.listdir("/proc/self/fd"))
try:
    outputs.write_outputs([(d / "polar.csv", "new")])
except KeyboardInterrupt:
    print("interrupted:", sorted(p.name for p in d.iterdir()))
try:
    outputs.write_atomic(d / "polar.csv", "new", force=False)
except KeyboardInterrupt:
    print("interrupted:", sorted(p.name for p in d.iterdir()))
# the descriptor of the file removed is closed too (it was left open, one an interrupt)
print("descriptors left open:", len(os.listdir("/proc/self/fd")) - fds)
""")
    assert out.splitlines() == ["interrupted: []", "interrupted: []", "descriptors left open: 0"]


def test_an_interrupt_once_the_outputs_are_written_says_so(tmp_path):
    """A Ctrl-C that lands while a command's outputs are renamed into place is held until
    they all are, and the one line says they were written (it said "nothing was written"
    over complete, new outputs); exit status 130 all the same."""
    out = _in_a_main_thread(f"""
import contextlib, io, os, signal
from carene.reports.main import main
replace, hit = os.replace, []
def signalled_replace(a, b):
    if not hit:
        hit.append(b)
        os.kill(os.getpid(), signal.SIGINT)
    return replace(a, b)
os.replace = signalled_replace
err = io.StringIO()
with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
    code = main(["init", {str(tmp_path / "c")!r}])
print(code, bool(hit), repr(err.getvalue()))
""")
    assert out.strip() == "130 True 'error: interrupted; its outputs were all written before it\\n'"
    assert (tmp_path / "c" / "campaign.toml").is_file() and (tmp_path / "c" / "boat.toml").is_file()


def test_the_hold_holds_with_another_thread_running(tmp_path):
    """The kernel gives a process's SIGINT to any thread that does not block it (a BLAS
    pool's, with OPENBLAS_NUM_THREADS set): the thread mask alone let the interrupt through
    in the middle of the renames, one output new and two old (the second review's case)."""
    out = _in_a_main_thread(f"""
import os, signal, threading, time
from pathlib import Path
import carene.outputs as outputs
threading.Thread(target=lambda: time.sleep(5), daemon=True).start()
d = Path({str(tmp_path)!r})
files = [d / n for n in ("polar.csv", "polar.summary.json", "polar.pol")]
for f in files:
    f.write_text("old")
replace = os.replace
def signalled_replace(a, b):
    if b == files[1]:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
    return replace(a, b)
os.replace = signalled_replace
try:
    outputs.write_outputs([(f, "new") for f in files], force=True)
except KeyboardInterrupt:
    print([f.read_text() for f in files])
""")
    assert out.strip() == "['new', 'new', 'new']"
