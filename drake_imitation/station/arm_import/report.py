"""What `import_arm` changed: each mesh, each derived pair, and the
one-line summary the CLI prints."""

import dataclasses
from collections import Counter

#: The report written beside the copy.
REPORT_FILE = "import_report.json"


@dataclasses.dataclass(frozen=True)
class MeshChange:
    """One mesh of the model, and what the copy names instead.

    Attributes:
        role: "visual" or "collision".
        source: The filename as the model wrote it.
        source_path: The file it names.
        output: The file the copy names: relative to the copy, or absolute
            when the mesh is referenced where it is.
        action: "converted" (to OBJ), "copied" (Drake loads it; copied
            with the files it names) or "referenced" (Drake loads it, but
            it names files outside its folder: the copy names the
            original).
        faces_in: Triangles of the original (converted meshes only).
        faces_out: Triangles written (converted meshes only).
        bytes_in: Size of the original file.
        bytes_out: Size of what was written (the .mtl included).
        uses: How many of the model's elements name it in this role (by
            this filename or another).
        note: How close the conversion is, or why it was needed.
    """

    role: str
    source: str
    source_path: str
    output: str
    action: str
    faces_in: int | None
    faces_out: int | None
    bytes_in: int
    bytes_out: int
    uses: int
    note: str


@dataclasses.dataclass(frozen=True)
class DisabledPair:
    """An SRDF `disable_collisions` pair, and MoveIt's reason for it:
    "Adjacent" (in the kinematic chain), "Always" or "Never" (in
    collision in every or in none of the sampled configurations)."""

    link1: str
    link2: str
    reason: str


@dataclasses.dataclass
class ImportReport:
    """What `import_arm` wrote and changed.

    Attributes:
        source: The model file imported.
        model: The Drake-ready copy.
        out_dir: The folder holding it.
        format: "URDF" or "SDFormat".
        meshes: Every mesh, once per role, in the order the model names
            them.
        paths_rewritten: Mesh elements whose filename the copy changed.
        missing_actuators: Joints without an actuator (a URDF makes them
            only from `<transmission>`s): the station adds them.
        world_weld: The model's joint that welds its base to the world, or
            None when the base floats (the station welds it).
        floating_bases: The bodies without a parent, when it floats.
        srdf: The SRDF written beside the copy, or None.
        srdf_source: The SRDF it was copied from; None when derived.
        derived_pairs: The pairs derived (empty when an SRDF was copied).
        samples: The random configurations checked to derive them.
        convert_s: Seconds spent converting and copying meshes.
        derive_s: Seconds spent deriving the pairs.
        total_s: Seconds in all.
    """

    source: str
    model: str
    out_dir: str
    format: str
    meshes: list[MeshChange]
    paths_rewritten: int
    missing_actuators: list[str]
    world_weld: str | None
    floating_bases: list[str]
    srdf: str | None
    srdf_source: str | None
    derived_pairs: list[DisabledPair]
    samples: int
    convert_s: float = 0.0
    derive_s: float = 0.0
    total_s: float = 0.0

    def by_action(self, action):
        """The meshes `converted`, `copied` or `referenced`."""
        return [m for m in self.meshes if m.action == action]

    def summary(self) -> str:
        """One line: what the copy changed, and where it is."""
        converted = self.by_action("converted")
        parts = [
            f"{len(converted)} meshes converted to OBJ "
            f"({_megabytes(converted, 'bytes_in')} -> "
            f"{_megabytes(converted, 'bytes_out')})",
        ]
        for action in ("copied", "referenced"):
            if self.by_action(action):
                parts.append(f"{len(self.by_action(action))} {action}")
        parts.append(f"{self.paths_rewritten} mesh paths rewritten")
        missing = self.missing_actuators
        parts.append(
            f"{len(missing)} joints without an actuator (the station adds "
            f"them: {', '.join(missing)})"
            if missing
            else "every joint has an actuator"
        )
        if self.world_weld:
            parts.append(f"base welded to the world by {self.world_weld!r}")
        elif self.floating_bases:
            parts.append(
                f"base floats ({', '.join(self.floating_bases)}: the "
                f"station welds it)"
            )
        if self.srdf_source:
            parts.append(f"SRDF copied from {self.srdf_source}")
        elif self.srdf:
            reasons = Counter(p.reason for p in self.derived_pairs)
            counts = ", ".join(
                f"{reasons[r]} {r}" for r in ("Adjacent", "Always", "Never")
            )
            parts.append(
                f"SRDF derived: {len(self.derived_pairs)} pairs ({counts}; "
                f"{self.samples} random poses, {self.derive_s:.2f} s)"
            )
        else:
            parts.append("no SRDF")
        return (
            f"{self.source} -> {self.model}: {'; '.join(parts)} "
            f"({self.total_s:.1f} s)"
        )

    def to_dict(self):
        """The report as plain JSON values, without the timings (so that
        importing the same model twice writes the same file)."""
        values = dataclasses.asdict(self)
        for key in ("convert_s", "derive_s", "total_s"):
            del values[key]
        return values


def _megabytes(meshes, key):
    return f"{sum(getattr(m, key) for m in meshes) / 1e6:.2f} MB"
