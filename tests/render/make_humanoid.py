#!/usr/bin/env python3
"""Writes a rigged humanoid .glb that the renderer's code was never written for (tests).

Unlike the bundled avatar it has Mixamo-style joint names ("mixamorig:Hips", ...
"mixamorig:Neck", "mixamorig:Head", "mixamorig:LeftArm"), another hierarchy (an "Armature"
root scaled 0.01 above the joints, as Mixamo exports carry, so the joints and the vertices
are in centimetres and reach metres through the joints' world transforms; Hips -> Spine ->
Spine1 -> Spine2 -> Neck -> Head and Spine2 -> Left/RightShoulder -> Left/RightArm), its own
skin weights (the body a surface of revolution whose neck blends Spine2 -> Neck -> Head over
the height, unsigned-byte JOINTS_0, arms in a second primitive skinned to the arm joints, a
nose skinned to the head in a third) and a T-pose rest with the arms along x. One material,
no textures.

  make_humanoid.py OUT.glb
"""
import json
import math
import struct
import sys

# Joints: name, parent index (-1: the Armature), translation (cm, relative to the parent).
JOINTS = [
    ("mixamorig:Hips", -1, (0, 95, 0)),
    ("mixamorig:Spine", 0, (0, 10, 0)),
    ("mixamorig:Spine1", 1, (0, 12, 0)),
    ("mixamorig:Spine2", 2, (0, 14, 0)),
    ("mixamorig:Neck", 3, (0, 17, 0)),       # 148 cm
    ("mixamorig:Head", 4, (0, 10, 0)),       # 158 cm
    ("mixamorig:LeftShoulder", 3, (6, 12, 0)),
    ("mixamorig:LeftArm", 6, (12, 0, 0)),    # x 18, y 143
    ("mixamorig:RightShoulder", 3, (-6, 12, 0)),
    ("mixamorig:RightArm", 8, (-12, 0, 0)),
]
SCALE = 0.01  # the Armature's


def world_cm(j):
    x = y = z = 0.0
    while j >= 0:
        t = JOINTS[j][2]
        x, y, z = x + t[0], y + t[1], z + t[2]
        j = JOINTS[j][1]
    return x, y, z


def smooth(a, b, v):
    t = min(1.0, max(0.0, (v - a) / (b - a)))
    return t * t * (3 - 2 * t)


def profile(y):
    """Radius (cm) of the body at height y (cm): torso, shoulders, neck, head."""
    if y < 140:
        return 16.0
    if y < 148:
        return 16.0 + (5.5 - 16.0) * smooth(140, 148, y)
    if y < 158:
        return 5.5
    # The head: a sphere of radius 11 centred at 168 cm, blended into the neck.
    c, r = 168.0, 11.0
    d = min(r, abs(y - c))
    head = math.sqrt(max(0.0, r * r - d * d))
    return max(head, 5.5 * (1 - smooth(158, 162, y))) if y < c else head


def body_weights(y):
    """(joint, weight) pairs at height y: Spine2 -> Neck over 143-150, Neck -> Head over 155-162."""
    n = smooth(143, 150, y)
    h = smooth(155, 162, y)
    return [(3, (1 - n)), (4, n * (1 - h)), (5, n * h)]


def lathe(y0, y1, rings, seg):
    pos, nrm, idx, joints, weights = [], [], [], [], []
    for i in range(rings + 1):
        y = y0 + (y1 - y0) * i / rings
        r = profile(y) if i < rings else 0.0
        if i == 0:
            r = profile(y)
        dr = (profile(min(y1, y + 0.5)) - profile(max(y0, y - 0.5)))
        for k in range(seg):
            a = 2 * math.pi * k / seg
            cx, cz = math.cos(a), math.sin(a)
            pos.append((r * cx, y, r * cz))
            nx, ny = 1.0, -dr
            ln = math.hypot(nx, ny)
            nrm.append((cx * nx / ln, ny / ln, cz * nx / ln))
            w = body_weights(y)
            joints.append([j for j, _ in w] + [0])
            weights.append([v for _, v in w] + [0.0])
    for i in range(rings):
        for k in range(seg):
            a, b = i * seg + k, i * seg + (k + 1) % seg
            c, d = a + seg, b + seg
            idx += [a, c, b, b, c, d]
    return pos, nrm, idx, joints, weights


def arms(seg=12, rings=8, r=4.0):
    pos, nrm, idx, joints, weights = [], [], [], [], []
    for side, joint in ((1, 7), (-1, 9)):
        base = len(pos)
        sx, sy, _ = world_cm(joint)
        for i in range(rings + 1):
            x = sx - side * 6 + side * 62 * i / rings  # from inside the torso outwards
            for k in range(seg):
                a = 2 * math.pi * k / seg
                pos.append((x, sy + r * math.cos(a), r * math.sin(a)))
                nrm.append((0.0, math.cos(a), math.sin(a)))
                joints.append([joint, 3, 0, 0])
                inside = smooth(sx - side * 6, sx + side * 4, x) if side > 0 else \
                    smooth(-(sx - side * 6), -(sx + side * 4), -x)
                weights.append([inside, 1 - inside, 0.0, 0.0])
        for i in range(rings):
            for k in range(seg):
                a, b = base + i * seg + k, base + i * seg + (k + 1) % seg
                c, d = a + seg, b + seg
                idx += [a, b, c, b, d, c] if side > 0 else [a, c, b, b, c, d]
    return pos, nrm, idx, joints, weights


def nose():
    """A pyramid on the face (+z), skinned to the Head alone: what shows the head turning."""
    tip = (0.0, 167.0, 15.0)
    base = [(-2.0, 165.0, 9.5), (2.0, 165.0, 9.5), (0.0, 170.0, 9.5)]
    pos = base + [tip]
    nrm = [(-0.7, -0.3, 0.6), (0.7, -0.3, 0.6), (0.0, 0.6, 0.8), (0.0, 0.0, 1.0)]
    idx = [0, 1, 3, 1, 2, 3, 2, 0, 3]
    return pos, nrm, idx, [[5, 0, 0, 0]] * 4, [[1.0, 0.0, 0.0, 0.0]] * 4


def main(out):
    prims = [lathe(80.0, 179.0, 90, 40), arms(), nose()]
    buf = bytearray()
    views, accessors = [], []

    def add(data, fmt, comp, typ, count, target=None, minmax=None):
        while len(buf) % 4:
            buf.append(0)
        off = len(buf)
        buf.extend(struct.pack("<" + fmt * (len(data)), *data))
        v = {"buffer": 0, "byteOffset": off, "byteLength": len(buf) - off}
        if target:
            v["target"] = target
        views.append(v)
        a = {"bufferView": len(views) - 1, "componentType": comp, "count": count, "type": typ}
        if minmax:
            a["min"], a["max"] = minmax
        accessors.append(a)
        return len(accessors) - 1

    primitives = []
    for pos, nrm, idx, joints, weights in prims:
        flat = [c for p in pos for c in p]
        mm = ([min(p[c] for p in pos) for c in range(3)], [max(p[c] for p in pos) for c in range(3)])
        wsum = [sum(w) for w in weights]
        primitives.append({
            "attributes": {
                "POSITION": add(flat, "f", 5126, "VEC3", len(pos), 34962, mm),
                "NORMAL": add([c for n in nrm for c in n], "f", 5126, "VEC3", len(nrm), 34962),
                "JOINTS_0": add([j for js in joints for j in js], "B", 5121, "VEC4", len(pos), 34962),
                "WEIGHTS_0": add([w / s for ws, s in zip(weights, wsum) for w in ws], "f", 5126,
                                 "VEC4", len(pos), 34962),
            },
            "indices": add(idx, "I", 5125, "SCALAR", len(idx), 34963),
            "material": 0,
        })
    # Inverse bind matrices (column-major): the joint's rest translation undone, in
    # centimetres; the joints' world transforms carry the Armature's scale, so a vertex lands
    # in metres (at rest: 0.01 * its centimetres).
    ibm = []
    for j in range(len(JOINTS)):
        x, y, z = world_cm(j)
        ibm += [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -x, -y, -z, 1]
    ibm_acc = add(ibm, "f", 5126, "MAT4", len(JOINTS))

    nodes = [{"name": "Armature", "scale": [SCALE] * 3, "children": [1]}]
    first = len(nodes)
    for name, parent, t in JOINTS:
        nodes.append({"name": name, "translation": list(map(float, t))})
    for j, (_, parent, _) in enumerate(JOINTS):
        holder = nodes[0] if parent < 0 else nodes[first + parent]
        if parent >= 0:
            holder.setdefault("children", []).append(first + j)
    mesh_node = len(nodes)
    nodes.append({"name": "Body", "mesh": 0, "skin": 0})
    doc = {
        "asset": {"version": "2.0", "generator": "headwarp tests/render/make_humanoid.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, mesh_node]}],
        "nodes": nodes,
        "skins": [{"name": "mixamorig", "joints": list(range(first, first + len(JOINTS))),
                   "skeleton": first, "inverseBindMatrices": ibm_acc}],
        "meshes": [{"name": "Body", "primitives": primitives}],
        "materials": [{"name": "skin", "pbrMetallicRoughness": {
            "baseColorFactor": [0.75, 0.55, 0.45, 1], "metallicFactor": 0,
            "roughnessFactor": 0.6}}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(buf)}],
    }
    js = json.dumps(doc).encode()
    js += b" " * ((4 - len(js) % 4) % 4)
    while len(buf) % 4:
        buf.append(0)
    glb = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(buf))
    glb += struct.pack("<II", len(js), 0x4E4F534A) + js
    glb += struct.pack("<II", len(buf), 0x004E4942) + bytes(buf)
    with open(out, "wb") as f:
        f.write(glb)


if __name__ == "__main__":
    main(sys.argv[1])
