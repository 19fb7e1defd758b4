"""What `inspect` prints: a text summary of a task model, where each
relation and each orientation axis is tight (the paper's key idea), also
shown on a run's page (`pages`)."""

# Relations whose standard deviation stays below this are reported as
# "tight" by `inspect`, metres.
TIGHT_SIGMA = 0.01
# Orientation axes whose standard deviation stays below this are reported
# as "tight" by `inspect`, degrees.
TIGHT_SIGMA_DEG = 10.0


def describe(model):
    """A text summary of a task model: where each relation and each axis
    of each orientation track is tight."""
    import numpy as np  # on first use: the CLI starts without numpy

    lines = [
        f"duration {model.duration:.2f} s, {model.num_demonstrations} "
        f"demonstrations, bandwidth {model.bandwidth:.3f} s"
        + (f", estimator {model.estimator}" if model.estimator else ""),
    ]
    for name in model.relation_names:
        track = model.relations[name]
        t = track.times
        sigma = np.sqrt(track.variance(t)).max(axis=1)
        k = int(np.argmin(sigma))
        lines.append(
            f"relation {name} - x_E: sigma {sigma.min() * 100:.1f} cm .. "
            f"{sigma.max() * 100:.1f} cm, tightest at t = {t[k]:.2f} s "
            f"(mean {np.round(track.mean(t[k]), 3).tolist()} m)"
        )
        spans = tight_spans(t, sigma < TIGHT_SIGMA)
        lines.append(
            f"  tight (sigma < {TIGHT_SIGMA * 100:.0f} cm): "
            + (", ".join(f"{a:.2f}-{b:.2f} s" for a, b in spans) or "never")
        )
    for name, track in model.orientations.items():
        t = track.times
        sigma = np.degrees(np.sqrt(track.variance(t)))
        frame = "world" if name == "world" else f"object {name}"
        lines.append(f"orientation in {frame} (sigma per axis of that frame):")
        for axis, column in zip("xyz", sigma.T, strict=True):
            spans = tight_spans(t, column < TIGHT_SIGMA_DEG)
            lines.append(
                f"  {axis}: sigma {column.min():.1f} .. {column.max():.1f}"
                f" deg; tight (< {TIGHT_SIGMA_DEG:.0f} deg): "
                + (", ".join(f"{a:.2f}-{b:.2f} s" for a, b in spans) or "never")
            )
    if model.joints is not None:
        t = model.joints.times
        sigma = np.sqrt(model.joints.variance(t))
        lines.append(
            f"joints ({model.joints.dim}): sigma {sigma.min():.3f} .. "
            f"{sigma.max():.3f} rad"
        )
    if model.gripper is not None:
        t = model.gripper.times
        closed = model.gripper.mean(t)[:, 0] >= 0.5
        spans = tight_spans(t, closed)
        lines.append(
            "gripper closed: "
            + (", ".join(f"{a:.2f}-{b:.2f} s" for a, b in spans) or "never")
        )
    return "\n".join(lines)


def tight_spans(t, mask):
    """(start, end) times of each run of True in `mask` over times `t`."""
    spans, start = [], None
    for ti, on in zip(t, mask, strict=True):
        if on and start is None:
            start = ti
        if not on and start is not None:
            spans.append((start, ti))
            start = None
    if start is not None:
        spans.append((start, t[-1]))
    return spans
