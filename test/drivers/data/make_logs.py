#!/usr/bin/env python3
"""Writes the NMEA test logs of this folder from the hand-written sentence lists below.

Each entry is either a sentence body (between '$' and '*'; its correct checksum is appended),
or a raw bytes object written as is (used for the deliberately broken lines: wrong or missing
checksums, binary garbage, lost bytes). Run from this folder; the outputs are committed, so the
tests do not depend on this script. The expected decodes (*.expected.json) are written by hand
from the sentence text, not from the decoder's output.
"""

from functools import reduce


def cs(body: str) -> str:
    return "%02X" % reduce(lambda a, c: a ^ ord(c), body, 0)


def line(body: str, start: str = "$", end: str = "\r\n", lower: bool = False) -> bytes:
    c = cs(body)
    return f"{start}{body}*{c.lower() if lower else c}{end}".encode()


def write(name, entries):
    with open(name, "wb") as f:
        for e in entries:
            f.write(e if isinstance(e, bytes) else line(e))


# u-blox M8N, NMEA 4.10, GN talker, 1 Hz, Lisbon (DELFIM's waters). A UBX NAV-PVT-like binary
# fragment is interleaved, as when UBX and NMEA share a port; it contains a '$' byte.
write("ublox_m8n.nmea", [
    "GNTXT,01,01,02,u-blox AG - www.u-blox.com",
    "GNTXT,01,01,02,HW UBX-M8030 00080000",
    "GNRMC,083559.00,A,3844.61522,N,00909.26611,W,2.351,87.52,150623,,,A",
    "GNVTG,87.52,T,,M,2.351,N,4.354,K,A",
    "GNGGA,083559.00,3844.61522,N,00909.26611,W,1,12,0.79,12.3,M,51.9,M,,",
    "GNGSA,A,3,05,13,15,18,20,23,24,29,,,,,1.41,0.79,1.17,1",
    "GNGSA,A,3,65,72,73,74,,,,,,,,,1.41,0.79,1.17,2",
    "GPGSV,3,1,11,05,32,252,38,13,58,056,44,15,67,186,41,18,14,320,30",
    "GLGSV,1,1,04,65,41,040,35,72,22,310,29,73,55,165,40,74,30,235,33",
    "GNGLL,3844.61522,N,00909.26611,W,083559.00,A,A",
    "GNGST,083559.00,18,2.1,1.5,78.3,1.6,2.0,3.8",
    "GNZDA,083559.00,15,06,2023,00,00",
    bytes([0xB5, 0x62, 0x01, 0x07, 0x08, 0x00, 0x24, 0x81, 0x00, 0xFF, 0x10, 0x0A, 0x0D, 0x7E]),
    "GNRMC,083600.00,A,3844.61498,N,00909.26445,W,2.402,88.10,150623,,,A",
    "GNGGA,083600.00,3844.61498,N,00909.26445,W,1,12,0.79,12.4,M,51.9,M,,",
])

# Garmin GPS 18x (NMEA 2.0 RMC without mode field, whole-second times), Zurich. Proprietary
# PGRM sentences, a sentence cut off by lost bytes, and a checksum broken by a bit flip.
write("garmin_gps18.nmea", [
    "GPRMC,160432,A,4717.1152,N,00833.9179,E,000.0,000.0,030504,001.0,E",
    "GPGGA,160432,4717.1152,N,00833.9179,E,1,07,1.2,415.3,M,47.9,M,,",
    "GPGSA,A,3,02,04,07,09,,13,16,,,,27,,2.3,1.2,1.9",
    "PGRME,7.2,M,11.4,M,13.5,M",
    "PGRMZ,1362,f,3",
    b"$GPRMC,160433,A,4717.1153,N,00833.91",
    "GPGGA,160433,4717.1153,N,00833.9180,E,1,07,1.2,415.4,M,47.9,M,,",
    b"$GPGGA,160434,4717.1154,N,00833.9181,E,1,07,1.2,415.4,M,47.9,M,,*4F\r\n",
    "GPVTG,000.0,T,359.0,M,000.0,N,000.0,K",
])

# SiRF star III cold start: no fix, empty fields everywhere, a "$$" start, a line that lost its
# checksum, and a dead-reckoning GGA without a latitude hemisphere.
write("sirf_nofix.nmea", [
    "GPGGA,000022.021,,,,,0,00,,,M,0.0,M,,0000",
    "GPGSA,A,1,,,,,,,,,,,,,,,",
    "GPRMC,000022.021,V,,,,,,,150209,,,N",
    "GPVTG,,T,,M,,N,,K,N",
    "GPGSV,1,1,00",
    line("GPGGA,000023.021,,,,,0,00,,,M,0.0,M,,0000", start="$$"),
    b"$GPGGA,000024.021,,,,,0,00,,,M,0.0,M,,0000\r\n",
    "PSRF151,01",
    "GPGGA,000026.021,4717.1152,,00833.9179,E,6,00,,,M,0.0,M,,0000",
])

# Trimble dual-antenna GNSS heading (RTK fixed) plus a gyro (HE) and a fluxgate (HC), Oslo fjord.
write("trimble_heading.nmea", [
    "GPGGA,101544.00,5957.3917833,N,01043.5822167,E,4,16,0.7,98.221,M,39.431,M,1.0,0031",
    "GPGST,101544.00,0.012,0.010,0.008,45.2,0.009,0.009,0.017",
    "GPHDT,271.123,T",
    "HEHDT,271.1,T",
    "HEROT,-3.2,A",
    "GPVTG,271.12,T,268.84,M,3.802,N,7.042,K,D",
    "GPZDA,101544.00,12,09,2023,+02,00",
    "HCHDG,98.3,0.0,E,12.6,W",
    "PTNL,AVR,101544.00,+271.1230,Yaw,-0.5210,Tilt,,,1.012,3,1.2,16",
    "GPHDT,,T",
    "GPHDT,361.5,T",
    "HEROT,,V",
])

# Doppler log output (VBW) from a DVL (VD) and a speed log (VW, II), 4 Hz: water and bottom
# track, bottom lost, the NMEA 3 ten-field form, lower-case checksum, astern, a missing and a
# wrong checksum, NUL bytes, a truncated line, LF-only line ends, an overlong line.
write("doppler_vbw.nmea", [
    "VDVBW,3.12,-0.08,A,3.05,0.11,A",
    "VDVBW,3.14,-0.07,A,,,V",
    "VDVBW,3.10,-0.09,A,3.02,0.12,A,0.05,A,0.04,A",
    line("VWVBW,2.95,-0.02,A,2.91,0.05,A", lower=True),
    "VDVBW,-0.25,0.00,A,-0.21,0.01,A",
    b"$VDVBW,3.11,-0.08,A,3.04,0.10,A\r\n",
    b"$VDVBW,3.11,-0.08,A,3.04,0.10,A*00\r\n",
    b"$VDVBW,3.11,-0\x00\x00\x00.08,A,3.04,0.10,A*51\r\n",
    b"$VDVBW,3.1\n",
    "VDDPT,12.3,0.5",
    "VDVBW,3.13,-0.08,A,3.06",
    line("IIVBW,3.09,-0.10,A,3.01,0.09,A", end="\n"),
    b"$VDVBW," + b"3.1" * 60 + b"*00\r\n",
    line("VDVBW,3.08,-0.11,A,3.00,0.08,A", end="\n"),
])

# 1 Hz tracks for the replay, TCP and gpsd (gpsfake) tests: a GP talker receiver moving at about
# 1.5 m/s north-east from 38°44.6' N 9°09.3' W. gpsd skips the first epochs while it identifies
# the device, so its log is longer.
def track(epochs):
    out = []
    for k in range(epochs):
        lat_min = 44.60000 + k * 0.000573   # 0.000573' of latitude ≈ 1.06 m
        lon_min = 9.30000 - k * 0.000735    # ≈ 1.06 m east (longitude W decreasing)
        t = "1200%02d.00" % k
        lat = "38%08.5f" % lat_min
        lon = "009%08.5f" % lon_min
        out.append("GPRMC,%s,A,%s,N,%s,W,2.92,45.0,150623,,,A" % (t, lat, lon))
        out.append("GPGGA,%s,%s,N,%s,W,1,09,0.9,12.0,M,51.9,M,," % (t, lat, lon))
        out.append("GPGSA,A,3,02,05,13,15,18,20,23,24,29,,,,1.6,0.9,1.3")
    return out


write("track_12s.nmea", track(12))
write("gpsd_track_40s.nmea", track(40))
