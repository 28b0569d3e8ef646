#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz harnesses: test/fuzz/corpus/<harness>/<seed>.

Seeds are small, named inputs in each harness's input format (the comment at the top of each
test/fuzz/fuzz_<harness>.cpp): valid frames and message sequences, the reference config and URDF
(as shipped and without comments), a valid key file, LCM messages encoded by the generated Python
types, and known-bad inputs (the 28-byte command_t killer of platform-facts.md, the findings of
docs/fuzzing.md). The output is deterministic; rerun after changing a harness's input format or
the reference files, and commit the result.

Usage: test/fuzz/make_corpus.py [--lcm-python DIR]   (DIR: lcm-gen's Python output, default the
       first of build/*/lcmtypes/python that exists; stdlib only)
"""

import argparse
import glob
import hashlib
import hmac
import math
import os
import re
import shutil
import struct
import sys

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
OUT = os.path.join(ROOT, "test", "fuzz", "corpus")


def u8(v):
    return struct.pack("<B", v & 0xFF)


def u16(v):
    return struct.pack("<H", v & 0xFFFF)


def u32(v):
    return struct.pack("<I", v & 0xFFFFFFFF)


def i64(v):
    return struct.pack("<q", v)


def f64(v):
    return struct.pack("<d", v)


class Corpus:
    def __init__(self, name):
        self.dir = os.path.join(OUT, name)
        shutil.rmtree(self.dir, ignore_errors=True)
        os.makedirs(self.dir)
        self.count = 0

    def add(self, name, data):
        if isinstance(data, str):
            data = data.encode("utf-8")
        with open(os.path.join(self.dir, name), "wb") as f:
            f.write(data)
        self.count += 1


# --- CAN frames ---------------------------------------------------------------------------------
CAN_EFF = 0x80000000
CAN_RTR = 0x40000000
CAN_ERR = 0x20000000


def socket_frame(can_id, data, fd=False, brs=False, length=None):
    """fuzz_support.h readSocketFrame: header, can_id u32, len, data."""
    n = len(data) if length is None else length
    return u8((1 if fd else 0) | (2 if brs else 0)) + u32(can_id) + u8(n) + bytes(data)


def on_id(data, flags=0, length=None):
    """fuzz_support.h readFrameOnId (after the id has been chosen): flags, len, data."""
    n = len(data) if length is None else length
    return u8(flags) + u8(n) + bytes(data)


def be16(v):
    return struct.pack(">h", v)


# --- F/T sensor ---------------------------------------------------------------------------------
def ft_pair(counter, forces=(0, 0, -1932), torques=(10, -20, 30), status=0):
    a = b"".join(be16(v) for v in forces) + u8(counter) + u8(status)
    b = b"".join(be16(v) for v in torques) + u8(counter) + u8(0)
    # op 0: frame on the block, offset byte = id offset + 1 (base-1 .. base+4)
    return u8(0) + u8(1) + on_id(a) + u8(0) + u8(2) + on_id(b)


def ft_stream(n, start=0, **kw):
    out = b""
    for k in range(n):
        out += ft_pair((start + k) & 0xFF, **kw) + u8(4)  # then tick()
    return out


def ft_sensor():
    c = Corpus("ft_sensor")
    for cfg in range(4):
        c.add(f"stream_cfg{cfg}", u8(cfg) + ft_stream(6))
    c.add("tare_then_stream", u8(0) + u8(5) + u8(3) + ft_stream(5))
    c.add("tare_zero_means_one", u8(0) + u8(5) + u8(0) + ft_stream(2))
    c.add("counter_wrap", u8(0) + ft_stream(8, start=252))
    c.add("missed_samples", u8(0) + ft_pair(1) + ft_pair(5) + ft_pair(200))
    c.add("repeated_sample", u8(0) + ft_pair(7) + ft_pair(7))
    c.add("b_without_a", u8(0) + u8(0) + u8(2) + on_id(bytes(8)) + ft_pair(1))
    c.add("a_twice", u8(0) + u8(0) + u8(1) + on_id(bytes(8)) + ft_pair(1))
    c.add("counter_mismatch", u8(0) + u8(0) + u8(1) + on_id(bytes(6) + b"\x05\x00") + u8(0) + u8(2)
          + on_id(bytes(6) + b"\x06\x00"))
    c.add("reserved_ids", u8(0) + u8(0) + u8(3) + on_id(bytes(8)) + u8(0) + u8(4) + on_id(bytes(8)))
    c.add("ids_outside_block", u8(0) + u8(0) + u8(0) + on_id(bytes(8)) + u8(0) + u8(5) + on_id(bytes(8)))
    c.add("short_frame", u8(0) + u8(0) + u8(1) + on_id(bytes(7)) + ft_pair(2))
    c.add("rtr_fd_ext_err", u8(0) + b"".join(u8(0) + u8(1) + on_id(bytes(8), flags=0x80 | bit) for bit in (1, 2, 4, 8)))
    c.add("saturated_counts", u8(0) + ft_pair(1, forces=(32767, -32768, 0), torques=(0, 0, 32767)) + u8(4))
    c.add("status_clip_overload", u8(0) + ft_pair(1, status=0x7F) + ft_pair(2, status=0x40) + ft_pair(3, status=0x80))
    c.add("saturation_cfg_small", u8(3 | (10 << 2)) + ft_pair(1, forces=(11, 0, 0)) + u8(4) + u8(4))
    c.add("stale_after_ticks", u8(0) + ft_pair(1) + u8(4) * 6)
    c.add("bias_nan_then_tare", u8(0) + u8(6) + f64(math.nan) + f64(1.0) * 5 + ft_pair(1) + u8(5) + u8(1) + ft_pair(2))
    c.add("bias_finite", u8(0) + u8(6) + f64(1.5) + f64(-0.8) + f64(3.2) + f64(0.05) + f64(-0.02) + f64(0.01)
          + ft_stream(2))
    c.add("reset_midway", u8(0) + ft_stream(3) + u8(7) + ft_stream(3, start=0))
    a = b"".join(be16(v) for v in (100, -200, 300)) + b"\x09\x00"
    b = b"".join(be16(v) for v in (1, 2, 3)) + b"\x09\x00"
    c.add("socket_frames", u8(0) + u8(3) + socket_frame(0x001, a) + u8(3) + socket_frame(0x002, b)
          + u8(3) + socket_frame(0x001 | CAN_EFF, a) + u8(3) + socket_frame(0x002 | CAN_ERR, b)
          + u8(3) + socket_frame(0x001, a + bytes(56), fd=True))
    c.add("top_block_wraps_to_command_id", u8(1) + u8(0) + u8(5) + on_id(bytes(8)) + ft_stream(2))
    return c


# --- F/T command ----------------------------------------------------------------------------------
def ft_command():
    c = Corpus("ft_command")
    for name, data in (("start", b"\x0b" + bytes(7)), ("stop", b"\x0c" + bytes(7)),
                       ("set_rate_1000", b"\x10\x03\xe8" + bytes(5)), ("unknown", b"\x42" + bytes(7))):
        c.add(name, u8(0) + u8(0) + on_id(data))
    c.add("short", u8(0) + u8(0) + on_id(b"\x0b"))
    c.add("long_fd", u8(0) + u8(0) + on_id(b"\x0b" + bytes(11), flags=0x84))
    c.add("rtr", u8(0) + u8(0) + on_id(b"\x0b" + bytes(7), flags=0x82))
    c.add("extended", u8(0) + u8(0) + on_id(b"\x0b" + bytes(7), flags=0x81))
    c.add("error_frame", u8(0) + u8(0) + on_id(bytes(8), flags=0x88))
    c.add("other_ids", u8(0) + u8(2) + socket_frame(0x065, b"\x0b" + bytes(7)) + u8(2) + socket_frame(0x001, bytes(8)))
    c.add("encoded_all", u8(0) + u8(3) + u8(0x0B) + u16(0) + u8(3) + u8(0x0C) + u16(0) + u8(3) + u8(0x10) + u16(65535)
          + u8(3) + u8(0xFF) + u16(7))
    c.add("cfg_top_id", u8(1) + u8(0) + on_id(b"\x10\x00\x64" + bytes(5)) + u8(2) + socket_frame(0x7FF, b"\x0c" + bytes(7)))
    return c


# --- CANopen ----------------------------------------------------------------------------------------
FUNCS = {"nmt": 0, "sync": 1, "emcy": 2, "tpdo1": 3, "rpdo1": 4, "sdo_resp": 5, "sdo_req": 6, "hb": 7}


def co(func, node, data, flags=0):
    """fuzz_canopen.cpp sel 1: function index, node (not for NMT/SYNC), then readFrameOnId."""
    out = u8(1) + u8(FUNCS[func])
    if func not in ("nmt", "sync"):
        out += u8(node)
    return out + on_id(data, flags=flags)


def sdo(cmd, index, sub, value=0):
    return bytes([cmd]) + struct.pack("<HB", index, sub) + struct.pack("<I", value & 0xFFFFFFFF)


def canopen():
    c = Corpus("canopen")
    c.add("nmt_start_all", co("nmt", 0, b"\x01\x00"))
    c.add("nmt_reset_comm_node5", co("nmt", 0, b"\x82\x05"))
    c.add("nmt_bad", co("nmt", 0, b"\x03\x05") + co("nmt", 0, b"\x01\x80") + co("nmt", 0, b"\x01"))
    c.add("sync_plain", co("sync", 0, b""))
    c.add("sync_counter", co("sync", 0, b"\x07") + co("sync", 0, b"\x00") + co("sync", 0, b"\x01\x02"))
    c.add("emcy_following_error", co("emcy", 0x11, struct.pack("<HB", 0x8611, 0x21) + bytes(5)))
    c.add("emcy_reset_and_short", co("emcy", 0x11, bytes(8)) + co("emcy", 0x11, bytes(7)))
    c.add("tpdo1", co("tpdo1", 0x11, struct.pack("<Hi", 0x1237, 5_000_000)))
    c.add("tpdo1_long", co("tpdo1", 0x7F, struct.pack("<Hi", 0x0240, -1) + b"\x00\x00"))
    c.add("rpdo1", co("rpdo1", 0x11, struct.pack("<Hi", 0x000F, 12345)))
    c.add("rpdo1_short", co("rpdo1", 0x11, b"\x0f\x00\x00"))
    for size, cmd in ((1, 0x2F), (2, 0x2B), (4, 0x23)):
        c.add(f"sdo_download_{size}", co("sdo_req", 0x11, sdo(cmd, 0x1017, 0, 50)))
    c.add("sdo_download_unsized", co("sdo_req", 0x11, sdo(0x22, 0x6060, 0, 8)))
    c.add("sdo_download_segmented", co("sdo_req", 0x11, sdo(0x21, 0x1008, 0, 10)))
    c.add("sdo_upload_request", co("sdo_req", 0x11, sdo(0x40, 0x6041, 0)))
    c.add("sdo_abort_client", co("sdo_req", 0x11, sdo(0x80, 0x6041, 0, 0x05040000)))
    c.add("sdo_upload_response", co("sdo_resp", 0x11, sdo(0x43, 0x1000, 0, 0x00020192))
          + co("sdo_resp", 0x11, sdo(0x4F, 0x6061, 0, 0xFFFFFF08)) + co("sdo_resp", 0x11, sdo(0x4B, 0x6041, 0, 0x0237)))
    c.add("sdo_upload_segmented", co("sdo_resp", 0x11, sdo(0x41, 0x1008, 0, 20)))
    c.add("sdo_download_response", co("sdo_resp", 0x11, sdo(0x60, 0x1017, 0)))
    c.add("sdo_abort_server", co("sdo_resp", 0x11, sdo(0x80, 0x6060, 0, 0x06090030)))
    c.add("sdo_block_and_short", co("sdo_resp", 0x11, sdo(0xC0, 0x1000, 0)) + co("sdo_req", 0x11, sdo(0x40, 0x1000, 0)[:7]))
    c.add("heartbeats", co("hb", 0x11, b"\x00") + co("hb", 0x11, b"\x05") + co("hb", 0x11, b"\x85")
          + co("hb", 0x11, b"\x7f") + co("hb", 0x11, b"\x04") + co("hb", 0x11, b"\x06"))
    c.add("node_ranges", co("tpdo1", 0, bytes(6)) + co("tpdo1", 0x80, bytes(6)) + co("hb", 0xFF, b"\x05"))
    c.add("flags_on_valid_ids", co("tpdo1", 0x11, bytes(6), flags=0x81) + co("tpdo1", 0x11, bytes(6), flags=0x82)
          + co("tpdo1", 0x11, bytes(6), flags=0x84) + co("tpdo1", 0x11, bytes(6), flags=0x88))
    c.add("socket_frames", u8(0) + socket_frame(0x191, struct.pack("<Hi", 0x1237, 7)) + u8(0)
          + socket_frame(0x000, b"\x81\x00") + u8(0) + socket_frame(0x591 | CAN_RTR, bytes(8)))
    c.add("helpers", u8(3) + u16(0x0237) + u16(0x0080) + u32(0xFFFFFF80) + u8(1) + u16(0x8611) + u32(0x06020000)
          + u16(0x6060) + u8(3) + u16(0x004F) + u16(0x000F) + u32(0x00800000) + u8(3) + u16(0) + u32(0) + u16(0xFFFF))
    c.add("periods", b"".join(u8(4) + f64(p) for p in (1e-3, 3e-4, 1.0 / 3000.0, 2e-3, 255.0, 256.0, 1e-7,
                                                         math.nan, -1.0, math.inf, 0.0)))
    c.add("scalings", u8(5) + f64(1e7) + f64(0.0) + u8(1) + f64(0.5)
          + u8(5) + f64(1e7) + f64(1.0) + u8(0xFF) + f64(0.75)
          + u8(5) + f64(1e7) + f64(0.0) + u8(1) + f64(300.0)
          + u8(5) + f64(1e7) + f64(0.0) + u8(1) + f64(math.nan)
          + u8(5) + f64(0.0) + f64(0.0) + u8(1) + f64(0.5)
          + u8(5) + f64(1e7) + f64(0.0) + u8(2) + f64(0.5))
    return c


# --- CiA 402 master ---------------------------------------------------------------------------------
def master():
    c = Corpus("cia402_master")
    ROUND = u8(11)
    boot = ROUND * 60
    hold = u8(8) + u8(0) + bytes(6)  # writeTargets near the held positions
    for cfg in (0x00, 0x91, 0x2E, 0xF7):
        c.add(f"boot_to_operational_cfg{cfg:02x}", u8(cfg) + boot + (hold + ROUND) * 5)
    c.add("operational_then_emcy", u8(0) + boot + u8(6) + u8(2) + u16(0x2310) + u8(0x03) + ROUND * 3
          + u8(9) + u8(3) + ROUND * 10)
    c.add("operational_then_drive_fault", u8(0) + boot + u8(5) + u8(1) + u16(0x0218) + u32(5_000_000) + ROUND * 3
          + u8(9) + u8(3) + ROUND * 12)
    c.add("quick_stop_disable", u8(0) + boot + u8(9) + u8(0) + ROUND * 3 + u8(9) + u8(1) + ROUND * 3 + u8(9) + u8(3)
          + ROUND * 8)
    c.add("heartbeat_lost", u8(0) + boot + u8(7) + u8(0x8A) + ROUND)
    c.add("bootup_timeout", u8(0) + u8(7) + u8(0) + u8(7) + u8(0xE5) + u8(7) + u8(0xE5))
    c.add("unexpected_bootup", u8(0) + boot + u8(2) + u8(4) + ROUND)
    # Two rounds: the reset is sent, the drives boot; the first SDO (upload 0x1000) is pending.
    c.add("sdo_abort", u8(0) + ROUND * 2 + u8(4) + u8(0) + u8(0x80) + u32(0x06020000) + ROUND * 3)
    c.add("wrong_device_type", u8(0) + ROUND * 2 + u8(4) + u8(3) + u8(0x40) + u32(0x00000191) + ROUND * 3)
    c.add("sdo_wrong_kind", u8(0) + ROUND * 3 + u8(4) + u8(1) + u8(0xE3) + u32(0) + ROUND)
    c.add("sdo_timeout", u8(0) + ROUND * 3 + u8(7) + u8(0x8B) + ROUND)
    c.add("tpdo_timeout", u8(0) + boot + u8(7) + u8(0x05) + u8(7) + u8(0x81))
    c.add("invalid_targets", u8(0) + boot + u8(8) + u8(1) + f64(math.nan) + f64(1e300) + f64(0.5) * 4 + ROUND)
    c.add("ports_full", u8(0x30) + ROUND * 5 + u8(10) + u8(0x3F) + ROUND * 5 + u8(10) + u8(0) + boot)
    c.add("abort_and_restart", u8(0) + ROUND * 10 + u8(9) + u8(2) + ROUND + u8(9) + u8(4) + boot)
    c.add("time_backwards", u8(0) + ROUND * 5 + u8(7) + u8(0xFF) + ROUND * 5)
    c.add("nmt_state_in_operation", u8(0) + boot + u8(3) + u8(5) + u8(0x7F) + ROUND)
    c.add("raw_frames", u8(0) + ROUND * 2 + u8(0) + socket_frame(0x711, b"\x00") + u8(1) + u8(1) + u8(0) + on_id(
        struct.pack("<Hi", 0x0237, 1)) + u8(0) + socket_frame(0x091, struct.pack("<HB", 0x1000, 1) + bytes(5)))
    return c


# --- error frames -----------------------------------------------------------------------------------
def error_frame():
    c = Corpus("error_frame")
    classes = {"tx_timeout": 0x001, "lostarb": 0x002, "crtl": 0x004, "prot": 0x008, "trx": 0x010, "ack": 0x020,
               "busoff": 0x040, "buserror": 0x080, "restarted": 0x100, "cnt": 0x200, "unknown": 0x10000}
    for name, cls in classes.items():
        c.add(f"class_{name}", u8(1) + u32(cls) + on_id(bytes(8)))
    for name, ctrl in (("rx_overflow", 0x01), ("tx_overflow", 0x02), ("rx_warning", 0x04), ("tx_warning", 0x08),
                       ("rx_passive", 0x10), ("tx_passive", 0x20), ("active", 0x40)):
        c.add(f"crtl_{name}", u8(1) + u32(0x004) + on_id(bytes([0, ctrl]) + bytes(6)))
    c.add("crtl_short", u8(1) + u32(0x004) + on_id(b"\x00"))
    c.add("busoff_and_passive", u8(1) + u32(0x044) + on_id(bytes([0, 0x30]) + bytes(6)))
    c.add("socket_error_frames", u8(0) + socket_frame(CAN_ERR | 0x040, bytes(8)) + u8(0) + socket_frame(0x123, bytes(8)))
    return c


# --- rig configuration ------------------------------------------------------------------------------
def strip_yaml_comments(text):
    out = []
    for line in text.splitlines():
        # Comments in the reference config never follow a quote, so cutting at " #" is safe.
        line = re.sub(r"\s+#.*$", "", line) if not line.lstrip().startswith("#") else ""
        if line.strip():
            out.append(line)
    return "\n".join(out) + "\n"


def rig_config():
    c = Corpus("rig_config")
    ref = open(os.path.join(ROOT, "config", "validation.yaml"), encoding="utf-8").read()
    small = strip_yaml_comments(ref)
    c.add("reference", ref)
    c.add("reference_no_comments", small)

    def ov(text, *sets):
        return text.encode() + b"".join(b"\0" + s.encode() for s in sets)

    c.add("set_kp", ov(small, "compensation.kp=0.8"))
    c.add("set_modes", ov(small, "compensation.mode=none", "contact.mode=bilateral", "can.clock=free"))
    c.add("set_rate_and_list", ov(small, "loop.rate_hz=500", "validation.sweep.kp=[0.5, 1.5]"))
    c.add("set_bad_value", ov(small, "compensation.kp=[", "loop.rate_hz"))
    c.add("set_section_and_missing", ov(small, "can=1", "nosuch.key=2", "=3", "a..b=4"))
    c.add("set_type_errors", ov(small, "can.drives=7", "sensor.seed=-1", "executive.realtime.priority=1e9"))
    sections = re.split(r"\n(?=[a-z])", small)
    c.add("no_can_no_executive", "\n".join(s for s in sections if not s.startswith(("can:", "executive:"))) + "\n")
    c.add("explicit_mounting", small.replace(
        "active_port_mounting: mated_at_home",
        "active_port_mounting: explicit\n  active_port_in_base: {position_m: [0, 0, 1.7], rpy_rad: [0, 0, 0]}"))
    c.add("transport_delay_number", small.replace("transport_delay_s: auto", "transport_delay_s: 0.004"))
    c.add("unknown_key", small.replace("loop:\n", "loop:\n  extra: 1\n"))
    c.add("missing_key", small.replace("  rate_hz: 1000\n", ""))
    c.add("wrong_types", small.replace("mass_kg: 300.0", "mass_kg: [300]").replace("seed: 42", "seed: forty-two"))
    c.add("out_of_range", small.replace("rate_hz: 1000", "rate_hz: 1e400").replace("kp: 1.0", "kp: -1"))
    c.add("non_symmetric_inertia", small.replace("[[40.0, 0.0, 0.0], [0.0, 40.0, 0.0]", "[[40.0, 1.0, 0.0], [0.0, 40.0, 0.0]", 1))
    c.add("closures_five", re.sub(r"    - \{leg_tip_link: leg6_tip, top_anchor_link: top_anchor6\}\n", "", small))
    c.add("closures_swapped", small.replace("leg1_tip", "legX_tip").replace("leg2_tip", "leg1_tip").replace("legX_tip", "leg2_tip"))
    c.add("urdf_missing", small.replace("urdf: stewart.urdf", "urdf: /nonexistent/stewart.urdf"))
    # The CI finding of session 5: an alias inside the node it names (the loader's walk recursed
    # until the stack overflowed); now refused as a cycle.
    c.add("alias_cycle", "loop: &l {rcecraft: *l\n}\nspacecraft: *l\n")
    c.add("hex_and_octal_ints", small.replace("master_node_id: 127", "master_node_id: 0x7f").replace("seed: 42", "seed: 0o52"))
    c.add("duplicate_node_and_bus", small.replace("{node_id: 2, bus: leg2", "{node_id: 1, bus: leg1"))
    c.add("anchors_aliases", "loop: &l {rate_hz: 1000}\nspacecraft: *l\n")
    c.add("recursive_alias", "loop: &a [*a]\n")
    c.add("deep_nesting", "loop: " + "[" * 3000 + "]" * 3000 + "\n")
    c.add("deep_mappings", "loop:" + "".join("\n" + " " * (i + 1) + f"k{i}:" for i in range(60)) + " 1\n")
    c.add("tabs", "loop:\n\trate_hz: 1000\n")
    c.add("empty", "")
    c.add("scalar_top", "42\n")
    c.add("multi_document", small + "---\nloop: {rate_hz: 10}\n")
    c.add("complex_keys", "? [a, b]\n: 1\nloop: {rate_hz: 1000}\n")
    c.add("binary", bytes(range(256)))
    c.add("bom_and_crlf", b"\xef\xbb\xbf" + small.replace("\n", "\r\n").encode())
    return c


# --- URDF -------------------------------------------------------------------------------------------
def urdf():
    c = Corpus("urdf")
    ref = open(os.path.join(ROOT, "config", "stewart.urdf"), encoding="utf-8").read()
    small = re.sub(r"<!--.*?-->", "", ref, flags=re.S)
    small = "\n".join(l.strip() for l in small.splitlines() if l.strip()) + "\n"
    c.add("reference", ref)
    c.add("reference_no_comments", small)
    c.add("two_parents", small.replace('<child link="top_anchor1"/>', '<child link="leg1_tip"/>', 1))
    c.add("missing_limit", re.sub(r'(<joint name="leg2_slide".*?)<limit[^>]*/>', r"\1", small, count=1, flags=re.S))
    # The top link as an element (with its <collision> since session 9) removed, whatever it holds.
    c.add("no_top_link", re.sub(r'<link name="top_link"(/>|>.*?</link>)', "", small, count=1, flags=re.S))
    # The collision geometry the loader reads and refuses (PlatformCollision): a mesh housing, a
    # cylinder without its radius (urdfdom drops it with an error), a plate not under its frame.
    c.add("collision_mesh_leg", re.sub(r'(<link name="leg3_cyl">.*?<geometry>)<cylinder[^>]*/>', r'\1<mesh filename="h.stl"/>',
                                       small, count=1, flags=re.S))
    c.add("collision_no_radius", re.sub(r'(<link name="leg1_rod">.*?)<cylinder radius="[^"]*"', r"\1<cylinder", small,
                                        count=1, flags=re.S))
    c.add("collision_plate_above", re.sub(r'(<link name="top_link">.*?<origin xyz="0 0 )-', r"\1", small, count=1, flags=re.S))
    # The leg cylinders against the capsule between the joint centres (a housing past the shortest
    # leg, a rod past its tip), and a <collision> on a link the check does not take (a bracket).
    c.add("collision_long_housing", re.sub(r'(<link name="leg2_cyl">.*?<cylinder radius="0.03" length=")[^"]*"',
                                           r'\g<1>1.2"', small, count=1, flags=re.S))
    c.add("collision_rod_past_tip", re.sub(r'(<link name="leg5_rod">.*?<origin xyz="0 0 )[^"]*"', r'\g<1>1.1"', small,
                                           count=1, flags=re.S))
    c.add("collision_bracket", small.replace("</robot>", '<link name="bracket"><collision><geometry><box size="0.1 0.1 0.1"/>'
                                             '</geometry></collision></link><joint name="bracket_fixed" type="fixed">'
                                             '<parent link="top_link"/><child link="bracket"/></joint></robot>'))
    c.add("top_fixed_not_floating", small.replace('name="top_floating" type="floating"', 'name="top_floating" type="fixed"'))
    c.add("slide_revolute", small.replace('name="leg3_slide" type="prismatic"', 'name="leg3_slide" type="revolute"'))
    c.add("parallel_axes", re.sub(r'(<joint name="leg1_u2".*?<axis xyz=")0 1 0', r"\g<1>1 0 0", small, count=1, flags=re.S))
    c.add("zero_axis", re.sub(r'(<joint name="leg1_slide".*?<axis xyz=")[^"]*', r"\g<1>0 0 0", small, count=1, flags=re.S))
    c.add("nan_origin", small.replace('<origin xyz="0 0 1.1" rpy="0 0 0"/>', '<origin xyz="nan 0 1.1" rpy="0 0 0"/>'))
    c.add("inverted_limits", re.sub(r'(<joint name="leg4_slide".*?<limit lower=")([^"]*)" upper="([^"]*)"',
                                    r'\g<1>\3" upper="\2"', small, count=1, flags=re.S))
    c.add("huge_numbers", small.replace('velocity="0.5"', 'velocity="1e400"', 1))
    c.add("anchors_coincide", small.replace("0.385672565812 -0.459626665871 0", "0 0 0"))
    c.add("top_below_base", small.replace('<origin xyz="0 0 1.1" rpy="0 0 0"/>', '<origin xyz="0 0 -1.1" rpy="0 0 0"/>'))
    c.add("floating_guess_off", small.replace('<origin xyz="0 0 1.1" rpy="0 0 0"/>', '<origin xyz="0.3 0.2 1.3" rpy="0.1 0 0.2"/>'))
    for frac in (0.1, 0.5, 0.9):
        c.add(f"truncated_{int(frac * 100)}", small[: int(len(small) * frac)])
    c.add("empty", "")
    c.add("not_xml", "robot name=x\n")
    c.add("tiny_robot", '<robot name="r"><link name="base_link"/></robot>\n')
    c.add("declarations", '<?xml version="1.0"?><!DOCTYPE robot><!-- c --><robot name="r"><link name="base_link"/>'
                          '<joint name="j" type="revolute"/></robot>\n')
    c.add("deep_nesting", "<robot name='r'>" + "<a>" * 1000 + "</a>" * 1000 + "</robot>\n")
    c.add("unterminated", '<robot name="r"><joint name="j" type="prismatic"><child link="c"')
    c.add("binary", bytes(range(256)))
    # F3 (docs/fuzzing.md): loops of joints, which urdfdom refuses but leaks. The first as
    # libFuzzer minimised it (unquoted attribute: only urdfdom's TinyXML sees the joint).
    c.add("known_bad_self_parent_unquoted", '<robot name=><link name="leg2_tip"/><joint name=""type="fixed">'
                                             '<parent link="leg2_tip"/><child link="leg2_tip"/></joint></robot>')
    c.add("self_parented_link", '<robot name="r"><link name="leg2_tip"/><joint name="j" type="fixed">'
                                '<parent link="leg2_tip"/><child link="leg2_tip"/></joint></robot>\n')
    c.add("loop_of_joints", small.replace("</robot>", '<link name="x"/><link name="y"/>'
                                          '<joint name="xy" type="fixed"><parent link="x"/><child link="y"/></joint>'
                                          '<joint name="yx" type="fixed"><parent link="y"/><child link="x"/></joint>'
                                          "</robot>"))
    return c


# --- command key ------------------------------------------------------------------------------------
def command_key():
    c = Corpus("command_key")
    key = bytes(range(32)).hex()
    c.add("valid_64_hex", key + "\n")
    c.add("valid_upper_no_newline", key.upper())
    c.add("valid_commented", "# dockhil command key (openssl rand -hex 32)\n" + key[:32] + "  # first half\n\t" + key[32:] + "\n\n")
    c.add("valid_spaced_crlf", " ".join(key[i:i + 2] for i in range(0, 64, 2)).replace(" ", "\r\n", 3) + "\r\n")
    c.add("valid_128_hex", bytes(range(64)).hex() + "\n")
    c.add("valid_hash_in_comment", key + "#tail # more\n")
    c.add("odd_digits", key + "a\n")
    c.add("short_62", key[:62] + "\n")
    c.add("short_comment_hides", key[:32] + "#" + key[32:] + "\n")
    c.add("non_hex_g", key[:10] + "g" + key[11:] + "\n")
    c.add("non_hex_utf8", key + "\u00e9\n")
    c.add("nul_byte", key[:20] + "\0" + key[20:] + "\n")
    c.add("prefix_0x", "0x" + key + "\n")
    c.add("empty", "")
    c.add("only_comment", "# nothing here\n")
    c.add("vertical_tab", key[:32] + "\v" + key[32:])
    c.add("long_2k", (key + "\n") * 32)
    return c


# --- command verifier -------------------------------------------------------------------------------
def vmsg(word="arm", sender=0, delta=1, counter=None, utime=1_700_000_000_000_000, mac="right", bit=0,
         raw_mac=bytes(32), received=100, age=0, overload=0):
    """One message operation of fuzz_command_verifier (its file comment has the format)."""
    b = u8(0)
    b += u8(["arm", "start", "stop", "reset", "tare"].index(word)) if isinstance(word, str) and word in \
        ("arm", "start", "stop", "reset", "tare") else u8(255) + u8(len(word)) + (word if isinstance(word, bytes) else word.encode())
    b += u8(sender) if isinstance(sender, int) else u8(255) + u8(len(sender)) + (sender if isinstance(sender, bytes) else sender.encode())
    b += u8(1) + i64(counter) if counter is not None else u8(0) + u8(delta)
    b += i64(utime)
    b += {"right": u8(0), "other_rig": u8(160), "other_channel": u8(192), "flip": u8(208) + u8(bit),
          "raw": u8(240) + raw_mac}[mac]
    return b + u16(received) + u16(age) + u8(overload)


RESTART, CHECK_FILE = u8(12), u8(15)


def vstate(text):
    data = text.encode() if isinstance(text, str) else text
    return u8(14) + u8(len(data)) + data


def command_verifier():
    c = Corpus("command_verifier")
    c.add("accepted_sequence", u8(0) + b"".join(vmsg(w) for w in ("arm", "start", "stop", "reset", "tare")) + CHECK_FILE)
    c.add("accepted_overload", u8(0) + b"".join(vmsg(w, overload=1) for w in ("arm", "start", "stop", "reset", "tare")))
    c.add("replay_and_stop", u8(0) + vmsg("arm") + vmsg("arm", delta=0) + vmsg("start", delta=-3) + vmsg("stop", delta=-3)
          + vmsg("stop", delta=2) + CHECK_FILE)
    c.add("replay_after_restart", u8(0) + vmsg("arm", sender=1) + RESTART + vmsg("arm", sender=1, delta=0)
          + vmsg("tare", sender=1) + RESTART + CHECK_FILE)
    c.add("max_age", u8(1) + vmsg("arm", age=999) + vmsg("start", age=1000) + vmsg("tare", age=1001) + vmsg("stop", age=60000))
    c.add("bad_macs", u8(0) + vmsg("arm", mac="other_rig") + vmsg("arm", mac="other_channel") + vmsg("stop", mac="flip", bit=77)
          + vmsg("stop", mac="raw") + vmsg("arm"))
    c.add("malformed_words", u8(0) + b"".join(vmsg(w) for w in (b"ARM", b"arm\n", b"", b"arms", b"ar", b"arm\0", b"tare ")))
    c.add("malformed_senders", u8(0) + b"".join(vmsg("arm", sender=s) for s in
                                                (b"", b"x" * 64, b"x" * 65, b"tab\there", b"\x7f", b"\xc3\xa9", b"a\nb")))
    c.add("int64_extremes", u8(0) + vmsg("arm", counter=2**63 - 1) + vmsg("stop", counter=2**63 - 1)
          + vmsg("arm", sender=2, counter=-2**63) + vmsg("arm", sender=2, counter=-2**63 + 1, utime=-2**63) + CHECK_FILE)
    c.add("key_lengths", u8(2) + vmsg("arm") + u8(4) + vmsg("tare") + u8(6) + vmsg("start"))
    c.add("long_key_64", u8(4) + vmsg("arm") + vmsg("start"))
    c.add("long_key_100", u8(6) + vmsg("reset") + vmsg("stop", delta=-1))
    c.add("state_file_good", u8(0) + vstate("# kept by dockhild\ndockhil-command-counters 1\n12 console\n-5 ops laptop #2\n")
          + vmsg("arm", delta=0) + vmsg("arm") + vmsg("arm", sender=1, delta=0) + CHECK_FILE)
    c.add("state_file_extremes", u8(0) + vstate("dockhil-command-counters 1\n-9223372036854775808 a\n9223372036854775807 console\n")
          + vmsg("arm", sender=2, delta=1) + vmsg("arm", delta=0))
    for name, text in (("leading_zero", "dockhil-command-counters 1\n007 x\n"), ("minus_zero", "dockhil-command-counters 1\n-0 x\n"),
                       ("no_newline", "dockhil-command-counters 1\n1 x"), ("duplicate", "dockhil-command-counters 1\n1 x\n2 x\n"),
                       ("overflow", "dockhil-command-counters 1\n9223372036854775808 x\n"), ("no_header", "1 x\n"),
                       ("empty", ""), ("plus", "dockhil-command-counters 1\n+1 x\n"), ("no_sender", "dockhil-command-counters 1\n1 \n"),
                       ("header_twice", "dockhil-command-counters 1\ndockhil-command-counters 1\n"),
                       ("comment_after", "dockhil-command-counters 1\n# 1 x\n3 y\n"), ("nul", b"dockhil-command-counters 1\n1 \0\n")):
        c.add(f"state_file_{name}", u8(0) + vmsg("arm") + vstate(text) + vmsg("arm", delta=0) + CHECK_FILE)
    return c


# --- LCM ----------------------------------------------------------------------------------------------
def load_lcm_types(path):
    sys.path.insert(0, path)
    import dockhil_lcm  # noqa: F401  (lcm-gen's Python package)
    return dockhil_lcm


TEST_KEY = bytes(range(32))


def signed_command(lcm, command, sender, counter, utime, corrupt=False):
    m = lcm.command_t()
    m.command, m.sender, m.counter, m.utime = command, sender, counter, utime
    canon = f"dockhil-cmd-v1\n{command}\n{sender}\n{counter}\n{utime}".encode()
    mac = bytearray(hmac.new(TEST_KEY, canon, hashlib.sha256).digest())
    if corrupt:
        mac[0] ^= 1
    m.hmac = [b - 256 if b > 127 else b for b in mac]
    return m.encode()


def lcm_command(lcm):
    c = Corpus("lcm_command")
    t = 1_700_000_000_000_000
    for i, w in enumerate(("arm", "start", "stop", "reset", "tare")):
        c.add(f"signed_{w}", signed_command(lcm, w, "console", i + 1, t + i))
    c.add("signed_long_sender", signed_command(lcm, "arm", "s" * 64, 9, t))
    c.add("sender_too_long", signed_command(lcm, "arm", "s" * 65, 9, t))
    c.add("bad_mac", signed_command(lcm, "arm", "console", 1, t, corrupt=True))
    c.add("unknown_command", signed_command(lcm, "fire", "console", 1, t))
    c.add("empty_strings", signed_command(lcm, "", "", 0, 0))
    good = signed_command(lcm, "arm", "console", 1, t)
    head = good[:24]  # fingerprint, utime, counter
    # platform-facts.md: a 28-byte message with a string length of 0 kills LCM 1.3.1's decoder
    # (std::length_error); INT32_MIN is worse (finding F1: a 2 GiB over-read, SIGSEGV).
    c.add("known_bad_28_byte_length_0", head + struct.pack(">i", 0))
    c.add("known_bad_28_byte_length_int_min", head + struct.pack(">i", -2**31))
    c.add("known_bad_length_minus_1", head + struct.pack(">i", -1) + b"arm\0")
    c.add("known_bad_sender_length_0", good[:32] + struct.pack(">i", 0))
    c.add("length_past_end", head + struct.pack(">i", 1000) + b"arm\0")
    c.add("truncated", good[:-5])
    c.add("wrong_fingerprint", b"\0" * 8 + good[8:])
    c.add("trailing_bytes", good + b"extra")
    c.add("fingerprint_only", good[:8])
    return c


def lcm_telemetry(lcm):
    c = Corpus("lcm_telemetry")
    s = lcm.state_t()
    s.utime, s.seq, s.tick, s.t_s = 1_700_000_000_000_000, 7, 700, 0.7
    s.state, s.fault_cause, s.armed, s.run_time_s = "running", "", True, 0.7
    c.add("state_running", s.encode())
    s.state, s.fault_cause, s.armed = "fault", "force_limit: |F| 412.3 N > 400 N", False
    c.add("state_fault", s.encode())
    sc = lcm.spacecraft_state_t()
    sc.utime, sc.seq, sc.tick, sc.t_s = 1, 2, 3, 0.003
    sc.active_attitude_wxyz = [1.0, 0.0, 0.0, 0.0]
    sc.passive_attitude_wxyz = [0.0, 1.0, 0.0, 0.0]
    sc.rel_position_m = [0.0, 0.0, 0.005]
    sc.rel_quat_wxyz = [1.0, 0.0, 0.0, 0.0]
    sc.rel_linear_mps = [0.0, 0.0, -0.01]
    c.add("spacecraft_state", sc.encode())
    w = lcm.wrench_t()
    w.utime, w.seq, w.tick, w.t_s = 1, 2, 3, 0.003
    w.raw_force_N, w.force_N = [1.5, -0.8, -35.4], [0.0, 0.0, 38.6]
    w.sensor_counter, w.status, w.stale, w.saturated = 255, 0x40, False, True
    c.add("wrench", w.encode())
    p = lcm.platform_t()
    p.utime, p.seq, p.tick, p.t_s = 1, 2, 3, 0.003
    p.cmd_quat_wxyz = p.comp_quat_wxyz = [1.0, 0.0, 0.0, 0.0]
    p.leg_target_m = p.leg_actual_m = [1.27] * 6
    p.statusword = [0x1237] * 6
    c.add("platform", p.encode())
    ls = lcm.loop_stats_t()
    ls.utime, ls.seq, ls.tick, ls.t_s, ls.period_s, ls.window_ticks = 1, 2, 100, 0.1, 0.001, 100
    ls.latency_hist = [0] * 50
    ls.compute_hist = [0] * 50
    ls.latency_hist[1] = 100
    ls.compute_hist[0] = 100
    c.add("loop_stats", ls.encode())
    e = lcm.event_t()
    e.utime, e.seq, e.tick, e.t_s, e.severity = 1, 0, 5, 0.005, 2
    e.code, e.text, e.state = "force_limit", "|F| 412.3 N > 400 N", "running"
    e.n, e.values = 2, [412.3, 400.0]
    good_event = e.encode()
    c.add("event_fault", good_event)
    e.n, e.values, e.severity, e.code, e.text = 0, [], 0, "state", "idle -> armed"
    c.add("event_info_no_values", e.encode())
    # Known-bad (findings F1, F2): the length fields of the generated decoders.
    head = good_event[:8 + 32 + 1]  # fingerprint, utime seq tick t_s, severity
    strings = b"".join(struct.pack(">i", len(x) + 1) + x + b"\0" for x in (b"c", b"t", b"s"))
    c.add("known_bad_event_n_int_max", head + strings + struct.pack(">i", 2**31 - 1) + f64(1.0))
    c.add("known_bad_event_n_negative", head + strings + struct.pack(">i", -1))
    c.add("known_bad_event_string_int_min", head + struct.pack(">i", -2**31))
    s.state, s.fault_cause = "idle", ""
    sgood = s.encode()
    c.add("known_bad_state_string_length_0", sgood[:40] + struct.pack(">i", 0))
    c.add("known_bad_state_string_int_min", sgood[:40] + struct.pack(">i", -2**31))
    c.add("truncated_wrench", w.encode()[:-1])
    c.add("wrong_fingerprint", b"\xff" * 8 + p.encode()[8:])
    return c


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lcm-python", help="lcm-gen's Python output (the directory holding dockhil_lcm/)")
    args = ap.parse_args()
    lcm_dir = args.lcm_python
    if not lcm_dir:
        found = sorted(glob.glob(os.path.join(ROOT, "build", "*", "lcmtypes", "python")))
        if not found:
            sys.exit("make_corpus.py: no build/*/lcmtypes/python; build the target dockhil_lcmtypes_py or pass --lcm-python")
        lcm_dir = found[0]
    lcm = load_lcm_types(lcm_dir)
    corpora = [ft_sensor(), ft_command(), canopen(), master(), error_frame(), rig_config(), urdf(), command_key(),
               command_verifier(), lcm_command(lcm), lcm_telemetry(lcm)]
    for c in corpora:
        print(f"{os.path.relpath(c.dir, ROOT)}: {c.count} seeds")


if __name__ == "__main__":
    main()
