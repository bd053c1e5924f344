#!/usr/bin/env python3
"""Prints the RTPS traffic of keyed or all user writers on one interface, as it crosses the wire.

  sudo deploy/diagnostics/rtps-sniff.py SECONDS [--iface eth0] [--host 10.217.0.1] [--all-writers]

One line per DATA, HEARTBEAT, GAP and ACKNACK submessage (incoming and outgoing): time, direction,
peer, UDP port, the sender's GUID prefix (bytes 4-7: the process part in Fast DDS), and per kind: the sequence number, the
first/last of a HEARTBEAT, the missing sequence numbers an ACKNACK asks for, the INFO_DST prefix.
What found the heartbeat instance-key bug (docs/deployment.md, "Measured", 2026-12-22): every
heartbeat arrived and was acknowledged with nothing missing, so the loss was in the reader's
history, not on the wire. Run it inside a host's namespace (`ip netns exec NS ...`) for the
multi-host test's hosts. Needs root (an AF_PACKET socket); Python 3 standard library only.
"""
import argparse
import socket
import struct
import time

KINDS = {0x15: "DATA", 0x07: "HB", 0x08: "GAP", 0x06: "ACKNACK"}


def sn(b, e):
    hi, lo = struct.unpack(e + "iI", b[:8])
    return (hi << 32) + lo


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seconds", type=float)
    ap.add_argument("--iface", default="eth0")
    ap.add_argument("--host", help="only traffic to or from this IPv4 address")
    ap.add_argument("--all-writers", action="store_true", help="every user writer, not only keyed ones (kind 0x02)")
    a = ap.parse_args()
    s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(0x0003))
    s.bind((a.iface, 0))
    t0 = time.time()
    end = t0 + a.seconds
    while time.time() < end:
        s.settimeout(max(0.01, end - time.time()))
        try:
            pkt, addr = s.recvfrom(70000)
        except socket.timeout:
            break
        out = addr[2] == socket.PACKET_OUTGOING
        if pkt[12:14] != b"\x08\x00":
            continue
        pkt = pkt[14:]
        ihl = (pkt[0] & 15) * 4
        if pkt[9] != 17 or struct.unpack(">H", pkt[6:8])[0] & 0x1FFF:
            continue  # not UDP, or an IP fragment after the first
        src, dst = socket.inet_ntoa(pkt[12:16]), socket.inet_ntoa(pkt[16:20])
        if a.host and a.host not in (src, dst):
            continue
        udp = pkt[ihl:]
        dport = struct.unpack(">H", udp[2:4])[0]
        r = udp[8:]
        if r[:4] != b"RTPS":
            continue
        prefix, p, dst_prefix = r[8:20].hex()[8:16], 20, "-"
        while p + 4 <= len(r):
            sid, fl = r[p], r[p + 1]
            e = "<" if fl & 1 else ">"
            ln = struct.unpack(e + "H", r[p + 2:p + 4])[0]
            body = r[p + 4:p + 4 + ln]
            writer = body[8:12] if sid == 0x15 else body[4:8]
            if sid == 0x0E:
                dst_prefix = body[:12].hex()[8:16]
            elif sid in KINDS and len(writer) == 4 and (a.all_writers and writer[3] in (0x02, 0x03) or writer[3] == 0x02):
                tag = "%7.3f %s %s:%d pfx=%s wr=%s" % (time.time() - t0, "OUT" if out else "IN ", dst if out else src, dport,
                                                      prefix, writer.hex())
                if sid == 0x15:
                    print(tag, "DATA sn=%d dst=%s" % (sn(body[12:20], e), dst_prefix))
                elif sid == 0x07:
                    print(tag, "HB first=%d last=%d" % (sn(body[8:16], e), sn(body[16:24], e)))
                elif sid == 0x08:
                    print(tag, "GAP start=%d base=%d" % (sn(body[8:16], e), sn(body[16:24], e)))
                else:
                    base = sn(body[8:16], e)
                    nbits = struct.unpack(e + "I", body[16:20])[0]
                    words = [struct.unpack(e + "I", body[20 + 4 * i:24 + 4 * i])[0] for i in range((nbits + 31) // 32)]
                    missing = [base + i for i in range(nbits) if words[i // 32] >> (31 - i % 32) & 1]
                    print(tag, "ACKNACK base=%d missing=%s dst=%s" % (base, missing[:10], dst_prefix))
            if ln == 0:
                break
            p += 4 + ln


if __name__ == "__main__":
    main()
