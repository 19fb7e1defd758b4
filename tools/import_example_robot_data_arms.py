#!/usr/bin/env python3
"""Makes the Drake-ready arm models under models/ from example-robot-data.

Regenerates `models/ur5/`, `models/xarm7/` and `models/so101/` from the
robot descriptions of the PyPI package `example-robot-data` (installed in
the same environment), so that where these files came from, and what was
changed in them, can be checked and redone:

    pip install -e '.[arms]'
    python tools/import_example_robot_data_arms.py

For each arm the script:

* copies the URDF, changing only its mesh filenames (to paths relative to
  the URDF, so Drake resolves them offline with any package map) and adding
  one comment that says so;
* converts each mesh to what Drake 1.51 can load with a SceneGraph
  (Drake refuses .stl and .dae there), with `import-arm`'s own converters
  (`drake_imitation.station.arm_import.meshes`) at this script's per-arm
  settings:
  - visual meshes: simplified (vertex clustering on a sub-millimetre grid,
    then quadric edge collapse) to as few faces as keep them within
    VISUAL_TOLERANCE of the original, written as .obj with vertex normals
    (Drake requires them for visuals) and, where the original (COLLADA) has
    colours, a .mtl with one material per colour;
  - collision meshes: the convex hull of the original mesh, simplified to
    within HULL_TOLERANCE (inside the exact hull) and written as .obj.
    Drake uses the convex hull of a mesh for point contact and signed
    distance anyway, so this is what it would compute from the full mesh,
    at a fraction of the size;
* copies the SRDF where the package ships one (its `disable_collisions`
  pairs are not applied by Drake's parser; the project applies them), and
  where it ships none (the SO-101) derives one with `import-arm` (seed 0,
  1000 random configurations);
* copies the package's LICENSE and writes SOURCE.md (package version,
  original paths, each robot's licence, what was changed).

URDF `<transmission>` elements are left as they are (none are added).

The output depends only on the package's files and on the versions of
trimesh, fast_simplification, pycollada, numpy and scipy, which SOURCE.md
records: with the same versions, running the script again writes the same
bytes. The arm folders are deleted and written anew on each run.
"""

import argparse
import dataclasses
import importlib.metadata
import re
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from drake_imitation.station.arm_import import import_arm
from drake_imitation.station.arm_import.meshes import (
    HULL_TOLERANCE,
    VISUAL_TOLERANCE,
    convert_collision_mesh,
    convert_visual_mesh,
)

#: The package version these folders were made from; another version may
#: change the models, so the script stops unless --any-version is given.
EXPECTED_VERSION = "6.0.0"

#: The URI prefix that the package's URDFs use for their meshes.
PACKAGE_URI = "package://example-robot-data/robots/"

#: Where the package's robot folders are, inside its installed files.
ROBOTS_IN_DIST = "cmeel.prefix/share/example-robot-data/robots"

#: Default output folder: models/ at the root of this repository.
MODELS_DIR = Path(__file__).resolve().parent.parent / "models"


@dataclasses.dataclass(frozen=True)
class Arm:
    """One arm to import, and how hard to simplify its meshes."""

    folder: str  # output folder under models/
    title: str  # for SOURCE.md
    description: str  # the robot's folder in the package
    urdf: str  # path inside `description`
    srdf: str | None  # path inside `description`, or None if none ships
    # Visual meshes are first simplified to this fraction of their faces
    # (but not fewer than `visual_min_faces`), then to more faces as long
    # as they deviate by more than VISUAL_TOLERANCE.
    visual_keep: float
    # Grid cell (m) of the vertex clustering done before decimation.
    visual_cell: float
    visual_min_faces: int = 300


ARMS = (
    Arm(
        folder="ur5",
        title="Universal Robots UR5 (6-DoF)",
        description="ur_description",
        urdf="urdf/ur5_robot.urdf",
        srdf="srdf/ur5.srdf",
        visual_keep=0.12,
        visual_cell=0.001,
    ),
    Arm(
        folder="xarm7",
        title="UFactory xArm7 (7-DoF)",
        description="xarm_description",
        urdf="urdf/xarm7.urdf",
        srdf="srdf/xarm7.srdf",
        visual_keep=0.30,
        visual_cell=0.001,
    ),
    Arm(
        folder="so101",
        title="TheRobotStudio SO-101 (5-DoF arm + gripper)",
        description="so_arm_description",
        urdf="urdf/so101.urdf",
        srdf=None,  # the package ships no SRDF for the SO-101
        visual_keep=0.06,
        visual_cell=0.0005,  # a small arm: a finer grid
    ),
)


# --------------------------------------------------------------------------
# The installed package
# --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Package:
    version: str
    robots_dir: Path
    license_file: Path


def find_package():
    """Locates the installed example-robot-data and its LICENSE file."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        sys.exit(
            "example-robot-data is not installed: "
            "pip install example-robot-data"
        )
    robots_dir = Path(dist.locate_file(ROBOTS_IN_DIST))
    if not robots_dir.is_dir():
        sys.exit(f"example-robot-data {dist.version}: no {ROBOTS_IN_DIST}")
    licenses = [
        f
        for f in dist.files or ()
        if f.name == "LICENSE" and ".dist-info" in str(f)
    ]
    if len(licenses) != 1:
        sys.exit(
            f"example-robot-data {dist.version}: expected one LICENSE "
            f"in its .dist-info, found {len(licenses)}"
        )
    return Package(
        version=dist.version,
        robots_dir=robots_dir,
        license_file=Path(dist.locate_file(licenses[0])),
    )


def tool_versions():
    """The versions of the libraries that shape the converted meshes."""
    names = ("trimesh", "fast_simplification", "pycollada", "numpy", "scipy")
    return {name: importlib.metadata.version(name) for name in names}


def readme_license(readme):
    """The value of the `license:` line of a robot's README.md."""
    for line in readme.read_text().splitlines():
        if line.strip().lower().startswith("license:"):
            return line.split(":", 1)[1].strip()
    sys.exit(f"{readme}: no 'license:' line")


def package_path(uri, package):
    """The file that a package://example-robot-data/robots/... URI names."""
    if not uri.startswith(PACKAGE_URI):
        sys.exit(f"unexpected mesh URI {uri!r}")
    path = package.robots_dir / uri[len(PACKAGE_URI) :]
    if not path.is_file():
        sys.exit(f"mesh {uri!r} not found at {path}")
    return path


# --------------------------------------------------------------------------
# One arm
# --------------------------------------------------------------------------

#: A <visual> or <collision> element of a URDF, as text.
GEOMETRY_BLOCK = re.compile(r"<(visual|collision)\b.*?</\1\s*>", re.DOTALL)
#: The filename attribute of a <mesh> element.
MESH_FILENAME = re.compile(r'(<mesh\b[^>]*?\bfilename\s*=\s*)"([^"]*)"')


class ArmImport:
    """Converts one arm's meshes and writes its folder."""

    def __init__(self, arm, package, out_dir):
        self.arm = arm
        self.package = package
        self.out_dir = out_dir
        self.source_dir = package.robots_dir / arm.description
        # (role, source path) -> relative path of the converted file, so a
        # mesh used by several elements is converted once.
        self.converted = {}
        # Rows for SOURCE.md.
        self.mesh_rows = []

    def header(self, source):
        """The comment at the top of each converted mesh."""
        return (
            f"Converted by tools/import_example_robot_data_arms.py from "
            f"example-robot-data {self.package.version} "
            f"robots/{source.relative_to(self.package.robots_dir)}"
        )

    def convert(self, role, source):
        """The relative path of the converted mesh for a role."""
        key = (role, source)
        if key in self.converted:
            return self.converted[key]
        stem = source.stem
        if role == "visual":
            relative = f"meshes/visual/{stem}.obj"
            conversion = convert_visual_mesh(
                source,
                self.out_dir / relative,
                header=self.header(source),
                keep=self.arm.visual_keep,
                cell=self.arm.visual_cell,
                min_faces=self.arm.visual_min_faces,
            )
        else:
            relative = f"meshes/collision/{stem}_hull.obj"
            conversion = convert_collision_mesh(
                source, self.out_dir / relative, header=self.header(source)
            )
        self.mesh_rows.append(
            (
                relative,
                source.relative_to(self.package.robots_dir),
                conversion.faces_in,
                conversion.faces_out,
                (self.out_dir / relative).stat().st_size,
                conversion.note,
            )
        )
        self.converted[key] = relative
        return relative

    def rewrite_urdf(self, text, source_name):
        """The URDF text with each mesh filename replaced by its converted
        file, and a comment saying what was changed. Nothing else changes.
        """

        def geometry_block(block):
            role = block.group(1)

            def mesh(match):
                source = package_path(match.group(2), self.package)
                return f'{match.group(1)}"{self.convert(role, source)}"'

            return MESH_FILENAME.sub(mesh, block.group(0))

        rewritten = GEOMETRY_BLOCK.sub(geometry_block, text)
        comment = (
            f"<!-- Modified copy of example-robot-data "
            f"{self.package.version} robots/{self.arm.description}/"
            f"{source_name}, made by tools/import_example_robot_data_arms.py"
            f": only the mesh filenames were changed, to the converted .obj "
            f"files beside this file (visual meshes decimated, collision "
            f"meshes replaced by their convex hulls). See SOURCE.md. -->\n"
        )
        if rewritten.startswith("<?xml"):
            end = rewritten.index("?>") + 2
            return (
                rewritten[:end] + "\n" + comment + rewritten[end:].lstrip("\n")
            )
        return comment + rewritten

    def check_urdf(self, urdf_path):
        """Every mesh of the written URDF names a converted file."""
        root = ET.parse(urdf_path).getroot()
        for mesh in root.iter("mesh"):
            filename = mesh.get("filename")
            if (
                filename.startswith("package://")
                or not (urdf_path.parent / filename).is_file()
            ):
                sys.exit(f"{urdf_path}: mesh {filename!r} not converted")

    def run(self):
        arm = self.arm
        (self.out_dir / "meshes" / "visual").mkdir(parents=True)
        (self.out_dir / "meshes" / "collision").mkdir(parents=True)

        urdf_source = self.source_dir / arm.urdf
        urdf_path = self.out_dir / urdf_source.name
        urdf_path.write_text(
            self.rewrite_urdf(urdf_source.read_text(), arm.urdf)
        )
        self.check_urdf(urdf_path)

        if arm.srdf is not None:
            shutil.copyfile(
                self.source_dir / arm.srdf, self.out_dir / Path(arm.srdf).name
            )
        else:
            self.derive_srdf(urdf_path)
        shutil.copyfile(self.package.license_file, self.out_dir / "LICENSE")
        self.write_source_md(urdf_path.name)
        return self.mesh_rows

    def derive_srdf(self, urdf_path):
        """The SRDF the package does not ship, derived by `import-arm`
        (its default seed and samples) from the written URDF."""
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "copy"
            import_arm(urdf_path, out)
            name = f"{urdf_path.stem}.srdf"
            shutil.copyfile(out / name, self.out_dir / name)

    def write_source_md(self, urdf_name):
        arm, package = self.arm, self.package
        readme = self.source_dir / "README.md"
        upstream = next(
            (
                line.split(":", 1)[1].strip()
                for line in readme.read_text().splitlines()
                if line.lower().startswith("upstream:")
            ),
            "unknown",
        )
        versions = ", ".join(f"{k} {v}" for k, v in tool_versions().items())
        srdf_line = (
            f"- `{Path(arm.srdf).name}`: copied unchanged from "
            f"`{arm.description}/{arm.srdf}`."
            if arm.srdf
            else "- No SRDF: the package ships none for this robot."
        )
        lines = [
            f"# {arm.title}: source",
            "",
            f"Made by `tools/import_example_robot_data_arms.py` from the PyPI "
            f"package **example-robot-data {package.version}** "
            f"(<https://pypi.org/project/example-robot-data/>; upstream "
            f"of that package: <https://github.com/gepetto/"
            f"example-robot-data>). Do not edit by hand: run the script.",
            "",
            "## Licence",
            "",
            f"- The robot's README in the package, "
            f"`robots/{arm.description}/README.md`, says "
            f"`license: {readme_license(readme)}` (upstream: {upstream}).",
            "- `LICENSE` here is the package's own licence file (its "
            "`.dist-info/licenses/LICENSE`), copied unchanged; the robot "
            "folder in the package has no LICENSE file of its own.",
            "",
            "## Files and their originals (paths inside the package's "
            "`cmeel.prefix/share/example-robot-data/robots/`)",
            "",
            f"- `{urdf_name}`: from `{arm.description}/{arm.urdf}`. Changed: "
            f"only the `<mesh filename>` attributes (now paths relative to "
            f"the URDF, naming the converted meshes below) and one comment "
            f"added at the top. Joints, limits, inertias, materials and "
            f"`<transmission>` elements are as in the original.",
            srdf_line,
            "- `meshes/visual/*.obj` (and `.mtl`): the visual meshes, "
            "converted to OBJ and simplified (vertex clustering on a "
            f"{arm.visual_cell * 1000:g} mm grid, then quadric edge collapse "
            f"to {arm.visual_keep:.0%} of the faces or, where that deviates "
            f"by more than {VISUAL_TOLERANCE:.1%} of the mesh's size, to "
            "as many more as keep it within that), with vertex normals "
            "(split at creases sharper than 30 degrees); the colours of "
            "COLLADA (.dae) originals kept as one material each in a .mtl. "
            "The deviation is the 95th percentile of the distances between "
            "points sampled on the original and on the simplified surface, "
            "both ways.",
            "- `meshes/collision/*_hull.obj`: the convex hull of each "
            "collision mesh (what Drake uses for point contact and distance "
            "queries of a mesh anyway), simplified: a subset of its "
            "vertices whose hull lies inside it and within "
            f"{HULL_TOLERANCE * 1000:g} mm of it.",
            "",
            "| file | original | faces (original) | faces | bytes | note |",
            "| --- | --- | ---: | ---: | ---: | --- |",
        ]
        for relative, source, faces_in, faces_out, size, note in sorted(
            self.mesh_rows
        ):
            lines.append(
                f"| `{relative}` | `{source}` | {faces_in} | "
                f"{faces_out} | {size} | {note} |"
            )
        lines += ["", f"Converted with {versions}.", ""]
        if not arm.srdf:
            stem = Path(arm.urdf).stem
            lines += [
                f"## {stem}.srdf (derived here)",
                "",
                f"The package ships no SRDF for this robot. `{stem}.srdf` was "
                f"derived by `drake-imitation import-arm` from `{urdf_name}` "
                "(seed 0, 1000 random configurations within the joint "
                "limits), as MoveIt's setup assistant derives one: links "
                "adjacent in the kinematic chain, and links in collision in "
                'all ("Always") or none ("Never") of the samples. It is a '
                "sampling result, not the manufacturer's.",
                "",
            ]
        (self.out_dir / "SOURCE.md").write_text("\n".join(lines))


# --------------------------------------------------------------------------


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--models-dir",
        type=Path,
        default=MODELS_DIR,
        help="output folder (default: %(default)s)",
    )
    parser.add_argument(
        "--any-version",
        action="store_true",
        help=f"run with a package version other than {EXPECTED_VERSION}",
    )
    args = parser.parse_args(argv)

    package = find_package()
    if package.version != EXPECTED_VERSION and not args.any_version:
        sys.exit(
            f"example-robot-data {package.version} is installed; these "
            f"models are made from {EXPECTED_VERSION} (pass "
            f"--any-version to use it anyway)"
        )

    total = 0
    for arm in ARMS:
        out_dir = args.models_dir / arm.folder
        if out_dir.exists():
            shutil.rmtree(out_dir)
        rows = ArmImport(arm, package, out_dir).run()
        size = sum(f.stat().st_size for f in (out_dir / "meshes").rglob("*"))
        total += size
        print(f"{arm.folder}: {len(rows)} meshes, {size / 1e6:.2f} MB")
    print(f"total: {total / 1e6:.2f} MB of meshes (.obj and .mtl)")


if __name__ == "__main__":
    main()
