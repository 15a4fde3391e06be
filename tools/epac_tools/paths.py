"""Where the tools find the repository files they read (the DBC, the
firmware's default parameters, its build-time config): one rule for all of
them; and the numbered lines of a text file the user names
(``numbered_lines``).

Order: an explicit path (an option such as --dbc) if given, then the
environment variable if set (either must name an existing file), then the
file at its path in the repository that holds this package
(tools/epac_tools/ -> ../../), then the same relative path searched upwards
from the current directory. BadInput names every place tried.
"""

from __future__ import annotations

import os
import pathlib
from typing import Iterator

from .errors import BadInput

#: The repository files the tools read, relative to the repository root.
DBC_RELATIVE = pathlib.PurePath("firmware", "protocol", "epac.dbc")
DEFAULTS_RELATIVE = pathlib.PurePath("firmware", "include", "epac", "epac_defaults.h")
CONFIG_RELATIVE = pathlib.PurePath("firmware", "include", "epac", "epac_config.h")


def find_repo_file(relative: pathlib.PurePath, env: str,
                   explicit: str | os.PathLike | None = None,
                   label: str = "file", option: str | None = None) -> pathlib.Path:
    """The file to read, located as the module docstring says.

    ``label`` names the file in messages ("DBC file"); ``option`` is the
    command-line option that gives it, for the hint ("--dbc").
    """
    if explicit is not None:
        p = pathlib.Path(explicit)
        if not p.is_file():
            raise BadInput(f"{p}: {label} not found")
        return p
    value = os.environ.get(env)
    if value:
        p = pathlib.Path(value)
        if not p.is_file():
            raise BadInput(f"{p} (${env}): {label} not found")
        return p
    tried = []
    here = pathlib.Path(__file__).resolve().parent
    cwd = pathlib.Path.cwd()
    candidates = [parent / relative for parent in here.parents]
    candidates += [parent / relative for parent in [cwd, *cwd.parents]]
    for p in candidates:
        if p.is_file():
            return p
        tried.append(str(p))
    how = (f"give {option} PATH or set ${env}" if option else f"set ${env}=PATH")
    raise BadInput(f"{relative.name} not found ({how}); tried: "
                   + ", ".join(dict.fromkeys(tried)))


def numbered_lines(path: str | os.PathLike,
                   error: type[Exception] = BadInput) -> Iterator[tuple[int, str]]:
    """(line number from 1, line) of the UTF-8 text file path;
    ``error("PATH: cannot open: REASON")`` when it cannot be opened."""
    try:
        fh = open(path, encoding="utf-8")
    except OSError as exc:
        raise error(f"{path}: cannot open: {exc.strerror}") from None
    with fh:
        yield from enumerate(fh, 1)
