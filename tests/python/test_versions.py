"""Versions: the firmware and protocol versions the Version frame reports
(firmware/include/epac/epac_version.h) are the newest entry of CHANGELOG.md,
and that entry records the digest of the protocol (firmware/protocol/
epac.dbc: every message, signal and choice; comments left out).  A change
of the DBC changes the digest, so this test fails until the protocol
version is bumped and the change is written down."""
import hashlib
import json
import re
from pathlib import Path

import cantools

ROOT = Path(__file__).resolve().parents[2]
HEADING = re.compile(r"^## \[(\d+)\.(\d+)\.(\d+)\] .*protocol (\d+)", re.M)


def dbc_digest(path):
    """First 16 hex digits of the SHA-256 of the DBC's messages, signals and
    choices in a canonical JSON form."""
    db = cantools.database.load_file(str(path))
    out = []
    for m in sorted(db.messages, key=lambda m: m.frame_id):
        sigs = []
        for s in m.signals:
            choices = sorted((int(k), str(v)) for k, v in (s.choices or {}).items())
            sigs.append([s.name, s.start, s.length, s.byte_order, s.is_signed, s.is_float,
                         s.scale, s.offset, s.minimum, s.maximum, s.unit, choices])
        out.append([m.frame_id, m.name, m.length, sigs])
    return hashlib.sha256(json.dumps(out, sort_keys=True).encode()).hexdigest()[:16]


def firmware_versions():
    text = (ROOT / "firmware" / "include" / "epac" / "epac_version.h").read_text()
    get = lambda name: int(re.search(rf"#define {name} (\d+)u", text).group(1))
    return ((get("EPAC_FW_VERSION_MAJOR"), get("EPAC_FW_VERSION_MINOR"),
             get("EPAC_FW_VERSION_PATCH")), get("EPAC_PROTOCOL_VERSION"))


def newest_entry():
    text = (ROOT / "CHANGELOG.md").read_text()
    m = HEADING.search(text)
    assert m, "CHANGELOG.md has no '## [x.y.z] ... protocol N' heading"
    nxt = HEADING.search(text, m.end())
    return m, text[m.end():nxt.start() if nxt else len(text)]


def test_newest_changelog_entry_is_the_firmware_and_protocol_version():
    (fw, proto) = firmware_versions()
    m, _ = newest_entry()
    assert tuple(int(g) for g in m.groups()[:3]) == fw
    assert int(m.group(4)) == proto


def test_the_newest_entry_records_the_protocol_as_it_is():
    _, body = newest_entry()
    rec = re.search(r"DBC digest: `([0-9a-f]{16})`", body)
    assert rec, "the newest CHANGELOG entry must say 'DBC digest: `...`'"
    assert rec.group(1) == dbc_digest(ROOT / "firmware" / "protocol" / "epac.dbc"), (
        "firmware/protocol/epac.dbc changed: bump EPAC_PROTOCOL_VERSION (and the "
        "firmware version), add a CHANGELOG.md entry with the new digest "
        f"{dbc_digest(ROOT / 'firmware' / 'protocol' / 'epac.dbc')}")


def test_versions_only_grow():
    text = (ROOT / "CHANGELOG.md").read_text()
    entries = [tuple(int(g) for g in m.groups()) for m in HEADING.finditer(text)]
    assert len(entries) >= 2
    for newer, older in zip(entries, entries[1:]):
        assert newer[:3] > older[:3] and newer[3] >= older[3]
