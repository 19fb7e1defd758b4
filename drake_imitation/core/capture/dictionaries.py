"""The fiducial marker dictionaries (any OpenCV aruco dictionary, ArUco or
AprilTag) and the marker images they define, with their quiet zone."""

import functools

import cv2

from drake_imitation.errors import ImitationError

#: Cells of white quiet zone drawn around a marker by `marker_texture`.
QUIET_ZONE_CELLS = 1


def dictionary_names():
    """Every predefined aruco dictionary name this OpenCV knows, sorted."""
    return sorted(
        n
        for n in dir(cv2.aruco)
        if n.startswith("DICT_") and isinstance(getattr(cv2.aruco, n), int)
    )


@functools.cache
def get_dictionary(name):
    """The OpenCV aruco dictionary called `name` ("DICT_4X4_50", ...).

    Raises:
        ImitationError: `name` is not a predefined dictionary; the message
            lists some valid names.
    """
    names = dictionary_names()
    if not isinstance(name, str) or name not in names:
        examples = ", ".join(
            n
            for n in names
            if n
            in (
                "DICT_4X4_50",
                "DICT_5X5_100",
                "DICT_6X6_250",
                "DICT_ARUCO_ORIGINAL",
                "DICT_APRILTAG_36h11",
                "DICT_APRILTAG_16h5",
            )
        )
        raise ImitationError(
            f"unknown marker dictionary {name!r}: expected an OpenCV aruco "
            f"dictionary name such as {examples} ({len(names)} in all)"
        )
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def texture_cells(dictionary):
    """(cells of the black square, cells of the whole texture) per side.

    The black square holds the marker's bits plus a one-cell black border;
    `marker_texture` adds `QUIET_ZONE_CELLS` of white on every side.
    """
    inner = get_dictionary(dictionary).markerSize + 2
    return inner, inner + 2 * QUIET_ZONE_CELLS


def marker_texture(dictionary, id, pixels):
    """The printed image of a marker with its white quiet zone.

    Args:
        dictionary: Aruco dictionary name.
        id: Marker id, 0 <= id < the dictionary's size.
        pixels: Wanted side of the image (pixels); rounded down to a
            multiple of the number of cells (at least one pixel per cell).

    Returns:
        (n, n) uint8 grey image, 0 = black, 255 = white; the black square
        spans the middle `inner / total` of each side (`texture_cells`).

    Raises:
        ImitationError: Unknown dictionary or id out of range.
    """
    d = get_dictionary(dictionary)
    size = d.bytesList.shape[0]
    if not 0 <= int(id) < size:
        raise ImitationError(
            f"marker id {id} is not in {dictionary} (ids 0..{size - 1})"
        )
    inner, total = texture_cells(dictionary)
    cell = max(1, int(pixels) // total)
    image = cv2.aruco.generateImageMarker(d, int(id), inner * cell)
    pad = QUIET_ZONE_CELLS * cell
    return cv2.copyMakeBorder(
        image, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255
    )
