"""Which reader a demonstration file needs, by what the path is.

- `.npz`: our own format (`Demonstration.load`), one demonstration;
- `.csv`: a recording, one demonstration (`Demonstration.from_csv`);
- a ROS bag: a ROS 1 `.bag` file, or a ROS 2 bag folder (with its
  `metadata.yaml`; its `.db3` or `.mcap` file stands for it), one
  demonstration per segment of the bag mapping (`bags`).
"""

import os
from pathlib import Path

from drake_imitation.errors import ImitationError

#: What `read_demonstrations` reads, for messages.
KINDS = (
    ".npz, .csv, or a ROS bag (.bag, a ROS 2 bag folder with metadata.yaml, "
    "or its .db3 or .mcap file)"
)


def is_bag(path: str | os.PathLike) -> bool:
    """Whether `path` names a ROS 1 or ROS 2 bag."""
    path = Path(path)
    if path.is_dir():
        return (path / "metadata.yaml").is_file()
    return path.suffix in (".bag", ".db3", ".mcap")


def read_demonstrations(path, bag_mapping=None):
    """Reads the demonstrations a file holds.

    Args:
        path: A `.npz` or `.csv` demonstration, or a ROS bag.
        bag_mapping: For a bag, its mapping (a YAML file's path or a dict,
            see `bags`); ignored otherwise.

    Returns:
        A list of `Demonstration`s: one for `.npz` and `.csv`, one per
        segment for a bag.

    Raises:
        ImitationError: The path is of another kind, or a bag comes
            without a mapping.
        DemonstrationError, ModelFileError: The file is invalid (the
            message names it and where).
        OSError: The file cannot be read.
    """
    from drake_imitation.core.demonstration import Demonstration

    suffix = Path(path).suffix.lower()
    if suffix == ".npz":
        return [Demonstration.load(path)]
    if suffix == ".csv":
        return [Demonstration.from_csv(path)]
    if is_bag(path):
        if bag_mapping is None:
            raise ImitationError(
                f"{path}: a ROS bag needs a mapping of its frames and topics "
                "(--bag-mapping MAPPING.yaml)"
            )
        from drake_imitation.core.io.bags import demonstrations_from_bag

        return demonstrations_from_bag(path, bag_mapping)
    if not os.path.exists(path):
        raise ImitationError(f"{path}: no such file or folder")
    raise ImitationError(f"{path}: not a demonstration; expected {KINDS}")
