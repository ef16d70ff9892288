#!/usr/bin/env python3
"""An independent linear-blend-skinning reference for the render tests (numpy only).

Reads a .gltf or .glb itself (buffers from data URIs, files or the GLB BIN chunk; accessors
with byteStride, normalised integers and sparse values), applies the morph targets' default
weights (node.weights, else mesh.weights), poses the node hierarchy and skins every primitive
of the default scene per glTF 2.0 (every JOINTS_n / WEIGHTS_n set, weights normalised,
inverse bind matrices, normals by the inverse transpose). The pose follows the scene config's
rig definition (docs/render.md): rotations in world axes about each joint's posed origin,
applied from the root down; the head joints take shares of the head rotation vector, turned
into the torso's axes.

  skin_reference.py MODEL POSE.json OUT.json

POSE.json: {"pose_deg": {joint: [x, y, z]}, "head_joints": {joint: share},
            "head_rotvec_rad": [x, y, z], "rotations_deg": {node: [x, y, z]}}
(every key optional; "rotations_deg" turns any node, by name or index, after the rig's).
OUT.json: {"primitives": [{"node": n, "mesh": m, "primitive": k,
                           "positions": [...], "normals": [...]}]}, world coordinates.
Shares nothing with the C++ code it checks.
"""
import base64
import json
import math
import os
import struct
import sys

import numpy as np

COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
DTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
          5126: np.float32}


def load(path):
    with open(path, "rb") as f:
        data = f.read()
    chunk = None
    if data[:4] == b"glTF":
        json_len = struct.unpack_from("<I", data, 12)[0]
        doc = json.loads(data[20:20 + json_len])
        off = 20 + json_len
        if off + 8 <= len(data):
            blen = struct.unpack_from("<I", data, off)[0]
            chunk = data[off + 8:off + 8 + blen]
    else:
        doc = json.loads(data)
    buffers = []
    for b in doc.get("buffers", []):
        uri = b.get("uri")
        if uri is None:
            buffers.append(chunk)
        elif uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            with open(os.path.join(os.path.dirname(path), uri), "rb") as f:
                buffers.append(f.read())
    return doc, buffers


def read_view(doc, buffers, view_index, offset, count, dtype, ncomp, stride=None):
    view = doc["bufferViews"][view_index]
    buf = buffers[view["buffer"]]
    base = view.get("byteOffset", 0) + offset
    item = np.dtype(dtype).itemsize * ncomp
    stride = stride or view.get("byteStride") or item
    out = np.empty((count, ncomp), dtype=np.float64)
    for i in range(count):
        out[i] = np.frombuffer(buf, dtype=dtype, count=ncomp, offset=base + i * stride)
    return out


def accessor(doc, buffers, index):
    acc = doc["accessors"][index]
    ncomp = COMPONENTS[acc["type"]]
    dtype = DTYPES[acc["componentType"]]
    count = acc["count"]
    if "bufferView" in acc:
        out = read_view(doc, buffers, acc["bufferView"], acc.get("byteOffset", 0), count, dtype,
                        ncomp)
    else:
        out = np.zeros((count, ncomp))
    sp = acc.get("sparse")
    if sp:
        idx = read_view(doc, buffers, sp["indices"]["bufferView"],
                        sp["indices"].get("byteOffset", 0), sp["count"],
                        DTYPES[sp["indices"]["componentType"]], 1)[:, 0].astype(int)
        vals = read_view(doc, buffers, sp["values"]["bufferView"],
                         sp["values"].get("byteOffset", 0), sp["count"], dtype, ncomp)
        out[idx] = vals
    if acc.get("normalized"):
        info = np.iinfo(dtype)
        out = out / info.max
        if info.min < 0:
            out = np.maximum(out, -1.0)
    return out


def quat_matrix(q):
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rotvec_matrix(r):
    """Rodrigues' formula."""
    r = np.asarray(r, dtype=np.float64)
    theta = np.linalg.norm(r)
    if theta < 1e-300:
        return np.eye(3)
    k = r / theta
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(theta) * kx + (1 - math.cos(theta)) * kx @ kx


def local_matrix(node):
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T
    m = np.eye(4)
    s = np.diag(node.get("scale", [1, 1, 1]) + [1])
    if "rotation" in node:
        m[:3, :3] = quat_matrix(node["rotation"])
    t = np.eye(4)
    t[:3, 3] = node.get("translation", [0, 0, 0])
    return t @ m @ s


def main():
    model, pose_path, out_path = sys.argv[1:4]
    doc, buffers = load(model)
    with open(pose_path) as f:
        pose = json.load(f)
    nodes = doc["nodes"]
    parent = {}
    for i, n in enumerate(nodes):
        for c in n.get("children", []):
            parent[c] = i
    scene = doc["scenes"][doc.get("scene", 0)]
    order = []  # parents first: breadth-first from the scene's roots
    queue = list(scene["nodes"])
    while queue:
        n = queue.pop(0)
        order.append(n)
        queue.extend(nodes[n].get("children", []))
    rest = {}
    for n in order:
        local = local_matrix(nodes[n])
        rest[n] = rest[parent[n]] @ local if n in parent else local
    by_name = {nodes[n].get("name"): n for n in order}

    def posed(rotations):
        """World matrices with rotations [(node, 3x3)] in world axes about posed origins."""
        motion, world = {}, {}
        for n in order:
            a = motion[parent[n]].copy() if n in parent else np.eye(4)
            for node, rot in rotations:
                if node != n:
                    continue
                q = (a @ rest[n])[:3, 3]
                t = np.eye(4)
                t[:3, :3] = rot
                t[:3, 3] = q - rot @ q
                a = t @ a
            motion[n] = a
            world[n] = a @ rest[n]
        return world, motion

    depth = {}
    for n in order:
        depth[n] = depth[parent[n]] + 1 if n in parent else 0
    static = [(by_name[j], rotvec_matrix(np.radians(v))) for j, v in pose.get("pose_deg", {}).items()]
    static.sort(key=lambda nr: depth[nr[0]])
    rotations = list(static)
    head = sorted(((by_name[j], s) for j, s in pose.get("head_joints", {}).items()),
                  key=lambda js: depth[js[0]])
    if head:
        r = np.asarray(pose.get("head_rotvec_rad", [0, 0, 0]), dtype=np.float64)
        torso = parent.get(head[0][0])
        tr = np.eye(3)
        if torso is not None:
            _, motion = posed(static)
            tr = motion[torso][:3, :3]
        for j, share in head:
            rotations.append((j, tr @ rotvec_matrix(share * r) @ tr.T))
    for key, v in pose.get("rotations_deg", {}).items():
        node = int(key) if key.isdigit() else by_name[key]
        rotations.append((node, rotvec_matrix(np.radians(v))))
    world, _ = posed(rotations)

    out = []
    for n in order:
        node = nodes[n]
        if "mesh" not in node:
            continue
        mesh = doc["meshes"][node["mesh"]]
        skin = doc["skins"][node["skin"]] if "skin" in node else None
        if skin is not None:
            joints = skin["joints"]
            if "inverseBindMatrices" in skin:
                ibm = accessor(doc, buffers, skin["inverseBindMatrices"]).reshape(-1, 4, 4)
                ibm = np.transpose(ibm, (0, 2, 1))  # column-major
            else:
                ibm = np.tile(np.eye(4), (len(joints), 1, 1))
            jm = np.stack([world[j] @ ibm[k] for k, j in enumerate(joints)])
        for k, prim in enumerate(mesh["primitives"]):
            attrs = prim["attributes"]
            if prim.get("mode", 4) not in (4, 5, 6):
                continue
            pos = accessor(doc, buffers, attrs["POSITION"])
            nrm = accessor(doc, buffers, attrs["NORMAL"]) if "NORMAL" in attrs else None
            targets = prim.get("targets", [])
            if targets:
                w = node.get("weights") or mesh.get("weights") or [0.0] * len(targets)
                for wt, t in zip(w, targets):
                    if "POSITION" in t:
                        pos = pos + wt * accessor(doc, buffers, t["POSITION"])
                    if nrm is not None and "NORMAL" in t:
                        nrm = nrm + wt * accessor(doc, buffers, t["NORMAL"])
            if skin is not None:
                sets = 0
                while "JOINTS_%d" % sets in attrs:
                    sets += 1
                jj = np.hstack([accessor(doc, buffers, attrs["JOINTS_%d" % s]) for s in range(sets)])
                ww = np.hstack([accessor(doc, buffers, attrs["WEIGHTS_%d" % s]) for s in range(sets)])
                ww = ww / ww.sum(axis=1, keepdims=True)
                m = np.einsum("vi,virc->vrc", ww, jm[jj.astype(int)])
            else:
                m = np.tile(world[n], (len(pos), 1, 1))
            p4 = np.hstack([pos, np.ones((len(pos), 1))])
            wp = np.einsum("vrc,vc->vr", m, p4)[:, :3]
            entry = {"node": n, "mesh": node["mesh"], "primitive": k,
                     "positions": wp.reshape(-1).tolist()}
            if nrm is not None:
                nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
                inv_t = np.transpose(np.linalg.inv(m[:, :3, :3]), (0, 2, 1))
                wn = np.einsum("vrc,vc->vr", inv_t, nrm)
                wn /= np.linalg.norm(wn, axis=1, keepdims=True)
                entry["normals"] = wn.reshape(-1).tolist()
            out.append(entry)
    with open(out_path, "w") as f:
        json.dump({"primitives": out}, f)


if __name__ == "__main__":
    main()
