"""Host-side tools for epac, the adaptive friction compensator.

Commands (one console script each, ``[project.scripts]`` in pyproject.toml):

* ``epac_tools.gains``  -> ``epac-gains``: observer/controller gain checks
  (observability, Hurwitz, SPR with a KYP certificate, the paper's
  sufficient stability inequalities) and pole placement; the math is
  ``epac_tools.design``.
* ``epac_tools.master`` -> ``epac-master``: the CAN bus master (run a
  scenario, state commands, parameters, version, monitor); built from
  ``link`` (bus, log, reception), ``runstats`` (the run summary) and
  ``commands`` (one function per sub-command).
* ``epac_tools.log``    -> ``epac-log``: decode, report, plot, compare,
  convert CAN logs and write a DBC for the whole bus; built from ``logio``
  (streaming readers and writers, frames or numpy batches), ``logreport``
  (the report of a log), ``logstats`` (bus load, statistics, SIL traces),
  ``logplot`` (figures) and ``busdbc`` (the bus DBC).
* ``epac_tools.compare`` -> ``epac-compare``: every control mode side by
  side on the same SIL runs (epac-sil, epac-mc), best PI by a k_i sweep.

Shared pieces that every tool uses rather than redefines:

* ``errors``   -- the exit codes of all tools and ToolError / BadInput;
* ``cli``      -- ``run_main`` (the one main loop: error printing, exit
  codes, Ctrl-C), an ArgumentParser that takes negative numbers, argparse
  types, one ``--NAME`` option per model parameter;
* ``paths``    -- where the repository files (the DBC, the defaults header)
  are found, with an environment override;
* ``model``    -- the paper's parameters (defaults read from the firmware's
  epac_defaults.h), their units and valid ranges, the state-space matrices
  of eqs. (9)-(12), and the text formats in which parameters travel to the
  SIL harness and the drive;
* ``protocol`` -- the CAN id constants, the DBC, the one id -> message
  decoder (``Decoder``) and ``Protocol`` (encode/decode for any node);
* ``seq``      -- the one tracker of the modulo-256 Seq and Counter;
* ``scenario`` -- the desired-velocity scenarios, as sil/sil_scenario.c.
"""

__version__ = "0.1.0"
