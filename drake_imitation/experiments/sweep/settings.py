"""The `--set KEY=V1,V2` settings of a sweep: parsing them, and typing each
value by the scenario field the dotted key names."""

import dataclasses
import json
import typing

import yaml

from drake_imitation.errors import ScenarioError
from drake_imitation.station.loading import (
    key_tokens,
    read_scenario_text,
    yaml_problem,
)
from drake_imitation.station.scenario import Scenario


@dataclasses.dataclass(frozen=True)
class Setting:
    """One `--set KEY=V1,V2,...`: a scenario field and its values.

    `values` are checked and converted to the field's type (as plain
    YAML data: numbers, strings, lists, mappings); `texts` are as typed.
    """

    key: str
    values: tuple
    texts: tuple


def parse_set_option(text):
    """Splits `KEY=V1,V2,...` into the key and the value texts.

    Commas inside brackets, braces or quotes belong to the value
    (`demonstration.duration=[3, 3],[4, 4]` is two values).
    """
    key, sep, rest = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(
            f"--set {text!r}: expected KEY=VALUE[,VALUE...], for example "
            f"learning.bandwidth=0.1,0.2"
        )
    texts, depth, quote, start = [], 0, None, 0
    for i, c in enumerate(rest):
        if quote:
            quote = None if c == quote else quote
        elif c in "'\"":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            texts.append(rest[start:i])
            start = i + 1
    texts.append(rest[start:])
    texts = [t.strip() for t in texts]
    if depth != 0 or quote:
        raise ScenarioError(
            f"--set {text}: unbalanced brackets or quotes in the values"
        )
    if any(not t for t in texts):
        raise ScenarioError(f"--set {text}: empty value")
    return key, texts


def _field_type(key, raw):
    """The type of the scenario field `key` names (raises ScenarioError).

    List items must exist in the scenario's own YAML (`raw`); mapping
    entries may be new (the scenario's validation judges them).
    """
    schema, node, where = Scenario, raw, ""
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
            raise ScenarioError(
                f"--set {key}: {where} is a {_type_name(schema)}, it has no "
                f"field {token!r}"
            )
        node = node.get(token) if isinstance(node, dict) else None
        where = field
    return schema


def _type_name(schema):
    return getattr(schema, "__name__", str(schema))


def coerce_value(schema, value, where):
    """`value` (parsed YAML) checked and converted to the type `schema`.

    Returns plain YAML data (a float for a float field, lists, mappings).

    Raises:
        ScenarioError: naming `where`, the expected type and the value.
    """

    def wrong():
        return ScenarioError(
            f"{where}: expected {_type_name(schema)}, got "
            f"{type(value).__name__} {value!r}"
        )

    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if schema is bool:
        if not isinstance(value, bool):
            raise wrong()
        return value
    if schema is float:
        if isinstance(value, bool):
            raise wrong()
        if isinstance(value, (int, float)):
            return float(value)
        try:  # PyYAML reads 1e-3 (no dot) as a string
            return float(value)
        except (TypeError, ValueError):
            raise wrong() from None
    if schema is int:
        if isinstance(value, bool) or not isinstance(value, (int, str)):
            raise wrong()
        try:
            return int(value)
        except ValueError:
            raise wrong() from None
    if schema is str:
        if not isinstance(value, str):
            raise wrong()
        return value
    if origin is list:
        if not isinstance(value, list):
            raise wrong()
        return [
            coerce_value(args[0], v, f"{where}[{i}]")
            for i, v in enumerate(value)
        ]
    if origin is dict:
        if not isinstance(value, dict):
            raise wrong()
        return {
            str(k): coerce_value(args[1], v, f"{where}.{k}")
            for k, v in value.items()
        }
    if dataclasses.is_dataclass(schema):
        if not isinstance(value, dict):
            raise wrong()
        hints = typing.get_type_hints(schema)
        out = {}
        for k, v in value.items():
            if k not in hints:
                raise ScenarioError(
                    f"{where}.{k}: unknown field (known: {', '.join(hints)})"
                )
            out[k] = coerce_value(hints[k], v, f"{where}.{k}")
        return out
    return value  # Drake's own config types: Drake's loader checks them


def resolve_setting(key, texts, raw):
    """A `Setting` with every value checked against the field's type.

    Args:
        key: Dotted field name.
        texts: The values as typed (YAML each).
        raw: The scenario's YAML data (for list lengths).

    Raises:
        ScenarioError: naming the key and the offending value.
    """
    try:
        schema = _field_type(key, raw)
    except ScenarioError as e:
        label = f"--set {key}={','.join(texts)}"
        raise ScenarioError(
            str(e).replace(f"--set {key}:", f"{label}:", 1)
        ) from None
    values = []
    for text in texts:
        if schema is str:
            value = (
                text[1:-1]
                if (len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"")
                else text
            )
        else:
            try:
                value = yaml.safe_load(text)
            except yaml.YAMLError as e:
                raise ScenarioError(
                    f"--set {key}={text}: {yaml_problem(e)}"
                ) from None
        try:
            values.append(coerce_value(schema, value, key))
        except ScenarioError as e:
            raise ScenarioError(f"--set {key}={text}: {e}") from None
    canonical = [_canonical(v) for v in values]
    for i, c in enumerate(canonical):
        if c in canonical[:i]:
            raise ScenarioError(
                f"--set {key}={texts[i]}: the value is given twice"
            )
    return Setting(key, tuple(values), tuple(texts))


def _canonical(value):
    return json.dumps(value, sort_keys=True, default=str)


def read_scenario_yaml(path):
    """The YAML data of a scenario file (raises ScenarioError)."""
    raw, text = read_scenario_text(path)
    raw = {} if raw is None else raw
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path}: expected a mapping of scenario fields")
    return raw, text


# Fields that are not the user's to set.
_INTERNAL_FIELDS = ("source_path",)
