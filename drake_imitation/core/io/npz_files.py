"""Versioned `.npz` files (demonstrations, task models): written atomically,
read with limits.

Both formats carry a `kind` tag and a `format_version`. Reading never
trusts the file: every member must be a plain `.npy` array (no pickled
objects), and the shapes in the headers and the sizes in the zip
directory are checked against `MAX_ARRAY_BYTES` and `MAX_TOTAL_BYTES`
before anything is allocated, so a header that declares 10^12 rows or a
deflate bomb is refused instead of exhausting memory. Every problem is a
`ModelFileError` naming the file.
"""

import math
import zipfile
import zlib
from pathlib import Path

import numpy as np

from drake_imitation.core.io.atomic_files import atomic_path
from drake_imitation.errors import ModelFileError

# Largest single array and largest sum over a file's arrays, bytes. A
# demonstration of an hour at 100 Hz with 20 objects is about 60 MB.
MAX_ARRAY_BYTES = 256 * 2**20
MAX_TOTAL_BYTES = 512 * 2**20
MAX_MEMBERS = 4096
_MAX_HEADER = 10_000


def write_npz(path, kind, version, arrays):
    """Writes `arrays` plus `kind` and `format_version` to `path`
    atomically (uncompressed `.npz`, no pickled objects)."""
    content = {
        "kind": np.array(kind),
        "format_version": np.array(version, dtype=np.int64),
    }
    content.update(arrays)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        # A file object, so numpy never appends a suffix to the name.
        np.savez(f, **content)


def _array_bytes(member, path):
    """The size of the array a `.npy` member declares, from its header."""
    version = np.lib.format.read_magic(member)
    readers = {
        (1, 0): np.lib.format.read_array_header_1_0,
        (2, 0): np.lib.format.read_array_header_2_0,
    }
    if version not in readers:
        raise ModelFileError(
            f"{path}: .npy format version {version} is not supported"
        )
    shape, _, dtype = readers[version](member, max_header_size=_MAX_HEADER)
    if dtype.hasobject:
        raise ModelFileError(
            f"{path}: holds Python objects (pickled data is never loaded)"
        )
    return math.prod(shape) * dtype.itemsize


def _read_members(path):
    arrays = {}
    total = 0
    with zipfile.ZipFile(path) as archive:
        infos = archive.infolist()
        if len(infos) > MAX_MEMBERS:
            raise ModelFileError(
                f"{path}: {len(infos)} members; at most {MAX_MEMBERS}"
            )
        for info in infos:
            name = info.filename
            if info.flag_bits & 0x1:
                raise ModelFileError(
                    f"{path}: member {name!r} is encrypted; an .npz is not"
                )
            if info.is_dir() or not name.endswith(".npy"):
                raise ModelFileError(
                    f"{path}: member {name!r} is not a .npy array"
                )
            key = name[: -len(".npy")]
            if key in arrays:
                raise ModelFileError(f"{path}: member {name!r} appears twice")
            if info.file_size > MAX_ARRAY_BYTES + _MAX_HEADER:
                raise ModelFileError(
                    f"{path}: member {name!r} unpacks to {info.file_size} "
                    f"bytes; at most {MAX_ARRAY_BYTES}"
                )
            with archive.open(info) as member:
                size = _array_bytes(member, path)
            total += size
            if size > MAX_ARRAY_BYTES or total > MAX_TOTAL_BYTES:
                raise ModelFileError(
                    f"{path}: member {name!r} declares {size} bytes "
                    f"({total} in all); at most {MAX_ARRAY_BYTES} per array"
                    f" and {MAX_TOTAL_BYTES} per file"
                )
            with archive.open(info) as member:
                arrays[key] = np.lib.format.read_array(
                    member, allow_pickle=False, max_header_size=_MAX_HEADER
                )
    return arrays


def read_npz(path, kind, version):
    """Reads every array of a versioned `.npz` file.

    Args:
        path: The file.
        kind: The expected `kind` tag.
        version: The only `format_version` accepted.

    Returns:
        A dict key -> array of all keys except `kind` and `format_version`.

    Raises:
        ModelFileError: Naming the file and the problem.
    """
    return read_versioned_npz(path, kind, (version,))[1]


def read_versioned_npz(path, kind, versions):
    """Reads every array of a `.npz` file of one of several versions.

    Args:
        path: The file.
        kind: The expected `kind` tag.
        versions: The `format_version`s accepted, a collection of ints.

    Returns:
        (version, arrays): the file's `format_version` (one of `versions`)
        and a dict key -> array of all keys except `kind` and
        `format_version`.

    Raises:
        ModelFileError: Naming the file and the problem.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: no such file")
    # An .npz is a zip archive; anything else (a .npy array, text, a
    # pickle) is refused here, before numpy guesses at it.
    if not zipfile.is_zipfile(path):
        raise ModelFileError(
            f"{path}: not an .npz archive (expected a {kind!r} file "
            f"written by drake-imitation)"
        )
    try:
        arrays = _read_members(path)
    except (
        OSError,
        ValueError,
        EOFError,
        KeyError,
        NotImplementedError,
        zipfile.BadZipFile,
        zlib.error,
    ) as e:
        if isinstance(e, ModelFileError):
            raise
        raise ModelFileError(
            f"{path}: corrupt .npz archive ({type(e).__name__}: {e})"
        ) from None
    if "kind" not in arrays:
        raise ModelFileError(
            f"{path}: missing key 'kind' (not a drake_imitation file; "
            f"expected a {kind!r})"
        )
    found_kind = arrays.pop("kind")
    if found_kind.shape != () or found_kind.dtype.kind != "U":
        raise ModelFileError(f"{path}: key 'kind' is not a string")
    if str(found_kind) != kind:
        raise ModelFileError(
            f"{path}: holds a {str(found_kind)!r}, expected a {kind!r}"
        )
    if "format_version" not in arrays:
        raise ModelFileError(f"{path}: missing key 'format_version'")
    found_version = arrays.pop("format_version")
    if found_version.shape != () or found_version.dtype.kind not in "iu":
        raise ModelFileError(f"{path}: key 'format_version' is not an integer")
    if int(found_version) not in versions:
        readable = " and ".join(str(v) for v in sorted(versions))
        raise ModelFileError(
            f"{path}: format_version {int(found_version)} is not supported "
            f"(this version of drake_imitation reads {readable})"
        )
    return int(found_version), arrays
