"""The command line's option values turned into Python values without pydantic where the answer
is certain, typer's own coercion everywhere else: the same values, the same errors.

typer 0.2x coerces every parameter's value (defaults included) through a pydantic
``TypeAdapter`` built on first use (``typer._coercion.build_runtime_param``); on this project's
2-core machine importing pydantic and building the adapters of ``carene fit``'s 13 options
took 0.08-0.1 s of a 1 s command, for values such as ``"2"`` and ``Path("hull.json")``.

:class:`CommandGroup` (the ``cls`` of carene's ``typer.Typer``) hands each command it resolves
a coercion of its own (:func:`prefill`, filling the slot typer keeps for the one it would
build): a path is ``pathlib.Path(text)`` checked by typer's own ``coerce_cli_path`` (what
typer's path adapter calls, pydantic turning the text into a Path first, as ``Path(text)``
does); a string stays itself; an integer or a float already of its type, or written as plain
digits (``-?[0-9]+``, ``-?[0-9]+(.[0-9]+)?``), is ``int(text)``/``float(text)`` (what pydantic
gives for those, correctly rounded) within the option's ``min``/``max``. Anything else (a
value out of range, ``1e3``, ``+2``, ``abc``, a bool given as text) goes to typer's own
coercion, built then: its value or its error message, as before
(``tests/test_cli_coercion.py`` checks both ways on every parameter of every command).

With a typer that has no such coercion (before 0.2x: click's own types) nothing is changed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from typer.core import TyperGroup

try:  # typer >= 0.2x: the runtime coercion through pydantic
    from typer._coercion import RuntimeParam, build_runtime_param
    from typer._param_types import coerce_cli_path
except ImportError:  # pragma: no cover - older typer: click's types, nothing to replace
    RuntimeParam = None

__all__ = ["CommandGroup", "prefill"]

_INT = re.compile(r"-?[0-9]+")
_FLOAT = re.compile(r"-?[0-9]+(\.[0-9]+)?")
#: Not a certain answer: typer's own coercion decides.
_UNSURE = object()


def _number(annotation, info, value):
    """An int or float option's value where it is certain, else :data:`_UNSURE`."""
    if isinstance(value, bool) or info.clamp:
        return _UNSURE
    if annotation is int and isinstance(value, int):
        number = value
    elif annotation is float and isinstance(value, (int, float)):
        number = float(value)
    elif isinstance(value, str) and (_INT if annotation is int else _FLOAT).fullmatch(value):
        number = annotation(value)
    else:
        return _UNSURE
    if (info.min is not None and number < info.min) or (info.max is not None and number > info.max):
        return _UNSURE   # typer's message for the bound
    return number


def _path(info, value, param, ctx):
    """A path option's value (typer's checks of it), else :data:`_UNSURE`."""
    if isinstance(value, str):
        value = Path(value)
    if not isinstance(value, Path):
        return _UNSURE
    try:
        return coerce_cli_path(value, info, path_type=Path, param=param, ctx=ctx)
    except ValueError:   # an embedded NUL: typer's adapter turns it into its own message
        return _UNSURE
    except TypeError:    # a typer whose coerce_cli_path takes other arguments: its own way
        return _UNSURE


def _certain(descriptor, value, param, ctx):
    """The coerced value where the rules above give it, else :data:`_UNSURE`."""
    annotation, info = descriptor.annotation, descriptor.parameter_info
    if info.parser is not None or descriptor.file_annotation is not None:
        return _UNSURE
    if annotation is str:
        return value if isinstance(value, str) else _UNSURE
    if annotation in (int, float):
        return _number(annotation, info, value)
    if annotation is Path and info.path_type is None:
        return _path(info, value, param, ctx)
    if annotation == list[Path] and info.path_type is None and isinstance(value, (list, tuple)):
        items = [_path(info, v, param, ctx) for v in value]
        return _UNSURE if any(v is _UNSURE for v in items) else items
    return _UNSURE


if RuntimeParam is not None:
    @dataclass(frozen=True)
    class _CertainOrTyper(RuntimeParam):
        """The certain value (:func:`_certain`), else typer's own coercion's."""

        descriptor: Any = None

        def _coerce_value(self, value, param, ctx):
            out = _certain(self.descriptor, value, param, ctx)
            if out is _UNSURE:
                out = build_runtime_param(self.descriptor)._coerce_value(value, param=param,
                                                                          ctx=ctx)
            return out


def prefill(command, ctx=None) -> None:
    """Give each parameter of ``command`` (its help option too, given the ``ctx`` it is
    resolved in) that typer would coerce through pydantic the coercion above (typer fills
    ``_runtime_param`` on first use only)."""
    if RuntimeParam is None:
        return
    params = list(command.params)
    if ctx is not None and hasattr(command, "get_help_option"):
        params.append(command.get_help_option(ctx))   # created once, kept by the command
    for p in params:
        d = getattr(p, "type_descriptor", None)
        if d is not None and getattr(p, "_runtime_param", False) is None:
            try:   # by keyword: a typer whose RuntimeParam fields move keeps its own coercion
                p._runtime_param = _CertainOrTyper(parameter_info=d.parameter_info,
                                                   annotation=d.annotation, descriptor=d)
            except TypeError:
                return


class CommandGroup(TyperGroup):
    """typer's group, whose own options and commands coerce as :func:`prefill` says."""

    def get_params(self, ctx):
        prefill(self, ctx)
        return super().get_params(ctx)

    def get_command(self, ctx, cmd_name):
        command = super().get_command(ctx, cmd_name)
        if command is not None:
            # a subcommand's context takes its help option's names from this one's
            prefill(command, ctx)
        return command
