"""A raw robot description loads directly: its Drake-ready copy, made once.

A scenario may name a URDF or SDFormat file whose meshes Drake cannot
load with a SceneGraph (STL, COLLADA), as robot-description packages ship
them. Loading the scenario then imports the model (`import_arm`, meshes
converted without simplification, SRDF copied or derived) into a cache
folder named by the model's content, and uses the copy; the next load
finds it there. The cache is `$DRAKE_IMITATION_CACHE`, else
`$XDG_CACHE_HOME/drake-imitation/arms`, else `~/.cache/drake-imitation/arms`.
"""

import hashlib
import os
import re
import sys
from pathlib import Path

# A mesh reference whose format Drake 1.51 does not load with a SceneGraph.
_UNLOADABLE_MESH = re.compile(
    r"""(?:filename\s*=\s*["']|<uri>\s*)[^"'<]*\.(?:stl|dae)\s*["'<]""",
    re.IGNORECASE,
)


def cache_root():
    """The folder of the cached copies."""
    if os.environ.get("DRAKE_IMITATION_CACHE"):
        return Path(os.environ["DRAKE_IMITATION_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "drake-imitation" / "arms"


def needs_import(path):
    """Whether a model file names a mesh Drake cannot load (STL, DAE)."""
    path = Path(path)
    if path.suffix.lower() not in (".urdf", ".sdf"):
        return False
    return bool(_UNLOADABLE_MESH.search(path.read_text(errors="replace")))


def drake_ready(path, srdf=""):
    """(model file, SRDF file or "") Drake loads: `path` itself if it can,
    else its cached copy, imported on first use (the SRDF is the copy's:
    the one given, the one shipped beside the model, or derived)."""
    path = Path(path)
    if not needs_import(path):
        return str(path), srdf
    digest = hashlib.sha256(path.read_bytes())
    digest.update(str(path.resolve()).encode())  # its meshes are relative
    if srdf:
        digest.update(Path(srdf).read_bytes())
    folder = cache_root() / f"{path.stem}-{digest.hexdigest()[:16]}"
    copy = folder / path.name
    if not copy.is_file():
        # Imported here: a scenario whose arms load as they are (every
        # shipped one) does not need the importer (trimesh, the SRDF
        # derivation).
        from drake_imitation.station.arm_import.importer import import_arm

        print(
            f"drake-imitation: importing {path} (its meshes are STL or "
            f"COLLADA) into {folder}, once",
            file=sys.stderr,
        )
        report = import_arm(path, folder, srdf=srdf or None, simplify=False)
        print(f"drake-imitation: {report.summary()}", file=sys.stderr)
    srdfs = sorted(folder.glob("*.srdf"))
    return str(copy), str(srdfs[0]) if srdfs else srdf
