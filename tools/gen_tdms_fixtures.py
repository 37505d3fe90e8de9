#!/usr/bin/env python3
"""Write the TDMS fixtures that src/acquire/tdms.rs is tested against.

Run once (npTDMS >= 1.13, numpy) and commit the output:

    pip install npTDMS numpy
    python3 tools/gen_tdms_fixtures.py fixtures/tdms

Some files are written by npTDMS's own TdmsWriter; the layouts it cannot
write (raw-data-only continuation segments, incremental metadata, several
chunks in one segment, interleaved data, big-endian segments, incomplete last
segments, property types with units) are assembled byte by byte below with
`struct`. Every hand-written file is read back with npTDMS and checked
against the values it was meant to hold, so a mistake in this script fails
here rather than becoming a wrong reference.

EXPECTED.json then records, for every file, what npTDMS reads: the number of
segments, the file and group properties, and per channel its group, name,
TDMS type, values, wf_increment, wf_start_offset and unit_string. Floats are
also given as IEEE-754 bit patterns (`*_bits`), so that the Rust test compares
them exactly whatever JSON float parser it uses.
"""
import json
import math
import struct
import sys
import warnings
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import nptdms
from nptdms import ChannelObject, GroupObject, RootObject, TdmsFile, TdmsWriter
from nptdms.reader import TdmsReader
from nptdms.timestamp import TdmsTimestamp

# ToC flags (NI, "TDMS File Format Internal Structure").
META = 1 << 1
NEW_OBJ_LIST = 1 << 2
RAW = 1 << 3
INTERLEAVED = 1 << 5
BIG_ENDIAN = 1 << 6

# tdsDataType codes and their struct formats.
I8, I16, I32, I64 = 1, 2, 3, 4
U8, U16, U32, U64 = 5, 6, 7, 8
F32, F64 = 9, 10
F32_UNIT, F64_UNIT = 0x19, 0x1A
STRING, BOOL, TIMESTAMP = 0x20, 0x21, 0x44
FMT = {I8: "b", I16: "h", I32: "i", I64: "q", U8: "B", U16: "H", U32: "I",
       U64: "Q", F32: "f", F64: "d", F32_UNIT: "f", F64_UNIT: "d", BOOL: "?"}

NO_DATA = "no data"
SAME = "same as previous"

# 3 786 912 000 s after 1904-01-01 is 2024-01-01T00:00:00Z.
T2024 = 3_786_912_000


# --- Hand-written TDMS bytes ---------------------------------------------

def enc_string(s, e):
    b = s.encode("utf-8")
    return struct.pack(e + "I", len(b)) + b


def enc_value(code, value, e):
    if code == STRING:
        return enc_string(value, e)
    if code == TIMESTAMP:
        seconds, fractions = value
        # LabVIEW stores the timestamp as one 128-bit fixed-point number, so
        # in a little-endian segment the fractions come first and in a
        # big-endian one the seconds do (npTDMS reads it the same way).
        if e == "<":
            return struct.pack("<Qq", fractions, seconds)
        return struct.pack(">qQ", seconds, fractions)
    return struct.pack(e + FMT[code], value)


def enc_object(path, index, props, e):
    """One object of a segment's metadata: path, raw data index, properties.

    index is NO_DATA, SAME, or (type code, number of values[, total bytes]).
    """
    out = enc_string(path, e)
    if index == NO_DATA:
        out += struct.pack(e + "I", 0xFFFFFFFF)
    elif index == SAME:
        out += struct.pack(e + "I", 0)
    else:
        code, n = index[0], index[1]
        if code == STRING:
            out += struct.pack(e + "IIIQQ", 28, code, 1, n, index[2])
        else:
            out += struct.pack(e + "IIIQ", 20, code, 1, n)
    out += struct.pack(e + "I", len(props))
    for name, code, value in props:
        out += enc_string(name, e) + struct.pack(e + "I", code) + enc_value(code, value, e)
    return out


def segment(toc, objects, raw, *, version=4713, next_offset=None):
    """Lead-in + metadata + raw data. objects is None for a segment without
    kTocMetaData. next_offset overrides the next-segment offset."""
    e = ">" if toc & BIG_ENDIAN else "<"
    meta = b""
    if objects is not None:
        meta = struct.pack(e + "I", len(objects))
        meta += b"".join(enc_object(p, i, pr, e) for p, i, pr in objects)
    if next_offset is None:
        next_offset = len(meta) + len(raw)
    # The ToC mask is always little-endian; the rest follows kTocBigEndian.
    lead_in = b"TDSm" + struct.pack("<I", toc) + struct.pack(e + "IQQ", version, next_offset, len(meta))
    return lead_in + meta + raw


def values(code, xs, e="<"):
    return b"".join(struct.pack(e + FMT[code], x) for x in xs)


def interleave(columns, e="<"):
    """columns: list of (type code, values), all the same length."""
    n = len(columns[0][1])
    assert all(len(c[1]) == n for c in columns)
    return b"".join(
        b"".join(struct.pack(e + FMT[code], xs[i]) for code, xs in columns)
        for i in range(n))


def chan(group, name):
    return "/'%s'/'%s'" % (group.replace("'", "''"), name.replace("'", "''"))


def grp(group):
    return "/'%s'" % group.replace("'", "''")


def wf(dt, t0=0.0, unit=None):
    props = [("wf_increment", F64, dt), ("wf_start_offset", F64, t0)]
    if unit is not None:
        props.append(("unit_string", STRING, unit))
    return props


# --- The fixtures ---------------------------------------------------------

def contiguous_f64(path):
    """(1) One segment, contiguous f64, waveform properties (npTDMS writer)."""
    force = [round(10 * math.sin(0.3 * i), 6) for i in range(20)]
    position = [0.25 * i - 1.0 for i in range(20)]
    with TdmsWriter(path) as w:
        w.write_segment([
            RootObject(properties={"name": "contiguous_f64", "author": "gen_tdms_fixtures"}),
            GroupObject("rig", properties={"operator": "A. Nonymous"}),
            ChannelObject("rig", "force", np.array(force), properties={
                "wf_increment": 0.001, "wf_start_offset": 0.5, "unit_string": "N"}),
            ChannelObject("rig", "position", np.array(position), properties={
                "wf_increment": 0.001, "wf_start_offset": 0.5, "unit_string": "mm"}),
        ])
    return {"rig/force": force, "rig/position": position}


def multi_segment(path):
    """(2) Three segments, each with full metadata (npTDMS writer); the last
    one overwrites a file property and a channel's unit."""
    a = [[float(10 * s + i) for i in range(5)] for s in range(3)]
    b = [[-float(10 * s + i) for i in range(7)] for s in range(3)]
    with TdmsWriter(path, version=4713) as w:
        for s in range(3):
            last = s == 2
            w.write_segment([
                RootObject(properties={"name": "multi_segment",
                                       "status": "done" if last else "running"}),
                GroupObject("g"),
                ChannelObject("g", "a", np.array(a[s]), properties={
                    "wf_increment": 0.01, "unit_string": "V" if last else "mV"}),
                ChannelObject("g", "b", np.array(b[s], dtype=np.float32),
                              properties={"wf_increment": 0.02}),
            ])
    return {"g/a": sum(a, []), "g/b": sum(b, [])}


def raw_only_continuation(path):
    """(3) A segment with metadata followed by two raw-data-only segments
    (ToC = kTocRawData, no kTocMetaData) that reuse its object list."""
    x = [[s * 100 + i for i in range(4)] for s in range(3)]
    y = [[0.5 * (s * 100 + i) for i in range(6)] for s in range(3)]
    objects = [("/", NO_DATA, [("name", STRING, "raw_only_continuation")]),
               (grp("daq"), NO_DATA, []),
               (chan("daq", "x"), (I32, 4), wf(0.1, unit="count")),
               (chan("daq", "y"), (F64, 6), wf(0.1, t0=-0.2))]
    data = b""
    for s in range(3):
        raw = values(I32, x[s]) + values(F64, y[s])
        data += segment(META | NEW_OBJ_LIST | RAW, objects, raw) if s == 0 else segment(RAW, None, raw)
    path.write_bytes(data)
    return {"daq/x": sum(x, []), "daq/y": sum(y, [])}


def incremental_metadata(path):
    """(3b) NI's "Incremental Meta Information Example": metadata without
    kTocNewObjList that only changes a property, adds a channel, changes one
    channel's index, then a new object list with indexes "same as previous";
    the first segment holds two chunks (raw data appended without a new
    lead-in)."""
    g1, g2, g3 = chan("group", "channel1"), chan("group", "channel2"), chan("group", "voltage")
    dt = [("wf_increment", F64, 1.0)]
    segs = [
        # 1st and 2nd writing iteration: one segment, two chunks.
        segment(META | NEW_OBJ_LIST | RAW,
                [(g1, (I32, 3), [("status", STRING, "valid")] + dt),
                 (g2, (I32, 3), dt)],
                values(I32, [1, 2, 3]) + values(I32, [4, 5, 6]) +
                values(I32, [1, 2, 3]) + values(I32, [4, 5, 6])),
        # 3rd: only a property changes; the object list carries forward.
        segment(META | RAW, [(g1, SAME, [("status", STRING, "error")])],
                values(I32, [1, 2, 3]) + values(I32, [4, 5, 6])),
        # 4th: a new channel is appended to the list.
        segment(META | RAW, [(g3, (I32, 5), dt)],
                values(I32, [1, 2, 3]) + values(I32, [4, 5, 6]) + values(I32, [7, 8, 9, 10, 11])),
        # 5th: channel 2's index changes to 27 values.
        segment(META | RAW, [(g2, (I32, 27), [])],
                values(I32, [1, 2, 3]) + values(I32, range(1, 28)) + values(I32, [7, 8, 9, 10, 11])),
        # 6th: channel 2 stops; a new object list with "same as previous".
        segment(META | NEW_OBJ_LIST | RAW, [(g1, SAME, []), (g3, SAME, [])],
                values(I32, [1, 2, 3]) + values(I32, [7, 8, 9, 10, 11])),
    ]
    path.write_bytes(b"".join(segs))
    return {
        "group/channel1": [1, 2, 3] * 6,
        "group/channel2": [4, 5, 6] * 4 + list(range(1, 28)),
        "group/voltage": [7, 8, 9, 10, 11] * 3,
    }


def interleaved(path):
    """(4) Interleaved data of three types, two chunks in one segment, then a
    raw-data-only interleaved continuation segment."""
    a = [i - 3 for i in range(8)]
    b = [0.5 * i for i in range(8)]
    c = [1e-3 * i * i for i in range(8)]
    objects = [("/", NO_DATA, []), (grp("il"), NO_DATA, []),
               (chan("il", "a"), (I16, 2), wf(0.5)),
               (chan("il", "b"), (F32, 2), wf(0.5)),
               (chan("il", "c"), (F64, 2), wf(0.5))]
    cols = lambda lo, hi: [(I16, a[lo:hi]), (F32, b[lo:hi]), (F64, c[lo:hi])]
    data = segment(META | NEW_OBJ_LIST | RAW | INTERLEAVED, objects, interleave(cols(0, 4)))
    data += segment(RAW | INTERLEAVED, None, interleave(cols(4, 8)))
    path.write_bytes(data)
    return {"il/a": a, "il/b": b, "il/c": c}


def numeric_types(path):
    """(5) Every numeric channel type, extremes included (npTDMS writer)."""
    dtypes = ["int8", "int16", "int32", "int64", "uint8", "uint16", "uint32",
              "uint64", "float32", "float64"]
    data = {}
    for name in dtypes:
        dt = np.dtype(name)
        if dt.kind == "f":
            info = np.finfo(dt)
            xs = [0.0, -0.0, 1.5, -2.25, float(info.max), float(info.min),
                  float(info.tiny), float(info.smallest_subnormal), 0.1]
        else:
            info = np.iinfo(dt)
            xs = [0, 1, int(info.max), int(info.min), int(info.max) - 1, int(info.min) + 1, 7]
        data[name] = np.array(xs, dtype=dt)
    with TdmsWriter(path) as w:
        w.write_segment([RootObject(properties={"name": "numeric_types"})] + [
            ChannelObject("types", name, xs, properties={"wf_increment": 1.0})
            for name, xs in data.items()])
    return {"types/" + k: v.tolist() for k, v in data.items()}


def big_endian(path):
    """(6) Big-endian segments: metadata, properties (timestamp included) and
    raw data, then a big-endian raw-data-only continuation."""
    e = ">"
    objects = [("/", NO_DATA, [("name", STRING, "big_endian"),
                               ("started", TIMESTAMP, (T2024 + 3600, 1 << 63)),
                               ("count", I32, -123456)]),
               (grp("be"), NO_DATA, [("rate", F64, 250.0)]),
               (chan("be", "i"), (I32, 3), wf(0.004, 1.0, "N")),
               (chan("be", "d"), (F64, 3), wf(0.004, 1.0, "m/s"))]
    i = [1, -2, 300000, 4, -5, 6]
    d = [1.25, -1e10, 3.0, 2.5e-5, 0.0, -7.75]
    data = segment(META | NEW_OBJ_LIST | RAW | BIG_ENDIAN, objects,
                   values(I32, i[:3], e) + values(F64, d[:3], e))
    data += segment(RAW | BIG_ENDIAN, None, values(I32, i[3:], e) + values(F64, d[3:], e))
    path.write_bytes(data)
    return {"be/i": i, "be/d": d}


def multi_chunk(path):
    """(7) One segment whose raw data holds four chunks of two channels with
    different lengths per chunk."""
    p = [[10 * k + j for j in range(3)] for k in range(4)]
    q = [[-(10 * k + j) * 0.5 for j in range(5)] for k in range(4)]
    objects = [("/", NO_DATA, []), (grp("c"), NO_DATA, []),
               (chan("c", "p"), (U16, 3), wf(0.1)),
               (chan("c", "q"), (F32, 5), wf(0.06))]
    raw = b"".join(values(U16, p[k]) + values(F32, q[k]) for k in range(4))
    path.write_bytes(segment(META | NEW_OBJ_LIST | RAW, objects, raw))
    return {"c/p": sum(p, []), "c/q": sum(q, [])}


def same_name_two_groups(path):
    """(8) Two groups with a channel of the same name (npTDMS writer)."""
    with TdmsWriter(path) as w:
        w.write_segment([
            RootObject(properties={"name": "same_name_two_groups"}),
            GroupObject("left", properties={"side": "left", "gain": 2.0}),
            GroupObject("right", properties={"side": "right"}),
            ChannelObject("left", "force", np.array([1.0, 2.0, 3.0]),
                          properties={"wf_increment": 0.1, "unit_string": "N"}),
            ChannelObject("left", "speed", np.array([0.1, 0.2, 0.3]),
                          properties={"wf_increment": 0.1}),
            ChannelObject("right", "force", np.array([-1.0, -2.0, -3.0]),
                          properties={"wf_increment": 0.1, "unit_string": "N"}),
        ])
    return {"left/force": [1.0, 2.0, 3.0], "left/speed": [0.1, 0.2, 0.3],
            "right/force": [-1.0, -2.0, -3.0]}


def _two_channel_segments():
    """Two complete segments of channels a, b (f64, 4 values a chunk), the
    second with two chunks; a[k], b[k] are the values of chunk k."""
    a = [[float(4 * k + j) for j in range(4)] for k in range(3)]
    b = [[-float(4 * k + j) for j in range(4)] for k in range(3)]
    objects = [("/", NO_DATA, [("name", STRING, "truncated")]), (grp("t"), NO_DATA, []),
               (chan("t", "a"), (F64, 4), wf(0.25)), (chan("t", "b"), (F64, 4), wf(0.25))]
    first = segment(META | NEW_OBJ_LIST | RAW, objects, values(F64, a[0]) + values(F64, b[0]))
    second_raw = b"".join(values(F64, a[k]) + values(F64, b[k]) for k in (1, 2))
    return a, b, first, second_raw


def truncated(path, variant):
    """(9) The file ends in the second chunk of the last segment, after all of
    a's values and 2.5 of b's: the writer was interrupted. variant "ffff"
    leaves the next-segment offset at 0xFFFFFFFFFFFFFFFF (what LabVIEW writes
    before a segment is complete), "past_eof" keeps the planned offset."""
    a, b, first, second_raw = _two_channel_segments()
    next_offset = 0xFFFFFFFFFFFFFFFF if variant == "ffff" else len(second_raw)
    second = segment(RAW, None, second_raw, next_offset=next_offset)
    cut = len(second) - len(second_raw) + 64 + 32 + 20  # chunk 1, a of chunk 2, 2.5 of b
    path.write_bytes(first + second[:cut])
    return {"t/a": a[0] + a[1] + a[2], "t/b": b[0] + b[1] + b[2][:2]}


def truncated_in_metadata(path):
    """(9) The file ends inside the metadata of its second segment."""
    a, b, first, _ = _two_channel_segments()
    objects = [(chan("t", "a"), SAME, [("late", STRING, "never read")])]
    second = segment(META | RAW, objects, values(F64, a[1]) + values(F64, b[1]))
    path.write_bytes(first + second[:40])
    return {"t/a": a[0], "t/b": b[0]}


def truncated_interleaved(path):
    """(9) Interleaved last segment ending in the middle of a row."""
    u = list(range(10))
    v = [0.5 * k for k in range(10)]
    objects = [("/", NO_DATA, []), (grp("ti"), NO_DATA, []),
               (chan("ti", "u"), (I32, 10), wf(1.0)), (chan("ti", "v"), (F64, 10), wf(1.0))]
    full = segment(META | NEW_OBJ_LIST | RAW | INTERLEAVED, objects,
                   interleave([(I32, u), (F64, v)]))
    path.write_bytes(full[:len(full) - 12 * 3 - 5])  # 6 complete rows and 7 bytes of the 7th
    return {"ti/u": u[:6], "ti/v": v[:6]}


def property_types(path):
    """(10) Properties of every type LabVIEW writes, on the file, a group and
    a channel (hand-written: npTDMS cannot write the with-unit types)."""
    every = [
        ("i8", I8, -128), ("i16", I16, -32768), ("i32", I32, -2147483648),
        ("i64", I64, -9223372036854775808), ("u8", U8, 255), ("u16", U16, 65535),
        ("u32", U32, 4294967295), ("u64", U64, 18446744073709551615),
        ("f32", F32, 0.1), ("f64", F64, -1.5e-300), ("f32 with unit", F32_UNIT, 2.5),
        ("f64 with unit", F64_UNIT, 9.81), ("string", STRING, "Ünïcødé, 'quoted'"),
        ("empty string", STRING, ""), ("true", BOOL, True), ("false", BOOL, False),
        ("timestamp", TIMESTAMP, (T2024 + 45296, 1 << 62)),  # 2024-01-01T12:34:56.25Z
        ("timestamp whole", TIMESTAMP, (0, 0)),  # 1904-01-01T00:00:00Z
        ("timestamp before 1904", TIMESTAMP, (-1, 3 << 62)),  # 1903-12-31T23:59:59.75Z
        ("timestamp ns", TIMESTAMP, (T2024, 18446744074)),  # 2^-64 s above 1 ns: ...00.000000001Z
    ]
    objects = [("/", NO_DATA, [("name", STRING, "property_types")] + every),
               (grp("props"), NO_DATA, every[:4] + every[12:17]),
               (chan("props", "x"), (F64, 3),
                wf(0.125, 2.0, "kPa") + [("description", STRING, "channel props")])]
    path.write_bytes(segment(META | NEW_OBJ_LIST | RAW, objects, values(F64, [1.0, 2.0, 3.0])))
    return {"props/x": [1.0, 2.0, 3.0]}


def non_numeric_channels(path):
    """String, timestamp and boolean channels beside a numeric one (npTDMS
    writer): only the numeric one becomes a Channel."""
    times = np.array(["2024-01-01T00:00:00", "2024-01-01T00:00:01"], dtype="datetime64[us]")
    with TdmsWriter(path) as w:
        w.write_segment([
            RootObject(properties={"name": "non_numeric_channels"}),
            ChannelObject("m", "label", ["start", "stop"]),
            ChannelObject("m", "value", np.array([1.5, 2.5]), properties={"wf_increment": 1.0}),
            ChannelObject("m", "time", times),
            ChannelObject("m", "flag", np.array([True, False])),
        ])
    return {"m/value": [1.5, 2.5]}


def no_waveform_properties(path):
    """A channel without wf_increment: read_tdms needs a fallback sample time."""
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("plain", "signal", np.array([3.0, 1.0, 4.0, 1.0, 5.0]))])
    return {"plain/signal": [3.0, 1.0, 4.0, 1.0, 5.0]}


FIXTURES = [
    ("contiguous_f64.tdms", contiguous_f64),
    ("multi_segment.tdms", multi_segment),
    ("raw_only_continuation.tdms", raw_only_continuation),
    ("incremental_metadata.tdms", incremental_metadata),
    ("interleaved.tdms", interleaved),
    ("numeric_types.tdms", numeric_types),
    ("big_endian.tdms", big_endian),
    ("multi_chunk.tdms", multi_chunk),
    ("same_name_two_groups.tdms", same_name_two_groups),
    ("truncated_ffff.tdms", lambda p: truncated(p, "ffff")),
    ("truncated_past_eof.tdms", lambda p: truncated(p, "past_eof")),
    ("truncated_in_metadata.tdms", truncated_in_metadata),
    ("truncated_interleaved.tdms", truncated_interleaved),
    ("property_types.tdms", property_types),
    ("non_numeric_channels.tdms", non_numeric_channels),
    ("no_waveform_properties.tdms", no_waveform_properties),
]


# --- What npTDMS reads ------------------------------------------------------

def f64_bits(x):
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def timestamp_iso(ts):
    """UTC, nanoseconds rounded down, trailing `Z`; no fraction when zero."""
    when = datetime(1904, 1, 1) + timedelta(seconds=ts.seconds)
    ns = (ts.second_fractions * 10**9) >> 64
    frac = "" if ns == 0 else ".%09d" % ns
    return when.strftime("%Y-%m-%dT%H:%M:%S") + frac + "Z"


def describe_property(v):
    if isinstance(v, TdmsTimestamp):
        return {"type": "timestamp", "seconds": v.seconds,
                "second_fractions": v.second_fractions, "iso": timestamp_iso(v)}
    if isinstance(v, (bool, np.bool_)):
        return {"type": "bool", "value": bool(v)}
    if isinstance(v, (int, np.integer)):
        return {"type": "int", "value": int(v)}
    if isinstance(v, (float, np.floating)):
        return {"type": "float", "value": float(v), "bits": f64_bits(v)}
    if isinstance(v, str):
        return {"type": "string", "value": v}
    raise TypeError("property value %r" % (v,))


NUMERIC = {"Int8", "Int16", "Int32", "Int64", "Uint8", "Uint16", "Uint32", "Uint64",
           "SingleFloat", "DoubleFloat", "SingleFloatWithUnit", "DoubleFloatWithUnit"}


def describe(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f = TdmsFile.read(path, raw_timestamps=True)
        reader = TdmsReader(str(path))
        reader.read_metadata()
        segments = len(reader._segments)
        reader.close()
    channels = []
    for g in f.groups():
        for c in g.channels():
            tds = c.data_type.__name__ if c.data_type is not None else None
            entry = {"group": g.name, "name": c.name, "tds_type": tds}
            if tds in NUMERIC:
                xs = c[:].tolist()
                entry["values"] = xs
                entry["values_bits"] = [f64_bits(x) for x in xs]
            props = c.properties
            for key in ("wf_increment", "wf_start_offset"):
                if key in props:
                    entry[key] = float(props[key])
                    entry[key + "_bits"] = f64_bits(props[key])
            if "unit_string" in props:
                entry["unit_string"] = props["unit_string"]
            channels.append(entry)
    return {
        "segments": segments,
        "properties": {k: describe_property(v) for k, v in f.properties.items()},
        "groups": [{"name": g.name,
                    "properties": {k: describe_property(v) for k, v in g.properties.items()}}
                   for g in f.groups()],
        "channels": channels,
    }


def check_intended(name, described, intended):
    """A hand-written file must read in npTDMS as the values it was built from."""
    got = {c["group"] + "/" + c["name"]: c["values"] for c in described["channels"] if "values" in c}
    if set(got) != set(intended):
        raise SystemExit("%s: npTDMS reads channels %s, expected %s" % (name, sorted(got), sorted(intended)))
    for key, xs in intended.items():
        ys = got[key]
        if len(xs) != len(ys) or any(f64_bits(x) != f64_bits(y) for x, y in zip(xs, ys)):
            raise SystemExit("%s: %s reads as %r, expected %r" % (name, key, ys, xs))


def main():
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "fixtures/tdms")
    out.mkdir(parents=True, exist_ok=True)
    expected = {"generator": "tools/gen_tdms_fixtures.py", "nptdms": nptdms.__version__,
                "numpy": np.__version__, "files": {}}
    for name, build in FIXTURES:
        path = out / name
        intended = build(path)
        described = describe(path)
        check_intended(name, described, intended)
        expected["files"][name] = described
        print("%-30s %5d bytes, %d segment(s), npTDMS agrees" % (name, path.stat().st_size,
                                                                 described["segments"]))
    (out / "EXPECTED.json").write_text(json.dumps(expected, indent=1, ensure_ascii=False) + "\n")


if __name__ == "__main__":
    main()
