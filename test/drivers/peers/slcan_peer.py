#!/usr/bin/python3
"""The far end of a pseudo-terminal for Gannet's slcan backend test: a real python-can slcan bus.

Protocol with the test (stdout lines):
  READY                      the bus is open
  SENT <n>                   sent n frames (with garbage lines written between them)
  RX <json>                  a frame python-can decoded from Gannet; it is echoed back unchanged
  DONE <n>                   received n frames (the --expect count) and exits 0
Exits non-zero on timeout. Run with /usr/bin/python3 (Debian's python3-can).
"""
import argparse
import json
import sys

import can


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--channel", required=True)
    ap.add_argument("--expect", type=int, required=True)
    ap.add_argument("--timeout", type=float, default=10.0)
    a = ap.parse_args()

    bus = can.Bus(interface="slcan", channel=a.channel, bitrate=500000, sleep_after_open=0)
    print("READY", flush=True)

    frames = [
        can.Message(arbitration_id=0x123, is_extended_id=False, data=bytes(range(1, 9))),
        can.Message(arbitration_id=0x1ABCDEF0, is_extended_id=True, data=b""),
        can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b""),
        can.Message(arbitration_id=0x1FFFFFFF, is_extended_id=True, data=bytes([0xFF] * 8)),
        can.Message(arbitration_id=0x000, is_extended_id=False, data=b"\x00"),
        can.Message(arbitration_id=0x321, is_extended_id=False, is_remote_frame=True, dlc=4),
    ]
    garbage = [b"\x00\xff\xfeline noise\r", b"t12\r", b"T1234567892AABB\r", b"tXYZ1AA\r",
               b"t1239" + b"00" * 9 + b"\r"]
    for i, m in enumerate(frames):
        bus.send(m)
        if i < len(garbage):
            bus.serialPortOrig.write(garbage[i])  # raw bytes, as a noisy line would deliver
    print("SENT %d" % len(frames), flush=True)

    got = 0
    while got < a.expect:
        m = bus.recv(timeout=a.timeout)
        if m is None:
            print("TIMEOUT after %d" % got, flush=True)
            bus.shutdown()
            return 2
        got += 1
        print("RX " + json.dumps({"id": m.arbitration_id, "extended": m.is_extended_id,
                                  "remote": m.is_remote_frame, "dlc": m.dlc,
                                  "data": list(m.data)}), flush=True)
        bus.send(m)
    print("DONE %d" % got, flush=True)
    bus.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
