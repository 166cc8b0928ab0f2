"""Machine definitions: which machine a program is for, and how its coordinates are written.

A definition (JSON, format dscarver-machine/1) names the machine, its kinematics (xyzac-trt: a
table tilting about X by A and turning about Z by C, the spindle along +Z; 3-axis), the FreeCAD
post-processor, the output mode, the pivot geometry by LinuxCNC's xyzac-trt names, the travel
limits and the feeds:

    {"format": "dscarver-machine/1", "name": "...", "kinematics": "xyzac-trt", "post": "linuxcnc",
     "output": "tcp" | "machine",
     "pivot": {"x_rot_point": 0, "y_rot_point": 0, "z_rot_point": 0, "y_offset": 20, "z_offset": 10},
     "limits": {"x": [-200, 200], "y": [-100, 100], "z": [-120, 120], "a": [-100, 50], "c": null},
     "safe_z": 110, "feeds": {"max_feed": 1200, "rapid": 1200, "acceleration": 300}}

Frames. The setup sheet's fixture frame (a model point m at q = rotation m + translation) has its
origin at the pivot: the work offset G54 is set there (x_rot_point, y_rot_point, z_rot_point in
machine coordinates). LinuxCNC's xyzac-trt kinematics (trtfuncs.c) put a table point q (relative
to the pivot) at the tool-tip position, relative to the pivot,

    p = Rx(A) Rz(C) q + (I - Rx(A)) d,        d = (0, y_offset, z_offset)

so the tool axis seen in the table frame is (sin A sin C, sin A cos C, cos A).
- output "tcp": the controller applies these kinematics (LinuxCNC's xyzac-trt in its 5-axis
  mode, TCPC-style controllers): the program's X, Y, Z are q, the tip in the table frame.
- output "machine": the program carries p, computed here (the controller's kinematics are off,
  identity); with a zero pivot that is Rx(A) Rz(C) q.
A tool axis v has two table solutions, (A, C) and (-A, C + 180): `table_position` picks the one
inside the limits that turns C least from where it was, C taking the shortest way round when it
is continuous (no limits, or more than a turn of them).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field

import numpy as np

from ..choices import KINEMATICS, POSTS, Choice, Vocabulary
from ..errors import InputError
from ..setups.kinematics import rotary_matrix

FORMAT = "dscarver-machine/1"
OUTPUTS = Vocabulary("output", Choice("machine", "Machine", "Machine coordinates (kinematics off)"),
                     Choice("tcp", "TCP", "Tool tip in the table frame (controller kinematics, TCP)"))
PIVOT_KEYS = ("x_rot_point", "y_rot_point", "z_rot_point", "y_offset", "z_offset")
AXES = ("x", "y", "z", "a", "c")
FEED_KEYS = ("max_feed", "rapid", "acceleration")
TOP_KEYS = {"format", "name", "kinematics", "post", "output", "pivot", "limits", "safe_z", "feeds", "notes"}
LIMIT_EPS = 1e-6


@dataclass(frozen=True)
class MachineDefinition:
    """One machine (see the module doc); limits are (min, max) in machine coordinates, None for
    an unlimited axis."""
    name: str = "generic xyzac-trt, pivot at the work origin"
    kinematics: str = "xyzac-trt"
    post: str = "linuxcnc"
    output: str = "machine"
    pivot: dict = field(default_factory=lambda: dict.fromkeys(PIVOT_KEYS, 0.0))
    limits: dict = field(default_factory=lambda: dict.fromkeys(AXES))
    safe_z: float | None = 0.0              # machine Z of the G53 retract; None: none written
    feeds: dict = field(default_factory=dict)

    @property
    def rotary(self) -> bool:
        return self.kinematics == "xyzac-trt"

    @property
    def offset(self) -> np.ndarray:
        return np.array([0.0, self.pivot["y_offset"], self.pivot["z_offset"]])

    @property
    def rot_point(self) -> np.ndarray:
        return np.array([self.pivot["x_rot_point"], self.pivot["y_rot_point"], self.pivot["z_rot_point"]])

    def as_dict(self) -> dict:
        data = {"format": FORMAT, **asdict(self)}
        data["limits"] = {k: (list(v) if v is not None else None) for k, v in self.limits.items()}
        return data

    def to_json(self) -> str:
        return json.dumps(self.as_dict(), sort_keys=True)

    # --- kinematics

    def max_tilt(self) -> float:
        """The largest tool tilt from vertical the table reaches (either A solution), degrees."""
        if not self.rotary:
            return 0.0
        a = self.limits.get("a")
        if a is None:
            return 180.0
        return float(min(180.0, max(abs(a[0]), abs(a[1]))))

    def continuous_c(self) -> bool:
        c = self.limits.get("c")
        return c is None or c[1] - c[0] >= 720.0

    def table_position(self, a_deg: float, c_deg: float, previous_c: float = 0.0):
        """(A, C) for the tool axis that the decomposition's (a_deg, c_deg) give, inside the
        limits, turning C least from previous_c; None when neither solution fits."""
        candidates = [(a_deg, c_deg), (-a_deg, c_deg + 180.0)]
        chosen = None
        for a, c in candidates:
            if self.continuous_c():
                c = previous_c + ((c - previous_c + 180.0) % 360.0 - 180.0)
            else:
                c = ((c + 180.0) % 360.0) - 180.0
            if not (self.within("a", a) and self.within("c", c)):
                continue
            key = (abs(c - previous_c), abs(a))
            if chosen is None or key < chosen[0]:
                chosen = (key, (float(a), float(c)))
        return None if chosen is None else chosen[1]

    def within(self, axis: str, value) -> bool:
        limit = self.limits.get(axis)
        value = np.asarray(value, dtype=float)
        return limit is None or bool(((value >= limit[0] - LIMIT_EPS) & (value <= limit[1] + LIMIT_EPS)).all())

    def tool_to_program(self, points: np.ndarray, a_deg: float, c_deg: float) -> np.ndarray:
        """Program X, Y, Z of tip positions given in the tool frame Rx(A) Rz(C) q (tool axis
        +Z, pivot at the origin), in this machine's output mode."""
        points = np.asarray(points, dtype=float)
        if not self.rotary:
            return points
        if self.output == "tcp":
            return points @ rotary_matrix(a_deg, c_deg)       # (Rx Rz)^T p, row-wise
        rx = rotary_matrix(a_deg, 0.0)
        return points + (self.offset - rx @ self.offset)

    def program_to_table(self, points: np.ndarray, a_deg: float, c_deg: float) -> np.ndarray:
        """The table-frame tip q (the fixture frame) of program X, Y, Z at table (A, C)."""
        points = np.asarray(points, dtype=float)
        if not self.rotary or self.output == "tcp":
            return points
        rx = rotary_matrix(a_deg, 0.0)
        return (points - (self.offset - rx @ self.offset)) @ rotary_matrix(a_deg, c_deg)

    def joints(self, program: np.ndarray, a_deg, c_deg) -> np.ndarray:
        """Machine X, Y, Z (work offset at the pivot added) of program points at (A, C): what the
        travel limits apply to."""
        program = np.asarray(program, dtype=float)
        if self.rotary and self.output == "tcp":
            a = np.broadcast_to(np.asarray(a_deg, float), program.shape[:1])
            c = np.broadcast_to(np.asarray(c_deg, float), program.shape[:1])
            out = np.empty_like(program)
            for (ai, ci), index in _groups(a, c):
                rx = rotary_matrix(ai, 0.0)
                out[index] = program[index] @ rotary_matrix(ai, ci).T + (self.offset - rx @ self.offset)
            program = out
        return program + self.rot_point

    def check_travel(self, program: np.ndarray, a_deg, c_deg, where: str) -> None:
        """InputError naming the first move outside the machine's X, Y or Z travel."""
        joints = self.joints(program, a_deg, c_deg)
        for k, axis in enumerate("xyz"):
            limit = self.limits.get(axis)
            if limit is None:
                continue
            bad = np.flatnonzero((joints[:, k] < limit[0] - LIMIT_EPS) | (joints[:, k] > limit[1] + LIMIT_EPS))
            if len(bad):
                value = joints[bad[0], k]
                raise InputError(f"a move needs machine {axis.upper()} {value:.3f} mm, outside the travel "
                                 f"{limit[0]:g} .. {limit[1]:g} mm of {self.name}", where,
                                 "clamp the part nearer the table's centre (move the work offset), or use a "
                                 "machine with more travel")


    def check_span(self, program: np.ndarray, a_deg, c_deg, where: str) -> None:
        """Without a pivot the work offset is the user's: the program's extent must fit the travel."""
        program = np.asarray(program, dtype=float)
        for k, axis in enumerate("xyz"):
            limit = self.limits.get(axis)
            if limit is None or not len(program):
                continue
            extent = float(program[:, k].max() - program[:, k].min())
            if extent > limit[1] - limit[0] + LIMIT_EPS:
                raise InputError(f"the program spans {extent:.1f} mm in {axis.upper()}, more than the "
                                 f"{limit[1] - limit[0]:g} mm travel of {self.name}", where,
                                 "use a machine with more travel, or split the part")


def _groups(a: np.ndarray, c: np.ndarray):
    keys = np.stack([a, c], axis=1)
    unique, inverse = np.unique(keys, axis=0, return_inverse=True)
    for k, (ai, ci) in enumerate(unique):
        yield (float(ai), float(ci)), np.flatnonzero(inverse.ravel() == k)


def _number(value, key: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"'{key}' must be a number, got {value!r}", source, f"write e.g. \"{key}\": 0")
    return float(value)


def parse_machine(data, source: str = "machine definition") -> MachineDefinition:
    """A MachineDefinition from a parsed JSON object; every problem named by its key."""
    if not isinstance(data, dict):
        raise InputError("a machine definition is a JSON object", source, f"start it with {{\"format\": \"{FORMAT}\"")
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise InputError(f"unknown key '{unknown[0]}'", source, "the keys are " + ", ".join(sorted(TOP_KEYS)))
    if data.get("format") != FORMAT:
        raise InputError(f"'format' must be \"{FORMAT}\", got {data.get('format')!r}", source,
                         f"write \"format\": \"{FORMAT}\"")
    for key in ("name", "kinematics", "post", "output"):
        if not isinstance(data.get(key), str) or not data[key].strip():
            raise InputError(f"'{key}' is missing", source, f"write \"{key}\": \"...\" (see resources/machines)")
    kinematics = data["kinematics"]
    if kinematics not in KINEMATICS.keys:
        raise InputError(f"unknown kinematics '{kinematics}'", source, "write " + " or ".join(KINEMATICS.keys))
    if data["post"] not in POSTS.keys:
        raise InputError(f"unknown post '{data['post']}'", source, "write one of FreeCAD's posts: " + ", ".join(POSTS.keys))
    if data["output"] not in OUTPUTS.keys:
        raise InputError(f"unknown output '{data['output']}'", source, "write \"tcp\" or \"machine\"")
    pivot = data.get("pivot", {})
    if not isinstance(pivot, dict) or sorted(set(pivot) - set(PIVOT_KEYS)):
        extra = sorted(set(pivot) - set(PIVOT_KEYS)) if isinstance(pivot, dict) else ["(not an object)"]
        raise InputError(f"unknown pivot key '{extra[0]}'", source, "the pivot keys are " + ", ".join(PIVOT_KEYS))
    pivot = {k: _number(pivot.get(k, 0.0), f"pivot.{k}", source) for k in PIVOT_KEYS}
    limits = data.get("limits", {})
    if not isinstance(limits, dict) or sorted(set(limits) - set(AXES)):
        extra = sorted(set(limits) - set(AXES)) if isinstance(limits, dict) else ["(not an object)"]
        raise InputError(f"unknown limits key '{extra[0]}'", source, "the limit keys are " + ", ".join(AXES))
    parsed = {}
    for axis in AXES:
        value = limits.get(axis)
        if value is None:
            parsed[axis] = None
            continue
        if not isinstance(value, list) or len(value) != 2:
            raise InputError(f"'limits.{axis}' must be [min, max] or null", source, f"write \"{axis}\": [-100, 100]")
        low, high = (_number(v, f"limits.{axis}", source) for v in value)
        if low > high:
            raise InputError(f"'limits.{axis}' has min {low:g} above max {high:g}", source, "swap them")
        parsed[axis] = (low, high)
    if kinematics != "xyzac-trt" and any(parsed[k] is not None for k in ("a", "c")):
        raise InputError(f"a {kinematics} machine has no A or C axis to limit", source,
                         "drop limits.a and limits.c (or set them to null)")
    # Missing: the top of the Z travel (0 without limits); null: the controller has no G53.
    safe_z = data.get("safe_z", parsed["z"][1] if parsed["z"] is not None else 0.0)
    safe_z = None if safe_z is None else _number(safe_z, "safe_z", source)
    if safe_z is not None and parsed["z"] is not None and not parsed["z"][0] <= safe_z <= parsed["z"][1]:
        raise InputError(f"'safe_z' {safe_z:g} lies outside the Z travel {parsed['z'][0]:g} .. {parsed['z'][1]:g}",
                         source, "give a machine Z inside the travel, near its top")
    feeds = data.get("feeds", {})
    if not isinstance(feeds, dict) or sorted(set(feeds) - set(FEED_KEYS)):
        extra = sorted(set(feeds) - set(FEED_KEYS)) if isinstance(feeds, dict) else ["(not an object)"]
        raise InputError(f"unknown feeds key '{extra[0]}'", source, "the feed keys are " + ", ".join(FEED_KEYS))
    feeds = {k: _number(v, f"feeds.{k}", source) for k, v in feeds.items()}
    for key, value in feeds.items():
        if value <= 0:
            raise InputError(f"'feeds.{key}' must be positive, got {value:g}", source, "give mm/min (acceleration mm/s^2)")
    return MachineDefinition(data["name"], kinematics, data["post"], data["output"], pivot, parsed, safe_z, feeds)


def load_machine(path: str) -> MachineDefinition:
    """The definition in a JSON file."""
    try:
        with open(path) as handle:
            data = json.load(handle)
    except OSError as exc:
        raise InputError(f"cannot read the machine definition: {exc.strerror}", path, "check the path") from None
    except ValueError as exc:
        raise InputError(f"the machine definition is not valid JSON ({exc})", path, "fix the JSON") from None
    return parse_machine(data, path)


def machine_names(folders) -> list:
    """The names of the definitions (NAME.json) in `folders`."""
    return sorted(os.path.splitext(f)[0] for folder in folders if os.path.isdir(folder)
                  for f in os.listdir(folder) if f.endswith(".json"))


def find_machine(name: str, folders) -> MachineDefinition:
    """A definition by file path, or by the name of a shipped one (a NAME.json in `folders`)."""
    if os.path.isfile(name):
        return load_machine(name)
    for folder in folders:
        path = os.path.join(folder, f"{name}.json")
        if os.path.isfile(path):
            return load_machine(path)
    raise InputError(f"no machine '{name}'", None,
                     "give a definition file, or one of: " + ", ".join(machine_names(folders)))


def default_machine(kinematics: str, post: str) -> MachineDefinition:
    """The machine --kinematics and --post stand for: pivot at the work origin, output in machine
    coordinates, no travel limits, the G53 retract to machine Z 0 (the top, where LinuxCNC and
    grbl machines home)."""
    kinematics, post = KINEMATICS.key(kinematics), POSTS.key(post)
    limits = dict.fromkeys(AXES)
    return MachineDefinition(f"generic {kinematics}, pivot at the work origin", kinematics, post, "machine",
                             dict.fromkeys(PIVOT_KEYS, 0.0), limits, 0.0, {})
