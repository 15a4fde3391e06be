"""Exit codes and the errors that end a tool, shared by every epac tool.

Exit codes, one table for all tools:
  0    done, every check passed
  1    a check failed (the tool still prints what it found)
  2    bad input (the message names the option, file or line, and the rule)
  3-6  epac-master only: the bus (3), a silent node (4), the drive in
       Fault/QuickStop or refusing a state change (5), a ParamResponse
       other than Ok (6)
  130  interrupted (Ctrl-C or SIGTERM)

A tool raises ``ToolError(code, message)`` (or ``BadInput(message)``) and
``cli.run_main`` prints ``PROG: error: message`` and returns the code.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_BUS = 3          # epac-master: the bus cannot be opened or fails
EXIT_SILENT = 4       # epac-master: no heartbeat (or no answer) in time
EXIT_DRIVE = 5        # epac-master: drive in Fault/QuickStop, or refusing
EXIT_PARAM = 6        # epac-master: a ParamResponse other than Ok
EXIT_INTERRUPTED = 130


class ToolError(Exception):
    """An error that ends the command with ``code`` and ``message``."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code
        self.message = message


class BadInput(ToolError):
    """Input the tool cannot work with; the CLI exits with EXIT_BAD_INPUT."""

    def __init__(self, message: str):
        super().__init__(EXIT_BAD_INPUT, message)
