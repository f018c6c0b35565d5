#!/usr/bin/env python3
"""Decodes a can-utils log (`(sec.usec) IFACE ID#DATA`) with a DBC through canmatrix.

Independent of the C++ code: the frame layout comes only from the DBC, and the E2E CRC is
recomputed here from its definition (CRC-8/SAE-J1850 over data id lo, hi, then bytes 1..7).
Prints one JSON object per frame: {"t": seconds, "id": int, "frame": name, "crc_ok": bool,
"signals": {name: physical value}}.

usage: decode_can_log.py DBC LOG
"""
import json
import re
import sys

import canmatrix.formats


def crc8_sae_j1850(data: bytes) -> int:
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


LINE = re.compile(r"^\((\d+)\.(\d{6})\) (\S+) ([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#([0-9A-Fa-f]*)$")


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    db = canmatrix.formats.loadp_flat(sys.argv[1])
    frames = {f.arbitration_id.id: f for f in db.frames}
    with open(sys.argv[2], encoding="ascii") as fh:
        for n, line in enumerate(fh, 1):
            line = line.rstrip("\n")
            m = LINE.match(line)
            if not m:
                print(f"{sys.argv[2]}:{n}: not a can-utils log line: {line!r}", file=sys.stderr)
                return 1
            can_id = int(m.group(4), 16)
            data = bytes.fromhex(m.group(5))
            frame = frames.get(can_id)
            if frame is None:
                print(f"{sys.argv[2]}:{n}: id {can_id:#x} not in the DBC", file=sys.stderr)
                return 1
            decoded = frame.decode(data)
            sigs = {k: float(v.phys_value) for k, v in decoded.items()}
            crc = crc8_sae_j1850(bytes([can_id & 0xFF, can_id >> 8]) + data[1:])
            print(json.dumps({"t": int(m.group(1)) + int(m.group(2)) / 1e6, "id": can_id,
                              "frame": frame.name, "crc_ok": crc == data[0], "signals": sigs}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
