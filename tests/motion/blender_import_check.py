# Checks that Blender's BVH importer reads a BVH written by `headwarp convert-motion` with the
# head rotations of the CSV (time_s,rx,ry,rz, radians) it was made from (docs/motion.md,
# "Blender"). Run by tests/motion/blender_import_test.cpp when blender is on PATH:
#
#   blender --background --factory-startup --python blender_import_check.py -- \
#       HEAD.bvh HEAD.csv [AXIS_FORWARD AXIS_UP]
#
# The importer is called as a user would (Blender's defaults: forward -Z, up Y, native Euler
# order per bone). The expected rotation is built here from the CSV's rotation vectors
# (Rodrigues, independent of headwarp's Euler code) and taken into Blender's axes with the
# same axis conversion the importer applies; the imported one is the head bone's pose in
# world space against its rest pose. Prints one "frame ..." line per checked frame and a
# summary line; exits 1 when the worst angle exceeds the tolerance.
import csv
import math
import sys

import bpy
from bpy_extras.io_utils import axis_conversion

TOLERANCE_DEG = 0.001  # float32 pose matrices in Blender (~1e-5 deg); the BVH text is exact

args = sys.argv[sys.argv.index("--") + 1 :]
bvh_path, csv_path = args[0], args[1]
axis_forward = args[2] if len(args) > 2 else "-Z"
axis_up = args[3] if len(args) > 3 else "Y"

with open(csv_path, newline="") as f:
    rows = list(csv.DictReader(f))

bpy.ops.wm.read_factory_settings(use_empty=True)

# Debian 12's Blender 3.4.1 runs on Python 3.11, where open() no longer accepts the mode 'rU'
# that its BVH importer passes (import_bvh.read_bvh: "ValueError: invalid mode: 'rU'"), so the
# importer fails on every file. Give that module an open() without the obsolete 'U'; nothing
# else about the import changes.
try:
    open(bvh_path, "rU").close()
except ValueError:
    import builtins

    import io_anim_bvh.import_bvh as import_bvh

    def _open_without_u(file, mode="r", *args, **kwargs):
        return builtins.open(file, mode.replace("U", ""), *args, **kwargs)

    import_bvh.open = _open_without_u
    print("blender_import_check: patched the importer's open() mode 'rU' (Python 3.11)")
result = bpy.ops.import_anim.bvh(
    filepath=bvh_path,
    axis_forward=axis_forward,
    axis_up=axis_up,
    rotate_mode="NATIVE",
    frame_start=1,
    use_fps_scale=False,
    update_scene_fps=True,
    update_scene_duration=True,
)
if result != {"FINISHED"}:
    print("blender_import_check: import_anim.bvh returned", result)
    sys.exit(1)

scene = bpy.context.scene
armatures = [o for o in scene.objects if o.type == "ARMATURE"]
if len(armatures) != 1:
    print("blender_import_check: expected one armature, found", len(armatures))
    sys.exit(1)
arm = armatures[0]
bones = sorted(b.name for b in arm.data.bones)
if bones != ["Head", "Hips", "Neck"]:
    print("blender_import_check: bones", bones)
    sys.exit(1)
# The importer only lengthens the scene, so count the keyed frames of the action instead.
first, last = arm.animation_data.action.frame_range
if (first, last) != (1.0, float(len(rows))):
    print("blender_import_check: keyed frames %g..%g, the CSV has %d" % (first, last, len(rows)))
    sys.exit(1)

# Expected rotations in double precision (Rodrigues), compared with Blender's float32 pose
# matrices read out as doubles; the angle from atan2(|skew part|, (trace - 1) / 2), which
# stays accurate near zero (a quaternion's 2 acos(w) in float32 cannot resolve below ~0.04°).
conv = [[float(x) for x in row] for row in axis_conversion(from_forward=axis_forward,
                                                            from_up=axis_up).to_3x3()]


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def transposed(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def rodrigues(rx, ry, rz):
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle == 0:
        return [[1.0 if i == j else 0.0 for j in range(3)] for i in range(3)]
    x, y, z = rx / angle, ry / angle, rz / angle
    c, s, t = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return [[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c]]


def angle_deg(m):
    v = (m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1])
    return math.degrees(math.atan2(0.5 * math.sqrt(sum(x * x for x in v)),
                                   0.5 * (m[0][0] + m[1][1] + m[2][2] - 1)))


head = arm.pose.bones["Head"]
rest_world = (arm.matrix_world @ head.bone.matrix_local).to_3x3().normalized()
rest = [[float(x) for x in row] for row in rest_world]
n = len(rows)
frames = sorted(set([0, 1, n // 7, n // 3, n // 2, (2 * n) // 3, n - 2, n - 1]))
worst = 0.0
for i in frames:
    scene.frame_set(1 + i)
    r = [float(rows[i][k]) for k in ("rx", "ry", "rz")]
    expect = mul(mul(conv, rodrigues(*r)), transposed(conv))
    pose = [[float(x) for x in row] for row in (arm.matrix_world @ head.matrix).to_3x3().normalized()]
    got = mul(pose, transposed(rest))  # rest is a rotation: its inverse is its transpose
    err = angle_deg(mul(transposed(expect), got))
    worst = max(worst, err)
    print("frame %d: rotation %.3f deg, error %.2e deg" % (i, angle_deg(expect), err))

print("blender_import_check: %s (%s forward, %s up): %d frames at %g fps, bones %s, "
      "worst head rotation error %.2e deg over %d frames (tolerance %g)"
      % (bvh_path, axis_forward, axis_up, n, scene.render.fps / scene.render.fps_base,
         ",".join(bones), worst, len(frames), TOLERANCE_DEG))
sys.exit(0 if worst <= TOLERANCE_DEG else 1)
