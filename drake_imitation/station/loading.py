"""Loading a scenario: the YAML file, Drake's typed loading, then the
checks.

`load_scenario` reads the file (UTF-8, a key given twice refused, floats as
YAML 1.2 has them), checks it against the dataclass schema naming the
field, loads it with Drake's `yaml_load_typed`, makes its model paths
absolute, then validates it (`validation`) and checks its models
(`models.check_arms`). Only this module changes a scenario after Drake
built it; validation reads.
"""

import copy
import dataclasses
import json
import os
import re
import stat
import typing
from collections.abc import Sequence
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from drake_imitation.errors import ImitationError, ScenarioError
from drake_imitation.station.arm_import.cache import drake_ready
from drake_imitation.station.models import check_arms, resolve_model_file
from drake_imitation.station.scenario import CORNERS, Scenario, SceneObject
from drake_imitation.station.validation import validate_scenario


class ScenarioYamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader, read the way Drake's `yaml_load_typed` reads:

    - floats as YAML 1.2 has them (`1e-5` is a float; PyYAML's YAML 1.1
      rules made it a string),
    - a key given twice in one mapping is an error (Drake keeps the last
      one silently).
    """

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # `<<: *anchor`: its keys may be overridden
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, str | int | float | bool | type(None)):
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"a key must be a plain value, got {type(key).__name__}",
                    key_node.start_mark,
                )
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"duplicate key {key!r} (first on line {seen[key] + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


ScenarioYamlLoader.yaml_implicit_resolvers = {
    first: [
        (tag, regexp)
        for tag, regexp in resolvers
        if tag != "tag:yaml.org,2002:float"
    ]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
ScenarioYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?
                    |[-+]?[0-9]+[eE][-+]?[0-9]+
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""",
        re.VERBOSE,
    ),
    list("-+0123456789."),
)
# The YAML 1.2 float patterns above overlap the int pattern only where an
# exponent or a point is present, so the int resolver (kept, after the
# float one) still reads plain integers.


# The largest scenario file read, bytes (the shipped ones are under 5 kB).
MAX_SCENARIO_BYTES = 1_000_000


def read_scenario_text(path=None, *, data=None):
    """(parsed YAML, text) of a scenario file, or of YAML text `data`.

    Raises:
        ScenarioError: the file cannot be read, is not UTF-8 text or not
            YAML, or repeats a key (naming the file and the line).
    """
    where = str(path) if path is not None else "<scenario text>"
    if path is not None:
        try:
            st = os.stat(path)
            if not stat.S_ISREG(st.st_mode):  # a FIFO, a device: never read
                raise ScenarioError(f"{where}: not a regular file")
            if st.st_size > MAX_SCENARIO_BYTES:
                raise ScenarioError(
                    f"{where}: {st.st_size} bytes; a scenario is at most "
                    f"{MAX_SCENARIO_BYTES}"
                )
            raw = Path(path).read_bytes()
        except OSError as e:
            raise ScenarioError(f"{where}: cannot read: {e.strerror}") from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise ScenarioError(
                f"{where}: not UTF-8 text (byte {e.start}: "
                f"{raw[e.start : e.start + 1]!r}); a scenario is a YAML file"
            ) from None
    else:
        text = data
    if "\0" in text:
        raise ScenarioError(
            f"{where}: holds a NUL character at offset {text.index(chr(0))};"
            f" a scenario is a YAML text file"
        )
    try:
        return yaml.load(text, Loader=ScenarioYamlLoader), text
    except yaml.YAMLError as e:
        raise ScenarioError(f"{where}: {yaml_problem(e)}") from None
    except RecursionError:
        raise ScenarioError(
            f"{where}: nested too deeply to be a scenario"
        ) from None


def yaml_problem(error):
    """A PyYAML error in one line: where it is and what is wrong."""
    mark = getattr(error, "context_mark", None) or getattr(
        error, "problem_mark", None
    )
    what = ", ".join(
        p
        for p in (
            getattr(error, "context", None),
            getattr(error, "problem", None),
        )
        if p
    )
    where = (
        f"line {mark.line + 1}, column {mark.column + 1}: "
        if mark is not None
        else ""
    )
    return f"{where}not valid YAML: {what or error}"


def load_scenario(
    path: str | os.PathLike | None = None,
    *,
    data: str | None = None,
    overrides: Sequence[tuple[str, object]] = (),
) -> Scenario:
    """Loads and validates a scenario.

    Args:
        path: A YAML file.
        data: YAML text instead of a file (for tests).
        overrides: (dotted key, value) pairs written over the file's data
            before it is loaded, as a sweep's `--set` does:
            `("learning.bandwidth", 0.1)`, `("reproduction.obstacles[0]
            .alpha", 0.06)`; values are plain YAML data.

    Returns:
        A validated `Scenario`; model paths are absolute.

    Raises:
        ScenarioError: naming the file (and the overrides) and the field.
    """
    raw, text = read_scenario_text(path, data=data)
    return scenario_from_data(raw, path, overrides, text=text)


def scenario_from_data(raw, path=None, overrides=(), *, text=None):
    """The scenario of parsed YAML data `raw`, read from `path` (relative
    model paths are relative to its folder), with `overrides` written over
    it: the schema check naming the field, Drake's `yaml_load_typed`, the
    model paths made absolute and the whiteboard's corner objects added
    (`complete_scenario`), then `validate_scenario` and the models'
    checks.

    Args:
        raw: The file's data (`read_scenario_text`), not changed.
        path: The file, or None for text.
        overrides: As `load_scenario`.
        text: The YAML text of `raw`, if at hand and without overrides.

    Raises:
        ScenarioError: naming the file, the overrides and the field.
    """
    where = str(path) if path is not None else "<scenario text>"
    data = {} if raw is None else raw
    if overrides:
        data = copy.deepcopy(data)
        if not isinstance(data, dict):
            raise ScenarioError(f"{where}: expected a mapping of fields")
        for key, value in overrides:
            field_schema(key, data)  # names an unknown key or a bad index
            set_key(data, key, value)
        where += " with " + " ".join(
            f"{k}={json.dumps(v, sort_keys=True, default=str)}"
            for k, v in overrides
        )
        text = None
    try:
        conform(Scenario, data)
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from None
    except RecursionError:
        raise ScenarioError(
            f"{where}: nested too deeply to be a scenario"
        ) from None
    if text is None:
        text = yaml.dump(data, Dumper=_NoAliases)
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(f"{where}: {e}") from None
    scenario.source_path = str(path) if path is not None else where
    base = Path(path).resolve().parent if path is not None else Path.cwd()
    complete_scenario(scenario, where, base)
    validate_scenario(scenario, where)
    try:
        check_arms(scenario)
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from None
    return scenario


def complete_scenario(scenario, where, base=None):
    """What loading adds to a scenario Drake built: absolute model paths
    (relative ones against `base`, the scenario file's folder), and for the
    whiteboard task its four corner markers as the objects.

    Raises:
        ScenarioError: a model file that does not exist, or objects or
            placements given for the whiteboard task.
    """
    for key in ("demonstrator", "imitator"):
        arm = getattr(scenario, key)
        arm.file = resolve_model_file(arm.file, where, f"{key}.file", base)
        if arm.srdf:
            arm.srdf = resolve_model_file(arm.srdf, where, f"{key}.srdf", base)
        try:  # a raw robot description: its Drake-ready copy
            arm.file, arm.srdf = drake_ready(arm.file, arm.srdf)
        except ImitationError as e:
            raise ScenarioError(f"{where}: {key}.file: {e}") from None
    if scenario.task == "whiteboard":
        if scenario.objects:
            raise ScenarioError(
                f"{where}: objects: must be empty for the whiteboard task "
                f"(its objects are the four corner markers {list(CORNERS)})"
            )
        if (
            scenario.demonstration.placements
            or scenario.reproduction.placements
        ):
            raise ScenarioError(
                f"{where}: placements: not used by the whiteboard task (the "
                f"corners come from whiteboard.demonstrated / reproduced)"
            )
        file = resolve_model_file(
            scenario.whiteboard.corner_file,
            where,
            "whiteboard.corner_file",
            base,
        )
        scenario.objects = [SceneObject(name=n, file=file) for n in CORNERS]
    for i, obj in enumerate(scenario.objects):
        obj.file = resolve_model_file(
            obj.file, where, f"objects[{i}].file", base
        )
    if scenario.demonstration.capture == "video":
        _resolve_video_files(scenario.video, where, base)
    return scenario


def _resolve_video_files(video, where, base):
    """Makes the `video` section's paths absolute (against `base`) and
    checks that they exist."""
    base = Path.cwd() if base is None else Path(base)
    for key in ("file", "camera", "rig", "grasps", "ground_truth"):
        value = getattr(video, key)
        if not value:
            if key in ("file", "camera", "rig"):
                raise ScenarioError(
                    f"{where}: video.{key}: needed for demonstration.capture:"
                    f" video"
                )
            continue
        path = (base / value).resolve()
        if not path.exists():
            raise ScenarioError(f"{where}: video.{key}: {value!r} not found")
        setattr(video, key, str(path))


_KEY_TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def key_tokens(key):
    """The parts of a dotted key: "a.b[0].c" -> ["a", "b", 0, "c"].

    Raises:
        ScenarioError: a key that is not of that form.
    """
    tokens, pos = [], 0
    while pos < len(key):
        if tokens and key[pos] == ".":
            pos += 1
        match = _KEY_TOKEN.match(key, pos)
        if not match:
            raise ScenarioError(f"--set {key}: not a dotted field name")
        name, index = match.groups()
        tokens.append(name if name is not None else int(index))
        pos = match.end()
    if not tokens or not isinstance(tokens[0], str):
        raise ScenarioError(f"--set {key}: not a dotted field name")
    return tokens


def set_key(data, key, value):
    """Writes `value` at the dotted `key` into YAML data (in place)."""
    tokens = key_tokens(key)
    node = data
    for token, following in zip(tokens[:-1], tokens[1:], strict=True):
        if isinstance(token, int):
            node = node[token]
            continue
        child = node.get(token)
        if not isinstance(child, (dict, list)):
            child = node[token] = [] if isinstance(following, int) else {}
        node = child
    node[tokens[-1]] = copy.deepcopy(value)


class _NoAliases(yaml.SafeDumper):
    def ignore_aliases(self, data):
        return True


def conform(schema, data, path=""):
    """YAML data checked against a dataclass schema, as Drake's typed
    loading will take it: the one walk of the schema.

    Drake's `yaml_load_typed` rejects the same data, but its messages do not
    always say where; this names the field. It is also how a sweep's
    `--set` value is typed by its field.

    Args:
        schema: A dataclass, `list[...]`, `dict[str, ...]`, float, int,
            bool or str (Drake's own config types, such as model
            directives, are left to Drake).
        data: Parsed YAML.
        path: The field `data` is at, for messages.

    Returns:
        The data, with integers widened to floats where floats are expected
        (plain YAML data still).

    Raises:
        ScenarioError: naming the field ("reproduction.bogus: unknown field
            ..."), without the file.
    """
    where = path or "the scenario"

    def wrong(expected):
        return ScenarioError(
            f"{where}: expected {expected}, got {_kind(data)}"
            + ("" if isinstance(data, dict | list) else f" {data!r}")
        )

    if dataclasses.is_dataclass(schema):
        if not isinstance(data, dict):
            raise wrong("a mapping")
        hints = typing.get_type_hints(schema)
        out = {}
        for key, value in data.items():
            field = f"{path}.{key}" if path else str(key)
            if key not in hints:
                raise ScenarioError(
                    f"{field}: unknown field (known: {', '.join(hints)})"
                )
            out[key] = conform(hints[key], value, field)
        return out
    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if origin is list:
        if not isinstance(data, list):
            raise wrong("a list")
        return [
            conform(args[0], item, f"{path}[{i}]")
            for i, item in enumerate(data)
        ]
    if origin is dict:
        if not isinstance(data, dict):
            raise wrong("a mapping")
        return {
            key: conform(args[1], value, f"{path}.{key}")
            for key, value in data.items()
        }
    expected = {float: (int, float), int: (int,), bool: (bool,), str: (str,)}
    if schema in expected:
        wrong_bool = isinstance(data, bool) and schema is not bool
        if wrong_bool or not isinstance(data, expected[schema]):
            raise wrong(schema.__name__)
        return float(data) if schema is float else data
    return data


def field_schema(key, data):
    """The type of the scenario field a dotted `key` names.

    List items must exist in the scenario's own YAML `data`; mapping
    entries may be new (the scenario's validation judges them).

    Raises:
        ScenarioError: an unknown field, an index past a list, or a field
            under a plain value, naming the key.
    """
    schema, node, where = Scenario, data, ""
    for token in key_tokens(key):
        origin, args = typing.get_origin(schema), typing.get_args(schema)
        if isinstance(token, int):
            if origin is not list:
                raise ScenarioError(f"--set {key}: {where} is not a list")
            size = len(node) if isinstance(node, list) else 0
            if token >= size:
                raise ScenarioError(
                    f"--set {key}: {where}[{token}]: no such item (the "
                    f"scenario has {size})"
                )
            schema, node, where = args[0], node[token], f"{where}[{token}]"
            continue
        field = f"{where}.{token}" if where else token
        if dataclasses.is_dataclass(schema):
            hints = typing.get_type_hints(schema)
            if token not in hints or (
                schema is Scenario and token in _INTERNAL_FIELDS
            ):
                known = [h for h in hints if h not in _INTERNAL_FIELDS]
                raise ScenarioError(
                    f"--set {key}: unknown field {field!r} (known"
                    f"{' in ' + where if where else ''}: {', '.join(known)})"
                )
            schema = hints[token]
        elif origin is dict:
            schema = args[1]
        else:
            name = getattr(schema, "__name__", str(schema))
            raise ScenarioError(
                f"--set {key}: {where} is a {name}, it has no field {token!r}"
            )
        node = node.get(token) if isinstance(node, dict) else None
        where = field
    return schema


# Fields loading sets itself, which no file or override may.
_INTERNAL_FIELDS = ("source_path",)


def _kind(data):
    return {dict: "a mapping", list: "a list"}.get(
        type(data), type(data).__name__
    )
