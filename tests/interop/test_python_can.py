#!/usr/bin/python3
"""Interop with Debian's python3-can (an independent implementation of the udp_multicast bus).

1. python-can sends classic, FD, extended and remote frames; `aware can dump --json` must decode
   every field.
2. `aware can send` sends frames; python-can must receive them, and the raw datagram must carry
   exactly the keys python-can itself packs (so can.logger / can.viewer read our bus).
Exit 77 (skipped) when this host cannot loop multicast back to itself.
"""
import json
import socket
import struct
import subprocess
import sys
import time

import can
import msgpack
from can.interfaces.udp_multicast.utils import pack_message

AWARE = sys.argv[1]
GROUP, PORT = "239.74.163.7", 43177
SPEC = f"udp:{GROUP}:{PORT}"


def multicast_works():
    a = can.Bus(interface="udp_multicast", channel=GROUP, port=PORT, fd=True)
    b = can.Bus(interface="udp_multicast", channel=GROUP, port=PORT, fd=True)
    try:
        a.send(can.Message(arbitration_id=1, data=b"", is_extended_id=False))
        return b.recv(1.0) is not None
    finally:
        a.shutdown()
        b.shutdown()


def python_to_aware():
    sent = [
        can.Message(arbitration_id=0x123, data=bytes([1, 2, 3]), is_extended_id=False),
        can.Message(arbitration_id=0x1F334455, data=bytes(range(12)), is_fd=True, bitrate_switch=True),
        can.Message(arbitration_id=0x7FF, is_remote_frame=True, is_extended_id=False),
        can.Message(arbitration_id=0x200, data=bytes(range(64)), is_fd=True, error_state_indicator=True,
                    is_extended_id=False),
    ]
    dump = subprocess.Popen([AWARE, "can", "dump", "--can", SPEC, "--json", "--count", str(len(sent)),
                             "--timeout", "10"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    dump.stderr.readline()  # "listening on ..."
    bus = can.Bus(interface="udp_multicast", channel=GROUP, port=PORT, fd=True)
    time.sleep(0.2)
    for m in sent:
        bus.send(m)
    out, err = dump.communicate(timeout=20)
    bus.shutdown()
    got = [json.loads(line) for line in out.splitlines() if line.strip()]
    assert dump.returncode == 0, f"aware can dump failed: {err}"
    assert len(got) == len(sent), f"sent {len(sent)} frames, aware decoded {len(got)}"
    for m, g in zip(sent, got):
        assert g["id"] == m.arbitration_id, (m, g)
        assert g["extended"] == m.is_extended_id, (m, g)
        assert g["fd"] == m.is_fd and g["brs"] == m.bitrate_switch and g["esi"] == m.error_state_indicator, (m, g)
        assert g["remote"] == m.is_remote_frame, (m, g)
        assert bytes.fromhex(g["data"]) == bytes(m.data), (m, g)
    print(f"python-can -> aware: {len(got)} frames decoded field for field")


def aware_to_python():
    frames = ["123#DEADBEEF", "1F334455##1" + "ab" * 12, "7FF#R", "200##3" + "00112233" * 16]
    bus = can.Bus(interface="udp_multicast", channel=GROUP, port=PORT, fd=True)
    # A raw socket on the group too, to see the datagram itself.
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    raw.bind(("", PORT))
    raw.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                   socket.inet_aton(GROUP) + struct.pack("@I", socket.INADDR_ANY))
    raw.settimeout(5)
    subprocess.run([AWARE, "can", "send", "--can", SPEC] + frames, check=True)
    got = [bus.recv(5.0) for _ in frames]
    bus.shutdown()
    assert all(g is not None for g in got), f"python-can received {sum(g is not None for g in got)} of {len(frames)}"
    expect = [(0x123, False, False, False, bytes.fromhex("DEADBEEF")),
              (0x1F334455, True, True, False, bytes.fromhex("ab" * 12)),
              (0x7FF, False, False, True, b""),
              (0x200, False, True, False, bytes.fromhex("00112233" * 16))]
    for (aid, ext, fd, rtr, data), g in zip(expect, got):
        assert g.arbitration_id == aid and g.is_extended_id == ext and g.is_fd == fd, g
        assert g.is_remote_frame == rtr and bytes(g.data) == data, g
        assert g.dlc == len(data), g
    assert got[1].bitrate_switch and got[3].bitrate_switch and got[3].error_state_indicator
    datagram = raw.recv(4096)
    raw.close()
    ours = msgpack.unpackb(datagram, raw=False)
    theirs = msgpack.unpackb(pack_message(can.Message()), raw=False)
    assert set(ours) == set(theirs), f"keys differ: ours {sorted(ours)}, python-can {sorted(theirs)}"
    for k in theirs:
        assert type(ours[k]) is type(theirs[k]) or k == "channel", (k, ours[k], theirs[k])
    print(f"aware -> python-can: {len(got)} frames received; datagram keys match python-can's exactly")


if __name__ == "__main__":
    if not multicast_works():
        print("SKIP: this host does not loop IPv4 multicast back (no route for 239.0.0.0/8)")
        sys.exit(77)
    python_to_aware()
    aware_to_python()
