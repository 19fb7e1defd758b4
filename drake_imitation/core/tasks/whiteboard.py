"""The whiteboard-cleaning task (Sec. VI-B, Fig. 8, 9): the board and the
area a sponge swept. Pure numpy; no pydrake.

The board stands upright facing -x (towards the person and the robot): its
surface is the plane x = x_board, its width runs along -y (the viewer's
right) and its height along +z. Four corner markers bound it, in the order
bottom-left, bottom-right, top-right, top-left as the viewer sees them.
"""

import dataclasses

import numpy as np

from drake_imitation.errors import ImitationError

#: Unit normal of the board surface, pointing out of it (towards -x).
NORMAL = np.array([-1.0, 0.0, 0.0])
_U = np.array([0.0, -1.0, 0.0])  # width direction (viewer's right)
_V = np.array([0.0, 0.0, 1.0])  # height direction (up)


@dataclasses.dataclass(frozen=True)
class Board:
    """An upright board.

    Attributes:
        center: (3,) world position of the centre of the surface, metres.
        width: Extent along the viewer's right (-y), metres.
        height: Extent upwards (+z), metres.
    """

    center: tuple
    width: float
    height: float

    def __post_init__(self):
        c = np.asarray(self.center, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ImitationError(
                f"board center must be 3 finite numbers, got {self.center!r}"
            )
        for name in ("width", "height"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ImitationError(f"board {name} must be > 0, got {value!r}")
        object.__setattr__(self, "center", tuple(c))

    def point(self, u, v, offset=0.0):
        """World point at board coordinates (u, v) in [0, 1]^2 (0, 0 the
        bottom-left corner), `offset` metres out of the surface."""
        u, v = np.asarray(u, float), np.asarray(v, float)
        return (
            np.asarray(self.center)
            + ((u - 0.5) * self.width)[..., None] * _U
            + ((v - 0.5) * self.height)[..., None] * _V
            + np.asarray(offset, float)[..., None] * NORMAL
        )

    def corners(self):
        """(4, 3): bottom-left, bottom-right, top-right, top-left."""
        return self.point(
            np.array([0.0, 1.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0, 1.0])
        )

    def coordinates(self, points):
        """Board coordinates of world points: (u, v) in metres from the
        bottom-left corner, and the distance out of the surface."""
        d = np.asarray(points, float) - self.corners()[0]
        return d @ _U, d @ _V, d @ NORMAL

    @staticmethod
    def from_corners(corners, tolerance=0.01):
        """The board bounded by four corner positions.

        Args:
            corners: (4, 3) bottom-left, bottom-right, top-right, top-left.
            tolerance: metres a corner may be off the rectangle.

        Raises:
            ImitationError: if the corners are not a rectangle of this
                orientation in this order (naming the corner) or not planar.
        """
        try:
            c = np.asarray(corners, dtype=float)
        except ValueError:  # ragged: corners of different lengths
            raise ImitationError(
                "board corners must be 4 finite 3-vectors, got rows of "
                "different lengths"
            ) from None
        if c.shape != (4, 3) or not np.all(np.isfinite(c)):
            raise ImitationError(
                f"board corners must be 4 finite 3-vectors, got shape {c.shape}"
            )
        plane = np.abs((c - c.mean(axis=0)) @ NORMAL)
        if plane.max() > tolerance:
            raise ImitationError(
                f"board corners are not planar: corner {int(plane.argmax())} "
                f"is {plane.max():.3f} m off the board plane (x = const)"
            )
        width = (c[1] - c[0]) @ _U
        height = (c[3] - c[0]) @ _V
        if width <= 0 or height <= 0:
            raise ImitationError(
                "board corners are out of order: expected bottom-left, "
                "bottom-right, top-right, top-left as seen from -x"
            )
        board = Board(tuple(c.mean(axis=0)), float(width), float(height))
        error = np.linalg.norm(board.corners() - c, axis=1)
        if error.max() > tolerance:
            raise ImitationError(
                f"board corners do not form a rectangle: corner "
                f"{int(error.argmax())} is {error.max():.3f} m off"
            )
        return board


def swept_mask(board, path, in_contact, radius, resolution=0.005):
    """The board cells a round sponge swept while in contact.

    Args:
        board: The `Board`.
        path: (N, 3) sponge centre positions, metres.
        in_contact: (N,) bools; consecutive contact samples sweep the
            segment between them (a capsule of `radius`).
        radius: Sponge footprint radius, metres.
        resolution: Cell size, metres.

    Returns:
        (mask (nu, nv) bools, cell centres u (nu,), v (nv,) in metres).
    """
    u = np.arange(resolution / 2, board.width, resolution)
    v = np.arange(resolution / 2, board.height, resolution)
    cells = np.stack(np.meshgrid(u, v, indexing="ij"), axis=-1)
    mask = np.zeros(cells.shape[:2], dtype=bool)
    pu, pv, _ = board.coordinates(path)
    points = np.column_stack([pu, pv])
    contact = np.asarray(in_contact, dtype=bool)
    for k in range(len(points)):
        if not contact[k]:
            continue
        a = points[k]
        b = points[k + 1] if k + 1 < len(points) and contact[k + 1] else a
        ab = b - a
        t = np.clip(((cells - a) @ ab) / max(ab @ ab, 1e-12), 0.0, 1.0)
        nearest = a + t[..., None] * ab
        mask |= np.sum((cells - nearest) ** 2, axis=-1) <= radius**2
    return mask, u, v


def in_contact(board, path, radius, tolerance=0.01):
    """Whether a sponge of `radius` centred on `path` touches the board:
    its surface within `tolerance` of the board plane."""
    _, _, out = board.coordinates(path)
    return np.abs(out - radius) <= tolerance
