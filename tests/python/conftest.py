"""pytest setup for the epac Python tools.

The package is normally installed editable into .venv (make test-py); putting
tools/ on sys.path as well lets the tests run from a bare checkout too.
"""

import pathlib
import sys

TOOLS_DIR = pathlib.Path(__file__).resolve().parents[2] / "tools"
if str(TOOLS_DIR) not in sys.path:
    sys.path.insert(0, str(TOOLS_DIR))
