"""The command line's option coercion without pydantic (carene.reports.coercion) gives what
typer's own gives, value for value and error for error, and the commands start light: a
fresh interpreter running them imports no pydantic, no CasADi, no matplotlib (and `--help`
no numpy or pandas)."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

typer_coercion = pytest.importorskip("typer._coercion")

#: Texts a user may give an option: plain numbers and everything the fast path leaves to
#: typer (signs, spaces, underscores, exponents, words, out of range, empty).
TEXTS = ["0", "7", "-3", "007", "-0", "12345678901234567890", "2.5", "-1.25", "10.0", "+7",
         " 7", "7 ", "1_000", "1e3", ".5", "5.", "inf", "nan", "abc", "", "0x10", "true",
         "no", "1,2", "4:20:2", "hull.json", "-", "~/a b", "１２", "a\x00b"]
#: Values that are not text: a command's defaults and what click passes for flags and lists.
VALUES = [0, 1, 10, -1, 2.0, 5.5, True, False, ("a.toml", "b.toml"), ["x.json"], ()]


def _all_params():
    import typer.main

    from carene.reports.cli import app

    group = typer.main.get_command(app)
    stack, out = [("carene", group)], []
    while stack:
        name, cmd = stack.pop()
        out.extend((name, p) for p in cmd.params if hasattr(p, "type_descriptor"))
        for sub, c in getattr(cmd, "commands", {}).items():
            stack.append((f"{name} {sub}", c))
    return group, out


def _outcome(runtime, value, param, ctx):
    """(type, value) or ("error", message) of a coercion."""
    from typer._click.exceptions import BadParameter

    try:
        v = runtime.coerce(value, param=param, ctx=ctx)
    except BadParameter as e:
        return ("error", e.format_message())
    return (type(v), repr(v))   # repr: nan equals nan


def test_every_parameter_coerces_as_typer_does(tmp_path, monkeypatch):
    """For every parameter of every command, each text and value gives the same value of the
    same type, or the same error message, through carene's coercion and through typer's own
    (pydantic's TypeAdapters)."""
    from typer._click import Context

    from carene.reports.coercion import _CertainOrTyper

    monkeypatch.chdir(tmp_path)
    (tmp_path / "hull.json").write_text("{}")
    group, params = _all_params()
    assert len(params) > 100
    compared = 0
    for name, p in params:
        d = p.type_descriptor
        ours = _CertainOrTyper(d.parameter_info, d.annotation, d)
        theirs = typer_coercion.build_runtime_param(d)
        ctx = Context(group, info_name=name)
        for value in TEXTS + VALUES:
            if (p.multiple or p.nargs == -1) and isinstance(value, str):
                value = (value,)
            assert _outcome(ours, value, p, ctx) == _outcome(theirs, value, p, ctx), \
                (name, p.name, d.annotation, value)
            compared += 1
    assert compared > 3000


def test_the_fast_path_is_taken_for_plain_values():
    """The values a command is usually given (digits, paths, words, its defaults) never reach
    typer's coercion: the point of it (its pydantic adapters were 0.1 s of `carene fit`)."""
    from carene.reports import coercion

    group, params = _all_params()
    by_type = {}
    for _, p in params:
        by_type.setdefault(p.type_descriptor.annotation, p)
    from typer._click import Context

    ctx = Context(group, info_name="carene")
    for annotation, value, expected in ((int, "12", 12), (int, 3, 3), (float, "2.5", 2.5),
                                        (float, 5, 5.0), (str, "ship", "ship"),
                                        (Path, "x.json", Path("x.json"))):
        p = by_type[annotation]
        got = coercion._certain(p.type_descriptor, value, p, ctx)
        assert got is not coercion._UNSURE and got == expected and type(got) is type(expected)
    for annotation, value in ((int, "+1"), (int, "1e3"), (float, "inf"), (int, True)):
        p = by_type[annotation]
        assert coercion._certain(p.type_descriptor, value, p, ctx) is coercion._UNSURE


def _imported(args, prefixes):
    """The modules of ``prefixes`` a fresh interpreter has imported after running carene
    with ``args`` (its status must be 0)."""
    code = ("import sys, io, contextlib\n"
            "from carene.reports.main import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    rc = main({[str(a) for a in args]!r})\n"
            "assert rc == 0, rc\n"
            f"print(sorted({{m.split('.')[0] for m in sys.modules}} & {set(prefixes)!r}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT).stdout
    return ast.literal_eval(out.strip().splitlines()[-1])


HEAVY = ("pydantic", "casadi", "matplotlib", "scipy", "statsmodels", "threadpoolctl")


@pytest.mark.parametrize("args", [["--help"], ["--version"], ["fit", "--help"],
                                  ["vpp", "--help"], ["simulate", "race", "--help"]])
def test_help_imports_nothing_heavy(args):
    """`carene --help` and a command's help are typer and rich alone."""
    assert _imported(args, HEAVY + ("numpy", "pandas")) == []


def test_init_imports_nothing_heavy(tmp_path):
    """`carene init` copies the embedded files: no numpy or pandas either."""
    assert _imported(["init", tmp_path / "d"], HEAVY + ("numpy", "pandas")) == []


def test_fit_imports_only_numpy_and_pandas(tmp_path):
    """`carene fit` reads its CSV with pandas and fits with numpy: no CasADi, matplotlib,
    scipy, pydantic (the option parsing) or the planner's threadpoolctl."""
    full = tmp_path / "fullscale.csv"
    subprocess.run([sys.executable, "-m", "carene.reports.cli", "scale",
                    str(ROOT / "data" / "campaign.toml"), str(ROOT / "data" / "measured.csv"),
                    "--out", str(full)], check=True, capture_output=True)
    args = ["fit", ROOT / "data" / "campaign.toml", full, "--order", "1", "--folds", "2",
            "--responses", "ct", "--out", tmp_path / "hull.json"]
    assert _imported(args, HEAVY) == []
