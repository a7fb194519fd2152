"""Who may open the console (plain Python).

On a loopback bind anyone on this laptop may (no token needed). On any other bind the node only
serves with a token set at start, and every request (page, assets, WebSocket) must carry it: as
`?token=` in the URL (the page then gets it as a cookie for its assets), an `Authorization: Bearer`
header, or the cookie. No token: 401; a wrong one: 403. WebSocket upgrades from a page of another
origin are refused (403), and on loopback the Host header must name this machine (DNS rebinding).
"""
from __future__ import annotations

import hmac
import ipaddress
from http.cookies import SimpleCookie
from typing import Mapping, Optional, Tuple
from urllib.parse import parse_qs, urlsplit

COOKIE = 'kite_console_token'
LOCAL_HOSTS = ('127.0.0.1', 'localhost', '::1', '[::1]')


def is_loopback(address: str) -> bool:
    if address in ('localhost',):
        return True
    try:
        return ipaddress.ip_address(address.strip('[]')).is_loopback
    except ValueError:
        return False


def serve_refusal(bind_address: str, token: str) -> Optional[str]:
    """Why the node must not serve with these settings, or None."""
    if not is_loopback(bind_address) and not token:
        return (f"refusing to serve on {bind_address}: a non-loopback bind_address needs the 'token' "
                'parameter set at start')
    return None


def presented_token(path: str, headers: Mapping[str, str]) -> Optional[str]:
    query = parse_qs(urlsplit(path).query)
    if query.get('token'):
        return query['token'][0]
    auth = headers.get('Authorization') or ''
    if auth.lower().startswith('bearer '):
        return auth[7:].strip()
    cookie_text = headers.get('Cookie')
    if cookie_text:
        jar = SimpleCookie()
        try:
            jar.load(cookie_text)
        except Exception:  # a malformed cookie is just no token
            return None
        if COOKIE in jar:
            return jar[COOKIE].value
    return None


def _host_only(host: str) -> str:
    if host.startswith('['):
        return host.split(']')[0] + ']'
    return host.rsplit(':', 1)[0] if host.count(':') == 1 else host


def check_request(path: str, headers: Mapping[str, str], token: str, bind_address: str,
                  websocket: bool) -> Optional[Tuple[int, str]]:
    """None if the request may proceed, else (HTTP status, reason)."""
    if token:
        got = presented_token(path, headers)
        if got is None:
            return 401, 'console token required'
        if not hmac.compare_digest(got.encode(), token.encode()):
            return 403, 'wrong console token'
    elif is_loopback(bind_address):
        host = _host_only(headers.get('Host') or '')
        if host and host not in LOCAL_HOSTS:
            return 403, f'host {host!r} is not this machine'
    else:
        return 403, 'console has no token and is not on loopback'
    if websocket:
        origin = headers.get('Origin')
        if origin and urlsplit(origin).netloc != (headers.get('Host') or ''):
            return 403, f'cross-origin WebSocket from {origin} refused'
    return None
