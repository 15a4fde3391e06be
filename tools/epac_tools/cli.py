"""Command-line helpers shared by the epac tools.

Exit codes, the same for every tool:
  0  everything checked passed
  1  a check failed (the tool still prints what it found)
  2  bad input (message on stderr names the option and the rule)
"""

from __future__ import annotations

import argparse
import math
import re

from .model import PARAM_SPECS, Params, validate

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2


class BadInput(Exception):
    """Input the tool cannot work with; the CLI exits with EXIT_BAD_INPUT."""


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


def finite_float(text: str) -> float:
    """argparse type: a finite float (NaN and infinities are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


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


def params_from_args(args: argparse.Namespace,
                     base: Params | None = None) -> Params:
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
