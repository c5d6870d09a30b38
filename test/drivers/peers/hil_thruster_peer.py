#!/usr/bin/python3
"""A controller on gannet hil's CAN pty, written with python-can's slcan bus (an implementation
independent of Gannet's): sends thruster setpoints (docs/actuators.dbc) to both nodes at 20 Hz
for --seconds, then falls silent for 1 s (and on to the next heartbeat of each node, at most
3 s), and prints one JSON line with what the nodes reported:
  {"status": {node: {"count", "thrust_n", "faults"}}, "silent": {node: {"thrust_n", "faults"}},
   "heartbeats": {node: [states]}}
Run with /usr/bin/python3 (Debian's python3-can). Exits non-zero if no status arrives."""
import argparse
import json
import struct
import sys
import time

import can


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--channel", required=True)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--port-n", type=float, default=100.0)
    ap.add_argument("--stbd-n", type=float, default=-50.0)
    a = ap.parse_args()
    bus = can.Bus(interface="slcan", channel=a.channel, bitrate=500000, sleep_after_open=0)
    status = {1: {"count": 0}, 2: {"count": 0}}
    silent = {}
    beats = {1: [], 2: []}

    def take(m, into):
        if m is None or m.is_extended_id:
            return
        if m.arbitration_id in (0x181, 0x182) and m.dlc == 8:
            node = m.arbitration_id - 0x180
            rpm, amps, temp, faults, thrust = struct.unpack("<hhBBh", bytes(m.data))
            d = into.setdefault(node, {"count": 0})
            d["count"] = d.get("count", 0) + 1
            d["thrust_n"] = thrust * 0.1
            d["faults"] = faults
            d["rpm"] = rpm
        elif m.arbitration_id in (0x701, 0x702) and m.dlc == 2:
            beats[m.arbitration_id - 0x700].append(m.data[0])

    counter = 0
    end = time.monotonic() + a.seconds
    next_send = time.monotonic()
    while time.monotonic() < end:
        if time.monotonic() >= next_send:
            for node, thrust in ((1, a.port_n), (2, a.stbd_n)):
                data = struct.pack("<hBB", int(round(thrust * 10)), 1, counter & 0xFF)
                bus.send(can.Message(arbitration_id=0x200 + node, is_extended_id=False, data=data))
            counter += 1
            next_send += 0.05
        take(bus.recv(timeout=0.01), status)
    # Silent for 1 s (the nodes' watchdog trips), then until each node has sent a heartbeat
    # after the watchdog could have tripped (heartbeats come once a second, so on a loaded
    # machine the one that says "stopped" may come after the first second), at most 3 s.
    quiet = time.monotonic()
    seen = {1: len(beats[1]), 2: len(beats[2])}
    while True:
        now = time.monotonic()
        if now >= quiet + 3.0:
            break
        if now >= quiet + 1.0 and all(len(beats[n]) > seen[n] for n in (1, 2)):
            break
        if now < quiet + 1.0:
            seen = {1: len(beats[1]), 2: len(beats[2])}
        take(bus.recv(timeout=0.05), silent)
    bus.shutdown()
    print(json.dumps({"status": status, "silent": silent, "heartbeats": beats}), flush=True)
    return 0 if status[1]["count"] and status[2]["count"] else 2


if __name__ == "__main__":
    sys.exit(main())
