"""A DBC for the whole bus: the protocol's messages for every chosen node.

firmware/protocol/epac.dbc defines the protocol once, with node 1's ids
(1 << 5 | cmd) and the broadcast Command (0x7E0); a drive N uses N << 5 |
cmd. Tools that read a DBC literally (``cantools decode``, SavvyCAN, a
vendor's bus monitor) then show every other node as "Unknown frame id".
``bus_database`` copies each of node 1's messages to each chosen node, as
``<Message>_N<node>`` with that node's id, signals, value tables, float
types, comments and cycle times unchanged, plus the broadcast Command once
(``epac-log dbc``).
"""

from __future__ import annotations

import copy
from typing import Iterable

import cantools

from .errors import BadInput
from .protocol import BROADCAST_NODE, NODE_MAX, NODE_MIN, NODE_SHIFT, split_id


def parse_nodes(text: str) -> list[int]:
    """'1,2', '1-4,7' or 'all' -> sorted node ids (1..62); BadInput otherwise."""
    text = text.strip().lower()
    if text == "all":
        return list(range(NODE_MIN, NODE_MAX + 1))
    nodes: set[int] = set()
    for part in filter(None, (p.strip() for p in text.split(","))):
        try:
            if "-" in part:
                lo, hi = (int(x, 0) for x in part.split("-", 1))
            else:
                lo = hi = int(part, 0)
        except ValueError:
            raise BadInput(f"--nodes: not a node id or range: {part!r} "
                           "(give e.g. 1,2 or 1-4 or all)") from None
        if not (NODE_MIN <= lo <= hi <= NODE_MAX):
            raise BadInput(f"--nodes: {part!r} is not within {NODE_MIN}..{NODE_MAX} "
                           f"({BROADCAST_NODE} is the broadcast, always included)")
        nodes.update(range(lo, hi + 1))
    if not nodes:
        raise BadInput("--nodes: no node given (e.g. 1,2 or all)")
    return sorted(nodes)


def bus_database(db: cantools.database.Database,
                 nodes: Iterable[int]) -> cantools.database.Database:
    """The DBC of the bus with drives ``nodes`` (see the module docstring)."""
    nodes = list(nodes)
    out = copy.deepcopy(db)
    per_node = [m for m in db.messages if split_id(m.frame_id)[0] == 1]
    others = [copy.deepcopy(m) for m in db.messages if split_id(m.frame_id)[0] != 1]
    messages = []
    for node in nodes:
        for msg in per_node:
            m = copy.deepcopy(msg)
            m.frame_id = node << NODE_SHIFT | split_id(msg.frame_id)[1]
            m.name = f"{msg.name}_N{node}"
            text = msg.comment or ""
            m.comment = f"{text} Node {node}." if text else f"Node {node}."
            messages.append(m)
    out.messages[:] = messages + others
    out.refresh()
    return out


def bus_dbc_text(db: cantools.database.Database, nodes: Iterable[int]) -> str:
    """``bus_database`` as DBC text."""
    return bus_database(db, nodes).as_dbc_string()
