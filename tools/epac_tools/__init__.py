"""Host-side tools for epac, the adaptive friction compensator.

One module per job, one console command per module:

* ``epac_tools.gains``  -> ``epac-gains``: observer/controller gain checks
  (observability, Hurwitz, SPR with a KYP certificate, the paper's
  sufficient stability inequalities) and pole placement.

Shared pieces that every tool should use rather than redefine:

* ``epac_tools.model``  -- the paper's parameter defaults, their units and
  valid ranges, the state-space matrices of eqs. (9)-(12), and the text
  formats in which parameters travel to the SIL harness and the drive.
* ``epac_tools.cli``    -- argparse helpers (one ``--NAME`` option per
  parameter) and the exit-code convention (0 pass, 1 check failed,
  2 bad input).
"""

__version__ = "0.1.0"
