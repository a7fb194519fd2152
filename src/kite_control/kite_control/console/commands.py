"""Commands from the page: parsing, checking and the record that goes on /console/commands (plain Python).

A command is a JSON object {"cmd": ..., "id": ..., ...}. Every command, accepted or refused, is
logged with time and origin and published as kite_interfaces/OperatorCommand so it lands in the bag.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

from kite_model.contract import MODE_FAULT, MODE_NAMES, MODE_STOP  # noqa: F401 (MODE_STOP: for the console node)

# ControllerStatus MODE_* the page may ask for (FAULT is entered by the controller, never asked for).
REQUESTABLE_MODES = {m: n for m, n in MODE_NAMES.items() if m != MODE_FAULT}

# cmd -> (target shown in the log, whether it still works in replay)
KNOWN = {
    'estop': ('winch_driver+controller', True),
    'rearm': ('winch_driver', False),
    'set_mode': ('controller', False),
    'set_param': ('controller', False),
    'record': ('recorder', False),
    'release_cable': ('mavlink_bridge', False),
    'set_cable_length': ('winch_driver', False),     # console/field.py: a length, or confirm a restored one
}
MAX_COMMAND_BYTES = 4096


@dataclass
class Command:
    cmd: str
    id: Any = None
    args: Dict[str, Any] = field(default_factory=dict)
    nonce: Optional[str] = None    # the confirmation of a dangerous command (console/confirm.py)

    @property
    def target(self) -> str:
        return KNOWN[self.cmd][0]


@dataclass
class Outcome:
    accepted: bool
    message: str
    extra: Dict[str, Any] = field(default_factory=dict)


def parse_command(text) -> Tuple[Optional[Command], Optional[str]]:
    """(Command, None), or (None, reason) for anything malformed; never raises."""
    if isinstance(text, (bytes, bytearray)):
        return None, 'binary frames are not commands'
    if len(text) > MAX_COMMAND_BYTES:
        return None, f'command of {len(text)} bytes is longer than {MAX_COMMAND_BYTES}'
    try:
        obj = json.loads(text)
    except ValueError as exc:
        return None, f'not JSON: {exc}'
    if not isinstance(obj, dict):
        return None, 'a command is a JSON object'
    cmd = obj.get('cmd')
    if cmd not in KNOWN:
        return None, f'unknown command {cmd!r}; known: {", ".join(sorted(KNOWN))}'
    args = {k: v for k, v in obj.items() if k not in ('cmd', 'id', 'nonce')}
    nonce = obj.get('nonce')
    if nonce is not None and not isinstance(nonce, str):
        return None, 'nonce must be the string the console sent'
    c = Command(cmd=cmd, id=obj.get('id'), args=args, nonce=nonce)
    if cmd == 'set_mode':
        mode = args.get('mode')
        if isinstance(mode, str) and mode.upper() in REQUESTABLE_MODES.values():
            mode = next(k for k, v in REQUESTABLE_MODES.items() if v == mode.upper())
        if isinstance(mode, bool) or not isinstance(mode, int) or mode not in REQUESTABLE_MODES:
            return None, f'set_mode: mode {args.get("mode")!r} is not one of {REQUESTABLE_MODES}'
        c.args = {'mode': mode}
    elif cmd == 'set_param':
        if not isinstance(args.get('name'), str) or 'value' not in args:
            return None, 'set_param needs "name" (string) and "value"'
        c.args = {'name': args['name'], 'value': args['value']}
    elif cmd == 'set_cable_length':
        from kite_control.console.field import cable_args
        c.args, why = cable_args(args)
        if why:
            return None, why
    elif cmd == 'record':
        if not isinstance(args.get('on'), bool):
            return None, 'record needs "on": true or false'
        c.args = {'on': args['on']}
    else:
        c.args = {}
    return c, None


def allowed_now(cmd: Command, replay: bool, estop_live: bool) -> Optional[str]:
    """None if the command may go out now, else why not (replay: the graph is a recording)."""
    if not replay:
        return None
    if cmd.cmd == 'estop' and estop_live:
        return None    # a live driver beside a replay is real hardware: its stop is never disabled
    return 'replay: commands are disabled (the data on this page is a recording)'


def record_fields(cmd: Command, origin: str, outcome: Outcome) -> Dict[str, Any]:
    """Fields of kite_interfaces/OperatorCommand for one command (header stamp set by the node)."""
    return {'origin': origin, 'command': cmd.cmd, 'target': cmd.target,
            'arguments': json.dumps(cmd.args, sort_keys=True), 'accepted': bool(outcome.accepted),
            'result': outcome.message}


def result_frame(cmd: Optional[Command], outcome: Outcome) -> Dict[str, Any]:
    return {'type': 'result', 'id': cmd.id if cmd else None, 'cmd': cmd.cmd if cmd else None,
            'accepted': outcome.accepted, 'message': outcome.message, **outcome.extra}


def log_text(cmd: Command, origin: str, fields: Dict[str, Any], outcome: Outcome) -> str:
    """The node's log line for one command (fields: record_fields of it)."""
    return (f"command {cmd.cmd} {fields['arguments']} from {origin}: "
            f"{'accepted' if outcome.accepted else 'REFUSED'}: {outcome.message}")
