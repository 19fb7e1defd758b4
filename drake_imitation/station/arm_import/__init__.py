"""Robot descriptions as the ecosystem ships them, made Drake-ready.

A robot description (URDF or SDFormat) names its meshes by `package://`
URIs and ships them as STL or COLLADA, which Drake 1.51 does not load with
a SceneGraph (it loads .obj, .gltf and .vtk). `import_arm` writes a copy
that Drake loads with an empty package map:

- every mesh Drake cannot load is converted to OBJ with trimesh: a visual
  mesh simplified to within a tolerance of the original, with vertex
  normals (Drake's renderers need them) and the colours of a COLLADA file;
  a collision mesh as its convex hull (what Drake uses for point contact
  and signed distance of a mesh anyway);
- every mesh Drake loads is copied, with the files it names;
- the model's mesh filenames are rewritten to these files, relative to
  the copy; nothing else in the model changes (one comment is added);
- the model's SRDF, when one ships beside it, is copied. Without one, the
  collision pairs a simulation never needs are derived as MoveIt's setup
  assistant does: links adjacent in the kinematic chain, and links that
  are in collision in every one, or in none, of many random
  configurations.

`import_arm` returns an `ImportReport` that says what it changed, and
writes it beside the copy (`import_report.json`). `convert_visual_mesh`
and `convert_collision_mesh` are the conversion of
tools/import_example_robot_data_arms.py, with its settings as arguments.

The names below load on first use: a scenario load imports `cache` (to
find an arm's Drake-ready copy) and needs the importer only for an arm
not imported yet.
"""

import importlib

_MODULE_OF = {
    "import_arm": "drake_imitation.station.arm_import.importer",
    "Conversion": "drake_imitation.station.arm_import.meshes",
    "convert_collision_mesh": "drake_imitation.station.arm_import.meshes",
    "convert_visual_mesh": "drake_imitation.station.arm_import.meshes",
    "DisabledPair": "drake_imitation.station.arm_import.report",
    "ImportReport": "drake_imitation.station.arm_import.report",
    "MeshChange": "drake_imitation.station.arm_import.report",
}


def __getattr__(name):
    if name in _MODULE_OF:
        value = getattr(importlib.import_module(_MODULE_OF[name]), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(
        f"module 'drake_imitation.station.arm_import' has no attribute {name!r}"
    )


def __dir__():
    return sorted([*globals(), *_MODULE_OF])


__all__ = sorted(_MODULE_OF)
