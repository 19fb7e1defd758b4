"""The marker tracker's math (Sec. IV-A): from images to marker, compound
and Kalman-filtered poses, with no Drake in it.

`CompoundTracker` holds the fixed settings (the marker rig, the camera's
intrinsics and pose, the filters' noise); a `TrackerState` holds all that
changes from frame to frame. The Drake system that feeds it a camera's
images is `systems.marker_tracker.MarkerTracker`.
"""

import time

import numpy as np

from drake_imitation.core.capture.compounds import (
    MarkerObservation,
    assign_observations,
    compound_corner_points,
    fit_compound_pose,
    fuse_compound,
    invert,
    rotation_angle,
)
from drake_imitation.core.capture.markers import MarkerDetector, to_grey_uint8
from drake_imitation.core.capture.regions import (
    Prediction,
    RegionPolicy,
    plan_regions,
)
from drake_imitation.core.capture.track_state import (
    JointSamples,
    MarkerEstimate,
    TrackedCompound,
    TrackerState,
)
from drake_imitation.core.kernels import (
    fit_surprise,
    information_fusion,
    joint_point,
)
from drake_imitation.errors import ImitationError

#: How long (s) a compound's last pose helps to resolve IPPE's ambiguity.
HISTORY_S = 1.0


#: Reprojection error (px) by which the other IPPE pose may be worse.
AMBIGUITY_PX = 0.5


#: RMS reprojection error (px) of a compound fit above which one of its
#: markers is taken for an outlier (well-seen fits: 0.05-0.3 px).
OUTLIER_PX = 0.8


#: Rotation (rad) of a body between frames that counts as one standard
#: deviation when a fit is chosen by its continuity with the track (over
#: k frames: sqrt(k) times it, a random walk of the angular velocity).
TURN_PER_FRAME = 0.3


#: Frames of a joint point kept (`MarkerTracker` joints), and needed before
#: it is used; its play (m, standard deviation).
JOINT_SAMPLES = 300


JOINT_MIN_SAMPLES = 10


JOINT_PLAY_M = 0.004


#: RMS reprojection error (px) of the best fit above which a compound's
#: markers are not used at all in that frame.
REJECT_PX = 2.0


#: `kernels.fit_surprise`'s joint arguments when there is no joint prior.
_NO_JOINT, _NO_JOINT_COVARIANCE = np.zeros(0), np.zeros((3, 3))


#: Kalman q (m^2/s^3) and initial velocity spread (m/s) of static compounds.
STATIC_PSD = 1e-10


STATIC_VELOCITY_STD = 1e-6


class CompoundTracker:
    """Markers, compounds and filtered positions from camera images: the
    tracker's math, without Drake (`systems.marker_tracker.MarkerTracker`
    runs it on a camera's images in a Diagram).

    For each image: detect the markers (`MarkerDetector`), put each seen
    marker into the world (X_WM = X_WC X_CM, covariances rotated alike),
    fuse each compound's markers by visibility (`fuse_compound`), fit the
    compound's pose to the corners of all its used markers from there
    (`fit_compound_pose`, `_fit`: outlier markers, IPPE's ambiguity), fuse
    a `joints` child's position with the joint point its parent predicts,
    and run each compound's constant-velocity Kalman filter (prediction
    every frame, update when measured). A frame with no pixels (a dropped
    frame) is a prediction only. A marker id of no compound is ignored and
    counted (`TrackerState.stats`).

    All that changes lives in a `TrackerState` (`initial_state`), which
    `process` updates in place; the tracker itself is its fixed settings.

    Args:
        marker_set: The `MarkerSet`.
        camera_matrix: (3, 3) K of the images.
        X_WC: (4, 4) camera pose in the world.
        rate: The camera's frames per second (how far a body may turn or
            move between two frames scales with the frames between them).
        dist_coeffs: Distortion coefficients or None.
        acceleration_psd: q of the Kalman filters (m^2/s^3).
        min_visibility: Markers below it are not fused.
        sigma_px: Corner noise (pixels) for the marker covariances.
        position_floor_m: Standard deviation (m) added to every measured
            position's covariance (unmodelled errors).
        static_compounds: Compounds known not to move (welded objects):
            their filters are constant-position (q and the initial velocity
            spread near zero), so that they average every sighting and
            hold still while hidden instead of drifting on a velocity
            estimated from noise.
        joints: mapping child compound -> parent compound whose body
            origins are joint centres of a chain (the arm: forearm ->
            upper_arm, hand -> forearm): the child's origin is a fixed
            point of the parent's body. The tracker learns that point (the
            median over the last `JOINT_SAMPLES` frames that saw both) and
            uses it as a prior when it chooses between a single marker's
            two poses (`_fit`): the mirrored pose of a hand marker puts the
            wrist 10 cm off the forearm's end.
        regions: A `regions.RegionPolicy` to detect only where the Kalman
            filters predict the compounds (`regions.plan_regions`: the
            whole image when a track is lost or never seen, and
            periodically), or None to search every whole image.
        detector_parameters: mapping of `cv2.aruco.DetectorParameters`
            field -> value over the house's defaults
            (`markers.detector_parameters`; `markers.WEBCAM_PARAMETERS`
            for real cameras' images), or None.
        second_pass_scale: None, or a magnification (e.g. 2) at which a
            second detection pass searches the predicted region of each
            compound in view whose markers the first pass missed (small,
            blurred markers): all of its markers if none was found, else
            those its last measurement used; for those ids only.
    """

    def __init__(
        self,
        marker_set,
        camera_matrix,
        X_WC,
        rate,
        *,
        dist_coeffs=None,
        acceleration_psd=0.5,
        min_visibility=0.05,
        sigma_px=0.3,
        position_floor_m=0.002,
        static_compounds=(),
        joints=None,
        regions=None,
        detector_parameters=None,
        second_pass_scale=None,
    ):
        self._arguments = (marker_set, camera_matrix, X_WC, rate)
        self._settings = dict(
            dist_coeffs=dist_coeffs,
            acceleration_psd=acceleration_psd,
            min_visibility=min_visibility,
            sigma_px=sigma_px,
            position_floor_m=position_floor_m,
            static_compounds=tuple(static_compounds),
            joints=joints,
            regions=regions,
            detector_parameters=detector_parameters,
            second_pass_scale=second_pass_scale,
        )
        self._set = marker_set
        self._policy = regions
        self._second_scale = (
            None if second_pass_scale is None else float(second_pass_scale)
        )
        if self._second_scale is not None and not self._second_scale > 0:
            raise ImitationError(
                f"MarkerTracker: second_pass_scale must be positive, got "
                f"{second_pass_scale}"
            )
        self._points = {
            n: compound_corner_points(c, c.ids)
            for n, c in marker_set.compounds.items()
        }
        # Constants of every frame's fits: each marker's corners and
        # X_MS = X_SM^-1.
        self._marker_points = {
            i: compound_corner_points(c, [i])
            for c in marker_set.compounds.values()
            for i in c.ids
        }
        # (compound, marker ids) -> (corners and starts, fits) of the last
        # compound fit (`_fit_pose`).
        self._last_fits = {}
        self._X_MS = {}
        for c in marker_set.compounds.values():
            self._X_MS.update(c.X_MS)
        self._joints = dict(joints or {})
        for child, parent in self._joints.items():
            if (
                child not in marker_set.compounds
                or parent not in marker_set.compounds
            ):
                raise ImitationError(
                    f"MarkerTracker: joint {child!r} -> {parent!r} names a "
                    f"compound not in the marker set "
                    f"({sorted(marker_set.compounds)})"
                )
        self._K = np.ascontiguousarray(camera_matrix, dtype=float)
        self._D = None if dist_coeffs is None else np.asarray(dist_coeffs)
        self._X_WC = np.asarray(X_WC, dtype=float)
        self._rate = float(rate)
        self._owners = marker_set.owners
        self._lengths = marker_set.lengths
        self._detector = MarkerDetector(
            marker_set.dictionary,
            sigma_px=sigma_px,
            parameters=detector_parameters,
        )
        self._X_CW = invert(self._X_WC)
        self._R_CW = self._X_WC[:3, :3].T.copy()
        # (6, 6) rotating a pose covariance from the camera to the world.
        self._A_WC = np.zeros((6, 6))
        self._A_WC[:3, :3] = self._A_WC[3:, 3:] = self._X_WC[:3, :3]
        self._min_visibility = float(min_visibility)
        self._floor = float(position_floor_m) ** 2 * np.eye(3)
        self._joint_extra = JOINT_PLAY_M**2 * np.eye(3) + self._floor
        self._names = list(marker_set.compounds)
        self._q = float(acceleration_psd)
        self._static = set(static_compounds)
        unknown = self._static - set(self._names)
        if unknown:
            raise ImitationError(
                f"MarkerTracker: static compounds {sorted(unknown)} are not "
                f"in the marker set ({self._names})"
            )

    @property
    def marker_set(self):
        """The `MarkerSet` it tracks."""
        return self._set

    @property
    def camera_matrix(self):
        """(3, 3) K of its images."""
        return self._K.copy()

    @property
    def X_WC(self):
        """(4, 4) the camera's pose in the world."""
        return self._X_WC.copy()

    @property
    def detector(self):
        """Its `MarkerDetector`."""
        return self._detector

    def with_settings(self, **changes):
        """A new `CompoundTracker` with the same rig, camera and settings
        but for `changes`: its arguments by name (e.g. `regions=`, or
        `camera_matrix=` for resized images)."""
        arguments = dict(
            zip(
                ("marker_set", "camera_matrix", "X_WC", "rate"),
                self._arguments,
                strict=True,
            )
        )
        unknown = set(changes) - set(self._settings) - set(arguments)
        if unknown:
            raise ImitationError(
                f"CompoundTracker: no setting {sorted(unknown)} (settings: "
                f"{sorted([*arguments, *self._settings])})"
            )
        merged = {**arguments, **self._settings, **changes}
        return CompoundTracker(**merged)

    @property
    def names(self):
        """The compounds' names, in the marker set's order."""
        return list(self._names)

    def initial_state(self):
        """A `TrackerState` before the first image."""
        state = TrackerState(self._names)
        for n, f in state.filters.items():
            f.q = STATIC_PSD if n in self._static else self._q
            if n in self._static:
                f.initial_velocity_std = STATIC_VELOCITY_STD
        return state

    def compounds(self, state):
        """mapping name -> `TrackedCompound` of `state`."""
        out = {}
        for n in self._names:
            f = state.filters[n]
            last = state.compounds.get(n)
            out[n] = TrackedCompound(
                X_WS=None if last is None else last["X_WS"],
                visibility=0.0 if last is None else last["visibility"],
                covariance=None if last is None else last["covariance"],
                seen=False if last is None else last["seen"],
                position=f.position,
                position_covariance=(f.position_covariance),
                frames=state.stats["frames"],
                frames_lost=state.stats.get("lost_" + n, 0),
                marker_ids=() if last is None else last["marker_ids"],
                measurement=None if last is None else last.get("measurement"),
            )
        return out

    @staticmethod
    def filtered(state):
        """mapping name -> ((3,) position m, (3, 3) covariance m^2) of the
        Kalman filters (zeros and a unit covariance before the first
        sighting)."""
        return {
            n: (f.position, f.position_covariance)
            for n, f in state.filters.items()
        }

    def process(self, state, pixels, t):
        """Processes one image at time t into `state` (a `TrackerState`).

        Args:
            state: The `TrackerState`, updated in place.
            pixels: (H, W, 3 or 4) uint8 image, or an empty array for a
                dropped frame.
            t: The image's time, seconds.
        """
        start = time.perf_counter()
        dt = 0.0 if state.last_time is None else max(0.0, t - state.last_time)
        state.last_time = t
        state.stats["frames"] += 1
        state.stats["frame_time"] = t
        for f in state.filters.values():
            f.predict(dt)
        pixels = np.asarray(pixels)
        observations, detections = [], []
        if pixels.size == 0:
            state.stats["frames_dropped"] += 1
        else:
            detections, unknown = self._detect(state, pixels)
            state.stats["unknown_markers"] += len(unknown)
            for d in detections:
                observations.append(
                    MarkerObservation(
                        id=d.id,
                        X_WM=self._choose_pose(state, d, t),
                        visibility=d.visibility,
                        covariance=self._to_world(d.covariance),
                    )
                )
        state.detections = detections
        by_id = {d.id: d for d in detections}
        single = {o.id: o for o in observations}
        state.markers = {}
        by_compound, _ = assign_observations(observations, self._owners)
        for n in self._names:
            self._track_compound(
                state, n, t, by_compound.get(n, []), by_id, single
            )
        for i, o in single.items():
            if i not in state.markers:  # too poorly seen to be used
                state.markers[i] = MarkerEstimate(
                    o.X_WM,
                    o.visibility,
                    o.covariance,
                    X_WM_single=o.X_WM,
                    used=False,
                )
        state.markers = dict(sorted(state.markers.items()))
        state.stats["processing_s"] += time.perf_counter() - start
        return state

    def regions(self, state, image_size):
        """`regions.plan_regions` for the next image of `image_size`
        (width, height) from `state`'s predictions: (regions or None for
        the whole image, mapping compound -> its own `Region` or None).
        With no `RegionPolicy`, the whole image and the regions of a
        default one (where the second pass looks)."""
        policy = self._policy or RegionPolicy(full_frame_every=1)
        predictions = {}
        for n, f in state.filters.items():
            last = state.compounds.get(n)
            if not f.initialized or last is None:
                predictions[n] = None
                continue
            now = state.last_time if state.last_time is not None else 0.0
            predictions[n] = Prediction(
                f.position,
                f.position_covariance,
                self._points[n],
                rotation=last["X_WS"][:3, :3],
                # A static compound does not turn.
                frames_unseen=0.0
                if n in self._static
                else max(1.0, (now - last.get("time", now)) * self._rate),
            )
        return plan_regions(
            policy,
            predictions,
            self._X_CW,
            self._K,
            image_size,
            state.frames_since_full,
        )

    def _detect(self, state, pixels):
        """Detections (and unknown ids) of one image: the whole image or
        the predicted regions, then the second pass where a compound in
        view was not found."""
        grey = to_grey_uint8(pixels)
        size = (grey.shape[1], grey.shape[0])
        if self._policy is None and self._second_scale is None:
            return self._detector.detect(
                grey, self._K, self._D, self._lengths, return_unknown=True
            )
        regions, per_body = self.regions(state, size)
        detections, unknown = self._detector.detect(
            grey,
            self._K,
            self._D,
            self._lengths,
            return_unknown=True,
            regions=regions,
        )
        if self._policy is not None:
            stats = state.stats
            if regions is None:
                state.frames_since_full = 0
                stats["full_frames"] = stats.get("full_frames", 0) + 1
            else:
                state.frames_since_full += 1
                stats["region_pixels"] = stats.get("region_pixels", 0) + sum(
                    r.area for r in regions
                )
        if self._second_scale is None:
            return detections, unknown
        found = {d.id for d in detections}
        for n, f in state.filters.items():
            region = per_body.get(n)
            if not f.initialized or region is None or region.area == 0:
                continue
            missing = self._missing(state, n, found)
            if not missing:
                continue
            more = self._detector.detect(
                grey,
                self._K,
                self._D,
                self._lengths,
                regions=[region],
                scale=self._second_scale,
                ids=missing,
            )
            if more:
                state.stats["second_pass_markers"] = state.stats.get(
                    "second_pass_markers", 0
                ) + len(more)
                detections.extend(more)
                found.update(d.id for d in more)
        detections.sort(key=lambda d: d.id)
        return detections, unknown

    def _missing(self, state, name, found):
        """The compound's markers predicted in view but not in `found`:
        those its last measurement used (seen then, so facing the camera
        now unless it turned), or all of them if none was found now."""
        ids = set(self._set.compounds[name].ids)
        if not found & ids:
            return sorted(ids)
        last = state.compounds.get(name) or {}
        return sorted(set(last.get("marker_ids", ())) - found)

    def _track_compound(self, state, n, t, observations, by_id, single):
        """One compound in one frame: fuse, fit, chain, filter."""
        compound = self._set.compounds[n]
        estimate = fuse_compound(
            observations, compound, min_visibility=self._min_visibility
        )
        last = state.compounds.get(n)
        fit = None
        # Once per compound and frame (the fit needs it in the camera frame).
        joint = self._joint_prior_world(state, n, t)
        if estimate is not None:
            fit = self._fit(
                state,
                n,
                estimate,
                [by_id[i] for i in estimate.marker_ids],
                t,
                joint=self._in_camera(joint),
            )
            if fit is not None and fit.rms_px > REJECT_PX:
                # Corners no pose explains (a marker half hidden): no
                # measurement this frame rather than a wrong one.
                state.stats["rejected_" + n] = (
                    state.stats.get("rejected_" + n, 0) + 1
                )
                estimate = None
        if estimate is None:
            state.stats["lost_" + n] = state.stats.get("lost_" + n, 0) + 1
            if last is None:
                return
            measurement = None
            if joint is not None:
                # Hidden, but its parent was seen: its origin is where the
                # joint is.
                measurement = (t, joint[0], joint[1])
                state.filters[n].update(joint[0], joint[1])
            state.compounds[n] = dict(
                last,
                seen=False,
                visibility=0.0,
                marker_ids=(),
                measurement=measurement,
            )
            return
        X_WS, covariance = estimate.X_WS, estimate.covariance
        rms = max(by_id[i].reprojection_error_px for i in estimate.marker_ids)
        if fit is not None:
            X_WS = self._X_WC @ fit.X_CS
            covariance = self._to_world(fit.covariance)
            rms = fit.rms_px
        parent = self._joints.get(n)
        if parent is not None and self._parent_seen(state, parent, t):
            point = invert(state.compounds[parent]["X_WS"]) @ np.append(
                X_WS[:3, 3], 1
            )
            samples = state.joints.get(n)
            if samples is None:
                samples = state.joints[n] = JointSamples(JOINT_SAMPLES)
            samples.append(point[:3])
        z, R = X_WS[:3, 3], covariance[3:, 3:] + self._floor
        if joint is not None:
            # The joint's prediction and the markers' measurement, fused in
            # information form: a lone marker's distance along the ray is
            # its weak direction, the parent's pose fixes it.
            z, R = information_fusion(
                np.ascontiguousarray(z), np.ascontiguousarray(R), *joint
            )
            X_WS = X_WS.copy()
            X_WS[:3, 3] = z
        for i in estimate.marker_ids:
            o = single[i]
            state.markers[i] = MarkerEstimate(
                X_WS @ compound.X_SM[i],
                o.visibility,
                o.covariance,
                X_WM_single=o.X_WM,
            )
        state.filters[n].update(z, R)
        state.compounds[n] = dict(
            X_WS=X_WS,
            visibility=estimate.visibility,
            covariance=covariance,
            seen=True,
            marker_ids=estimate.marker_ids,
            time=t,
            rms_px=rms,
            measurement=(t, z, R),
        )

    @staticmethod
    def _parent_seen(state, parent, t):
        seen = state.compounds.get(parent)
        return (
            seen is not None
            and seen.get("time") == t
            and bool(seen.get("seen"))
        )

    def _joint_prior_world(self, state, name, t):
        """(position (3,), covariance (3, 3)) in the world of the
        compound's origin as its parent's joint point, or None (no parent,
        parent not seen in this frame, too few samples)."""
        parent = self._joints.get(name)
        samples = state.joints.get(name, ())
        if (
            parent is None
            or len(samples) < JOINT_MIN_SAMPLES
            or not self._parent_seen(state, parent, t)
        ):
            return None
        seen = state.compounds[parent]
        point = samples.median()
        X_WP = seen["X_WS"]
        # The parent's pose uncertainty carried to the point, plus the
        # joint's own play (and the error of the learned point).
        return joint_point(X_WP, seen["covariance"], point, self._joint_extra)

    def _in_camera(self, joint):
        """A `_joint_prior_world` result in the camera frame (None stays
        None)."""
        if joint is None:
            return None
        R_CW = self._R_CW
        return (R_CW @ (joint[0] - self._X_WC[:3, 3]), R_CW @ joint[1] @ R_CW.T)

    def _to_world(self, covariance):
        """A (6, 6) camera-frame pose covariance in the world frame."""
        A = self._A_WC
        return A @ covariance @ A.T

    def _fit(self, state, name, estimate, detections, t, *, joint=None):
        """The compound's pose fitted to all its seen markers' corners
        (`fit_compound_pose`), or None if no start converged.

        Starts: the interpolated pose and, per marker, both IPPE poses
        carried to the body. If the best fit of several markers leaves more
        than `OUTLIER_PX`, each marker is left out in turn (a marker whose
        corners disagree with the others': half hidden or edge-on). If the
        compound was seen within `HISTORY_S`, the fit (of those within
        `REJECT_PX`) of least surprise is taken: its excess squared
        reprojection error over the best fit's (in units of the corner
        noise) plus the squared Mahalanobis distance of its position from
        the Kalman prediction plus its squared turn from the last rotation
        (in units of `TURN_PER_FRAME` per frame), i.e. -2 log of its
        posterior up to a constant. This resolves a single marker's
        two-fold IPPE ambiguity, whose mirrored pose can fit slightly-off
        corners better. Otherwise the best fit.
        """
        X_CW = self._X_CW
        starts = [X_CW @ estimate.X_WS]
        # Several markers: their joint fit has one clear minimum, found
        # from the interpolated pose or the most visible marker's; one
        # marker: both of its IPPE poses.
        best = max(detections, key=lambda d: d.visibility)
        for d in detections if len(detections) == 1 else [best]:
            X_MS = self._X_MS[d.id]
            starts.append(d.X_CM @ X_MS)
            if d.X_CM_alternative is not None and len(detections) == 1:
                starts.append(d.X_CM_alternative @ X_MS)
        corners = {d.id: d.corners for d in detections}
        fits = self._fit_pose(name, corners, starts)
        if not fits:
            return None
        if len(corners) > 1 and fits[0].rms_px > OUTLIER_PX:
            # A marker that disagrees with the others (its corners are
            # wrong: half hidden, or too oblique): leave each out in turn.
            for d in detections:
                rest = {i: c for i, c in corners.items() if i != d.id}
                fits += self._fit_pose(name, rest, starts)
            fits.sort(
                key=lambda f: (
                    f.rms_px > OUTLIER_PX,
                    -len(f.marker_ids),
                    f.rms_px,
                )
            )
            fits = [f for f in fits if f.marker_ids == fits[0].marker_ids]
        last = state.compounds.get(name)
        track = state.filters[name]
        if (
            len(fits) > 1
            and joint is not None
            and (last is None or t - last.get("time", -np.inf) > HISTORY_S)
        ):
            p_joint, P_joint = joint
            plausible = [f for f in fits if f.rms_px <= REJECT_PX] or fits[:1]
            if len(plausible) == 1:
                return plausible[0]

            def off_joint(f):
                d = f.X_CS[:3, 3] - p_joint
                return float(
                    d @ np.linalg.solve(P_joint + f.covariance[3:, 3:], d)
                )

            return min(plausible, key=off_joint)
        if (
            len(fits) == 1
            or last is None
            or not track.initialized
            or t - last.get("time", -np.inf) > HISTORY_S
        ):
            return fits[0]
        plausible = [f for f in fits if f.rms_px <= REJECT_PX] or fits[:1]
        if len(plausible) == 1:
            return plausible[0]
        # Seen before: the fit that explains the corners and continues the
        # track best (a body cannot turn over in one frame, nor jump).
        R_last = X_CW[:3, :3] @ last["X_WS"][:3, :3]
        p_pred = X_CW[:3, :3] @ track.position + X_CW[:3, 3]
        P_pred = X_CW[:3, :3] @ track.position_covariance @ X_CW[:3, :3].T
        S_pred = P_pred + self._floor
        frames = max(1.0, (t - last["time"]) * self._rate)
        sigma = max(self._detector.sigma_px, fits[0].rms_px)
        turn_scale = TURN_PER_FRAME * np.sqrt(frames)
        joint_p, joint_P = (
            (_NO_JOINT, _NO_JOINT_COVARIANCE) if joint is None else joint
        )

        def surprise(f):
            corners = 2 * 4 * len(f.marker_ids)
            misfit = corners * (f.rms_px**2 - fits[0].rms_px ** 2) / sigma**2
            return fit_surprise(
                f.X_CS,
                f.covariance,
                misfit,
                p_pred,
                S_pred,
                R_last,
                turn_scale,
                joint_p,
                joint_P,
            )

        return min(plausible, key=surprise)

    def _fit_pose(self, name, corners, starts):
        """`fit_compound_pose` of compound `name` (a new list). Corners
        and starts that are those of its last call, to the bit (a still
        object in a rendered scene), have its fits: the last call's of
        each compound and marker subset is kept."""
        ids = tuple(sorted(corners))
        key = (
            b"".join(np.asarray(corners[i], dtype=float).tobytes() for i in ids)
            + b"".join(np.asarray(X, dtype=float).tobytes() for X in starts),
            self._detector.sigma_px,
        )
        last = self._last_fits.get((name, ids))
        if last is not None and last[0] == key:
            return list(last[1])
        fits = fit_compound_pose(
            self._set.compounds[name],
            corners,
            self._K,
            self._D,
            starts,
            sigma_px=self._detector.sigma_px,
            object_points=self._marker_points,
        )
        self._last_fits[(name, ids)] = (key, tuple(fits))
        return fits

    def _choose_pose(self, state, detection, t):
        """X_WM of a detection, resolving IPPE's two-fold ambiguity.

        Of the two square-marker solutions, the one whose implied body
        rotation is nearer the compound's last one (if seen within
        `HISTORY_S`) is taken, as long as its reprojection error is within
        `AMBIGUITY_PX` of the best; otherwise the best-fitting one.
        """
        X = self._X_WC @ detection.X_CM
        if detection.X_CM_alternative is None or (
            detection.alternative_error_px
            > detection.reprojection_error_px + AMBIGUITY_PX
        ):
            return X
        name = self._owners.get(detection.id)
        last = state.compounds.get(name)
        if last is None or t - last.get("time", -np.inf) > HISTORY_S:
            return X
        X_alt = self._X_WC @ detection.X_CM_alternative
        X_MS = self._X_MS[detection.id]
        R_last = last["X_WS"][:3, :3]
        angle = rotation_angle(R_last.T @ (X @ X_MS)[:3, :3])
        angle_alt = rotation_angle(R_last.T @ (X_alt @ X_MS)[:3, :3])
        return X_alt if angle_alt < angle else X
