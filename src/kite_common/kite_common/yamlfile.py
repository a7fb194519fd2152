"""YAML files with errors that name the file, the line and the key (plain Python).

Every YAML a user hands us goes through a bounded loader: nesting deeper than MAX_DEPTH levels and
aliases that together stand for more than MAX_ALIAS_NODES nodes (a "billion laughs" file: each
level repeats the one before, so six levels already make tens of thousands of entries) are refused
while the file is being composed, with the line of the offending node, before anything walks the
expanded tree; a recursive alias (an anchor used inside itself) is refused as well. The document's
own nodes are not limited: a long table is fine, a short file that expands is not.
"""
from __future__ import annotations

from typing import Any, Dict, Iterable, Optional, Tuple

import yaml

MAX_DEPTH = 64              # nested mappings/sequences; real profiles and scenarios use fewer than 10
MAX_ALIAS_NODES = 10_000    # nodes that aliases add by repeating anchored ones


class ConfigError(ValueError):
    """A configuration file is unreadable or holds a bad key or value; str() says where."""

    def __init__(self, path: str, message: str, line: Optional[int] = None, key: Optional[str] = None):
        where = path if line is None else f'{path}:{line}'
        what = f"key '{key}': " if key else ''
        super().__init__(f'{where}: {what}{message}')
        self.path, self.message, self.line, self.key = path, message, line, key

    def __reduce__(self):   # picklable with its fields: a process pool or a Dask worker sends it back whole
        return ConfigError, (self.path, self.message, self.line, self.key)


class _Refused(yaml.YAMLError):
    def __init__(self, problem: str, mark):
        super().__init__(problem)
        self.problem, self.problem_mark = problem, mark


class _Anchors(dict):
    """The composer's anchor table: PyYAML registers an anchored collection before composing its
    children, so an alias to it from inside (`&a [*a]`) would make a recursive structure; the ids
    registered here stay 'open' until the collection is complete."""

    def __init__(self, open_ids: set):
        super().__init__()
        self.open_ids = open_ids

    def __setitem__(self, anchor, node):
        self.open_ids.add(id(node))
        super().__setitem__(anchor, node)


class BoundedLoader(yaml.SafeLoader):
    """SafeLoader whose composer counts nesting depth and alias expansion as it goes (linear time)."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._open: set = set()
        self._sizes: Dict[int, int] = {}   # node id -> size of its subtree with aliases expanded
        self.alias_nodes = 0

    def compose_node(self, parent, index):
        if not isinstance(self.anchors, _Anchors):
            self.anchors = _Anchors(self._open)
        if self.check_event(yaml.AliasEvent):
            return self._alias(parent, index)
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise _Refused(f'nested deeper than {MAX_DEPTH} levels', self.peek_event().start_mark)
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        self._open.discard(id(node))
        self._sizes[id(node)] = 1 + sum(self._sizes.get(id(c), 1) for c in _children(node))
        return node

    # the scanner runs ahead of the composer and keeps one entry per open level: stop it there too
    def fetch_flow_collection_start(self, TokenClass):
        if self.flow_level >= MAX_DEPTH:
            raise _Refused(f'nested deeper than {MAX_DEPTH} levels', self.get_mark())
        super().fetch_flow_collection_start(TokenClass)

    def add_indent(self, column):
        if len(self.indents) >= MAX_DEPTH:
            raise _Refused(f'nested deeper than {MAX_DEPTH} levels', self.get_mark())
        return super().add_indent(column)

    def _alias(self, parent, index):
        event = self.peek_event()
        node = super().compose_node(parent, index)
        if id(node) in self._open:
            raise _Refused(f"recursive alias '*{event.anchor}': the anchor is used inside itself", event.start_mark)
        self.alias_nodes += self._sizes.get(id(node), 1)
        if self.alias_nodes > MAX_ALIAS_NODES:
            raise _Refused(f"aliases expand to more than {MAX_ALIAS_NODES} nodes (at '*{event.anchor}'): "
                           'an alias bomb?', event.start_mark)
        return node


def _children(node):
    if isinstance(node, yaml.SequenceNode):
        return node.value
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return ()


def compose_and_load(text: str) -> Tuple[Optional[yaml.Node], Any]:
    """(node tree, data) of one YAML document; raises yaml.YAMLError (with problem_mark) when refused."""
    loader = BoundedLoader(text)
    try:
        node = loader.get_single_node()
        return node, (loader.construct_document(node) if node is not None else None)
    finally:
        loader.dispose()


def safe_load_text(text: str, source: str) -> Any:
    """yaml.safe_load with the bounds above; ConfigError naming source and line when refused or invalid."""
    try:
        return compose_and_load(text)[1]
    except yaml.YAMLError as exc:
        raise _config_error(source, exc) from None


def _config_error(path: str, exc: yaml.YAMLError) -> ConfigError:
    mark = getattr(exc, 'problem_mark', None)
    problem = getattr(exc, 'problem', None) or str(exc)
    prefix = '' if isinstance(exc, _Refused) else 'not valid YAML: '
    return ConfigError(path, f'{prefix}{problem}', mark.line + 1 if mark else None)


def _line_index(node, prefix='', out=None, seen=None) -> Dict[str, int]:
    """Map dotted keys to 1-based line numbers from a composed YAML node tree (an aliased node is
    walked once, at its anchor)."""
    out = {} if out is None else out
    seen = set() if seen is None else seen
    if id(node) in seen:
        return out
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            dotted = f'{prefix}{k.value}'
            out[dotted] = k.start_mark.line + 1
            _line_index(v, dotted + '.', out, seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            dotted = f'{prefix}{i}'
            out[dotted] = v.start_mark.line + 1
            _line_index(v, dotted + '.', out, seen)
    return out


class YamlDoc:
    """A loaded YAML mapping with the line of every dotted key, for error messages."""

    def __init__(self, path: str, data: Dict[str, Any], lines: Dict[str, int]):
        self.path, self.data, self.lines = path, data, lines

    def error(self, key: str, message: str) -> ConfigError:
        line = self.lines.get(key)
        while line is None and '.' in key:
            key_parent = key.rsplit('.', 1)[0]
            line = self.lines.get(key_parent)
            if line is None:
                key = key_parent
        return ConfigError(self.path, message, line, key)

    def check_keys(self, mapping: Dict[str, Any], allowed: Iterable[str], prefix: str = '') -> None:
        allowed = set(allowed)
        for k in mapping:
            if k not in allowed:
                raise self.error(prefix + str(k), f'unknown key; allowed: {", ".join(sorted(allowed))}')


def load_yaml(path: str) -> YamlDoc:
    try:
        with open(path, encoding='utf-8') as f:
            text = f.read()
    except OSError as exc:
        raise ConfigError(path, f'cannot read: {exc.strerror}') from None
    except UnicodeDecodeError as exc:
        raise ConfigError(path, f'not UTF-8 text (byte {exc.start})') from None
    try:
        node, data = compose_and_load(text)
    except yaml.YAMLError as exc:
        raise _config_error(path, exc) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path, f'expected a mapping at the top level, found {type(data).__name__}', 1)
    return YamlDoc(path, data, _line_index(node) if node is not None else {})
