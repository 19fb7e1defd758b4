"""The frames of a video file or of a folder of images, with their times.

A video is whatever OpenCV's `VideoCapture` opens (mp4, avi, ...). Its
frames are timed by a sidecar `<video>.timestamps.csv` when one exists,
else by the video's frame rate. The sidecar has a header and one row per
frame that arrived:

    frame,time_s
    0,0.000
    1,0.0334
    3,0.1001      <- frame 2 was lost

`frame` is the frame's index in the video file (0 first), `time_s` the
time it was taken, seconds. Video frames the sidecar does not list count
as lost: the tracker predicts through them. (`cv2.VideoWriter` writes
constant-rate video, so a camera's lost frames can only be said this way.)

A folder of images (png, jpg, bmp, tif, in the order of their names) needs
`timestamps.csv` in the folder (`frame` indexes that order) or a frame
rate.
"""

import csv
from pathlib import Path

import cv2
import numpy as np

from drake_imitation.errors import CaptureError

#: Image files a folder is read from.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def sidecar_path(path):
    """The timestamp sidecar of a video (`<video>.timestamps.csv`) or of an
    image folder (`<folder>/timestamps.csv`)."""
    path = Path(path)
    if path.is_dir():
        return path / "timestamps.csv"
    return path.with_name(path.name + ".timestamps.csv")


def csv_rows(path, header):
    """(line number, row) of each non-blank row of a CSV file after its
    header, which must be `header` (column names).

    Raises:
        CaptureError: naming the file, for a file that cannot be read or
            another header.
    """
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise CaptureError(f"{path}: cannot read ({e.strerror})") from None
    if not rows or [c.strip() for c in rows[0]] != list(header):
        raise CaptureError(f"{path}: the header must be '{','.join(header)}'")
    return [
        (k, row)
        for k, row in enumerate(rows[1:], start=2)
        if row and "".join(row).strip()
    ]


def read_timestamps(path, num_frames=None):
    """mapping frame index -> time (s) of a timestamp CSV (module doc).

    Raises:
        CaptureError: naming the file and the row.
    """
    path = Path(path)
    out, last = {}, None
    for k, row in csv_rows(path, ("frame", "time_s")):
        try:
            frame, t = int(row[0]), float(row[1])
        except (ValueError, IndexError):
            raise CaptureError(
                f"{path}: row {k}: expected 'frame,time_s', got "
                f"{','.join(row)!r}"
            ) from None
        if frame < 0 or (num_frames is not None and frame >= num_frames):
            raise CaptureError(
                f"{path}: row {k}: frame {frame} is not in the video "
                f"(frames 0..{(num_frames or 1) - 1})"
            )
        if not np.isfinite(t):
            raise CaptureError(f"{path}: row {k}: time_s is {t}")
        if last is not None and (frame <= last[0] or t <= last[1]):
            raise CaptureError(
                f"{path}: row {k}: frame {frame} at {t} s does not come "
                f"after frame {last[0]} at {last[1]} s"
            )
        out[frame] = t
        last = (frame, t)
    if len(out) < 2:
        raise CaptureError(f"{path}: needs at least 2 frames, has {len(out)}")
    return out


class VideoFrames:
    """The frames of a video file or an image folder, in order, timed.

    Args:
        path: A video file, or a folder of images.
        timestamps: A timestamp CSV; None: the sidecar (`sidecar_path`)
            if it exists, else the frame rate.
        rate: Frames per second for a folder without timestamps (or to
            override a video's own).

    Attributes:
        path: The source. width, height: pixels. num_frames: frames in the
        file. times: (num_frames,) seconds of every frame (lost ones
        interpolated). arrived: (num_frames,) bool, False where lost.
        timestamps: The timestamp file used, or None.

    Raises:
        CaptureError: The video cannot be opened or read, the folder holds
            no image, the timestamps are bad.
    """

    def __init__(self, path, timestamps=None, rate=None):
        self.path = Path(path)
        if not self.path.exists():
            raise CaptureError(f"{self.path}: no such video file or folder")
        if self.path.is_dir():
            self._images = sorted(
                p
                for p in self.path.iterdir()
                if p.suffix.lower() in IMAGE_SUFFIXES
            )
            if not self._images:
                raise CaptureError(
                    f"{self.path}: the folder holds no image "
                    f"({', '.join(IMAGE_SUFFIXES)})"
                )
            first = self._read_image(0)
            self.height, self.width = first.shape[:2]
            self.num_frames = len(self._images)
            own_rate = None
        else:
            self._images = None
            capture = self._open()
            self.width = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH))
            self.height = int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
            own_rate = float(capture.get(cv2.CAP_PROP_FPS)) or None
            count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
            capture.release()
            self.num_frames = count if count > 0 else None
        if timestamps is None and sidecar_path(self.path).exists():
            timestamps = sidecar_path(self.path)
        self.timestamps = None if timestamps is None else Path(timestamps)
        if self.num_frames is None:  # a stream that does not say its length
            self.num_frames = self._count()
        rate = rate or own_rate
        if self.timestamps is not None:
            stamps = read_timestamps(self.timestamps, self.num_frames)
            index = np.array(sorted(stamps))
            known = np.array([stamps[i] for i in index])
            every = np.arange(self.num_frames)
            period = np.median(np.diff(known) / np.diff(index))
            self.times = np.interp(every, index, known)
            before, after = every < index[0], every > index[-1]
            self.times[before] = known[0] - (index[0] - every[before]) * period
            self.times[after] = known[-1] + (every[after] - index[-1]) * period
            self.arrived = np.isin(every, index)
        else:
            if not rate or not rate > 0:
                raise CaptureError(
                    f"{self.path}: no frame rate: give one, or a "
                    f"timestamp file {sidecar_path(self.path)}"
                )
            self.times = np.arange(self.num_frames) / float(rate)
            self.arrived = np.ones(self.num_frames, dtype=bool)
        if self.num_frames < 2:
            raise CaptureError(f"{self.path}: {self.num_frames} frames")

    @property
    def rate(self):
        """Median frames per second."""
        return float(1.0 / np.median(np.diff(self.times)))

    def _open(self):
        capture = cv2.VideoCapture(str(self.path))
        if not capture.isOpened():
            raise CaptureError(
                f"{self.path}: OpenCV cannot open this video (frame 0)"
            )
        return capture

    def _read_image(self, k):
        image = cv2.imread(str(self._images[k]), cv2.IMREAD_COLOR)
        if image is None:
            raise CaptureError(f"{self._images[k]}: not an image (frame {k})")
        return image

    def _count(self):
        capture, n = self._open(), 0
        while capture.grab():
            n += 1
        capture.release()
        return n

    def frames(self, start=0, stop=None):
        """Yields (index, time s, RGB uint8 (H, W, 3) or None if lost) of
        frames start..stop-1.

        Raises:
            CaptureError: A frame cannot be decoded, or is not of the
                video's size.
        """
        stop = self.num_frames if stop is None else min(stop, self.num_frames)
        capture = None
        if self._images is None:
            capture = self._open()
            for k in range(start):  # seeking is not frame-exact in mp4
                if not capture.grab():
                    raise CaptureError(
                        f"{self.path}: frame {k}: cannot be decoded"
                    )
        try:
            for k in range(start, stop):
                if capture is not None:
                    ok, image = capture.read()
                    if not ok:
                        raise CaptureError(
                            f"{self.path}: frame {k}: cannot be decoded "
                            f"(the file says it has {self.num_frames})"
                        )
                elif self.arrived[k]:
                    image = self._read_image(k)
                if not self.arrived[k]:
                    yield k, float(self.times[k]), None
                    continue
                if image.shape[:2] != (self.height, self.width):
                    raise CaptureError(
                        f"{self.path}: frame {k} is {image.shape[1]}x"
                        f"{image.shape[0]}, the first {self.width}x"
                        f"{self.height}"
                    )
                yield k, float(self.times[k]), image[:, :, ::-1]
        finally:
            if capture is not None:
                capture.release()
