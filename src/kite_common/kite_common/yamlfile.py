"""YAML files with errors that name the file, the line and the key (plain Python)."""
from __future__ import annotations

from typing import Any, Dict, Iterable, Optional

import yaml


class ConfigError(ValueError):
    """A configuration file is unreadable or holds a bad key or value; str() says where."""

    def __init__(self, path: str, message: str, line: Optional[int] = None, key: Optional[str] = None):
        where = path if line is None else f'{path}:{line}'
        what = f"key '{key}': " if key else ''
        super().__init__(f'{where}: {what}{message}')
        self.path, self.line, self.key = path, line, key


def _line_index(node, prefix='', out=None) -> Dict[str, int]:
    """Map dotted keys to 1-based line numbers from a composed YAML node tree."""
    out = {} if out is None else out
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            dotted = f'{prefix}{k.value}'
            out[dotted] = k.start_mark.line + 1
            _line_index(v, dotted + '.', out)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            dotted = f'{prefix}{i}'
            out[dotted] = v.start_mark.line + 1
            _line_index(v, dotted + '.', out)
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
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        problem = getattr(exc, 'problem', None) or str(exc)
        raise ConfigError(path, f'not valid YAML: {problem}',
                          mark.line + 1 if mark else None) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path, f'expected a mapping at the top level, found {type(data).__name__}', 1)
    return YamlDoc(path, data, _line_index(node) if node is not None else {})
