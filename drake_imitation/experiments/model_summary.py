"""What `inspect` prints: a text summary of a task model, where each
relation, each orientation axis and the joints are tight (the paper's key
idea; `core.tightness` is the rule `relations.png` shades), also shown on
a run's page (`pages`)."""


def describe(model):
    """A text summary of a task model: where each relation and each axis
    of each orientation track is tight (`core.tightness`: the rule
    `relations.png` shades)."""
    import numpy as np  # on first use: the CLI starts without numpy

    from drake_imitation.core.tightness import (
        TIGHT_SIGMA_DEG,
        TIGHT_SIGMA_M,
        spans,
    )

    def listed(found):
        return ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in found) or "never"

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
        lines.append(
            f"  tight (sigma < {TIGHT_SIGMA_M * 100:.0f} cm): "
            + listed(spans(t, sigma < TIGHT_SIGMA_M))
        )
    for name, track in model.orientations.items():
        t = track.times
        sigma = np.degrees(np.sqrt(track.variance(t)))
        frame = "world" if name == "world" else f"object {name}"
        lines.append(f"orientation in {frame} (sigma per axis of that frame):")
        for axis, column in zip("xyz", sigma.T, strict=True):
            lines.append(
                f"  {axis}: sigma {column.min():.1f} .. {column.max():.1f}"
                f" deg; tight (< {TIGHT_SIGMA_DEG:.0f} deg): "
                + listed(spans(t, column < TIGHT_SIGMA_DEG))
            )
    if model.joints is not None:
        t = model.joints.times
        sigma = np.sqrt(model.joints.variance(t))
        largest = np.degrees(sigma.max(axis=1))
        lines.append(
            f"joints ({model.joints.dim}): sigma {sigma.min():.3f} .. "
            f"{sigma.max():.3f} rad; tight (every joint < "
            f"{TIGHT_SIGMA_DEG:.0f} deg): "
            + listed(spans(t, largest < TIGHT_SIGMA_DEG))
        )
    if model.gripper is not None:
        t = model.gripper.times
        closed = model.gripper.mean(t)[:, 0] >= 0.5
        lines.append("gripper closed: " + listed(spans(t, closed)))
    return "\n".join(lines)
