"""Interrupts and terminations (issue 19): Ctrl-C (SIGINT) during fit, vpp and sweep ends
with status 130, SIGTERM with 143, one line on stderr, no output (complete or partial, nor
a temporary file), and no process left behind (the sweep's workers included). Each command
runs in its own process group, given work long enough to be caught in the middle; the signal
goes once the command has spent some CPU time past its imports."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "data"
CARENE = [sys.executable, "-c", "from carene.reports.cli import run; run()"]


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process (Linux /proc)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _group(pgid: int) -> list[int]:
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                if os.getpgid(int(p.name)) == pgid:
                    out.append(int(p.name))
            except OSError:
                pass
    return out


def _interrupt(args, cwd, sig, cpu_before_s: float, timeout_s: float = 60.0):
    proc = subprocess.Popen(CARENE + args, cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True,
                            env={**os.environ, "COLUMNS": "200"})
    t0 = time.monotonic()
    # The whole group's CPU: a sweep's parent waits while its workers compute.
    while sum(map(_cpu_s, _group(proc.pid))) < cpu_before_s and proc.poll() is None:
        assert time.monotonic() - t0 < timeout_s, "the command never got going"
        time.sleep(0.05)
    assert proc.poll() is None, "the command finished before the signal: give it more work"
    os.killpg(proc.pid, sig) if sig == signal.SIGINT else os.kill(proc.pid, sig)
    try:
        out, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    deadline = time.monotonic() + 10       # the pool's resource tracker ends on its own
    while _group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = _group(proc.pid)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    return proc.returncode, err.decode(), left


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    from carene.reports.cli import main

    d = tmp_path_factory.mktemp("interrupts")
    assert main(["init", str(d)]) == 0
    shutil.copy(DATA / "measured.csv", d / "measured.csv")
    assert main(["scale", str(d / "campaign.toml"), str(d / "measured.csv"), "--out",
                 str(d / "fullscale.csv"), "--json"]) == 0
    return d


def _outputs(d: Path, name: str) -> list:
    """Files of the output's stem: the output, its summary, its temporary files."""
    return sorted(p.name for p in d.iterdir() if name.split(".")[0] in p.name)


# Each command's work outlasts its CPU threshold several times over (issue 20 made the fit
# fast: 40 folds at order 3 took 1.5 s of CPU, under the 1.8 s the signal waits for).
CASES = [
    ("fit", ["fit", "campaign.toml", "fullscale.csv", "--order", "3", "--folds", "200", "--out",
             "hull_x.json"], "hull_x.json", 1.8),
    ("vpp", ["vpp", "boat.toml", "--tws", "4:20:0.25", "--twa", "30:180:0.5", "--out",
             "polar_x.csv", "--polar-file", "polar_x.pol"], "polar_x.csv", 2.0),
    ("sweep", ["sweep", "boat.toml", "boat.toml", "boat.toml", "--tws", "4:20:0.5", "--twa",
               "30:180:1", "--workers", "2", "--out", "sweep_x.csv"], "sweep_x.csv", 3.5),
]


@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("name, args, out, cpu", CASES, ids=[c[0] for c in CASES])
def test_interrupt_exits_with_the_signal_status_and_leaves_nothing(work, name, args, out, cpu,
                                                                   sig, status):
    tag = f"_{sig.name}"       # each case its own output: one failure does not cascade
    args = [a.replace("_x.", f"{tag}.") for a in args]
    out = out.replace("_x.", f"{tag}.")
    code, err, left = _interrupt(args, work, sig, cpu)
    assert code == status, err
    assert err.count("\n") == 1 and err.startswith("error: "), err
    assert "Traceback" not in err
    assert _outputs(work, out) == [], "a partial output was left"
    assert left == [], f"processes left running: {left}"
