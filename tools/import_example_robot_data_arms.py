#!/usr/bin/env python3
"""Makes the Drake-ready arm models under models/ from example-robot-data.

Regenerates `models/ur5/`, `models/xarm7/` and `models/so101/` from the
robot descriptions of the PyPI package `example-robot-data` (installed in
the same environment), so that where these files came from, and what was
changed in them, can be checked and redone:

    pip install example-robot-data==6.0.0 trimesh pycollada fast_simplification
    python tools/import_example_robot_data_arms.py

For each arm the script:

* copies the URDF, changing only its mesh filenames (to paths relative to
  the URDF, so Drake resolves them offline with any package map) and adding
  one comment that says so;
* converts each mesh to what Drake 1.51 can load with a SceneGraph
  (Drake refuses .stl and .dae there):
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
  pairs are not applied by Drake's parser; the project applies them);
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
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree

#: The package version these folders were made from; another version may
#: change the models, so the script stops unless --any-version is given.
EXPECTED_VERSION = "6.0.0"

#: The URI prefix that the package's URDFs use for their meshes.
PACKAGE_URI = "package://example-robot-data/robots/"

#: Where the package's robot folders are, inside its installed files.
ROBOTS_IN_DIST = "cmeel.prefix/share/example-robot-data/robots"

#: Default output folder: models/ at the root of this repository.
MODELS_DIR = Path(__file__).resolve().parent.parent / "models"

#: Faces meeting at more than this angle are shaded as a crease (their
#: vertices are split so each side gets its own normal).
CREASE_ANGLE = np.radians(30.0)

#: Decimal places written for vertex coordinates (metres: 1 micrometre)
#: and for unit normals.
COORD_DECIMALS = 6
NORMAL_DECIMALS = 3

#: Aggressiveness of fast_simplification's quadric decimation (0 to 10;
#: its default, 7, leaves errors of several millimetres on the SO-101's
#: meshes, 3 keeps them near 0.3 mm at the same face count).
DECIMATION_AGGRESSION = 3

#: How far a simplified visual mesh may deviate from the original (see
#: `deviation`), as a fraction of the original's bounding-box diagonal.
VISUAL_TOLERANCE = 0.005

#: A simplified visual mesh that deviates more is made again with this
#: many times more faces.
FACES_GROWTH = 1.5

#: Points sampled on each surface to measure a deviation.
DEVIATION_SAMPLES = 200_000

#: How far (m) a simplified collision hull may lie inside the exact one.
HULL_TOLERANCE = 0.0005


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
# Meshes
# --------------------------------------------------------------------------


@dataclasses.dataclass
class Part:
    """A triangle mesh with one colour (RGBA in [0, 1], or None)."""

    mesh: trimesh.Trimesh
    rgba: tuple | None = None


def plain_mesh(vertices, faces):
    """A bare mesh (no colours, no texture coordinates) with its coincident
    vertices merged, so decimation sees one connected surface."""
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    return mesh


def load_parts(path):
    """Loads a mesh file as parts of one colour each, and the number of
    triangles in the file.

    An STL has no colour: it is one part. A COLLADA (.dae) file is a scene
    of coloured meshes: they are placed by the scene's transforms and
    merged by colour.
    """
    if path.suffix.lower() != ".dae":
        mesh = trimesh.load(path, force="mesh")
        return [Part(plain_mesh(mesh.vertices, mesh.faces))], len(mesh.faces)
    by_colour = {}
    geometries = trimesh.load(path, force="scene").dump()
    for geometry in geometries:
        material = getattr(geometry.visual, "material", None)
        colour = None
        if material is not None:
            colour = tuple(int(c) for c in material.main_color)
        by_colour.setdefault(colour, []).append(geometry)
    parts = []
    for colour in sorted(by_colour, key=lambda c: (c is None, c or ())):
        merged = trimesh.util.concatenate(by_colour[colour])
        rgba = None if colour is None else tuple(c / 255 for c in colour)
        parts.append(Part(plain_mesh(merged.vertices, merged.faces), rgba))
    return parts, sum(len(g.faces) for g in geometries)


def cluster_vertices(mesh, cell):
    """Merges the vertices in each cell of a grid of size `cell` (m) into
    their mean, dropping the faces that collapse.

    CAD exports are full of sliver triangles (long and thin, fanning out
    from holes and fillets) that quadric decimation refuses to collapse, as
    each collapse would make a degenerate face: on the SO-101 it stalls at
    a third of the faces. Clustering first removes them and moves no vertex
    by more than the cell's diagonal.
    """
    cells = np.floor(mesh.vertices / cell).astype(np.int64)
    _, index = np.unique(cells, axis=0, return_inverse=True)
    index = index.ravel()
    counts = np.bincount(index)
    means = np.zeros((len(counts), 3))
    np.add.at(means, index, mesh.vertices)
    means /= counts[:, None]
    faces = index[mesh.faces]
    # Drop faces that collapsed to an edge or a point, and duplicates (two
    # faces on the same three vertices, of either winding).
    keep = (
        (faces[:, 0] != faces[:, 1])
        & (faces[:, 1] != faces[:, 2])
        & (faces[:, 2] != faces[:, 0])
    )
    faces = faces[keep]
    _, first = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
    return plain_mesh(means, faces[np.sort(first)])


def deviation(a, b, samples=DEVIATION_SAMPLES):
    """How far apart two surfaces are (m): the 95th percentile of the
    distances from points sampled on each surface to the nearest point
    sampled on the other. It counts filled holes and lost edges alike, and
    includes the sampling's spacing (well under a millimetre here)."""
    points_a = trimesh.sample.sample_surface(a, samples, seed=1)[0]
    points_b = trimesh.sample.sample_surface(b, samples, seed=2)[0]
    a_to_b = cKDTree(points_b).query(points_a)[0]
    b_to_a = cKDTree(points_a).query(points_b)[0]
    return float(np.percentile(np.concatenate([a_to_b, b_to_a]), 95))


def decimate(mesh, keep, cell, min_faces, tolerance):
    """Simplifies a mesh to within `tolerance` (m, see `deviation`).

    Clusters the vertices on a grid of size `cell`, then collapses edges
    (quadric decimation) down to `keep` of the faces, but not fewer than
    `min_faces`; while the result deviates by more than `tolerance`, does
    so again with FACES_GROWTH times more faces. Returns the mesh (the
    original if nothing fewer will do) and its deviation.
    """
    clustered = cluster_vertices(mesh, cell)
    target = max(min_faces, round(keep * len(mesh.faces)))
    while target < len(mesh.faces):
        simple = clustered
        if target < len(clustered.faces):
            simple = clustered.simplify_quadric_decimation(
                face_count=target, aggression=DECIMATION_AGGRESSION
            )
            simple = plain_mesh(simple.vertices, simple.faces)
        error = deviation(mesh, simple)
        if error <= tolerance:
            return simple, error
        target = round(target * FACES_GROWTH)
    return mesh, 0.0


def simplified_hull(mesh, tolerance=HULL_TOLERANCE):
    """The convex hull of `mesh`, simplified to within `tolerance` (m).

    Takes a subset of the exact hull's vertices, adding the one farthest
    outside the current hull until none is farther than `tolerance`: the
    result is convex, lies inside the exact hull, and its surface is within
    `tolerance` of it. Returns the hull and that largest distance (m).
    """
    points = mesh.convex_hull.vertices
    # Start from the points extreme along the axes and the diagonals.
    directions = np.array(
        [
            [1, 0, 0],
            [0, 1, 0],
            [0, 0, 1],
            [1, 1, 1],
            [1, 1, -1],
            [1, -1, 1],
            [-1, 1, 1],
        ],
        float,
    )
    projections = points @ directions.T
    chosen = sorted(
        set(projections.argmax(axis=0)) | set(projections.argmin(axis=0))
    )
    while True:
        hull = trimesh.convex.convex_hull(points[chosen])
        normals = hull.face_normals
        offsets = np.einsum("ij,ij->i", normals, hull.triangles[:, 0])
        outside = (points @ normals.T - offsets).max(axis=1)
        farthest = int(outside.argmax())
        # (A chosen point can only be "outside" by rounding error.)
        if outside[farthest] <= tolerance or farthest in chosen:
            return hull, max(0.0, float(outside[farthest]))
        chosen.append(farthest)


def number(x, decimals):
    """`x` in plain decimal notation, without trailing zeros."""
    text = f"{x:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def write_visual_obj(path, parts, header):
    """Writes coloured parts as one .obj with vertex normals.

    Faces meeting at a sharp angle get their own vertices so that edges
    render crisp. Parts with a colour get a material each, in a .mtl
    beside the .obj; without colours no .mtl is written, so the URDF's
    `<material>` applies.
    """
    lines = [f"# {header}"]
    coloured = [p for p in parts if p.rgba is not None]
    mtl = path.with_suffix(".mtl")
    if coloured:
        lines.append(f"mtllib {mtl.name}")
        mtl_lines = [f"# {header}"]
        for i, part in enumerate(coloured):
            r, g, b, a = (number(c, 4) for c in part.rgba)
            mtl_lines += [f"newmtl material_{i}", f"Kd {r} {g} {b}", f"d {a}"]
        mtl.write_text("\n".join(mtl_lines) + "\n")
    offset = 0
    material = 0
    for part in parts:
        shaded = trimesh.graph.smooth_shade(
            part.mesh, angle=CREASE_ANGLE, facet_minarea=None
        )
        normals = shaded.vertex_normals
        lines += [
            f"v {' '.join(number(c, COORD_DECIMALS) for c in v)}"
            for v in shaded.vertices
        ]
        lines += [
            f"vn {' '.join(number(c, NORMAL_DECIMALS) for c in n)}"
            for n in normals
        ]
        if part.rgba is not None:
            lines.append(f"usemtl material_{material}")
            material += 1
        faces = shaded.faces + 1 + offset
        lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in faces]
        offset += len(shaded.vertices)
    path.write_text("\n".join(lines) + "\n")


def write_hull_obj(path, hull, header):
    """Writes a convex hull as a bare .obj (vertices and faces)."""
    lines = [f"# {header}"]
    lines += [
        f"v {' '.join(number(c, COORD_DECIMALS) for c in v)}"
        for v in hull.vertices
    ]
    lines += [f"f {a} {b} {c}" for a, b, c in hull.faces + 1]
    path.write_text("\n".join(lines) + "\n")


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
        parts, faces_in = load_parts(source)
        stem = source.stem
        if role == "visual":
            relative = f"meshes/visual/{stem}.obj"
            # One tolerance for all the colours of a mesh, from its size.
            extents = np.ptp(
                np.vstack([p.mesh.vertices for p in parts]), axis=0
            )
            tolerance = VISUAL_TOLERANCE * float(np.linalg.norm(extents))
            errors = []
            for part in parts:
                part.mesh, error = decimate(
                    part.mesh,
                    self.arm.visual_keep,
                    self.arm.visual_cell,
                    self.arm.visual_min_faces,
                    tolerance,
                )
                errors.append(error)
            write_visual_obj(
                self.out_dir / relative, parts, self.header(source)
            )
            faces_out = sum(len(p.mesh.faces) for p in parts)
            note = (
                f"deviation {max(errors) * 1000:.2f} mm "
                f"(at most {tolerance * 1000:.2f})"
            )
            if parts[0].rgba is not None:
                note += f", {len(parts)} colours"
        else:
            relative = f"meshes/collision/{stem}_hull.obj"
            whole = trimesh.util.concatenate([p.mesh for p in parts])
            hull, error = simplified_hull(whole)
            write_hull_obj(self.out_dir / relative, hull, self.header(source))
            faces_out = len(hull.faces)
            note = f"within {error * 1000:.2f} mm of the exact hull"
        self.mesh_rows.append(
            (
                relative,
                source.relative_to(self.package.robots_dir),
                faces_in,
                faces_out,
                (self.out_dir / relative).stat().st_size,
                note,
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
        shutil.copyfile(self.package.license_file, self.out_dir / "LICENSE")
        self.write_source_md(urdf_path.name)
        return self.mesh_rows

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
