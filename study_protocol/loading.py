"""Reading protocol files: YAML text -> a validated :class:`Protocol`.

A bad file raises :class:`ProtocolFileError` naming the line and the field (``protocol.yaml
line 14, conditions[2].speed_gain: ...``), mapped from pydantic's error location through
the YAML node tree. A file is never trusted: one over :data:`MAX_PROTOCOL_CHARS` or nested
deeper than :data:`MAX_NESTING` is refused before it is composed, and a caller may cap the
steps (``max_steps``). More: docs/design.md, "study_protocol/loading.py".
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any, get_args

import yaml
from pydantic import BaseModel, ValidationError
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from study_protocol.errors import Issue, ProtocolFileError
from study_protocol.plan import step_count
from study_protocol.schema import Protocol

#: the longest protocol text read [characters]; the bundled ones have about 1,200
MAX_PROTOCOL_CHARS = 200_000
#: the deepest nesting of mappings and lists; a protocol needs 3 (conditions, an item, its keys)
MAX_NESTING = 12
_MERGE_TAG = "tag:yaml.org,2002:merge"
Loc = tuple[str | int, ...]
_EMPTY = "the file is empty; expected a mapping of protocol keys (conditions, trials, ...)"


def bundled_protocols() -> tuple[str, ...]:
    """Names of the protocols shipped in the package (``default``, ``short``, ...)."""
    folder = resources.files("study_protocol").joinpath("protocols")
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml")))


def load_protocol(path_or_name: str | os.PathLike[str]) -> Protocol:
    """Load a protocol from a YAML file, or a bundled protocol by name (``"default"``, ``"short"``).

    A plain name (no folder, no suffix) that matches a bundled protocol selects it;
    anything else is read as a file path. Raises ProtocolFileError.
    """
    if isinstance(path_or_name, str) and path_or_name in bundled_protocols():
        resource = resources.files("study_protocol").joinpath("protocols", f"{path_or_name}.yaml")
        return parse_protocol(resource.read_text(encoding="utf-8"), f"{path_or_name}.yaml")
    source = os.fspath(path_or_name)
    try:
        text = Path(source).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ProtocolFileError([Issue(source, None, "", "no such protocol file; bundled protocols: "
                                       + ", ".join(bundled_protocols()))]) from None
    except IsADirectoryError:
        raise ProtocolFileError([Issue(source, None, "", "is a folder, not a protocol file")]) from None
    except UnicodeDecodeError as exc:
        raise ProtocolFileError([Issue(source, None, "", f"is not UTF-8 text ({exc.reason})")]) from None
    except OSError as exc:
        raise ProtocolFileError([Issue(source, None, "", f"cannot be read: {exc.strerror}")]) from None
    return parse_protocol(text, source)


def parse_protocol(text: str, source_name: str = "protocol.yaml", *, max_steps: int | None = None) -> Protocol:
    """Validate the YAML ``text`` of a protocol; ``source_name`` names it in error messages.

    ``max_steps``: refuse a protocol whose session plan has more steps (consent, each
    condition's trials and questionnaires, the end: :func:`~study_protocol.plan.step_count`).
    """
    root, data = _parse_yaml(text, source_name)
    protocol = _validate(data, source_name, root)
    steps = step_count(protocol)
    if max_steps is not None and steps > max_steps:
        raise ProtocolFileError([Issue(source_name, _line_of(root, ("trials",)), "trials", (
            f"a session of this protocol has {steps:,} steps ({len(protocol.conditions)} conditions x "
            f"({len(protocol.trials)} trials + {len(protocol.questionnaires)} questionnaires), consent "
            f"and the end); this server takes at most {max_steps:,}"))])
    return protocol


def field_line(text: str, loc: Loc) -> int | None:
    """1-based line of the field at ``loc`` (``("conditions", 1, "map")``) in the YAML ``text``
    of a protocol that :func:`parse_protocol` accepted; None if the text does not parse.

    For a problem found after validation, such as a condition's map that does not load.
    """
    try:
        root, _ = _parse_yaml(text, "protocol")
    except ProtocolFileError:
        return None
    return _line_of(root, loc)


def protocol_from_dict(data: Mapping[str, Any], source_name: str = "protocol") -> Protocol:
    """Validate an already parsed protocol (say, one stored as JSON); errors give fields, no lines."""
    return _validate(data, source_name, None)


def _check_size(text: str, source: str) -> None:
    """Refuse a text too long, or nested too deep, from its events (PyYAML's parser is a
    state machine; its composer, which comes next, recurses once per level)."""
    if len(text) > MAX_PROTOCOL_CHARS:
        raise ProtocolFileError([Issue(source, None, "", f"the file has {len(text):,} characters; a "
                                       f"protocol has at most {MAX_PROTOCOL_CHARS:,}")])
    depth = 0
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_NESTING:
                line = event.start_mark.line + 1 if event.start_mark is not None else None
                raise ProtocolFileError([Issue(source, line, "", (
                    f"nested more than {MAX_NESTING} levels deep (mappings and lists in one "
                    "another); a protocol needs 3"))])
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def _parse_yaml(text: str, source: str) -> tuple[Node, Any]:
    loader = yaml.SafeLoader(text)
    try:
        _check_size(text, source)
        root = loader.get_single_node()
        if root is None:
            raise ProtocolFileError([Issue(source, 1, "", _EMPTY)])
        duplicate = _first_duplicate_key(root)
        if duplicate is not None:
            raise ProtocolFileError([Issue(source, duplicate.start_mark.line + 1, "",
                                           f"key {duplicate.value!r} appears twice in the same mapping")])
        data = loader.construct_document(root)
        if data is None:
            raise ProtocolFileError([Issue(source, 1, "", _EMPTY)])
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        problem = exc.problem or exc.context or "invalid YAML"
        raise ProtocolFileError([Issue(source, line, "", f"not valid YAML: {problem}")]) from None
    except yaml.YAMLError as exc:
        raise ProtocolFileError([Issue(source, None, "", f"not valid YAML: {exc}")]) from None
    except RecursionError:  # anchors and aliases can nest deeper than the text does
        raise ProtocolFileError([Issue(source, None, "", "nested too deeply")]) from None
    finally:
        loader.dispose()
    if not isinstance(data, dict):
        raise ProtocolFileError([Issue(source, root.start_mark.line + 1, "", "expected a mapping of "
                                       f"protocol keys (conditions, trials, ...), got {_kind(data)}")])
    return root, data


def _first_duplicate_key(root: Node) -> ScalarNode | None:
    """The second occurrence of a key repeated in one mapping (YAML would keep the last silently)."""
    stack, visited = [root], set()
    while stack:
        node = stack.pop()
        if id(node) in visited:
            continue
        visited.add(id(node))
        if isinstance(node, MappingNode):
            seen: set[str] = set()
            for key, value in node.value:
                if isinstance(key, ScalarNode) and key.tag != _MERGE_TAG:
                    if key.value in seen:
                        return key
                    seen.add(key.value)
                stack.extend((key, value))
        elif isinstance(node, SequenceNode):
            stack.extend(node.value)
    return None


def _validate(data: Mapping[str, Any], source: str, root: Node | None) -> Protocol:
    try:
        return Protocol.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        issues = []
        for err in errors:
            loc: Loc = tuple(err["loc"])
            if err["type"] == "too_short" and any(
                    len(e["loc"]) > len(loc) and tuple(e["loc"][:len(loc)]) == loc for e in errors):
                continue  # "0 items after validation" only repeats that its items are bad
            line = _line_of(root, loc) if root is not None else None
            issues.append(Issue(source, line, format_loc(loc), _message(err, loc)))
        raise ProtocolFileError(issues) from None


def format_loc(loc: Loc) -> str:
    """``("conditions", 2, "speed_gain")`` -> ``"conditions[2].speed_gain"``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _line_of(root: Node, loc: Loc) -> int:
    """1-based line of the key or item at ``loc``, or of the deepest node that exists on the way."""
    node, line = root, root.start_mark.line
    for part in loc:
        if isinstance(node, MappingNode):
            matches = [(k, v) for k, v in node.value if isinstance(k, ScalarNode) and k.value == str(part)]
            if not matches:
                break
            key, node = matches[-1]  # YAML keeps the last of merged keys
            line = key.start_mark.line
        elif isinstance(node, SequenceNode) and isinstance(part, int) and 0 <= part < len(node.value):
            node = node.value[part]
            line = node.start_mark.line
        else:
            break
    return line + 1


def _message(err: Mapping[str, Any], loc: Loc) -> str:
    kind, value = err["type"], err.get("input")
    if kind == "extra_forbidden":
        model = _model_at(loc[:-1])
        allowed = f"; allowed keys: {', '.join(model.model_fields)}" if model else ""
        return f"unknown key{allowed}"
    if kind == "missing":
        return "required, but missing"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"expected a mapping of keys, got {_kind(value)}"
    if kind == "tuple_type":
        return f"expected a list, got {_kind(value)}"
    return str(err["msg"])


def _model_at(loc: Loc) -> type[BaseModel] | None:
    """The model class that validates the mapping at ``loc`` (list indices are skipped)."""
    model: type[BaseModel] = Protocol
    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        inner = _inner_model(field.annotation) if field is not None else None
        if inner is None:
            return None
        model = inner
    return model


def _inner_model(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in get_args(annotation):
        found = _inner_model(arg)
        if found is not None:
            return found
    return None


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, (int, float)):
        return f"a number ({value})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__
