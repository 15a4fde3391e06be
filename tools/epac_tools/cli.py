"""Command-line pieces shared by the epac tools.

* ``run_main`` -- the one main loop of every CLI: parse, run, print
  ``PROG: error: ...`` for a ToolError and return its code, 130 on Ctrl-C,
  quiet on a closed stdout pipe; ``--help`` and usage errors return
  argparse's code (0, 2) instead of exiting;
* ``ArgumentParser`` -- argparse that takes negative numbers (-1e9, -3+2j)
  for values;
* argparse types ``finite_float``, ``positive_float``;
* ``json_safe`` -- a document for strict JSON output (no NaN or infinity);
* one ``--NAME VALUE`` option per model parameter (``add_param_options``,
  ``params_from_args``).

Exit codes (errors.py has the table): 0 pass, 1 a check failed, 2 bad input,
3-6 epac-master's bus/node/drive/parameter failures, 130 interrupted.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from typing import Any, Callable, Sequence

from .errors import (EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_INTERRUPTED,
                     EXIT_OK, BadInput, ToolError)
from .model import PARAM_SPECS, Params, validate

__all__ = ["EXIT_OK", "EXIT_CHECK_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED",
           "ToolError", "BadInput", "NEGATIVE_NUMBER", "ArgumentParser", "run_main",
           "finite_float", "positive_float", "json_safe", "write_json", "add_param_options",
           "params_from_args"]

#: What argparse must take for a (negative) number, not for an option:
#: '-' then a digit or '.digit' (-5, -1e9, -.5, -3+2j), or -inf / -nan so
#: that the type check can name the rule. None of the tools has an option
#: that starts like that.
NEGATIVE_NUMBER = re.compile(r"^-(?:\.?\d|inf(?:inity)?$|nan$)", re.IGNORECASE)


class ArgumentParser(argparse.ArgumentParser):
    """argparse.ArgumentParser that takes every negative number for a value.

    Plain argparse only knows -5 and -0.5 as numbers: '--l1 -1e9' or
    '--place -3+2j -3-2j' fail with 'expected one argument' although
    '--l1=-1e9' works, and '-inf' would even be read as '-i nf'.
    Sub-parsers are made with the same class.
    """

    def _parse_optional(self, arg_string):
        if NEGATIVE_NUMBER.match(arg_string) and \
                arg_string not in self._option_string_actions:
            return None                      # a value (positional)
        return super()._parse_optional(arg_string)


def run_main(prog: str, build_parser: Callable[[], argparse.ArgumentParser],
             body: Callable[[argparse.Namespace], int],
             argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` (default sys.argv[1:]) and run ``body(args)``.

    Returns the exit status: body's, argparse's for --help (0) and bad usage
    (2), a ToolError's code (its message printed as 'PROG: error: ...' on
    stderr), 130 on KeyboardInterrupt ('PROG: interrupted'), 0 when stdout
    is a pipe that was closed (epac-log report ... | head).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:               # argparse: --help or bad usage
            return int(exc.code) if exc.code is not None else EXIT_OK
        return body(args)
    except ToolError as exc:
        print(f"{prog}: error: {exc.message}", file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader went away: nothing more to say, and no second error
        # when Python flushes stdout at exit.
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_OK


def finite_float(text: str) -> float:
    """argparse type: a finite float (NaN and infinities are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0."""
    value = finite_float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got "
                                         f"{text!r}")
    return value


def json_safe(x: Any) -> Any:
    """x with every non-finite float as None (strict JSON: a figure without
    a bound becomes null); tuples become lists."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    return x


def write_json(dest: str, doc: Any) -> None:
    """doc as strict JSON (json_safe) into the file dest, or stdout for "-";
    BadInput naming the file when it cannot be written."""
    import json
    text = json.dumps(json_safe(doc), indent=2, allow_nan=False) + "\n"
    if dest == "-":
        sys.stdout.write(text)
        return
    try:
        with open(dest, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as exc:
        raise BadInput(f"cannot write {dest}: {exc.strerror}") from None


def add_param_options(parser: argparse.ArgumentParser,
                      title: str = "plant/model parameters and gains "
                                   "(SI units; default: the paper's)"
                      ) -> None:
    """One ``--NAME VALUE`` option per parameter of ``model.PARAM_SPECS``.

    The paper's symbols f_m and f_M are accepted as ``--fm`` / ``--fM`` too.
    Range checks happen in ``params_from_args`` so that the message can name
    the rule, not just the type.
    """
    group = parser.add_argument_group(title)
    aliases = {"fc": ["--fm"], "fs": ["--fM"]}
    for spec in PARAM_SPECS:
        flags = [f"--{spec.name}"] + aliases.get(spec.name, [])
        group.add_argument(
            *flags, dest=f"param_{spec.name}", type=float, default=None,
            metavar="VALUE",
            help=f"{spec.text} "
                 f"[{'dimensionless' if spec.unit == '1' else spec.unit}] "
                 f"(default {spec.default:g})")


def params_from_args(args: argparse.Namespace, base: Params | None = None) -> Params:
    """Params from the options, starting at ``base`` (the paper's).

    Raises BadInput with a readable message when a value is out of range.
    """
    base = base or Params()
    changes = {}
    for spec in PARAM_SPECS:
        value = getattr(args, f"param_{spec.name}", None)
        if value is not None:
            changes[spec.name] = value
    params = base.replace(**changes)
    try:
        validate(params)
    except ValueError as exc:
        raise BadInput(str(exc)) from None
    return params
