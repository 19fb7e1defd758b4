"""ChArUco calibration boards: the spec a user types, OpenCV's board, its
printable image and a textured plate a renderer draws.

A board spec is `charuco:SXxSY:SQUARE:MARKER:DICTIONARY`, for instance
`charuco:5x7:0.04:0.03:DICT_5X5_100`: 5 squares across, 7 down, squares of
0.04 m with markers of 0.03 m from OpenCV's DICT_5X5_100 (OpenCV's
`CharucoBoard((5, 7), 0.04, 0.03, dictionary)`, and what calib.io's and
OpenCV's board generators print for those numbers).

The board frame B is OpenCV's: origin at the top-left corner of the board
(the outer corner of its top-left square), +x to the right and +y down the
printed image, +z into the board (away from a camera that sees it).
"""

import dataclasses
from pathlib import Path

import cv2
import numpy as np

from drake_imitation.core.capture.dictionaries import get_dictionary
from drake_imitation.core.capture.textured_plate import write_textured_plate
from drake_imitation.errors import ImitationError

#: Thickness (m) of the rendered board plate.
BOARD_THICKNESS = 0.003

SPEC_FORMAT = "charuco:SXxSY:SQUARE_M:MARKER_M:DICTIONARY"
SPEC_EXAMPLE = "charuco:5x7:0.04:0.03:DICT_5X5_100"


@dataclasses.dataclass(frozen=True)
class CharucoBoardSpec:
    """A ChArUco board.

    Attributes:
        squares_x, squares_y: Squares across and down (each >= 2).
        square_length: Side of a chessboard square (m).
        marker_length: Side of a marker's black square (m), less than
            `square_length`.
        dictionary: OpenCV aruco dictionary name, with at least
            squares_x * squares_y / 2 markers.

    Raises:
        ImitationError: naming the field that is out of range.
    """

    squares_x: int
    squares_y: int
    square_length: float
    marker_length: float
    dictionary: str

    def __post_init__(self):
        for name in ("squares_x", "squares_y"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ImitationError(
                    f"board {name} must be an integer, got {value!r}"
                )
            if value < 2:
                raise ImitationError(
                    f"board {name} must be at least 2, got {value}"
                )
        for name in ("square_length", "marker_length"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value)):
                raise ImitationError(
                    f"board {name} must be a number of metres, got {value!r}"
                )
            if value <= 0:
                raise ImitationError(f"board {name} must be > 0 m, got {value}")
        if not self.marker_length < self.square_length:
            raise ImitationError(
                f"board marker length {self.marker_length} m must be less "
                f"than the square length {self.square_length} m"
            )
        d = get_dictionary(self.dictionary)
        needed = self.squares_x * self.squares_y // 2
        if d.bytesList.shape[0] < needed:
            raise ImitationError(
                f"board dictionary {self.dictionary} has "
                f"{d.bytesList.shape[0]} markers; a "
                f"{self.squares_x}x{self.squares_y} board needs {needed}"
            )

    @classmethod
    def parse(cls, text):
        """The board of a spec such as `charuco:5x7:0.04:0.03:DICT_5X5_100`.

        Raises:
            ImitationError: naming the part of `text` that is wrong.
        """
        parts = str(text).split(":")
        head = f"board {text!r}"
        if len(parts) != 5:
            raise ImitationError(
                f"{head}: expected {SPEC_FORMAT} (5 parts separated by ':', "
                f"e.g. {SPEC_EXAMPLE}), got {len(parts)} part"
                f"{'' if len(parts) == 1 else 's'}"
            )
        kind, squares, square, marker, dictionary = parts
        if kind.lower() != "charuco":
            raise ImitationError(
                f"{head}: board type {kind!r} is not supported; the type is "
                f"'charuco' (e.g. {SPEC_EXAMPLE})"
            )
        counts = squares.lower().split("x")
        if len(counts) != 2 or not all(c.isdigit() for c in counts):
            raise ImitationError(
                f"{head}: squares {squares!r} must be SXxSY, two whole "
                f"numbers such as 5x7"
            )
        lengths = []
        for what, value in (
            ("square length", square),
            ("marker length", marker),
        ):
            try:
                length = float(value)
            except ValueError:
                raise ImitationError(
                    f"{head}: {what} {value!r} is not a number of metres"
                ) from None
            if not np.isfinite(length) or length <= 0:
                raise ImitationError(
                    f"{head}: {what} {value!r} must be a length > 0 in metres"
                )
            lengths.append(length)
        if lengths[0] > 1.0:
            raise ImitationError(
                f"{head}: square length {square} m is over a metre; lengths "
                f"are in metres (0.04 for 4 cm)"
            )
        try:
            return cls(int(counts[0]), int(counts[1]), *lengths, dictionary)
        except ImitationError as e:
            raise ImitationError(f"{head}: {e}") from None

    def __str__(self):
        return (
            f"charuco:{self.squares_x}x{self.squares_y}:"
            f"{self.square_length:g}:{self.marker_length:g}:{self.dictionary}"
        )

    @property
    def size(self):
        """(width, height) of the board's squares (m)."""
        return (
            self.squares_x * self.square_length,
            self.squares_y * self.square_length,
        )

    @property
    def num_corners(self):
        """Inner chessboard corners (the points a calibration uses)."""
        return (self.squares_x - 1) * (self.squares_y - 1)

    def board(self):
        """OpenCV's `cv2.aruco.CharucoBoard`."""
        return cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y),
            float(self.square_length),
            float(self.marker_length),
            get_dictionary(self.dictionary),
        )

    def image(self, pixels_per_square=100, margin_squares=0.5):
        """The printable board: (H, W) uint8, white margin included.

        Args:
            pixels_per_square: Pixels per square side.
            margin_squares: White margin on each side, in squares.
        """
        pps = int(pixels_per_square)
        if pps < 10:
            raise ImitationError(
                f"board image needs >= 10 pixels per square, got {pps}"
            )
        margin = int(round(margin_squares * pps))
        size = (
            self.squares_x * pps + 2 * margin,
            self.squares_y * pps + 2 * margin,
        )
        return self.board().generateImage(size, marginSize=margin, borderBits=1)


def write_board_mesh(folder, spec, pixels_per_square=100, margin_squares=0.5):
    """Writes the board as a textured plate (.obj, .mtl, .png) in `folder`.

    The mesh's frame is the board frame B (module docstring): its printed
    face lies in z = 0 and faces -z, the plate's back at z =
    `BOARD_THICKNESS`. Every face but the front samples the white margin.

    Returns:
        The .obj path.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    image = spec.image(pixels_per_square, margin_squares)
    stem = (
        f"charuco_{spec.squares_x}x{spec.squares_y}_"
        f"{int(round(spec.square_length * 1e5))}_"
        f"{int(round(spec.marker_length * 1e5))}_{spec.dictionary}_"
        f"{int(pixels_per_square)}_{int(round(margin_squares * 100))}"
    )
    pps = int(pixels_per_square)
    m = int(round(margin_squares * pps)) * spec.square_length / pps
    w, h = spec.size
    x0, x1, y0, y1 = -m, w + m, -m, h + m
    # Front (z = 0) seen from -z: the image's top row at y0 (v = 1 in OBJ).
    return write_textured_plate(
        folder / f"{stem}.obj",
        image,
        front=[(x0, y1, 0.0), (x1, y1, 0.0), (x1, y0, 0.0), (x0, y0, 0.0)],
        back_offset=(0.0, 0.0, BOARD_THICKNESS),
        material="board",
        white_uv=0.5 * margin_squares * pps / max(image.shape),
    )
