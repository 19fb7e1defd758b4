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
"""

from drake_imitation.station.arm_import.importer import import_arm
from drake_imitation.station.arm_import.meshes import (
    convert_collision_mesh,
    convert_visual_mesh,
)
from drake_imitation.station.arm_import.report import (
    DisabledPair,
    ImportReport,
    MeshChange,
)

__all__ = [
    "Conversion",
    "DisabledPair",
    "ImportReport",
    "MeshChange",
    "convert_collision_mesh",
    "convert_visual_mesh",
    "import_arm",
]
