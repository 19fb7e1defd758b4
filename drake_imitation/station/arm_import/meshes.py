"""Mesh conversion with trimesh: a visual mesh simplified to within a
tolerance of the original, with vertex normals and COLLADA colours, as
OBJ; a collision mesh as its simplified convex hull."""

import dataclasses
from pathlib import Path

import numpy as np

from drake_imitation.errors import ImitationError

#: How far a simplified visual mesh may deviate from the original (see
#: `_deviation`), as a fraction of the original's bounding-box diagonal.
VISUAL_TOLERANCE = 0.005


#: Visual meshes are first simplified to this fraction of their faces
#: (but not fewer than VISUAL_MIN_FACES), then to FACES_GROWTH times more
#: as long as they deviate by more than the tolerance.
VISUAL_KEEP = 0.1


VISUAL_MIN_FACES = 300


FACES_GROWTH = 1.5


#: Aggressiveness of fast_simplification's quadric decimation (0 to 10;
#: 3 keeps CAD meshes near a third of a millimetre where the default, 7,
#: leaves several).
DECIMATION_AGGRESSION = 3


#: Points sampled on each surface to measure a deviation.
DEVIATION_SAMPLES = 200_000


#: How far (m) a simplified collision hull may lie inside the exact one.
HULL_TOLERANCE = 0.0005


#: Faces meeting at more than this angle are shaded as a crease.
CREASE_ANGLE_DEG = 30.0


#: Decimal places written for vertex coordinates and unit normals.
COORD_DECIMALS = 6


NORMAL_DECIMALS = 3


@dataclasses.dataclass(frozen=True)
class Conversion:
    """What converting one mesh did.

    Attributes:
        faces_in: Triangles in the original file.
        faces_out: Triangles written.
        note: How close the result is to the original.
    """

    faces_in: int
    faces_out: int
    note: str


def _trimesh():
    try:
        import trimesh
    except ImportError:
        raise ImitationError(
            "converting meshes needs trimesh (and pycollada for .dae, "
            "fast_simplification to decimate): pip install -e '.[arms]'"
        ) from None
    return trimesh


@dataclasses.dataclass
class _Part:
    """A triangle mesh with one colour (RGBA in [0, 1], or None)."""

    mesh: object
    rgba: tuple | None = None


def _plain_mesh(vertices, faces):
    """A bare mesh (no colours, no texture coordinates) with its coincident
    vertices merged, so decimation sees one connected surface."""
    trimesh = _trimesh()
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    return mesh


def _load_parts(path):
    """A mesh file as parts of one colour each, and its triangle count.

    An STL (or any other single mesh) has no colour: it is one part. A
    COLLADA (.dae) file is a scene of coloured meshes: they are placed by
    the scene's transforms and merged by colour.

    Raises:
        ImitationError: a file trimesh cannot read, or without triangles.
    """
    trimesh = _trimesh()
    try:
        if path.suffix.lower() != ".dae":
            mesh = trimesh.load(path, force="mesh")
            parts = [_Part(_plain_mesh(mesh.vertices, mesh.faces))]
            faces = len(mesh.faces)
        else:
            parts, faces = _collada_parts(trimesh, path)
    except ImitationError:
        raise
    except Exception as e:  # trimesh raises many kinds on a bad file
        text = " ".join(str(e).split()) or type(e).__name__
        raise ImitationError(
            f"{path}: trimesh cannot read it: {text}"
        ) from None
    if faces == 0 or not any(len(p.mesh.faces) for p in parts):
        raise ImitationError(f"{path}: holds no triangles (not a mesh?)")
    return parts, faces


def _collada_parts(trimesh, path):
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
        parts.append(_Part(_plain_mesh(merged.vertices, merged.faces), rgba))
    return parts, sum(len(g.faces) for g in geometries)


def _cluster_vertices(mesh, cell):
    """Merges the vertices in each cell of a grid of size `cell` into their
    mean, dropping the faces that collapse.

    CAD exports are full of sliver triangles that quadric decimation
    refuses to collapse (each collapse would make a degenerate face);
    clustering first removes them and moves no vertex by more than the
    cell's diagonal.
    """
    cells = np.floor(mesh.vertices / cell).astype(np.int64)
    _, index = np.unique(cells, axis=0, return_inverse=True)
    index = index.ravel()
    counts = np.bincount(index)
    means = np.zeros((len(counts), 3))
    np.add.at(means, index, mesh.vertices)
    means /= counts[:, None]
    faces = index[mesh.faces]
    keep = (
        (faces[:, 0] != faces[:, 1])
        & (faces[:, 1] != faces[:, 2])
        & (faces[:, 2] != faces[:, 0])
    )
    faces = faces[keep]
    _, first = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
    return _plain_mesh(means, faces[np.sort(first)])


def _surface(mesh, samples, seed):
    """Points sampled on a mesh's surface, and their k-d tree."""
    from scipy.spatial import cKDTree

    points = _trimesh().sample.sample_surface(mesh, samples, seed=seed)[0]
    return points, cKDTree(points)


def _deviation(reference, b, samples):
    """How far a surface is from a reference one (`_surface(a, samples,
    seed=1)`): the 95th percentile of the distances from points sampled on
    each to the nearest point sampled on the other (it counts filled holes
    and lost edges alike, and includes the sampling's spacing)."""
    points_a, tree_a = reference
    points_b, tree_b = _surface(b, samples, seed=2)
    a_to_b = tree_b.query(points_a)[0]
    b_to_a = tree_a.query(points_b)[0]
    return float(np.percentile(np.concatenate([a_to_b, b_to_a]), 95))


def _decimate(mesh, keep, cell, min_faces, tolerance, samples):
    """Simplifies a mesh to within `tolerance` (see `_deviation`).

    Clusters the vertices on a grid of size `cell`, then collapses edges
    down to `keep` of the faces, but not fewer than `min_faces`; while the
    result deviates by more than `tolerance`, does so again with
    FACES_GROWTH times more faces. Returns the mesh (the original if
    nothing fewer will do) and its deviation.
    """
    target = max(min_faces, round(keep * len(mesh.faces)))
    if target >= len(mesh.faces):
        return mesh, 0.0
    clustered = _cluster_vertices(mesh, cell)
    reference = _surface(mesh, samples, seed=1)
    while target < len(mesh.faces):
        simple = clustered
        if target < len(clustered.faces):
            simple = clustered.simplify_quadric_decimation(
                face_count=target, aggression=DECIMATION_AGGRESSION
            )
            simple = _plain_mesh(simple.vertices, simple.faces)
        error = _deviation(reference, simple, samples)
        if error <= tolerance:
            return simple, error
        target = round(target * FACES_GROWTH)
    return mesh, 0.0


def _simplified_hull(mesh, tolerance):
    """The convex hull of `mesh`, simplified to within `tolerance`.

    Takes a subset of the exact hull's vertices, adding the one farthest
    outside the current hull until none is farther than `tolerance`: the
    result is convex, lies inside the exact hull, and its surface is within
    `tolerance` of it. Returns the hull and that largest distance.
    """
    trimesh = _trimesh()
    points = mesh.convex_hull.vertices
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
        if outside[farthest] <= tolerance or farthest in chosen:
            return hull, max(0.0, float(outside[farthest]))
        chosen.append(farthest)


def _number(x, decimals):
    """`x` in plain decimal notation, without trailing zeros."""
    text = f"{x:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def _write_visual_obj(path, parts, header):
    """Writes coloured parts as one .obj with vertex normals (split at
    creases), and a .mtl beside it with a material per colour when the
    parts have colours (without, the model's `<material>` applies)."""
    trimesh = _trimesh()
    lines = [f"# {header}"]
    coloured = [p for p in parts if p.rgba is not None]
    mtl = path.with_suffix(".mtl")
    if coloured:
        lines.append(f"mtllib {mtl.name}")
        mtl_lines = [f"# {header}"]
        for i, part in enumerate(coloured):
            r, g, b, a = (_number(c, 4) for c in part.rgba)
            mtl_lines += [f"newmtl material_{i}", f"Kd {r} {g} {b}", f"d {a}"]
        mtl.write_text("\n".join(mtl_lines) + "\n")
    offset = 0
    material = 0
    for part in parts:
        shaded = trimesh.graph.smooth_shade(
            part.mesh, angle=np.radians(CREASE_ANGLE_DEG), facet_minarea=None
        )
        lines += [
            f"v {' '.join(_number(c, COORD_DECIMALS) for c in v)}"
            for v in shaded.vertices
        ]
        lines += [
            f"vn {' '.join(_number(c, NORMAL_DECIMALS) for c in n)}"
            for n in shaded.vertex_normals
        ]
        if part.rgba is not None:
            lines.append(f"usemtl material_{material}")
            material += 1
        faces = shaded.faces + 1 + offset
        lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in faces]
        offset += len(shaded.vertices)
    path.write_text("\n".join(lines) + "\n")


def _write_hull_obj(path, hull, header):
    """Writes a convex hull as a bare .obj (vertices and faces)."""
    lines = [f"# {header}"]
    lines += [
        f"v {' '.join(_number(c, COORD_DECIMALS) for c in v)}"
        for v in hull.vertices
    ]
    lines += [f"f {a} {b} {c}" for a, b, c in hull.faces + 1]
    path.write_text("\n".join(lines) + "\n")


def convert_visual_mesh(
    source,
    target,
    *,
    header: str,
    keep: float = VISUAL_KEEP,
    cell: float | None = None,
    min_faces: int = VISUAL_MIN_FACES,
    tolerance: float = VISUAL_TOLERANCE,
    samples: int = DEVIATION_SAMPLES,
    simplify: bool = True,
    scale: float = 1.0,
) -> Conversion:
    """Converts a visual mesh to an .obj Drake renders.

    Simplifies each part (vertex clustering on a grid of size `cell`, then
    quadric edge collapse to `keep` of the faces or, while that deviates
    by more than `tolerance` times the mesh's bounding-box diagonal, to
    more), and writes it with vertex normals and, for a COLLADA file's
    colours, a .mtl beside it. A mesh of `min_faces` or fewer is written
    whole, and so is every mesh without `simplify`.

    Args:
        source: A mesh file trimesh reads (.stl, .dae, .ply, .obj, ...).
        target: The .obj to write.
        header: The comment at the top of the files.
        keep: The fraction of faces to try first.
        cell: The clustering grid, in the mesh's units; by default half
            the tolerance.
        min_faces: Never simplify to fewer faces.
        tolerance: The deviation allowed, as a fraction of the diagonal.
        samples: Points sampled on each surface to measure a deviation.
        simplify: Simplify (else write every face).
        scale: Metres per unit of the mesh (the model's mesh scale), for
            the note.

    Raises:
        ImitationError: a file trimesh cannot read, naming it.
    """
    source, target = Path(source), Path(target)
    parts, faces_in = _load_parts(source)
    extents = np.ptp(np.vstack([p.mesh.vertices for p in parts]), axis=0)
    allowed = tolerance * float(np.linalg.norm(extents))
    grid = allowed / 2 if cell is None else cell
    before = sum(len(p.mesh.faces) for p in parts)
    errors = [0.0]
    for part in parts:
        if simplify and grid > 0:
            part.mesh, error = _decimate(
                part.mesh, keep, grid, min_faces, allowed, samples
            )
            errors.append(error)
    _write_visual_obj(target, parts, header)
    faces_out = sum(len(p.mesh.faces) for p in parts)
    if not simplify:
        note = "not simplified"
    elif faces_out == before:
        note = (
            f"kept whole ({min_faces} faces or fewer, or none fewer within "
            f"{allowed * scale * 1000:.2f} mm)"
        )
    else:
        note = (
            f"deviation {max(errors) * scale * 1000:.2f} mm "
            f"(at most {allowed * scale * 1000:.2f})"
        )
    if parts[0].rgba is not None:
        note += f", {len(parts)} colours"
    return Conversion(faces_in, faces_out, note)


def convert_collision_mesh(
    source,
    target,
    *,
    header: str,
    tolerance: float = HULL_TOLERANCE,
    scale: float = 1.0,
) -> Conversion:
    """Writes the convex hull of a collision mesh as an .obj, simplified
    to lie inside the exact hull and within `tolerance` (m) of it. Drake
    uses a mesh's convex hull for point contact and signed distance
    anyway.

    Args:
        source: A mesh file trimesh reads (.stl, .dae, .ply, .obj, ...).
        target: The .obj to write.
        header: The comment at the top of the file.
        tolerance: How far inside the exact hull it may lie, m.
        scale: Metres per unit of the mesh (the model's mesh scale).

    Raises:
        ImitationError: a file trimesh cannot read, or a flat mesh,
            naming it.
    """
    source, target = Path(source), Path(target)
    trimesh = _trimesh()
    parts, faces_in = _load_parts(source)
    whole = trimesh.util.concatenate([p.mesh for p in parts])
    try:
        hull, error = _simplified_hull(whole, tolerance / scale)
    except Exception as e:  # qhull on a flat or degenerate mesh
        text = " ".join(str(e).split())[:200] or type(e).__name__
        raise ImitationError(
            f"{source}: has no convex hull (a flat mesh?): {text}"
        ) from None
    _write_hull_obj(target, hull, header)
    note = f"within {error * scale * 1000:.2f} mm of the exact hull"
    return Conversion(faces_in, len(hull.faces), note)
