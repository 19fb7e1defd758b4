"""The `--set KEY=V1,V2` settings of a sweep: parsing them, and typing each
value by the scenario field the dotted key names."""

import dataclasses
import json

import yaml

from drake_imitation.errors import ScenarioError
from drake_imitation.station.loading import (
    ScenarioYamlLoader,
    conform,
    field_schema,
    read_scenario_text,
    yaml_problem,
)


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
        schema = field_schema(key, raw)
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
                value = yaml.load(text, Loader=ScenarioYamlLoader)
            except yaml.YAMLError as e:
                raise ScenarioError(
                    f"--set {key}={text}: {yaml_problem(e)}"
                ) from None
        try:
            values.append(conform(schema, value, key))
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
