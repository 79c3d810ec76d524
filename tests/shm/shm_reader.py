#!/usr/bin/env python3
"""Independent reader of a telemand shared-memory segment, written from docs/shm.md only.

Standard library only (mmap, struct). Attaches read-only, validates the header, finds a ring of
ArmSample or Event records and prints every record still in it; --ring events,replies prints the
Event records of both rings merged by stamp_ns. With --doc it also recomputes the layout
fingerprint from the tables in docs/shm.md. Exercised by tests/shm/test_python_reader.cpp.

Exit codes: 0 ok, 2 no such segment, 3 invalid segment, 4 no such ring / wrong record type.
"""
import argparse
import heapq
import mmap
import os
import re
import struct
import sys

LAYOUT_VERSION = 6
HEADER_SIZE = 192
DIR_ENTRY_SIZE = 64
RING_HEADER_SIZE = 128

# ArmSample, as tabled in docs/shm.md "### ArmSample (1520 bytes)": (offset, size, type, name)
ARM_SAMPLE_SIZE = 1520
ARM_SAMPLE_FIELDS = [
    (0, 8, "u64", "stamp_ns"),
    (8, 8, "u64", "cycle"),
    (16, 4, "u32", "arm"),
    (20, 4, "u32", "state"),
    (24, 4, "u32", "n_joints"),
    (28, 4, "u32", "flags"),
    (32, 64, "f64[8]", "q_rad"),
    (96, 64, "f64[8]", "dq_rad_s"),
    (160, 64, "f64[8]", "tau_Nm"),
    (224, 512, "f64[8][8]", "tau_terms_Nm"),
    (736, 64, "f64[8]", "alpha"),
    (800, 8, "f64", "beta"),
    (808, 64, "f64[8]", "d_pos_rad"),
    (872, 64, "f64[8]", "d_vel_rad_s"),
    (936, 24, "f64[3]", "p_common_hand"),
    (960, 32, "f64[4]", "quat_common_hand"),
    (992, 24, "f64[3]", "p_common_goal"),
    (1016, 32, "f64[4]", "quat_common_goal"),
    (1048, 48, "f64[6]", "F_hand"),
    (1096, 48, "f64[6]", "F_feedback_hand"),
    (1144, 64, "f64[8]", "q_model_rad"),
    (1208, 64, "f64[8]", "dq_model_rad_s"),
    (1272, 24, "f64[3]", "F_diff_hand"),
    (1296, 24, "f64[3]", "observer_amplitude"),
    (1320, 8, "f64", "observer_v"),
    (1328, 4, "u32", "ik_iterations"),
    (1332, 4, "u32", "ik_status"),
    (1336, 4, "u32", "stop_reason"),
    (1340, 4, "u32", "reserved1"),
    (1344, 8, "u64", "wake_latency_ns"),
    (1352, 8, "u64", "compute_ns"),
    (1360, 8, "u64", "overruns"),
    (1368, 8, "u64", "reserved0"),
    (1376, 8, "f64", "push_budget_scale"),
    (1384, 8, "f64", "feedforward_gate"),
    (1392, 16, "f64[2]", "energy_in_J"),
    (1408, 16, "f64[2]", "energy_out_J"),
    (1424, 16, "f64[2]", "energy_remote_in_J"),
    (1440, 16, "f64[2]", "energy_remote_out_J"),
    (1456, 16, "f64[2]", "energy_observed_J"),
    (1472, 16, "f64[2]", "energy_dissipated_J"),
    (1488, 16, "f64[2]", "passivity_damping"),
    (1504, 16, "f64[2]", "drift"),
]
# Event, as tabled in docs/shm.md "### Event (128 bytes)"
EVENT_SIZE = 128
EVENT_FIELDS = [
    (0, 8, "u64", "stamp_ns"),
    (8, 4, "u32", "arm"),
    (12, 4, "u32", "severity"),
    (16, 4, "u32", "code"),
    (20, 4, "u32", "from_state"),
    (24, 4, "u32", "to_state"),
    (28, 4, "u32", "reserved0"),
    (32, 96, "char[96]", "text"),
]
ARM_NAMES = {0: "operator_left", 1: "operator_right", 2: "avatar_left", 3: "avatar_right"}
STATE_NAMES = {0: "idle", 1: "initialising", 2: "tracking", 3: "holding", 4: "stopped", 5: "fault", 6: "stalled"}
SEVERITY_NAMES = {0: "info", 1: "warning", 2: "error"}
SCALAR = {"u8": "B", "char": "c", "u32": "I", "i32": "i", "u64": "Q", "i64": "q", "f64": "d"}
FNV_OFFSET = 0xCBF29CE484222325
FNV_PRIME = 0x100000001B3


def fnv1a64(data: bytes) -> int:
    h = FNV_OFFSET
    for b in data:
        h ^= b
        h = (h * FNV_PRIME) & 0xFFFFFFFFFFFFFFFF
    return h


def layout_text(name, size, fields):
    out = "%s %d\n" % (name, size)
    for offset, fsize, ftype, fname in fields:
        out += "%d %d %s %s\n" % (offset, fsize, ftype, fname)
    return out.encode("ascii")


def doc_tables(doc_path):
    """{name: (size, [(offset, size, type, name)])} from the '### Name (N bytes)' tables."""
    tables, current = {}, None
    with open(doc_path, encoding="utf-8") as f:
        for line in f:
            m = re.match(r"^### (\w+) \((\d+) bytes\)", line)
            if m:
                current = m.group(1)
                tables[current] = (int(m.group(2)), [])
                continue
            if line.startswith("## "):
                current = None
            if current and line.startswith("|"):
                cells = [c.strip().strip("`") for c in line.strip().strip("|").split("|")]
                if len(cells) >= 4 and cells[0].isdigit() and cells[1].isdigit():
                    tables[current][1].append((int(cells[0]), int(cells[1]), cells[2], cells[3]))
    return tables


def layout_fingerprint_from_doc(doc_path):
    tables = doc_tables(doc_path)
    order = ["SegmentHeader", "RingDirectoryEntry", "RingHeader", "TeleopCommand", "AvatarFeedback",
             "ArmSample", "SimProbe", "ArmThreadStatus", "DaemonStatus", "Event", "Request", "LinkRxFigures",
             "LinkQuality", "DeviceRecord", "DeviceTable"]
    text = b"telemand layout %d\n" % LAYOUT_VERSION
    for name in order:
        size, fields = tables[name]
        text += layout_text(name, size, fields)
    return fnv1a64(text)


def decode(fields, raw):
    rec = {}
    for offset, _size, ftype, name in fields:
        base = ftype.split("[")[0]
        dims = [int(d) for d in re.findall(r"\[(\d+)\]", ftype)]
        count = 1
        for d in dims:
            count *= d
        if base == "char":
            rec[name] = raw[offset:offset + count]
            continue
        values = struct.unpack_from("<%d%s" % (count, SCALAR[base]), raw, offset)
        rec[name] = values[0] if not dims else list(values)
    return rec


def cstr(b):
    return b.split(b"\0", 1)[0].decode("utf-8", "replace")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", default="default")
    ap.add_argument("--ring", default="sample.avatar_left", help="a ring, or rings separated by commas")
    ap.add_argument("--doc", help="docs/shm.md, to verify layout_fingerprint from its tables")
    args = ap.parse_args()

    path = "/dev/shm/telemand.%s" % args.instance
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        print("error: no telemand instance '%s' is running (no %s)" % (args.instance, path))
        return 2
    try:
        size = os.fstat(fd).st_size
        if size < HEADER_SIZE:
            print("error: %s is %d bytes, smaller than a header" % (path, size))
            return 3
        m = mmap.mmap(fd, size, mmap.MAP_SHARED, mmap.PROT_READ)
    finally:
        os.close(fd)

    (magic, version, header_size, fingerprint, total_size, owner_pid, ring_count, directory_offset,
     start_realtime_ns, instance) = struct.unpack_from("<8sIIQQiIQQ64s", m, 0)
    heartbeat_ns, state = struct.unpack_from("<QI", m, 128)
    if magic != b"TELEMAND":
        print("error: bad magic %r" % magic)
        return 3
    if version != LAYOUT_VERSION:
        print("error: segment layout version %d, this tool understands %d" % (version, LAYOUT_VERSION))
        return 3
    if header_size != HEADER_SIZE or total_size > size:
        print("error: header_size %d / total_size %d inconsistent" % (header_size, total_size))
        return 3
    check = "skipped"
    if args.doc:
        check = "ok" if layout_fingerprint_from_doc(args.doc) == fingerprint else "MISMATCH"
    print("header magic=%s version=%d header_size=%d owner_pid=%d ring_count=%d instance=%s state=%d "
          "heartbeat_ns=%d fingerprint=0x%016x fingerprint_check=%s"
          % (magic.decode(), version, header_size, owner_pid, ring_count, cstr(instance), state,
             heartbeat_ns, fingerprint, check))
    if check == "MISMATCH":
        return 3

    per_ring = []  # per ring, in ticket order: (stamp_ns, line)
    for ring in args.ring.split(","):
        records = []
        status = read_ring(m, directory_offset, ring_count, ring, records)
        if status != 0:
            return status
        per_ring.append(records)
    # Merged by stamp_ns; each ring keeps its own order, equal stamps go in the order the rings were named.
    read = 0
    for _stamp, line in heapq.merge(*per_ring, key=lambda r: r[0]):
        print(line)
        read += 1
    print("summary read=%d lost=%d" % (read, LOST[0]))
    return 0


LOST = [0]


def read_ring(m, directory_offset, ring_count, ring, records):
    entry = None
    for i in range(ring_count):
        name, offset, type_fp, record_size, capacity, stride, flags = struct.unpack_from(
            "<32sQQIIII", m, directory_offset + DIR_ENTRY_SIZE * i)
        if cstr(name) == ring:
            entry = (offset, type_fp, record_size, capacity, stride, flags)
    if entry is None:
        print("error: no ring '%s'" % ring)
        return 4
    offset, type_fp, record_size, capacity, stride, flags = entry
    kinds = {fnv1a64(layout_text("ArmSample", ARM_SAMPLE_SIZE, ARM_SAMPLE_FIELDS)): ("ArmSample", ARM_SAMPLE_SIZE,
                                                                                     ARM_SAMPLE_FIELDS),
             fnv1a64(layout_text("Event", EVENT_SIZE, EVENT_FIELDS)): ("Event", EVENT_SIZE, EVENT_FIELDS)}
    kind = kinds.get(type_fp)
    if kind is None or record_size != kind[1]:
        print("error: ring '%s' holds neither ArmSample nor Event (size %d, fingerprint 0x%016x)"
              % (ring, record_size, type_fp))
        return 4
    kind_name, _size, fields = kind
    (write_index,) = struct.unpack_from("<Q", m, offset + 64)
    print("ring name=%s capacity=%d record_size=%d stride=%d flags=%d write_index=%d type_fingerprint_check=ok"
          % (ring, capacity, record_size, stride, flags, write_index))

    slots = offset + RING_HEADER_SIZE
    n = max(0, write_index - capacity)
    while n < write_index:
        slot = slots + (n & (capacity - 1)) * stride
        (s1,) = struct.unpack_from("<Q", m, slot)
        if s1 < 2 * n + 2:
            break  # writer mid-publish: nothing more to read now
        if s1 == 2 * n + 2:
            raw = m[slot + 8:slot + 8 + record_size]
            (s2,) = struct.unpack_from("<Q", m, slot)
            if s2 == s1:
                r = decode(fields, raw)
                records.append((r["stamp_ns"], format_record(kind_name, r)))
                n += 1
                continue
        # lapped: resume at the oldest ticket still in the ring
        (w,) = struct.unpack_from("<Q", m, offset + 64)
        resume = max(n + 1, w - capacity)
        LOST[0] += resume - n
        n = resume
        write_index = max(write_index, w)
    return 0


def format_record(kind_name, r):
    if kind_name == "Event":
        return ("event stamp_ns=%d arm=%s severity=%s code=%d from_state=%s to_state=%s text=%s"
                % (r["stamp_ns"], ARM_NAMES.get(r["arm"], "daemon" if r["arm"] == 0xFFFFFFFF else "?"),
                   SEVERITY_NAMES.get(r["severity"], "?"), r["code"], STATE_NAMES.get(r["from_state"], "?"),
                   STATE_NAMES.get(r["to_state"], "?"), cstr(r["text"])))
    return ("record cycle=%d stamp_ns=%d arm=%s state=%s n_joints=%d q_rad0=%.6f tau_terms_Nm67=%.6f "
            "beta=%.6f p_common_goal2=%.6f F_feedback_hand5=%.6f overruns=%d"
            % (r["cycle"], r["stamp_ns"], ARM_NAMES.get(r["arm"], "?"), STATE_NAMES.get(r["state"], "?"),
               r["n_joints"], r["q_rad"][0], r["tau_terms_Nm"][6 * 8 + 7], r["beta"],
               r["p_common_goal"][2], r["F_feedback_hand"][5], r["overruns"]))


if __name__ == "__main__":
    sys.exit(main())
