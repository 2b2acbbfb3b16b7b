"""The package's wire contract against docs/protocol.md: this test parses the
document's tables (payloads, enumerations, services, QoS, limits) and holds
`rtik.wire` to them, field by field. shared-types/tests/protocol_doc.rs holds the
Rust definitions to the same tables, so the Python, the document and the Rust
cannot drift apart."""
import ctypes
import pathlib
import re

import pytest

import rtik
from rtik import wire

DOC = (pathlib.Path(__file__).resolve().parents[2] / "docs" / "protocol.md").read_text()


def payload_tables(doc):
    """`### Name (`rtik::Name`, N bytes, alignment A)` -> (type name, size, align, rows)."""
    tables, current = {}, None
    for line in doc.splitlines():
        if line.startswith("### "):
            current = None
            m = re.match(r"### (\w+) \(`(rtik::\w+)`, (\d+) bytes, alignment (\d+)\)", line)
            if m:
                current = m.group(1)
                tables[current] = (m.group(2), int(m.group(3)), int(m.group(4)), [])
        elif current:
            cells = [c.strip() for c in line.split("|")]
            if len(cells) >= 5 and cells[3].isdigit():
                tables[current][3].append((cells[1], cells[2], int(cells[3])))
    return tables


def enum_table(doc, heading):
    rows, inside = [], False
    for line in doc.splitlines():
        if line.startswith("### "):
            inside = line[4:].strip() == heading
        elif inside:
            cells = [c.strip() for c in line.split("|")]
            if len(cells) >= 4 and cells[1].isdigit():
                rows.append((int(cells[1]), cells[2]))
    return rows


def doc_type(ct):
    """The document's spelling of a ctypes type: u32, f64, [f64; 16], Percentiles..."""
    if issubclass(ct, ctypes.Array):
        return f"[{doc_type(ct._type_)}; {ct._length_}]"
    if issubclass(ct, ctypes.Structure):
        return ct.__name__
    names = {ctypes.c_uint8: "u8", ctypes.c_uint32: "u32", ctypes.c_uint64: "u64",
             ctypes.c_double: "f64"}
    return names[ct]


def test_the_parser_finds_every_table():
    tables = payload_tables(DOC)
    assert set(tables) == {p.__name__ for p in wire.PAYLOADS}, sorted(tables)
    for heading in wire.ENUMS:
        assert enum_table(DOC, heading), f"no `{heading}` table in docs/protocol.md"


@pytest.mark.parametrize("payload", wire.PAYLOADS, ids=lambda p: p.__name__)
def test_payload_matches_its_table_field_by_field(payload):
    type_name, size, align, rows = payload_tables(DOC)[payload.__name__]
    assert payload.type_name() == type_name
    assert ctypes.sizeof(payload) == size, f"{payload.__name__}: size"
    assert ctypes.alignment(payload) == align, f"{payload.__name__}: alignment"
    ours = [(name, doc_type(ct), getattr(payload, name).offset) for name, ct in payload._fields_]
    assert ours == rows, f"{payload.__name__}: fields, types and offsets"
    # no padding: each field ends where the next begins, the last at the size
    for (name, ct), nxt in zip(payload._fields_, [r[2] for r in rows[1:]] + [size]):
        assert getattr(payload, name).offset + ctypes.sizeof(ct) == nxt, name


@pytest.mark.parametrize("heading", list(wire.ENUMS))
def test_enumeration_matches_its_table(heading):
    enum = wire.ENUMS[heading]
    assert [(int(m), str(m)) for m in enum] == enum_table(DOC, heading)
    for m in enum:
        assert enum.parse(str(m)) is m and enum.parse(int(m)) is m
    with pytest.raises(ValueError, match="use one of"):
        enum.parse("no such name")


def test_versions_and_constants_are_the_documented_ones():
    assert set(re.findall(r"must be (\d+) \(`LAYOUT_VERSION`\)", DOC)) == {str(rtik.LAYOUT_VERSION)}
    assert f"| {rtik.LAYOUT_VERSION} | " in DOC, "the layout history lists this version"
    assert f"iceoryx2 **{wire.ICEORYX2_VERSION}**" in DOC
    assert f"Python `iceoryx2=={wire.ICEORYX2_VERSION}`" in DOC
    req = (pathlib.Path(__file__).resolve().parents[1] / "requirements.txt").read_text()
    assert f"iceoryx2=={wire.ICEORYX2_VERSION}" in req.split()
    for name in ("MIN_SPEED", "UNIT_QUATERNION_TOLERANCE", "MAX_COORDINATE",
                 "DEFAULT_TIMEOUT_NS", "MAX_TIMEOUT_NS"):
        row = next((l for l in DOC.splitlines() if l.startswith(f"| {name} |")), None)
        assert row, f"no row for {name}"
        assert float(row.split("|")[2]) == getattr(wire, name), name
    assert "1 = position, 2 = velocity, 4 = effort" in DOC
    assert (wire.STATE_POSITION, wire.STATE_VELOCITY, wire.STATE_EFFORT) == (1, 2, 4)
    # MAX_JOINTS and the name lengths are the array lengths of the tables
    t = payload_tables(DOC)
    assert ("q", f"[f64; {wire.MAX_JOINTS}]", 56) in t["JointCommand"][3]
    assert ("model_name", f"[u8; {wire.MODEL_NAME_LEN}]", 248) in t["Status"][3]
    assert ("joint_names", f"[[u8; {wire.JOINT_NAME_LEN}]; {wire.MAX_JOINTS}]", 248) in t["ModelInfo"][3]


def test_services_and_qos_are_the_documented_rows():
    rows = {}
    for line in DOC.splitlines():
        cells = [c.strip() for c in line.split("|")]
        if len(cells) == 10 and cells[1].startswith("`I/"):
            rows[cells[1].strip("`")[2:]] = cells[2:9]
    assert set(rows) == set(wire.SERVICES), rows
    for name, (payload, q) in wire.SERVICES.items():
        assert rows[name] == [f"`{payload.type_name()}`", str(q.max_publishers),
                              str(q.max_subscribers), str(q.max_nodes), str(q.subscriber_buffer),
                              str(q.history), "yes" if q.safe_overflow else "no"], name
    events = {}
    for line in DOC.splitlines():
        cells = [c.strip() for c in line.split("|")]
        if len(cells) == 7 and cells[1].startswith("`I/"):
            events[cells[1].strip("`")[2:]] = cells[2:6]
    assert set(events) == set(wire.EVENT_SERVICES) == {"joint_state_ready"}
    q = wire.JOINT_STATE_READY_QOS
    assert events["joint_state_ready"] == [str(q.max_notifiers), str(q.max_listeners),
                                           str(q.max_nodes), "0 (any)"]
    assert f"table's: {wire.MAX_OBSERVERS} subscribers" in DOC
    assert f"and {wire.MAX_NODES} nodes (processes) per service" in DOC
    assert wire.service_name("I", wire.JOINT_STATE_READY) == "I/joint_state_ready"
    assert [wire.service_name("rtik", s) for s in wire.SERVICES] == [
        "rtik/target", "rtik/halt", "rtik/command", "rtik/status", "rtik/model",
        "rtik/joint_state"]


def test_bad_instance_and_service_names_are_refused_clearly():
    for ok in ("rtik", "t-1_a.b", "x" * 64):
        wire.check_instance(ok)
    for bad in ("", "a/b", "a b", "x" * 65, "é"):
        with pytest.raises(ValueError, match="use letters, digits"):
            wire.check_instance(bad)
    with pytest.raises(ValueError, match="unknown rtik service `nope`: use one of target"):
        wire.service_name("rtik", "nope")


def test_model_hash_is_fnv1a_over_the_documented_bytes():
    m = wire.ModelInfo()
    m.layout_version, m.joint_count = wire.LAYOUT_VERSION, 2
    m.name[:4] = list(b"test")
    m.reach = 1.5
    # FNV-1a of the bytes, computed here independently of ModelInfo.compute_hash
    raw = bytes(m)
    data = raw[4:8] + raw[8:40] + raw[48:]
    h = 0xCBF29CE484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) % 2**64
    assert m.compute_hash() == h
    m2 = m.copy()
    m2.upper[1] = 1.0
    assert m2.compute_hash() != h, "a field after `hash` changes it"
    m3 = m.copy()
    m3.hash = 7
    assert m3.compute_hash() == h, "the hash field itself is not hashed"
