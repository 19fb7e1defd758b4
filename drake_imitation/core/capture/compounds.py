"""Marker compounds and their fusion (Sec. IV-A), pure numpy.

A compound is a rigid set of markers with known poses X_SM in the frame S
of the body they are fixed to. On the demonstrator's upper arm, forearm and
hand it is the paper's cuff of 4 markers on 4 mutually orthogonal faces
around the segment's long axis, so that from any side one marker (rarely
two) is seen; on an object it is one or more markers.

Each seen marker m gives the body's pose X_WS = X_WM X_SM^-1. With several
seen, the estimates are interpolated by the markers' degrees of visibility
(`core.capture.markers`): with normalised weights w_i, positions are
averaged linearly and rotations by slerp (for two markers exactly
slerp(R_1, R_2, w_2); more are folded in one by one, each with its share of
the accumulated weight).

Pose covariances are 6x6 over (rotation, translation) perturbations in the
world frame, X' = (exp([w]) R, p + dp), radians and metres.

The interpolation is the pose-level fusion; `fit_compound_pose` is the
pixel-level one: a single PnP over the corners of every seen marker of the
compound at once (their geometry in S is known), started from the
interpolated pose. One marker's distance is only as good as its apparent
size (a 0.1 px error of the corners of a 25 px marker at 1.5 m moves it by
about 1 cm along the ray); two markers on orthogonal faces of a cuff span
depth and width, and fix the distance several times better (measured on
the pick-and-place images: forearm seen through two markers 8.7 cm RMS
interpolated, 0.75 cm fitted).
"""

import dataclasses
import functools
import math
from collections.abc import Mapping

import cv2
import numpy as np

from drake_imitation.core.kernels import (
    NEW,
    fused_pose,
    lm_pose,
    pose_covariance,
)
from drake_imitation.core.kernels import (
    slerp as compiled_slerp,  # `slerp` below takes any array-like
)
from drake_imitation.errors import ImitationError

#: Largest difference of any entry of two initial poses (4 x 4: rotation,
#: metres) by which `fit_compound_pose` takes them for one: LM converges
#: from both to the same minimum.
SAME_START = 1e-9

#: Most Levenberg-Marquardt iterations of one start (`kernels.lm_pose`
#: stops sooner once a step moves the pose by less than 1e-10).
LM_ITERATIONS = 30


def rotation_about(axis, angle):
    """(3, 3) rotation by `angle` (rad) about the unit vector `axis`."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def transform(R=None, p=None):
    """(4, 4) homogeneous transform from a rotation and a translation."""
    X = np.eye(4)
    if R is not None:
        X[:3, :3] = R
    if p is not None:
        X[:3, 3] = p
    return X


def invert(X):
    """Inverse of a (4, 4) rigid transform."""
    out = np.eye(4)
    R = X[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ X[:3, 3]
    return out


def slerp(R0, R1, s):
    """Rotation a fraction `s` in [0, 1] of the way from R0 to R1 (3x3)
    (`kernels.slerp`, which the compound fusion runs compiled)."""
    return compiled_slerp(
        np.ascontiguousarray(R0, dtype=float),
        np.ascontiguousarray(R1, dtype=float),
        float(s),
    )


def rotation_angle(R):
    """Angle (rad) of a rotation matrix."""
    trace = float(R[0, 0]) + float(R[1, 1]) + float(R[2, 2])
    return math.acos(min(1.0, max(-1.0, (trace - 1) / 2)))


@dataclasses.dataclass(frozen=True)
class MarkerCompound:
    """A rigid set of markers on one body.

    Attributes:
        name: Name of the compound (the segment or object it tracks).
        X_SM: mapping marker id -> (4, 4) pose of the marker in the body
            frame S (metres).
        lengths: mapping marker id -> side of its black square (metres).
    """

    name: str
    X_SM: Mapping
    lengths: Mapping

    def __post_init__(self):
        if not self.X_SM:
            raise ImitationError(f"compound {self.name!r} has no marker")
        if set(self.X_SM) != set(self.lengths):
            raise ImitationError(
                f"compound {self.name!r}: marker ids of poses "
                f"{sorted(self.X_SM)} and of lengths {sorted(self.lengths)} "
                "differ"
            )
        for i, X in self.X_SM.items():
            X = np.asarray(X, dtype=float)
            R = X[:3, :3] if X.shape == (4, 4) else None
            if R is None or not np.allclose(R.T @ R, np.eye(3), atol=1e-6):
                raise ImitationError(
                    f"compound {self.name!r}: marker {i}: X_SM must be a 4x4 "
                    "rigid transform"
                )
            if not self.lengths[i] > 0:
                raise ImitationError(
                    f"compound {self.name!r}: marker {i}: length must be "
                    f"positive, got {self.lengths[i]}"
                )

    @property
    def ids(self):
        """The compound's marker ids, sorted."""
        return sorted(self.X_SM)

    @functools.cached_property
    def X_MS(self):
        """mapping marker id -> (4, 4) X_MS = X_SM^-1 (computed once: the
        tracker needs them in every frame). Read-only arrays."""
        out = {}
        for i, X in self.X_SM.items():
            out[i] = invert(np.asarray(X, dtype=float))
            out[i].flags.writeable = False
        return out


def cuff_compound(
    name, ids, *, half_width, axial_offset, marker_length, axis_direction=-1.0
):
    """The paper's compound: 4 markers on 4 orthogonal faces of a segment.

    The segment's long axis is the body's z axis (the human arm's links
    point along -z); the markers sit at z = `axis_direction` *
    `axial_offset` on the faces +x, +y, -x, -y of a square of half-width
    `half_width` around that axis, each facing outwards, its printed "up"
    (+y of M) along +z of S.

    Args:
        name: Compound name.
        ids: 4 marker ids, for the faces +x, +y, -x, -y.
        half_width: Distance (m) from the axis to each marker's face.
        axial_offset: Distance (m) along the axis from the body origin.
        marker_length: Side of each black square (m).
        axis_direction: +1 or -1, which way along z the segment extends.

    Returns:
        A `MarkerCompound`.
    """
    ids = [int(i) for i in ids]
    if len(ids) != 4 or len(set(ids)) != 4:
        raise ImitationError(
            f"compound {name!r}: a cuff needs 4 distinct ids, got {ids}"
        )
    z = np.array([0.0, 0.0, 1.0])
    X_SM = {}
    for k, marker_id in enumerate(ids):
        phi = 0.5 * np.pi * k
        normal = np.array([np.cos(phi), np.sin(phi), 0.0])
        # M: x = z_S x normal ... so that (x, y=z_S, z=normal) is right-handed.
        x = np.cross(z, normal)
        R = np.column_stack([x, z, normal])
        p = half_width * normal + axis_direction * axial_offset * z
        X_SM[marker_id] = transform(R, p)
    return MarkerCompound(name, X_SM, {i: float(marker_length) for i in ids})


@dataclasses.dataclass
class MarkerObservation:
    """One marker's pose in the world, as the tracker measured it.

    Attributes:
        id: Marker id.
        X_WM: (4, 4) marker pose in the world (metres).
        visibility: Degree of visibility in [0, 1].
        covariance: (6, 6) covariance of (rotation, translation) in the
            world frame (rad^2, m^2), or None.
    """

    id: int
    X_WM: np.ndarray
    visibility: float
    covariance: np.ndarray = None


@dataclasses.dataclass
class CompoundEstimate:
    """A compound's (body's) pose from one image.

    Attributes:
        X_WS: (4, 4) body pose in the world.
        visibility: Sum of the used markers' visibilities (>= 0).
        covariance: (6, 6) covariance of (rotation, translation) in the
            world frame, or None if the markers carried none.
        marker_ids: The markers used.
    """

    X_WS: np.ndarray
    visibility: float
    covariance: np.ndarray
    marker_ids: tuple


def fuse_compound(observations, compound, *, min_visibility=0.0):
    """The body's pose from the seen markers of one compound.

    Args:
        observations: iterable of `MarkerObservation` of this compound's
            markers (ids of other compounds are the caller's business: see
            `assign_observations`).
        compound: The `MarkerCompound`.
        min_visibility: Markers with a lower visibility are not used.

    Returns:
        (X_WS (4, 4), visibility) as part of a `CompoundEstimate`, or None if
        no usable marker was seen.

    Raises:
        ImitationError: An observation's id is not in the compound (a
            configuration error: the caller mapped it here).
    """
    used = []
    for obs in observations:
        if obs.id not in compound.X_SM:
            raise ImitationError(
                f"marker {obs.id} does not belong to compound "
                f"{compound.name!r} (ids {compound.ids})"
            )
        if obs.visibility > min_visibility and np.isfinite(obs.X_WM).all():
            used.append(obs)
    if not used:
        return None
    inverses = compound.X_MS
    used.sort(key=lambda o: -o.visibility)
    has_cov = all(o.covariance is not None for o in used)
    if len(used) == 1:
        weights = _ONE  # exactly 1
    else:
        weights = np.array([max(o.visibility, 1e-12) for o in used])
        weights /= weights.sum()
    X_WS, cov = fused_pose(
        np.array([o.X_WM for o in used], dtype=float),
        np.array([inverses[o.id] for o in used]),
        weights,
        np.array([o.covariance for o in used], dtype=float)
        if has_cov
        else np.zeros((len(used), 6, 6)),
        has_cov,
    )
    return CompoundEstimate(
        X_WS=X_WS,
        visibility=float(sum(o.visibility for o in used)),
        covariance=cov if has_cov else None,
        marker_ids=tuple(o.id for o in used),
    )


#: `fused_pose`'s weights of a lone marker.
_ONE = np.ones(1)


def marker_owners(compounds):
    """mapping marker id -> compound name.

    Raises:
        ImitationError: One id is in two compounds.
    """
    owner = {}
    for c in compounds:
        for i in c.ids:
            if i in owner:
                raise ImitationError(
                    f"marker {i} is in both compounds {owner[i]!r} and "
                    f"{c.name!r}"
                )
            owner[i] = c.name
    return owner


def assign_observations(observations, owners):
    """Sorts observations by compound; ids of no compound are counted.

    A marker in the image that belongs to nothing is the world's business
    (a stray marker in the scene), not an error.

    Args:
        observations: iterable of `MarkerObservation`.
        owners: mapping marker id -> compound name (`marker_owners`).

    Returns:
        (mapping compound name -> list of observations, number ignored).
    """
    out = {name: [] for name in set(owners.values())}
    ignored = 0
    for obs in observations:
        name = owners.get(obs.id)
        if name is None:
            ignored += 1
        else:
            out[name].append(obs)
    return out, ignored


@dataclasses.dataclass
class CompoundFit:
    """A compound's pose fitted to the corners of its seen markers.

    Attributes:
        X_CS: (4, 4) body pose in the camera frame.
        rms_px: RMS reprojection error of all corners (pixels).
        covariance: (6, 6) covariance of (rotation, translation) of X_CS in
            the camera frame (rad^2, m^2), from an isotropic corner noise
            max(sigma_px, rms_px).
        marker_ids: The markers whose corners were fitted.
    """

    X_CS: np.ndarray
    rms_px: float
    covariance: np.ndarray
    marker_ids: tuple


def compound_corner_points(compound, marker_ids):
    """(4 n, 3) corners (OpenCV's order) of the markers in the body frame."""
    from drake_imitation.core.capture.markers import marker_object_points

    out = []
    for i in marker_ids:
        X = np.asarray(compound.X_SM[i], dtype=float)
        P = marker_object_points(compound.lengths[i])
        out.append(P @ X[:3, :3].T + X[:3, 3])
    return np.concatenate(out)


def fit_compound_pose(
    compound,
    corners,
    camera_matrix,
    dist_coeffs,
    initial_poses,
    *,
    sigma_px=0.3,
    max_distance=50.0,
    object_points=None,
):
    """Joint PnP of one compound over all corners of its seen markers.

    Levenberg-Marquardt from each initial pose (`kernels.lm_pose`
    without lens distortion, OpenCV's `solvePnPRefineLM` with it; once: a
    start within `SAME_START` of an earlier one is not solved again);
    distinct converged poses are returned, best first. A single
    marker has two nearly equal minima (IPPE's mirrored tilts): pass both
    as initial poses and let the caller choose (history).

    Args:
        compound: The `MarkerCompound`.
        corners: mapping marker id -> (4, 2) pixel corners (OpenCV's order).
        camera_matrix: (3, 3) K. dist_coeffs: distortion or None.
        initial_poses: iterable of (4, 4) X_CS guesses.
        sigma_px: Corner noise (pixels) for the covariance.
        max_distance: Fits farther than this (m) or behind the camera are
            discarded (diverged).
        object_points: mapping marker id -> (4, 3) its corners in S
            (`compound_corner_points` of that marker alone, which a caller
            fitting every frame keeps), or None to compute them.

    Returns:
        list of `CompoundFit`, lowest `rms_px` first (empty if none
        converged).

    Raises:
        ImitationError: A marker id of `corners` is not in the compound.
    """
    initial_poses = list(initial_poses)
    ids = sorted(int(i) for i in corners)
    for i in ids:
        if i not in compound.X_SM:
            raise ImitationError(
                f"marker {i} does not belong to compound {compound.name!r} "
                f"(ids {compound.ids})"
            )
    if not ids:
        return []
    obj = (
        compound_corner_points(compound, ids)
        if object_points is None
        else np.concatenate([object_points[i] for i in ids])
    )
    img = np.concatenate(
        [np.asarray(corners[i], dtype=float).reshape(4, 2) for i in ids]
    )
    K = np.ascontiguousarray(camera_matrix, dtype=float)
    D = (
        np.zeros(5)
        if dist_coeffs is None
        else np.asarray(dist_coeffs, dtype=float).ravel()
    )
    pinhole = not D.any()
    sigma_px = float(sigma_px)
    fits, tried = [], []
    fitted = np.empty((len(initial_poses), 4, 4))
    for X0 in initial_poses:
        X0 = np.asarray(X0, dtype=float)
        if any(np.abs(X0 - X).max() < SAME_START for X in tried):
            # The same start again (a lone marker's pose reached two ways):
            # the same minimum, which the duplicate test below would drop.
            continue
        tried.append(X0)
        if pinhole:
            status, X, rms = lm_pose(
                K,
                np.ascontiguousarray(X0),
                obj,
                img,
                max_distance,
                fitted[: len(fits)],
                LM_ITERATIONS,
            )
            if status == NEW:
                cov = pose_covariance(
                    K,
                    X[:3, :3].copy(),
                    X[:3, 3].copy(),
                    obj,
                    max(sigma_px, rms),
                )
                fitted[len(fits)] = X
                fits.append(CompoundFit(X, rms, cov, tuple(ids)))
            continue
        rvec = cv2.Rodrigues(np.ascontiguousarray(X0[:3, :3]))[0]
        tvec = X0[:3, 3].reshape(3, 1).copy()
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, D, rvec, tvec)
        R = cv2.Rodrigues(rvec)[0]
        t = tvec.ravel()
        if (
            not (np.isfinite(R).all() and np.isfinite(t).all())
            or t[2] <= 0
            or np.linalg.norm(t) > max_distance
        ):
            continue
        if any(
            rotation_angle(R.T @ f.X_CS[:3, :3]) < 1e-3
            and np.linalg.norm(t - f.X_CS[:3, 3]) < 1e-4
            for f in fits
        ):
            continue
        proj, _ = cv2.projectPoints(obj, rvec, tvec, K, D)
        rms = float(
            np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1)))
        )
        cov = pose_covariance(K, R, t, obj, max(sigma_px, rms))
        fits.append(CompoundFit(transform(R, t), rms, cov, tuple(ids)))
    fits.sort(key=lambda f: f.rms_px)
    return fits
