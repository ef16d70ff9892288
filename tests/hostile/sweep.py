#!/usr/bin/env python3
"""Hostile-input sweep of the headwarp CLI (docs/reliability.md, "The hostile-input sweep").

Runs every headwarp command on crafted bad inputs and on mutants of small valid inputs (made
here, taken from the repository, and, when present, read in place from ../shared/data), plus a
full disk, a read-only output folder and SIGINT/SIGTERM mid-run. Each case passes when:

- the exit code is 0, 1 or 2 (130 / 143 for an interrupt case, or 0 if it ended first);
- stderr holds no sanitizer report (ASan, LSan, UBSan);
- it ends within the per-case timeout;
- no `*.part` file is left (a non-interrupt case; an interrupt case too, after the exit);
- every file the run left under a final name is complete (PNG, JSON, CSV, BVH, MP4, npz
  checks), and after a failing exit no declared output exists that did not exist before;
- a pre-existing output file is unchanged by a failing run.

Exit-2 messages that name neither a file of the case nor a flag, or print a number of 25 or more
digits, are listed (not a failure).

  tests/hostile/sweep.py --cli build/asan/cli/headwarp --report out/sweep [--jobs 2]
      [--mutants 1500] [--only CATEGORY,...] [--quick] [--seed 1]

Prints a summary table and writes REPORT/report.json and REPORT/cases.csv (REPORT/cases.jsonl
grows as cases end). Exit status 0 when every case passed, 1 otherwise.
"""

import argparse
import concurrent.futures
import csv
import hashlib
import io
import json
import math
import os
import random
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SANITIZER_MARKERS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:",
                     "SUMMARY: AddressSanitizer", "SUMMARY: UndefinedBehaviorSanitizer",
                     "ThreadSanitizer", "AddressSanitizer:DEADLYSIGNAL")
ASAN_OPTIONS = ("detect_leaks=1:allocator_may_return_null=0:max_allocation_size_mb=3072:"
                "hard_rss_limit_mb=6000:abort_on_error=0:exitcode=86:handle_abort=1")
UBSAN_OPTIONS = "print_stacktrace=1:halt_on_error=1:exitcode=87"


# ---------------------------------------------------------------------------------------------
# Small valid inputs, generated.

def bvh_text(frames=60, frame_time="0.01"):
    s = ("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
         "Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 10 0\n"
         "  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT Head\n  {\n   OFFSET 0 10 0\n"
         "   CHANNELS 3 Zrotation Xrotation Yrotation\n   End Site\n   {\n    OFFSET 0 5 0\n"
         "   }\n  }\n }\n}\nMOTION\n")
    s += "Frames: %d\nFrame Time: %s\n" % (frames, frame_time)
    for i in range(frames):
        s += "0 90 0 0 0 0 0 0 0 %.4f %.4f %.4f\n" % (
            2 * math.sin(i * 0.13), 5 * math.sin(i * 0.05) + math.sin(i * 0.31),
            3 * math.sin(i * 0.031) + 0.5 * math.sin(i * 0.4))
    return s


def rotation_csv_text(rows=100, rate=100.0):
    s = "time_s,rx,ry,rz\n"
    for i in range(rows):
        t = i / rate
        s += "%.5f,%.5f,%.5f,%.5f\n" % (t, 0.1 * math.sin(3 * t), 0.2 * math.sin(1.3 * t),
                                        0.05 * math.sin(5 * t))
    return s


def euler_csv_text(rows=60):
    s = "frame,time_s,pitch_rad,yaw_rad,roll_rad\n"
    for i in range(rows):
        t = i / 30.0
        s += "%d,%.6f,%.5f,%.5f,%.5f\n" % (i, t, 0.1 * math.sin(2 * t), 0.2 * math.sin(t),
                                           0.05 * math.sin(3 * t))
    return s


HEAD_MARKERS = ["HeadFL", "HeadFR", "HeadTop", "HeadBack"]
BODY_MARKERS = ["ShL", "ShR", "Chest", "Back"]
MARKER_POS = {"HeadFL": (-0.06, 1.62, 0.09), "HeadFR": (0.06, 1.62, 0.09),
              "HeadTop": (0.0, 1.72, 0.0), "HeadBack": (0.0, 1.64, -0.1),
              "ShL": (-0.18, 1.42, 0.0), "ShR": (0.18, 1.42, 0.0), "Chest": (0.0, 1.3, 0.1),
              "Back": (0.0, 1.3, -0.1)}


def _rot_y(p, a, pivot=(0.0, 1.5, 0.0)):
    x, y, z = p[0] - pivot[0], p[1] - pivot[1], p[2] - pivot[2]
    c, s = math.cos(a), math.sin(a)
    return (c * x + s * z + pivot[0], y + pivot[1], -s * x + c * z + pivot[2])


def marker_csv_text(rows=50):
    names = HEAD_MARKERS + BODY_MARKERS
    s = "time_s," + ",".join("%s_%s" % (n, a) for n in names for a in "xyz") + "\n"
    for i in range(rows):
        t = i / 100.0
        cells = ["%.4f" % t]
        for n in names:
            p = MARKER_POS[n]
            if n in HEAD_MARKERS:
                p = _rot_y(p, 0.3 * math.sin(2 * t))
            cells += ["%.5f" % v for v in p]
        s += ",".join(cells) + "\n"
    return s


def motive_csv_text(rows=40):
    names = HEAD_MARKERS + BODY_MARKERS
    s = ("Format Version,1.23,Take Name,take,Capture Frame Rate,120.000000,Export Frame Rate,"
         "120.000000,Total Frames in Take,%d,Total Exported Frames,%d,Rotation Type,Quaternion,"
         "Length Units,Millimeters,Coordinate Space,Global\n\n" % (rows, rows))
    s += ",Type," + ",".join(["Marker"] * (3 * len(names))) + "\n"
    s += ",Name," + ",".join(n for n in names for _ in range(3)) + "\n"
    s += ",ID," + ",".join("1:%d" % k for k, _ in enumerate(names) for _ in range(3)) + "\n"
    s += ",," + ",".join(["Position"] * (3 * len(names))) + "\n"
    s += "Frame,Time (Seconds)," + ",".join("XYZ"[a] for _ in names for a in range(3)) + "\n"
    for i in range(rows):
        t = i / 120.0
        cells = [str(i), "%.6f" % t]
        for n in names:
            p = MARKER_POS[n]
            if n in HEAD_MARKERS:
                p = _rot_y(p, 0.3 * math.sin(2 * t))
            cells += ["%.3f" % (1000 * v) for v in p]
        s += ",".join(cells) + "\n"
    return s


def wav_bytes(rate=16000, seconds=1.0, peak=0.5, fmt="pcm16", channels=1):
    n = int(seconds * rate)
    samples = []
    for i in range(n):
        t = i / rate
        f0 = 170 + 50 * math.sin(2 * math.pi * 0.7 * t)
        env = max(0.0, math.sin(2 * math.pi * 2.5 * t))
        v = sum(math.sin(2 * math.pi * h * f0 * t) / h for h in range(1, 5))
        samples.append(peak * 0.5 * env * v)
    if fmt == "float":
        data = struct.pack("<%df" % (n * channels),
                           *[x for x in samples for _ in range(channels)])
        tag, bits = 3, 32
    else:
        data = struct.pack("<%dh" % (n * channels), *[
            max(-32768, min(32767, int(x * 32767))) for x in samples for _ in range(channels)])
        tag, bits = 1, 16
    block = channels * bits // 8
    hdr = b"RIFF" + struct.pack("<I", 36 + len(data)) + b"WAVEfmt " + struct.pack(
        "<IHHIIHH", 16, tag, channels, rate, rate * block, block, bits)
    return hdr + b"data" + struct.pack("<I", len(data)) + data


def long_wav_bytes(seconds):
    """`seconds` of 16 kHz speech-like tones: one second repeated (fast to make)."""
    one = wav_bytes(16000, 1.0)
    data = one[44:] * int(seconds)
    return (b"RIFF" + struct.pack("<I", 36 + len(data)) + one[8:40] +
            struct.pack("<I", len(data)) + data)


def npz_bytes(frames=30, joints=55, rate=30.0):
    """A stored SMPL-X-style npz: poses (frames, 3*joints) <f8 and mocap_frame_rate."""
    def npy(shape, values):
        header = "{'descr': '<f8', 'fortran_order': False, 'shape': (%s), }" % (
            "".join("%d," % d for d in shape) if len(shape) != 1 else "%d," % shape[0])
        pad = 64 - (10 + len(header) + 1) % 64
        header = header + " " * pad + "\n"
        return (b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() +
                struct.pack("<%dd" % len(values), *values))
    poses = []
    for i in range(frames):
        row = [0.0] * (3 * joints)
        row[3 * 15 + 1] = 0.2 * math.sin(i * 0.2)
        row[3 * 12 + 0] = 0.05 * math.sin(i * 0.1)
        poses += row
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        z.writestr("poses.npy", npy((frames, 3 * joints), poses))
        z.writestr("mocap_frame_rate.npy", npy((), [rate]))
    return buf.getvalue()


def triangle_gltf():
    """A glTF with one embedded triangle mesh under a node named Head."""
    import base64
    pos = struct.pack("<9f", -0.1, 1.4, 0, 0.1, 1.4, 0, 0, 1.7, 0)
    uri = "data:application/octet-stream;base64," + base64.b64encode(pos).decode()
    return json.dumps({
        "asset": {"version": "2.0"},
        "buffers": [{"uri": uri, "byteLength": 36}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [-0.1, 1.4, 0], "max": [0.1, 1.7, 0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"name": "Head", "mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0},
        indent=1)


def scene_text(gltf):
    s = json.loads((REPO / "scenes" / "default.json").read_text())
    s["gltf"] = str(gltf)
    return json.dumps(s, indent=2)


def corpus_text(items):
    return json.dumps({"format": "headwarp-corpus", "version": 1, "name": "sweep",
                       "items": [{"id": i, "audio": a, "motion": m} for i, a, m in items]},
                      indent=2)


def study_text(participants=2):
    return json.dumps({
        "name": "sweep", "design": "paper", "participants": participants,
        "width_px": 64, "height_px": 72,
        "comparisons_per_participant": 4, "segment_duration_s": 1,
        "systems": [{"id": "natural", "source": "mocap"}, {"id": "template"},
                    {"id": "framewise"}],
        "stories": [{"id": "s0", "audio": "s0.wav", "mocap": "s0.bvh", "duration_s": 2},
                    {"id": "s1", "audio": "s1.wav", "mocap": "s1.bvh", "duration_s": 2}]},
        indent=2)


# ---------------------------------------------------------------------------------------------
# Mutations.

NUMBER_RE = re.compile(rb"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
HOSTILE_NUMBERS = [b"1e999", b"-1e999", b"NaN", b"nan", b"inf", b"-inf", b"1e308", b"-1e308",
                   b"99999999999999999999", b"-99999999999999999999", b"9223372036854775808",
                   b"4294967296", b"2147483648", b"-1", b"0", b"1e-300", b"1e10", b"-0",
                   b"0x10", b"1.5", b"", b"abc", b"1e5", b"65536"]


def mutate(data, rng, text_like):
    ops = ["bitflip", "truncate", "insert", "delete"]
    if text_like:
        ops += ["number", "number", "number", "dupline", "rmline", "swaplines"]
    op = rng.choice(ops)
    b = bytearray(data)
    if not b:
        return op, bytes(b)
    if op == "bitflip":
        for _ in range(rng.choice([1, 1, 2, 4, 16])):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
    elif op == "truncate":
        b = b[:rng.randrange(len(b))]
    elif op == "insert":
        i = rng.randrange(len(b) + 1)
        chunk = rng.choice([bytes([rng.randrange(256)]), b"\x00" * rng.randrange(1, 64),
                            os.urandom(rng.randrange(1, 32)), b"\n", b",", b"{", b"\"",
                            b"\xff" * 8])
        b[i:i] = chunk
    elif op == "delete":
        i = rng.randrange(len(b))
        del b[i:i + rng.randrange(1, 64)]
    elif op == "number":
        nums = list(NUMBER_RE.finditer(bytes(b)))
        if nums:
            for _ in range(rng.choice([1, 1, 3])):
                m = rng.choice(nums)
                b = bytearray(bytes(b)[:m.start()] + rng.choice(HOSTILE_NUMBERS) +
                              bytes(b)[m.end():])
                nums = list(NUMBER_RE.finditer(bytes(b)))
                if not nums:
                    break
    elif op in ("dupline", "rmline", "swaplines"):
        lines = bytes(b).split(b"\n")
        if len(lines) > 1:
            i = rng.randrange(len(lines))
            if op == "dupline":
                lines[i:i] = [lines[i]] * rng.choice([1, 1, 10])
            elif op == "rmline":
                del lines[i]
            else:
                j = rng.randrange(len(lines))
                lines[i], lines[j] = lines[j], lines[i]
        b = bytearray(b"\n".join(lines))
    return op, bytes(b)


def mutate_json(data, rng):
    """Key-level mutations of a JSON document: remove, duplicate, retype or blow up a key."""
    try:
        doc = json.loads(data)
    except Exception:
        return mutate(data, rng, True)
    paths = []

    def walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                paths.append(path + [k])
                walk(v, path + [k])
        elif isinstance(node, list):
            for k, v in enumerate(node[:8]):
                paths.append(path + [k])
                walk(v, path + [k])
    walk(doc, [])
    if not paths:
        return mutate(data, rng, True)
    path = rng.choice(paths)
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    key = path[-1]
    op = rng.choice(["rmkey", "retype", "retype", "dupkey", "bigarray", "hostile"])
    if op == "rmkey":
        del parent[key]
        return "json-rmkey", json.dumps(doc).encode()
    if op == "retype":
        parent[key] = rng.choice([None, True, "x", [], {}, -1, 0, 1e300, [1, 2, 3], "../../x",
                                  "/dev/zero", "", 3.5])
        return "json-retype", json.dumps(doc).encode()
    if op == "bigarray":
        parent[key] = [parent[key]] * rng.choice([2, 100, 5000])
        return "json-bigarray", json.dumps(doc).encode()
    if op == "hostile":
        text = json.dumps(doc)
        marker = "\"__SWEEP__\""
        parent[key] = "__SWEEP__"
        text = json.dumps(doc).replace(marker, rng.choice(
            ["1e999", "-1e999", "NaN", "Infinity", "99999999999999999999999", "-0",
             "1e-320", "18446744073709551616", "[[[[[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]]]]]"]))
        return "json-hostile", text.encode()
    # dupkey: the same key twice in an object, text level.
    text = json.dumps(doc)
    if isinstance(parent, dict):
        frag = json.dumps({key: parent[key]})[1:-1]
        text = text.replace(frag, frag + ", " + frag, 1)
    return "json-dupkey", text.encode()


# ---------------------------------------------------------------------------------------------
# Output checks.

def png_ok(b):
    return (b.startswith(b"\x89PNG\r\n\x1a\n") and len(b) > 57 and
            b[-12:-8] == b"\0\0\0\0" and b[-8:-4] == b"IEND")


def mp4_ok(b):
    at, boxes = 0, set()
    while at < len(b):
        if at + 8 > len(b):
            return False
        size = struct.unpack(">I", b[at:at + 4])[0]
        kind = b[at + 4:at + 8]
        if size == 1:
            if at + 16 > len(b):
                return False
            size = struct.unpack(">Q", b[at + 8:at + 16])[0]
        elif size == 0:
            size = len(b) - at
        if size < 8 or at + size > len(b):
            return False
        boxes.add(kind)
        at += size
    return b"moov" in boxes and b"mdat" in boxes


def csv_ok(b):
    if not b.endswith(b"\n"):
        return False
    try:
        rows = list(csv.reader(io.StringIO(b.decode("utf-8"))))
    except Exception:
        return False
    rows = [r for r in rows if r]
    return bool(rows) and all(len(r) == len(rows[0]) for r in rows)


def bvh_ok(b):
    t = b.decode("utf-8", "replace")
    m = re.search(r"Frames:\s*(\d+)\s*\nFrame Time:[^\n]*\n", t)
    if not m or not t.endswith("\n"):
        return False
    rows = [l for l in t[m.end():].split("\n") if l.strip()]
    return len(rows) == int(m.group(1))


def file_ok(path):
    """Whether a file under a final name is complete, judged by its type."""
    try:
        b = path.read_bytes()
    except OSError:
        return False
    ext = path.suffix.lower()
    if ext == ".png":
        return png_ok(b)
    if ext == ".mp4":
        return mp4_ok(b)
    if ext == ".json":
        try:
            json.loads(b)
            return True
        except Exception:
            return False
    if ext == ".csv":
        return csv_ok(b)
    if ext == ".bvh":
        return bvh_ok(b)
    if ext == ".npz":
        try:
            with zipfile.ZipFile(io.BytesIO(b)) as z:
                return z.testzip() is None
        except Exception:
            return False
    if ext in (".html", ".js", ".sbatch", ".sh", ".txt", ".md", ".css"):
        return len(b) > 0
    return True


def snapshot(root):
    out = {}
    for p in root.rglob("*"):
        if p.is_file() and not p.is_symlink():
            try:
                out[str(p.relative_to(root))] = hashlib.sha1(p.read_bytes()).hexdigest()
            except OSError:
                pass
    return out


# ---------------------------------------------------------------------------------------------
# Cases.

class Case:
    def __init__(self, command, category, args, outputs=(), files=None, setup=None,
                 interrupt=None, ready=None, timeout=None, cwd_files=None, preexisting=False,
                 note=""):
        self.command = command        # the headwarp command (report grouping)
        self.category = category      # crafted / mutant:<kind> / disk / readonly / interrupt
        self.args = args              # argv after the binary; "{d}" is the case folder
        self.outputs = list(outputs)  # declared outputs (relative to the case folder)
        self.files = files or {}      # name -> bytes | Path (read in place) written before the run
        self.setup = setup            # callable(case_dir) -> None, or None
        self.interrupt = interrupt    # "INT" / "TERM"
        self.ready = ready            # callable(case_dir) -> bool: the work to interrupt runs
        self.timeout = timeout
        self.preexisting = preexisting
        self.note = note
        self.id = None


def names_of(case):
    names = set(case.files) | set(case.outputs)
    for a in case.args:
        if "/" in a or "." in a:
            names.add(os.path.basename(a.rstrip("/")))
    return {n for n in names if n}


def message_names_something(case, err):
    """The error line names a file of the case or a flag, and prints no number of 25 digits or
    more (a huge double printed with %f); a message failing this is listed as unnamed."""
    lines = [l for l in err.splitlines() if "error:" in l]
    line = lines[-1] if lines else err
    if re.search(r"\d{25,}", line):
        return False
    if re.search(r"--[a-z]", line) or re.search(r"\b[\w.-]+\.(json|csv|bvh|wav|npz|gltf|glb|png|"
                                                r"mp4|txt|bin|sbatch)\b", line):
        return True
    return any(n and n in line for n in names_of(case))


def run_case(case, cli, work, default_timeout, env, keep_dir):
    d = Path(tempfile.mkdtemp(prefix="c%05d_" % case.id, dir=work))
    try:
        return run_in(case, cli, d, default_timeout, env, keep_dir)
    finally:
        if (d / "disk").is_mount():
            subprocess.run(["umount", "-l", str(d / "disk")], capture_output=True)
        shutil.rmtree(d, ignore_errors=True)


def run_in(case, cli, d, default_timeout, env, keep_dir):
    for name, content in case.files.items():
        p = d / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, Path):
            p.symlink_to(content)
        elif isinstance(content, str):
            p.write_text(content)
        else:
            p.write_bytes(content)
    if case.setup:
        case.setup(d)
    pre_existing = {}
    if case.preexisting:
        for o in case.outputs:
            p = d / o
            if not p.exists() and not o.endswith("/"):
                p.parent.mkdir(parents=True, exist_ok=True)
                p.write_bytes(b"the user's own file, not to be lost\n")
    for o in case.outputs:
        p = d / o
        if p.is_file():
            pre_existing[o] = hashlib.sha1(p.read_bytes()).hexdigest()
    before = snapshot(d)
    argv = [cli] + [a.replace("{d}", str(d)) for a in case.args]
    timeout = case.timeout or default_timeout
    t0 = time.monotonic()
    proc = subprocess.Popen(argv, cwd=d, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=env, start_new_session=True)
    out_chunks, err_chunks = [], []

    def drain(stream, sink):
        for chunk in iter(lambda: stream.read(65536), b""):
            if sum(len(c) for c in sink) < 1 << 20:
                sink.append(chunk)
    threads = [threading.Thread(target=drain, args=(proc.stdout, out_chunks), daemon=True),
               threading.Thread(target=drain, args=(proc.stderr, err_chunks), daemon=True)]
    for t in threads:
        t.start()
    sent = None
    hung = False
    while proc.poll() is None:
        elapsed = time.monotonic() - t0
        # A hang is CPU time over the limit (spinning), or wall time far over it (blocked):
        # on a loaded machine a niced, sanitized run can take several times its CPU time.
        if cpu_seconds(proc.pid) > timeout or elapsed > max(600.0, 5 * timeout):
            hung = True
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            break
        if case.interrupt and sent is None and handlers_installed(proc.pid) and (
                case.ready is None or case.ready(d)):
            os.kill(proc.pid, signal.SIGINT if case.interrupt == "INT" else signal.SIGTERM)
            sent = time.monotonic() - t0
        time.sleep(0.02)
    proc.wait()
    for t in threads:
        t.join(5)
    seconds = time.monotonic() - t0
    code = proc.returncode
    err = b"".join(err_chunks).decode("utf-8", "replace")
    failures = []
    if hung:
        failures.append("hang: killed after %.0f s (wall)" % (time.monotonic() - t0))
    expected = {0, 1, 2}
    if case.interrupt:
        expected = {0, 130 if case.interrupt == "INT" else 143}
    if not hung and code not in expected:
        failures.append("exit %d" % code)
    if any(m in err for m in SANITIZER_MARKERS):
        failures.append("sanitizer report")
    parts = [str(p.relative_to(d)) for p in d.rglob("*.part")]
    if parts:
        failures.append("part files left: " + ", ".join(sorted(parts)[:5]))
    after = snapshot(d)
    new_files = [f for f in after if f not in before or after[f] != before[f]]
    bad = [f for f in new_files if not f.endswith(".part") and not file_ok(d / f)]
    if bad:
        failures.append("incomplete file under a final name: " + ", ".join(sorted(bad)[:5]))
    if code != 0 and not hung and not case.interrupt:
        for o in case.outputs:
            p = d / o
            if o in pre_existing:
                if not p.is_file() or hashlib.sha1(p.read_bytes()).hexdigest() != pre_existing[o]:
                    failures.append("pre-existing %s lost or changed by a failing run" % o)
            elif p.is_file():
                failures.append("%s written by a failing run" % o)
    unnamed = code == 2 and not case.interrupt and not message_names_something(case, err)
    result = {
        "id": case.id, "command": case.command, "category": case.category, "note": case.note,
        "args": [a.replace("{d}", "CASE") for a in case.args], "exit": code,
        "seconds": round(seconds, 2), "signal_at_s": None if sent is None else round(sent, 2),
        "failures": failures, "unnamed_message": unnamed,
        "not_interrupted": bool(case.interrupt) and sent is None,
        "stderr_tail": err[-1500:] if (failures or unnamed) else err[-300:],
    }
    if failures:
        keep = keep_dir / ("c%05d" % case.id)
        keep.parent.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(keep, ignore_errors=True)
        shutil.copytree(d, keep, symlinks=True, ignore_dangling_symlinks=True)
        (keep / "stderr.txt").write_text(err)
        (keep / "argv.txt").write_text(" ".join(argv) + "\n")
        result["kept"] = str(keep)
    return result


def cpu_seconds(pid):
    """User + system CPU time of a process (all its threads), from /proc/PID/stat."""
    try:
        fields = Path("/proc/%d/stat" % pid).read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def handlers_installed(pid):
    """Whether SIGINT and SIGTERM are caught (SigCgt bits 2 and 15 in /proc/PID/status)."""
    try:
        text = Path("/proc/%d/status" % pid).read_text()
    except OSError:
        return False
    m = re.search(r"^SigCgt:\s*([0-9a-f]+)", text, re.M)
    return bool(m) and (int(m.group(1), 16) & 0x4002) == 0x4002


def exists_glob(pattern):
    return lambda d: any(d.glob(pattern))


def after_seconds(s):
    start = {}

    def ready(d):
        t = start.setdefault(str(d), time.monotonic())
        return time.monotonic() - t >= s
    return ready


# ---------------------------------------------------------------------------------------------
# The case list.

BAD_VALUES = ["-1", "0", "nan", "inf", "1e999", "-1e308", "99999999999999999999", "abc", "",
              "2147483648", "1e-300"]
# Commands that render or train get the values most likely to go wrong.
BAD_VALUES_SLOW = ["-1", "0", "nan", "1e999", "99999999999999999999", "abc"]
SLOW_COMMANDS = {"render-compare", "train", "train-framewise", "evaluate", "adapt"}


def shared_dir():
    env = os.environ.get("HEADWARP_DATA_DIR")
    p = Path(env) if env else REPO.parent / "shared" / "data"
    return p if p.is_dir() else None


class Inputs:
    """The small valid inputs every case starts from."""

    def __init__(self):
        self.bvh = bvh_text().encode()
        self.rot_csv = rotation_csv_text().encode()
        self.euler_csv = euler_csv_text().encode()
        self.marker_csv = marker_csv_text().encode()
        self.motive_csv = motive_csv_text().encode()
        self.wav = wav_bytes(16000, 1.0)
        self.wav_float = wav_bytes(16000, 1.0, fmt="float")
        self.wav3 = wav_bytes(16000, 3.0)
        self.npz = npz_bytes()
        self.gltf = triangle_gltf().encode()
        self.glb = REPO / "scenes" / "default_head.glb"
        self.scene = scene_text(self.glb).encode()
        self.model = (REPO / "models" / "default.json").read_bytes()
        self.framewise = (REPO / "models" / "framewise.json").read_bytes()
        self.corpus = corpus_text([("a", "a.wav", "a.bvh"), ("b", "b.wav", "b.bvh")]).encode()
        self.study = study_text().encode()
        self.shared = shared_dir()
        self.key = None
        self.answers = None
        self.plan_files = None

    def corpus_files(self):
        return {"a.wav": self.wav3, "b.wav": wav_bytes(16000, 3.0, peak=0.3),
                "a.bvh": bvh_text(300).encode(), "b.bvh": bvh_text(300, "0.0333333").encode()}

    def study_files(self):
        return {"s0.wav": wav_bytes(16000, 2.0), "s1.wav": wav_bytes(16000, 2.0, peak=0.3),
                "s0.bvh": bvh_text(200).encode(), "s1.bvh": bvh_text(200).encode()}

    def make_plan(self, cli, work, env):
        """Plans the small study once: its key and answers seed the analyze cases."""
        d = Path(tempfile.mkdtemp(prefix="plan_", dir=work))
        for n, b in self.study_files().items():
            (d / n).write_bytes(b)
        (d / "study.json").write_bytes(self.study)
        r = subprocess.run([cli, "stimuli", "plan", str(d / "study.json"), "-o", str(d / "plan")],
                           capture_output=True, env=env, timeout=600)
        if r.returncode != 0 or not (d / "plan" / "key.csv").is_file():
            print("stimuli plan of the seed study failed (%d): %s" % (
                r.returncode, r.stderr.decode()[-500:]), file=sys.stderr)
            return
        self.key = (d / "plan" / "key.json").read_bytes()
        key_csv = list(csv.DictReader(io.StringIO((d / "plan" / "key.csv").read_text())))
        ans = "participant,trial_id,answer\n"
        for i, row in enumerate(key_csv):
            ans += "%s,%s,%s\n" % (row["participant"], row["trial_id"],
                                   "left" if i % 3 else "right")
        self.answers = ans.encode()
        self.plan_dir = d


def crafted_cases(inp):
    """Hand-made bad inputs and flags over every command (the first sweep's kind)."""
    cases = []
    garbage = bytes(random.Random(7).randrange(256) for _ in range(1024))
    bad_files = {
        "missing": None, "empty": b"", "garbage": garbage, "text": b"hello, world\nnot,data\n",
        "nul": b"\0" * 4096, "dir": "DIR", "devnull": Path("/dev/null"),
        "utf16": "time_s,rx\n".encode("utf-16"), "long_line": b"A" * 200000 + b"\n",
        "wrong_wav": inp.wav, "wrong_json": b"{\"a\": [1, 2, {\"b\": null}]}\n",
    }

    def with_bad(name, kind, ext):
        """files dict and the argument for a bad file `name`+ext of `kind`."""
        fname = name + ext
        content = bad_files[kind]
        if content is None:
            return {}, fname
        if content == "DIR":
            return {fname + "/keep": b"x"}, fname
        return {fname: content}, fname

    # Each command with its input slots: (command, args template with {IN}, other files,
    # input extension, outputs).
    slots = [
        ("audio-info", ["audio-info", "{IN}"], {}, ".wav", []),
        ("features", ["features", "{IN}", "-o", "f.csv"], {}, ".wav", ["f.csv"]),
        ("synth", ["synth", "{IN}", "--seed", "1", "-o", "c.csv"], {}, ".wav", ["c.csv"]),
        ("synth", ["synth", "a.wav", "--model", "{IN}", "--seed", "1", "-o", "c.csv"],
         {"a.wav": inp.wav}, ".json", ["c.csv"]),
        ("synth", ["synth", "a.wav", "--system", "framewise", "--model", "{IN}", "-o", "c.csv"],
         {"a.wav": inp.wav}, ".json", ["c.csv"]),
        ("convert-motion", ["convert-motion", "{IN}", "-o", "o.csv"], {}, ".bvh", ["o.csv"]),
        ("convert-motion", ["convert-motion", "{IN}", "-o", "o.csv"], {}, ".csv", ["o.csv"]),
        ("convert-motion", ["convert-motion", "{IN}", "-o", "o.bvh"], {}, ".npz", ["o.bvh"]),
        ("analyze-motion", ["analyze-motion", "{IN}", "-o", "am"], {}, ".csv", []),
        ("train", ["train", "{IN}", "-o", "m.json"], {}, ".json", ["m.json"]),
        ("train-framewise", ["train-framewise", "{IN}", "-o", "f.json"], {}, ".json",
         ["f.json"]),
        ("evaluate", ["evaluate", "{IN}", "--model", "m.json", "-o", "ev"],
         {"m.json": inp.model}, ".json", []),
        ("evaluate", ["evaluate", "c.json", "--model", "{IN}", "-o", "ev"],
         dict(inp.corpus_files(), **{"c.json": inp.corpus}), ".json", []),
        ("evaluate-motion", ["evaluate-motion", "{IN}", "--natural", "n.csv", "-o", "em"],
         {"n.csv": inp.rot_csv}, ".wav", []),
        ("evaluate-motion", ["evaluate-motion", "a.wav", "--natural", "{IN}", "-o", "em"],
         {"a.wav": inp.wav}, ".csv", []),
        ("evaluate-motion", ["evaluate-motion", "a.wav", "--natural", "n.csv", "--curve",
                             "x={IN}", "-o", "em"], {"a.wav": inp.wav, "n.csv": inp.rot_csv},
         ".csv", []),
        ("adapt", ["adapt", "{IN}", "--corpus", "c.json", "-o", "ad.json"],
         dict(inp.corpus_files(), **{"c.json": inp.corpus}), ".json", ["ad.json"]),
        ("adapt", ["adapt", "m.json", "--corpus", "{IN}", "-o", "ad.json"],
         {"m.json": inp.model}, ".json", ["ad.json"]),
        ("render", ["render", "--scene", "{IN}", "--pose", "0,0,0", "--width", "32",
                    "--height", "32", "-o", "x.png"], {}, ".json", ["x.png"]),
        ("render", ["render", "--curve", "{IN}", "--fps", "25", "--width", "32", "--height",
                    "32", "--quality", "draft", "-o", "frames"], {}, ".csv", []),
        ("render-compare", ["render-compare", "{IN}", "--segment-s", "1", "--size", "32x36", "--fps", "5",
                            "--out", "rc"], {}, ".wav", []),
        ("render-compare", ["render-compare", "a.wav", "--mocap", "{IN}", "--segment-s", "1",
                            "--size", "32x36", "--fps", "5", "--out", "rc", "--systems", "natural"],
         {"a.wav": inp.wav}, ".bvh", []),
        ("render-compare", ["render-compare", "a.wav", "--scene", "{IN}", "--segment-s", "1",
                            "--size", "32x36", "--fps", "5", "--out", "rc"], {"a.wav": inp.wav}, ".json", []),
        ("stimuli plan", ["stimuli", "plan", "{IN}", "-o", "plan"], inp.study_files(), ".json",
         []),
        ("stimuli render", ["stimuli", "render", "{IN}", "--job", "0"], {}, "", []),
        ("analyze", ["analyze", "{IN}", "--key", "key.json", "--no-plot", "-o", "an"],
         {"key.json": inp.key or b"{}"}, ".csv", []),
        ("analyze", ["analyze", "a.csv", "--key", "{IN}", "--no-plot", "-o", "an"],
         {"a.csv": inp.answers or b"participant,trial_id,answer\n"}, ".json", []),
    ]
    for command, template, others, ext, outputs in slots:
        for kind in bad_files:
            if kind == "wrong_wav" and ext == ".wav":
                continue
            files, fname = with_bad("in", kind, ext)
            args = [a.replace("{IN}", fname) for a in template]
            cases.append(Case(command, "crafted", args, outputs, dict(others, **files),
                              note="input " + kind))

    # Flags with bad values.
    flag_cases = [
        ("features", ["features", "a.wav", "-o", "f.csv"], {"a.wav": inp.wav},
         ["--f0-min-hz", "--f0-max-hz", "--smoothing-frames", "--tracker"], ["f.csv"]),
        ("synth", ["synth", "a.wav", "--seed", "1", "-o", "c.csv"], {"a.wav": inp.wav},
         ["--seed", "--amplitude-scale", "--speed-scale", "--start-pose-deg", "--system"],
         ["c.csv"]),
        ("convert-motion", ["convert-motion", "m.bvh", "-o", "o.csv"], {"m.bvh": inp.bvh},
         ["--rate-hz", "--head-joint", "--ref-joint", "--forward", "--declared-rate-hz",
          "--lowpass-hz", "--euler-order"], ["o.csv"]),
        ("convert-motion", ["convert-motion", "e.csv", "-o", "o.csv"], {"e.csv": inp.euler_csv},
         ["--euler-order", "--angle-unit", "--declared-rate-hz", "--column-prefix"], ["o.csv"]),
        ("convert-motion", ["convert-motion", "mk.csv", "-o", "o.csv", "--head-markers",
                            ",".join(HEAD_MARKERS)], {"mk.csv": inp.marker_csv},
         ["--body-markers", "--forward"], ["o.csv"]),
        ("analyze-motion", ["analyze-motion", "r.csv", "-o", "am"], {"r.csv": inp.rot_csv},
         ["--shape", "--min-excursion-deg", "--min-duration-s"], []),
        ("render", ["render", "--width", "32", "--height", "32", "-o", "x.png"], {},
         ["--pose", "--pose-deg", "--width", "--height", "--threads", "--quality"], ["x.png"]),
        ("render", ["render", "--curve", "r.csv", "--width", "32", "--height", "32",
                    "--quality", "draft", "-o", "frames"], {"r.csv": inp.rot_csv},
         ["--fps"], []),
        ("render-compare", ["render-compare", "a.wav", "--out", "rc"],
         {"a.wav": inp.wav}, ["--segment-s", "--start-s", "--fps", "--crf", "--size",
                              "--x264-preset", "--x264-threads", "--seed", "--systems"], []),
        ("train", ["train", "c.json", "-o", "m.json"],
         dict(inp.corpus_files(), **{"c.json": inp.corpus}), ["--threads", "--shape"],
         ["m.json"]),
        ("train-framewise", ["train-framewise", "c.json", "-o", "f.json"],
         dict(inp.corpus_files(), **{"c.json": inp.corpus}),
         ["--components", "--variant", "--unvoiced", "--seed"], ["f.json"]),
        ("evaluate", ["evaluate", "c.json", "--model", "m.json", "-o", "ev"],
         dict(inp.corpus_files(), **{"c.json": inp.corpus, "m.json": inp.model}),
         ["--folds", "--analysis-rate-hz", "--adapt-fraction", "--adapt-seconds", "--systems",
          "--seed"], []),
        ("evaluate-motion", ["evaluate-motion", "a.wav", "--natural", "n.csv", "-o", "em"],
         {"a.wav": inp.wav, "n.csv": inp.rot_csv}, ["--analysis-rate-hz"], []),
        ("adapt", ["adapt", "m.json", "--corpus", "c.json", "-o", "ad.json"],
         dict(inp.corpus_files(), **{"c.json": inp.corpus, "m.json": inp.model}),
         ["--sample-seconds", "--relevance"], ["ad.json"]),
        ("stimuli plan", ["stimuli", "plan", "s.json", "-o", "plan"],
         dict(inp.study_files(), **{"s.json": inp.study}),
         ["--max-array-size", "--cpus-per-task"], []),
        ("analyze", ["analyze", "a.csv", "--key", "key.json", "--no-plot", "-o", "an"],
         {"a.csv": inp.answers or b"", "key.json": inp.key or b"{}"},
         ["--bootstrap", "--seed", "--max-failed-attention"], []),
    ]
    for command, base, files, flags, outputs in flag_cases:
        for flag in flags:
            extra = []
            if command == "render-compare":  # small, few frames: ASan renders slowly
                extra = [a for f, v in (("--size", "32x36"), ("--fps", "5"))
                         if f != flag for a in (f, v)]
            for v in BAD_VALUES_SLOW if command in SLOW_COMMANDS else BAD_VALUES:
                cases.append(Case(command, "crafted", base + extra + [flag, v], outputs,
                                  dict(files),
                                  note="%s %r" % (flag, v)))
    # Render flag combinations the first sweep found.
    for extra in (["--pose", "1e308,0,0"], ["--pose", "0,0,0,0"], ["--pose", "0,0,0,abc"],
                  ["--pose", "0,0,0", "--width", "-5", "--height", "10"],
                  ["--pose", "0,0,0", "--width", "1", "--height", "1"],
                  ["--pose", "0,0,0", "--width", "16384", "--height", "16384"],
                  ["--pose", "nan,nan,nan"], ["--pose-deg", "1e999,0,0"],
                  ["--pose", "0,0,0", "--curve", "x.csv"], ["--fps", "25"]):
        cases.append(Case("render", "crafted", ["render", "-o", "x.png"] + extra, ["x.png"],
                          note=" ".join(extra)))
    # Pre-existing outputs must survive a failing run.
    for c in list(cases)[::7]:
        if c.outputs:
            c.preexisting = True
    return cases


def mutant_cases(inp, count, rng):
    """Mutants of each valid input, run through the command that reads it."""
    corpus_files = inp.corpus_files()
    study_files = inp.study_files()
    kinds = [
        # (kind, seed bytes, file name, build(files, name) -> (command, args, outputs), text)
        ("bvh", inp.bvh, "m.bvh", lambda n: ("convert-motion",
                                               ["convert-motion", n, "-o", "o.csv"], ["o.csv"]),
         True),
        ("bvh-out", inp.bvh, "m.bvh", lambda n: ("convert-motion",
                                                   ["convert-motion", n, "-o", "o.bvh"],
                                                   ["o.bvh"]), True),
        ("rotation-csv", inp.rot_csv, "r.csv",
         lambda n: ("convert-motion", ["convert-motion", n, "-o", "o.csv"], ["o.csv"]), True),
        ("rotation-csv-render", inp.rot_csv, "r.csv",
         lambda n: ("render", ["render", "--curve", n, "--fps", "5", "--width", "16",
                               "--height", "16", "--quality", "draft", "-o", "fr"], []), True),
        ("euler-csv", inp.euler_csv, "e.csv",
         lambda n: ("convert-motion", ["convert-motion", n, "--euler-order", "ZYX", "-o",
                                       "o.csv"], ["o.csv"]), True),
        ("marker-csv", inp.marker_csv, "mk.csv",
         lambda n: ("convert-motion", ["convert-motion", n, "--head-markers",
                                       ",".join(HEAD_MARKERS), "--body-markers",
                                       ",".join(BODY_MARKERS), "-o", "o.csv"], ["o.csv"]), True),
        ("motive-csv", inp.motive_csv, "take.csv",
         lambda n: ("convert-motion", ["convert-motion", n, "--head-markers",
                                       ",".join(HEAD_MARKERS), "--body-markers",
                                       ",".join(BODY_MARKERS), "-o", "o.csv"], ["o.csv"]), True),
        ("npz", inp.npz, "m.npz",
         lambda n: ("convert-motion", ["convert-motion", n, "-o", "o.csv"], ["o.csv"]), False),
        ("wav", inp.wav, "a.wav", lambda n: ("features", ["features", n, "-o", "f.csv"],
                                             ["f.csv"]), False),
        ("wav-float", inp.wav_float, "a.wav",
         lambda n: ("synth", ["synth", n, "--seed", "3", "-o", "c.csv"], ["c.csv"]), False),
        ("wav-info", inp.wav, "a.wav", lambda n: ("audio-info", ["audio-info", n], []), False),
        ("scene", inp.scene, "s.json",
         lambda n: ("render", ["render", "--scene", n, "--pose", "0,0.2,0", "--width", "24",
                               "--height", "24", "-o", "x.png"], ["x.png"]), "json"),
        ("gltf", inp.gltf, "h.gltf",
         lambda n: ("render", ["render", "--scene", "s.json", "--pose", "0,0,0", "--width",
                               "24", "--height", "24", "-o", "x.png"], ["x.png"]), "json"),
        ("template-model", inp.model, "m.json",
         lambda n: ("synth", ["synth", "a.wav", "--model", n, "--seed", "2", "-o", "c.csv"],
                    ["c.csv"]), "json"),
        ("framewise-model", inp.framewise, "m.json",
         lambda n: ("synth", ["synth", "a.wav", "--system", "framewise", "--model", n, "-o",
                              "c.csv"], ["c.csv"]), "json"),
        ("corpus", inp.corpus, "c.json",
         lambda n: ("train-framewise", ["train-framewise", n, "--components", "2", "-o",
                                        "f.json"], ["f.json"]), "json"),
        ("corpus-train", inp.corpus, "c.json",
         lambda n: ("train", ["train", n, "-o", "m.json"], ["m.json"]), "json"),
        ("study", inp.study, "study.json",
         lambda n: ("stimuli plan", ["stimuli", "plan", n, "-o", "plan"], []), "json"),
    ]
    if inp.answers:
        kinds.append(("answers-csv", inp.answers, "a.csv",
                      lambda n: ("analyze", ["analyze", n, "--key", "key.json", "--no-plot",
                                             "--bootstrap", "200", "-o", "an"], []), True))
        kinds.append(("key", inp.key, "key.json",
                      lambda n: ("analyze", ["analyze", "a.csv", "--key", n, "--no-plot",
                                             "--bootstrap", "200", "-o", "an"], []), "json"))
    plan_cases = []
    plan_dir = getattr(inp, "plan_dir", None)
    if plan_dir:
        plan_json = (plan_dir / "plan" / "plan.json").read_bytes()
        for i in range(max(10, count // 40)):
            if rng.random() < 0.6:
                op, data = mutate_json(plan_json, rng)
            else:
                op, data = mutate(plan_json, rng, True)

            def setup(d, data=data, src=plan_dir):
                shutil.copytree(src / "plan", d / "plan")
                for f in src.iterdir():
                    if f.is_file():
                        shutil.copy(f, d / f.name)
                (d / "plan" / "plan.json").write_bytes(data)
            plan_cases.append(Case("stimuli render", "mutant:plan", ["stimuli", "render", "plan",
                                                               "--jobs", "1", "--job", "0"],
                                   [], setup=setup, note=op, timeout=300))
    shared = inp.shared
    if shared:
        pose = shared / "talking_head_pose_styletalk" / "pose_csv" / "feifeili_clip3.csv"
        box = shared / "gltf_samples" / "Box" / "glTF-Embedded" / "Box.gltf"
        if pose.is_file():
            kinds.append(("shared-pose-csv", pose.read_bytes(), "p.csv",
                          lambda n: ("convert-motion", ["convert-motion", n, "--euler-order",
                                                        "ZYX", "-o", "o.csv"], ["o.csv"]),
                          True))
        if box.is_file():
            kinds.append(("shared-box-gltf", box.read_bytes(), "h.gltf",
                          lambda n: ("render", ["render", "--scene", "s.json", "--pose",
                                                "0,0,0", "--width", "24", "--height", "24",
                                                "-o", "x.png"], ["x.png"]), "json"))
    # Expensive readers get fewer mutants.
    weight = {"corpus-train": 0.4, "corpus": 0.6, "study": 0.7, "template-model": 0.8,
              "rotation-csv-render": 0.5, "shared-box-gltf": 0.5}
    total_w = sum(weight.get(k[0], 1.0) for k in kinds)
    cases = []
    for kind, seed, name, build, text in kinds:
        n = max(10, int(round(count * weight.get(kind, 1.0) / total_w)))
        for i in range(n):
            if text == "json" and rng.random() < 0.5:
                op, data = mutate_json(seed, rng)
            else:
                op, data = mutate(seed, rng, bool(text))
            command, args, outputs = build(name)
            files = {name: data}
            if kind in ("gltf", "shared-box-gltf"):
                s = json.loads(inp.scene)
                s["gltf"] = name
                s["head"]["node"] = "Head" if kind == "gltf" else "Box"
                if kind == "shared-box-gltf":
                    s["head"].pop("node")
                files["s.json"] = json.dumps(s).encode()
            if kind in ("template-model", "framewise-model"):
                files["a.wav"] = inp.wav
            if kind.startswith("corpus"):
                files.update(corpus_files)
            if kind == "study":
                files.update(study_files)
            if kind == "answers-csv":
                files["key.json"] = inp.key
            if kind == "key":
                files["a.csv"] = inp.answers
            c = Case(command, "mutant:" + kind, args, outputs, files, note=op,
                     preexisting=(i % 5 == 0))
            cases.append(c)
    return cases + plan_cases


def root():
    return os.geteuid() == 0


def mounted_setup(options, fill_kb_left=None, layout=None):
    """A setup that mounts a small tmpfs at CASE/disk (full, or read-only), then files."""
    def setup(d):
        disk = d / "disk"
        disk.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(disk)],
                           capture_output=True)
        if r.returncode != 0:
            raise RuntimeError("mount failed: " + r.stderr.decode())
        if layout:
            layout(disk)
        if fill_kb_left is not None:
            fd = os.open(disk / "filler", os.O_WRONLY | os.O_CREAT, 0o644)
            try:
                while os.write(fd, b"\0" * 4096) > 0:
                    pass
            except OSError:
                pass
            finally:
                os.close(fd)
            size = (disk / "filler").stat().st_size
            os.truncate(disk / "filler", max(0, size - fill_kb_left * 1024))
    return setup


def disk_cases(inp):
    if not root():
        print("skipping the full-disk and read-only cases: mounting a tmpfs needs root",
              file=sys.stderr)
        return []
    cases = []
    runs = [
        ("features", ["features", "a.wav", "-o", "disk/f.csv"], {"a.wav": inp.wav3},
         ["disk/f.csv"]),
        ("convert-motion", ["convert-motion", "m.bvh", "-o", "disk/o.csv"],
         {"m.bvh": bvh_text(3000).encode()}, ["disk/o.csv"]),
        ("convert-motion", ["convert-motion", "m.bvh", "-o", "disk/o.bvh"],
         {"m.bvh": bvh_text(3000).encode()}, ["disk/o.bvh"]),
        ("synth", ["synth", "a.wav", "--seed", "1", "-o", "disk/c.csv"],
         {"a.wav": wav_bytes(16000, 20.0)}, ["disk/c.csv"]),
        ("synth", ["synth", "a.wav", "--seed", "1", "-o", "disk/c.bvh"],
         {"a.wav": wav_bytes(16000, 20.0)}, ["disk/c.bvh"]),
        ("render", ["render", "--pose", "0,0.3,0", "--width", "256", "--height", "256", "-o",
                    "disk/x.png"], {}, ["disk/x.png"]),
        ("render", ["render", "--curve", "r.csv", "--fps", "25", "--width", "128", "--height",
                    "128", "--quality", "draft", "-o", "disk/frames"],
         {"r.csv": inp.rot_csv}, []),
        ("train-framewise", ["train-framewise", "c.json", "--components", "2", "-o",
                             "disk/f.json"], dict(inp.corpus_files(), **{"c.json": inp.corpus}),
         ["disk/f.json"]),
        ("train", ["train", "c.json", "-o", "disk/m.json"],
         dict(inp.corpus_files(), **{"c.json": inp.corpus}), ["disk/m.json"]),
        ("analyze-motion", ["analyze-motion", "r.csv", "-o", "disk/am"],
         {"r.csv": rotation_csv_text(3000).encode()}, []),
        ("evaluate-motion", ["evaluate-motion", "a.wav", "--natural", "n.csv", "-o", "disk/em"],
         {"a.wav": inp.wav3, "n.csv": rotation_csv_text(300).encode()}, []),
        ("stimuli plan", ["stimuli", "plan", "s.json", "-o", "disk/plan"],
         dict(inp.study_files(), **{"s.json": inp.study}), []),
        ("render-compare", ["render-compare", "a.wav", "--segment-s", "2", "--size", "32x36",
                            "--fps", "5", "--out", "disk/rc"], {"a.wav": inp.wav3}, []),
    ]
    if inp.answers:
        runs.append(("analyze", ["analyze", "a.csv", "--key", "key.json", "--bootstrap", "200",
                                 "-o", "disk/an"],
                     {"a.csv": inp.answers, "key.json": inp.key}, []))
    for command, args, files, outputs in runs:
        for left in (0, 4, 24, 200):
            cases.append(Case(command, "disk", args, outputs, dict(files),
                              setup=mounted_setup("size=1m", left), note="%d KB left" % left,
                              timeout=300))
        cases.append(Case(command, "readonly", args, outputs, dict(files),
                          setup=mounted_setup("ro,size=1m"), note="read-only folder",
                          timeout=300))

    # A pre-existing output on a full disk survives.
    def existing(disk):
        (disk / "f.csv").write_bytes(b"the user's own file, not to be lost\n")
    cases.append(Case("features", "disk", ["features", "a.wav", "-o", "disk/f.csv"],
                      ["disk/f.csv"], {"a.wav": inp.wav3},
                      setup=mounted_setup("size=1m", 2, existing), note="pre-existing output"))
    return cases


def interrupt_cases(inp):
    cases = []
    long_wav = long_wav_bytes(600)
    for sig in ("INT", "TERM"):
        for delay in (0.0, 0.5, 2.0):
            cases.append(Case("features", "interrupt", ["features", "long.wav", "-o", "f.csv"],
                              ["f.csv"], {"long.wav": long_wav}, interrupt=sig,
                              ready=after_seconds(delay), note="after %.1f s" % delay))
            cases.append(Case("synth", "interrupt", ["synth", "long.wav", "--seed", "1", "-o",
                                                     "c.csv"], ["c.csv"],
                              {"long.wav": long_wav}, interrupt=sig,
                              ready=after_seconds(delay), note="after %.1f s" % delay))
            cases.append(Case("convert-motion", "interrupt",
                              ["convert-motion", "m.bvh", "-o", "o.csv"], ["o.csv"],
                              {"m.bvh": bvh_text(200000, "0.005").encode()}, interrupt=sig,
                              ready=after_seconds(delay), note="after %.1f s" % delay))
        cases.append(Case("render-compare", "interrupt",
                          ["render-compare", "long.wav", "--segment-s", "60", "--size", "64x72",
                           "--out", "rc"], [], {"long.wav": long_wav_bytes(120)},
                          interrupt=sig, ready=exists_glob("rc/**/*.mp4.part"), timeout=600,
                          note="while an MP4 is written"))
        cases.append(Case("render-compare", "interrupt",
                          ["render-compare", "long.wav", "--segment-s", "60", "--size", "64x72",
                           "--out", "rc"], [], {"long.wav": long_wav_bytes(120)},
                          interrupt=sig, ready=after_seconds(1.0), timeout=600,
                          note="after 1 s"))
        if getattr(inp, "plan_dir", None):
            def copy_plan(d, src=inp.plan_dir):
                shutil.copytree(src / "plan", d / "plan")
                for f in src.iterdir():
                    if f.is_file():
                        shutil.copy(f, d / f.name)
            cases.append(Case("stimuli render", "interrupt",
                              ["stimuli", "render", "plan", "--jobs", "1", "--job", "0"], [],
                              setup=copy_plan, interrupt=sig,
                              ready=exists_glob("plan/videos/*.part"), timeout=600,
                              note="while a video is written"))
            cases.append(Case("stimuli render", "interrupt",
                              ["stimuli", "render", "plan", "--jobs", "1", "--job", "0"], [],
                              setup=copy_plan, interrupt=sig, ready=after_seconds(0.5),
                              timeout=600, note="after 0.5 s"))
    return cases


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cli", default=str(REPO / "build" / "asan" / "cli" / "headwarp"))
    ap.add_argument("--report", required=True, help="folder for report.json and cases.csv")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--mutants", type=int, default=1500)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", default="", help="categories: crafted,mutant,disk,readonly,"
                    "interrupt (comma-separated; default all)")
    ap.add_argument("--command", default="", help="only cases of these commands (comma list)")
    ap.add_argument("--quick", action="store_true",
                    help="a small subset: every 10th crafted case, 60 mutants, no interrupts")
    ap.add_argument("--work", default=None, help="scratch folder (default: a temporary one)")
    args = ap.parse_args()
    cli = str(Path(args.cli).resolve())
    if not os.access(cli, os.X_OK):
        sys.exit("no headwarp binary at %s (cmake --preset asan && cmake --build build/asan "
                 "-j 1 --target headwarp)" % cli)
    report = Path(args.report)
    report.mkdir(parents=True, exist_ok=True)
    work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="hw_sweep_"))
    work.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, ASAN_OPTIONS=ASAN_OPTIONS, UBSAN_OPTIONS=UBSAN_OPTIONS,
               LC_ALL="C")
    rng = random.Random(args.seed)
    t0 = time.monotonic()
    inp = Inputs()
    inp.make_plan(cli, work, env)
    only = set(filter(None, args.only.split(",")))
    cases = []
    if not only or "crafted" in only:
        crafted = crafted_cases(inp)
        cases += crafted[::10] if args.quick else crafted
    if not only or "mutant" in only:
        cases += mutant_cases(inp, 60 if args.quick else args.mutants, rng)
    if not only or "disk" in only or "readonly" in only:
        d = disk_cases(inp)
        if only:
            d = [c for c in d if c.category in only]
        cases += d[::6] if args.quick else d
    if (not only or "interrupt" in only) and not args.quick:
        cases += interrupt_cases(inp)
    if args.command:
        wanted = set(args.command.split(","))
        cases = [c for c in cases if c.command in wanted]
    for i, c in enumerate(cases):
        c.id = i
    print("%d cases over %d commands, %d jobs, CLI %s" % (
        len(cases), len({c.command for c in cases}), args.jobs, cli), flush=True)
    results = []
    lock = threading.Lock()
    (report / "cases.jsonl").write_text("")

    def one(c):
        try:
            r = run_case(c, cli, work, args.timeout, env, report / "failed")
        except Exception as e:  # the harness's own trouble (e.g. a mount) is reported, too
            r = {"id": c.id, "command": c.command, "category": c.category, "note": c.note,
                 "args": c.args, "exit": None, "seconds": 0, "signal_at_s": None,
                 "failures": ["harness: %s" % e], "unnamed_message": False, "stderr_tail": ""}
        with lock:
            results.append(r)
            with open(report / "cases.jsonl", "a") as f:  # as they end, for a run cut short
                f.write(json.dumps(r) + "\n")
            if r["failures"]:
                print("FAIL c%05d %s [%s] %s: %s" % (r["id"], r["command"], r["category"],
                                                     r["note"], "; ".join(r["failures"])),
                      flush=True)
            if len(results) % 100 == 0:
                print("... %d/%d cases, %.0f s" % (len(results), len(cases),
                                                   time.monotonic() - t0), flush=True)
        return r
    # Interrupt cases are timing-sensitive: they run alone, after the rest.
    pooled = [c for c in cases if c.category != "interrupt"]
    alone = [c for c in cases if c.category == "interrupt"]
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as ex:
        list(ex.map(one, pooled))
    for c in alone:
        one(c)
    elapsed = time.monotonic() - t0
    results.sort(key=lambda r: r["id"])
    failed = [r for r in results if r["failures"]]
    unnamed = [r for r in results if r["unnamed_message"]]
    # Summary table.
    commands = sorted({r["command"] for r in results})
    codes = sorted({r["exit"] for r in results if r["exit"] is not None})
    lines = ["%-16s %6s " % ("command", "cases") + " ".join("%5s" % ("x%d" % c) for c in codes) +
             " %6s %8s" % ("failed", "unnamed")]
    for cmd in commands:
        rs = [r for r in results if r["command"] == cmd]
        lines.append("%-16s %6d " % (cmd, len(rs)) + " ".join(
            "%5d" % sum(1 for r in rs if r["exit"] == c) for c in codes) +
            " %6d %8d" % (sum(1 for r in rs if r["failures"]),
                          sum(1 for r in rs if r["unnamed_message"])))
    lines.append("%-16s %6d " % ("total", len(results)) + " ".join(
        "%5d" % sum(1 for r in results if r["exit"] == c) for c in codes) +
        " %6d %8d" % (len(failed), len(unnamed)))
    cats = sorted({r["category"].split(":")[0] for r in results})
    lines.append("categories: " + ", ".join("%s %d" % (k, sum(
        1 for r in results if r["category"].split(":")[0] == k)) for k in cats))
    lines.append("time: %.0f s (%.1f min), %d jobs" % (elapsed, elapsed / 60, args.jobs))
    table = "\n".join(lines)
    print(table)
    if failed:
        print("\nfailures:")
        for r in failed:
            print("  c%05d %s [%s] %s: %s\n    %s\n    %s" % (
                r["id"], r["command"], r["category"], r["note"], "; ".join(r["failures"]),
                " ".join(r["args"]), r["stderr_tail"].strip().splitlines()[-1:] or ""))
    if unnamed:
        print("\nexit-2 messages naming no file or flag (or printing a number of 25+ digits):")
        for r in unnamed:
            tail = [l for l in r["stderr_tail"].splitlines() if "error:" in l][-1:]
            print("  c%05d %s [%s] %s: %s" % (r["id"], r["command"], r["category"], r["note"],
                                               tail[0] if tail else r["stderr_tail"][-200:]))
    late = [r for r in results if r.get("not_interrupted")]
    if late:
        print("\ninterrupt cases that ended before the signal (not counted as interrupted):")
        for r in late:
            print("  c%05d %s %s: exit %s in %.1f s" % (r["id"], r["command"], r["note"],
                                                       r["exit"], r["seconds"]))
    (report / "report.json").write_text(json.dumps({
        "cli": cli, "cases": len(results), "commands": commands, "seconds": round(elapsed, 1),
        "jobs": args.jobs, "seed": args.seed, "mutants": args.mutants, "quick": args.quick,
        "failed": len(failed), "unnamed_messages": len(unnamed), "summary": table,
        "results": results}, indent=1))
    with open(report / "cases.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["id", "command", "category", "note", "exit", "seconds", "failures",
                    "unnamed_message", "args"])
        for r in results:
            w.writerow([r["id"], r["command"], r["category"], r["note"], r["exit"],
                        r["seconds"], " | ".join(r["failures"]), int(r["unnamed_message"]),
                        " ".join(r["args"])])
    if not args.work:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
