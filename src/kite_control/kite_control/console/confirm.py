"""Server-side confirmation of the dangerous commands (plain Python).

Releasing the cable, LAUNCH, re-arming the driver and leaving STOP (or FAULT) cannot be undone by the
operator in time, so the page's two presses are the server's rule, not the page's: the first request
is refused with a nonce and a prompt; only the same session (WebSocket connection) sending the same
command back with that nonce within `ttl_s` executes it. A nonce is used once.
"""
from __future__ import annotations

import json
import secrets
from typing import Callable, Dict, Hashable, Optional, Tuple

from kite_control.console.commands import Command, Outcome
from kite_model.contract import MODE_FAULT, MODE_LAUNCH, MODE_NAMES, MODE_STOP

CONFIRM_TTL_S = 5.0        # the page arms its button for 3 s; 2 s more for a slow link
MAX_OPEN_PER_SESSION = 8   # a page asks for one at a time: more is a client gone wrong, not an operator
STOPPED = (MODE_STOP, MODE_FAULT)


def prompt_for(cmd: Command, mode: Optional[int]) -> Optional[str]:
    """The question the operator confirms before `cmd` runs, or None if it needs none.
    mode: the controller's mode now (None: not known, taken as stopped)."""
    if cmd.cmd == 'release_cable':
        return 'Release the cable from the glider? This cannot be undone.'
    if cmd.cmd == 'rearm':
        return 'Re-arm the winch driver (clear the latched E-STOP)?'
    if cmd.cmd != 'set_mode':
        return None
    target = cmd.args['mode']
    name = MODE_NAMES.get(target, str(target))
    if target == MODE_LAUNCH:
        return 'LAUNCH: the winch pulls the glider off the ground. Launch now?'
    if target not in STOPPED and (mode is None or mode in STOPPED):
        now = 'an unknown mode' if mode is None else MODE_NAMES.get(mode, str(mode))
        return f'Leave {now} for {name}: the winch will drive. Go?'
    return None


def fingerprint(cmd: Command) -> str:
    """What a nonce is bound to: the command and its arguments (a nonce for AUTO does not confirm LAUNCH)."""
    return cmd.cmd + ' ' + json.dumps(cmd.args, sort_keys=True)


class NonceBook:
    """Outstanding confirmations: nonce -> (session, command fingerprint, expiry)."""

    def __init__(self, ttl_s: float = CONFIRM_TTL_S, make_nonce: Callable[[], str] = lambda: secrets.token_urlsafe(16)):
        if not 0.5 <= ttl_s <= 60.0:
            raise ValueError(f'confirm ttl_s = {ttl_s!r} is outside 0.5 .. 60 s')
        self.ttl_s = ttl_s
        self._make = make_nonce
        self._open: Dict[str, Tuple[Hashable, str, float]] = {}

    def _expire(self, now_s: float) -> None:
        for nonce in [n for n, (_s, _f, t) in self._open.items() if t <= now_s]:
            del self._open[nonce]

    def issue(self, session: Hashable, cmd: Command, now_s: float) -> str:
        """A fresh nonce for this session and command, valid for ttl_s."""
        self._expire(now_s)
        mine = sorted((t, n) for n, (s, _f, t) in self._open.items() if s == session)
        for _t, nonce in mine[:max(0, len(mine) - MAX_OPEN_PER_SESSION + 1)]:
            del self._open[nonce]   # the oldest go first
        nonce = self._make()
        self._open[nonce] = (session, fingerprint(cmd), now_s + self.ttl_s)
        return nonce

    def redeem(self, session: Hashable, cmd: Command, nonce: str, now_s: float) -> Optional[str]:
        """None if the nonce confirms this command of this session now (it is then used up), else why not."""
        entry = self._open.get(nonce) if isinstance(nonce, str) else None
        if entry is None:
            return f'{cmd.cmd}: confirmation unknown or used (a nonce is good once, for {self.ttl_s:g} s)'
        owner, fp, expiry = entry
        if owner != session:
            return f'{cmd.cmd}: confirmation was issued to another page'
        if fp != fingerprint(cmd):
            return f'{cmd.cmd}: confirmation was issued for another command ({fp})'
        del self._open[nonce]
        if expiry <= now_s:
            return f'{cmd.cmd}: confirmation expired (give it back within {self.ttl_s:g} s)'
        return None

    def forget(self, session: Hashable) -> None:
        """The session closed: its confirmations die with it."""
        for nonce in [n for n, (s, _f, _t) in self._open.items() if s == session]:
            del self._open[nonce]

    def __len__(self) -> int:
        return len(self._open)


def gate(book: NonceBook, session: Hashable, cmd: Command, mode: Optional[int], now_s: float) -> Optional[Outcome]:
    """None if `cmd` may run now; else the refusal: a first request gets a nonce and the prompt to confirm."""
    prompt = prompt_for(cmd, mode)
    if prompt is None:
        return None
    if cmd.nonce is None:
        nonce = book.issue(session, cmd, now_s)
        return Outcome(False, f'confirmation required: send {cmd.cmd} again with this nonce within {book.ttl_s:g} s. '
                       + prompt, {'confirm': {'nonce': nonce, 'prompt': prompt, 'ttl_s': book.ttl_s}})
    why = book.redeem(session, cmd, cmd.nonce, now_s)
    return None if why is None else Outcome(False, why)
