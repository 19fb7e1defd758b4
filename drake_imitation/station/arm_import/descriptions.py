"""The meshes a robot description names: finding each `<mesh>` in URDF or
SDFormat text, resolving its file (relative, file://, package://,
model://), deciding what to do with it (convert, copy, keep), doing it,
and rewriting the filenames in the copy."""

import dataclasses
import json
import re
import shutil
import urllib.parse
import xml.etree.ElementTree as ElementTree
from bisect import bisect_right
from pathlib import Path
from xml.sax.saxutils import escape, unescape

from drake_imitation.errors import ImitationError
from drake_imitation.station.arm_import.meshes import (
    convert_collision_mesh,
    convert_visual_mesh,
)
from drake_imitation.station.arm_import.report import REPORT_FILE, MeshChange

#: A comment, or a <visual> or <collision> element.
_BLOCK = re.compile(
    r"<!--.*?-->|<(visual|collision)\b(?:[^>]*/>|.*?</\1\s*>)", re.S
)

#: Mesh formats Drake 1.51 loads with a SceneGraph (a visual .obj also
#: needs vertex normals).
DRAKE_MESHES = (".obj", ".gltf", ".vtk")


#: A comment, or a URDF <mesh> tag.
_URDF_MESH = re.compile(r"<!--.*?-->|<mesh\b[^>]*>", re.S)


_FILENAME = re.compile(r"""(\bfilename\s*=\s*)(["'])(.*?)\2""", re.S)


_SCALE_ATTRIBUTE = re.compile(r"""\bscale\s*=\s*(["'])(.*?)\1""", re.S)


#: A comment, or an SDFormat <mesh> element.
_SDF_MESH = re.compile(r"<!--.*?-->|<mesh\b[^>]*>.*?</mesh\s*>", re.S)


_URI = re.compile(r"(<uri>\s*)(.*?)(\s*</uri>)", re.S)


_SCALE_ELEMENT = re.compile(r"<scale>(.*?)</scale>", re.S)


_LINK = re.compile(r"""<link\b[^>]*?\bname\s*=\s*(["'])(.*?)\1""", re.S)


_ENTITIES = {"&quot;": '"', "&apos;": "'"}


@dataclasses.dataclass(frozen=True)
class _MeshRef:
    role: str
    filename: str
    link: str
    scale: float  # the largest scale factor (1 if none is given)

    @property
    def key(self):
        return (self.role, self.filename)


def _scale(text):
    try:
        values = [abs(float(v)) for v in text.split()]
    except ValueError:
        return 1.0
    return max(values) if values and max(values) > 0 else 1.0


def _edit_meshes(model, edit):
    """The model's text with each mesh filename replaced by
    `edit(_MeshRef)`, and how many were changed. Comments are left alone,
    and so is everything but the filenames."""
    links = [
        (m.start(), unescape(m.group(2))) for m in _LINK.finditer(model.text)
    ]
    starts = [start for start, _ in links]
    changed = 0

    def link_at(position):
        i = bisect_right(starts, position) - 1
        return links[i][1] if i >= 0 else "?"

    def block(match):
        role = match.group(1)
        if role is None:  # a comment
            return match.group(0)
        link = link_at(match.start())

        def replace(old, scale):
            nonlocal changed
            filename = unescape(old.strip(), _ENTITIES)
            new = edit(_MeshRef(role, filename, link, scale))
            changed += new != filename
            return escape(new, {'"': "&quot;", "'": "&apos;"})

        def urdf_mesh(tag):
            text = tag.group(0)
            if text.startswith("<!--"):
                return text
            scale = _SCALE_ATTRIBUTE.search(text)
            scale = _scale(scale.group(2)) if scale else 1.0
            return _FILENAME.sub(
                lambda m: (
                    m.group(1)
                    + m.group(2)
                    + replace(m.group(3), scale)
                    + m.group(2)
                ),
                text,
                count=1,
            )

        def sdf_mesh(element):
            text = element.group(0)
            if text.startswith("<!--"):
                return text
            scale = _SCALE_ELEMENT.search(text)
            scale = _scale(scale.group(1)) if scale else 1.0
            return _URI.sub(
                lambda m: m.group(1) + replace(m.group(2), scale) + m.group(3),
                text,
                count=1,
            )

        pattern, function = (
            (_URDF_MESH, urdf_mesh)
            if model.format == "URDF"
            else (_SDF_MESH, sdf_mesh)
        )
        return pattern.sub(function, match.group(0))

    return _BLOCK.sub(block, model.text), changed


def _mesh_refs(model):
    refs = []

    def record(ref):
        refs.append(ref)
        return ref.filename

    _edit_meshes(model, record)
    return refs


def _with_header(text, model):
    comment = (
        f"<!-- Drake-ready copy of {_comment_safe(model.path.name)}, made by "
        f"drake-imitation import-arm: only the mesh filenames were changed, "
        f"to converted (.obj) or copied meshes under meshes/. See "
        f"{REPORT_FILE}. -->\n"
    )
    if text.startswith("<?xml"):
        end = text.index("?>") + 2
        return text[:end] + "\n" + comment + text[end:].lstrip("\n")
    return comment + text


def _comment_safe(text):
    return text.replace("--", "- -")


def _check_rewritten(copy, model, changes):
    """Every mesh the copy names is one that was written (a mesh that the
    rewriting missed would otherwise fail in Drake, or load the original)."""
    root = ElementTree.parse(copy).getroot()
    if model.format == "URDF":
        names = [m.get("filename") for m in root.iter("mesh")]
    else:
        names = [(m.findtext("uri") or "").strip() for m in root.iter("mesh")]
    written = {c.output for c in changes}
    for name in names:
        if name not in written:
            raise ImitationError(
                f"{model.path}: mesh {name!r} is outside a <visual> or "
                f"<collision> element; import-arm cannot convert it"
            )


@dataclasses.dataclass
class _Plan:
    """What to do with one mesh file in one role."""

    ref: _MeshRef
    path: Path
    action: str  # "convert", "copy" or "reference"
    output: str  # relative to the copy (absolute for "reference")
    dependencies: list[Path]
    why: str
    uses: int = 1


def _plan_meshes(model):
    """Resolves every mesh and decides where its replacement goes.

    Returns:
        A `_Plan` for each (role, filename); filenames that name the same
        file in a role share one.

    Raises:
        ImitationError: a mesh that cannot be found, naming it."""
    plans, by_path = {}, {}
    used = {"visual": set(), "collision": set()}
    for ref in _mesh_refs(model):
        if ref.key in plans:
            plans[ref.key].uses += 1
            continue
        path = _resolve_mesh(ref, model)
        if (ref.role, path) in by_path:
            plans[ref.key] = by_path[ref.role, path]
            plans[ref.key].uses += 1
            continue
        action, dependencies, why = _what_to_do(ref.role, path)
        stem = _unique(_safe_name(path.stem), used[ref.role])
        folder = f"meshes/{ref.role}"
        if action == "convert":
            suffix = "" if ref.role == "visual" else "_hull"
            output = f"{folder}/{stem}{suffix}.obj"
        elif action == "copy":
            output = f"{folder}/{stem}/{path.name}"
        else:
            output = str(path)
        plans[ref.key] = _Plan(ref, path, action, output, dependencies, why)
        by_path[ref.role, path] = plans[ref.key]
    return plans


def _resolve_mesh(ref, model):
    where = (
        f"{model.path}: {ref.role} mesh {ref.filename!r} of link {ref.link!r}"
    )
    filename = ref.filename
    scheme, sep, rest = filename.partition("://")
    if sep and scheme in ("package", "model"):
        package, _, relative = rest.partition("/")
        root = _find_package(package, model.path.parent)
        if root is None:
            raise ImitationError(
                f"{where}: no package {package!r} above {model.path.parent} "
                f"(a folder with a package.xml of that name, or a folder "
                f"named {package!r})"
            )
        path = root / urllib.parse.unquote(relative)
    elif sep and scheme == "file":
        path = Path(urllib.parse.unquote(rest))
    elif sep:
        raise ImitationError(
            f"{where}: {scheme}:// is not supported (use a path, file:// "
            f"or package://)"
        )
    else:
        path = Path(filename)
    if not path.is_absolute():
        path = model.path.parent / path
    if not path.is_file():
        raise ImitationError(f"{where}: not found (no file {path})")
    return path.resolve()


def _package_name(folder):
    try:
        root = ElementTree.parse(folder / "package.xml").getroot()
    except (OSError, ElementTree.ParseError):
        return None
    return (root.findtext("name") or "").strip() or None


def _find_package(name, start):
    """The folder of package `name` as ROS finds it from a model inside
    it: the first folder above `start` (or `start`) whose package.xml is
    named `name`, or that is named `name`, or that holds a folder `name`."""
    for folder in (start, *start.parents):
        if (folder / "package.xml").is_file() and _package_name(folder) == name:
            return folder
        if folder.name == name:
            return folder
        if (folder / name).is_dir():
            return folder / name
    return None


def _safe_name(stem):
    return re.sub(r"[^A-Za-z0-9._-]", "_", stem) or "mesh"


def _unique(stem, used):
    name, n = stem, 1
    while name.lower() in used:
        n += 1
        name = f"{stem}_{n}"
    used.add(name.lower())
    return name


def _what_to_do(role, path):
    """("convert" | "copy" | "reference", the files it names, why)."""
    suffix = path.suffix.lower()
    if suffix not in DRAKE_MESHES:
        return "convert", [], f"Drake does not load {suffix or 'it'}"
    if role == "visual" and suffix == ".obj" and not _has_normals(path):
        return "convert", [], "a visual .obj needs vertex normals"
    dependencies = _dependencies(path)
    if any(not _placeable(d) for d in dependencies):
        return "reference", [], "it names files outside its folder"
    folder = path.parent
    return (
        "copy",
        [folder / d for d in dependencies if (folder / d).is_file()],
        "",
    )


def _has_normals(path):
    with open(path, errors="replace") as f:
        return any(line.startswith("vn ") for line in f)


def _placeable(relative):
    path = Path(relative)
    return (
        "://" not in relative
        and not path.is_absolute()
        and ".." not in path.parts
    )


def _dependencies(path):
    """The files a mesh names, relative to its folder: an .obj's material
    libraries and their texture maps, a .gltf's buffers and images."""
    suffix = path.suffix.lower()
    found = []
    if suffix == ".obj":
        with open(path, errors="replace") as f:
            libraries = [
                line[len("mtllib") :].strip()
                for line in f
                if line.startswith("mtllib")
            ]
        for library in libraries:
            found.append(library)
            mtl = path.parent / library
            if not mtl.is_file() or not _placeable(library):
                continue
            for line in mtl.read_text(errors="replace").splitlines():
                words = line.split()
                if words and (
                    words[0].startswith("map_")
                    or words[0] in ("bump", "disp", "decal", "norm", "refl")
                ):
                    found.append(str(Path(library).parent / words[-1]))
    elif suffix == ".gltf":
        try:
            document = json.loads(path.read_text())
        except (OSError, ValueError) as e:
            raise ImitationError(f"{path}: not a glTF file: {e}") from None
        for key in ("buffers", "images"):
            for item in document.get(key, []):
                uri = item.get("uri", "")
                if uri and not uri.startswith("data:"):
                    found.append(urllib.parse.unquote(uri))
    return found


def _write_mesh(model, plan, work, simplify):
    """Converts or copies one mesh into `work`; returns its MeshChange."""
    ref = plan.ref
    target = work / plan.output
    bytes_in = plan.path.stat().st_size
    faces_in = faces_out = None
    note = plan.why
    if plan.action == "convert":
        target.parent.mkdir(parents=True, exist_ok=True)
        header = (
            f"Converted by drake-imitation import-arm from {ref.filename} "
            f"({model.path.name})"
        )
        try:
            if ref.role == "visual":
                done = convert_visual_mesh(
                    plan.path,
                    target,
                    header=header,
                    simplify=simplify,
                    scale=ref.scale,
                )
            else:
                done = convert_collision_mesh(
                    plan.path,
                    target,
                    header=header,
                    scale=ref.scale,
                )
        except ImitationError as e:
            raise ImitationError(
                f"{model.path}: {ref.role} mesh {ref.filename!r} of link "
                f"{ref.link!r}: {e}"
            ) from None
        faces_in, faces_out = done.faces_in, done.faces_out
        note = f"{note}; {done.note}"
        written = [target, target.with_suffix(".mtl")]
    elif plan.action == "copy":
        written = [target]
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(plan.path, target)
        for dependency in plan.dependencies:
            relative = dependency.relative_to(plan.path.parent)
            (target.parent / relative).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(dependency, target.parent / relative)
            written.append(target.parent / relative)
        note = "Drake loads it; copied"
    else:
        written = []
        note = f"Drake loads it, but {note}: the copy names the original"
    return MeshChange(
        role=ref.role,
        source=ref.filename,
        source_path=str(plan.path),
        output=plan.output,
        action={"convert": "converted", "copy": "copied"}.get(
            plan.action, "referenced"
        ),
        faces_in=faces_in,
        faces_out=faces_out,
        bytes_in=bytes_in,
        bytes_out=sum(p.stat().st_size for p in written if p.is_file()),
        uses=plan.uses,
        note=note,
    )
