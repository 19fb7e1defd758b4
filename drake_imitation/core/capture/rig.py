"""The marker rig: which markers exist, on which body, in which compound
(the paper's three cuffs of four markers on the arm, one on top of each
object), and the textured marker plates a renderer draws."""

import dataclasses
import tempfile
from pathlib import Path

from drake_imitation.core.capture.compounds import (
    MarkerCompound,
    cuff_compound,
    marker_owners,
    transform,
)
from drake_imitation.core.capture.dictionaries import (
    get_dictionary,
    marker_texture,
    texture_cells,
)
from drake_imitation.core.capture.textured_plate import write_textured_plate
from drake_imitation.errors import ScenarioError

#: Default marker dictionary (the issue: a 4x4 ArUco dictionary).
DEFAULT_DICTIONARY = "DICT_4X4_50"


#: Texture pixels per marker cell.
TEXTURE_PIXELS_PER_CELL = 16


#: Thickness (m) of a marker plate.
PLATE_THICKNESS = 0.002


@dataclasses.dataclass
class MarkerSet:
    """Which markers exist, where they are fixed, what they track.

    Attributes:
        dictionary: Aruco dictionary name of every marker.
        compounds: mapping compound name -> `MarkerCompound` (its X_SM are
            in the frame of `bodies[name]`).
        bodies: mapping compound name -> (model instance name or None, body
            name) of the body it is fixed to.
    """

    dictionary: str
    compounds: dict
    bodies: dict

    def __post_init__(self):
        get_dictionary(self.dictionary)
        marker_owners(self.compounds.values())  # no id twice
        size = get_dictionary(self.dictionary).bytesList.shape[0]
        for c in self.compounds.values():
            for i in c.ids:
                if not 0 <= i < size:
                    raise ScenarioError(
                        f"marker id {i} of compound {c.name!r} is not in "
                        f"{self.dictionary} (ids 0..{size - 1})"
                    )
        missing = set(self.compounds) - set(self.bodies)
        if missing:
            raise ScenarioError(
                f"marker compounds {sorted(missing)} name no body"
            )

    @property
    def lengths(self):
        """mapping marker id -> side of its black square (m)."""
        return {
            i: L for c in self.compounds.values() for i, L in c.lengths.items()
        }

    @property
    def owners(self):
        """mapping marker id -> compound name."""
        return marker_owners(self.compounds.values())


def arm_compounds(model_instance=None, *, first_id=0):
    """The paper's three cuffs of 4 markers on models/human_arm.sdf.

    Upper arm: ids first_id..+3, 8 cm markers 0.20 m below the shoulder;
    forearm: +4..+7, 7 cm markers 0.17 m below the elbow; hand: +8..+11,
    6 cm markers 0.03 m below the wrist. Each on 4 orthogonal faces around
    the segment axis, outside the segment's surface and far enough from it
    that neighbouring plates (marker plus quiet zone) do not intersect.

    Args:
        model_instance: Name of the arm's model instance (None: the body
            name alone must be unique in the plant).
        first_id: First marker id.

    Returns:
        (mapping name -> `MarkerCompound`, mapping name -> body).
    """
    spec = {
        "upper_arm": (0.056, 0.20, 0.08),
        "forearm": (0.050, 0.17, 0.07),
        "hand": (0.056, 0.03, 0.06),
    }
    compounds, bodies = {}, {}
    for k, (name, (half, offset, length)) in enumerate(spec.items()):
        ids = range(first_id + 4 * k, first_id + 4 * k + 4)
        compounds[name] = cuff_compound(
            name,
            ids,
            half_width=half,
            axial_offset=offset,
            marker_length=length,
        )
        bodies[name] = (model_instance, name)
    return compounds, bodies


def top_marker_compound(name, marker_id, *, height, marker_length):
    """One marker lying face up on top of an object, its centre `height`
    (m) above the body origin (the cup: 0.05; the target pad: 0.002)."""
    X = transform(p=[0.0, 0.0, height + 0.5 * PLATE_THICKNESS])
    return MarkerCompound(
        name, {int(marker_id): X}, {int(marker_id): float(marker_length)}
    )


def write_marker_mesh(folder, dictionary, marker_id, length):
    """Writes a textured thin plate (.obj, .mtl, .png); returns the .obj.

    The plate's front face (+z of M) carries the marker with its quiet
    zone; every other face samples the white quiet zone.
    """
    inner, total = texture_cells(dictionary)
    image = marker_texture(
        dictionary, marker_id, total * TEXTURE_PIXELS_PER_CELL
    )
    stem = f"{dictionary}_{marker_id}_{int(round(length * 1e5))}"
    obj = folder / f"{stem}.obj"
    if obj.exists():
        return obj
    h = 0.5 * length * total / inner
    return write_textured_plate(
        obj,
        image,
        front=[(-h, -h, 0.0), (h, -h, 0.0), (h, h, 0.0), (-h, h, 0.0)],
        back_offset=(0.0, 0.0, -PLATE_THICKNESS),
        material="marker",
        white_uv=0.5 / total,  # inside the quiet zone
    )


_PROCESS_CACHE = []  # this process's temporary marker folder, if made


def marker_cache_dir(folder=None):
    """The folder for marker textures: `folder` (created), or one temporary
    folder per process, shared by every station it builds (the meshes are
    named by dictionary, id and size) and removed when the process ends."""
    if folder is None:
        if not _PROCESS_CACHE:
            _PROCESS_CACHE.append(
                tempfile.TemporaryDirectory(prefix="drake_imitation_markers_")
            )
        return Path(_PROCESS_CACHE[0].name)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return folder
